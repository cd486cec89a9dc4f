//! Photon mapping with final gathering (Jensen; paper §2): at a camera
//! ray's first diffuse hit `x`, direct light by light sampling, caustics
//! from the caustic map, and indirect diffuse light by stratified cosine
//! gather rays that read precomputed irradiance where they land. Specular
//! surfaces are followed, from the camera and along gather rays.
//!
//! Every light path is counted once: `L x` by direct sampling, `L S+ x` by
//! the caustic map, `L … D S* x` by gathering (a gather ray that reaches an
//! emitter or escapes adds nothing — direct sampling counted it).

use crate::path::{RayCounts, trace_shadow};
use glam::{Vec2, Vec3};
use sl_geometry::sampling::{RandomStream, sample_cosine_hemisphere};
use sl_geometry::{Frame, Ray, SurfaceInteraction, spawn_ray};
use sl_photon::{Estimate, Neighbour, PhotonMap, PrecomputedIrradiance};
use sl_scene::{Bsdf, Scene, TransportMode};
use std::f32::consts::FRAC_1_PI;

/// The photon maps pass 2 reads.
#[derive(Clone, Copy)]
pub struct PhotonMaps<'a> {
    /// Precomputed irradiance of the global map (`None`: no indirect light,
    /// e.g. when `max_depth` allows no indirect bounce).
    pub global: Option<&'a PrecomputedIrradiance>,
    /// The caustic map and its estimate (`None`: no specular paths).
    pub caustic: Option<(&'a PhotonMap, Estimate)>,
}

/// The final-gather integrator.
#[derive(Clone, Copy, Debug)]
pub struct FinalGather {
    /// Maximum bounces (specular chains included).
    pub max_depth: u32,
    /// Gather rays per camera sample, stratified over the hemisphere.
    pub gather_rays: u32,
}

/// Splits `n` samples into an `nx × ny` grid with `nx·ny = n`, `nx` the
/// largest divisor of `n` not above `√n` (48 → 6×8, 768 → 24×32).
pub fn strata(n: u32) -> (u32, u32) {
    let n = n.max(1);
    let mut nx = (n as f64).sqrt() as u32;
    while nx > 1 && !n.is_multiple_of(nx) {
        nx -= 1;
    }
    (nx.max(1), n / nx.max(1))
}

/// Scratch buffers of one worker, reused across queries.
#[derive(Default)]
pub struct GatherScratch {
    neighbours: Vec<Neighbour>,
}

impl FinalGather {
    /// Radiance along a camera ray.
    pub fn li(
        &self,
        scene: &Scene,
        maps: &PhotonMaps,
        ray: &Ray,
        rng: &mut RandomStream,
        counts: &mut RayCounts,
        scratch: &mut GatherScratch,
    ) -> Vec3 {
        counts.camera += 1;
        let mut ray = *ray;
        let mut beta = Vec3::ONE;
        let mut radiance = Vec3::ZERO;
        for depth in 0..=self.max_depth {
            let Some(hit) = scene.bvh.intersect(&ray, f32::INFINITY) else {
                // Seen directly or through specular surfaces only.
                return radiance + beta * scene.environment();
            };
            let wo = -ray.dir;
            radiance += beta * scene.emitted(&hit, wo);
            let bsdf = scene.bsdf(&hit);
            if let Bsdf::Lambertian { albedo } = bsdf {
                let remaining = self.max_depth - depth;
                if remaining >= 1 {
                    radiance += beta * direct_light(scene, &hit, wo, &bsdf, rng, counts);
                }
                if remaining >= 2 {
                    let n = facing(hit.n_shading, wo);
                    if let Some((map, est)) = &maps.caustic {
                        let e = map.irradiance(hit.p, facing(hit.n_geom, wo), est, &mut scratch.neighbours);
                        radiance += beta * albedo * FRAC_1_PI * e;
                    }
                    if let Some(global) = maps.global {
                        let l = self.gather(scene, global, &hit, n, rng, counts, scratch);
                        radiance += beta * albedo * l;
                    }
                }
                return radiance;
            }
            if depth == self.max_depth {
                break;
            }
            let Some(bs) = bsdf.sample(
                wo,
                hit.n_shading,
                hit.n_geom,
                rng.uniform2(),
                rng.uniform(),
                TransportMode::Radiance,
            ) else {
                break;
            };
            beta *= bs.weight;
            ray = spawn_ray(&hit.surface_point(), bs.wi);
            counts.bounce += 1;
        }
        radiance
    }

