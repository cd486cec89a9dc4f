//! Normal maps (glTF `normalTexture`) and what shading normals ask of
//! light transport: the mapped normal at a hit, bent where the viewer
//! would see the surface from below it, and the corrections photons need
//! because shading normals make transport unsymmetric (Veach 1997, §5.3).
//!
//! Only the shading normal changes: the geometric normal still decides
//! ray offsets, the emitting side and where photons are stored, and every
//! BSDF refuses directions on opposite sides of the geometric surface, so
//! a tilted normal leaks no light through it.

use crate::texture::TextureInfo;
use glam::Vec3;

/// How a material reads its normal map: the texture (linear RGB in the
/// scene's textures), its coordinates and transform, and glTF's `scale`
/// of the tangent-space x and y.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct NormalTexture {
    /// Which texture, at which TEXCOORD_n, through which transform.
    pub info: TextureInfo,
    /// glTF `normalTexture.scale`: multiplies the texel's x and y.
    pub scale: f32,
}

/// The unit shading normal a normal-map texel `texel` (RGB in [0, 1])
/// gives in the frame of tangent `t`, bitangent `b` and normal `n` (glTF:
/// `normalize((2·texel − 1) · (scale, scale, 1))` in tangent space); `n`
/// where the result is not a direction (a black texel at scale 0).
pub fn mapped_normal(texel: Vec3, scale: f32, [t, b, n]: [Vec3; 3]) -> Vec3 {
    let local = (texel * 2.0 - Vec3::ONE) * Vec3::new(scale, scale, 1.0);
    let mapped = (t * local.x + b * local.y + n * local.z).normalize_or_zero();
    if mapped.is_finite() && mapped != Vec3::ZERO {
        mapped
    } else {
        n
    }
}

/// Least cosine between a mirror reflection and the geometric surface
/// that [`keep_reflection_above`] allows.
const MIN_REFLECTION_COS: f32 = 0.01;

/// The shading normal `ns` bent so that the mirror reflection of `wo`
/// (unit, leaving the surface) stays above the geometric surface of unit
/// normal `ng`, on `wo`'s side (Keller et al. 2017, "The Iray light
/// transport simulation and rendering system", shading-normal adaption).
///
/// A normal map tilts normals far from the geometric one; where `wo`
/// lies below the tilted normal's horizon, or its reflection below the
/// geometric one, every BSDF sample would be refused (the geometric test
/// that keeps light from leaking) and the surface would render black —
/// the fringes of normal-mapped bumps at grazing view. Raising the
/// reflection to `MIN_REFLECTION_COS` above the surface and taking the
/// half-vector of `wo` and it as the normal keeps `wo` in front of the
/// normal and the specular lobe above the surface, changing the normal
/// only where it would fail. The simple alternative, clamping `wo·ns`
/// to zero, still sends mirror reflections into the surface; microfacet
/// normal mapping (Schüßler et al. 2017) conserves energy exactly but
/// needs a second facet in every BSDF. `ns` keeps its orientation (the
/// front side by `ng`).
pub fn keep_reflection_above(ns: Vec3, ng: Vec3, wo: Vec3) -> Vec3 {
    let side = wo.dot(ng);
    if side == 0.0 || !side.is_finite() {
        return ns;
    }
    let (ng_o, ns_o) = if side > 0.0 { (ng, ns) } else { (-ng, -ns) };
    let reflected = ns_o * (2.0 * wo.dot(ns_o)) - wo;
    let height = reflected.dot(ng_o);
    if height >= MIN_REFLECTION_COS && wo.dot(ns_o) > 0.0 {
        return ns;
    }
    // The reflection's part along the surface, raised to the least cosine.
    let along = reflected - ng_o * height;
    let along = along.normalize_or_zero() * (1.0 - MIN_REFLECTION_COS * MIN_REFLECTION_COS).sqrt();
    let raised = along + ng_o * MIN_REFLECTION_COS;
    let bent = (wo + raised).normalize_or_zero();
    if bent == Vec3::ZERO || !bent.is_finite() {
        return ns;
    }
    if side > 0.0 { bent } else { -bent }
}

