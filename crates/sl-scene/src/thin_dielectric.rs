//! The thin-walled dielectric: glTF `KHR_materials_transmission` without
//! `KHR_materials_volume` (a window pane modelled as one surface). The
//! extension's thin-walled case has no refraction offset: transmitted
//! light goes straight through, weighted by `(1 − F) · baseColor`, and the
//! rest is reflected by the dielectric's Fresnel term — a mirror when
//! smooth, the GGX lobe `F(v·h) · D · G2 / (4 |n·v| |n·l|)` when rough.
//!
//! `F` is the exact unpolarised Fresnel term of `ior` (as for the solid
//! [`Bsdf::Dielectric`](crate::Bsdf::Dielectric)), not Schlick's: with it a
//! pane of ior 1 reflects nothing at any angle, so a clear pane of ior 1
//! is invisible. The transmission is a delta lobe even on a rough wall
//! (the extension blurs it by the roughness; we keep it straight, noted
//! at import), so shadow rays can pass the wall with the closed-form
//! transmittance `(1 − F(|cos θ|)) · tint` that the sampled lobe carries
//! in expectation.
//!
//! Directions are in the local shading frame, `z` on the side of `wo`.

use crate::bsdf::{BsdfSample, fresnel_dielectric};
use crate::microfacet::TrowbridgeReitz;
use crate::spectrum::luminance;
use glam::{Vec2, Vec3};

/// A thin wall's parameters at one point.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ThinDielectric {
    /// Index of refraction of the wall's material (`KHR_materials_ior`).
    pub ior: f32,
    /// Colour of the transmitted light (glTF: the base colour).
    pub tint: Vec3,
    /// The reflection lobe's microfacets; `None`: a smooth (delta) mirror.
    pub distribution: Option<TrowbridgeReitz>,
}

impl ThinDielectric {
    /// Fresnel reflectance at `|cos θ| = cos` to the wall's normal.
    #[inline]
    fn fresnel(&self, cos: f32) -> f32 {
        fresnel_dielectric(cos.abs(), self.ior)
    }

    /// What passes straight through at `|cos θ| = cos`: `(1 − F) · tint`.
    #[inline]
    pub fn transmittance(&self, cos: f32) -> Vec3 {
        self.tint * (1.0 - self.fresnel(cos))
    }

    /// The chance of sampling the pass-through for `wo` (`cos = wo.z`):
    /// its luminance share against the Fresnel reflection; `None` when the
    /// wall neither reflects nor transmits (a black tint at ior 1).
    #[inline]
    fn pass_through_probability(&self, cos: f32) -> Option<f32> {
        let (t, r) = (luminance(self.transmittance(cos)), self.fresnel(cos));
        (t + r > 0.0).then(|| t / (t + r))
    }

    /// `f(wo, wi)` of the rough reflection lobe; zero when smooth (delta)
    /// or when either direction lies below the surface.
    pub fn eval(&self, wo: Vec3, wi: Vec3) -> Vec3 {
        let Some(tr) = self.distribution else {
            return Vec3::ZERO;
        };
        if wo.z <= 0.0 || wi.z <= 0.0 {
            return Vec3::ZERO;
        }
        let wm = (wo + wi).normalize();
        Vec3::splat(self.fresnel(wo.dot(wm)) * tr.d(wm) * tr.g2(wo, wi) / (4.0 * wo.z * wi.z))
    }

    /// The solid-angle pdf of a reflected `wi` ([`ThinDielectric::sample`]);
    /// zero when smooth.
    pub fn pdf(&self, wo: Vec3, wi: Vec3) -> f32 {
        let Some(tr) = self.distribution else {
            return 0.0;
        };
        if wo.z <= 0.0 || wi.z <= 0.0 {
            return 0.0;
        }
        let p = self.pass_through_probability(wo.z).unwrap_or(1.0);
        (1.0 - p) * tr.reflection_pdf(wo, wi)
    }

