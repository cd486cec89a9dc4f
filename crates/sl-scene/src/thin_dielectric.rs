//! The thin-walled dielectric: glTF `KHR_materials_transmission` without
//! `KHR_materials_volume` (a window pane modelled as one surface), the
//! extension's model with its transmission factor `t`:
//!
//! ```text
//! f = F · specular_brdf + (1 − F) · ((1 − t) · baseColor/π + t · baseColor · specular_btdf)
//! ```
//!
//! - the layer, `specular_brdf`: a mirror when smooth, the GGX lobe
//!   `D(h) · G2 / (4 |n·v| |n·l|)` when rough;
//! - the diffuse base (`t < 1`), Lambertian of albedo baseColor under the
//!   layer, weighted `1 − F(v·h)` with `h` the half vector of `v` and `l`,
//!   as glTF's `fresnel_mix` writes it;
//! - the transmission, `specular_btdf`: the extension's microfacet lobe
//!   "sampled along the view vector": the reflection lobe mirrored
//!   through the surface plane — `l′ = l − 2 (n·l) n`, `h = normalize(v +
//!   l′)`, `f_t = D(h) · G2(v, l′) / (4 |n·v| |n·l|)` (the extension's
//!   implementation notes, with our height-correlated `G2`) — weighted
//!   `(1 − F(v·h)) · baseColor`. Each microfacet either reflects (`F`) or
//!   passes its mirrored direction (`1 − F`), so a white pane's layer and
//!   transmission together are exactly GGX's single-scattering albedo
//!   (≤ 1), the pair is reciprocal, and as roughness goes to zero `l′`
//!   goes to the mirror direction and `l` to `−v`: the smooth pane's
//!   straight pass-through, which stays an exact delta
//!   ([`BsdfSample::pass_through`]).
//!
//! `F` is the exact unpolarised Fresnel term of `ior` (as for the solid
//! [`Bsdf::Dielectric`](crate::Bsdf::Dielectric)), not Schlick's: with it a
//! pane of ior 1 reflects nothing at any angle, so a clear smooth pane of
//! ior 1 is invisible (a rough one still blurs: the extension's lobe does
//! not depend on the ior). Only a smooth pane passes light straight
//! through, so only there do shadow rays pass, with the closed-form
//! transmittance `t · (1 − F(|cos θ|)) · tint` that the sampled lobe
//! carries in expectation; a rough pane scatters what it transmits, which
//! light sampling at the pane itself finds.
//!
//! Sampling picks the transmission, the diffuse base or the layer by
//! their albedos' luminance at `cos θo` (`t (1 − F) tint`, `(1 − t)(1 −
//! F) tint`, `F`), then a visible normal (Heitz 2018) or a cosine
//! direction; the pdf is that mixture, so a sampled weight is exactly
//! `f · |cos| / pdf`.
//!
//! Directions are in the local shading frame, `z` on the side of `wo`.

use crate::bsdf::{BsdfSample, fresnel_dielectric};
use crate::microfacet::TrowbridgeReitz;
use crate::spectrum::luminance;
use glam::{Vec2, Vec3};
use sl_geometry::sampling::{cosine_hemisphere_pdf, sample_cosine_hemisphere};
use std::f32::consts::FRAC_1_PI;

/// A thin wall's parameters at one point.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ThinDielectric {
    /// Index of refraction of the wall's material (`KHR_materials_ior`).
    pub ior: f32,
    /// glTF's base colour: the colour of the transmitted light and the
    /// albedo of the diffuse base.
    pub tint: Vec3,
    /// The microfacets of the layer and of the transmission; `None`: a
    /// smooth pane (a delta mirror and a straight pass-through).
    pub distribution: Option<TrowbridgeReitz>,
    /// `transmissionFactor` in [0, 1]: the share of the light under the
    /// layer that is transmitted; the rest is the diffuse base.
    pub transmission: f32,
}

/// `w` mirrored through the surface plane.
#[inline]
fn mirror(w: Vec3) -> Vec3 {
    Vec3::new(w.x, w.y, -w.z)
}

/// The chances of sampling each lobe for one `wo`; the layer's is the rest.
#[derive(Clone, Copy, Debug)]
struct LobeChoice {
    /// The transmission (the pass-through when smooth).
    transmission: f32,
    /// The diffuse base.
    diffuse: f32,
}

impl LobeChoice {
    /// The layer's chance.
    #[inline]
    fn layer(&self) -> f32 {
        1.0 - self.transmission - self.diffuse
    }
}

