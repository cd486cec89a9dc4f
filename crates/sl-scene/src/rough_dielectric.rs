//! The rough dielectric interface (Walter, Marschner, Li, Torrance 2007,
//! "Microfacet Models for Refraction through Rough Surfaces"; pbrt-v4
//! `DielectricBxDF`): a solid of glTF transmission with a volume and
//! roughness > 0. Microfacets of the Trowbridge-Reitz distribution reflect
//! with the exact Fresnel term `F(wo·h)` and refract with `1 − F`:
//!
//! ```text
//! f_r = D(h) G2 F / (4 |cosθo cosθi|),                    h = ±normalize(wo + wi)
//! f_t = D(h) G2 (1 − F) |wi·h| |wo·h| / (|cosθo cosθi| (wi·h + wo·h/η′)²) / η′²,
//!                                                         h = ±normalize(η′ wi + wo)
//! ```
//!
//! with `η′` the relative index on `wo`'s side (η entering, 1/η leaving);
//! the `1/η′²` only for radiance (camera paths), not for importance
//! (photons). Sampling draws a visible normal (Heitz 2018) and picks
//! reflection with probability `F`, refraction otherwise, so the pdf is
//! `D_wo(h) · F / (4 |wo·h|)` or `D_wo(h) · (1 − F) · |wi·h| / (wi·h + wo·h/η′)²`.
//!
//! Directions are in the local shading frame, `z` the outward normal;
//! `wo` may lie on either side.

use crate::bsdf::{TransportMode, fresnel_dielectric};
use crate::microfacet::TrowbridgeReitz;
use glam::{Vec2, Vec3};

/// A rough dielectric interface at one point.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct RoughDielectric {
    /// Index of refraction inside relative to outside.
    pub ior: f32,
    /// The microfacets (`alpha = roughness²`, ≥ `ALPHA_MIN`).
    pub distribution: TrowbridgeReitz,
}

/// `(wo, wi, η′)` seen from `wo`'s side: both flipped through the surface
/// when `wo` is inside, so that `wo.z > 0` and `η′` is the relative index
/// of the side `wo` is not on (D and Λ are even in z).
#[inline]
fn above(wo: Vec3, wi: Vec3, ior: f32) -> (Vec3, Vec3, f32) {
    if wo.z >= 0.0 {
        (wo, wi, ior)
    } else {
        let flip = Vec3::new(1.0, 1.0, -1.0);
        (wo * flip, wi * flip, 1.0 / ior)
    }
}

/// The generalised half vector of `wo` (above) and `wi` for relative index
/// `eta` across the interface, facing up; `None` when undefined or when
/// either direction meets its microfacet from behind.
#[inline]
fn half_vector(wo: Vec3, wi: Vec3, eta: f32) -> Option<(Vec3, bool)> {
    let reflect = wi.z > 0.0;
    let etap = if reflect { 1.0 } else { eta };
    let wm = wi * etap + wo;
    if wi.z == 0.0 || wo.z == 0.0 || wm.length_squared() == 0.0 {
        return None;
    }
    let wm = wm.normalize();
    let wm = if wm.z < 0.0 { -wm } else { wm };
    if wm.dot(wi) * wi.z < 0.0 || wm.dot(wo) * wo.z < 0.0 {
        return None;
    }
    Some((wm, reflect))
}

impl RoughDielectric {
    /// `f(wo, wi)`.
    pub fn eval(&self, wo: Vec3, wi: Vec3, mode: TransportMode) -> Vec3 {
        let (wo, wi, eta) = above(wo, wi, self.ior);
        let Some((wm, reflect)) = half_vector(wo, wi, eta) else {
            return Vec3::ZERO;
        };
        let tr = &self.distribution;
        let f = fresnel_dielectric(wo.dot(wm), eta);
        let dg = tr.d(wm) * tr.g2(wo, wi);
        let value = if reflect {
            dg * f / (4.0 * wo.z * wi.z).abs()
        } else {
            let denom = (wi.dot(wm) + wo.dot(wm) / eta).powi(2) * wi.z * wo.z;
            let ft = dg * (1.0 - f) * (wi.dot(wm) * wo.dot(wm) / denom).abs();
            match mode {
                TransportMode::Radiance => ft / (eta * eta),
                TransportMode::Importance => ft,
            }
        };
        Vec3::splat(value)
    }

