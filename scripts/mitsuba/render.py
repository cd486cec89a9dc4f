#!/usr/bin/env python3
"""Renders one of our glTF scenes with Mitsuba 3 (converted by
gltf_to_mitsuba.py): two independent halves at different seeds, written as
OUT_half0.exr and OUT_half1.exr beside their mean OUT.exr (and the provenance
OUT.json), so a comparison knows Mitsuba's own noise.

Usage: render.py SCENE.gltf OUT.exr [--spp N] [--width W] [--height H]
       [--max-depth D] [--seed S] [--variant llvm_ad_rgb]

Each half is rendered in passes of at most --pass-spp samples per pixel (a
JIT variant holds every sample of a pass in memory) at seeds derived from
(seed, half, pass), and the passes are averaged: equal-weight passes of a box
filter average to the box filter of all their samples. Prints one JSON line
with the provenance (spp, seeds, seconds).
"""

import argparse
import json
import os
import sys
import tempfile
import time
import tomllib

import numpy as np

HERE = os.path.dirname(os.path.abspath(__file__))
REPO = os.path.abspath(os.path.join(HERE, "..", ".."))
sys.path.insert(0, HERE)
import gltf_to_mitsuba  # noqa: E402
from exr import write_rgb  # noqa: E402


def config_job(cfg_path):
    """(scene, width, height, spp, max_depth) of one of our render configs,
    the scene resolved against the config's folder."""
    with open(cfg_path, "rb") as f:
        cfg = tomllib.load(f)
    try:
        scene = os.path.normpath(os.path.join(os.path.dirname(cfg_path), cfg["scene"]))
        image = cfg["image"]
        return scene, image["width"], image["height"], image.get("spp"), cfg["integrator"]["max_depth"]
    except KeyError as e:
        raise SystemExit(f"error: {cfg_path}: missing key {e} (scene, image.width, image.height, "
                         "integrator.max_depth)") from None


def pass_seed(seed, half, index):
    return (seed * 2 + half) * 100003 + index


def render_half(mi, scene, spp, pass_spp, seed, half):
    passes = -(-spp // pass_spp)
    if spp % passes != 0:
        raise SystemExit(f"error: --spp {spp} does not split into {passes} equal passes of ≤ {pass_spp}")
    per = spp // passes
    acc = None
    for k in range(passes):
        img = np.array(mi.render(scene, spp=per, seed=pass_seed(seed, half, k)), dtype=np.float64)[:, :, :3]
        acc = img if acc is None else acc + img
    return acc / passes, [pass_seed(seed, half, k) for k in range(passes)]


def render_scene(scene_path, out, spp, width, height, max_depth, seed=1, variant="llvm_ad_rgb", pass_spp=256, command=None,
                 masking="height-correlated"):
    """Renders `scene_path` to OUT.exr, OUT_half0.exr, OUT_half1.exr and the
    provenance OUT.json; returns the provenance. `masking` "separable" keeps
    the GGX BSDFs' own (Mitsuba's) masking instead of glTF's."""
    if spp % 2:
        raise SystemExit("error: --spp must be even (two halves)")
    import mitsuba as mi

    mi.set_variant(variant)
    import height_correlated  # needs the variant set

    height_correlated.register()
    t0 = time.time()
    with tempfile.TemporaryDirectory(prefix="sl-mitsuba-") as tmp:
        conv = argparse.Namespace(width=width, height=height, spp=pass_spp, seed=0, max_depth=max_depth, masking=masking)
        try:
            xml = gltf_to_mitsuba.convert(scene_path, tmp, conv)
        except gltf_to_mitsuba.SceneError as e:
            raise SystemExit(f"error: {e}") from None
        scene = mi.load_file(xml)
        halves, seeds = [], []
        for h in range(2):
            img, s = render_half(mi, scene, spp // 2, pass_spp, seed, h)
            halves.append(img)
            seeds.append(s)
    stem = out[:-4] if out.endswith(".exr") else out
    os.makedirs(os.path.dirname(os.path.abspath(stem)), exist_ok=True)
    for h, img in enumerate(halves):
        write_rgb(f"{stem}_half{h}.exr", img)
    write_rgb(f"{stem}.exr", 0.5 * (halves[0] + halves[1]))
    info = {
        "scene": os.path.relpath(os.path.abspath(scene_path), REPO),
        "renderer": f"Mitsuba {mi.__version__} ({variant}, path integrator, max_depth {max_depth + 1})",
        "our_max_depth": max_depth,
        "masking": masking,
        "spp": spp,
        "halves_spp": spp // 2,
        "pass_spp": pass_spp,
        "seeds": seeds,
        "width": width,
        "height": height,
        "seconds": round(time.time() - t0, 1),
        "command": command or "scripts/mitsuba/run.sh render " + " ".join(sys.argv[1:]),
    }
    tmp_json = f"{stem}.json.tmp"
    with open(tmp_json, "w") as f:
        json.dump(info, f, indent=2)
        f.write("\n")
    os.replace(tmp_json, f"{stem}.json")
    return info


def main(argv):
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("scene")
    ap.add_argument("out")
    ap.add_argument("--spp", type=int, default=4096, help="total samples per pixel (both halves)")
    ap.add_argument("--pass-spp", type=int, default=256)
    ap.add_argument("--width", type=int, default=64)
    ap.add_argument("--height", type=int, default=48)
    ap.add_argument("--max-depth", type=int, default=16, help="our max_depth (bounces)")
    ap.add_argument("--seed", type=int, default=1)
    ap.add_argument("--variant", default="llvm_ad_rgb")
    o = ap.parse_args(argv)
    info = render_scene(o.scene, o.out, o.spp, o.width, o.height, o.max_depth, o.seed, o.variant, o.pass_spp)
    print(json.dumps(info))
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
