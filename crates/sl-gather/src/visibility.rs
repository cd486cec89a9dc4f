//! Visibility-aware selection of the high-energy voxels (`VoxelSelection::
//! Visibility`): how much of each node of the light tree each region of
//! gather points can see, learned before pass 2 from explicit rays of the
//! camera pilot's gather points and folded into the tree's walk (Vévoda,
//! Kondapaneni and Křivánek 2018 learn light-tree nodes' visibility per
//! region the same way), so that explicit rays are not spent on voxels
//! behind walls (a lamp behind a door: 93 % of the tree's rays missed)
//! and a gather point still draws in `O(log n)`.
//!
//! A region is a cell of a grid of edge [`REGION_EDGE_IN_VOXELS`] voxel
//! edges, keyed like a voxel by the side its gather normals face (a floor
//! and the wall beside it see different voxels). Each region traces
//! learning rays: from a random pilot gather point of the region, the
//! plain tree walk draws a voxel and a random photon of it, accepted
//! exactly as an explicit photon sample is. Every node the walk entered
//! tallies the ray, and a hit if it reached its photon; a walk that ends
//! at two culled children, or a photon the tests before tracing reject,
//! is a ray that brought nothing (the waste counted, not hidden). A
//! node's factor is its hit fraction shrunk towards its parent's,
//! `f_c = (hits_c + κ f_parent) / (rays_c + κ)` ([`PRIOR_RAYS`] = κ; the
//! root's parent ½), so a node few rays entered takes its parent's and
//! every factor is positive (at least [`FACTOR_MIN`]). Pass 2 at `x` in `R` samples, with `α` =
//! [`DEFENSIVE_FRACTION`],
//!
//! `p_v(x) = α p_tree(v | x) + (1 − α) p_f(v | x)`,
//!
//! `p_tree` the plain walk's probability (the product of `I_c / (I_l + I_r)`
//! along the path, `I` the importance at `x`) and `p_f` the walk's with
//! every child's importance times its factor (`I_c f_c / (I_l f_l + I_r
//! f_r)`). Both are positive exactly where the tree's is, so every voxel
//! that may contribute keeps `p_v ≥ α p_tree > 0` — also one that every
//! learning ray missed — and the estimator divides by this `p_v`, so it
//! stays unbiased; the defensive part bounds the weight `1/p_v` by `1/α`
//! times the tree's. Where `x` lies in no learned region, `p_v = p_tree`.
//!
//! Deterministic: regions are visited in key order, region `j` draws from
//! the stream `(seed, PURPOSE_VISIBILITY, j)`, and the table is complete
//! before pass 2 starts.

use crate::final_gather::{GatherPoint, HighEnergy, photon_sample};
use rayon::prelude::*;
use sl_geometry::sampling::RandomStream;
use sl_split::{LightTree, TreeWalk, VoxelGrid, VoxelKey};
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

/// Share of explicit rays drawn by the plain tree walk (the defensive
/// part of the mixture, see the module doc).
pub const DEFENSIVE_FRACTION: f64 = 0.1;

/// Learning draws in all, shared by the regions (a quarter of a million
/// cost about what pass 2 of the door gap's 64×48 bias render does; at 4×
/// this budget its misses fell only from 41 % to 37 %) ...
const LEARNING_BUDGET: u64 = 1 << 19;

/// ... each taking at least this many and at most [`MAX_REGION_RAYS`].
const MIN_REGION_RAYS: u32 = 256;
/// See [`MIN_REGION_RAYS`].
const MAX_REGION_RAYS: u32 = 8192;

/// Learning rays from one pilot gather point (its tree weighings shared).
const RAYS_PER_POINT: u32 = 8;

/// κ: the pseudo-rays by which a node's factor leans on its parent's.
pub const PRIOR_RAYS: f32 = 2.0;

/// The smallest factor: a chain of nodes that every ray missed shrinks
/// each by `κ / (rays + κ)`, which must not underflow to a pair of zeros.
const FACTOR_MIN: f32 = 1e-6;

/// What learning cost and found.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct VisibilityStats {
    /// Regions with pilot gather points.
    pub regions: usize,
    /// Learning draws: walks that ended at culled children, photons the
    /// tests before tracing reject, and rays traced.
    pub rays: u64,
    /// Of those, how many reached their photon.
    pub hits: u64,
    /// Draws per region.
    pub rays_per_region: u32,
}

