//! sl-split: the paper's contribution — a voxel grid over the scene that
//! splits the global photon map, in photon-index order, into a low-energy
//! map and a high-energy map standing for the strong secondary lights
//! (paper §3, eq. 1–2), and the high-energy voxels with what is needed to
//! sample them explicitly: the [`LightTree`] over them (`light_tree`),
//! which draws one in `O(log n)` with its exact probability.
//!
//! Decisions (DESIGN.md): the threshold is on accumulated flux, `Emax · A`
//! with `A = π r²` for voxels of edge `2r` (eq. 1; `cmax` is reported from
//! the mean photon flux); `Eavg` is the luminance flux of the first
//! `pilot_fraction` of emitted photons over `pilot_fraction · Atotal` (eq. 2,
//! normalised to the full budget). Photons are visited in photon-index
//! order, so the split is deterministic. Depends on sl-photon and below; it
//! knows nothing of gathering, images or configs.
//!
//! ```
//! use glam::Vec3;
//! use sl_photon::Photon;
//! use sl_split::{EmaxRule, SplitSettings, split_photons};
//!
//! // 1000 photons spread over a 1 m² floor, 1000 more on one spot.
//! let photon = |p: Vec3| Photon::new(p, Vec3::Y, Vec3::splat(1e-3), Vec3::Y, 0);
//! let mut photons: Vec<Photon> = (0..1000u32)
//!     .map(|i| photon(Vec3::new((i % 32) as f32 / 32.0, 0.0, (i / 32) as f32 / 32.0)))
//!     .collect();
//! photons.extend((0..1000u32).map(|_| photon(Vec3::new(0.5, 0.0, 0.5))));
//! // Every photon is a pilot one (pilot_fraction 1).
//! let s = split_photons(&photons, photons.len(), 1.0, &SplitSettings {
//!     voxel_edge: 0.1, pilot_fraction: 1.0, emax: EmaxRule::Factor(10.0), eavg: None });
//! assert!(s.high.len() > 800 && s.voxels.len() == 1);       // the spot is a strong secondary light
//! assert_eq!(s.low_count() + s.high.len(), photons.len());    // a partition
//! ```

mod light_tree;

pub use light_tree::{Cluster, LightTree, Receiver, TreeWalk};

use glam::{IVec3, Vec3};
use rayon::prelude::*;
use rustc_hash::FxHashMap;
use sl_geometry::Bounds3;
use sl_geometry::sampling::RandomStream;
use sl_photon::Photon;
use sl_scene::luminance;
use std::collections::HashMap;

/// How `Emax` is chosen.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum EmaxRule {
    /// `Emax = factor · Eavg`.
    Factor(f64),
    /// `Emax` in W/m² (may be infinite: nothing is high).
    Absolute(f64),
}

/// Settings of the split.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct SplitSettings {
    /// Voxel edge `2r` (m).
    pub voxel_edge: f32,
    /// Fraction of emitted photons (by index) that estimate `Eavg`, in (0, 1].
    pub pilot_fraction: f64,
    /// The `Emax` rule.
    pub emax: EmaxRule,
    /// `Eavg` (W/m², luminance) as the caller measured it; `None`: eq. 2
    /// from the pilot photons ([`scene_eavg`]).
    pub eavg: Option<f64>,
}

/// A voxel: a grid cell and the side its surfaces face. Walls in glTF
/// scenes are often one polygon thick, so one cell can hold both the lit
/// outside of a roof and the ceiling under it; keying voxels by the
/// dominant axis of the photon normals (±x, ±y, ±z) keeps the two sides
/// apart — their flux is counted, thresholded and sampled separately.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub struct VoxelKey {
    /// Integer cell coordinates.
    pub cell: [i32; 3],
    /// Normal class: 2·axis + (1 if the component is negative).
    pub side: u8,
}

/// The normal class of a unit normal (see [`VoxelKey`]).
#[inline]
pub fn side_of(n: Vec3) -> u8 {
    let a = n.abs();
    let axis = if a.x >= a.y && a.x >= a.z {
        0
    } else if a.y >= a.z {
        1
    } else {
        2
    };
    2 * axis + u8::from(n[axis as usize] < 0.0)
}

