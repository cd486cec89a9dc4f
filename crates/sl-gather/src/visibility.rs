//! Visibility-aware selection of the high-energy voxels (`VoxelSelection::
//! Visibility`): which voxels each region of gather points can see,
//! learned before pass 2 from explicit rays of the camera pilot's gather
//! points, so that explicit rays are not spent on voxels behind walls (a
//! lamp behind a door: 88 % of the contribution-weighted rays missed) and
//! a gather point weighs only the voxels its region saw, not all of them.
//!
//! A region is a cell of a grid of edge [`REGION_EDGE_IN_VOXELS`] voxel
//! edges, keyed like a voxel by the side its gather normals face (a floor
//! and the wall beside it see different voxels). For each region `R` and
//! voxel `v`, `T` pilot rays run from random pilot gather points of `R` to
//! random photons of `v`, accepted exactly as an explicit photon sample
//! is. The region keeps, per voxel, the hit fraction `v̂_v` of those that
//! could contribute (a voxel none could test: the region's mean), the
//! list of seen voxels (`v̂ > 0`), and a fixed defensive distribution
//! `q_R(v)` ∝ the mean contribution weight over the rays (plus a floor of
//! a thousandth of the mean, so `q_R(v) > 0` for every voxel). Pass 2 at
//! `x` in `R` samples, with `α` = [`DEFENSIVE_FRACTION`],
//!
//! `p_v(x) = α q_R(v) + (1 − α) w_v(x) v̂_v / S(x)`,  `S(x) = Σ_seen w_u(x) v̂_u`
//!
//! (`w_v` the contribution weight; `S = 0`: `p_v = q_R(v)`). Every voxel
//! that may contribute keeps `p_v ≥ α q_R(v) > 0` — also one the few
//! learning rays all missed — and the estimator divides by this `p_v`, so
//! it stays unbiased. A defensive draw of a voxel with `w_v(x) = 0` traces
//! no ray. The cost per gather point is the seen list plus `log N` per ray,
//! not all `N` voxels. Where `x` lies in no learned region,
//! `p_v = w_v / Σ w` (the contribution scheme).
//!
//! Deterministic: regions are visited in key order, region `j` draws from
//! the stream `(seed, PURPOSE_VISIBILITY, j)`, and the table is complete
//! before pass 2 starts.

use crate::final_gather::{GatherPoint, HighEnergy, photon_sample};
use rayon::prelude::*;
use sl_geometry::sampling::RandomStream;
use sl_split::{HighVoxel, VoxelGrid, VoxelKey};
use std::collections::HashMap;

/// Purpose of the learning rays' random streams.
const PURPOSE_VISIBILITY: u64 = 0x7151;

/// A region's edge in voxel edges: large enough to hold pilot gather
/// points, small enough that a door frame separates regions that see
/// different voxels through the gap.
pub const REGION_EDGE_IN_VOXELS: f32 = 4.0;

/// Pilot camera rays across the image's width for learning (the height
/// follows the aspect): 128 × 96 gather points at 4:3.
pub const VISIBILITY_PILOT_WIDTH: u32 = 128;

/// Share of explicit rays drawn from the defensive distribution (the
/// floor of the mixture, see the module doc).
pub const DEFENSIVE_FRACTION: f64 = 0.1;

/// Learning rays per region and voxel: as many as fit this budget, 1 to 4.
const LEARNING_BUDGET: u64 = 1 << 21;

/// More learning rays to each voxel the first ones saw: the few that see a
/// voxel through a door gap are told from the many that see it whole.
const REFINE_RAYS: u32 = 8;

/// What learning cost and found.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct VisibilityStats {
    /// Regions with pilot gather points.
    pub regions: usize,
    /// Learning samples: pilot explicit rays that could contribute (those
    /// that fail the tests before tracing count too, as in pass 2).
    pub rays: u64,
    /// Of those, how many reached their photon.
    pub hits: u64,
    /// Rays per region and voxel.
    pub rays_per_voxel: u32,
    /// Seen voxels summed over the regions.
    pub seen: u64,
}

/// One region's part of the table (see the module doc).
#[derive(Clone, Copy, Debug)]
pub(crate) struct Region<'a> {
    /// `v̂` of every voxel.
    pub visibility: &'a [f32],
    /// The voxels with `v̂ > 0`, in voxel order.
    pub seen: &'a [u32],
    /// The cumulative `q_R` over every voxel, ending at exactly 1.
    pub defensive: &'a [f64],
}