/// Normals closer than this in `|ns·ng|` (0.08°) are the same normal to
/// the corrections below: a flat mesh whose file gives its face normals
/// as vertex normals differs from the winding's only by rounding, and its
/// photons then stay bit for bit what they were without corrections.
const SAME_NORMAL_COS: f32 = 1.0 - 1e-6;

/// `|w·ns| / |w·ng|`: a photon arriving along `w` (towards where it came
/// from) was spread over geometric area (its density counts `|w·ng|`),
/// while the radiance a surface reflects integrates `|w·ns|` (the path
/// tracer's cosine), so the flux a density estimate reads is the stored
/// flux times this. One where the normals agree; zero for a grazing `w`.
pub fn shading_cosine_ratio(w: Vec3, ns: Vec3, ng: Vec3) -> f32 {
    if ns.dot(ng).abs() >= SAME_NORMAL_COS {
        return 1.0;
    }
    let geometric = w.dot(ng).abs();
    if geometric == 0.0 {
        return 0.0;
    }
    w.dot(ns).abs() / geometric
}

/// The factor that turns a BSDF sample's weight `f·|wi·ns|/pdf` into the
/// adjoint BSDF's, for photons (pbrt's `CorrectShadingNormal` in
/// importance mode, Veach §5.3): `|wo·ns| |wi·ng| / (|wo·ng| |wi·ns|)`,
/// `wo` towards the light, `wi` the sampled direction on. One where the
/// normals agree.
pub fn adjoint_correction(wo: Vec3, wi: Vec3, ns: Vec3, ng: Vec3) -> f32 {
    if ns.dot(ng).abs() >= SAME_NORMAL_COS {
        return 1.0;
    }
    let denominator = wo.dot(ng).abs() * wi.dot(ns).abs();
    if denominator == 0.0 {
        return 0.0;
    }
    wo.dot(ns).abs() * wi.dot(ng).abs() / denominator
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::bsdf::{Bsdf, TransportMode};
    use glam::Vec2;

    const FRAME: [Vec3; 3] = [Vec3::X, Vec3::Y, Vec3::Z];

    #[test]
    fn mapped_normal_reads_the_texel_in_the_tangent_frame() {
        let close = |a: Vec3, b: Vec3| assert!((a - b).length() < 1e-5, "{a} ≠ {b}");
        // The flat texel (0.5, 0.5, 1) is the normal itself.
        close(mapped_normal(Vec3::new(0.5, 0.5, 1.0), 1.0, FRAME), Vec3::Z);
        // Red tilts towards the tangent, green towards the bitangent.
        let tilt = mapped_normal(Vec3::new(1.0, 0.5, 1.0), 1.0, FRAME);
        close(tilt, Vec3::new(1.0, 0.0, 1.0).normalize());
        let tilt = mapped_normal(Vec3::new(0.5, 0.0, 1.0), 1.0, FRAME);
        close(tilt, Vec3::new(0.0, -1.0, 1.0).normalize());
        // Scale multiplies x and y before normalising; 0 flattens.
        let tilt = mapped_normal(Vec3::new(0.75, 0.5, 1.0), 2.0, FRAME);
        close(tilt, Vec3::new(1.0, 0.0, 1.0).normalize());
        close(mapped_normal(Vec3::new(0.9, 0.1, 1.0), 0.0, FRAME), Vec3::Z);
        // In another frame: tangent −y, bitangent x, normal z.
        let frame = [-Vec3::Y, Vec3::X, Vec3::Z];
        close(
            mapped_normal(Vec3::new(1.0, 0.5, 1.0), 1.0, frame),
            Vec3::new(0.0, -1.0, 1.0).normalize(),
        );
        // A degenerate texel keeps the normal.
        close(mapped_normal(Vec3::new(0.5, 0.5, 0.5), 1.0, FRAME), Vec3::Z);
    }

    #[test]
    fn bending_keeps_the_reflection_above_and_leaves_good_normals_alone() {
        let ng = Vec3::Z;
        // Seen from near the normal, a tilted normal is kept bit for bit.
        let ns = Vec3::new(0.5, 0.0, 1.0).normalize();
        let wo = Vec3::new(0.1, 0.2, 1.0).normalize();
        assert_eq!(keep_reflection_above(ns, ng, wo), ns);
        // At grazing view from the side it tilts away from, wo lies below
        // its horizon: bent, the reflection is just above the surface and
        // wo in front of the normal — from either side of the surface.
        for side in [1.0f32, -1.0] {
            let (ng, ns) = (ng * side, ns * side);
            let wo = Vec3::new(-side, 0.0, 0.1 * side).normalize();
            assert!(wo.dot(ns) < 0.0);
            let bent = keep_reflection_above(ns, ng, wo);
            assert!((bent.length() - 1.0).abs() < 1e-5);
            let r = bent * (2.0 * wo.dot(bent)) - wo;
            assert!((r.dot(ng) - MIN_REFLECTION_COS).abs() < 1e-4, "{}", r.dot(ng));
            assert!(wo.dot(bent) > 0.0 && bent.dot(ng) > 0.0);
        }
    }

    /// Without the bend, a Lambertian surface seen below its mapped normal's
    /// horizon refuses most samples (its hemisphere flips to the far side,
    /// mostly below the surface: about a fifth are kept, a dark fringe);
    /// with it, about half are kept (the bent normal lies near the
    /// surface, so half its hemisphere is above).
    #[test]
    fn bending_removes_the_black_fringe() {
        let (ng, ns) = (Vec3::Z, Vec3::new(0.8, 0.0, 0.6));
        let wo = Vec3::new(-1.0, 0.0, 0.15).normalize();
        let bsdf = Bsdf::Lambertian { albedo: Vec3::ONE };
        let accepted = |n: Vec3| {
            (0..256)
                .filter(|&i| {
                    let u = Vec2::new((i % 16) as f32 + 0.5, (i / 16) as f32 + 0.5) / 16.0;
                    bsdf.sample(wo, n, ng, u, 0.5, TransportMode::Radiance).is_some()
                })
                .count()
        };
        assert!(accepted(ns) < 60, "{}", accepted(ns));
        assert!(accepted(keep_reflection_above(ns, ng, wo)) > 110);
    }

    #[test]
    fn corrections_are_one_for_geometric_normals_and_the_cosine_ratios_otherwise() {
        let (ng, wo, wi) = (
            Vec3::Z,
            Vec3::new(0.3, 0.1, 0.9).normalize(),
            Vec3::new(-0.6, 0.2, 0.7).normalize(),
        );
        assert_eq!(adjoint_correction(wo, wi, ng, ng), 1.0);
        assert_eq!(shading_cosine_ratio(wo, ng, ng), 1.0);
        // A normal that differs from the geometric one by rounding only.
        let rounded = Vec3::new(1e-4, 0.0, 1.0).normalize();
        assert_eq!(adjoint_correction(wo, wi, rounded, ng), 1.0);
        assert_eq!(shading_cosine_ratio(wo, -rounded, ng), 1.0);
        let ns = Vec3::new(0.2, 0.0, 1.0).normalize();
        let c = adjoint_correction(wo, wi, ns, ng);
        let expect = (wo.dot(ns) * wi.dot(ng)) / (wo.dot(ng) * wi.dot(ns));
        assert!((c - expect).abs() < 1e-6);
        // The adjoint factor is the ratio at wo over the ratio at wi.
        let ratio = shading_cosine_ratio(wo, ns, ng) / shading_cosine_ratio(wi, ns, ng);
        assert!((c - ratio).abs() < 1e-5);
        assert_eq!(shading_cosine_ratio(Vec3::X, ns, ng), 0.0, "grazing");
    }
}
