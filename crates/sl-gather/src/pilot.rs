//! The camera pilot: a low-resolution pass of camera rays (specular chains
//! followed, as the final gather's) to their first diffuse hits — the
//! gather points — and a few cosine gather rays from each to where they
//! land. It tells pass 1 and the explicit rays' selection what the camera
//! sees: the importance-weighted `Eavg` ([`importance_eavg`]) and the
//! points the visibility table learns from (`visibility`).
//!
//! Deterministic: pilot ray `i` draws from the stream keyed by
//! `(seed, PURPOSE_PILOT, i)` and the results are kept in ray order, so
//! the pilot is the same at any thread count.

use crate::dimensions::{CAMERA_PATH, GATHER_WALK};
use crate::final_gather::{GatherPoint, facing};
use crate::walk::{WalkEnd, WalkLimit, walk_to_diffuse};
use glam::{Vec2, Vec3};
use rayon::prelude::*;
use sl_geometry::sampling::{RandomStream, sample_cosine_hemisphere};
use sl_geometry::{Frame, spawn_ray};
use sl_photon::{Estimate, PhotonMap};
use sl_scene::{Camera, Scene, luminance};

/// Purpose of the pilot's random streams (see `RandomStream::keyed`).
const PURPOSE_PILOT: u64 = 0x9170;

/// Pilot camera rays across the image's width for `Eavg` (its height
/// follows the aspect): 64 × 48 = 3,072 rays at 4:3, a few milliseconds.
pub const PILOT_WIDTH: u32 = 64;

/// Gather rays from each pilot gather point.
pub const PILOT_GATHER_RAYS: u32 = 4;

/// What the pilot traces: the view and the bounce budget.
#[derive(Clone, Copy, Debug)]
pub struct PilotSettings {
    /// The camera.
    pub camera: Camera,
    /// The image's aspect (width / height).
    pub aspect: f32,
    /// Camera rays across the width (the height follows the aspect).
    pub width: u32,
    /// The integrator's `max_depth`.
    pub max_depth: u32,
    /// Seed of the streams.
    pub seed: u64,
}

/// A diffuse surface point the pilot reached, with its geometric normal on
/// the side the ray came from (where a density estimate is taken).
#[derive(Clone, Copy, Debug)]
pub struct Landing {
    /// The point.
    pub p: Vec3,
    /// Geometric normal facing the ray.
    pub n: Vec3,
}

/// What the pilot found.
#[derive(Clone, Debug, Default)]
pub struct Pilot {
    /// The camera rays' first diffuse hits, in ray order.
    pub gather_points: Vec<GatherPoint>,
    /// Every diffuse point reached: the gather points and, after each, the
    /// first diffuse hits of its gather rays.
    pub landings: Vec<Landing>,
}

impl Pilot {
    /// Traces the pilot of `s` through `scene` (in the current rayon pool).
    pub fn trace(scene: &Scene, s: &PilotSettings) -> Pilot {
        let aspect = if s.aspect.is_finite() && s.aspect > 0.0 {
            s.aspect
        } else {
            1.0
        };
        let w = s.width.max(1);
        let h = ((w as f32 / aspect).round() as u32).max(1);
        let per_ray: Vec<(Option<GatherPoint>, Vec<Landing>)> = (0..w * h)
            .into_par_iter()
            .map(|i| {
                let mut rng = RandomStream::keyed(s.seed, PURPOSE_PILOT, i as u64);
                let film = Vec2::new((i % w) as f32, (i / w) as f32) + rng.uniform2();
                pilot_ray(scene, s, s.camera.generate_ray(film, w, h), &mut rng)
            })
            .collect();
        let mut pilot = Pilot::default();
        for (point, landings) in per_ray {
            pilot.gather_points.extend(point);
            pilot.landings.extend(landings);
        }
        pilot
    }
}

/// One pilot camera ray: its gather point and the landings of it and its
/// gather rays (none when it reaches no diffuse surface).
fn pilot_ray(
    scene: &Scene,
    s: &PilotSettings,
    ray: sl_geometry::Ray,
    rng: &mut RandomStream,
) -> (Option<GatherPoint>, Vec<Landing>) {
    let WalkEnd::Diffuse(d) =
        walk_to_diffuse(scene, (ray, CAMERA_PATH), WalkLimit::Bounces(s.max_depth), rng, |_| {}).end
    else {
        return (None, Vec::new());
    };
    let n = facing(d.hit.n_shading, d.wo);
    let point = GatherPoint {
        hit: d.hit,
        n,
        depth: d.depth,
    };
    let mut landings = vec![Landing {
        p: d.hit.p,
        n: facing(d.hit.n_geom, d.wo),
    }];
    // Gather rays only where the budget leaves the gather a bounce.
    if let Some(last) = s.max_depth.checked_sub(d.depth + 2) {
        let frame = Frame::from_z(n);
        let sp = d.hit.surface_point();
        for _ in 0..PILOT_GATHER_RAYS {
            let dir = frame.to_world(sample_cosine_hemisphere(rng.uniform2()));
            if dir.dot(d.hit.n_geom) * n.dot(d.hit.n_geom) <= 0.0 {
                continue;
            }
            let walk = walk_to_diffuse(
                scene,
                (spawn_ray(&sp, dir), GATHER_WALK),
                WalkLimit::Vertices(last),
                rng,
                |_| {},
            );
            if let WalkEnd::Diffuse(y) = walk.end {
                landings.push(Landing {
                    p: y.hit.p,
                    n: facing(y.hit.n_geom, y.wo),
                });
            }
        }
    }
    (Some(point), landings)
}