/// One region's learned row.
struct Row {
    visibility: Vec<f32>,
    defensive: Vec<f64>,
    rays: u64,
    hits: u64,
}

/// Learned visibility of every high-energy voxel from every region of
/// pilot gather points.
#[derive(Clone, Debug)]
pub struct VisibilityTable {
    /// The regions' grid.
    grid: VoxelGrid,
    /// Region key → its row.
    rows: HashMap<VoxelKey, u32>,
    /// `v̂`, row-major: one row of `voxels` values per region.
    visibility: Vec<f32>,
    /// Cumulative `q_R`, row-major like `visibility`.
    defensive: Vec<f64>,
    /// The seen voxels of all rows, row `j`'s at `seen_at[j]..seen_at[j + 1]`.
    seen: Vec<u32>,
    seen_at: Vec<usize>,
    /// Voxels per row.
    voxels: usize,
    /// What learning cost and found.
    pub stats: VisibilityStats,
}

impl VisibilityTable {
    /// Learns the table for `high`'s voxels from the pilot's gather points
    /// `points` (in the current rayon pool), with paths of at most
    /// `max_depth` bounces.
    pub fn learn(
        high: &HighEnergy,
        scene: &sl_scene::Scene,
        points: &[GatherPoint],
        max_depth: u32,
        seed: u64,
    ) -> Self {
        let edge = high.split.grid.map_or(1.0, |g| g.edge) * REGION_EDGE_IN_VOXELS;
        let grid = VoxelGrid { edge };
        let mut by_region: HashMap<VoxelKey, Vec<&GatherPoint>> = HashMap::new();
        for p in points {
            by_region.entry(grid.key(p.hit.p, p.n)).or_default().push(p);
        }
        let mut keys: Vec<VoxelKey> = by_region.keys().copied().collect();
        keys.sort();
        let voxels = high.split.voxels.len();
        let cells = (keys.len() * voxels).max(1) as u64;
        let rays_per_voxel = (LEARNING_BUDGET / cells).clamp(1, 4) as u32;
        let learner = Learner {
            high,
            scene,
            max_depth,
            rays_per_voxel,
        };
        let rows: Vec<Row> = keys
            .par_iter()
            .enumerate()
            .map(|(j, key)| {
                let mut rng = RandomStream::keyed(seed, PURPOSE_VISIBILITY, j as u64);
                learner.region(&by_region[key], &mut rng)
            })
            .collect();
        let mut stats = VisibilityStats {
            regions: keys.len(),
            rays_per_voxel,
            ..Default::default()
        };
        let mut table = VisibilityTable {
            grid,
            rows: keys.into_iter().enumerate().map(|(j, k)| (k, j as u32)).collect(),
            visibility: Vec::with_capacity(rows.len() * voxels),
            defensive: Vec::with_capacity(rows.len() * voxels),
            seen: Vec::new(),
            seen_at: vec![0],
            voxels,
            stats,
        };
        for row in rows {
            stats.rays += row.rays;
            stats.hits += row.hits;
            table.push_row(row.visibility, row.defensive);
        }
        stats.seen = table.seen.len() as u64;
        table.stats = stats;
        table
    }

    /// Appends a region's `v̂` and (unnormalised, positive) `q_R` weights.
    fn push_row(&mut self, visibility: Vec<f32>, q: Vec<f64>) {
        let seen = visibility.iter().enumerate().filter(|(_, v)| **v > 0.0);
        self.seen.extend(seen.map(|(i, _)| i as u32));
        self.seen_at.push(self.seen.len());
        let total: f64 = q.iter().sum();
        let mut cdf = 0.0;
        let start = self.defensive.len();
        self.defensive.extend(q.iter().map(|w| {
            cdf += w / total;
            cdf
        }));
        if let Some(last) = self.defensive[start..].last_mut() {
            *last = 1.0;
        }
        self.visibility.extend(visibility);
    }

