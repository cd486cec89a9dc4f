//! Lights (pbrt's `Light`) and choosing among them (`LightSampler`).
//!
//! Units follow DESIGN.md: point and spot lights give radiant intensity
//! (W/sr), directional lights irradiance (W/m²), emissive triangles and the
//! environment radiance (W/sr/m²). Emissive triangles emit from their front
//! face only (by winding).

use crate::spectrum::luminance;
use glam::{Vec2, Vec3};
use sl_geometry::sampling::{
    Distribution1d, UNIFORM_SPHERE_PDF, sample_cosine_hemisphere, sample_uniform_disk_concentric,
    sample_uniform_sphere, sample_uniform_triangle,
};
use sl_geometry::{Bounds3, Frame, SurfacePoint, gamma};
use std::f32::consts::PI;

/// One light source.
#[derive(Clone, Debug, PartialEq)]
pub enum Light {
    /// Isotropic point light.
    Point {
        /// Position.
        position: Vec3,
        /// Radiant intensity (W/sr) per channel.
        intensity: Vec3,
    },
    /// Spot light with glTF's smooth angular falloff.
    Spot {
        /// Position.
        position: Vec3,
        /// Unit axis along which it shines.
        direction: Vec3,
        /// Radiant intensity on the axis (W/sr).
        intensity: Vec3,
        /// Falloff: `cos(outerConeAngle)`.
        cos_outer: f32,
        /// Falloff: `1 / max(0.001, cos(inner) − cos(outer))` (glTF spec).
        falloff_scale: f32,
    },
    /// Parallel light from infinitely far away.
    Directional {
        /// Unit direction in which the light travels.
        direction: Vec3,
        /// Irradiance on a surface facing the light (W/m²).
        irradiance: Vec3,
    },
    /// One emissive triangle, emitting from its front face.
    Area {
        /// Index of the triangle in the scene mesh.
        triangle: u32,
        /// The triangle's vertices.
        vertices: [Vec3; 3],
        /// Unit front normal (winding).
        normal: Vec3,
        /// Area (m²).
        area: f32,
        /// Emitted radiance (W/sr/m²).
        radiance: Vec3,
    },
    /// Constant radiance arriving from every direction not blocked by geometry.
    Environment {
        /// Radiance (W/sr/m²).
        radiance: Vec3,
    },
}

/// What a light sample hits: where the shadow ray must reach.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum ShadowTarget {
    /// An exactly known point (point and spot lights).
    Point(Vec3),
    /// A point on a surface, with its error bound (area lights).
    Surface(SurfacePoint),
    /// Infinitely far along `wi` (directional and environment lights).
    Infinite,
}

/// A sampled incident direction towards a light (pbrt `LightLiSample`).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct LightSample {
    /// Unit direction from the reference point towards the light.
    pub wi: Vec3,
    /// Incident radiance along `wi` for area and environment lights; for
    /// delta lights the incident irradiance-like term (I/d², E) to use with
    /// `pdf = 1`.
    pub li: Vec3,
    /// Solid-angle pdf of `wi` (1 for delta lights).
    pub pdf: f32,
    /// True for point, spot and directional lights (no MIS).
    pub is_delta: bool,
    /// Where the shadow ray has to reach unoccluded.
    pub target: ShadowTarget,
}

/// A ray leaving a light (pbrt `SampleLe`), for photon emission. The
/// direction is distributed exactly as the light's emitted power, so every
/// photon of one light carries the same flux.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct EmissionSample {
    /// Where the photon starts (with its error bound and, for surfaces, the
    /// normal to offset along; zero error for points and far discs).
    pub origin: SurfacePoint,
    /// Unit direction of travel.
    pub dir: Vec3,
    /// True when `origin` lies on a scene surface (an emissive triangle) and
    /// the first ray must be spawned off it.
    pub on_surface: bool,
}