/// A cubic voxel grid (unbounded: cells are addressed by integer coordinates).
/// Its origin is offset from the world origin by irrational fractions of
/// the edge ([`GRID_OFFSET`]): walls of modelled rooms sit at round
/// coordinates, which with an origin at zero and a round edge lie exactly
/// on cell planes, so a wall's photons straddled two cells by rounding.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct VoxelGrid {
    /// Edge length `2r`.
    pub edge: f32,
}

/// `x.floor() as i32` (saturating; NaN gives 0), without the libm call
/// `floor` is on x86-64's baseline (no SSE4.1; one per axis of every
/// photon the split classifies): the truncation towards zero, one less
/// where it rounded a negative number up.
#[inline(always)]
fn floor_to_i32(x: f32) -> i32 {
    let t = x as i32;
    if t as f32 > x { t.saturating_sub(1) } else { t }
}

/// The grid origin in units of the edge: fractional parts of multiples of
/// the golden ratio, far from every simple fraction.
pub const GRID_OFFSET: Vec3 = Vec3::new(0.381_966_02, 0.763_932_04, 0.145_898_03);

impl VoxelGrid {
    /// Where cell `(0, 0, 0)` starts.
    #[inline]
    pub fn origin(&self) -> Vec3 {
        GRID_OFFSET * self.edge
    }

    /// The cell holding `p`.
    #[inline]
    pub fn cell(&self, p: Vec3) -> IVec3 {
        let c = (p - self.origin()) / self.edge;
        IVec3::new(floor_to_i32(c.x), floor_to_i32(c.y), floor_to_i32(c.z))
    }

    /// The lowest corner of a cell.
    #[inline]
    pub fn cell_min(&self, c: IVec3) -> Vec3 {
        self.origin() + c.as_vec3() * self.edge
    }

    /// The centre of a cell.
    #[inline]
    pub fn center(&self, c: IVec3) -> Vec3 {
        self.origin() + (c.as_vec3() + 0.5) * self.edge
    }

    /// The cube of a cell.
    pub fn cell_bounds(&self, c: IVec3) -> Bounds3 {
        let lo = self.cell_min(c);
        Bounds3::from_points([lo, lo + Vec3::splat(self.edge)])
    }

    /// The voxel of a surface point `p` whose side of interest faces `n`.
    #[inline]
    pub fn key(&self, p: Vec3, n: Vec3) -> VoxelKey {
        VoxelKey {
            cell: self.cell(p).to_array(),
            side: side_of(n),
        }
    }

    /// `A = π r²`, the paper's estimate of the surface area inside a voxel.
    pub fn surface_area(&self) -> f64 {
        let r = self.edge as f64 * 0.5;
        std::f64::consts::PI * r * r
    }
}

/// One voxel that holds high-energy photons: a strong secondary light.
#[derive(Clone, Debug, PartialEq)]
pub struct HighVoxel {
    /// Its cell and side.
    pub key: VoxelKey,
    /// Range of its photons in [`Split::high`] (they are grouped by voxel).
    pub first: u32,
    /// Number of its high-energy photons.
    pub count: u32,
    /// Their summed flux (W, RGB).
    pub flux: Vec3,
    /// Mean normal of its photons (unit, or zero when they cancel).
    pub normal: Vec3,
    /// Bounds of its photons' positions (tighter than the cube: a voxel of
    /// floor photons is flat).
    pub bounds: Bounds3,
    /// The smallest `photon.normal · normal` over its photons: the cone
    /// `(normal, acos(cone_cos))` holds every photon's normal (−1 when the
    /// mean vanishes).
    pub cone_cos: f32,
    /// `sin(acos(cone_cos))`, kept so samplers bound angles without trigonometry.
    pub cone_sin: f32,
}

