#!/usr/bin/env python3
"""Compares our path-traced bias references with Mitsuba's renders of the
same scenes, under the bias table's measures (crates/sl-testkit/src/bias.rs):
a pixel's value is the mean of its channels, the image mean and the 8×8 block
means are plain means of it, and a render's noise comes from its two
independent halves: sqrt(Σ ((a−b)/2)²) / Σ (a+b)/2 over the pixels.

Usage: compare.py [SCENE...] [--ours DIR] [--mitsuba DIR] [--grids all]
       compare.py --halves STEM --reference REF.exr

The second form checks one Mitsuba render (STEM_half0.exr, STEM_half1.exr)
against another reference, e.g. the converter against the team's Mitsuba
render of the Cornell box: image mean ratio with the render's noise, and
relMSE (mean of (a − b)² / (b² + 0.01)) of the render against the reference
beside that of its two halves against each other.

For each scene: the image mean ratio ours/Mitsuba with the noise of the
ratio (both renders' noise, added in quadrature), and the 8×8 block ratios.
A block "differs beyond noise" when |ratio − 1| exceeds 3 × its combined
noise + 1 % (blocks darker than 1 % of the image mean are skipped, as in the
bias table); for such a scene the grid of block ratios is printed.
"""

import argparse
import json
import math
import os
import sys

import numpy as np

HERE = os.path.dirname(os.path.abspath(__file__))
sys.path.insert(0, HERE)
from exr import read_rgb  # noqa: E402

REPO = os.path.abspath(os.path.join(HERE, "..", ".."))
SCENES = ["cornell-box", "spotlight-room", "sun-room", "door-gap", "glass-ball", "narrow-spot", "low-sofa"]
BLOCK = 8
Z = 3.0
SLACK = 0.01
DARK = 0.01


def value(img):
    return img.mean(axis=2)