/// glTF KHR_lights_punctual spot attenuation: `saturate(cd·scale + offset)²`.
#[inline]
pub fn spot_falloff(cos_theta: f32, cos_outer: f32, falloff_scale: f32) -> f32 {
    let t = ((cos_theta - cos_outer) * falloff_scale).clamp(0.0, 1.0);
    t * t
}

impl Light {
    /// A spot light from glTF's half-angles.
    pub fn spot(position: Vec3, direction: Vec3, intensity: Vec3, inner_cone: f32, outer_cone: f32) -> Self {
        let cos_outer = outer_cone.cos();
        let cos_inner = inner_cone.cos();
        Light::Spot {
            position,
            direction: direction.normalize(),
            intensity,
            cos_outer,
            falloff_scale: 1.0 / (cos_inner - cos_outer).max(0.001),
        }
    }

    /// An emissive triangle light.
    pub fn area(triangle: u32, vertices: [Vec3; 3], radiance: Vec3) -> Self {
        let c = (vertices[1] - vertices[0]).cross(vertices[2] - vertices[0]);
        let area = 0.5 * c.as_dvec3().length() as f32;
        Light::Area {
            triangle,
            vertices,
            normal: c.normalize_or_zero(),
            area,
            radiance,
        }
    }

    /// True for lights that are points or directions (no area).
    pub fn is_delta(&self) -> bool {
        matches!(
            self,
            Light::Point { .. } | Light::Spot { .. } | Light::Directional { .. }
        )
    }

