//! BSDFs at a surface point: Lambertian, perfect mirror, smooth and rough
//! dielectric ([`RoughDielectric`]), the thin-walled dielectric of a window
//! pane ([`ThinDielectric`]), and the glTF metallic-roughness BSDF (GGX;
//! [`MetallicRoughness`]).
//!
//! Directions are world-space unit vectors pointing away from the surface
//! (`wo` towards the viewer or the previous vertex, `wi` towards the light).
//! Lambertian, mirror, thin-walled and metallic-roughness surfaces are
//! two-sided: they reflect on whichever side `wo` is. The dielectrics'
//! normal points outside (ior 1).

use crate::metallic_roughness::MetallicRoughness;
use crate::rough_dielectric::RoughDielectric;
use crate::thin_dielectric::ThinDielectric;
use glam::{Vec2, Vec3};
use sl_geometry::Frame;
use sl_geometry::sampling::{cosine_hemisphere_pdf, sample_cosine_hemisphere};
use std::f32::consts::FRAC_1_PI;

/// Which quantity is being transported: radiance from the camera (the
/// refraction term carries `1/η²`) or importance/flux from the lights
/// (photons; no such factor). See Veach's thesis §5.2.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum TransportMode {
    /// Paths traced from the camera.
    Radiance,
    /// Paths traced from the lights (photons).
    Importance,
}

/// Most thin walls one ray passes ([`BsdfSample::pass_through`]) before
/// a tracer takes it as stopped: a bound on the work per ray where walls
/// overlap, far above any real glazing.
pub const MAX_PASS_THROUGH: u32 = 64;

/// A BSDF with its parameters resolved at one point (textures applied).
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Bsdf {
    /// Ideal diffuse reflection, `f = albedo/π`.
    Lambertian {
        /// Hemispherical reflectance per channel, in [0,1].
        albedo: Vec3,
    },
    /// Perfect specular reflection scaled by `reflectance`.
    Mirror {
        /// Reflectance per channel.
        reflectance: Vec3,
    },
    /// Smooth dielectric interface: Fresnel reflection and refraction.
    Dielectric {
        /// Index of refraction inside relative to outside.
        ior: f32,
    },
    /// The glTF metallic-roughness BSDF of a rough surface: GGX conductor
    /// and dielectric specular lobes over Lambertian diffuse.
    MetallicRoughness(MetallicRoughness),
    /// A thin wall (glTF transmission without a volume): Fresnel
    /// reflection, smooth or GGX, and tinted transmission straight through
    /// ([`BsdfSample::pass_through`]).
    ThinDielectric(ThinDielectric),
    /// A rough dielectric interface (Walter et al. 2007; [`RoughDielectric`]):
    /// GGX reflection and refraction, its normal pointing outside.
    RoughDielectric(RoughDielectric),
}

/// A sampled direction and its weight `f·|cos θi|/pdf`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct BsdfSample {
    /// Sampled incident direction (unit).
    pub wi: Vec3,
    /// `f·|cos θi| / pdf`: the path throughput multiplier.
    pub weight: Vec3,
    /// Solid-angle pdf; for specular lobes the discrete probability of the lobe.
    pub pdf: f32,
    /// True for a delta lobe (mirror, refraction, pass-through).
    pub specular: bool,
    /// True for a thin wall's straight-through transmission (`wi = −wo`):
    /// the ray goes on unbent, so integrators treat the hit as no
    /// scattering at all — no bounce counted, the MIS state of the last
    /// real vertex kept — as shadow rays do, which pass the wall with its
    /// transmittance ([`Bsdf::pass_through_transmittance`]). Each light
    /// path is then counted once: light sampling through the wall and BSDF
    /// sampling through it are two strategies for the same paths.
    pub pass_through: bool,
    /// The factor `1/η′²` that `weight` holds for a refraction in radiance
    /// mode (1 for every other sample): a change of units across the
    /// interface, not energy lost, so Russian roulette undoes it.
    pub radiance_scale: f32,
}

impl BsdfSample {
    /// A sample of a lobe with a density (diffuse or glossy).
    pub fn scattered(wi: Vec3, weight: Vec3, pdf: f32) -> Self {
        Self {
            wi,
            weight,
            pdf,
            specular: false,
            pass_through: false,
            radiance_scale: 1.0,
        }
    }

