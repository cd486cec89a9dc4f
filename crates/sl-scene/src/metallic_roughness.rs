//! The glTF 2.0 metallic-roughness BSDF (glTF spec, Appendix B) for a
//! rough surface (`alpha ≥ ALPHA_MIN`; smoother ones are delta lobes:
//! [`Bsdf::Mirror`](crate::Bsdf::Mirror)):
//!
//! ```text
//! metal      = F_m · S,            F_m = Schlick(F0 = baseColor, |v·h|)
//! dielectric = (1 − w·max(F_d)) · baseColor/π + w · F_d · S,
//!                                  F_d = Schlick(F0 = ((ior−1)/(ior+1))² · specularColor, |v·h|)
//! f          = mix(dielectric, metal, metallic)
//! S          = D(h) · G2(v, l) / (4 |n·v| |n·l|)   (Trowbridge-Reitz, height-correlated Smith)
//! ```
//!
//! with `w` = `KHR_materials_specular`'s `specularFactor` (1 without it).
//! `f` is reciprocal (`|v·h| = |l·h|`) and reflects only (transmission is
//! a separate material). Sampling picks the specular lobe (visible normals,
//! Heitz 2018) with probability `P_s = lum(spec) / (lum(spec) + lum(diff))`,
//! the lobes' Fresnel weights evaluated at `|v·h| = cosθo` (which depends
//! on `wo` only), and the cosine-weighted diffuse lobe otherwise; its pdf
//! is that mixture, so sampled weights are exactly `f·cos/pdf` and MIS sees
//! one strategy. Directions are in the local shading frame (`z` = normal,
//! both `wo` and `wi` above it).

use crate::microfacet::TrowbridgeReitz;
use crate::spectrum::luminance;
use glam::{Vec2, Vec3};
use sl_geometry::sampling::{cosine_hemisphere_pdf, sample_cosine_hemisphere};
use std::f32::consts::FRAC_1_PI;

/// The glTF metallic-roughness BSDF with its parameters at one point.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct MetallicRoughness {
    /// Base colour: the metal's F0 and the dielectric's diffuse albedo.
    pub base_color: Vec3,
    /// `metallicFactor` in [0, 1]: mix weight of the metal BRDF.
    pub metallic: f32,
    /// The microfacet distribution (`alpha = roughness²`, ≥ `ALPHA_MIN`).
    pub distribution: TrowbridgeReitz,
    /// Normal-incidence reflectance of the dielectric layer,
    /// `min(((ior − 1)/(ior + 1))² · specularColorFactor, 1)`.
    pub dielectric_f0: Vec3,
    /// `specularFactor` (`KHR_materials_specular`): the dielectric
    /// specular layer's strength; 1 without the extension.
    pub specular_weight: f32,
}

/// Schlick's Fresnel, `F0 + (1 − F0)(1 − cosθ)⁵`, with `F90 = 1` as glTF's
/// Appendix B writes it.
#[inline]
pub fn fresnel_schlick(f0: Vec3, cos: f32) -> Vec3 {
    let m = (1.0 - cos).clamp(0.0, 1.0);
    let m2 = m * m;
    f0 + (Vec3::ONE - f0) * (m2 * m2 * m)
}

impl MetallicRoughness {
    /// The lobes' factors at `|v·h| = cos`: the diffuse BRDF (`·/π`
    /// included) and the colour that multiplies the specular term `S`.
    #[inline]
    fn fresnel_mix(&self, cos: f32) -> (Vec3, Vec3) {
        let m = self.metallic;
        let f_d = fresnel_schlick(self.dielectric_f0, cos);
        let f_m = fresnel_schlick(self.base_color, cos);
        let diffuse = self.base_color * ((1.0 - m) * (1.0 - self.specular_weight * f_d.max_element()) * FRAC_1_PI);
        let specular = f_d * ((1.0 - m) * self.specular_weight) + f_m * m;
        (diffuse, specular)
    }

    /// The chance of sampling the specular lobe for this `wo`.
    #[inline]
    pub fn specular_probability(&self, wo: Vec3) -> f32 {
        let (diffuse, specular) = self.fresnel_mix(wo.z);
        let (d, s) = (luminance(diffuse) * std::f32::consts::PI, luminance(specular));
        if s + d > 0.0 { s / (s + d) } else { 1.0 }
    }

    /// `f(wo, wi)`; zero unless both lie above the surface.
    pub fn eval(&self, wo: Vec3, wi: Vec3) -> Vec3 {
        if wo.z <= 0.0 || wi.z <= 0.0 {
            return Vec3::ZERO;
        }
        let wm = (wo + wi).normalize();
        let (diffuse, specular) = self.fresnel_mix(wo.dot(wm).abs());
        let tr = &self.distribution;
        diffuse + specular * (tr.d(wm) * tr.g2(wo, wi) / (4.0 * wo.z * wi.z))
    }