    /// The learned region of gather point `x` (normal `n`), `None` where no
    /// pilot gather point fell.
    pub(crate) fn region(&self, x: glam::Vec3, n: glam::Vec3) -> Option<Region<'_>> {
        let j = *self.rows.get(&self.grid.key(x, n))? as usize;
        let row = j * self.voxels..(j + 1) * self.voxels;
        Some(Region {
            visibility: &self.visibility[row.clone()],
            seen: &self.seen[self.seen_at[j]..self.seen_at[j + 1]],
            defensive: &self.defensive[row],
        })
    }

    /// A table of one region around `(x, n)` with the given `v̂` and `q_R`
    /// weights per voxel (tests of the selection's pdf).
    #[cfg(test)]
    pub(crate) fn single(
        region_edge: f32,
        (x, n): (glam::Vec3, glam::Vec3),
        visibility: Vec<f32>,
        q: Vec<f64>,
    ) -> Self {
        let grid = VoxelGrid { edge: region_edge };
        let mut table = VisibilityTable {
            grid,
            rows: [(grid.key(x, n), 0)].into_iter().collect(),
            visibility: Vec::new(),
            defensive: Vec::new(),
            seen: Vec::new(),
            seen_at: vec![0],
            voxels: visibility.len(),
            stats: VisibilityStats::default(),
        };
        table.push_row(visibility, q);
        table
    }
}

/// What every region's learning shares.
struct Learner<'a> {
    high: &'a HighEnergy<'a>,
    scene: &'a sl_scene::Scene,
    max_depth: u32,
    rays_per_voxel: u32,
}

impl Learner<'_> {
    /// One learning ray from a random point of `points` to a random photon
    /// of `v`, tallied in `t` (hits, rays that could contribute); returns
    /// the contribution weight of `v` at that point.
    fn try_ray(&self, points: &[&GatherPoint], v: &HighVoxel, t: &mut (u32, u32, f64), rng: &mut RandomStream) -> f64 {
        let x = points[rng.below(points.len() as u32) as usize];
        let w = self.high.weight(x.hit.p, x.n, v);
        if w <= 0.0 {
            return w; // p_v = 0 from here: no ray of pass 2 goes there
        }
        let Some(budget) = self.max_depth.checked_sub(x.depth + 2) else {
            return w;
        };
        let p = self
            .high
            .split
            .sample_photon(v, &self.high.irradiance.map().photons, rng);
        t.1 += 1;
        let (sp, to) = (x.hit.surface_point(), p.position - x.hit.p);
        // The tests explicit_samples makes before tracing: a ray that fails
        // them brings nothing, as one that misses.
        if p.depth() as u32 > budget
            || to.dot(x.hit.n_geom) * x.n.dot(x.hit.n_geom) <= 0.0
            || self.high.is_near(x.hit.p, p.position)
        {
            return w;
        }
        if photon_sample(self.scene, &sp, x.hit.p, x.n, p, v.count, 1.0).is_some() {
            t.0 += 1;
        }
        w
    }

    /// One region's row: `v̂` and the `q_R` weights, its rays and hits.
    fn region(&self, points: &[&GatherPoint], rng: &mut RandomStream) -> Row {
        let voxels = &self.high.split.voxels;
        // (hits, rays that could contribute, summed weight) per voxel.
        let mut tally = vec![(0u32, 0u32, 0.0f64); voxels.len()];
        for (v, t) in voxels.iter().zip(&mut tally) {
            for _ in 0..self.rays_per_voxel {
                t.2 += self.try_ray(points, v, t, rng);
            }
            // The weights of the refining rays stay out of q_R: every voxel
            // is weighed by the same number of rays.
            for _ in 0..if t.0 > 0 { REFINE_RAYS } else { 0 } {
                self.try_ray(points, v, t, rng);
            }
        }
        let (hits, rays, weight) = tally.iter().fold((0u64, 0u64, 0.0f64), |(h, r, w), t| {
            (h + t.0 as u64, r + t.1 as u64, w + t.2)
        });
        let mean = if rays > 0 { hits as f32 / rays as f32 } else { 0.0 };
        let visibility = tally
            .iter()
            .map(|&(h, r, _)| if r > 0 { h as f32 / r as f32 } else { mean })
            .collect();
        // q_R > 0 everywhere: a thousandth of the mean weight (1 when no
        // ray saw any weight: uniform).
        let floor = if weight > 0.0 {
            1e-3 * weight / voxels.len() as f64
        } else {
            1.0
        };
        let defensive = tally.iter().map(|t| t.2 + floor).collect();
        Row {
            visibility,
            defensive,
            rays,
            hits,
        }
    }
}