    /// A short name of the light's kind.
    pub fn kind_name(&self) -> &'static str {
        match self {
            Light::Point { .. } => "point",
            Light::Spot { .. } => "spot",
            Light::Directional { .. } => "directional",
            Light::Area { .. } => "emissive triangle",
            Light::Environment { .. } => "environment",
        }
    }

    /// Emitted power (W) per channel. Directional and environment lights
    /// have no finite power; theirs is what crosses a disc (or sphere) of
    /// the scene's bounding radius `scene_radius`, the part that can
    /// reach the scene.
    pub fn power(&self, scene_radius: f32) -> Vec3 {
        match *self {
            Light::Point { intensity, .. } => intensity * 4.0 * PI,
            Light::Spot {
                intensity,
                cos_outer,
                falloff_scale,
                ..
            } => {
                // ∫ falloff dω = 2π[(1 − cosO − w) + w/3], w the falloff band in cos θ.
                let w = (1.0 / falloff_scale).min(1.0 - cos_outer);
                intensity * 2.0 * PI * ((1.0 - cos_outer - w) + w / 3.0)
            }
            Light::Directional { irradiance, .. } => irradiance * PI * scene_radius * scene_radius,
            Light::Area { area, radiance, .. } => radiance * PI * area,
            Light::Environment { radiance } => radiance * 4.0 * PI * PI * scene_radius * scene_radius,
        }
    }

    /// Samples incident light at point `p` (pbrt `SampleLi`); `None` when
    /// this light cannot reach `p` or the sample carries nothing.
    pub fn sample_li(&self, p: Vec3, u: Vec2) -> Option<LightSample> {
        match *self {
            Light::Point { position, intensity } => {
                let d = position - p;
                let d2 = d.length_squared();
                (d2 > 0.0).then(|| LightSample {
                    wi: d / d2.sqrt(),
                    li: intensity / d2,
                    pdf: 1.0,
                    is_delta: true,
                    target: ShadowTarget::Point(position),
                })
            }
            Light::Spot {
                position,
                direction,
                intensity,
                cos_outer,
                falloff_scale,
            } => {
                let d = position - p;
                let d2 = d.length_squared();
                if d2 <= 0.0 {
                    return None;
                }
                let wi = d / d2.sqrt();
                let f = spot_falloff((-wi).dot(direction), cos_outer, falloff_scale);
                (f > 0.0).then(|| LightSample {
                    wi,
                    li: intensity * (f / d2),
                    pdf: 1.0,
                    is_delta: true,
                    target: ShadowTarget::Point(position),
                })
            }
            Light::Directional { direction, irradiance } => Some(LightSample {
                wi: -direction,
                li: irradiance,
                pdf: 1.0,
                is_delta: true,
                target: ShadowTarget::Infinite,
            }),
            Light::Area {
                vertices,
                normal,
                area,
                radiance,
                ..
            } => {
                let b = sample_uniform_triangle(u);
                let (a, c, e) = (vertices[0] * b[0], vertices[1] * b[1], vertices[2] * b[2]);
                let y = a + c + e;
                let y_err = (a.abs() + c.abs() + e.abs()) * gamma(6);
                let d = y - p;
                let d2 = d.length_squared();
                if d2 <= 0.0 || area <= 0.0 {
                    return None;
                }
                let wi = d / d2.sqrt();
                let cos_l = -wi.dot(normal);
                if cos_l <= 0.0 {
                    return None; // p is behind the emitting face
                }
                Some(LightSample {
                    wi,
                    li: radiance,
                    pdf: d2 / (cos_l * area),
                    is_delta: false,
                    target: ShadowTarget::Surface(SurfacePoint {
                        p: y,
                        p_error: y_err,
                        n: normal,
                    }),
                })
            }
            Light::Environment { radiance } => Some(LightSample {
                wi: sample_uniform_sphere(u),
                li: radiance,
                pdf: UNIFORM_SPHERE_PDF,
                is_delta: false,
                target: ShadowTarget::Infinite,
            }),
        }
    }

    /// Samples a photon's origin and direction in proportion to emitted power
    /// (`u1` position, `u2` direction). Directional and environment light
    /// enters through a disc of the scene's bounding radius, placed outside
    /// `bounds` and facing along the light.
    pub fn sample_le(&self, u1: Vec2, u2: Vec2, bounds: &Bounds3) -> Option<EmissionSample> {
        let at = |p: Vec3, dir: Vec3| EmissionSample {
            origin: SurfacePoint::exact(p, dir),
            dir,
            on_surface: false,
        };
        match *self {
            Light::Point { position, .. } => Some(at(position, sample_uniform_sphere(u2))),
            Light::Spot {
                position,
                direction,
                cos_outer,
                falloff_scale,
                ..
            } => {
                // Invert the CDF of the glTF falloff in cos θ: a full-intensity
                // cap [cos_outer + w, 1] and a band [cos_outer, cos_outer + w]
                // where intensity grows as t², t = (cos θ − cos_outer)/w.
                let w = (1.0 / falloff_scale).min(1.0 - cos_outer);
                let cap = 1.0 - cos_outer - w;
                let band = w / 3.0;
                let cos_theta = if u2.x * (cap + band) < cap {
                    1.0 - u2.x * (cap + band)
                } else {
                    let v = ((u2.x * (cap + band) - cap) / band).clamp(0.0, 1.0);
                    // pdf of t ∝ t² → t = v^(1/3), from the outer edge inwards.
                    cos_outer + w * v.cbrt()
                };
                let cos_theta = cos_theta.clamp(-1.0, 1.0);
                let sin_theta = (1.0 - cos_theta * cos_theta).max(0.0).sqrt();
                let phi = 2.0 * PI * u2.y;
                let local = Vec3::new(phi.cos() * sin_theta, phi.sin() * sin_theta, cos_theta);
                Some(at(position, Frame::from_z(direction).to_world(local)))
            }
            Light::Directional { direction, .. } => Some(disc_origin(direction, u1, bounds)),
            Light::Environment { .. } => {
                // Incoming direction uniform on the sphere, through a disc.
                let dir = -sample_uniform_sphere(u2);
                Some(disc_origin(dir, u1, bounds))
            }
            Light::Area {
                vertices, normal, area, ..
            } => {
                if area <= 0.0 {
                    return None;
                }
                let b = sample_uniform_triangle(u1);
                let (a, c, e) = (vertices[0] * b[0], vertices[1] * b[1], vertices[2] * b[2]);
                let dir = Frame::from_z(normal).to_world(sample_cosine_hemisphere(u2));
                Some(EmissionSample {
                    origin: SurfacePoint {
                        p: a + c + e,
                        p_error: (a.abs() + c.abs() + e.abs()) * gamma(6),
                        n: normal,
                    },
                    dir,
                    on_surface: true,
                })
            }
        }
    }

    /// Solid-angle pdf with which [`Light::sample_li`] at `p` would give the
    /// point `y` on this light (area lights) or direction `wi` (environment).
    pub fn pdf_li(&self, p: Vec3, y: Vec3, wi: Vec3) -> f32 {
        match *self {
            Light::Area { normal, area, .. } => {
                let d2 = (y - p).length_squared();
                let cos_l = -wi.dot(normal);
                if cos_l <= 0.0 || area <= 0.0 {
                    0.0
                } else {
                    d2 / (cos_l * area)
                }
            }
            Light::Environment { .. } => UNIFORM_SPHERE_PDF,
            _ => 0.0,
        }
    }
}

