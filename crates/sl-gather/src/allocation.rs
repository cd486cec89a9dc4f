//! How many explicit rays a camera sample takes per gather ray, chosen
//! from a pilot of the view (`gather.explicit = "auto"`).
//!
//! The split estimates the indirect light at a gather point in two parts:
//! the low part from `N_L` gather rays into the low map and the high part
//! from `N_H` explicit rays (eq. 3–5). Their variances add, so a pixel's
//! variance falls as `σ_L²/N_L + σ_H²/N_H` while its cost grows as
//! `c_L N_L + c_H N_H`; for a given cost the sum is least at
//! `N_H / N_L = (σ_H / σ_L) · √(c_L / c_H)` (Neyman's optimal allocation of
//! stratified sampling). The paper fixes the share (48 gather and 230
//! explicit rays a pixel, its Fig. 3); the best share depends on the scene:
//! measured at 128 spp on `configs/converge/` (64×48, 100k photons, one
//! gather ray per camera sample), four times the explicit rays leave the
//! sun room's and the spotlight room's error unchanged (1.05e-2 → 1.03e-2,
//! 1.02e-2 → 0.99e-2) and cut the door gap's by 38 % (2.61e-3 → 1.61e-3),
//! whose high part is seen through a 9 cm gap.
//!
//! `σ_L²` and `σ_H²` are the within-point variances of one gather ray's
//! and one explicit ray's reflected radiance (luminance, misses as zeros),
//! averaged over the pilot's gather points: the part of a pixel's variance
//! that more rays of that kind reduce. `c_L / c_H` is a constant
//! ([`GATHER_COST_IN_EXPLICIT_RAYS`]): measured time must not decide an
//! image, which is the same at any thread count and on any machine.
//!
//! Deterministic: pilot point `i` draws from the stream `(seed,
//! PURPOSE_ALLOCATION, i)`, and the variances are summed in point order.
//! Any share is unbiased; only the noise depends on it.

use crate::final_gather::{FinalGather, GatherPoint, GatherScratch, PhotonMaps, SampleState};
use crate::path::RayCounts;
use rayon::prelude::*;
use sl_geometry::sampling::RandomStream;
use sl_scene::{Scene, luminance};
use std::f32::consts::FRAC_1_PI;

/// Purpose of the allocation pilot's random streams.
const PURPOSE_ALLOCATION: u64 = 0xA110;

/// Pilot camera rays across the image's width (the height follows the
/// aspect): 32 × 24 = 768 gather points at 4:3.
pub const ALLOCATION_PILOT_WIDTH: u32 = 32;

/// Rays of each kind at every pilot gather point.
pub const ALLOCATION_RAYS: u32 = 8;

/// What a gather ray costs in explicit rays. A gather ray reads a density
/// estimate where it lands (and bounces once more where it is short); an
/// explicit ray walks the light tree or the voxel table and is tested
/// against its photon. Measured at 128 spp on `configs/converge/` (CPU
/// seconds of four times the rays of one kind, 2 threads): a gather ray
/// 2.23–2.85 µs, an explicit ray 0.35–1.27 µs, ratios 2.1 (door gap), 4.8
/// (sun room), 6.4 (spotlight room); their geometric mean.
pub const GATHER_COST_IN_EXPLICIT_RAYS: f64 = 4.0;

/// The most explicit rays a camera sample takes per gather ray.
pub const MAX_EXPLICIT_PER_GATHER_RAY: u32 = 64;

/// What the allocation pilot measured and chose.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ExplicitShare {
    /// Pilot gather points that gathered (a bounce left for the photon).
    pub points: usize,
    /// `σ_L`: one gather ray's standard deviation (luminance, W/m²/sr).
    pub low_sigma: f64,
    /// `σ_H`: one explicit ray's.
    pub high_sigma: f64,
    /// The optimal `N_H / N_L` (unclamped; infinite when the low part has
    /// no variance and the high part has).
    pub optimum: f64,
    /// Explicit rays per gather ray: the optimum rounded, within
    /// `1..=MAX_EXPLICIT_PER_GATHER_RAY`.
    pub per_gather_ray: u32,
}

impl ExplicitShare {
    /// Measures the share at `points` (the view's pilot gather points) for
    /// `gather`'s estimators over `maps` (which must hold the split's high
    /// part: without one there is nothing to share); `None` when no point
    /// gathers.
    pub fn measure(
        gather: &FinalGather,
        scene: &Scene,
        maps: &PhotonMaps,
        points: &[GatherPoint],
        seed: u64,
    ) -> Option<ExplicitShare> {
        let (global, high) = (maps.global?, maps.high.as_ref()?);
        let pilot = FinalGather {
            explicit_rays: ALLOCATION_RAYS,
            ..*gather
        };
        let variances: Vec<Option<(f64, f64)>> = points
            .par_iter()
            .enumerate()
            .map_init(GatherScratch::default, |scratch, (i, gp)| {
                // No bounce left for a photon: neither part gathers here.
                gather.max_depth.checked_sub(gp.depth + 2)?;
                let mut rng = RandomStream::keyed(seed, PURPOSE_ALLOCATION, i as u64);
                let mut counts = RayCounts::default();
                let mut state = SampleState {
                    rng: &mut rng,
                    counts: &mut counts,
                    scratch,
                };
                let albedo = luminance(scene.bsdf(&gp.hit).diffuse_albedo()) as f64;
                let mut low = Moments::default();
                for _ in 0..ALLOCATION_RAYS {
                    let l = pilot.gather_sample(scene, (maps, global), gp, &mut state);
                    low.add(albedo * luminance(l) as f64);
                }
                let mut high_moments = Moments::default();
                pilot.explicit_samples(scene, high, gp, &mut state, |s| {
                    high_moments.add(albedo * (FRAC_1_PI * luminance(s.irradiance)) as f64);
                });
                high_moments.n = ALLOCATION_RAYS; // rays that brought nothing are zeros
                Some((low.variance(), high_moments.variance()))
            })
            .collect();
        let (mut n, mut low, mut high) = (0usize, 0.0f64, 0.0f64);
        for (l, h) in variances.into_iter().flatten() {
            (n, low, high) = (n + 1, low + l, high + h);
        }
        (n > 0).then(|| ExplicitShare::from_variances(n, low / n as f64, high / n as f64))
    }