/// Learned visibility of every node of the light tree from every region of
/// pilot gather points.
#[derive(Clone, Debug)]
pub struct VisibilityTable {
    /// The regions' grid.
    grid: VoxelGrid,
    /// Region key → its row.
    rows: HashMap<VoxelKey, u32>,
    /// The factors `f`, row-major: one row of `nodes` values per region.
    factor: Vec<f32>,
    /// Nodes of the tree (values per row).
    nodes: usize,
    /// What learning cost and found.
    pub stats: VisibilityStats,
}

impl VisibilityTable {
    /// Learns the table for `high`'s light tree from the pilot's gather
    /// points `points` (in the current rayon pool), with paths of at most
    /// `max_depth` bounces; `None` without a tree.
    pub fn learn(
        high: &HighEnergy,
        scene: &sl_scene::Scene,
        points: &[GatherPoint],
        max_depth: u32,
        seed: u64,
    ) -> Option<Self> {
        let tree = high.tree?;
        let edge = high.split.grid.map_or(1.0, |g| g.edge) * REGION_EDGE_IN_VOXELS;
        let grid = VoxelGrid { edge };
        let mut by_region: HashMap<VoxelKey, Vec<&GatherPoint>> = HashMap::new();
        for p in points {
            by_region.entry(grid.key(p.hit.p, p.n)).or_default().push(p);
        }
        let mut keys: Vec<VoxelKey> = by_region.keys().copied().collect();
        keys.sort();
        let rays_per_region =
            (LEARNING_BUDGET / keys.len().max(1) as u64).clamp(MIN_REGION_RAYS as u64, MAX_REGION_RAYS as u64) as u32;
        let learner = Learner {
            high,
            tree,
            scene,
            max_depth,
            rays: rays_per_region,
        };
        let rows: Vec<(Vec<f32>, u64, u64)> = keys
            .par_iter()
            .enumerate()
            .map(|(j, key)| {
                let mut rng = RandomStream::keyed(seed, PURPOSE_VISIBILITY, j as u64);
                learner.region(&by_region[key], &mut rng)
            })
            .collect();
        let mut table = VisibilityTable {
            grid,
            rows: keys.iter().enumerate().map(|(j, k)| (*k, j as u32)).collect(),
            factor: Vec::with_capacity(rows.len() * tree.len()),
            nodes: tree.len(),
            stats: VisibilityStats {
                regions: keys.len(),
                rays_per_region,
                ..Default::default()
            },
        };
        for (factor, rays, hits) in rows {
            table.stats.rays += rays;
            table.stats.hits += hits;
            table.factor.extend(factor);
        }
        Some(table)
    }

    /// The factors of the learned region of gather point `x` (normal `n`),
    /// one per tree node; `None` where no pilot gather point fell.
    pub(crate) fn region(&self, x: glam::Vec3, n: glam::Vec3) -> Option<&[f32]> {
        let j = *self.rows.get(&self.grid.key(x, n))? as usize;
        Some(&self.factor[j * self.nodes..(j + 1) * self.nodes])
    }

    /// A table of one region around `(x, n)` with the given factors, one
    /// per tree node (tests of the selection's pdf).
    #[cfg(test)]
    pub(crate) fn single(region_edge: f32, (x, n): (glam::Vec3, glam::Vec3), factor: Vec<f32>) -> Self {
        let grid = VoxelGrid { edge: region_edge };
        VisibilityTable {
            grid,
            rows: [(grid.key(x, n), 0)].into_iter().collect(),
            nodes: factor.len(),
            factor,
            stats: VisibilityStats::default(),
        }
    }
}

/// What every region's learning shares.
struct Learner<'a> {
    high: &'a HighEnergy<'a>,
    tree: &'a LightTree,
    scene: &'a sl_scene::Scene,
    max_depth: u32,
    /// Draws per region.
    rays: u32,
}