    /// A sample of a delta lobe (mirror reflection, refraction) chosen with
    /// probability `p`.
    pub fn delta(wi: Vec3, weight: Vec3, p: f32) -> Self {
        Self {
            wi,
            weight,
            pdf: p,
            specular: true,
            pass_through: false,
            radiance_scale: 1.0,
        }
    }
}

/// Unpolarised Fresnel reflectance of a dielectric interface (pbrt-v4
/// `FrDielectric`); `cos_i` is signed with respect to the outward normal.
pub fn fresnel_dielectric(cos_i: f32, eta: f32) -> f32 {
    let mut cos_i = cos_i.clamp(-1.0, 1.0);
    let mut eta = eta;
    if cos_i < 0.0 {
        eta = 1.0 / eta;
        cos_i = -cos_i;
    }
    let sin2_t = (1.0 - cos_i * cos_i) / (eta * eta);
    if sin2_t >= 1.0 {
        return 1.0; // total internal reflection
    }
    let cos_t = (1.0 - sin2_t).max(0.0).sqrt();
    let r_parl = (eta * cos_i - cos_t) / (eta * cos_i + cos_t);
    let r_perp = (cos_i - eta * cos_t) / (cos_i + eta * cos_t);
    (r_parl * r_parl + r_perp * r_perp) * 0.5
}

/// Mirror `wo` about `n`.
#[inline]
pub fn reflect(wo: Vec3, n: Vec3) -> Vec3 {
    -wo + n * (2.0 * wo.dot(n))
}

impl Bsdf {
    /// True when every lobe is a delta (no use in light sampling).
    pub fn is_specular(&self) -> bool {
        match self {
            Bsdf::Mirror { .. } | Bsdf::Dielectric { .. } => true,
            Bsdf::ThinDielectric(t) => t.is_specular(),
            Bsdf::Lambertian { .. } | Bsdf::MetallicRoughness(_) | Bsdf::RoughDielectric(_) => false,
        }
    }

    /// True when a ray may pass straight through ([`BsdfSample::pass_through`]):
    /// a smooth thin wall that transmits.
    pub fn has_pass_through(&self) -> bool {
        matches!(self, Bsdf::ThinDielectric(t) if t.passes_straight())
    }

    /// What a ray in direction `dir` (either way) carries straight through
    /// the surface of shading normal `n`: a smooth thin wall's `t · (1 − F)
    /// · tint`, zero for every opaque, refracting or rough BSDF (a shadow
    /// ray stops there; a rough pane scatters what it transmits).
    #[inline]
    pub fn pass_through_transmittance(&self, dir: Vec3, n: Vec3) -> Vec3 {
        match self {
            Bsdf::ThinDielectric(t) if t.passes_straight() => t.transmittance(dir.normalize().dot(n).abs()),
            _ => Vec3::ZERO,
        }
    }

    /// The local shading frame on `wo`'s side of the (two-sided) surface,
    /// with `wo` and `wi` in it, or `None` when `wi` lies on the other side
    /// of the geometric surface.
    #[inline]
    fn two_sided_local(wo: Vec3, wi: Vec3, n: Vec3, ng: Vec3) -> Option<(Vec3, Vec3)> {
        if wo.dot(ng) * wi.dot(ng) <= 0.0 {
            return None;
        }
        let frame = Frame::from_z(if wo.dot(n) < 0.0 { -n } else { n });
        Some((frame.to_local(wo), frame.to_local(wi)))
    }

    /// The local frame of a surface that transmits — its `z` the shading
    /// normal given (outward for the one-sided rough dielectric, on `wo`'s
    /// side for the thin wall) — with `wo` and `wi` in it, or `None` when
    /// the shading frame and the geometric surface disagree on whether
    /// `wi` is reflected or transmitted.
    #[inline]
    fn interface_local(wo: Vec3, wi: Vec3, z: Vec3, ng: Vec3) -> Option<(Vec3, Vec3)> {
        let frame = Frame::from_z(z);
        let (wo_l, wi_l) = (frame.to_local(wo), frame.to_local(wi));
        let geometric = wo.dot(ng) * wi.dot(ng) > 0.0;
        (geometric == (wo_l.z * wi_l.z > 0.0)).then_some((wo_l, wi_l))
    }

    /// Diffuse enough to store photons and to gather: photon mapping
    /// estimates the light such a surface reflects from the irradiance
    /// there (`ρ/π · E`, [`Bsdf::diffuse_albedo`]) and follows every other
    /// surface by sampling its BSDF. Tracing, gathering and planning all
    /// ask this one question, so each light path is counted exactly once.
    /// Lambertian only: a glossy surface (metallic-roughness) is followed
    /// like a specular one, because the light it reflects depends on where
    /// the incident light comes from, which an irradiance estimate has lost.
    pub fn is_diffuse(&self) -> bool {
        matches!(self, Bsdf::Lambertian { .. })
    }