    /// Mean radiance arriving at `x` over the cosine-weighted hemisphere of
    /// `n`: `(1/N) Σ L(yᵢ)`, so that `ρ · gather` is the reflected indirect
    /// radiance of a Lambertian `x` (the cosine and π cancel with the pdf).
    #[allow(clippy::too_many_arguments)]
    fn gather(
        &self,
        scene: &Scene,
        global: &PrecomputedIrradiance,
        x: &SurfaceInteraction,
        n: Vec3,
        rng: &mut RandomStream,
        counts: &mut RayCounts,
        scratch: &mut GatherScratch,
    ) -> Vec3 {
        let (nx, ny) = strata(self.gather_rays);
        let frame = Frame::from_z(n);
        let sp = x.surface_point();
        let mut sum = glam::DVec3::ZERO;
        for j in 0..ny {
            for i in 0..nx {
                let u = Vec2::new(
                    (i as f32 + rng.uniform()) / nx as f32,
                    (j as f32 + rng.uniform()) / ny as f32,
                );
                let dir = frame.to_world(sample_cosine_hemisphere(u));
                if dir.dot(x.n_geom) * n.dot(x.n_geom) <= 0.0 {
                    continue; // below the geometric surface: no light from there
                }
                let l = self.gather_ray(scene, global, spawn_ray(&sp, dir), rng, counts, scratch);
                sum += l.as_dvec3();
            }
        }
        (sum / (nx * ny) as f64).as_vec3()
    }

    /// Radiance a gather ray brings back: the precomputed irradiance at its
    /// first diffuse hit `y` times `ρ(y)/π`, following specular surfaces.
    fn gather_ray(
        &self,
        scene: &Scene,
        global: &PrecomputedIrradiance,
        mut ray: Ray,
        rng: &mut RandomStream,
        counts: &mut RayCounts,
        scratch: &mut GatherScratch,
    ) -> Vec3 {
        let mut beta = Vec3::ONE;
        for _ in 0..self.max_depth.max(1) {
            counts.gather += 1;
            let Some(hit) = scene.bvh.intersect(&ray, f32::INFINITY) else {
                return Vec3::ZERO;
            };
            let wo = -ray.dir;
            let bsdf = scene.bsdf(&hit);
            if let Bsdf::Lambertian { albedo } = bsdf {
                let e = global.lookup(hit.p, facing(hit.n_geom, wo), &mut scratch.neighbours);
                return beta * albedo * FRAC_1_PI * e;
            }
            let Some(bs) = bsdf.sample(
                wo,
                hit.n_shading,
                hit.n_geom,
                rng.uniform2(),
                rng.uniform(),
                TransportMode::Radiance,
            ) else {
                return Vec3::ZERO;
            };
            beta *= bs.weight;
            ray = spawn_ray(&hit.surface_point(), bs.wi);
        }
        Vec3::ZERO
    }
}

/// `n` flipped to the side of `w`.
#[inline]
fn facing(n: Vec3, w: Vec3) -> Vec3 {
    if n.dot(w) < 0.0 { -n } else { n }
}

/// Direct light at a diffuse point by one light sample (no MIS: in photon
/// mapping the gather rays never count emission, so light sampling alone
/// carries all direct light).
pub fn direct_light(
    scene: &Scene,
    hit: &SurfaceInteraction,
    wo: Vec3,
    bsdf: &Bsdf,
    rng: &mut RandomStream,
    counts: &mut RayCounts,
) -> Vec3 {
    let ul = rng.uniform();
    let u = rng.uniform2();
    let Some((li, pmf)) = scene.light_sampler.sample(ul) else {
        return Vec3::ZERO;
    };
    let Some(ls) = scene.lights[li].sample_li(hit.p, u) else {
        return Vec3::ZERO;
    };
    let f = bsdf.eval(wo, ls.wi, hit.n_shading, hit.n_geom) * ls.wi.dot(hit.n_shading).abs();
    if f == Vec3::ZERO || ls.li == Vec3::ZERO || !trace_shadow(scene, hit, &ls, counts) {
        return Vec3::ZERO;
    }
    f * ls.li / (pmf * ls.pdf)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn strata_factor_exactly() {
        assert_eq!(strata(48), (6, 8));
        assert_eq!(strata(768), (24, 32));
        assert_eq!(strata(300), (15, 20));
        assert_eq!(strata(7), (1, 7));
        assert_eq!(strata(0), (1, 1));
    }
}