impl ThinDielectric {
    /// Fresnel reflectance at `|cos θ| = cos` to the wall's normal.
    #[inline]
    fn fresnel(&self, cos: f32) -> f32 {
        fresnel_dielectric(cos.abs(), self.ior)
    }

    /// What a smooth pane passes straight through at `|cos θ| = cos`:
    /// `t · (1 − F) · tint` (a rough pane's transmission integrates to
    /// about this, spread around the straight direction).
    #[inline]
    pub fn transmittance(&self, cos: f32) -> Vec3 {
        self.tint * ((1.0 - self.fresnel(cos)) * self.transmission)
    }

    /// True for a smooth pane that transmits: its transmission is the
    /// straight pass-through ([`BsdfSample::pass_through`]).
    #[inline]
    pub fn passes_straight(&self) -> bool {
        self.distribution.is_none() && self.transmission > 0.0
    }

    /// True when every lobe is a delta: a smooth pane without a diffuse base.
    #[inline]
    pub fn is_specular(&self) -> bool {
        self.distribution.is_none() && self.transmission >= 1.0
    }

    /// The lobe chances for `wo` (`cos = wo.z`): each lobe's albedo
    /// luminance at `cos θo` over their sum; `None` when the wall neither
    /// reflects nor transmits (a black tint at ior 1).
    #[inline]
    fn lobe_choice(&self, cos: f32) -> Option<LobeChoice> {
        let (t, r) = (luminance(self.transmittance(cos)), self.fresnel(cos));
        let d = luminance(self.tint) * ((1.0 - r) * (1.0 - self.transmission));
        let total = t + r + d;
        (total > 0.0).then(|| LobeChoice {
            transmission: t / total,
            diffuse: d / total,
        })
    }

    /// The layer's GGX term at the half vector of `wo` and `wl` (both
    /// above): `(F(wo·h), D(h) · G2 / (4 cosθo cosθl))`.
    #[inline]
    fn microfacet_terms(&self, tr: &TrowbridgeReitz, wo: Vec3, wl: Vec3) -> (f32, f32) {
        let wm = (wo + wl).normalize();
        let s = tr.d(wm) * tr.g2(wo, wl) / (4.0 * wo.z * wl.z);
        (self.fresnel(wo.dot(wm)), s)
    }

    /// `f(wo, wi)` of the non-delta lobes: the rough layer and the diffuse
    /// base for `wi` above, the rough transmission for `wi` below; zero
    /// for `wo` below the surface.
    pub fn eval(&self, wo: Vec3, wi: Vec3) -> Vec3 {
        if wo.z <= 0.0 || wi.z == 0.0 {
            return Vec3::ZERO;
        }
        if wi.z < 0.0 {
            let Some(tr) = self.distribution else {
                return Vec3::ZERO;
            };
            let (f, s) = self.microfacet_terms(&tr, wo, mirror(wi));
            return self.tint * ((1.0 - f) * self.transmission * s);
        }
        let diffuse = |f: f32| self.tint * ((1.0 - self.transmission) * (1.0 - f) * FRAC_1_PI);
        match self.distribution {
            Some(tr) => {
                let (f, s) = self.microfacet_terms(&tr, wo, wi);
                Vec3::splat(f * s) + diffuse(f)
            }
            None if self.transmission < 1.0 => diffuse(self.fresnel((wo + wi).normalize().dot(wo))),
            None => Vec3::ZERO,
        }
    }

    /// The solid-angle pdf of a non-delta `wi` ([`ThinDielectric::sample`]).
    pub fn pdf(&self, wo: Vec3, wi: Vec3) -> f32 {
        if wo.z <= 0.0 || wi.z == 0.0 {
            return 0.0;
        }
        let Some(p) = self.lobe_choice(wo.z) else {
            return 0.0;
        };
        if wi.z < 0.0 {
            return self
                .distribution
                .map_or(0.0, |tr| p.transmission * tr.reflection_pdf(wo, mirror(wi)));
        }
        let layer = self
            .distribution
            .map_or(0.0, |tr| p.layer() * tr.reflection_pdf(wo, wi));
        if p.diffuse > 0.0 {
            layer + p.diffuse * cosine_hemisphere_pdf(wi.z)
        } else {
            layer
        }
    }