    /// The solid-angle pdf of [`MetallicRoughness::sample`]: the mixture.
    pub fn pdf(&self, wo: Vec3, wi: Vec3) -> f32 {
        if wo.z <= 0.0 || wi.z <= 0.0 {
            return 0.0;
        }
        let p = self.specular_probability(wo);
        p * self.distribution.reflection_pdf(wo, wi) + (1.0 - p) * cosine_hemisphere_pdf(wi.z)
    }

    /// A direction `wi` for `wo` (`u` for the direction, `uc` for the lobe);
    /// `None` when the reflected direction falls below the surface (the
    /// energy single scattering loses).
    pub fn sample(&self, wo: Vec3, u: Vec2, uc: f32) -> Option<Vec3> {
        if wo.z <= 0.0 {
            return None;
        }
        let wi = if uc < self.specular_probability(wo) {
            let wm = self.distribution.sample_visible_normal(wo, u);
            -wo + wm * (2.0 * wo.dot(wm))
        } else {
            sample_cosine_hemisphere(u)
        };
        (wi.z > 0.0).then_some(wi)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::bsdf::{Bsdf, TransportMode, reflect};
    use crate::material::MaterialKind;
    use crate::{Material, microfacet::ALPHA_MIN};
    use rand_pcg::Pcg32;
    use rand_pcg::rand_core::Rng;
    use sl_testkit::chi2::{DirectionBins, check_direction_sampler, sphere_integral};

    fn uf(r: &mut Pcg32) -> f32 {
        (r.next_u32() >> 8) as f32 / (1u32 << 24) as f32
    }

    /// The BSDF an imported material with these factors gives.
    fn glossy(base: Vec3, metallic: f32, roughness: f32, specular: f32, specular_color: Vec3) -> Bsdf {
        let kind = MaterialKind::MetallicRoughness {
            metallic,
            roughness,
            ior: 1.5,
            specular,
            specular_color,
        };
        Material::lambertian("m", base).with_kind(kind).bsdf(base)
    }

    fn white_metal(roughness: f32) -> Bsdf {
        glossy(Vec3::ONE, 1.0, roughness, 1.0, Vec3::ONE)
    }

    fn plastic(roughness: f32) -> Bsdf {
        glossy(Vec3::new(0.8, 0.5, 0.2), 0.0, roughness, 1.0, Vec3::ONE)
    }

    /// The materials every test runs on: white metal, plastic, a coloured
    /// half-metal with KHR_materials_specular factors.
    fn cases() -> Vec<(&'static str, Bsdf)> {
        let mut v = Vec::new();
        for r in [0.05, 0.3, 0.7, 1.0] {
            v.push(("white metal", white_metal(r)));
            v.push(("plastic", plastic(r)));
        }
        v.push((
            "half metal",
            glossy(Vec3::new(0.9, 0.6, 0.3), 0.5, 0.4, 0.6, Vec3::new(1.0, 0.5, 2.0)),
        ));
        v
    }

    fn dir(theta: f32, phi: f32) -> Vec3 {
        Vec3::new(theta.sin() * phi.cos(), theta.sin() * phi.sin(), theta.cos())
    }

    const N: Vec3 = Vec3::Z;
    /// Incident angles, the last two grazing (80° and 87°).
    const THETAS: [f32; 4] = [0.0, 0.8, 1.4, 1.52];

    fn sample(b: &Bsdf, wo: Vec3, rng: &mut Pcg32) -> Option<crate::BsdfSample> {
        let u = Vec2::new(uf(rng), uf(rng));
        b.sample(wo, N, N, u, uf(rng), TransportMode::Radiance)
    }

    fn alpha(b: &Bsdf) -> f32 {
        match b {
            Bsdf::MetallicRoughness(mr) => mr.distribution.alpha,
            _ => unreachable!(),
        }
    }

    /// The density of the half vector `h` of sampled directions:
    /// `pdf(wi) · 4 |wo·h|` with `wi = reflect(wo, h)`, for `wo·h > 0`
    /// (each `wi` has one such `h`).
    fn half_vector_density(b: &Bsdf, wo: Vec3, h: Vec3) -> f32 {
        let c = wo.dot(h);
        if c <= 0.0 {
            0.0
        } else {
            b.pdf(wo, reflect(wo, h), N, N) * 4.0 * c
        }
    }

    /// `∫ g(wi) dwi` over the sphere, integrated over the half vectors
    /// (rings crowded around the normal, where a narrow lobe's half vectors
    /// lie at any angle of view).
    fn direction_integral(wo: Vec3, g: impl Fn(Vec3) -> f64) -> f64 {
        let over_h = |h: Vec3| {
            let c = wo.dot(h);
            if c <= 0.0 {
                0.0
            } else {
                g(reflect(wo, h)) * 4.0 * c as f64
            }
        };
        sphere_integral(N, over_h, 8000, 32)
    }

    #[test]
    fn sampled_weight_is_eval_times_cos_over_pdf() {
        let mut rng = Pcg32::new(5, 9);
        for (name, b) in cases() {
            for theta in THETAS {
                let wo = dir(theta, 0.4);
                for _ in 0..2000 {
                    let Some(s) = sample(&b, wo, &mut rng) else { continue };
                    assert!(!s.specular && s.wi.z > 0.0);
                    let pdf = b.pdf(wo, s.wi, N, N);
                    assert!((pdf - s.pdf).abs() <= 1e-4 * pdf, "{name}: pdf {pdf} vs {}", s.pdf);
                    let expect = b.eval(wo, s.wi, N, N) * s.wi.z / pdf;
                    let err = (expect - s.weight).abs().max_element() / expect.max_element().max(1e-3);
                    assert!(err < 1e-3, "{name} θ {theta}: {expect} vs {}", s.weight);
                }
            }
        }
    }

    #[test]
    fn reciprocal() {
        let mut rng = Pcg32::new(6, 1);
        for (name, b) in cases() {
            for _ in 0..500 {
                let a = dir(uf(&mut rng) * 1.55, uf(&mut rng) * std::f32::consts::TAU);
                let c = dir(uf(&mut rng) * 1.55, uf(&mut rng) * std::f32::consts::TAU);
                let (f1, f2) = (b.eval(a, c, N, N), b.eval(c, a, N, N));
                assert!(
                    (f1 - f2).abs().max_element() <= 1e-4 * f1.max_element(),
                    "{name}: {f1} vs {f2}"
                );
            }
        }
    }

    #[test]
    fn pdf_integrates_to_at_most_one() {
        for (name, b) in cases() {
            for theta in THETAS {
                let wo = dir(theta, 0.0);
                let pdf = |wi: Vec3| b.pdf(wo, wi, N, N) as f64;
                let mass = direction_integral(wo, pdf);
                assert!(mass <= 1.0 + 2e-3, "{name}, α {}, θ {theta}: ∫pdf = {mass}", alpha(&b));
                // At normal incidence only the lobe's tail below the horizon
                // is lost; for α ≤ 0.09 that is well under 1 %.
                if theta == 0.0 && alpha(&b) <= 0.1 {
                    assert!(mass > 0.99, "{name}, α {}: ∫pdf = {mass}", alpha(&b));
                }
            }
        }
    }

    #[test]
    fn sampling_matches_the_pdf_by_chi_square() {
        let mut rng = Pcg32::new(7, 3);
        for (name, b) in cases() {
            for theta in THETAS {
                let wo = dir(theta, 1.0);
                // The half vectors, in a cone a few lobe widths wide around
                // the normal (where a narrow lobe is round at any angle of
                // view), with the density pdf(wi) |dwi/dh| = pdf · 4 wo·h.
                let half_vectors = DirectionBins::new(N, (8.0 * alpha(&b)).clamp(0.01, 3.2), 10, 20);
                let r = check_direction_sampler(
                    &half_vectors,
                    |_| sample(&b, wo, &mut rng).map(|s| (wo + s.wi).normalize()),
                    |h| half_vector_density(&b, wo, h),
                    200_000,
                );
                assert!(
                    r.is_ok(),
                    "{name}, α {}, θ {theta}, half vectors: {}",
                    alpha(&b),
                    r.unwrap_err()
                );
                // The directions over the whole sphere, where the bins
                // resolve the specular lobe.
                if alpha(&b) >= 0.4 {
                    let r = check_direction_sampler(
                        &DirectionBins::new(N, std::f32::consts::PI, 10, 20),
                        |_| sample(&b, wo, &mut rng).map(|s| s.wi),
                        |wi| b.pdf(wo, wi, N, N),
                        200_000,
                    );
                    assert!(r.is_ok(), "{name}, α {}, θ {theta}: {}", alpha(&b), r.unwrap_err());
                }
            }
        }
    }

    /// Directional albedo `∫ f cosθi dωi` by quadrature and by sampling
    /// (mean weight, failed samples counting 0) with its standard error.
    fn albedo(b: &Bsdf, wo: Vec3, n: usize, rng: &mut Pcg32) -> (f64, f64, f64) {
        let f = |wi: Vec3| (b.eval(wo, wi, N, N).x * wi.z.max(0.0)) as f64;
        let quadrature = direction_integral(wo, f);
        let (mut s, mut s2) = (0.0, 0.0);
        for _ in 0..n {
            let w = sample(b, wo, rng).map_or(0.0, |s| s.weight.x as f64);
            s += w;
            s2 += w * w;
        }
        let mean = s / n as f64;
        let sigma = ((s2 / n as f64 - mean * mean).max(0.0) / n as f64).sqrt();
        (quadrature, mean, sigma)
    }

    #[test]
    fn white_furnace_energy_of_the_white_metal() {
        // F = 1 everywhere for a white conductor (Schlick with F0 = 1), so
        // the albedo is GGX's single-scattering albedo: ≤ 1, ≈ 1 when
        // smooth, the loss growing with roughness.
        let mut rng = Pcg32::new(8, 8);
        let mut table = String::new();
        for r in [0.05, 0.3, 0.7, 1.0] {
            let b = white_metal(r);
            for theta in THETAS {
                let (q, mean, sigma) = albedo(&b, dir(theta, 0.0), 100_000, &mut rng);
                table += &format!("roughness {r}, θo {theta}: E = {q:.4} (sampled {mean:.4} ± {sigma:.4})\n");
                assert!(q <= 1.0 + 1e-3 && mean <= 1.0 + 1e-4, "{table}");
                assert!((q - mean).abs() < 4.0 * sigma + 2e-3, "{table}");
                if r <= 0.05 && theta < 1.5 {
                    assert!(q > 0.995, "{table}");
                }
            }
        }
        // The loss at normal incidence grows with roughness. At α = 1 more
        // than half is lost: D = 1/π, the visible normals are
        // cosine-distributed and every one beyond 45° reflects below the
        // horizon — half of them — before G2 masks more.
        let e: Vec<f64> = [0.05, 0.3, 0.7, 1.0]
            .iter()
            .map(|&r| albedo(&white_metal(r), N, 10, &mut rng).0)
            .collect();
        assert!(e.windows(2).all(|w| w[1] < w[0]) && e[3] < 0.5, "{e:?}\n{table}");
        println!("{table}");
    }

    #[test]
    fn each_dielectric_lobe_reflects_at_most_what_arrives() {
        // Per lobe: the specular layer alone (black base: no diffuse) and
        // the diffuse layer alone (specularFactor 0: no layer, f = c/π).
        // Their sum, glTF's Fresnel mix, is not bounded by 1 at grazing
        // angles: the diffuse weight 1 − F(v·h) is small only around the
        // mirror direction (printed, not asserted).
        let mut rng = Pcg32::new(9, 2);
        let mut table = String::new();
        for r in [0.05, 0.3, 0.7, 1.0] {
            let layer = glossy(Vec3::ZERO, 0.0, r, 1.0, Vec3::ONE);
            let diffuse = glossy(Vec3::ONE, 0.0, r, 0.0, Vec3::ONE);
            let both = glossy(Vec3::ONE, 0.0, r, 1.0, Vec3::ONE);
            for theta in THETAS {
                let wo = dir(theta, 0.0);
                let (ql, ml, sl) = albedo(&layer, wo, 50_000, &mut rng);
                let (qd, md, sd) = albedo(&diffuse, wo, 20_000, &mut rng);
                let (qb, _, _) = albedo(&both, wo, 10, &mut rng);
                table += &format!("roughness {r}, θo {theta}: layer {ql:.4}, diffuse {qd:.4}, white plastic {qb:.4}\n");
                assert!(
                    (ql - ml).abs() < 4.0 * sl + 2e-3 && (qd - md).abs() < 4.0 * sd + 2e-3,
                    "{table}"
                );
                assert!(ql <= 1.0 + 1e-3 && (qd - 1.0).abs() < 3e-3, "{table}");
                // Schlick at normal incidence: the layer reflects ≈ F0 = 4 %.
                if theta == 0.0 && r <= 0.3 {
                    assert!((ql - 0.04).abs() < 0.01, "{table}");
                }
                if theta <= 0.8 {
                    assert!(qb <= 1.0 + 2e-3, "{table}");
                }
            }
        }
        println!("{table}");
    }

    #[test]
    fn the_smooth_limit_is_the_mirror() {
        // At the smallest alpha a white metal is the white mirror it
        // replaces: every sample near the mirror direction, weight ≈ 1.
        let b = white_metal(ALPHA_MIN.sqrt());
        let wo = dir(0.7, 0.2);
        let mirror = reflect(wo, N);
        let mut rng = Pcg32::new(10, 4);
        let mut near = 0;
        for _ in 0..1000 {
            let s = sample(&b, wo, &mut rng).unwrap();
            near += (s.wi.dot(mirror) > (0.02f32).cos()) as u32;
            assert!((s.weight.x - 1.0).abs() < 0.01, "{}", s.weight);
        }
        // GGX's tail: P(tanθm > 0.01) = α²/(α² + 10⁻⁴) ≈ 1 %.
        assert!(near >= 970, "{near} of 1000 within 0.02 rad of the mirror direction");
    }
}