/// The result: the two maps, the high-energy voxels and the numbers of eq. 1–2.
#[derive(Clone, Debug, Default)]
pub struct Split {
    /// The grid.
    pub grid: Option<VoxelGrid>,
    /// Whether each input photon (in input order) went to the high-energy
    /// map; the others are the low-energy map. The photons stay in one
    /// map, so density estimates of both parts share their neighbours.
    pub is_high: Vec<bool>,
    /// High-energy photons as their places in the map that was split,
    /// grouped by voxel (voxels in key order), each group in photon-index
    /// order: a partition of the one photon array, no copies.
    pub high: Vec<u32>,
    /// The high-energy voxels, in key order.
    pub voxels: Vec<HighVoxel>,
    /// `Eavg` (W/m², luminance).
    pub eavg: f64,
    /// `Emax` (W/m², luminance).
    pub emax: f64,
    /// Threshold on accumulated voxel flux, `Emax · A` (W).
    pub threshold: f64,
    /// The equivalent photon count `cmax = Emax · A / ΔΦ` (eq. 1), ΔΦ the mean photon flux.
    pub cmax: f64,
}

impl Split {
    /// Number of low-energy photons.
    pub fn low_count(&self) -> usize {
        self.is_high.len() - self.high.len()
    }

    /// A lookup table voxel → index into [`Split::voxels`].
    pub fn voxel_index(&self) -> HashMap<VoxelKey, u32> {
        self.voxels.iter().enumerate().map(|(i, v)| (v.key, i as u32)).collect()
    }

    /// A random stored high-energy photon of voxel `v` among `photons`
    /// (the map that was split), uniformly (photons carry equal flux, so
    /// this is in proportion to flux).
    pub fn sample_photon<'a>(&self, v: &HighVoxel, photons: &'a [Photon], rng: &mut RandomStream) -> &'a Photon {
        &photons[self.high[(v.first + rng.below(v.count)) as usize] as usize]
    }

    /// A uniformly random point in voxel `v`'s cube (the paper's target).
    pub fn sample_point(&self, v: &HighVoxel, rng: &mut RandomStream) -> Vec3 {
        let g = self.grid.expect("a split with voxels has a grid");
        let u = Vec3::new(rng.uniform(), rng.uniform(), rng.uniform());
        g.cell_min(IVec3::from_array(v.key.cell)) + u * g.edge
    }
}

/// The first this many of `emitted` photons (by index) are the pilot of
/// `Eavg` (eq. 2) at `pilot_fraction`.
pub fn pilot_photons(emitted: u64, pilot_fraction: f64) -> u64 {
    (pilot_fraction * emitted as f64).ceil() as u64
}

/// The paper's `Eavg` (eq. 2): the luminance flux of `pilot`, the photons
/// the first `pilot_fraction` of the emitted ones stored ([`pilot_photons`];
/// the first photons of a map in photon-index order), over
/// `pilot_fraction · total_area`, i.e. normalised to the full budget.
pub fn scene_eavg(pilot: &[Photon], total_area: f64, pilot_fraction: f64) -> f64 {
    let pilot_flux: f64 = pilot.iter().map(|p| luminance(p.flux()) as f64).sum();
    if total_area > 0.0 {
        pilot_flux / (pilot_fraction * total_area)
    } else {
        0.0
    }
}

