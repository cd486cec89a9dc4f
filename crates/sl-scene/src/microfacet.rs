//! The Trowbridge-Reitz (GGX) microfacet distribution (pbrt-v4
//! `TrowbridgeReitzDistribution`, isotropic): the normal distribution `D`,
//! Smith's `Λ`, masking `G1`, height-correlated masking-shadowing `G2`, and
//! sampling of the visible normals (Heitz 2018, "Sampling the GGX
//! Distribution of Visible Normals", JCGT 7(4)) with its exact density.
//!
//! Directions are in the local shading frame: `z` is the macro-surface
//! normal; `wo` lies above it (`wo.z > 0`).

use glam::{Vec2, Vec3};
use std::f32::consts::{FRAC_1_PI, PI};

/// Below this `alpha` a lobe is a delta (pbrt-v4's `EffectivelySmooth`):
/// `D` would peak at `1/(π α²) > 3·10⁵` and no light sample could find it.
pub const ALPHA_MIN: f32 = 1e-3;

/// An isotropic Trowbridge-Reitz distribution of width `alpha`
/// (glTF: `alpha = roughness²`).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct TrowbridgeReitz {
    /// Width of the distribution, `> 0`.
    pub alpha: f32,
}

impl TrowbridgeReitz {
    /// `D(ωm)`: microfacet normals per unit solid angle and unit
    /// macro-surface area, normalised so that `∫ D(ωm) cosθm dωm = 1`.
    #[inline]
    pub fn d(&self, wm: Vec3) -> f32 {
        if wm.z <= 0.0 {
            return 0.0;
        }
        // D = α² / (π (α² cos²θ + sin²θ)²), with sin²θ = x² + y²: the
        // textbook `cos²θ (α² − 1) + 1` cancels to noise in f32 near the
        // peak of a narrow lobe (a 6 % error at α = 10⁻³).
        let a2 = self.alpha * self.alpha;
        let t = a2 * wm.z * wm.z + (wm.x * wm.x + wm.y * wm.y);
        a2 * FRAC_1_PI / (t * t)
    }

    /// Smith's auxiliary function `Λ(ω) = (√(1 + α² tan²θ) − 1) / 2`,
    /// written as `x / (2 (√(1 + x) + 1))` (`x = α² tan²θ`) so that it
    /// keeps its digits when `x` is small.
    #[inline]
    pub fn lambda(&self, w: Vec3) -> f32 {
        let cos2 = w.z * w.z;
        if cos2 == 0.0 {
            return f32::INFINITY;
        }
        let x = self.alpha * self.alpha * (w.x * w.x + w.y * w.y) / cos2;
        x / (2.0 * ((1.0 + x).sqrt() + 1.0))
    }

    /// Smith masking `G1(ω) = 1 / (1 + Λ(ω))`.
    #[inline]
    pub fn g1(&self, w: Vec3) -> f32 {
        1.0 / (1.0 + self.lambda(w))
    }

    /// Height-correlated masking-shadowing `G2 = 1 / (1 + Λ(ωo) + Λ(ωi))`
    /// (Heitz 2014, eq. 99), the form glTF's Appendix B uses.
    #[inline]
    pub fn g2(&self, wo: Vec3, wi: Vec3) -> f32 {
        1.0 / (1.0 + self.lambda(wo) + self.lambda(wi))
    }

    /// Density of the visible normals seen from `wo`:
    /// `D_wo(ωm) = G1(wo) · max(0, wo·ωm) · D(ωm) / cosθo`.
    #[inline]
    pub fn visible_normal_pdf(&self, wo: Vec3, wm: Vec3) -> f32 {
        if wo.z <= 0.0 {
            return 0.0;
        }
        self.g1(wo) * wo.dot(wm).max(0.0) * self.d(wm) / wo.z
    }