    /// The reflectance `ρ` that turns irradiance into reflected radiance
    /// (`ρ/π · E`) at a diffuse BSDF ([`Bsdf::is_diffuse`]); zero otherwise.
    pub fn diffuse_albedo(&self) -> Vec3 {
        match self {
            Bsdf::Lambertian { albedo } => *albedo,
            _ => Vec3::ZERO,
        }
    }

    /// `f(wo, wi)` for the non-delta part (zero for mirror and glass).
    /// `n` is the shading normal, `ng` the geometric one: directions on
    /// opposite sides of the geometric surface do not reflect (this keeps
    /// interpolated normals from leaking light through a surface).
    #[inline]
    pub fn eval(&self, wo: Vec3, wi: Vec3, n: Vec3, ng: Vec3) -> Vec3 {
        match *self {
            Bsdf::Lambertian { albedo } => {
                if wo.dot(ng) * wi.dot(ng) <= 0.0 || wo.dot(n) * wi.dot(n) <= 0.0 {
                    Vec3::ZERO
                } else {
                    albedo * FRAC_1_PI
                }
            }
            Bsdf::MetallicRoughness(mr) => {
                Self::two_sided_local(wo, wi, n, ng).map_or(Vec3::ZERO, |(wo, wi)| mr.eval(wo, wi))
            }
            Bsdf::ThinDielectric(t) => {
                Self::interface_local(wo, wi, facing(n, wo), ng).map_or(Vec3::ZERO, |(wo, wi)| t.eval(wo, wi))
            }
            Bsdf::RoughDielectric(r) => Self::interface_local(wo, wi, n, ng)
                .map_or(Vec3::ZERO, |(wo, wi)| r.eval(wo, wi, TransportMode::Radiance)),
            _ => Vec3::ZERO,
        }
    }

    /// Solid-angle pdf with which [`Bsdf::sample`] picks `wi` (zero for deltas).
    #[inline]
    pub fn pdf(&self, wo: Vec3, wi: Vec3, n: Vec3, ng: Vec3) -> f32 {
        match self {
            Bsdf::Lambertian { .. } => {
                if wo.dot(ng) * wi.dot(ng) <= 0.0 {
                    return 0.0;
                }
                let n = if wo.dot(n) < 0.0 { -n } else { n };
                cosine_hemisphere_pdf(wi.dot(n))
            }
            Bsdf::MetallicRoughness(mr) => Self::two_sided_local(wo, wi, n, ng).map_or(0.0, |(wo, wi)| mr.pdf(wo, wi)),
            Bsdf::ThinDielectric(t) => {
                Self::interface_local(wo, wi, facing(n, wo), ng).map_or(0.0, |(wo, wi)| t.pdf(wo, wi))
            }
            Bsdf::RoughDielectric(r) => Self::interface_local(wo, wi, n, ng).map_or(0.0, |(wo, wi)| r.pdf(wo, wi)),
            _ => 0.0,
        }
    }