/// Splits `photons` (the global map, in photon-index order, over scene
/// area `total_area` m², its first `pilot` photons stored by the pilot's
/// emitted photons: [`scene_eavg`]) into low and high.
pub fn split_photons(photons: &[Photon], pilot: usize, total_area: f64, s: &SplitSettings) -> Split {
    let grid = VoxelGrid { edge: s.voxel_edge };
    let eavg = s
        .eavg
        .unwrap_or_else(|| scene_eavg(&photons[..pilot.min(photons.len())], total_area, s.pilot_fraction));
    let emax = match s.emax {
        EmaxRule::Factor(f) => f * eavg,
        EmaxRule::Absolute(e) => e,
    };
    let threshold = emax * grid.surface_area(); // eq. 1, in flux

    let mut shards: Vec<Shard> = (0..SHARDS).map(|_| Shard::default()).collect();
    let mut classified: Vec<(VoxelKey, f32, u8)> = Vec::with_capacity(CHUNK);
    let mut by_shard = ShardBuckets::default();
    let mut flux_sum = 0.0f64;
    for (c, chunk) in photons.chunks(CHUNK).enumerate() {
        // Classification: each photon's voxel, luminance and shard.
        chunk
            .par_iter()
            .map(|p| {
                let key = grid.key(p.position, p.normal());
                (key, luminance(p.flux()), shard_of(&key))
            })
            .collect_into_vec(&mut classified);
        flux_sum = classified.iter().fold(flux_sum, |sum, c| sum + c.1 as f64);
        // Partition: every shard walks its own photons of the chunk in
        // photon-index order (bucketed once, stably, instead of every shard
        // scanning the whole chunk for its sixteenth).
        by_shard.fill(&classified, (c * CHUNK) as u32);
        shards.par_iter_mut().enumerate().for_each(|(s, shard)| {
            for &(key, lum, i) in by_shard.shard(s) {
                shard.visit(key, lum, i, threshold);
            }
        });
    }
    drop((classified, by_shard));
    let mean_flux = if photons.is_empty() {
        0.0
    } else {
        flux_sum / photons.len() as f64
    };
    let cmax = if mean_flux > 0.0 {
        threshold / mean_flux
    } else {
        f64::INFINITY
    };

    // The high photons, grouped by voxel in key order.
    let mut cells: Vec<(VoxelKey, &[u32])> = shards
        .iter()
        .flat_map(|shard| {
            shard
                .slot_of
                .iter()
                .map(|(&key, &slot)| (key, &shard.high_of[slot as usize][..]))
                .filter(|(_, high)| !high.is_empty())
        })
        .collect();
    cells.sort_unstable_by_key(|&(key, _)| key);
    let high: Vec<u32> = cells.iter().flat_map(|&(_, h)| h.iter().copied()).collect();
    let firsts = cells.iter().scan(0, |first, &(_, h)| {
        let f = *first;
        *first += h.len();
        Some(f)
    });
    let firsts: Vec<usize> = firsts.collect();
    let voxels: Vec<HighVoxel> = cells
        .par_iter()
        .zip(firsts)
        .map(|(&(key, h), first)| high_voxel(key, first, h.iter().map(|&i| &photons[i as usize])))
        .collect();
    let mut is_high = vec![false; photons.len()];
    for &i in &high {
        is_high[i as usize] = true;
    }
    Split {
        grid: Some(grid),
        is_high,
        high,
        voxels,
        eavg,
        emax,
        threshold,
        cmax,
    }
}

/// Shards of the partition. A voxel belongs to one shard (by its cell and
/// side, [`shard_of`]), and each shard walks every photon in photon-index
/// order, visiting those of its voxels: each voxel sees its photons in the
/// order of one sequential walk, so its running flux sums, and which of its
/// photons are high, are those of that walk bit for bit, however many
/// threads run the shards.
const SHARDS: usize = 16;
/// Photons classified at once (in parallel) before the shards walk them.
const CHUNK: usize = 1 << 16;

/// The shard of a voxel: a mix of its cell and side (neighbouring cells
/// land in different shards, so a bright spot's voxels spread out).
fn shard_of(key: &VoxelKey) -> u8 {
    let [x, y, z] = key.cell.map(|c| c as u32);
    let h = x.wrapping_mul(0x9e37_79b1) ^ y.wrapping_mul(0x85eb_ca77) ^ z.wrapping_mul(0xc2b2_ae3d) ^ key.side as u32;
    (h.wrapping_mul(0x27d4_eb2f) >> 28) as u8 % SHARDS as u8
}

/// A chunk's classified photons grouped by shard: a stable counting sort,
/// so each shard's photons keep photon-index order.
#[derive(Default)]
struct ShardBuckets {
    /// `(voxel, luminance flux, photon index)`, shard by shard.
    photons: Vec<(VoxelKey, f32, u32)>,
    /// Where each shard's photons start in `photons` (and where the last ends).
    starts: [usize; SHARDS + 1],
}