/// `Eavg` weighted by camera importance: the mean luminance irradiance of
/// `map` (estimated with `est`) over the pilot's landings — what the final
/// gather sees, where the paper's eq. 2 averages over every surface of the
/// scene (and so counts a sunlit roof above an interior). `None` when the
/// pilot reached no diffuse surface. The estimates are independent and
/// summed in landing order (f64): the same at any thread count.
pub fn importance_eavg(pilot: &Pilot, map: &PhotonMap, est: &Estimate) -> Option<f64> {
    let landings = &pilot.landings;
    if landings.is_empty() {
        return None;
    }
    // Estimated in Morton order, so queries in a row search nearby photons
    // (a photon map's positions lie in emission order: every candidate a
    // search tests is a cache miss unless a query near it came just
    // before; in pilot order each gather point is followed by its gather
    // rays' landings anywhere in the room). Each estimate is a pure
    // function of its landing, so the order changes no bit of any.
    let order = morton_order(landings);
    let mut irradiance = vec![0.0f64; landings.len()];
    let estimated: Vec<f64> = order
        .par_iter()
        .map_init(Vec::new, |scratch, &i| {
            let l = &landings[i as usize];
            luminance(map.irradiance(l.p, l.n, est, scratch)) as f64
        })
        .collect();
    for (&i, e) in order.iter().zip(estimated) {
        irradiance[i as usize] = e;
    }
    Some(irradiance.iter().sum::<f64>() / irradiance.len() as f64)
}

/// The landings' indices sorted along a Z-order curve through their
/// bounding box (1024 cells an axis; ties by index: deterministic).
fn morton_order(landings: &[Landing]) -> Vec<u32> {
    let (lo, hi) = landings
        .iter()
        .fold((Vec3::INFINITY, Vec3::NEG_INFINITY), |(lo, hi), l| {
            (lo.min(l.p), hi.max(l.p))
        });
    let scale = 1023.0 / (hi - lo).max(Vec3::splat(f32::MIN_POSITIVE));
    // Spreads 10 bits to every third bit.
    let spread = |v: u32| -> u64 {
        let mut x = u64::from(v & 0x3ff);
        x = (x | x << 16) & 0x0300_00ff;
        x = (x | x << 8) & 0x0300_f00f;
        x = (x | x << 4) & 0x030c_30c3;
        (x | x << 2) & 0x0924_9249
    };
    let code = |p: Vec3| {
        // Non-finite points (none from a hit) land in cell 0.
        let c = ((p - lo) * scale).clamp(Vec3::ZERO, Vec3::splat(1023.0)).as_uvec3();
        spread(c.x) | spread(c.y) << 1 | spread(c.z) << 2
    };
    let mut keys: Vec<(u64, u32)> = (0u32..).zip(landings).map(|(i, l)| (code(l.p), i)).collect();
    keys.sort_unstable();
    keys.into_iter().map(|(_, i)| i).collect()
}

#[cfg(test)]
mod tests {
    use super::*;
    use sl_geometry::sampling::RandomStream;
    use sl_photon::Photon;

    /// Estimating in Morton order changes no bit of the mean: each estimate
    /// is the one taken alone in landing order (one scratch buffer reused
    /// across queries in another order must not leak into the next), and
    /// the order visits every landing once.
    #[test]
    fn importance_eavg_is_the_landing_order_mean_bit_for_bit() {
        let mut rng = RandomStream::keyed(7, 1, 0);
        // Photons on a floor and a wall, landings on both, out of order.
        let mut point = |wall: bool| {
            let (u, v) = (rng.uniform(), rng.uniform());
            if wall {
                (Vec3::new(u, v, 0.0), Vec3::Z)
            } else {
                (Vec3::new(u, 0.0, v), Vec3::Y)
            }
        };
        let photons: Vec<Photon> = (0..20_000)
            .map(|i| {
                let (p, n) = point(i % 3 == 0);
                Photon::new(p, n, Vec3::splat(1e-3 * (1 + i % 7) as f32), n, 0)
            })
            .collect();
        let landings: Vec<Landing> = (0..2_000)
            .map(|i| {
                let (p, n) = point(i % 2 == 0);
                Landing { p, n }
            })
            .collect();
        let map = PhotonMap::new(photons, 20_000);
        let est = Estimate {
            k: 20,
            max_radius: 0.05,
        };
        let mut scratch = Vec::new();
        let in_order: Vec<f64> = landings
            .iter()
            .map(|l| luminance(map.irradiance(l.p, l.n, &est, &mut scratch)) as f64)
            .collect();
        let expected = in_order.iter().sum::<f64>() / in_order.len() as f64;
        let pilot = Pilot {
            gather_points: Vec::new(),
            landings,
        };
        let got = importance_eavg(&pilot, &map, &est).expect("landings");
        assert!(expected > 0.0);
        assert_eq!(got.to_bits(), expected.to_bits());
        // The order is a permutation of the landings.
        let mut order = morton_order(&pilot.landings);
        order.sort_unstable();
        assert!(order.iter().copied().eq(0..pilot.landings.len() as u32));
    }
}
