#!/usr/bin/env python3
"""The glossy BSDFs (issue 16) against Mitsuba 3: for each of
configs/mitsuba/<scene>.toml (glossy-metal: rough white metal; rough-glass:
rough dielectric), our path tracer (target/release/secondlight) renders the
config in two halves at seeds 1 and 2, Mitsuba renders the converted scene
in two halves at the config's size and path length (render.py; GGX with
glTF's height-correlated masking, height_correlated.py), and the two are
compared under compare.py's measures (image mean ratio with both renders'
noise, 8×8 block ratios). Renders go to out/mitsuba/<scene>/.

Usage: glossy.py [SCENE...] [--spp N] [--mitsuba-spp N] [--masking separable]
       [--reuse | --reuse-ours]

--spp: our samples per pixel, both halves (default: the config's × 2);
--mitsuba-spp: Mitsuba's (default: the same); --masking separable renders
Mitsuba's stock BSDFs (Smith's separable masking) instead, to show the
comparison sees that difference; --reuse compares renders already in
out/mitsuba/<scene>/ without rendering, --reuse-ours renders Mitsuba only.
"""

import argparse
import json
import os
import subprocess
import sys
import time
import tomllib

HERE = os.path.dirname(os.path.abspath(__file__))
sys.path.insert(0, HERE)
import compare  # noqa: E402
import render  # noqa: E402
from exr import read_rgb  # noqa: E402

REPO = compare.REPO
SCENES = ["glossy-metal", "rough-glass"]
BINARY = os.path.join(REPO, "target", "release", "secondlight")


def config_of(name):
    path = os.path.join(REPO, "configs", "mitsuba", f"{name}.toml")
    with open(path, "rb") as f:
        cfg = tomllib.load(f)
    try:
        scene = os.path.normpath(os.path.join(os.path.dirname(path), cfg["scene"]))
        return path, scene, cfg["image"]["width"], cfg["image"]["height"], cfg["image"]["spp"], cfg["integrator"][
            "max_depth"
        ]
    except KeyError as e:
        raise SystemExit(f"error: {path}: missing key {e} (scene, image.width/height/spp, integrator.max_depth)")


def render_ours(config, out_dir, spp):
    """Our two halves (seeds 1 and 2, spp/2 each); returns the seconds."""
    if not os.path.exists(BINARY):
        raise SystemExit(f"error: {BINARY} is missing: run `cargo build --release --workspace` first")
    t0 = time.time()
    for half in range(2):
        exr = os.path.join(out_dir, f"ours_half{half}.exr")
        cmd = [BINARY, "render", config, "--set", f"seed={half + 1}", "--set", f"image.spp={spp // 2}",
               "--set", f"output.exr={exr}"]
        subprocess.run(cmd, check=True, stdout=subprocess.DEVNULL)
    return round(time.time() - t0, 1)


def main(argv):
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("scenes", nargs="*", default=SCENES)
    ap.add_argument("--spp", type=int)
    ap.add_argument("--mitsuba-spp", type=int)
    ap.add_argument("--masking", choices=["height-correlated", "separable"], default="height-correlated")
    ap.add_argument("--reuse", action="store_true")
    ap.add_argument("--reuse-ours", action="store_true")
    opts = ap.parse_args(argv)
    results, provenance = [], []
    for name in opts.scenes:
        config, scene, w, h, config_spp, depth = config_of(name)
        spp = opts.spp or 2 * config_spp
        mitsuba_spp = opts.mitsuba_spp or spp
        out_dir = os.path.join(REPO, "out", "mitsuba", name)
        os.makedirs(out_dir, exist_ok=True)
        stem = os.path.join(out_dir, "mitsuba" if opts.masking == "height-correlated" else "mitsuba-separable")
        if not opts.reuse:
            ours_s = "reused" if opts.reuse_ours else render_ours(config, out_dir, spp)
            command = "scripts/mitsuba/run.sh glossy " + " ".join(argv)
            info = render.render_scene(scene, stem + ".exr", mitsuba_spp, w, h, depth, command=command,
                                       masking=opts.masking)
            provenance.append(f"{name}: ours {spp} spp ({ours_s} s), Mitsuba {mitsuba_spp} spp in {info['seconds']} s")
        o0, o1 = (compare.value(read_rgb(os.path.join(out_dir, f"ours_half{k}.exr"))) for k in range(2))
        m0, m1 = (compare.value(read_rgb(f"{stem}_half{k}.exr")) for k in range(2))
        with open(stem + ".json") as f:
            mitsuba_spp = json.load(f)["spp"]
        o_noise, o_blocks = compare.relative_noise(o0, o1)
        label = name if opts.masking == "height-correlated" else f"{name} (Mitsuba's separable masking)"
        results.append(compare.measure(label, (0.5 * (o0 + o1), o_noise, o_blocks), (m0, m1), spp, mitsuba_spp))
    compare.print_table(results, "all")
    for line in provenance:
        print(line)
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
