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
//! let mut photons: Vec<Photon> = (0..1000u32)
//!     .map(|i| Photon { position: Vec3::new((i % 32) as f32 / 32.0, 0.0, (i / 32) as f32 / 32.0),
//!                       wi: Vec3::Y, flux: Vec3::splat(1e-3), normal: Vec3::Y, index: 2 * i, depth: 0 })
//!     .collect();
//! photons.extend((0..1000u32).map(|i| Photon { position: Vec3::new(0.5, 0.0, 0.5), wi: Vec3::Y,
//!     flux: Vec3::splat(1e-3), normal: Vec3::Y, index: 2 * i + 1, depth: 0 }));
//! let s = split_photons(&photons, 2000, 1.0, &SplitSettings {
//!     voxel_edge: 0.1, pilot_fraction: 1.0, emax: EmaxRule::Factor(10.0), eavg: None });
//! assert!(s.high.len() > 800 && s.voxels.len() == 1);       // the spot is a strong secondary light
//! assert_eq!(s.low_count() + s.high.len(), photons.len());    // a partition
//! ```

mod light_tree;

pub use light_tree::{Cluster, LightTree, Receiver, TreeWalk};

use glam::{IVec3, Vec3};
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
        ((p - self.origin()) / self.edge).floor().as_ivec3()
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
    /// High-energy photons, grouped by voxel (voxels in cell order), each
    /// group in photon-index order.
    pub high: Vec<Photon>,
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

    /// A random stored high-energy photon of voxel `v`, uniformly (photons
    /// carry equal flux, so this is in proportion to flux).
    pub fn sample_photon(&self, v: &HighVoxel, rng: &mut RandomStream) -> &Photon {
        &self.high[(v.first + rng.below(v.count)) as usize]
    }

    /// A uniformly random point in voxel `v`'s cube (the paper's target).
    pub fn sample_point(&self, v: &HighVoxel, rng: &mut RandomStream) -> Vec3 {
        let g = self.grid.expect("a split with voxels has a grid");
        let u = Vec3::new(rng.uniform(), rng.uniform(), rng.uniform());
        g.cell_min(IVec3::from_array(v.key.cell)) + u * g.edge
    }
}

/// The paper's `Eavg` (eq. 2): the luminance flux of the photons of the
/// first `pilot_fraction` of the `emitted` ones (by index) over
/// `pilot_fraction · total_area`, i.e. normalised to the full budget.
pub fn scene_eavg(photons: &[Photon], emitted: u64, total_area: f64, pilot_fraction: f64) -> f64 {
    let pilot_end = (pilot_fraction * emitted as f64).ceil() as u64;
    let pilot_flux: f64 = photons
        .iter()
        .filter(|p| (p.index as u64) < pilot_end)
        .map(|p| luminance(p.flux) as f64)
        .sum();
    if total_area > 0.0 {
        pilot_flux / (pilot_fraction * total_area)
    } else {
        0.0
    }
}

/// Splits `photons` (the global map, in photon-index order, from `emitted`
/// emitted photons over scene area `total_area` m²) into low and high.
pub fn split_photons(photons: &[Photon], emitted: u64, total_area: f64, s: &SplitSettings) -> Split {
    let grid = VoxelGrid { edge: s.voxel_edge };
    let eavg = s
        .eavg
        .unwrap_or_else(|| scene_eavg(photons, emitted, total_area, s.pilot_fraction));
    let emax = match s.emax {
        EmaxRule::Factor(f) => f * eavg,
        EmaxRule::Absolute(e) => e,
    };
    let threshold = emax * grid.surface_area(); // eq. 1, in flux
    let mean_flux = if photons.is_empty() {
        0.0
    } else {
        photons.iter().map(|p| luminance(p.flux) as f64).sum::<f64>() / photons.len() as f64
    };
    let cmax = if mean_flux > 0.0 {
        threshold / mean_flux
    } else {
        f64::INFINITY
    };

    // Photon-index order: each voxel keeps its first `threshold` of flux
    // low. Voxels are numbered as they are first met (one FxHash lookup a
    // photon) and their high photons kept as indices; they are copied out,
    // grouped by voxel in key order, once every photon is classed.
    let mut slot_of: FxHashMap<VoxelKey, u32> = FxHashMap::default();
    let mut accumulated: Vec<f64> = Vec::new();
    let mut high_of: Vec<Vec<u32>> = Vec::new();
    let mut is_high = Vec::with_capacity(photons.len());
    for (i, p) in photons.iter().enumerate() {
        let slot = *slot_of.entry(grid.key(p.position, p.normal)).or_insert_with(|| {
            accumulated.push(0.0);
            high_of.push(Vec::new());
            accumulated.len() as u32 - 1
        }) as usize;
        let high = accumulated[slot] >= threshold && threshold.is_finite();
        if high {
            high_of[slot].push(i as u32);
        } else {
            accumulated[slot] += luminance(p.flux) as f64;
        }
        is_high.push(high);
    }
    let mut cells: Vec<(VoxelKey, u32)> = slot_of
        .into_iter()
        .filter(|&(_, slot)| !high_of[slot as usize].is_empty())
        .collect();
    cells.sort_unstable();
    let mut high = Vec::with_capacity(high_of.iter().map(Vec::len).sum());
    let mut voxels = Vec::with_capacity(cells.len());
    for (cell, slot) in cells {
        let first = high.len();
        high.extend(high_of[slot as usize].iter().map(|&i| photons[i as usize]));
        voxels.push(high_voxel(cell, first, &high[first..]));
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

/// The high-energy voxel `key` whose photons `ps` (in photon-index order)
/// start at `first` in [`Split::high`].
fn high_voxel(key: VoxelKey, first: usize, ps: &[Photon]) -> HighVoxel {
    let flux = ps
        .iter()
        .fold(glam::DVec3::ZERO, |a, p| a + p.flux.as_dvec3())
        .as_vec3();
    let normal = ps.iter().fold(Vec3::ZERO, |a, p| a + p.normal).normalize_or_zero();
    let cone_cos = if normal == Vec3::ZERO {
        -1.0
    } else {
        ps.iter()
            .map(|p| p.normal.dot(normal))
            .fold(1.0f32, f32::min)
            .clamp(-1.0, 1.0)
    };
    HighVoxel {
        key,
        first: first as u32,
        count: ps.len() as u32,
        flux,
        normal,
        bounds: Bounds3::from_points(ps.iter().map(|p| p.position)),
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

    fn ph(p: Vec3, index: u32) -> Photon {
        Photon {
            position: p,
            wi: Vec3::Y,
            flux: Vec3::splat(0.01),
            normal: Vec3::Y,
            index,
            depth: 0,
        }
    }

    #[test]
    fn extremes_and_partition() {
        let photons: Vec<Photon> = (0..500)
            .map(|i| ph(Vec3::new((i % 25) as f32 * 0.04, 0.0, (i / 25) as f32 * 0.05), i))
            .collect();
        let base = SplitSettings {
            voxel_edge: 0.2,
            pilot_fraction: 0.1,
            emax: EmaxRule::Absolute(0.0),
            eavg: None,
        };
        // Emax = 0: everything is high.
        let all_high = split_photons(&photons, 500, 1.0, &base);
        assert_eq!((all_high.low_count(), all_high.high.len()), (0, 500));
        // Emax = ∞: everything low (= traditional).
        let none = split_photons(
            &photons,
            500,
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
        let photons: Vec<Photon> = (0..100).map(|i| ph(Vec3::splat(0.5), i)).collect();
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
}
