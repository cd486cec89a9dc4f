#!/usr/bin/env python3
"""Time per sample of our path tracer against Mitsuba 3's, on the same scenes,
the same machine, in the same run, with the same number of threads.

Usage: timing.py CONFIG.toml... [--width W] [--height H] [--spp N]
       [--threads T] [--repeats R] [--ours BINARY]... [--variant llvm_ad_rgb]

For each config (its scene and `integrator.max_depth`; the method is forced to
the path tracer, the size and spp to the options) every renderer renders the
scene `--repeats` times, interleaved (ours, Mitsuba, ours, Mitsuba, ...), and
the fastest run of each counts (the least disturbed by other work on the
machine). What is timed is pass 2 alone, the part that scales with samples:

- ours: the report's `seconds.render` (the film's tiles, all camera samples),
  not loading the scene or building the BVH;
- Mitsuba: `mi.render` until its image is evaluated, after one untimed
  render of the same call so that Dr.Jit's kernel is compiled (and cached)
  before the clock starts; scene loading and conversion are not timed.

Several `--ours` binaries (e.g. a build of main and one of a branch) are timed
in the same interleaved loop, so their ratio is measured under the same load.
The image means are printed next to the times: a renderer that is fast because
it renders a different image would show there. Mitsuba's Russian roulette
starts at depth 5, ours at 3, so paths differ in length; rays per sample are
printed for ours only.

Prints two markdown tables, ns per sample (one camera sample of one pixel)
for each renderer and each of ours over Mitsuba's: by wall time, and by CPU
time (user + system: ours of the whole process, scene loading and BVH build
included; Mitsuba's of the timed render), which a machine busy with other
work disturbs far less than wall time.
"""

import argparse
import json
import os
import resource
import subprocess
import sys
import tempfile
import time

import numpy as np

HERE = os.path.dirname(os.path.abspath(__file__))
REPO = os.path.abspath(os.path.join(HERE, "..", ".."))
sys.path.insert(0, HERE)
import gltf_to_mitsuba  # noqa: E402
from exr import read_rgb  # noqa: E402
from render import config_job  # noqa: E402


def cpu_seconds(who):
    """User + system CPU seconds so far of this process or its children."""
    r = resource.getrusage(who)
    return r.ru_utime + r.ru_stime


def ours_once(binary, cfg, o, tmp, tag):
    """One render of ours: (pass-2 wall seconds, CPU seconds of the whole
    process, image mean, rays per sample)."""
    exr = os.path.join(tmp, f"{tag}.exr")
    report = os.path.join(tmp, f"{tag}.json")
    cmd = [
        binary, "render", cfg, "--method", "path", "--threads", str(o.threads), "--spp", str(o.spp),
        "-o", exr,
        "--set", f"image.width={o.width}", "--set", f"image.height={o.height}",
        "--set", f"output.report={report}", "--set", f"seed={o.seed}",
    ]
    cpu0 = cpu_seconds(resource.RUSAGE_CHILDREN)
    run = subprocess.run(cmd, capture_output=True, text=True)
    cpu = cpu_seconds(resource.RUSAGE_CHILDREN) - cpu0
    if run.returncode != 0:
        raise SystemExit(f"error: {' '.join(cmd)} failed ({run.returncode}):\n{run.stderr}")
    with open(report) as f:
        rep = json.load(f)
    samples = o.width * o.height * o.spp
    return rep["seconds"]["render"], cpu, float(np.mean(read_rgb(exr))), rep["counts"]["rays"]["total"] / samples


def mitsuba_once(mi, dr, scene, o, seed):
    """One timed Mitsuba render: (wall seconds, CPU seconds, image mean)."""
    cpu0 = cpu_seconds(resource.RUSAGE_SELF)
    t0 = time.perf_counter()
    img = mi.render(scene, spp=o.spp, seed=seed)
    dr.eval(img)
    dr.sync_thread()
    seconds = time.perf_counter() - t0
    cpu = cpu_seconds(resource.RUSAGE_SELF) - cpu0
    return seconds, cpu, float(np.mean(np.array(img)[:, :, :3]))