impl Learner<'_> {
    /// Whether the explicit sample of the voxel the walk drew from `x`, at
    /// a random photon of it, reaches its photon (the tests
    /// `explicit_samples` makes before tracing: a photon that fails them
    /// brings nothing, as a ray that misses).
    fn reaches(&self, x: &GatherPoint, voxel: usize, rng: &mut RandomStream) -> bool {
        let Some(budget) = self.max_depth.checked_sub(x.depth + 2) else {
            return false;
        };
        let v = &self.high.split.voxels[voxel];
        let p = self
            .high
            .split
            .sample_photon(v, &self.high.irradiance.map().photons, rng);
        let (sp, to) = (x.hit.surface_point(), p.position - x.hit.p);
        if p.depth() as u32 > budget
            || to.dot(x.hit.n_geom) * x.n.dot(x.hit.n_geom) <= 0.0
            || self.high.is_near(x.hit.p, p.position)
        {
            return false;
        }
        photon_sample(self.scene, &sp, x.hit.p, x.n, p, v.count, 1.0).is_some()
    }

    /// One region's factors (module doc), its draws and hits.
    fn region(&self, points: &[&GatherPoint], rng: &mut RandomStream) -> (Vec<f32>, u64, u64) {
        let nodes = self.tree.len();
        // (rays, hits) per node.
        let mut tally = vec![(0u32, 0u32); nodes];
        let (mut walk, mut path) = (TreeWalk::default(), Vec::new());
        let (mut rays, mut hits) = (0u64, 0u64);
        for _ in 0..self.rays.div_ceil(RAYS_PER_POINT) {
            let x = points[rng.below(points.len() as u32) as usize];
            if self.tree.begin(&self.high.receiver(x.hit.p, x.n), &mut walk) <= 0.0 {
                continue; // nothing to draw from here, in pass 2 neither
            }
            for _ in 0..RAYS_PER_POINT {
                let u = rng.uniform() as f64 + rng.uniform() as f64 / (1u64 << 24) as f64;
                let drawn = self.tree.sample_path(u, &mut walk, &mut path);
                let hit = drawn.is_some_and(|(v, _)| self.reaches(x, v, rng));
                for &i in &path {
                    tally[i as usize].0 += 1;
                    tally[i as usize].1 += u32::from(hit);
                }
                rays += 1;
                hits += u64::from(hit);
            }
        }
        let mut factor = vec![0.0f32; nodes];
        for i in 0..nodes {
            let prior = if i == 0 { 0.5 } else { factor[self.tree.parent(i)] };
            let (r, h) = tally[i];
            factor[i] = ((h as f32 + PRIOR_RAYS * prior) / (r as f32 + PRIOR_RAYS)).max(FACTOR_MIN);
        }
        (factor, rays, hits)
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
    /// `α p_tree + (1 − α) p_f` (χ² over 200,000 draws; the same draws
    /// fail against `p_f` alone); every voxel keeps `p_v ≥ α p_tree > 0`,
    /// also those under nodes of the smallest factor; outside the learned
    /// region the scheme is the plain tree's.
    #[test]
    fn selection_pdf_is_the_defensive_mixture() {
        let centres: Vec<Vec3> = (0..8)
            .map(|s| Vec3::new((s % 4) as f32 * 0.5, 0.0, (s / 4) as f32 * 0.5))
            .collect();
        let pass = hot_spots(&centres);
        let tree = LightTree::build(&pass.0.voxels);
        let (x, n) = (Vec3::new(0.7, 1.0, 0.2), -Vec3::Y);
        let factor: Vec<f32> = (0..tree.len())
            .map(|i| [0.9, FACTOR_MIN, 0.5, 0.02, 1.0, 0.3, FACTOR_MIN][i % 7])
            .collect();
        let table = VisibilityTable::single(0.8, (x, n), factor.clone());
        let h = HighEnergy {
            tree: Some(&tree),
            ..high(&pass, VoxelSelection::Visibility, Some(&table))
        };
        let mut scratch = GatherScratch::default();
        let sampler = h.voxel_sampler(x, n, &mut scratch).unwrap();
        assert!(matches!(sampler, crate::final_gather::VoxelSampler::Learned { .. }));
        let a = DEFENSIVE_FRACTION;
        let pdfs: Vec<(f64, f64)> = (0..centres.len())
            .map(|i| tree.pdfs(i, &mut scratch.tree_walk, &factor))
            .collect();
        let claimed: Vec<f64> = pdfs.iter().map(|(p, f)| a * p + (1.0 - a) * f).collect();
        assert!((claimed.iter().sum::<f64>() - 1.0).abs() < 1e-9, "{claimed:?}");
        assert!(pdfs.iter().all(|&(p, _)| p > 0.0), "{pdfs:?}");
        let mut rng = RandomStream::keyed(1, 2, 3);
        let draws = 200_000;
        let mut observed = vec![0.0; centres.len()];
        for _ in 0..draws {
            let u = sampler.uniform(&mut rng);
            let (i, p_v) = h.sample_voxel(&sampler, u, &mut scratch).unwrap();
            assert!(
                (p_v - claimed[i]).abs() <= 1e-9 * claimed[i],
                "voxel {i}: p_v {p_v} claimed {}",
                claimed[i]
            );
            assert!(p_v >= a * pdfs[i].0 * (1.0 - 1e-12), "the defensive floor of voxel {i}");
            observed[i] += 1.0;
        }
        let expected: Vec<f64> = claimed.iter().map(|p| p * draws as f64).collect();
        chi2_test(&observed, &expected).unwrap();
        let scaled_only: Vec<f64> = pdfs.iter().map(|p| p.1 * draws as f64).collect();
        assert!(chi2_test(&observed, &scaled_only).is_err(), "the test can fail");
        // Another region (none learned) or another scheme: the plain tree.
        for (y, sel) in [
            (x + Vec3::X * 5.0, VoxelSelection::Visibility),
            (x, VoxelSelection::Tree),
        ] {
            let other = HighEnergy {
                tree: Some(&tree),
                ..high(&pass, sel, Some(&table))
            };
            let sampler = other.voxel_sampler(y, n, &mut scratch).unwrap();
            assert!(matches!(sampler, crate::final_gather::VoxelSampler::Tree(_)), "{sel:?}");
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
    /// gather points' side and not the two behind the wall (their leaves'
    /// factors), whatever the thread count; explicit rays then miss far
    /// less than with the plain tree, and the high part's mean is the same
    /// (unbiased).
    #[test]
    fn learns_what_a_wall_hides_and_stays_unbiased() {
        let centres = [
            Vec3::new(-1.2, 0.0, -0.3),
            Vec3::new(-0.7, 0.0, 0.4),
            Vec3::new(0.8, 0.0, -0.2),
            Vec3::new(1.3, 0.0, 0.5),
        ];
        let pass = hot_spots(&centres);
        let tree = LightTree::build(&pass.0.voxels);
        let (scene, points) = walled_room();
        assert_eq!(points.len(), 64);
        let plain = HighEnergy {
            tree: Some(&tree),
            ..high(&pass, VoxelSelection::Visibility, None)
        };
        let learn = |threads| {
            rayon::ThreadPoolBuilder::new()
                .num_threads(threads)
                .build()
                .unwrap()
                .install(|| VisibilityTable::learn(&plain, &scene, &points, 16, 7).unwrap())
        };
        let table = learn(1);
        let again = learn(3);
        assert_eq!(table.factor, again.factor, "the same table at any thread count");
        assert!(table.stats.regions >= 2, "{:?}", table.stats);
        for row in table.factor.chunks(tree.len()) {
            // Voxels are in key order: the two left spots first (lower x cells).
            let leaf = |v: usize| row[tree.leaf(v)];
            assert!(leaf(0) > 0.6 && leaf(1) > 0.6, "left spots seen: {row:?}");
            assert!(leaf(2) < 0.05 && leaf(3) < 0.05, "right spots hidden: {row:?}");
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
            let h = HighEnergy {
                tree: Some(&tree),
                ..high(&pass, selection, Some(&table))
            };
            let (mean, sigma, counts) = explicit_batches(&fg, (&scene, &x), &h, 9);
            (mean, sigma, counts.explicit_missed as f64 / counts.explicit as f64)
        };
        let (m_c, s_c, miss_c) = run(VoxelSelection::Tree);
        let (m_v, s_v, miss_v) = run(VoxelSelection::Visibility);
        assert!(miss_c > 0.3, "the tree alone aims behind the wall: {miss_c}");
        assert!(miss_v < 0.1, "the learned visibility does not: {miss_v}");
        assert!(
            m_c > 0.0 && (m_c - m_v).abs() < 4.0 * (s_c * s_c + s_v * s_v).sqrt(),
            "{m_c} ± {s_c} vs {m_v} ± {s_v}"
        );
        // The learned draws are the better ones: a smaller spread.
        assert!(s_v < s_c, "{s_v} vs {s_c}");
    }
}