    /// Solid-angle density of `wi = reflect(wo, ωm)` with `ωm` drawn by
    /// [`TrowbridgeReitz::sample_visible_normal`]: `D_wo(ωm) / (4 |wo·ωm|)`.
    #[inline]
    pub fn reflection_pdf(&self, wo: Vec3, wi: Vec3) -> f32 {
        let wm = wo + wi;
        if wm.length_squared() == 0.0 || wo.z <= 0.0 {
            return 0.0;
        }
        let wm = wm.normalize();
        let cos_om = wo.dot(wm);
        if cos_om <= 0.0 {
            return 0.0;
        }
        self.visible_normal_pdf(wo, wm) / (4.0 * cos_om)
    }

    /// A microfacet normal drawn from the visible normals of `wo`
    /// (`wo.z > 0`): stretch `wo` to the hemisphere configuration, sample a
    /// projected disc warped towards `wo`, unstretch (Heitz 2018, listing 1).
    pub fn sample_visible_normal(&self, wo: Vec3, u: Vec2) -> Vec3 {
        let a = self.alpha;
        let vh = Vec3::new(a * wo.x, a * wo.y, wo.z).normalize();
        let len2 = vh.x * vh.x + vh.y * vh.y;
        let t1 = if len2 > 0.0 {
            Vec3::new(-vh.y, vh.x, 0.0) / len2.sqrt()
        } else {
            Vec3::X
        };
        let t2 = vh.cross(t1);
        let r = u.x.sqrt();
        let phi = 2.0 * PI * u.y;
        let p1 = r * phi.cos();
        let s = 0.5 * (1.0 + vh.z);
        let p2 = (1.0 - s) * (1.0 - p1 * p1).max(0.0).sqrt() + s * r * phi.sin();
        let nh = t1 * p1 + t2 * p2 + vh * (1.0 - p1 * p1 - p2 * p2).max(0.0).sqrt();
        Vec3::new(a * nh.x, a * nh.y, nh.z.max(1e-6)).normalize()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// `∫ f(ω) dω` over the sphere, refined towards the normal.
    fn hemisphere_integral(f: impl Fn(Vec3) -> f64) -> f64 {
        sl_testkit::chi2::sphere_integral(Vec3::Z, f, 2000, 64)
    }

    #[test]
    fn d_is_normalised_over_projected_area() {
        for alpha in [ALPHA_MIN, 0.0025, 0.02, 0.1, 0.5, 1.0] {
            let tr = TrowbridgeReitz { alpha };
            let got = sl_testkit::chi2::sphere_integral(Vec3::Z, |wm| (tr.d(wm) * wm.z) as f64, 20_000, 8);
            assert!((got - 1.0).abs() < 2e-3, "alpha {alpha}: ∫D cos = {got}");
        }
    }

    #[test]
    fn visible_normals_are_normalised_for_every_view() {
        // ∫ G1(wo) max(0, wo·ωm) D(ωm) / cosθo dωm = 1 holds only when Λ is
        // Smith's for this D: a wrong Λ or a wrong D fails here.
        for alpha in [0.05f32, 0.3, 1.0] {
            let tr = TrowbridgeReitz { alpha };
            for theta in [0.0f32, 1.0, 1.45] {
                let wo = Vec3::new(theta.sin(), 0.0, theta.cos());
                let got = hemisphere_integral(|wm| tr.visible_normal_pdf(wo, wm) as f64);
                assert!((got - 1.0).abs() < 3e-3, "alpha {alpha}, θ {theta}: {got}");
            }
        }
    }

    #[test]
    fn sampled_normals_face_the_viewer_and_lambda_has_its_limits() {
        let tr = TrowbridgeReitz { alpha: 0.4 };
        let wo = Vec3::new(0.8, 0.1, 0.3).normalize();
        for i in 0..64 {
            let u = Vec2::new((i % 8) as f32 / 8.0 + 0.06, (i / 8) as f32 / 8.0 + 0.03);
            let wm = tr.sample_visible_normal(wo, u);
            assert!((wm.length() - 1.0).abs() < 1e-5 && wm.z > 0.0 && wo.dot(wm) > -1e-5);
        }
        assert_eq!(tr.lambda(Vec3::Z), 0.0);
        assert_eq!(tr.g1(Vec3::X), 0.0);
    }
}