impl ShardBuckets {
    /// Groups `classified` (photons `first`, `first + 1`, … with their
    /// voxel, luminance and shard) by shard.
    fn fill(&mut self, classified: &[(VoxelKey, f32, u8)], first: u32) {
        let mut counts = [0usize; SHARDS];
        for c in classified {
            counts[c.2 as usize] += 1;
        }
        self.starts[0] = 0;
        for (s, count) in counts.into_iter().enumerate() {
            self.starts[s + 1] = self.starts[s] + count;
        }
        let mut next = self.starts;
        let filler = (VoxelKey { cell: [0; 3], side: 0 }, 0.0, 0);
        self.photons.clear();
        self.photons.resize(classified.len(), filler);
        for (i, &(key, lum, of)) in (first..).zip(classified) {
            let at = &mut next[of as usize];
            self.photons[*at] = (key, lum, i);
            *at += 1;
        }
    }

    /// Shard `s`'s photons, in photon-index order.
    fn shard(&self, s: usize) -> &[(VoxelKey, f32, u32)] {
        &self.photons[self.starts[s]..self.starts[s + 1]]
    }
}

/// One shard's voxels: numbered as they are first met (one FxHash lookup
/// a photon), each with its accumulated low flux and its high photons.
#[derive(Default)]
struct Shard {
    slot_of: FxHashMap<VoxelKey, u32>,
    accumulated: Vec<f64>,
    high_of: Vec<Vec<u32>>,
}

impl Shard {
    /// Photon `i` of voxel `key` with luminance flux `lum`: each voxel keeps
    /// its first `threshold` of flux low, the rest is high.
    fn visit(&mut self, key: VoxelKey, lum: f32, i: u32, threshold: f64) {
        let slot = *self.slot_of.entry(key).or_insert_with(|| {
            self.accumulated.push(0.0);
            self.high_of.push(Vec::new());
            self.accumulated.len() as u32 - 1
        }) as usize;
        if self.accumulated[slot] >= threshold && threshold.is_finite() {
            self.high_of[slot].push(i);
        } else {
            self.accumulated[slot] += lum as f64;
        }
    }
}

/// The high-energy voxel `key` whose photons `ps` (in photon-index order)
/// start at `first` in [`Split::high`].
fn high_voxel<'a>(key: VoxelKey, first: usize, ps: impl Iterator<Item = &'a Photon> + Clone) -> HighVoxel {
    let flux = ps
        .clone()
        .fold(glam::DVec3::ZERO, |a, p| a + p.flux().as_dvec3())
        .as_vec3();
    let normal = ps.clone().fold(Vec3::ZERO, |a, p| a + p.normal()).normalize_or_zero();
    let cone_cos = if normal == Vec3::ZERO {
        -1.0
    } else {
        ps.clone()
            .map(|p| p.normal().dot(normal))
            .fold(1.0f32, f32::min)
            .clamp(-1.0, 1.0)
    };
    HighVoxel {
        key,
        first: first as u32,
        count: ps.clone().count() as u32,
        flux,
        normal,
        bounds: Bounds3::from_points(ps.map(|p| p.position)),
        cone_cos,
        cone_sin: (1.0 - cone_cos * cone_cos).max(0.0).sqrt(),
    }
}

/// The automatic voxel edge: twice the radius that holds `k` photons at the
/// scene's average photon density, so that a voxel at average irradiance
/// holds about `k` photons and `cmax` is `emax_factor · k`-ish — enough
/// photons for the threshold test to be statistically meaningful.
pub fn auto_voxel_edge(k: usize, stored: usize, total_area: f64) -> f32 {
    2.0 * sl_photon::radius_for_density(k, stored, total_area)
}

#[cfg(test)]
mod tests {
    use super::*;
    use sl_geometry::sampling::RandomStream;