#[cfg(test)]
pub(crate) mod tests {
    use super::*;
    use crate::final_gather::{FinalGather, GatherScratch, SECONDARY_WITHIN, SampleState};
    use crate::{ExplicitTarget, RayCounts, VoxelSelection};
    use glam::Vec3;
    use sl_geometry::{Ray, TriangleMesh};
    use sl_photon::{Estimate, Photon, PhotonMap, PrecomputedIrradiance};
    use sl_scene::{Material, SceneBuilder};
    use sl_split::{EmaxRule, Split, SplitSettings, split_photons};
    use sl_testkit::chi2::chi2_test;

    /// Hot spots of 100 floor photons (y = 0, facing up) each, spot `s`
    /// in the voxel column of `centres[s]` (around its centre, so a spot
    /// is one voxel) with flux growing with `s`; every photon is high.
    pub(crate) fn hot_spots(centres: &[Vec3]) -> (Split, PrecomputedIrradiance) {
        let grid = VoxelGrid { edge: 0.1 };
        let centres: Vec<Vec3> = centres
            .iter()
            .map(|c| grid.center(grid.cell(*c)) * Vec3::new(1.0, 0.0, 1.0) - Vec3::new(0.018, 0.0, 0.018))
            .collect();
        let n = 100 * centres.len() as u32;
        let photons: Vec<Photon> = (0..n)
            .map(|i| {
                let (s, j) = ((i % centres.len() as u32) as usize, i / centres.len() as u32);
                let jitter = Vec3::new((j % 10) as f32, 0.0, (j / 10) as f32) * 4e-3;
                Photon::new(
                    centres[s] + jitter,
                    Vec3::Y,
                    Vec3::splat(1e-3 * (1 + s) as f32),
                    Vec3::Y,
                    0,
                )
            })
            .collect();
        let settings = SplitSettings {
            voxel_edge: 0.1,
            pilot_fraction: 1.0,
            emax: EmaxRule::Absolute(0.0),
            eavg: None,
        };
        let split = split_photons(&photons, photons.len(), 1.0, &settings);
        assert_eq!(split.voxels.len(), centres.len(), "one voxel per spot");
        let estimate = Estimate { k: 10, max_radius: 0.1 };
        let irradiance =
            PrecomputedIrradiance::build_split(PhotonMap::new(photons, n as u64), split.is_high.clone(), 4, &estimate);
        (split, irradiance)
    }