    /// Samples `wi` given `wo` from `u` (direction) and `uc` (lobe choice).
    /// `None` when the sample carries no energy.
    pub fn sample(&self, wo: Vec3, n: Vec3, ng: Vec3, u: Vec2, uc: f32, mode: TransportMode) -> Option<BsdfSample> {
        match *self {
            Bsdf::Lambertian { albedo } => {
                let n_side = if wo.dot(n) < 0.0 { -n } else { n };
                let local = sample_cosine_hemisphere(u);
                let wi = Frame::from_z(n_side).to_world(local);
                let pdf = cosine_hemisphere_pdf(local.z);
                if pdf <= 0.0 || wo.dot(ng) * wi.dot(ng) <= 0.0 {
                    return None;
                }
                Some(BsdfSample::scattered(wi, albedo, pdf))
            }
            Bsdf::MetallicRoughness(mr) => {
                let frame = Frame::from_z(if wo.dot(n) < 0.0 { -n } else { n });
                let wo_local = frame.to_local(wo);
                let wi_local = mr.sample(wo_local, u, uc)?;
                let wi = frame.to_world(wi_local);
                let pdf = mr.pdf(wo_local, wi_local);
                if pdf <= 0.0 || wo.dot(ng) * wi.dot(ng) <= 0.0 {
                    return None;
                }
                Some(BsdfSample::scattered(
                    wi,
                    mr.eval(wo_local, wi_local) * (wi_local.z / pdf),
                    pdf,
                ))
            }
            Bsdf::ThinDielectric(t) => sample_thin(&t, wo, n, ng, u, uc),
            Bsdf::RoughDielectric(r) => sample_rough(&r, wo, (n, ng), u, uc, mode),
            Bsdf::Mirror { reflectance } => {
                let wi = reflect(wo, n).normalize();
                if wo.dot(ng) * wi.dot(ng) <= 0.0 {
                    return None;
                }
                Some(BsdfSample::delta(wi, reflectance, 1.0))
            }
            Bsdf::Dielectric { ior } => {
                let cos_o = wo.dot(n);
                let r = fresnel_dielectric(cos_o, ior);
                if uc < r {
                    let wi = reflect(wo, n).normalize();
                    return Some(BsdfSample::delta(wi, Vec3::ONE, r));
                }
                // Refraction (Snell): η is the relative ior across the interface.
                let (eta, n_side, cos_i) = if cos_o > 0.0 {
                    (ior, n, cos_o)
                } else {
                    (1.0 / ior, -n, -cos_o)
                };
                let sin2_t = (1.0 - cos_i * cos_i).max(0.0) / (eta * eta);
                if sin2_t >= 1.0 {
                    return None; // unreachable: r = 1 under total internal reflection
                }
                let cos_t = (1.0 - sin2_t).sqrt();
                let wi = (-wo / eta + n_side * (cos_i / eta - cos_t)).normalize();
                let scale = match mode {
                    TransportMode::Radiance => 1.0 / (eta * eta),
                    TransportMode::Importance => 1.0,
                };
                Some(BsdfSample {
                    radiance_scale: scale,
                    ..BsdfSample::delta(wi, Vec3::splat(scale), 1.0 - r)
                })
            }
        }
    }
}

/// `n` flipped to `w`'s side.
#[inline]
fn facing(n: Vec3, w: Vec3) -> Vec3 {
    if w.dot(n) < 0.0 { -n } else { n }
}

/// [`Bsdf::sample`] of a thin wall, in the shading frame on `wo`'s side;
/// the pass-through goes on as `−wo` exactly, and the geometric surface
/// (`ng`) must agree with the shading frame on reflection against
/// transmission.
fn sample_thin(t: &ThinDielectric, wo: Vec3, n: Vec3, ng: Vec3, u: Vec2, uc: f32) -> Option<BsdfSample> {
    let frame = Frame::from_z(facing(n, wo));
    let mut s = t.sample(frame.to_local(wo), u, uc)?;
    if s.pass_through {
        s.wi = -wo;
        return Some(s);
    }
    let reflected = s.wi.z > 0.0;
    s.wi = frame.to_world(s.wi);
    ((wo.dot(ng) * s.wi.dot(ng) > 0.0) == reflected).then_some(s)
}

/// [`Bsdf::sample`] of the rough interface, in the frame of the outward
/// shading normal `n`; the geometric surface (`ng`) must agree with it on
/// reflection against transmission.
fn sample_rough(
    r: &RoughDielectric,
    wo: Vec3,
    (n, ng): (Vec3, Vec3),
    u: Vec2,
    uc: f32,
    mode: TransportMode,
) -> Option<BsdfSample> {
    let frame = Frame::from_z(n);
    let wo_local = frame.to_local(wo);
    let wi_local = r.sample(wo_local, u, uc)?;
    let wi = frame.to_world(wi_local);
    let pdf = r.pdf(wo_local, wi_local);
    let geometric = wo.dot(ng) * wi.dot(ng) > 0.0;
    if pdf <= 0.0 || geometric != (wo_local.z * wi_local.z > 0.0) {
        return None;
    }
    // A refraction's weight holds 1/η′² in radiance mode (η′ the relative
    // index from wo's side), which Russian roulette undoes.
    let radiance_scale = if geometric || mode == TransportMode::Importance {
        1.0
    } else {
        let eta = if wo_local.z > 0.0 { r.ior } else { 1.0 / r.ior };
        1.0 / (eta * eta)
    };
    Some(BsdfSample {
        radiance_scale,
        ..BsdfSample::scattered(wi, r.eval(wo_local, wi_local, mode) * (wi_local.z.abs() / pdf), pdf)
    })
}

