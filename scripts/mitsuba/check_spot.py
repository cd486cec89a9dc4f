#!/usr/bin/env python3
"""Checks the converter's spot emulation: Mitsuba's `spot` with the projected
falloff texture against glTF's smooth falloff, evaluated by Mitsuba itself.

For every spot of the given glTF scenes, Mitsuba's emitter is asked for the
light arriving at points on a sphere around it (`sample_direction`, which
returns intensity × falloff / d²), along rays at angles θ from the axis up to
1.2 × the outer cone and several azimuths. It prints the largest falloff
error (relative to the peak) and the emitted power ∫ I·f dω of Mitsuba's
beam against the exact glTF one (the same quadrature), and exits 1 when the
power differs by more than 0.1 % or a falloff value by more than 0.5 % of
the peak.

Usage: check_spot.py SCENE.gltf...
"""

import argparse
import json
import math
import os
import sys
import tempfile

import numpy as np

HERE = os.path.dirname(os.path.abspath(__file__))
sys.path.insert(0, HERE)
import gltf_to_mitsuba as conv  # noqa: E402

POWER_TOL = 1e-3
FALLOFF_TOL = 5e-3


def exact_falloff(theta, inner, outer):
    vers = 2.0 * np.sin(0.5 * theta) ** 2
    scale = 1.0 / max(0.001, conv.versine(outer) - conv.versine(inner))
    t = np.clip((conv.versine(outer) - vers) * scale, 0.0, 1.0)
    return t * t


def check(mi, path):
    with open(path) as f:
        gltf = json.load(f)
    lights = gltf.get("extensions", {}).get("KHR_lights_punctual", {}).get("lights", [])
    ok = True
    with tempfile.TemporaryDirectory(prefix="sl-spot-") as tmp:
        opts = argparse_namespace()
        scene = mi.load_file(conv.convert(path, tmp, opts))
        spots = [e for e in scene.emitters() if "SpotLight" in str(e)]
        spot_defs = [
            (l, w)
            for i, w in conv.walk(gltf)
            for l in [gltf["nodes"][i].get("extensions", {}).get("KHR_lights_punctual", {}).get("light")]
            if l is not None and lights[l]["type"] == "spot"
        ]
        for emitter, (li, world) in zip(spots, spot_defs):
            light = lights[li]
            inner = light["spot"].get("innerConeAngle", 0.0)
            outer = light["spot"].get("outerConeAngle", math.pi / 4)
            peak = light.get("intensity", 1.0)
            pos = world[:3, 3]
            axis = world[:3, :3] @ np.array([0.0, 0.0, -1.0])
            axis /= np.linalg.norm(axis)
            u = conv.any_perpendicular(axis)
            v = np.cross(axis, u)
            n_theta, n_phi, radius = 4000, 16, 3.0
            theta = (np.arange(n_theta) + 0.5) / n_theta * 1.2 * outer
            phi = np.arange(n_phi) / n_phi * 2 * math.pi
            th, ph = np.meshgrid(theta, phi, indexing="ij")
            d = (
                np.cos(th)[..., None] * axis
                + (np.sin(th) * np.cos(ph))[..., None] * u
                + (np.sin(th) * np.sin(ph))[..., None] * v
            ).reshape(-1, 3)
            pts = pos + radius * d
            it = mi.Interaction3f()
            it.p = mi.Point3f(pts[:, 0], pts[:, 1], pts[:, 2])
            _, spec = emitter.sample_direction(it, mi.Point2f(0.5, 0.5))
            got = np.array(spec)[0].reshape(n_theta, n_phi) * radius**2 / peak
            want = exact_falloff(theta, inner, outer)
            err = np.abs(got - want[:, None]).max()
            dtheta = 1.2 * outer / n_theta
            p_got = 2 * math.pi * np.sum(got.mean(axis=1) * np.sin(theta)) * dtheta
            p_want = 2 * math.pi * np.sum(want * np.sin(theta)) * dtheta
            rel = p_got / p_want - 1
            good = abs(rel) <= POWER_TOL and err <= FALLOFF_TOL
            ok &= good
            print(
                f"{os.path.basename(path)} light {li} ({light.get('name', '')}, cone {inner:.5g}/{outer:.5g} rad): "
                f"max falloff error {err:.2e} of the peak, power Mitsuba/glTF − 1 = {rel:+.2e} "
                f"({'ok' if good else 'FAIL'})"
            )
    return ok


def argparse_namespace():
    return argparse.Namespace(width=8, height=6, spp=1, seed=0, max_depth=1)


def main(argv):
    import mitsuba as mi

    mi.set_variant("llvm_ad_rgb")
    ok = all([check(mi, p) for p in argv])
    return 0 if ok else 1


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