    /// The solid-angle pdf of [`RoughDielectric::sample`].
    pub fn pdf(&self, wo: Vec3, wi: Vec3) -> f32 {
        let (wo, wi, eta) = above(wo, wi, self.ior);
        let Some((wm, reflect)) = half_vector(wo, wi, eta) else {
            return 0.0;
        };
        let f = fresnel_dielectric(wo.dot(wm), eta);
        let visible = self.distribution.visible_normal_pdf(wo, wm);
        if reflect {
            visible * f / (4.0 * wo.dot(wm).abs())
        } else {
            let dwm_dwi = wi.dot(wm).abs() / (wi.dot(wm) + wo.dot(wm) / eta).powi(2);
            visible * (1.0 - f) * dwm_dwi
        }
    }

    /// A direction `wi` for `wo` (`u` for the microfacet, `uc` for
    /// reflection against refraction); `None` where the sampled direction
    /// leaves the side it must be on (the energy single scattering loses).
    pub fn sample(&self, wo: Vec3, u: Vec2, uc: f32) -> Option<Vec3> {
        let (wo_up, _, eta) = above(wo, Vec3::Z, self.ior);
        if wo_up.z == 0.0 {
            return None;
        }
        let wm = self.distribution.sample_visible_normal(wo_up, u);
        let cos_o = wo_up.dot(wm);
        let wi = if uc < fresnel_dielectric(cos_o, eta) {
            let wi = -wo_up + wm * (2.0 * cos_o);
            (wi.z > 0.0).then_some(wi)?
        } else {
            // Snell at the microfacet: η′ from wo's side into the other.
            let sin2_t = (1.0 - cos_o * cos_o).max(0.0) / (eta * eta);
            if sin2_t >= 1.0 {
                return None; // total internal reflection has F = 1: not reached
            }
            let cos_t = (1.0 - sin2_t).sqrt();
            let wi = (-wo_up / eta + wm * (cos_o / eta - cos_t)).normalize();
            (wi.z < 0.0).then_some(wi)?
        };
        Some(if wo.z >= 0.0 {
            wi
        } else {
            wi * Vec3::new(1.0, 1.0, -1.0)
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::bsdf::Bsdf;
    use crate::bsdf::tests::uf;
    use rand_pcg::Pcg32;
    use sl_testkit::chi2::{DirectionBins, check_direction_sampler};

    fn rough(ior: f32, roughness: f32) -> RoughDielectric {
        RoughDielectric {
            ior,
            distribution: TrowbridgeReitz {
                alpha: roughness * roughness,
            },
        }
    }

    fn glass(ior: f32, roughness: f32) -> Bsdf {
        Bsdf::RoughDielectric(rough(ior, roughness))
    }

    fn dir(theta: f32, phi: f32) -> Vec3 {
        Vec3::new(theta.sin() * phi.cos(), theta.sin() * phi.sin(), theta.cos())
    }

    const N: Vec3 = Vec3::Z;
    /// From outside (θ < 90°) and from inside (θ > 90°), grazing included.
    const THETAS: [f32; 6] = [0.0, 0.8, 1.45, 1.52, 2.3, 3.0];
    const ROUGHNESS: [f32; 4] = [0.05, 0.3, 0.7, 1.0];

    fn sample(b: &Bsdf, wo: Vec3, mode: TransportMode, rng: &mut Pcg32) -> Option<crate::BsdfSample> {
        let u = Vec2::new(uf(rng), uf(rng));
        b.sample(wo, N, N, u, uf(rng), mode)
    }

    #[test]
    fn sampled_weight_is_eval_times_cos_over_pdf() {
        let mut rng = Pcg32::new(21, 4);
        for r in ROUGHNESS {
            let (rd, b) = (rough(1.5, r), glass(1.5, r));
            for theta in THETAS {
                let wo = dir(theta, 0.4);
                for mode in [TransportMode::Radiance, TransportMode::Importance] {
                    for _ in 0..2000 {
                        let Some(s) = sample(&b, wo, mode, &mut rng) else {
                            continue;
                        };
                        assert!(!s.specular && !s.pass_through);
                        let pdf = b.pdf(wo, s.wi, N, N);
                        assert!((pdf - s.pdf).abs() <= 1e-3 * pdf, "r {r} θ {theta}: {pdf} vs {}", s.pdf);
                        let expect = rd.eval(wo, s.wi, mode) * s.wi.z.abs() / pdf;
                        let err = (expect - s.weight).abs().max_element() / expect.max_element().max(1e-3);
                        assert!(err < 2e-3, "r {r} θ {theta}: {expect} vs {}", s.weight);
                    }
                }
            }
        }
    }

    /// `wo`'s side flipped up: the frame where `wo.z > 0`, its `η′`.
    fn up(wo: Vec3) -> (Vec3, f32, Vec3) {
        if wo.z > 0.0 {
            (Vec3::ONE, 1.5, wo)
        } else {
            let flip = Vec3::new(1.0, 1.0, -1.0);
            (flip, 1.0 / 1.5, wo * flip)
        }
    }

    /// `wo` (above) refracted about microfacet `h` into relative index `eta`.
    fn refract_about(wo: Vec3, h: Vec3, eta: f32) -> Option<Vec3> {
        let c = wo.dot(h);
        let sin2_t = (1.0 - c * c).max(0.0) / (eta * eta);
        (c > 0.0 && sin2_t < 1.0).then(|| (-wo / eta + h * (c / eta - (1.0 - sin2_t).sqrt())).normalize())
    }

    /// The generalised half vector of a sample (in `wo`'s upward frame)
    /// when it took the `refracted` lobe, else `None`.
    fn sampled_half_vector(wo: Vec3, wi: Vec3, refracted: bool) -> Option<Vec3> {
        let (flip, eta, wo_up) = up(wo);
        let wi_up = wi * flip;
        if (wi_up.z < 0.0) != refracted {
            return None;
        }
        let h = if refracted {
            (wi_up * eta + wo_up).normalize()
        } else {
            (wi_up + wo_up).normalize()
        };
        Some(if h.z < 0.0 { -h } else { h })
    }

    /// The density of those half vectors: `pdf(wi) |dwi/dh|` with `wi`
    /// the reflection (`4 |wo·h|`) or refraction (`(wi·h + wo·h/η′)² / |wi·h|`)
    /// of `wo` about `h`.
    fn half_vector_density(b: &Bsdf, wo: Vec3, h: Vec3, refracted: bool) -> f32 {
        let (flip, eta, wo_up) = up(wo);
        if wo_up.dot(h) <= 0.0 {
            return 0.0;
        }
        if refracted {
            let Some(wi_up) = refract_about(wo_up, h, eta).filter(|w| w.z < 0.0) else {
                return 0.0;
            };
            let jacobian = (wi_up.dot(h) + wo_up.dot(h) / eta).powi(2) / wi_up.dot(h).abs();
            b.pdf(wo, wi_up * flip, N, N) * jacobian
        } else {
            let wi_up = -wo_up + h * (2.0 * wo_up.dot(h));
            if wi_up.z <= 0.0 {
                return 0.0;
            }
            b.pdf(wo, wi_up * flip, N, N) * 4.0 * wo_up.dot(h)
        }
    }

    #[test]
    fn sampling_matches_the_pdf_by_chi_square() {
        // Per lobe, the samples' half vectors in a cone a few lobe widths
        // wide around the normal (a narrow lobe is resolved at any angle);
        // where the lobes are wide, the directions over the whole sphere.
        let mut rng = Pcg32::new(22, 8);
        for r in ROUGHNESS {
            let b = glass(1.5, r);
            let alpha = r * r;
            for theta in THETAS {
                let wo = dir(theta, 1.0);
                let bins = DirectionBins::new(Vec3::Z, (8.0 * alpha).clamp(0.01, 3.2), 10, 20);
                for refracted in [false, true] {
                    // Inside beyond the critical angle nothing refracts.
                    if refracted && theta == 2.3 {
                        continue;
                    }
                    let res = check_direction_sampler(
                        &bins,
                        |_| {
                            sample(&b, wo, TransportMode::Radiance, &mut rng)
                                .and_then(|s| sampled_half_vector(wo, s.wi, refracted))
                        },
                        |h| half_vector_density(&b, wo, h, refracted),
                        200_000,
                    );
                    assert!(
                        res.is_ok(),
                        "roughness {r}, θ {theta}, refracted {refracted}: {}",
                        res.unwrap_err()
                    );
                }
                if alpha >= 0.4 {
                    let res = check_direction_sampler(
                        &DirectionBins::new(N, std::f32::consts::PI, 20, 20),
                        |_| sample(&b, wo, TransportMode::Radiance, &mut rng).map(|s| s.wi),
                        |wi| b.pdf(wo, wi, N, N),
                        200_000,
                    );
                    assert!(res.is_ok(), "roughness {r}, θ {theta}: {}", res.unwrap_err());
                }
            }
        }
    }

    #[test]
    fn white_furnace_no_gain_and_reciprocal_reflection() {
        // Importance mode carries no 1/η²: reflected plus refracted energy
        // is ≤ 1 (single scattering loses some at high roughness); ≈ 1 when
        // nearly smooth.
        let mut rng = Pcg32::new(23, 1);
        let mut table = String::new();
        for r in ROUGHNESS {
            let b = glass(1.5, r);
            for theta in THETAS {
                let wo = dir(theta, 0.0);
                let n = 100_000;
                let (mut s, mut s2) = (0.0f64, 0.0f64);
                for _ in 0..n {
                    let w = sample(&b, wo, TransportMode::Importance, &mut rng).map_or(0.0, |s| s.weight.x as f64);
                    s += w;
                    s2 += w * w;
                }
                let mean = s / n as f64;
                let sigma = ((s2 / n as f64 - mean * mean).max(0.0) / n as f64).sqrt();
                table += &format!("roughness {r}, θo {theta}: albedo {mean:.4} ± {sigma:.4}\n");
                assert!(mean <= 1.0 + 4.0 * sigma + 1e-3, "{table}");
                if r <= 0.05 && (theta - std::f32::consts::FRAC_PI_2).abs() > 0.3 {
                    assert!(mean > 0.98, "{table}");
                }
            }
        }
        println!("{table}");
        // Importance mode is radiance mode's adjoint, f*(a, c) = f(c, a)
        // (Veach §5.2): reflection is reciprocal, refraction exchanges its
        // 1/η′² between the two.
        let rd = rough(1.5, 0.4);
        for _ in 0..2000 {
            let a = dir(uf(&mut rng) * 3.1, uf(&mut rng) * std::f32::consts::TAU);
            let c = dir(uf(&mut rng) * 3.1, uf(&mut rng) * std::f32::consts::TAU);
            let f1 = rd.eval(a, c, TransportMode::Importance).x;
            let f2 = rd.eval(c, a, TransportMode::Radiance).x;
            assert!((f1 - f2).abs() <= 2e-3 * f1.max(f2) + 1e-7, "{a} {c}: {f1} vs {f2}");
            if a.z * c.z > 0.0 {
                assert_eq!(f1, rd.eval(a, c, TransportMode::Radiance).x, "reflection has no mode");
            }
        }
    }
}