/// A photon origin on the disc of the bounding sphere facing `dir`, one
/// radius behind the centre, travelling along `dir`.
fn disc_origin(dir: Vec3, u: Vec2, bounds: &Bounds3) -> EmissionSample {
    let r = bounds.bounding_radius().max(1e-30);
    let frame = Frame::from_z(dir);
    let d = sample_uniform_disk_concentric(u) * r;
    // Start a little beyond the sphere so no geometry lies behind the disc.
    let p = bounds.center() - dir * (r * 1.01) + frame.x * d.x + frame.y * d.y;
    EmissionSample {
        origin: SurfacePoint::exact(p, dir),
        dir,
        on_surface: false,
    }
}

/// Chooses a light in proportion to its power (luminance), as pbrt's
/// `PowerLightSampler`: bright emitters get the shadow rays.
#[derive(Clone, Debug, Default)]
pub struct LightSampler {
    distribution: Option<Distribution1d>,
}

impl LightSampler {
    /// A sampler over `lights` for a scene of bounding radius `scene_radius`.
    pub fn new(lights: &[Light], scene_radius: f32) -> Self {
        Self {
            distribution: Distribution1d::new(lights.iter().map(|l| luminance(l.power(scene_radius)).max(0.0) as f64)),
        }
    }

    /// A light index and its probability; `None` without lights of power.
    #[inline]
    pub fn sample(&self, u: f32) -> Option<(usize, f32)> {
        self.distribution.as_ref().map(|d| {
            let (i, p) = d.sample(u);
            (i, p as f32)
        })
    }