    pub(crate) fn high<'a>(
        (split, irradiance): &'a (Split, PrecomputedIrradiance),
        selection: VoxelSelection,
        visibility: Option<&'a VisibilityTable>,
    ) -> HighEnergy<'a> {
        HighEnergy {
            split,
            irradiance,
            selection,
            target: ExplicitTarget::Photon,
            near_distance: 0.2,
            visibility,
            tree: None,
        }
    }

    /// issue 14: the visibility-aware selection draws each voxel with the
    /// probability it returns, and that is the module's defensive mixture
    /// (χ² over 200,000 draws); every voxel keeps `p_v ≥ α q_R(v) > 0`, also
    /// the unseen ones; outside the learned region the scheme is the
    /// contribution's.
    #[test]
    fn selection_pdf_is_the_defensive_mixture() {
        let centres: Vec<Vec3> = (0..8)
            .map(|s| Vec3::new((s % 4) as f32 * 0.5, 0.0, (s / 4) as f32 * 0.5))
            .collect();
        let pass = hot_spots(&centres);
        let (x, n) = (Vec3::new(0.7, 1.0, 0.2), -Vec3::Y);
        let vis = vec![0.9, 0.0, 0.5, 0.02, 1.0, 0.3, 0.0, 0.7];
        let q = vec![3.0, 1.0, 2.0, 0.5, 4.0, 1.0, 0.25, 2.0];
        let table = VisibilityTable::single(0.8, (x, n), vis.clone(), q.clone());
        let h = high(&pass, VoxelSelection::Visibility, Some(&table));
        let w: Vec<f64> = pass.0.voxels.iter().map(|v| h.weight(x, n, v)).collect();
        assert!(w.iter().all(|&w| w > 0.0), "{w:?}");
        let sum_q: f64 = q.iter().sum();
        let sum_wv: f64 = w.iter().zip(&vis).map(|(w, v)| w * *v as f64).sum();
        let a = DEFENSIVE_FRACTION;
        let claimed: Vec<f64> = (0..w.len())
            .map(|i| a * q[i] / sum_q + (1.0 - a) * w[i] * vis[i] as f64 / sum_wv)
            .collect();
        assert!((claimed.iter().sum::<f64>() - 1.0).abs() < 1e-12);
        let mut scratch = GatherScratch::default();
        let sampler = h.voxel_sampler(x, n, &mut scratch).unwrap();
        let mut rng = RandomStream::keyed(1, 2, 3);
        let draws = 200_000;
        let mut observed = vec![0.0; centres.len()];
        for _ in 0..draws {
            let (i, p_v) = h
                .sample_voxel(&sampler, (x, n), rng.uniform() as f64, &mut scratch)
                .unwrap();
            assert!(
                (p_v - claimed[i]).abs() <= 1e-9,
                "voxel {i}: p_v {p_v} claimed {}",
                claimed[i]
            );
            observed[i] += 1.0;
        }
        for i in [1, 6] {
            assert!(
                claimed[i] >= a * q[i] / sum_q * (1.0 - 1e-12),
                "the defensive floor of unseen voxel {i}"
            );
            assert!(observed[i] > 0.0, "unseen voxel {i} is drawn");
        }
        let expected: Vec<f64> = claimed.iter().map(|p| p * draws as f64).collect();
        chi2_test(&observed, &expected).unwrap();
        // Another region (none learned) or another scheme: w_v / Σ w.
        for (y, sel) in [
            (x + Vec3::X * 5.0, VoxelSelection::Visibility),
            (x, VoxelSelection::Contribution),
        ] {
            let other = high(&pass, sel, Some(&table));
            let sampler = other.voxel_sampler(y, n, &mut scratch).unwrap();
            let w_y: Vec<f64> = pass.0.voxels.iter().map(|v| other.weight(y, n, v)).collect();
            let total: f64 = w_y.iter().sum();
            let mut below = 0.0;
            for (i, w) in w_y.iter().enumerate() {
                let (j, p) = other
                    .sample_voxel(&sampler, (y, n), (below + 0.5 * w) / total, &mut scratch)
                    .unwrap();
                assert!(j == i && (p - w / total).abs() < 1e-12, "{sel:?} voxel {i}");
                below += w;
            }
        }
    }

    /// The mean of 50 batches of `fg`'s explicit rays from `x` (red
    /// channel), its standard error, and the rays' counts; batch `b` draws
    /// from the stream `(seed, seed, b)`.
    pub(crate) fn explicit_batches(
        fg: &FinalGather,
        (scene, x): (&sl_scene::Scene, &GatherPoint),
        h: &HighEnergy,
        seed: u64,
    ) -> (f64, f64, RayCounts) {
        let (mut counts, mut scratch) = (RayCounts::default(), GatherScratch::default());
        let means: Vec<f64> = (0..50)
            .map(|b| {
                let mut sum = 0.0f64;
                let mut rng = RandomStream::keyed(seed, seed, b);
                let mut state = SampleState {
                    rng: &mut rng,
                    counts: &mut counts,
                    scratch: &mut scratch,
                };
                fg.explicit_samples(scene, h, x, &mut state, |s| sum += s.irradiance.x as f64);
                sum / fg.explicit_rays as f64
            })
            .collect();
        let mean = means.iter().sum::<f64>() / means.len() as f64;
        let var = means.iter().map(|m| (m - mean).powi(2)).sum::<f64>() / (means.len() - 1) as f64;
        (mean, (var / means.len() as f64).sqrt(), counts)
    }

    /// A box room split by a wall at x = 0 (floor y = 0, ceiling y = 2):
    /// two hot spots left of it, two right, gather points on the left
    /// half of the ceiling.
    pub(crate) fn walled_room() -> (sl_scene::Scene, Vec<GatherPoint>) {
        let quad = |a: Vec3, b: Vec3, c: Vec3, d: Vec3| [a, b, c, d];
        let quads = [
            quad(
                Vec3::new(-2.0, 0.0, -1.0),
                Vec3::new(2.0, 0.0, -1.0),
                Vec3::new(2.0, 0.0, 1.0),
                Vec3::new(-2.0, 0.0, 1.0),
            ),
            quad(
                Vec3::new(-2.0, 2.0, -1.0),
                Vec3::new(2.0, 2.0, -1.0),
                Vec3::new(2.0, 2.0, 1.0),
                Vec3::new(-2.0, 2.0, 1.0),
            ),
            quad(
                Vec3::new(0.0, 0.0, -1.0),
                Vec3::new(0.0, 2.0, -1.0),
                Vec3::new(0.0, 2.0, 1.0),
                Vec3::new(0.0, 0.0, 1.0),
            ),
        ];
        let positions: Vec<Vec3> = quads.iter().flatten().copied().collect();
        let indices: Vec<[u32; 3]> = (0..quads.len() as u32)
            .flat_map(|q| [[4 * q, 4 * q + 1, 4 * q + 2], [4 * q, 4 * q + 2, 4 * q + 3]])
            .collect();
        let ids = vec![0; indices.len()];
        let scene = SceneBuilder {
            mesh: TriangleMesh::from_triangles(positions, indices, ids),
            materials: vec![Material::lambertian("white", Vec3::splat(0.5))],
            ..Default::default()
        }
        .build(1.0);
        let points = (0..64)
            .filter_map(|i| {
                let p = Vec3::new(-1.9 + (i % 8) as f32 * 0.22, 1.0, -0.8 + (i / 8) as f32 * 0.22);
                let hit = scene.bvh.intersect(&Ray::new(p, Vec3::Y), f32::INFINITY)?;
                Some(GatherPoint {
                    hit,
                    n: -Vec3::Y,
                    depth: 0,
                })
            })
            .collect();
        (scene, points)
    }

    /// issue 14: behind a wall. The learned table sees the two spots on the
    /// gather points' side and not the two behind the wall, whatever the
    /// thread count; explicit rays then miss far less than with the
    /// contribution alone, and the high part's mean is the same (unbiased).
    #[test]
    fn learns_what_a_wall_hides_and_stays_unbiased() {
        let centres = [
            Vec3::new(-1.2, 0.0, -0.3),
            Vec3::new(-0.7, 0.0, 0.4),
            Vec3::new(0.8, 0.0, -0.2),
            Vec3::new(1.3, 0.0, 0.5),
        ];
        let pass = hot_spots(&centres);
        let (scene, points) = walled_room();
        assert_eq!(points.len(), 64);
        let plain = high(&pass, VoxelSelection::Visibility, None);
        let learn = |threads| {
            rayon::ThreadPoolBuilder::new()
                .num_threads(threads)
                .build()
                .unwrap()
                .install(|| VisibilityTable::learn(&plain, &scene, &points, 16, 7))
        };
        let table = learn(1);
        let again = learn(3);
        assert_eq!(
            (&table.visibility, &table.defensive, &table.seen),
            (&again.visibility, &again.defensive, &again.seen),
            "the same table at any thread count"
        );
        assert!(table.stats.regions >= 2, "{:?}", table.stats);
        for row in table.visibility.chunks(centres.len()) {
            // Voxels are in key order: the two left spots first (lower x cells).
            assert!(row[0] > 0.6 && row[1] > 0.6, "left spots seen: {row:?}");
            assert!(row[2] == 0.0 && row[3] == 0.0, "right spots hidden: {row:?}");
        }
        // Explicit rays from one gather point: misses and the mean of the
        // high part under both schemes (4,000 rays each, 50 batches).
        let fg = FinalGather {
            max_depth: 16,
            gather_rays: 1,
            explicit_rays: 4000,
            secondary_within: SECONDARY_WITHIN,
        };
        let x = points[27];
        let run = |selection| {
            let (mean, sigma, counts) = explicit_batches(&fg, (&scene, &x), &high(&pass, selection, Some(&table)), 9);
            (mean, sigma, counts.explicit_missed as f64 / counts.explicit as f64)
        };
        let (m_c, s_c, miss_c) = run(VoxelSelection::Contribution);
        let (m_v, s_v, miss_v) = run(VoxelSelection::Visibility);
        assert!(miss_c > 0.3, "the contribution alone aims behind the wall: {miss_c}");
        assert!(miss_v < 0.15, "the learned visibility does not: {miss_v}");
        assert!(
            m_c > 0.0 && (m_c - m_v).abs() < 4.0 * (s_c * s_c + s_v * s_v).sqrt(),
            "{m_c} ± {s_c} vs {m_v} ± {s_v}"
        );
    }
}