    /// The inline floor is std's `floor` then the saturating cast, over
    /// integers and their neighbours, both signs, huge values, infinities
    /// and NaN.
    #[test]
    fn floor_to_i32_is_std_floor() {
        let mut xs = vec![
            0.0f32,
            -0.0,
            f32::NAN,
            f32::INFINITY,
            f32::NEG_INFINITY,
            3e9,
            -3e9,
            2147483648.0,
            -2147483648.0,
        ];
        for i in -1000..=1000 {
            let x = i as f32 * 0.25;
            xs.extend([x, x.next_down(), x.next_up()]);
        }
        let mut rng = RandomStream::keyed(5, 2, 0);
        xs.extend((0..100_000).map(|_| (rng.uniform() - 0.5) * 1e6));
        for x in xs {
            assert_eq!(floor_to_i32(x), x.floor() as i32, "{x}");
        }
    }

    fn ph(p: Vec3) -> Photon {
        Photon::new(p, Vec3::Y, Vec3::splat(0.01), Vec3::Y, 0)
    }

    #[test]
    fn extremes_and_partition() {
        let photons: Vec<Photon> = (0..500)
            .map(|i| ph(Vec3::new((i % 25) as f32 * 0.04, 0.0, (i / 25) as f32 * 0.05)))
            .collect();
        let base = SplitSettings {
            voxel_edge: 0.2,
            pilot_fraction: 0.1,
            emax: EmaxRule::Absolute(0.0),
            eavg: None,
        };
        // Emax = 0: everything is high.
        // One photon an emitted one: the pilot's 10 % are the first 50.
        let all_high = split_photons(&photons, 50, 1.0, &base);
        assert_eq!((all_high.low_count(), all_high.high.len()), (0, 500));
        // Emax = ∞: everything low (= traditional).
        let none = split_photons(
            &photons,
            50,
            1.0,
            &SplitSettings {
                emax: EmaxRule::Absolute(f64::INFINITY),
                ..base
            },
        );
        assert_eq!(none.low_count(), 500);
        assert!(none.voxels.is_empty());
        // Grouping: voxel ranges tile the high map.
        let mut next = 0;
        for v in &all_high.voxels {
            assert_eq!(v.first, next);
            next += v.count;
        }
        assert_eq!(next as usize, all_high.high.len());
        // Eavg: 5 W over 1 m² (the pilot normalisation recovers the full budget).
        assert!((all_high.eavg - 5.0).abs() < 1e-3, "{}", all_high.eavg);
    }

    #[test]
    fn all_photons_in_one_voxel_and_one_photon_voxels() {
        let photons: Vec<Photon> = (0..100).map(|_| ph(Vec3::splat(0.5))).collect();
        let s = split_photons(
            &photons,
            100,
            1.0,
            &SplitSettings {
                voxel_edge: 1.0,
                pilot_fraction: 1.0,
                emax: EmaxRule::Factor(1.0),
                eavg: None,
            },
        );
        assert_eq!(
            s.voxels.len(),
            1,
            "eavg {} emax {} thr {} low {}",
            s.eavg,
            s.emax,
            s.threshold,
            s.low_count()
        );
        assert!(s.cmax.is_finite() && s.cmax > 0.0);
        let lone = split_photons(
            &photons[..1],
            1,
            1.0,
            &SplitSettings {
                voxel_edge: 1e-6,
                pilot_fraction: 1.0,
                emax: EmaxRule::Absolute(0.0),
                eavg: None,
            },
        );
        // Emax = 0: even a voxel's first photon is high.
        assert_eq!((lone.low_count(), lone.high.len(), lone.voxels.len()), (0, 1, 1));
    }

    /// issue 12 (4d): a floor at y = 0 and a wall at x = 1 with a round
    /// voxel edge of 0.25 m: every photon of each lies in one layer of
    /// cells, however its coordinate rounds (±1 ulp around the plane).
    #[test]
    fn walls_at_round_coordinates_do_not_straddle_cell_planes() {
        let grid = VoxelGrid { edge: 0.25 };
        for i in 0..1000 {
            let t = i as f32 / 1000.0;
            for dy in [-f32::EPSILON, 0.0, f32::EPSILON] {
                assert_eq!(grid.cell(Vec3::new(t, dy, 0.3)).y, grid.cell(Vec3::new(t, 0.0, 0.3)).y);
                let x = 1.0 + dy;
                assert_eq!(grid.cell(Vec3::new(x, t, 0.3)).x, grid.cell(Vec3::ONE).x);
            }
        }
        let c = grid.cell(Vec3::new(0.3, 0.7, -0.2));
        assert!(grid.cell_bounds(c).contains(Vec3::new(0.3, 0.7, -0.2)));
        assert!(
            (grid.center(c) - grid.cell_min(c) - Vec3::splat(0.125))
                .abs()
                .max_element()
                < 1e-6
        );
    }