    /// Probability of choosing light `i`.
    #[inline]
    pub fn pmf(&self, i: usize) -> f32 {
        self.distribution.as_ref().map_or(0.0, |d| d.pmf(i) as f32)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn spot_power_matches_numeric_integral() {
        let l = Light::spot(Vec3::ZERO, Vec3::Y, Vec3::ONE, 0.2, 0.5);
        let Light::Spot {
            cos_outer,
            falloff_scale,
            ..
        } = l
        else {
            unreachable!()
        };
        let n = 200_000;
        let mut acc = 0.0f64;
        for i in 0..n {
            let c = -1.0 + 2.0 * (i as f64 + 0.5) / n as f64;
            acc += spot_falloff(c as f32, cos_outer, falloff_scale) as f64 * 2.0 / n as f64;
        }
        let numeric = 2.0 * std::f64::consts::PI * acc;
        assert!((l.power(1.0).x as f64 - numeric).abs() < 1e-3 * numeric);
    }

    /// Spot photons follow the falloff: the histogram of cos θ matches the
    /// normalised intensity profile (χ²-style bound on 20 bins).
    #[test]
    fn spot_emission_follows_the_falloff() {
        let l = Light::spot(Vec3::ZERO, Vec3::Y, Vec3::ONE, 0.15, 0.4);
        let Light::Spot {
            cos_outer,
            falloff_scale,
            ..
        } = l
        else {
            unreachable!()
        };
        let b = Bounds3::from_points([Vec3::splat(-1.0), Vec3::ONE]);
        let (bins, n) = (20usize, 200_000usize);
        let mut hist = vec![0.0f64; bins];
        let mut r = sl_geometry::sampling::RandomStream::keyed(1, 2, 3);
        for _ in 0..n {
            let e = l.sample_le(r.uniform2(), r.uniform2(), &b).unwrap();
            let c = e.dir.dot(Vec3::Y);
            assert!(c >= cos_outer - 1e-5);
            let k = (((c - cos_outer) / (1.0 - cos_outer)) * bins as f32).clamp(0.0, bins as f32 - 1.0) as usize;
            hist[k] += 1.0;
        }
        let mut expect = vec![0.0f64; bins];
        let sub = 200;
        for (k, e) in expect.iter_mut().enumerate() {
            for j in 0..sub {
                let c = cos_outer + (1.0 - cos_outer) * (k as f32 + (j as f32 + 0.5) / sub as f32) / bins as f32;
                *e += spot_falloff(c, cos_outer, falloff_scale) as f64;
            }
        }
        let total: f64 = expect.iter().sum();
        let mut chi2 = 0.0;
        for k in 0..bins {
            let e = expect[k] / total * n as f64;
            if e > 5.0 {
                chi2 += (hist[k] - e).powi(2) / e;
            }
        }
        assert!(chi2 < 50.0, "χ² = {chi2}");
    }

    #[test]
    fn spot_falloff_follows_gltf() {
        let l = Light::spot(Vec3::ZERO, Vec3::Y, Vec3::splat(10.0), 0.1, 0.3);
        let at = |angle: f32| {
            let p = Vec3::new(angle.sin(), angle.cos(), 0.0) * 2.0;
            l.sample_li(p, Vec2::ZERO).map_or(0.0, |s| s.li.x * 4.0)
        };
        assert!((at(0.0) - 10.0).abs() < 1e-4);
        assert!((at(0.099) - 10.0).abs() < 1e-4);
        assert_eq!(at(0.31), 0.0);
        let mid = at(0.2);
        let t = (0.2f32.cos() - 0.3f32.cos()) / (0.1f32.cos() - 0.3f32.cos());
        assert!((mid - 10.0 * t * t).abs() < 1e-3);
    }

    #[test]
    fn area_light_only_lights_its_front() {
        let l = Light::area(0, [Vec3::ZERO, Vec3::X, Vec3::Y], Vec3::ONE);
        assert!(l.sample_li(Vec3::new(0.2, 0.2, 1.0), Vec2::splat(0.3)).is_some());
        assert!(l.sample_li(Vec3::new(0.2, 0.2, -1.0), Vec2::splat(0.3)).is_none());
        assert!((l.power(1.0).x - 0.5 * PI).abs() < 1e-6);
        // pdf_li agrees with sample_li.
        let p = Vec3::new(0.1, 0.3, 0.7);
        let s = l.sample_li(p, Vec2::new(0.4, 0.1)).unwrap();
        let ShadowTarget::Surface(y) = s.target else { panic!() };
        assert!((l.pdf_li(p, y.p, s.wi) - s.pdf).abs() < 1e-4 * s.pdf);
    }

    #[test]
    fn sampler_picks_by_power() {
        let lights = [
            Light::Point {
                position: Vec3::ZERO,
                intensity: Vec3::ONE,
            },
            Light::Point {
                position: Vec3::ZERO,
                intensity: Vec3::splat(3.0),
            },
        ];
        let s = LightSampler::new(&lights, 1.0);
        assert!((s.pmf(0) - 0.25).abs() < 1e-6);
        assert_eq!(s.sample(0.9).unwrap().0, 1);
        assert!(LightSampler::new(&[], 1.0).sample(0.5).is_none());
    }
}