    /// Passes straight through or reflects (`uc` picks the lobe, `u` the
    /// microfacet of a rough one), `wi` in the local frame (`−wo` for the
    /// pass-through); `None` where the sample carries nothing.
    pub(crate) fn sample(&self, wo: Vec3, u: Vec2, uc: f32) -> Option<BsdfSample> {
        if wo.z <= 0.0 {
            return None;
        }
        let p = self.pass_through_probability(wo.z)?;
        if uc < p {
            return Some(BsdfSample {
                wi: -wo,
                weight: self.transmittance(wo.z) / p,
                pdf: p,
                specular: true,
                pass_through: true,
            });
        }
        let Some(tr) = self.distribution else {
            return Some(BsdfSample::delta(
                Vec3::new(-wo.x, -wo.y, wo.z),
                Vec3::splat(self.fresnel(wo.z) / (1.0 - p)),
                1.0 - p,
            ));
        };
        let wm = tr.sample_visible_normal(wo, u);
        let wi = -wo + wm * (2.0 * wo.dot(wm));
        let pdf = self.pdf(wo, wi);
        if wi.z <= 0.0 || pdf <= 0.0 {
            return None;
        }
        Some(BsdfSample::scattered(wi, self.eval(wo, wi) * (wi.z / pdf), pdf))
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::bsdf::tests::uf;
    use crate::bsdf::{Bsdf, TransportMode};
    use rand_pcg::Pcg32;
    use sl_testkit::chi2::{DirectionBins, check_direction_sampler};

    fn wall(ior: f32, tint: Vec3, alpha: Option<f32>) -> Bsdf {
        Bsdf::ThinDielectric(ThinDielectric {
            ior,
            tint,
            distribution: alpha.map(|alpha| TrowbridgeReitz { alpha }),
        })
    }

    fn dir(theta: f32, phi: f32) -> Vec3 {
        Vec3::new(theta.sin() * phi.cos(), theta.sin() * phi.sin(), theta.cos())
    }

    const N: Vec3 = Vec3::Z;
    const THETAS: [f32; 4] = [0.0, 0.8, 1.4, 1.52];

    /// Mean sampled weight (the directional albedo, reflection and
    /// transmission together), its standard error, and the transmitted share.
    fn albedo(b: &Bsdf, wo: Vec3, n: usize, rng: &mut Pcg32) -> (f64, f64, f64) {
        let (mut s, mut s2, mut through) = (0.0, 0.0, 0.0);
        for _ in 0..n {
            let u = Vec2::new(uf(rng), uf(rng));
            let Some(bs) = b.sample(wo, N, N, u, uf(rng), TransportMode::Radiance) else {
                continue;
            };
            let w = bs.weight.x as f64;
            s += w;
            s2 += w * w;
            if bs.pass_through {
                through += w;
            }
        }
        let mean = s / n as f64;
        let sigma = ((s2 / n as f64 - mean * mean).max(0.0) / n as f64).sqrt();
        (mean, sigma, through / n as f64)
    }

    #[test]
    fn smooth_wall_splits_by_fresnel_and_conserves_energy() {
        let mut rng = Pcg32::new(3, 5);
        for theta in THETAS {
            let wo = dir(theta, 0.3);
            let b = wall(1.5, Vec3::ONE, None);
            let (mean, sigma, through) = albedo(&b, wo, 20_000, &mut rng);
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
        let b = wall(1.0, Vec3::new(0.9, 0.5, 0.1), None);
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
    fn rough_wall_weights_match_eval_and_its_reflection_is_sampled_by_its_pdf() {
        let mut rng = Pcg32::new(11, 2);
        for alpha in [0.05f32 * 0.05, 0.09, 0.49, 1.0] {
            let b = wall(1.5, Vec3::new(0.8, 0.6, 0.4), Some(alpha));
            assert!(!b.is_specular() && b.has_pass_through());
            for theta in THETAS {
                let wo = dir(theta, 1.0);
                for _ in 0..2000 {
                    let u = Vec2::new(uf(&mut rng), uf(&mut rng));
                    let Some(s) = b.sample(wo, N, N, u, uf(&mut rng), TransportMode::Radiance) else {
                        continue;
                    };
                    if s.pass_through {
                        continue;
                    }
                    assert!(!s.specular && s.wi.z > 0.0);
                    let pdf = b.pdf(wo, s.wi, N, N);
                    assert!((pdf - s.pdf).abs() <= 1e-4 * pdf);
                    let expect = b.eval(wo, s.wi, N, N) * s.wi.z / pdf;
                    assert!((expect - s.weight).abs().max_element() <= 1e-3 * expect.max_element().max(1e-3));
                }
                // χ² of the reflected half vectors against pdf · 4 |wo·h|
                // (the pass-through, a delta, is the missing mass).
                let bins = DirectionBins::new(N, (8.0 * alpha).clamp(0.01, 3.2), 10, 20);
                let r = check_direction_sampler(
                    &bins,
                    |_| {
                        let u = Vec2::new(uf(&mut rng), uf(&mut rng));
                        b.sample(wo, N, N, u, uf(&mut rng), TransportMode::Radiance)
                            .filter(|s| !s.pass_through)
                            .map(|s| (wo + s.wi).normalize())
                    },
                    |h| {
                        let c = wo.dot(h);
                        if c <= 0.0 {
                            0.0
                        } else {
                            b.pdf(wo, crate::reflect(wo, h), N, N) * 4.0 * c
                        }
                    },
                    100_000,
                );
                assert!(r.is_ok(), "α {alpha}, θ {theta}: {}", r.unwrap_err());
            }
        }
    }

    #[test]
    fn white_furnace_of_the_rough_wall() {
        // Reflection plus transmission never gains energy (white tint), and
        // at most single scattering's GGX loss goes missing.
        let mut rng = Pcg32::new(12, 7);
        let mut table = String::new();
        for alpha in [0.0025f32, 0.09, 0.49, 1.0] {
            let b = wall(1.5, Vec3::ONE, Some(alpha));
            for theta in THETAS {
                let (mean, sigma, through) = albedo(&b, dir(theta, 0.0), 100_000, &mut rng);
                table += &format!("α {alpha}, θo {theta}: albedo {mean:.4} ± {sigma:.4} (through {through:.4})\n");
                assert!(mean <= 1.0 + 4.0 * sigma + 1e-3, "{table}");
                if alpha <= 0.0025 && theta < 1.5 {
                    assert!(mean > 0.995, "{table}");
                }
            }
        }
        println!("{table}");
    }
}