    /// The partition as one sequential walk in photon-index order: each
    /// voxel keeps its first `threshold` of flux low (the definition the
    /// sharded, parallel walk must reproduce).
    fn sequential_classes(photons: &[Photon], grid: VoxelGrid, threshold: f64) -> Vec<bool> {
        let mut accumulated: HashMap<VoxelKey, f64> = HashMap::new();
        photons
            .iter()
            .map(|p| {
                let acc = accumulated.entry(grid.key(p.position, p.normal())).or_insert(0.0);
                let high = *acc >= threshold && threshold.is_finite();
                if !high {
                    *acc += luminance(p.flux()) as f64;
                }
                high
            })
            .collect()
    }

    /// issue 15: the split runs in parallel and gives the same result at 1,
    /// 2 and 3 threads as one sequential walk — 300,000 photons (more than
    /// a classification chunk) over a floor with bright spots and a wall,
    /// fluxes of three magnitudes, so thousands of voxels cross their
    /// threshold at different photons.
    #[test]
    fn the_parallel_split_is_the_sequential_walk_at_any_thread_count() {
        let mut rng = RandomStream::keyed(5, 5, 5);
        let photons: Vec<Photon> = (0..300_000u32)
            .map(|i| {
                let (u, v) = (rng.uniform(), rng.uniform());
                let (position, normal) = match i % 5 {
                    0 => (Vec3::new(0.3 + 0.05 * u, 0.0, 0.6 + 0.05 * v), Vec3::Y),
                    1 => (Vec3::new(2.0, u, v), -Vec3::X),
                    _ => (Vec3::new(2.0 * u, 0.0, 2.0 * v), Vec3::Y),
                };
                let flux = Vec3::new(1.0, 0.5 + u, 0.25) * [1e-3, 2e-3, 4e-4][(i % 3) as usize];
                Photon::new(position, normal, flux, normal, 0)
            })
            .collect();
        let settings = SplitSettings {
            voxel_edge: 0.05,
            pilot_fraction: 0.1,
            emax: EmaxRule::Factor(3.0),
            eavg: None,
        };
        let pilot = photons.len() / 10;
        let run = |threads: usize| {
            let pool = rayon::ThreadPoolBuilder::new().num_threads(threads).build().unwrap();
            // Eavg over 50 m² (far more than the 5 m² lit): most voxels
            // cross their threshold.
            pool.install(|| split_photons(&photons, pilot, 50.0, &settings))
        };
        let one = run(1);
        assert!(
            one.voxels.len() > 100 && one.high.len() > 10_000,
            "{} voxels",
            one.voxels.len()
        );
        let grid = one.grid.unwrap();
        assert_eq!(one.is_high, sequential_classes(&photons, grid, one.threshold));
        for threads in [2, 3] {
            let other = run(threads);
            assert_eq!(other.is_high, one.is_high, "{threads} threads");
            assert_eq!(other.high, one.high, "{threads} threads");
            assert_eq!(other.voxels, one.voxels, "{threads} threads");
            assert_eq!(other.cmax.to_bits(), one.cmax.to_bits());
        }
        // Grouped by voxel in key order, each group in photon-index order.
        for v in &one.voxels {
            let group = &one.high[v.first as usize..(v.first + v.count) as usize];
            assert!(group.windows(2).all(|w| w[0] < w[1]));
            assert!(group.iter().all(|&i| {
                let p = &photons[i as usize];
                grid.key(p.position, p.normal()) == v.key
            }));
        }
        assert!(one.voxels.windows(2).all(|w| w[0].key < w[1].key));
    }
}