def block_sums(v):
    h, w = v.shape
    bh, bw = -(-h // BLOCK), -(-w // BLOCK)
    out = np.zeros((bh, bw))
    count = np.zeros((bh, bw))
    for y in range(h):
        for x in range(w):
            out[y // BLOCK, x // BLOCK] += v[y, x]
            count[y // BLOCK, x // BLOCK] += 1
    return out, count


def relative_noise(a, b):
    """Relative std of the mean of halves a, b over all pixels and per block."""
    s_mean, _ = block_sums(0.5 * (a + b))
    s_var, _ = block_sums(0.25 * (a - b) ** 2)
    whole = math.sqrt(s_var.sum()) / s_mean.sum()
    with np.errstate(invalid="ignore", divide="ignore"):
        blocks = np.where(s_mean > 0, np.sqrt(s_var) / s_mean, 0.0)
    return whole, blocks


def compare(scene, ours_dir, mitsuba_dir):
    ours = value(read_rgb(os.path.join(ours_dir, f"{scene}.exr")))
    with open(os.path.join(ours_dir, f"{scene}.json")) as f:
        ours_info = json.load(f)
    m0 = value(read_rgb(os.path.join(mitsuba_dir, f"{scene}_half0.exr")))
    m1 = value(read_rgb(os.path.join(mitsuba_dir, f"{scene}_half1.exr")))
    with open(os.path.join(mitsuba_dir, f"{scene}.json")) as f:
        mits_info = json.load(f)
    h, w = ours.shape
    o_blocks = np.array(ours_info["block_noise"]).reshape(-(-h // BLOCK), -(-w // BLOCK))
    return measure(scene, (ours, ours_info["mean_noise"], o_blocks), (m0, m1), ours_info["spp"], mits_info["spp"])


def measure(scene, ours, mitsuba, ours_spp, mitsuba_spp):
    """The measures of one scene: `ours` = (pixel values, image-mean noise,
    block noise), `mitsuba` = its two halves' pixel values."""
    ours, o_noise, o_blocks = ours
    m0, m1 = mitsuba
    mits = 0.5 * (m0 + m1)
    if ours.shape != mits.shape:
        raise SystemExit(f"error: {scene}: ours is {ours.shape}, Mitsuba's {mits.shape}")
    m_noise, m_blocks = relative_noise(m0, m1)
    so, count = block_sums(ours)
    sm, _ = block_sums(mits)
    ratio = np.where(sm > 0, so / np.where(sm > 0, sm, 1), np.nan)
    sigma = np.hypot(o_blocks, m_blocks)
    tested = sm / count > DARK * mits.mean()
    excess = np.where(tested, np.abs(ratio - 1) - Z * sigma, -np.inf)
    # The worst block: the largest deviation in units of its own noise.
    z = np.where(tested, np.abs(ratio - 1) / np.where(sigma > 0, sigma, np.inf), -1.0)
    worst = np.unravel_index(np.argmax(z), z.shape)
    return {
        "scene": scene,
        "mitsuba_spp": mitsuba_spp,
        "ours_spp": ours_spp,
        "mean_ratio": ours.mean() / mits.mean(),
        "mean_sigma": math.hypot(o_noise, m_noise),
        "ours_noise": o_noise,
        "mitsuba_noise": m_noise,
        "ratio": ratio,
        "sigma": sigma,
        "tested": tested,
        "worst": worst,
        "worst_ratio": ratio[worst],
        "worst_sigma": sigma[worst],
        "worst_z": z[worst],
        "beyond": int(np.sum(excess > SLACK)),
        "blocks": int(np.sum(tested)),
    }


def verdict(r):
    dev = abs(r["mean_ratio"] - 1)
    mean_ok = dev <= Z * r["mean_sigma"] + 0.002
    if mean_ok and r["beyond"] == 0:
        return "agree"
    parts = []
    if not mean_ok:
        parts.append(f"mean off by {100 * (r['mean_ratio'] - 1):+.2f} % ({dev / r['mean_sigma']:.1f} σ)")
    if r["beyond"]:
        parts.append(f"{r['beyond']} of {r['blocks']} blocks beyond 3σ + 1 %")
    return "DIFFER: " + "; ".join(parts)


def grid(r):
    rows = []
    ratio, tested, sigma = r["ratio"], r["tested"], r["sigma"]
    header = "| row \\ col | " + " | ".join(str(c) for c in range(ratio.shape[1])) + " |"
    rows.append(header)
    rows.append("|---" * (ratio.shape[1] + 1) + "|")
    for y in range(ratio.shape[0]):
        cells = []
        for x in range(ratio.shape[1]):
            if not tested[y, x]:
                cells.append("(dark)")
                continue
            mark = "**" if abs(ratio[y, x] - 1) > Z * sigma[y, x] + SLACK else ""
            cells.append(f"{mark}{ratio[y, x]:.3f}{mark} ±{100 * sigma[y, x]:.1f}%")
        rows.append(f"| {y} | " + " | ".join(cells) + " |")
    return "\n".join(rows)


def check_one(stem, reference):
    if not (stem and reference):
        raise SystemExit("error: --halves and --reference go together")
    a0, a1 = read_rgb(f"{stem}_half0.exr"), read_rgb(f"{stem}_half1.exr")
    ref = read_rgb(reference)
    if a0.shape != ref.shape:
        raise SystemExit(f"error: {stem} is {a0.shape}, {reference} {ref.shape}")
    a = 0.5 * (a0 + a1)
    noise, _ = relative_noise(value(a0), value(a1))
    ratio = value(a).mean() / value(ref).mean()
    channels = a.mean(axis=(0, 1)) / ref.mean(axis=(0, 1))
    rel = np.mean((a - ref) ** 2 / (ref**2 + 0.01))
    rel_halves = np.mean((a0 - a1) ** 2 / (ref**2 + 0.01))
    print(f"image mean ratio {ratio:.5f} (±{100 * noise:.3f} % render noise; R G B {channels.round(5).tolist()})")
    print(f"relMSE vs reference {rel:.3e}; halves vs each other {rel_halves:.3e} "
          f"(an unbiased match expects about a quarter of it plus the reference's own)")
    return 0


def print_table(results, grids="differ"):
    """The markdown table of `measure` results, and the grids of block ratios
    of the scenes that differ (or of all with `grids` "all")."""
    print(
        "| scene | Mitsuba spp | ours spp | mean ratio ours/Mitsuba (±1σ: ours, Mitsuba) "
        "| worst block: ratio (±1σ), deviation/σ, where | blocks beyond 3σ + 1 % | verdict |"
    )
    print("|---|---|---|---|---|---|---|")
    for r in results:
        y, x = r["worst"]
        print(
            f"| {r['scene']} | {r['mitsuba_spp']} | {r['ours_spp']} | {r['mean_ratio']:.4f} "
            f"(±{100 * r['mean_sigma']:.2f} %: {100 * r['ours_noise']:.2f}, {100 * r['mitsuba_noise']:.2f}) "
            f"| {r['worst_ratio']:.3f} (±{100 * r['worst_sigma']:.1f} %), {r['worst_z']:.1f}σ, row {y} col {x} "
            f"| {r['beyond']} of {r['blocks']} | {verdict(r)} |"
        )
    for r in results:
        if grids == "all" or r["beyond"]:
            print(f"\n#### {r['scene']}: block ratios ours/Mitsuba (8×8 blocks, row 0 at the top; ±1σ combined; "
                  f"bold: beyond 3σ + 1 %)\n")
            print(grid(r))


def main(argv):
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("scenes", nargs="*", default=SCENES)
    ap.add_argument("--ours", default=os.path.join(REPO, "tests", "references", "bias"))
    ap.add_argument("--mitsuba", default=os.path.join(REPO, "tests", "references", "bias", "mitsuba"))
    ap.add_argument("--grids", choices=["differ", "all"], default="differ")
    ap.add_argument("--halves", metavar="STEM")
    ap.add_argument("--reference", metavar="REF.exr")
    opts = ap.parse_args(argv)
    if opts.halves or opts.reference:
        return check_one(opts.halves, opts.reference)
    results = [compare(s, opts.ours, opts.mitsuba) for s in opts.scenes]
    print_table(results, opts.grids)
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
