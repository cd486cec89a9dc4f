#!/usr/bin/env python3
"""The glossy BSDFs (issue 16) against Mitsuba 3: for each of
configs/mitsuba/<scene>.toml (glossy-metal: rough white metal; rough-glass:
rough dielectric), our path tracer (target/release/secondlight) renders the
config in two halves at seeds 1 and 2, Mitsuba renders the converted scene
in two halves at the config's size and path length (render.py; GGX with
glTF's height-correlated masking, height_correlated.py), and the two are
compared under compare.py's measures (image mean ratio with both renders'
noise, 8×8 block ratios) and over the pixels that see each glossy object
(those whose centre ray first meets it), where the BSDF under test is most
of the signal. Renders go to out/mitsuba/<scene>/.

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

HERE = os.path.dirname(os.path.abspath(__file__))
sys.path.insert(0, HERE)
import numpy as np  # noqa: E402

import compare  # noqa: E402
import gltf_to_mitsuba as conv  # noqa: E402
import render  # noqa: E402
from exr import read_rgb  # noqa: E402

REPO = compare.REPO
SCENES = ["glossy-metal", "rough-glass"]
BINARY = os.path.join(REPO, "target", "release", "secondlight")


def config_of(name):
    path = os.path.join(REPO, "configs", "mitsuba", f"{name}.toml")
    scene, w, h, spp, depth = render.config_job(path)
    if spp is None:
        raise SystemExit(f"error: {path}: missing key image.spp")
    return path, scene, w, h, spp, depth


def first_hits(origin, dirs, tris):
    """Index of the triangle each ray (origin, dirs[k]) meets first, −1 for
    none (Möller-Trumbore over all triangles, in chunks)."""
    best_t = np.full(len(dirs), np.inf)
    best = np.full(len(dirs), -1)
    for start in range(0, len(tris), 512):
        a, b, c = (tris[start:start + 512, i][None] for i in range(3))
        e1, e2 = b - a, c - a
        p = np.cross(dirs[:, None], e2)
        det = np.einsum("pti,pti->pt", e1, p)
        inv = np.where(np.abs(det) > 1e-12, 1.0 / np.where(det == 0, 1, det), 0.0)
        s = origin - a
        u = np.einsum("pti,pti->pt", s, p) * inv
        q = np.cross(s, e1)
        v = np.einsum("pi,pti->pt", dirs, q) * inv
        t = np.einsum("pti,pti->pt", e2, q) * inv
        t = np.where((inv != 0) & (u >= 0) & (v >= 0) & (u + v <= 1) & (t > 1e-7), t, np.inf)
        k = np.argmin(t, axis=1)
        tk = t[np.arange(len(dirs)), k]
        closer = tk < best_t
        best_t[closer], best[closer] = tk[closer], start + k[closer]
    return best


def glossy_regions(scene, w, h):
    """{material name: pixels whose centre ray first meets it} for every
    glossy material (white metal, rough dielectric) of the scene."""
    with open(scene) as f:
        gltf = json.load(f)
    buffers = conv.load_buffers(scene, gltf)
    tris, mats, camera = [], [], None
    for node_index, world in conv.walk(gltf):
        node = gltf["nodes"][node_index]
        if "camera" in node and camera is None:
            camera = (world, gltf["cameras"][node["camera"]]["perspective"]["yfov"])
        for p, prim in enumerate(gltf.get("meshes", [{}])[node["mesh"]]["primitives"] if "mesh" in node else []):
            pos, _, faces = conv.primitive_geometry(scene, gltf, buffers, world, f"nodes[{node_index}]", prim)
            tris.append(pos[faces])
            mats += [prim.get("material", -1)] * len(faces)
    world, yfov = camera
    tan = np.tan(0.5 * yfov)
    x = ((np.arange(w) + 0.5) / w * 2 - 1) * tan * w / h
    y = (1 - (np.arange(h) + 0.5) / h * 2) * tan
    local = np.stack(np.broadcast_arrays(x[None, :], y[:, None], -np.ones((h, 1))), axis=-1).reshape(-1, 3)
    dirs = local @ world[:3, :3].T
    dirs /= np.linalg.norm(dirs, axis=1, keepdims=True)
    hit = first_hits(world[:3, 3], dirs, np.concatenate(tris))
    hit_mat = np.where(hit >= 0, np.array(mats)[hit], -1).reshape(h, w)
    regions = {}
    for i, m in enumerate(gltf.get("materials", [])):
        kind = conv.material_kind(scene, f"materials[{i}]", m)[0]
        if kind in ("white_metal", "rough_dielectric") and np.any(hit_mat == i):
            regions[m.get("name", f"material {i}")] = hit_mat == i
    return regions


def region_line(name, mask, ours, mitsuba):
    """Ours/Mitsuba over the pixels of `mask`, with both renders' noise."""
    (o0, o1), (m0, m1) = ours, mitsuba
    so, sm = (o0 + o1)[mask].sum() / 2, (m0 + m1)[mask].sum() / 2
    noise = np.hypot(np.sqrt(0.25 * ((o0 - o1)[mask] ** 2).sum()) / so, np.sqrt(0.25 * ((m0 - m1)[mask] ** 2).sum()) / sm)
    ratio = so / sm
    return f"| {name} | {int(mask.sum())} | {ratio:.4f} ± {100 * noise:.2f} % | {(ratio - 1) / noise:+.1f}σ |"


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
    results, provenance, regions = [], [], []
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
        for material, mask in glossy_regions(scene, w, h).items():
            regions.append(region_line(f"{label}: {material}", mask, (o0, o1), (m0, m1)))
    compare.print_table(results, "all")
    print("\n| glossy object (the pixels that see it) | pixels | ours/Mitsuba (±1σ) | deviation |")
    print("|---|---|---|---|")
    for line in regions:
        print(line)
    for line in provenance:
        print(line)
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