#[cfg(test)]
pub(crate) mod tests {
    use super::*;
    use rand_pcg::Pcg32;
    use rand_pcg::rand_core::Rng;

    /// A uniform float in [0, 1) from `r` (24 bits), for the BSDF tests.
    pub(crate) fn uf(r: &mut Pcg32) -> f32 {
        (r.next_u32() >> 8) as f32 / (1u32 << 24) as f32
    }

    #[test]
    fn fresnel_limits() {
        // Normal incidence: ((η−1)/(η+1))².
        assert!((fresnel_dielectric(1.0, 1.5) - 0.04).abs() < 1e-6);
        assert!(fresnel_dielectric(0.3, 1.0) < 1e-12);
        // Beyond the critical angle from inside: total internal reflection.
        let crit = (1.0f32 / 1.5).asin();
        let cos_inside = (crit + 0.05).cos();
        assert_eq!(fresnel_dielectric(-cos_inside, 1.5), 1.0);
        assert!(fresnel_dielectric(-(crit - 0.05).cos(), 1.5) < 1.0);
        // Grazing: everything reflects.
        assert!(fresnel_dielectric(1e-4, 1.5) > 0.99);
    }

    #[test]
    fn lambertian_sample_weight_matches_eval_over_pdf() {
        let b = Bsdf::Lambertian {
            albedo: Vec3::new(0.2, 0.5, 0.8),
        };
        let n = Vec3::new(0.0, 0.6, 0.8);
        let wo = Vec3::new(0.3, 0.2, 0.9).normalize();
        let mut rng = Pcg32::new(1, 1);
        for _ in 0..1000 {
            let s = b
                .sample(
                    wo,
                    n,
                    n,
                    Vec2::new(uf(&mut rng), uf(&mut rng)),
                    0.5,
                    TransportMode::Radiance,
                )
                .unwrap();
            let f = b.eval(wo, s.wi, n, n);
            let expect = f * s.wi.dot(n).abs() / b.pdf(wo, s.wi, n, n);
            assert!((expect - s.weight).abs().max_element() < 1e-4);
        }
    }

    #[test]
    fn lambertian_is_two_sided_and_does_not_transmit() {
        let b = Bsdf::Lambertian { albedo: Vec3::ONE };
        let n = Vec3::Z;
        let below = Vec3::new(0.1, 0.0, -1.0).normalize();
        assert!(b.eval(below, Vec3::new(0.0, 0.3, -1.0).normalize(), n, n).x > 0.0);
        assert_eq!(b.eval(below, Vec3::Z, n, n), Vec3::ZERO);
        let s = b
            .sample(below, n, n, Vec2::new(0.3, 0.7), 0.0, TransportMode::Radiance)
            .unwrap();
        assert!(s.wi.z < 0.0);
    }

    #[test]
    fn dielectric_conserves_energy_in_importance_mode_and_refracts_by_snell() {
        let b = Bsdf::Dielectric { ior: 1.5 };
        let n = Vec3::Z;
        let wo = Vec3::new(0.5, 0.0, 0.866).normalize();
        let mut rng = Pcg32::new(2, 2);
        let (mut refl, mut total) = (0, 20_000);
        for _ in 0..total {
            let s = b
                .sample(wo, n, n, Vec2::ZERO, uf(&mut rng), TransportMode::Importance)
                .unwrap();
            assert_eq!(s.weight, Vec3::ONE);
            if s.wi.z > 0.0 {
                refl += 1;
            } else {
                // sinθt = sinθi / η
                let sin_t = (1.0 - s.wi.z * s.wi.z).sqrt();
                assert!((sin_t - 0.5 / 1.5).abs() < 1e-4);
            }
        }
        let r = fresnel_dielectric(wo.z, 1.5) as f64;
        let got = refl as f64 / total as f64;
        assert!((got - r).abs() < 4.0 * (r * (1.0 - r) / total as f64).sqrt());
        total = 0;
        let _ = total;
    }

    #[test]
    fn ior_one_passes_straight_through() {
        let b = Bsdf::Dielectric { ior: 1.0 };
        let wo = Vec3::new(0.3, -0.2, 0.9).normalize();
        let s = b
            .sample(wo, Vec3::Z, Vec3::Z, Vec2::ZERO, 0.5, TransportMode::Radiance)
            .unwrap();
        assert!((s.wi + wo).length() < 1e-5);
        assert_eq!(s.weight, Vec3::ONE);
    }
}
