#!/usr/bin/env python3
"""Checks the converted glossy BSDFs (`height_correlated.py` around
Mitsuba's `roughconductor` and `roughdielectric`) against the formulas our
renderer implements, written here in numpy from the papers:

    D(h)  = α² / (π (α² cos²θh + sin²θh)²)                       (GGX)
    Λ(ω)  = (√(1 + α² tan²θ) − 1) / 2,  G2 = 1 / (1 + Λ(wi) + Λ(wo))
    white metal:  f cosθo = D G2 / (4 cosθi)                      (Schlick F0 = 1: F = 1)
    dielectric:   f cosθo = F D G2 / (4 |cosθi|)                  (reflection)
                  f cosθo = (1 − F) D G2 |wi·h| |wo·h| / (|cosθi| (wi·h + η′ wo·h)²)
                                                                  (refraction, radiance)

with F the exact dielectric Fresnel term, at random direction pairs from
both sides, grazing included (Mitsuba's names: wi towards the viewer, wo
towards the light). Prints the largest relative error per case, and what the
stock separable masking would give instead (to show the swap matters), and
fails (exit 1) when an error exceeds 1e-3.

Usage: scripts/mitsuba/run.sh check_masking [--pairs N]
"""

import argparse
import sys

import numpy as np

import mitsuba as mi

mi.set_variant("llvm_ad_rgb")
import drjit as dr  # noqa: E402

import height_correlated  # noqa: E402

TOLERANCE = 1e-3


def ggx_d(alpha, h):
    a2 = alpha * alpha
    t = a2 * h[:, 2] ** 2 + h[:, 0] ** 2 + h[:, 1] ** 2
    return np.where(h[:, 2] > 0, a2 / (np.pi * t * t), 0.0)


def ggx_lambda(alpha, w):
    tan2 = (w[:, 0] ** 2 + w[:, 1] ** 2) / w[:, 2] ** 2
    return 0.5 * (np.sqrt(1.0 + alpha * alpha * tan2) - 1.0)


def fresnel_dielectric(cos_i, eta):
    """Unpolarised Fresnel reflectance; cos_i signed against the outward normal."""
    eta = np.where(cos_i < 0, 1.0 / eta, eta)
    cos_i = np.abs(cos_i)
    sin2_t = (1.0 - cos_i**2) / eta**2
    cos_t = np.sqrt(np.maximum(0.0, 1.0 - sin2_t))
    rs = (cos_i - eta * cos_t) / (cos_i + eta * cos_t)
    rp = (eta * cos_i - cos_t) / (eta * cos_i + cos_t)
    return np.where(sin2_t >= 1.0, 1.0, 0.5 * (rs * rs + rp * rp))


def expected(alpha, eta, wi, wo):
    """f cosθo by the formulas above (eta None: the white metal)."""
    cos_i, cos_o = wi[:, 2], wo[:, 2]
    reflect = cos_i * cos_o > 0
    if eta is None:
        eta_p = np.ones_like(cos_i)
    else:
        eta_p = np.where(cos_i > 0, eta, 1.0 / eta)
    h = wi + wo * np.where(reflect, 1.0, eta_p)[:, None]
    h /= np.linalg.norm(h, axis=1, keepdims=True)
    h *= np.sign(h[:, 2])[:, None]
    ih, oh = np.einsum("ij,ij->i", wi, h), np.einsum("ij,ij->i", wo, h)
    visible = (ih * cos_i > 0) & (oh * cos_o > 0)
    dg = ggx_d(alpha, h) * np.where(visible, 1.0 / (1.0 + ggx_lambda(alpha, wi) + ggx_lambda(alpha, wo)), 0.0)
    if eta is None:
        return np.where(reflect & (cos_i > 0), dg / (4.0 * cos_i), 0.0)
    f = fresnel_dielectric(ih, eta)
    refl = f * dg / (4.0 * np.abs(cos_i))
    refr = (1.0 - f) * dg * np.abs(ih * oh) / (np.abs(cos_i) * (ih + eta_p * oh) ** 2)
    return np.where(reflect, refl, refr)


def directions(rng, n, lower):
    """Random unit vectors, a third of them within 10° of the horizon; on
    both sides when `lower`."""
    cos = rng.uniform(0.0, 1.0, n)
    cos[: n // 3] = rng.uniform(0.0, np.sin(np.radians(10.0)), n // 3)
    cos = np.maximum(cos, 1e-3)
    if lower:
        cos *= rng.choice([-1.0, 1.0], n)
    phi = rng.uniform(0.0, 2.0 * np.pi, n)
    sin = np.sqrt(1.0 - cos * cos)
    return np.stack([sin * np.cos(phi), sin * np.sin(phi), cos], axis=1)


def mitsuba_eval(bsdf, wi, wo):
    si = dr.zeros(mi.SurfaceInteraction3f)
    si.wi = mi.Vector3f(wi.T)
    value = bsdf.eval(mi.BSDFContext(), si, mi.Vector3f(wo.T))
    return np.array(value)[0]  # grey: every channel alike


def main(argv):
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--pairs", type=int, default=20000)
    opts = ap.parse_args(argv)
    height_correlated.register()
    rng = np.random.default_rng(16)
    worst = 0.0
    print("| BSDF | α | largest relative error | mean of stock separable / height-correlated |")
    print("|---|---|---|---|")
    for alpha in (0.04, 0.09, 0.25, 0.49, 1.0):
        for name, eta in (("white metal", None), ("rough dielectric 1.5", 1.5)):
            if eta is None:
                nested = {"type": "roughconductor", "distribution": "ggx", "alpha": alpha, "material": "none"}
                outer = {"type": "height_correlated", "alpha": alpha, "nested": nested}
            else:
                nested = {"type": "roughdielectric", "distribution": "ggx", "alpha": alpha,
                          "int_ior": eta, "ext_ior": 1.0}
                outer = {"type": "height_correlated", "alpha": alpha, "eta": eta, "nested": nested}
            ours, stock = mi.load_dict(outer), mi.load_dict(nested)
            wi = directions(rng, opts.pairs, eta is not None)
            wo = directions(rng, opts.pairs, eta is not None)
            want = expected(alpha, eta, wi, wo)
            got, sep = mitsuba_eval(ours, wi, wo), mitsuba_eval(stock, wi, wo)
            scale = np.maximum(np.abs(want), 1e-3 * np.abs(want).max())
            err = float(np.max(np.abs(got - want) / scale))
            lit = want > 1e-6 * want.max()
            worst = max(worst, err)
            print(f"| {name} | {alpha} | {err:.2e} | {np.mean(sep[lit] / want[lit]):.4f} |")
    print(f"\nlargest error {worst:.2e} (bound {TOLERANCE:g})")
    return 0 if worst <= TOLERANCE else 1


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
