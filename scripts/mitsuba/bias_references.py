#!/usr/bin/env python3
"""Renders Mitsuba references of the bias table's scenes: for each
configs/bias/<scene>.toml, its glTF scene at the config's image size and
max_depth, into tests/references/bias/mitsuba/<scene>.exr (with its halves
and provenance; see render.py).

Usage: bias_references.py [SCENE...] [--spp N] [--spp-of SCENE=N ...]
"""

import argparse
import os
import sys

HERE = os.path.dirname(os.path.abspath(__file__))
sys.path.insert(0, HERE)
import render  # noqa: E402
from compare import REPO, SCENES  # noqa: E402


def scene_job(name):
    scene, w, h, _, depth = render.config_job(os.path.join(REPO, "configs", "bias", f"{name}.toml"))
    return scene, w, h, depth


def main(argv):
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("scenes", nargs="*", default=SCENES)
    ap.add_argument("--spp", type=int, default=16384)
    ap.add_argument("--spp-of", action="append", default=[], metavar="SCENE=N")
    ap.add_argument("--seed", type=int, default=1)
    opts = ap.parse_args(argv)
    spp_of = {}
    for item in opts.spp_of:
        name, _, n = item.partition("=")
        spp_of[name] = int(n)
    out_dir = os.path.join(REPO, "tests", "references", "bias", "mitsuba")
    for name in opts.scenes:
        scene, w, h, depth = scene_job(name)
        spp = spp_of.get(name, opts.spp)
        command = f"scripts/mitsuba/run.sh bias_references {name} --spp {spp} --seed {opts.seed}"
        out = os.path.join(out_dir, f"{name}.exr")
        info = render.render_scene(scene, out, spp, w, h, depth, opts.seed, command=command)
        print(f"{name}: {spp} spp, {info['seconds']} s", flush=True)
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