    /// The share for mean within-point variances `low` (`σ_L²`) and `high`
    /// (`σ_H²`) over `points` points.
    pub fn from_variances(points: usize, low: f64, high: f64) -> ExplicitShare {
        let (low_sigma, high_sigma) = (low.max(0.0).sqrt(), high.max(0.0).sqrt());
        let optimum = if high_sigma == 0.0 {
            0.0
        } else {
            high_sigma / low_sigma * GATHER_COST_IN_EXPLICIT_RAYS.sqrt()
        };
        let per_gather_ray = if optimum.is_finite() {
            (optimum.round() as u32).clamp(1, MAX_EXPLICIT_PER_GATHER_RAY)
        } else {
            MAX_EXPLICIT_PER_GATHER_RAY
        };
        ExplicitShare {
            points,
            low_sigma,
            high_sigma,
            optimum,
            per_gather_ray,
        }
    }
}

/// Running sums of a point's samples.
#[derive(Clone, Copy, Default)]
struct Moments {
    n: u32,
    sum: f64,
    sum2: f64,
}

impl Moments {
    fn add(&mut self, x: f64) {
        self.n += 1;
        self.sum += x;
        self.sum2 += x * x;
    }

    /// The unbiased sample variance (0 below two samples).
    fn variance(&self) -> f64 {
        if self.n < 2 {
            return 0.0;
        }
        let n = self.n as f64;
        ((self.sum2 - self.sum * self.sum / n) / (n - 1.0)).max(0.0)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_share_follows_the_ratio_of_deviations() {
        // σ_H = 4 σ_L: N_H/N_L = 4·√c.
        let s = ExplicitShare::from_variances(10, 1.0, 16.0);
        assert!((s.optimum - 4.0 * GATHER_COST_IN_EXPLICIT_RAYS.sqrt()).abs() < 1e-12);
        assert_eq!(s.per_gather_ray, s.optimum.round() as u32);
        // A quiet high part takes the least: one ray.
        assert_eq!(ExplicitShare::from_variances(10, 1.0, 1e-6).per_gather_ray, 1);
        assert_eq!(ExplicitShare::from_variances(10, 1.0, 0.0).optimum, 0.0);
        // A noiseless low part and a noisy high one: the most.
        let s = ExplicitShare::from_variances(10, 0.0, 1.0);
        assert!(s.optimum.is_infinite());
        assert_eq!(s.per_gather_ray, MAX_EXPLICIT_PER_GATHER_RAY);
    }

    /// The door gap (its ×1 pass 1 and camera pilot, as the tree's tests
    /// take them): the lamp's room is seen through a 9 cm gap, so most
    /// explicit rays miss and the few that reach bring much — the high part
    /// is the noisier, and the share takes more than one explicit ray per
    /// gather ray (measured: 2.72; 128 spp renders of its converge config
    /// at 1, 2, 4, 8 explicit rays per gather ray read relMSE 2.61e-3,
    /// 2.40e-3, 1.61e-3, 1.51e-3). The same share at one and two threads.
    #[test]
    fn the_door_gap_takes_more_explicit_rays_than_gather_rays_at_any_thread_count() {
        let (scene, pass, points) = crate::final_gather::tests::door_gap();
        let maps = pass.maps(crate::VoxelSelection::Auto, crate::ExplicitTarget::Photon, None);
        let gather = FinalGather {
            max_depth: 16,
            gather_rays: 1,
            explicit_rays: 1,
            secondary_within: crate::SECONDARY_WITHIN,
        };
        let measure = |threads| {
            let pool = rayon::ThreadPoolBuilder::new().num_threads(threads).build().unwrap();
            pool.install(|| ExplicitShare::measure(&gather, &scene, &maps, &points, 7))
                .unwrap()
        };
        let share = measure(1);
        assert_eq!(share, measure(2));
        println!("{share:?}");
        assert!(share.points > points.len() / 2, "{share:?}");
        assert!(share.low_sigma > 0.0 && share.high_sigma > share.low_sigma, "{share:?}");
        assert!((2..=8).contains(&share.per_gather_ray), "{share:?}");
        // Without the high part there is nothing to share.
        let no_high = crate::PhotonMaps { high: None, ..maps };
        assert_eq!(ExplicitShare::measure(&gather, &scene, &no_high, &points, 7), None);
    }

    #[test]
    fn moments_give_the_unbiased_variance() {
        let mut m = Moments::default();
        for x in [1.0, 2.0, 3.0, 4.0] {
            m.add(x);
        }
        assert!((m.variance() - 5.0 / 3.0).abs() < 1e-12);
        m.n = 8; // four zeros more: mean 1.25, Σx² = 30
        assert!((m.variance() - (30.0 - 100.0 / 8.0) / 7.0).abs() < 1e-12);
    }
}