    /// Picks a lobe (`uc`) and a direction in it (`u`: the microfacet of
    /// a rough one, the cosine direction of the diffuse base), `wi` in the
    /// local frame (`−wo` for the pass-through); `None` where the sample
    /// carries nothing.
    pub(crate) fn sample(&self, wo: Vec3, u: Vec2, uc: f32) -> Option<BsdfSample> {
        if wo.z <= 0.0 {
            return None;
        }
        let p = self.lobe_choice(wo.z)?;
        let transmit = uc < p.transmission;
        let wi = if transmit || uc >= p.transmission + p.diffuse {
            let Some(tr) = self.distribution else {
                return Some(if transmit {
                    BsdfSample {
                        wi: -wo,
                        weight: self.transmittance(wo.z) / p.transmission,
                        pdf: p.transmission,
                        specular: true,
                        pass_through: true,
                        radiance_scale: 1.0,
                    }
                } else {
                    BsdfSample::delta(
                        Vec3::new(-wo.x, -wo.y, wo.z),
                        Vec3::splat(self.fresnel(wo.z) / p.layer()),
                        p.layer(),
                    )
                });
            };
            let wm = tr.sample_visible_normal(wo, u);
            let wr = -wo + wm * (2.0 * wo.dot(wm));
            if wr.z <= 0.0 {
                return None;
            }
            if transmit { mirror(wr) } else { wr }
        } else {
            sample_cosine_hemisphere(u)
        };
        let pdf = self.pdf(wo, wi);
        if pdf <= 0.0 {
            return None;
        }
        Some(BsdfSample::scattered(wi, self.eval(wo, wi) * (wi.z.abs() / pdf), pdf))
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::bsdf::tests::uf;
    use crate::bsdf::{Bsdf, TransportMode};
    use crate::microfacet::ALPHA_MIN;
    use rand_pcg::Pcg32;
    use sl_testkit::chi2::{DirectionBins, check_direction_sampler, sphere_integral};

    /// A pane of `ior`, `tint` and transmission factor `t`, rough with
    /// `roughness` (`alpha = roughness²`) or smooth.
    fn wall(ior: f32, tint: Vec3, roughness: Option<f32>, t: f32) -> Bsdf {
        Bsdf::ThinDielectric(ThinDielectric {
            ior,
            tint,
            distribution: roughness.map(|r| TrowbridgeReitz { alpha: r * r }),
            transmission: t,
        })
    }

    fn dir(theta: f32, phi: f32) -> Vec3 {
        Vec3::new(theta.sin() * phi.cos(), theta.sin() * phi.sin(), theta.cos())
    }

    const N: Vec3 = Vec3::Z;
    /// Angles of view, the last two grazing (80° and 87°).
    const THETAS: [f32; 4] = [0.0, 0.8, 1.4, 1.52];
    /// The issue's roughnesses.
    const ROUGHNESS: [f32; 4] = [0.05, 0.3, 0.7, 1.0];
    const TINT: Vec3 = Vec3::new(0.8, 0.6, 0.4);

    fn sample(b: &Bsdf, wo: Vec3, rng: &mut Pcg32) -> Option<BsdfSample> {
        let u = Vec2::new(uf(rng), uf(rng));
        b.sample(wo, N, N, u, uf(rng), TransportMode::Radiance)
    }

    /// χ² of the sampled directions that pass `keep`, in `bins`, against
    /// the pdf (the others are the missing mass).
    fn check_directions(
        b: &Bsdf,
        wo: Vec3,
        bins: &DirectionBins,
        keep: impl Fn(&BsdfSample) -> bool,
        rng: &mut Pcg32,
    ) -> Result<(), sl_testkit::chi2::Chi2Failure> {
        let sampled = |_| sample(b, wo, rng).filter(&keep).map(|s| s.wi);
        check_direction_sampler(bins, sampled, |wi| b.pdf(wo, wi, N, N), 200_000)
    }

    /// A mean of `n` terms and its standard error, from their sum and sum
    /// of squares.
    fn mean_and_error(s: f64, s2: f64, n: usize) -> (f64, f64) {
        let mean = s / n as f64;
        (mean, ((s2 / n as f64 - mean * mean).max(0.0) / n as f64).sqrt())
    }

    /// Mean sampled weight of the red channel (the directional albedo, all
    /// lobes together) and the part carried by samples passing `keep`,
    /// each with its standard error.
    fn albedo(
        b: &Bsdf,
        wo: Vec3,
        n: usize,
        rng: &mut Pcg32,
        keep: impl Fn(&BsdfSample) -> bool,
    ) -> ((f64, f64), (f64, f64)) {
        let (mut s, mut s2, mut part, mut part2) = (0.0, 0.0, 0.0, 0.0);
        for _ in 0..n {
            let Some(bs) = sample(b, wo, rng) else { continue };
            let w = bs.weight.x as f64;
            s += w;
            s2 += w * w;
            if keep(&bs) {
                part += w;
                part2 += w * w;
            }
        }
        (mean_and_error(s, s2, n), mean_and_error(part, part2, n))
    }

    /// `∫ f(wo, wi) |cos θi| dwi` of the non-delta lobes by quadrature,
    /// over the half vectors of the reflected and of the mirrored
    /// transmitted directions (rings crowded where a narrow lobe lies).
    fn quadrature_albedo(b: &Bsdf, wo: Vec3) -> f64 {
        let over_h = |h: Vec3, below: bool| {
            let (c, wr) = (wo.dot(h), crate::reflect(wo, h));
            if c <= 0.0 || wr.z <= 0.0 {
                return 0.0;
            }
            let wi = if below { mirror(wr) } else { wr };
            (b.eval(wo, wi, N, N).x * wi.z.abs()) as f64 * 4.0 * c as f64
        };
        sphere_integral(N, |h| over_h(h, false), 8000, 32) + sphere_integral(N, |h| over_h(h, true), 8000, 32)
    }

    #[test]
    fn smooth_wall_splits_by_fresnel_and_conserves_energy() {
        let mut rng = Pcg32::new(3, 5);
        for theta in THETAS {
            let wo = dir(theta, 0.3);
            let b = wall(1.5, Vec3::ONE, None, 1.0);
            let ((mean, sigma), (through, _)) = albedo(&b, wo, 20_000, &mut rng, |s| s.pass_through);
            // White tint: F + (1 − F) = 1, every sample weighs exactly 1.
            assert!((mean - 1.0).abs() < 1e-5 && sigma < 1e-6, "θ {theta}: {mean} ± {sigma}");
            let t = 1.0 - fresnel_dielectric(wo.z, 1.5) as f64;
            assert!(
                (through - t).abs() < 4.0 * (t * (1.0 - t) / 20_000.0).sqrt() + 1e-9,
                "θ {theta}"
            );
            // The pass-through goes on unbent, the reflection is the mirror's.
            let s = b.sample(wo, N, N, Vec2::ZERO, 0.0, TransportMode::Radiance).unwrap();
            assert!(s.pass_through && s.specular && (s.wi + wo).length() < 1e-6);
            let shadow = b.pass_through_transmittance(-wo, N);
            assert!(
                (shadow - Vec3::splat(t as f32)).abs().max_element() < 1e-6,
                "{shadow} vs {t}"
            );
            let r = b
                .sample(wo, N, N, Vec2::ZERO, 0.99999, TransportMode::Radiance)
                .unwrap();
            assert!(!r.pass_through && (r.wi - crate::reflect(wo, N)).length() < 1e-5);
        }
        // A tint scales the transmission only; ior 1 transmits all of it.
        let b = wall(1.0, Vec3::new(0.9, 0.5, 0.1), None, 1.0);
        let s = b
            .sample(dir(1.3, 0.0), N, N, Vec2::ZERO, 0.7, TransportMode::Radiance)
            .unwrap();
        assert!(s.pass_through && (s.weight - Vec3::new(0.9, 0.5, 0.1)).abs().max_element() < 1e-6);
        assert_eq!(
            b.eval(dir(0.5, 0.0), dir(0.5, std::f32::consts::PI), N, N),
            Vec3::ZERO,
            "a delta lobe only"
        );
        assert!(b.is_specular() && b.has_pass_through() && !b.is_diffuse());
        // Opaque BSDFs stop a shadow ray.
        assert_eq!(
            Bsdf::Lambertian { albedo: Vec3::ONE }.pass_through_transmittance(N, N),
            Vec3::ZERO
        );
        assert_eq!(
            Bsdf::Dielectric { ior: 1.0 }.pass_through_transmittance(N, N),
            Vec3::ZERO
        );
    }

    #[test]
    fn partial_transmission_mixes_the_pass_through_with_a_diffuse_base() {
        // KHR_materials_transmission: under the Fresnel layer, t of the
        // light passes (straight, the pane being smooth) and 1 − t is the
        // diffuse base. Each lobe's expectation, sampled, is its closed
        // form: the mirror F, the pass-through t (1 − F) tint (what shadow
        // rays carry), the diffuse base its quadrature.
        let mut rng = Pcg32::new(13, 1);
        for t in [0.25f32, 0.5, 0.9] {
            let b = wall(1.5, TINT, None, t);
            assert!(!b.is_specular() && b.has_pass_through() && !b.is_diffuse());
            for theta in THETAS {
                let wo = dir(theta, 0.2);
                let n = 100_000;
                let ((mean, sigma), (through, sigma_t)) = albedo(&b, wo, n, &mut rng, |s| s.pass_through);
                let (_, (mirrored, sigma_r)) = albedo(&b, wo, n, &mut rng, |s| s.specular && !s.pass_through);
                let f = fresnel_dielectric(wo.z, 1.5) as f64;
                let pass = b.pass_through_transmittance(wo, N).x as f64;
                let expect_pass = f64::from(t) * (1.0 - f) * f64::from(TINT.x);
                let diffuse = quadrature_albedo(&b, wo);
                let why = format!("t {t}, θ {theta}: albedo {mean} ± {sigma}, through {through}, mirror {mirrored}");
                assert!((pass - expect_pass).abs() < 1e-6, "{why}: shadow rays carry {pass}");
                assert!((through - expect_pass).abs() < 5.0 * sigma_t + 1e-4, "{why}");
                assert!((mirrored - f).abs() < 5.0 * sigma_r + 1e-4, "{why}");
                assert!(
                    (mean - (f + expect_pass + diffuse)).abs() < 5.0 * sigma + 2e-3,
                    "{why}: diffuse {diffuse}"
                );
                // White furnace per lobe: the diffuse base reflects at most
                // (1 − t) of what arrives (tint ≤ 1), the pass-through at
                // most t. Their sum with the layer, glTF's Fresnel mix, is
                // bounded by 1 only away from grazing: the base's weight
                // 1 − F(v·h) is as small as the layer's 1 − F(cos θo) only
                // around the mirror direction (as for the metallic-roughness
                // BSDF's coat over diffuse).
                assert!(diffuse <= f64::from(1.0 - t) * f64::from(TINT.x) + 1e-3, "{why}");
                assert!(expect_pass <= f64::from(t), "{why}");
                if theta <= 0.8 {
                    assert!(mean <= 1.0 + 5.0 * sigma, "{why}");
                }
                // The base's directions are its cosine lobe, by χ².
                let bins = DirectionBins::new(N, std::f32::consts::FRAC_PI_2, 8, 16);
                let r = check_directions(&b, wo, &bins, |s| !s.specular, &mut rng);
                assert!(r.is_ok(), "{why}: {}", r.unwrap_err());
            }
        }
    }

    #[test]
    fn rough_wall_weights_match_eval_and_both_lobes_are_sampled_by_their_pdf() {
        let mut rng = Pcg32::new(11, 2);
        for r in ROUGHNESS {
            for t in [1.0, 0.5] {
                let b = wall(1.5, TINT, Some(r), t);
                assert!(!b.is_specular() && !b.has_pass_through());
                assert_eq!(b.pass_through_transmittance(N, N), Vec3::ZERO, "a rough pane scatters");
                for theta in THETAS {
                    let wo = dir(theta, 1.0);
                    let why = format!("roughness {r}, t {t}, θ {theta}");
                    for _ in 0..2000 {
                        let Some(s) = sample(&b, wo, &mut rng) else { continue };
                        assert!(!s.specular && !s.pass_through && s.radiance_scale == 1.0, "{why}");
                        let pdf = b.pdf(wo, s.wi, N, N);
                        assert!((pdf - s.pdf).abs() <= 1e-4 * pdf, "{why}: {pdf} vs {}", s.pdf);
                        let expect = b.eval(wo, s.wi, N, N) * s.wi.z.abs() / pdf;
                        assert!(
                            (expect - s.weight).abs().max_element() <= 1e-3 * expect.max_element().max(1e-3),
                            "{why}: {expect} vs {}",
                            s.weight
                        );
                    }
                    // χ² of the half vectors of the reflected directions and of
                    // the mirrored transmitted ones, each against pdf · 4 |wo·h|
                    // (the other lobe is the missing mass).
                    let bins = DirectionBins::new(N, (8.0 * r * r).clamp(0.01, 3.2), 10, 20);
                    for below in [false, true] {
                        let side = |wi: Vec3| (wi.z < 0.0) == below;
                        let result = check_direction_sampler(
                            &bins,
                            |_| {
                                let s = sample(&b, wo, &mut rng).filter(|s| side(s.wi))?;
                                Some((wo + if below { mirror(s.wi) } else { s.wi }).normalize())
                            },
                            |h| {
                                let (c, wr) = (wo.dot(h), crate::reflect(wo, h));
                                let wi = if below { mirror(wr) } else { wr };
                                if c <= 0.0 || wr.z <= 0.0 {
                                    0.0
                                } else {
                                    b.pdf(wo, wi, N, N) * 4.0 * c
                                }
                            },
                            100_000,
                        );
                        assert!(result.is_ok(), "{why}, below {below}: {}", result.unwrap_err());
                    }
                    // Over the whole sphere, where the bins resolve the lobes.
                    if r >= 0.7 {
                        let bins = DirectionBins::new(N, std::f32::consts::PI, 10, 20);
                        let result = check_directions(&b, wo, &bins, |_| true, &mut rng);
                        assert!(result.is_ok(), "{why}, sphere: {}", result.unwrap_err());
                    }
                }
            }
        }
    }

    #[test]
    fn rough_wall_is_reciprocal_across_the_pane() {
        let mut rng = Pcg32::new(14, 3);
        for r in ROUGHNESS {
            let b = wall(1.5, TINT, Some(r), 0.6);
            for _ in 0..1000 {
                let a = dir(uf(&mut rng) * 1.55, uf(&mut rng) * std::f32::consts::TAU);
                // The other direction on either side.
                let c = dir(uf(&mut rng) * 3.1, uf(&mut rng) * std::f32::consts::TAU);
                let (f1, f2) = (b.eval(a, c, N, N), b.eval(c, a, N, N));
                assert!(
                    (f1 - f2).abs().max_element() <= 1e-4 * f1.max_element().max(1e-6),
                    "roughness {r}: {a} → {c}: {f1} vs {f2}"
                );
            }
        }
    }

    #[test]
    fn white_furnace_of_the_rough_wall() {
        // A white, fully transmissive pane: each microfacet reflects F and
        // passes 1 − F of what it receives, so the albedo is GGX's single
        // scattering albedo — ≤ 1, ≈ 1 when smooth, the loss growing with
        // roughness (printed) — and sampling and quadrature agree on it.
        let mut rng = Pcg32::new(12, 7);
        let mut table = String::new();
        for r in ROUGHNESS {
            let b = wall(1.5, Vec3::ONE, Some(r), 1.0);
            for theta in THETAS {
                let wo = dir(theta, 0.0);
                let ((mean, sigma), (through, _)) = albedo(&b, wo, 100_000, &mut rng, |s| s.wi.z < 0.0);
                let q = quadrature_albedo(&b, wo);
                table += &format!(
                    "roughness {r}, θo {theta}: albedo {q:.4} (sampled {mean:.4} ± {sigma:.4}, transmitted {through:.4})\n"
                );
                assert!(q <= 1.0 + 1e-3 && mean <= 1.0 + 4.0 * sigma + 1e-4, "{table}");
                assert!((q - mean).abs() < 4.0 * sigma + 2e-3, "{table}");
                if r <= 0.05 && theta < 1.5 {
                    assert!(mean > 0.995, "{table}");
                }
            }
        }
        println!("{table}");
    }

    #[test]
    fn the_smooth_limit_of_the_rough_transmission_is_the_straight_pass_through() {
        // At the smallest alpha the transmitted directions gather round
        // −wo and carry what the smooth pane passes straight through.
        let smooth = wall(1.5, TINT, None, 1.0);
        let rough = wall(1.5, TINT, Some(ALPHA_MIN.sqrt()), 1.0);
        let mut rng = Pcg32::new(15, 6);
        for theta in [0.0f32, 0.7, 1.2] {
            let wo = dir(theta, 0.4);
            let (mut near, mut sum, mut n) = (0, Vec3::ZERO, 0);
            let trials = 20_000;
            for _ in 0..trials {
                let Some(s) = sample(&rough, wo, &mut rng) else {
                    continue;
                };
                if s.wi.z < 0.0 {
                    n += 1;
                    near += (s.wi.dot(-wo) > 0.02f32.cos()) as u32;
                    sum += s.weight;
                }
            }
            let passed = sum / trials as f32;
            let straight = smooth.pass_through_transmittance(wo, N);
            assert!(
                near as f32 >= 0.97 * n as f32,
                "θ {theta}: {near} of {n} within 0.02 rad"
            );
            assert!(
                (passed - straight).abs().max_element() < 0.01,
                "θ {theta}: {passed} vs {straight}"
            );
        }
    }
}