def main(argv):
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("configs", nargs="+", help="our render configs (their scene and max_depth are used)")
    ap.add_argument("--width", type=int, default=160)
    ap.add_argument("--height", type=int, default=120)
    ap.add_argument("--spp", type=int, default=64)
    ap.add_argument("--threads", type=int, default=2)
    ap.add_argument("--repeats", type=int, default=3)
    ap.add_argument("--seed", type=int, default=1)
    ap.add_argument("--ours", action="append", help="our binary (repeatable; default target/release/secondlight)")
    ap.add_argument("--variant", default="llvm_ad_rgb")
    o = ap.parse_args(argv)
    binaries = o.ours or [os.path.join(REPO, "target", "release", "secondlight")]
    for b in binaries:
        if not os.access(b, os.X_OK):
            raise SystemExit(f"error: {b} is not an executable (cargo build --release --workspace)")

    import drjit as dr
    import mitsuba as mi

    mi.set_variant(o.variant)
    dr.set_thread_count(o.threads)
    samples = o.width * o.height * o.spp
    rows = []
    with tempfile.TemporaryDirectory(prefix="sl-timing-") as tmp:
        for cfg in o.configs:
            scene_path, _, _, _, max_depth = config_job(cfg)
            conv = argparse.Namespace(width=o.width, height=o.height, spp=o.spp, seed=0, max_depth=max_depth,
                                      masking="height-correlated")
            try:
                xml = gltf_to_mitsuba.convert(scene_path, os.path.join(tmp, "mi"), conv)
            except gltf_to_mitsuba.SceneError as e:
                raise SystemExit(f"error: {e}") from None
            scene = mi.load_file(xml)
            mitsuba_once(mi, dr, scene, o, o.seed)  # compiles the kernel: not timed
            # Per renderer: fastest wall, fastest CPU, image mean, rays/sample.
            best = {b: [float("inf"), float("inf"), 0.0, 0.0] for b in binaries}
            best_mi = [float("inf"), float("inf"), 0.0, 0.0]

            def keep(acc, got):
                acc[0], acc[1] = min(acc[0], got[0]), min(acc[1], got[1])
                acc[2:2 + len(got) - 2] = got[2:]

            for r in range(o.repeats):
                for i, b in enumerate(binaries):
                    keep(best[b], ours_once(b, cfg, o, tmp, f"ours{i}"))
                keep(best_mi, mitsuba_once(mi, dr, scene, o, o.seed))
                print(f"{os.path.basename(cfg)}: repeat {r + 1}/{o.repeats} done", file=sys.stderr)
            rows.append((cfg, best, best_mi))

    names = [os.path.relpath(b, REPO) if b.startswith(REPO) else b for b in binaries]
    print(f"{o.width}×{o.height}, {o.spp} spp, {o.threads} threads, fastest of {o.repeats}, "
          f"Mitsuba {mi.__version__} {o.variant}; ns per sample (one camera sample of one pixel)")
    for measure, k in (("wall time of pass 2", 0), ("CPU time (ours: the whole process)", 1)):
        head = ["scene", "Mitsuba"]
        for n in names:
            head += [n, f"{n} / Mitsuba"]
        print(f"\n{measure}:\n")
        print("| " + " | ".join(head) + " |")
        print("|" + "---|" * len(head))
        for cfg, best, best_mi in rows:
            ns_mi = best_mi[k] / samples * 1e9
            cells = [os.path.basename(cfg).removesuffix(".toml"), f"{ns_mi:.0f}"]
            for b in binaries:
                ns = best[b][k] / samples * 1e9
                cells += [f"{ns:.0f}", f"{ns / ns_mi:.3f}"]
            print("| " + " | ".join(cells) + " |")
    print("\nrays per sample (ours) and image means, ours / Mitsuba:\n")
    for cfg, best, best_mi in rows:
        last = best[binaries[-1]]
        print(f"- {os.path.basename(cfg)}: {last[3]:.2f} rays/sample, mean ratio {last[2] / best_mi[2]:.4f}")
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
