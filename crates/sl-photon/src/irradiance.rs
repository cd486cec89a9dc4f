//! Precomputed irradiance (Christensen 1999): irradiance estimated at
//! every Nth photon position, then looked up as the nearest record whose
//! normal agrees — the cheap `E(y)` that final-gather rays read.
//!
//! Records are estimated on demand: a record's estimate is computed the
//! first time a lookup needs it (its disc radius decides whether it may
//! serve) and memoised. The estimate is a pure function of the map, the
//! site and the settings, so it is the same bit for bit whichever thread
//! computes it first, and lookups do not depend on the thread count or
//! on the order of earlier lookups. Pass 1 then costs only the tree over
//! the sites, and records that no gather ray comes near (the outside of a
//! closed room, surfaces behind the camera in a tile) are never estimated.

use crate::kdtree::{KdTree, Neighbour};
use crate::photon::{Estimate, EstimateScope, Parts, Photon, PhotonMap};
use glam::Vec3;
use rayon::prelude::*;
use sl_geometry::Bvh;
use std::sync::OnceLock;

/// Irradiance at one photon position.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct IrradianceRecord {
    /// Where (a stored photon's position).
    pub position: Vec3,
    /// The photon's surface normal (side it arrived from).
    pub normal: Vec3,
    /// Irradiance from the map's k nearest photons (W/m²).
    pub irradiance: Vec3,
    /// The part of `irradiance` from the split's high-energy photons (zero
    /// without a split).
    pub high: Vec3,
    /// Squared radius of the disc that estimate covered: the record
    /// stands for the irradiance there and nowhere else.
    pub radius2: f32,
}

/// A record's estimate, memoised at its first use.
#[derive(Clone, Copy, Debug, PartialEq)]
struct SiteEstimate {
    parts: Parts,
    radius2: f32,
}

/// Records per page of [`Estimates`].
const PAGE: usize = 1024;

/// The records' memoised estimates, in pages allocated when a lookup first
/// needs one of their records: 32 bytes a record only where lookups go
/// (issue 15: at 10 M photons the slots for every record were a fifth of
/// pass 1's memory, most of them never filled in a tile or a small image).
#[derive(Clone, Debug, Default)]
struct Estimates {
    pages: Vec<OnceLock<Box<[OnceLock<SiteEstimate>]>>>,
    len: usize,
}

impl Estimates {
    fn new(len: usize) -> Self {
        Self {
            pages: (0..len.div_ceil(PAGE)).map(|_| OnceLock::new()).collect(),
            len,
        }
    }

    /// Record `j`'s estimate, `estimate()` at its first use.
    fn get_or_init(&self, j: usize, estimate: impl FnOnce() -> SiteEstimate) -> &SiteEstimate {
        let page = self.pages[j / PAGE].get_or_init(|| {
            let first = j / PAGE * PAGE;
            (first..(first + PAGE).min(self.len)).map(|_| OnceLock::new()).collect()
        });
        page[j % PAGE].get_or_init(estimate)
    }

    /// How many are estimated.
    fn estimated(&self) -> usize {
        self.pages
            .iter()
            .filter_map(OnceLock::get)
            .map(|page| page.iter().filter(|e| e.get().is_some()).count())
            .sum()
    }
}

/// Records of precomputed irradiance with a kd-tree for lookups, and the
/// photon map they are estimated from: where no record may serve a query,
/// the map's own density estimate does (DESIGN.md: a missing record is a
/// fallback to the direct estimate, not a hole).
#[derive(Clone, Debug, Default)]
pub struct PrecomputedIrradiance {
    /// Record `j` sits at photon `j · every` of the map.
    every: usize,
    /// The records' estimates, computed at first use.
    estimates: Estimates,
    /// Over the record sites' positions (indices are record numbers).
    tree: KdTree,
    map: PhotonMap,
    estimate: Estimate,
    /// The most bounces a photon of `map` took: a bounce budget at least
    /// this large is met by every record.
    map_max_depth: u16,
    /// Which photons of `map` (by position) the split sent to the
    /// high-energy map; empty without a split.
    high: Vec<bool>,
}

/// Which photons a lookup counts: with the split, gather rays read the
/// low-energy part where explicit sampling covers the high one, and the
/// whole where it does not (a voxel near the gather point, or past a
/// specular bounce). Both parts come from one estimate over all photons,
/// so they add up to the traditional estimate exactly.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Part {
    /// Every photon.
    All,
    /// The low-energy photons only.
    Low,
    /// The high-energy photons only.
    High,
}

impl Part {
    fn of(self, e: Parts) -> Vec3 {
        match self {
            Part::All => e.all,
            Part::Low => e.low(),
            Part::High => e.high,
        }
    }
}

/// The smallest `every` that places records. A record at every photon
/// would be estimated from the very photons whose positions shape its
/// Voronoi cell: where photons happen to crowd, its cell is small and its
/// estimate high, and where they are sparse, large and low, so the
/// nearest-record lookup weights the low estimates up (issue 12: the
/// glazed sun room read 4 % dark in the mean and 27 % in its dim corner
/// with `precompute_every = 1`, against +0.7 % with 4). Records need an
/// independent thinning ([`PhotonMap::irradiance_at_photon`]); with
/// `every = 1` every lookup is the density estimate at its own point
/// (Jensen's final gathering, without Christensen's precomputation).
const RECORDS_NEED_THINNING: usize = 2;

/// A record serves a point when their normals are within ~37°.
const LOOKUP_NORMAL_COS_MIN: f32 = 0.8;
/// Records [`PrecomputedIrradiance::lookup_visible`] tries when the
/// nearest one is hidden behind a wall.
const VISIBLE_CANDIDATES: usize = 8;
/// The visibility segment runs this far (relative to its length) above
/// both surfaces, so it cannot graze either.
const VISIBILITY_LIFT: f32 = 0.25;

impl PrecomputedIrradiance {
    /// Records at every `every`-th photon of `map` (in photon order) with
    /// estimate `est`, each estimated — at its first lookup — from the
    /// photons that are not records ([`PhotonMap::irradiance_at_photon`]
    /// says why). With `every = 1` there are none, and every lookup is the
    /// density estimate at its own point (see `RECORDS_NEED_THINNING`).
    pub fn build(map: PhotonMap, every: usize, est: &Estimate) -> Self {
        Self::build_split(map, Vec::new(), every, est)
    }

    /// [`build`](Self::build) over a map that the split partitioned:
    /// `high[i]` tells whether photon `i` is a high-energy one (empty: no
    /// split). Each record holds the whole estimate and the high part of
    /// it, over one disc (see [`Part`]).
    ///
    /// # Panics
    /// If `high` is neither empty nor as long as the map.
    pub fn build_split(map: PhotonMap, high: Vec<bool>, every: usize, est: &Estimate) -> Self {
        assert!(high.is_empty() || high.len() == map.len(), "one class per photon");
        let every = every.max(1);
        // With `every = 1` there are no records: see `RECORDS_NEED_THINNING`.
        let sites = if every < RECORDS_NEED_THINNING {
            0
        } else {
            map.len().div_ceil(every)
        };
        Self {
            every,
            estimates: Estimates::new(sites),
            tree: KdTree::from_points(map.photons.iter().step_by(every).take(sites).map(|p| p.position)),
            map_max_depth: map.max_depth(),
            map,
            estimate: *est,
            high,
        }
    }

    /// Estimates every record now, in parallel (a benchmark's or a test's
    /// eager baseline; lookups estimate what they need by themselves).
    pub fn estimate_all(&self, bvh: &Bvh) {
        (0..self.len() as u32).into_par_iter().for_each(|j| {
            self.site_estimate(j, bvh);
        });
    }

    /// Records estimated so far.
    pub fn estimated(&self) -> usize {
        self.estimates.estimated()
    }

    /// Record `j` (estimated now if no lookup needed it yet).
    ///
    /// # Panics
    /// If `j` is not below [`len`](Self::len).
    pub fn record(&self, j: usize, bvh: &Bvh) -> IrradianceRecord {
        let p = self.site(j as u32);
        let e = self.site_estimate(j as u32, bvh);
        IrradianceRecord {
            position: p.position,
            normal: p.normal(),
            irradiance: e.parts.all,
            high: e.parts.high,
            radius2: e.radius2,
        }
    }

    /// Records sit at every this many photons of the map.
    pub fn every(&self) -> usize {
        self.every
    }

    /// The photon record `j` sits at.
    fn site(&self, j: u32) -> &Photon {
        &self.map.photons[j as usize * self.every]
    }

    /// Record `j`'s estimate, computed on first use: over the region of
    /// its disc in front of the surfaces of `bvh` that bound it (the same
    /// scene for every lookup, so the memo is a pure function of the site).
    fn site_estimate(&self, j: u32, bvh: &Bvh) -> &SiteEstimate {
        self.estimates.get_or_init(j as usize, || {
            let classes = (!self.high.is_empty()).then_some(self.high.as_slice());
            let mut scratch = Vec::with_capacity(self.estimate.k);
            let (parts, radius2) = self.map.irradiance_at_photon(
                j as usize * self.every,
                self.every,
                &self.estimate,
                EstimateScope {
                    high: classes,
                    bounds: Some(bvh),
                },
                &mut scratch,
            );
            SiteEstimate { parts, radius2 }
        })
    }

    /// `part` of record `j`.
    fn part_of_record(&self, j: u32, part: Part, bvh: &Bvh) -> Vec3 {
        part.of(self.site_estimate(j, bvh).parts)
    }

    /// Which photons of the map are high-energy ones (empty: no split).
    pub fn high_classes(&self) -> &[bool] {
        &self.high
    }

    /// The photon map the records were estimated from.
    pub fn map(&self) -> &PhotonMap {
        &self.map
    }

    /// The density estimate of the records and of the fallback.
    pub fn estimate(&self) -> &Estimate {
        &self.estimate
    }

    /// The lookup radius (the estimate's largest radius).
    pub fn max_radius(&self) -> f32 {
        self.estimate.max_radius
    }

    /// Number of records.
    pub fn len(&self) -> usize {
        self.estimates.len
    }

    /// True without records.
    pub fn is_empty(&self) -> bool {
        self.estimates.len == 0
    }

    /// Irradiance at `x` (normal `n`, on the side of interest): the nearest
    /// record whose normal agrees with `n` and whose estimate's disc holds
    /// `x`; where none does (records sparser than their discs, where few
    /// photons land), the map's density estimate at `x` itself over the
    /// photons that are not records ([`PhotonMap`]'s thinning). Zero only
    /// where no photon is near. The disc test keeps a record inside a small
    /// bright spot (coincident photons, a tiny disc and a huge irradiance)
    /// from serving points outside it.
    pub fn lookup(&self, x: Vec3, n: Vec3, bvh: &Bvh, scratch: &mut Vec<Neighbour>) -> Vec3 {
        self.nearest(x, n, 1, bvh, scratch);
        match scratch.first() {
            Some(nb) => self.part_of_record(nb.index, Part::All, bvh),
            None => self.fallback(x, n, Part::All, bvh, false, scratch),
        }
    }

    /// [`lookup`](Self::lookup) that only takes a record `x` can see: the
    /// segment between the two, lifted off both surfaces, must be free in
    /// `bvh`. Without it a thin wall standing on a floor leaks: records on
    /// the lit side of the floor serve the dark side, in the same plane
    /// with the same normal. When the nearest record is hidden, the
    /// nearest visible one of the next few serves; when none does, the
    /// density estimate at `x` over the photons in view of it that are not
    /// records.
    pub fn lookup_visible(&self, x: Vec3, n: Vec3, bvh: &Bvh, scratch: &mut Vec<Neighbour>) -> Vec3 {
        self.lookup_visible_part(x, n, Part::All, bvh, scratch)
    }

    /// [`lookup_visible`](Self::lookup_visible) of one [`Part`].
    fn lookup_visible_part(&self, x: Vec3, n: Vec3, part: Part, bvh: &Bvh, scratch: &mut Vec<Neighbour>) -> Vec3 {
        let in_view = |nb: &Neighbour| {
            let r = self.site(nb.index);
            visible(x, n, r.position, r.normal(), bvh)
        };
        // The nearest record alone first: k = 1 prunes the search hardest,
        // and it is nearly always in view.
        self.nearest(x, n, 1, bvh, scratch);
        match scratch.first() {
            Some(nb) if in_view(nb) => return self.part_of_record(nb.index, part, bvh),
            Some(_) => {
                self.nearest(x, n, VISIBLE_CANDIDATES, bvh, scratch);
                if let Some(nb) = scratch.iter().skip(1).find(|nb| in_view(nb)) {
                    return self.part_of_record(nb.index, part, bvh);
                }
            }
            None => {}
        }
        self.fallback(x, n, part, bvh, true, scratch)
    }

    /// The estimate a lookup that no record serves reads at `x`: over the
    /// photons that are not records (in view of `x` when `in_view_only`),
    /// scaled to the density of all, over the region of the disc in front
    /// of the surfaces of `bvh` that bound it. Over all photons it would be
    /// low by `1/every`: a lookup falls back where no record is near, and a
    /// record is a photon (see [`PhotonMap::gather_non_sites`]). With a
    /// record at every photon, the estimate over all photons.
    fn fallback(
        &self,
        x: Vec3,
        n: Vec3,
        part: Part,
        bvh: &Bvh,
        in_view_only: bool,
        scratch: &mut Vec<Neighbour>,
    ) -> Vec3 {
        let in_view = |p: &Photon| !in_view_only || visible(x, n, p.position, p.normal(), bvh);
        if self.every < 2 {
            return self.region_estimate(x, n, part, bvh, in_view, scratch);
        }
        let classes = (!self.high.is_empty()).then_some(self.high.as_slice());
        let scale = self.map.gather_non_sites(x, n, &self.estimate, self.every, scratch);
        let (e, _) = self
            .map
            .disc_estimate(&self.estimate, None, in_view, classes, Some((bvh, x, n)), scratch);
        part.of(e.scaled(scale))
    }

    /// [`lookup_visible`](Self::lookup_visible) of one [`Part`] of the
    /// photons that took at most `max_depth` bounces: `max_depth` is what
    /// is left of the path's budget (a gather point behind a specular chain
    /// has less). The records hold every photon of the map, so they serve
    /// only when every photon meets the budget; otherwise the estimate at
    /// `x` over the photons that do.
    pub fn lookup_visible_within(
        &self,
        x: Vec3,
        n: Vec3,
        max_depth: u32,
        part: Part,
        bvh: &Bvh,
        scratch: &mut Vec<Neighbour>,
    ) -> Vec3 {
        if max_depth >= self.map_max_depth as u32 {
            return self.lookup_visible_part(x, n, part, bvh, scratch);
        }
        self.visible_estimate(x, n, part, bvh, |p| (p.depth() as u32) <= max_depth, scratch)
    }

    /// The map's density estimate at `x` of `part` over the photons
    /// `accept` takes that `x` can see (at most k visibility rays: the k
    /// nearest photons).
    fn visible_estimate(
        &self,
        x: Vec3,
        n: Vec3,
        part: Part,
        bvh: &Bvh,
        mut accept: impl FnMut(&Photon) -> bool,
        scratch: &mut Vec<Neighbour>,
    ) -> Vec3 {
        let in_view = |p: &Photon| accept(p) && visible(x, n, p.position, p.normal(), bvh);
        self.region_estimate(x, n, part, bvh, in_view, scratch)
    }

    /// The map's density estimate at `x` of `part` over the photons
    /// `accept` takes, over the region of the disc in front of the surfaces
    /// of `bvh` that bound it.
    fn region_estimate(
        &self,
        x: Vec3,
        n: Vec3,
        part: Part,
        bvh: &Bvh,
        accept: impl FnMut(&Photon) -> bool,
        scratch: &mut Vec<Neighbour>,
    ) -> Vec3 {
        let classes = (!self.high.is_empty()).then_some(self.high.as_slice());
        let e = self.map.irradiance_filtered_parts(
            x,
            n,
            &self.estimate,
            accept,
            EstimateScope {
                high: classes,
                bounds: Some(bvh),
            },
            scratch,
        );
        part.of(e)
    }

    /// The `k` nearest records that may serve `x` (normal `n`) into `scratch`.
    fn nearest(&self, x: Vec3, n: Vec3, k: usize, bvh: &Bvh, scratch: &mut Vec<Neighbour>) {
        let r = self.estimate.max_radius;
        self.tree.knn(
            x,
            // The tests run inside the search, so the nearest accepted
            // records are found directly (k = 1 prunes hardest).
            k,
            r * r,
            |i| {
                // The normal test first: it is cheap, and a record that
                // fails it need not be estimated.
                let site = self.site(i);
                site.normal().dot(n) > LOOKUP_NORMAL_COS_MIN
                    && site.position.distance_squared(x) <= self.site_estimate(i, bvh).radius2
            },
            scratch,
        );
    }
}

/// Whether surface point `y` (normal `ny`) is in view of surface point `x`
/// (normal `n`): the segment between them, lifted off both surfaces, is free.
fn visible(x: Vec3, n: Vec3, y: Vec3, ny: Vec3, bvh: &Bvh) -> bool {
    let l = y.distance(x);
    // Above the positions' own rounding (relative to their magnitude).
    let eps = 64.0 * f32::EPSILON * x.abs().max_element().max(y.abs().max_element());
    if l <= eps {
        return true;
    }
    let lift = (VISIBILITY_LIFT * l).max(eps);
    // Both ends are off their surfaces, so a blocker however near either
    // end counts: `occluded` rejects hits within its error bound of the
    // origin, which let light through walls next to the query point.
    !bvh.segment_occluded(x + n * lift, y + ny * lift)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A scene that occludes nothing and bounds no disc.
    fn empty_bvh() -> Bvh {
        Bvh::build(sl_geometry::TriangleMesh::default())
    }

    /// `n` photons of 1 mW from straight above, uniform at random on the
    /// floor square `[0, side]²` (a Poisson process), stream `seed`.
    fn poisson_floor(n: u32, side: f32, seed: u64) -> Vec<Photon> {
        let mut rng = sl_geometry::sampling::RandomStream::keyed(seed, 0, 0);
        (0..n)
            .map(|_| {
                Photon::new(
                    Vec3::new(rng.uniform() * side, 0.0, rng.uniform() * side),
                    Vec3::Y,
                    Vec3::splat(1e-3),
                    Vec3::Y,
                    0,
                )
            })
            .collect()
    }

    #[test]
    fn lookup_takes_the_nearest_record_with_an_agreeing_normal() {
        let mut photons = Vec::new();
        for i in 0..400u32 {
            let (x, z) = ((i % 20) as f32 * 0.05, (i / 20) as f32 * 0.05);
            photons.push(Photon::new(
                Vec3::new(x, 0.0, z),
                Vec3::Y,
                Vec3::splat(0.01),
                Vec3::Y,
                0,
            ));
        }
        let map = PhotonMap::new(photons, 400);
        let est = Estimate { k: 20, max_radius: 0.3 };
        let pre = PrecomputedIrradiance::build(map, 4, &est);
        assert_eq!(pre.len(), 100);
        let (mut s, bvh) = (Vec::new(), empty_bvh());
        let e = pre.lookup(Vec3::new(0.5, 0.0, 0.5), Vec3::Y, &bvh, &mut s);
        // 0.01 W per 0.0025 m² = 4 W/m² in the interior.
        assert!((e.x - 4.0).abs() < 1.5, "{e}");
        // The other side of the surface has no record: zero, not a leak.
        assert_eq!(pre.lookup(Vec3::new(0.5, 0.0, 0.5), -Vec3::Y, &bvh, &mut s), Vec3::ZERO);
        assert_eq!(pre.lookup(Vec3::new(5.0, 0.0, 5.0), Vec3::Y, &bvh, &mut s), Vec3::ZERO);
    }

    /// A one-polygon wall standing on a floor: records on its lit side
    /// must not serve the floor behind it (same plane, same normal), and
    /// an estimate behind it must not count their photons: its disc ends
    /// at the wall ([`crate::DiscRegion`]).
    #[test]
    fn lookup_visible_does_not_see_through_a_wall() {
        let photons: Vec<Photon> = (0..400u32)
            .map(|i| {
                Photon::new(
                    Vec3::new(-0.01 - (i % 20) as f32 * 0.01, 0.0, (i / 20) as f32 * 0.01),
                    Vec3::Y,
                    Vec3::splat(0.01),
                    Vec3::Y,
                    0,
                )
            })
            .collect();
        let map = PhotonMap::new(photons, 400);
        let pre = PrecomputedIrradiance::build(map, 1, &Estimate { k: 40, max_radius: 0.3 });
        let wall = sl_geometry::TriangleMesh::from_triangles(
            vec![
                Vec3::new(0.0, 0.0, -1.0),
                Vec3::new(0.0, 1.0, -1.0),
                Vec3::new(0.0, 1.0, 1.0),
                Vec3::new(0.0, 0.0, 1.0),
            ],
            vec![[0, 1, 2], [0, 2, 3]],
            vec![0, 0],
        );
        let bvh = Bvh::build(wall);
        let mut s = Vec::new();
        let behind = Vec3::new(0.005, 0.0, 0.1);
        let blind = empty_bvh();
        assert!(
            pre.lookup(behind, Vec3::Y, &blind, &mut s).x > 0.0,
            "a lookup blind to the wall leaks"
        );
        assert_eq!(pre.lookup(behind, Vec3::Y, &bvh, &mut s), Vec3::ZERO);
        assert_eq!(pre.lookup_visible(behind, Vec3::Y, &bvh, &mut s), Vec3::ZERO);
        let front = Vec3::new(-0.05, 0.0, 0.1);
        assert_eq!(
            pre.lookup_visible(front, Vec3::Y, &bvh, &mut s),
            pre.lookup(front, Vec3::Y, &bvh, &mut s)
        );
    }

    /// A table top's edge (issue 12's seam loss at surfaces that end in the
    /// air): Poisson photons on the top `[0, side]²`, which ends at
    /// `x = side`; within a lookup radius of the edge the estimate's disc
    /// half overhangs the air. Records whose region ends at the edge read
    /// the irradiance there within 3 % (the photons' noise in this mean of
    /// four maps is about 1.5 %); a BVH that does not hold the top (no edge found) reads
    /// the overhang as empty, more than 10 % dark.
    #[test]
    fn records_at_a_table_edge_are_not_dark() {
        let side = 4.0f32;
        let est_radius = (50.0 / (std::f32::consts::PI * 4000.0)).sqrt();
        let top = Bvh::build(sl_geometry::TriangleMesh::from_triangles(
            vec![
                Vec3::new(-1.0, 0.0, -1.0),
                Vec3::new(side, 0.0, -1.0),
                Vec3::new(side, 0.0, side + 1.0),
                Vec3::new(-1.0, 0.0, side + 1.0),
            ],
            vec![[0, 2, 1], [0, 3, 2]],
            vec![0, 0],
        ));
        // Records memoise their estimate at the first lookup, so each BVH
        // gets its own records; four photon maps, as one's mean near the
        // edge is noisy by about 3 %.
        let seeds = 20..24u64;
        let mean_near_edge = |bvh: &Bvh| {
            let ratios = seeds.clone().map(|seed| {
                let (map, truth) = poisson_floor_map(64_000, side, seed);
                let pre = records_holding(&map, side, 50, 150.0, 4);
                let (mut s, mut q) = (Vec::new(), sl_geometry::sampling::RandomStream::keyed(seed, 0, 0));
                let m = 20_000;
                let sum: f64 = (0..m)
                    .map(|_| {
                        let x = Vec3::new(
                            side - q.uniform() * 0.5 * est_radius,
                            0.0,
                            0.5 + q.uniform() * (side - 1.0),
                        );
                        pre.lookup_visible(x, Vec3::Y, bvh, &mut s).x as f64
                    })
                    .sum();
                sum / m as f64 / truth
            });
            ratios.sum::<f64>() / seeds.clone().count() as f64
        };
        let ratio = mean_near_edge(&top);
        assert!((ratio - 1.0).abs() < 0.03, "at the edge: {ratio} of the irradiance");
        let blind = mean_near_edge(&empty_bvh());
        assert!(blind < 0.9, "blind to the edge: {blind}");
    }

    /// issue 12 (holes in precomputed irradiance): where photons are so
    /// sparse that fewer than `every` land within the lookup radius, most
    /// points have no record in range; the lookup read black there and the
    /// room behind a door rendered 20 % dark. It now falls back to the
    /// map's own estimate: a point reads black only where no photon that
    /// is not a record lies near it or near the record serving it (about
    /// 6 % of points here; the hole rule read black at two thirds).
    #[test]
    fn sparse_photons_leave_no_hole_in_precomputed_irradiance() {
        use sl_geometry::sampling::RandomStream;
        // 6400 photons of 1 mW at random on 8 × 8 m: E = 0.1 W/m², about 3
        // photons within the 0.1 m lookup radius, records at every 8th.
        let photons = poisson_floor(6400, 8.0, 3);
        let est = Estimate { k: 50, max_radius: 0.1 };
        let pre = PrecomputedIrradiance::build(PhotonMap::new(photons, 6400), 8, &est);
        let floor = sl_geometry::TriangleMesh::from_triangles(
            vec![
                Vec3::new(-1.0, -1.0, -1.0),
                Vec3::new(-1.0, -1.0, -0.9),
                Vec3::new(-0.9, -1.0, -1.0),
            ],
            vec![[0, 1, 2]],
            vec![0],
        );
        let bvh = Bvh::build(floor);
        let mut s = Vec::new();
        let (mut sum, mut black) = (0.0f64, 0);
        let m = 4000;
        let mut q = RandomStream::keyed(4, 0, 0);
        for _ in 0..m {
            let x = Vec3::new(0.5 + q.uniform() * 7.0, 0.0, 0.5 + q.uniform() * 7.0);
            let e = pre.lookup_visible(x, Vec3::Y, &bvh, &mut s).x;
            black += usize::from(e == 0.0);
            sum += e as f64;
        }
        assert!(black < m / 6, "{black} of {m} points read black");
        let mean = sum / m as f64;
        // The photons' own noise in the mean is about 1.3 %.
        assert!((mean - 0.1).abs() < 0.006, "mean {mean} W/m² vs 0.1");
    }

    /// The mean visible lookup at 40,000 random points of the floor square
    /// `[1, side − 1]²` (a disc radius from its edges), stream `seed`.
    fn mean_lookup(pre: &PrecomputedIrradiance, side: f32, seed: u64) -> f64 {
        let (bvh, mut s) = (empty_bvh(), Vec::new());
        let mut q = sl_geometry::sampling::RandomStream::keyed(seed, 0, 0);
        let m = 40_000;
        let sum: f64 = (0..m)
            .map(|_| {
                let x = Vec3::new(1.0 + q.uniform() * (side - 2.0), 0.0, 1.0 + q.uniform() * (side - 2.0));
                pre.lookup_visible(x, Vec3::Y, &bvh, &mut s).x as f64
            })
            .sum();
        sum / m as f64
    }

    /// `n` photons of 1 mW scattered on the floor `[0, side]²` (a Poisson
    /// process, stream `seed`) as a map, and their irradiance.
    fn poisson_floor_map(n: u32, side: f32, seed: u64) -> (PhotonMap, f64) {
        let map = PhotonMap::new(poisson_floor(n, side, seed), n as u64);
        (map, (n as f64 * 1e-3) / (side * side) as f64)
    }

    /// Records at every `every`-th photon of a floor map over `[0, side]²`,
    /// estimated from `k` photons within the disc that holds `in_disc`
    /// photons on average.
    fn records_holding(map: &PhotonMap, side: f32, k: usize, in_disc: f32, every: usize) -> PrecomputedIrradiance {
        let density = map.len() as f32 / (side * side);
        let est = Estimate {
            k,
            max_radius: (in_disc / (std::f32::consts::PI * density)).sqrt(),
        };
        PrecomputedIrradiance::build(map.clone(), every, &est)
    }

    /// issue 12 (the sun room 1–4 % dark, more so at small k): a lookup
    /// falls back to the map's estimate exactly where no record is near,
    /// and records are photons, so an estimate over every photon there
    /// counted the non-records only and read `1 − 1/every` of the density.
    /// Poisson photons on a plane, sparse (about 2 in a lookup disc: most
    /// lookups fall back) and dense (k within the disc: none does): the
    /// mean lookup at random points is the irradiance within 2 % (the
    /// fallback over all photons read −15 % in the sparse case).
    #[test]
    fn lookups_where_no_record_serves_are_not_biased_low() {
        let side = 10.0f32;
        let (map, truth) = poisson_floor_map(200_000, side, 5);
        for (in_disc, every) in [(2.0f32, 4usize), (2.0, 2), (60.0, 4)] {
            let pre = records_holding(&map, side, 20, in_disc, every);
            let ratio = mean_lookup(&pre, side, 6 + every as u64) / truth;
            assert!(
                (ratio - 1.0).abs() < 0.02,
                "{in_disc} photons per disc, records at every {every}: mean lookup {ratio} of the irradiance"
            );
        }
    }

    /// issue 12 (`photons.precompute_every = 1` read the glazed sun room 4 %
    /// dark, its dim corner 27 %): records at every photon were estimated
    /// from the photons that shape their own Voronoi cells, so the
    /// nearest-record lookup weighted the low estimates up. With
    /// `every = 1` a lookup is now the density estimate at its point: at
    /// random points of a Poisson floor, sparse (about 3 photons in the
    /// largest disc) and denser (about 12), the mean lookup is the
    /// irradiance within 2 % (the records read −25 % in the sparse case).
    #[test]
    fn precompute_every_one_is_not_biased_low_where_photons_are_sparse() {
        let side = 10.0f32;
        let (map, truth) = poisson_floor_map(100_000, side, 8);
        for in_disc in [3.0f32, 12.0] {
            let pre = records_holding(&map, side, 50, in_disc, 1);
            assert!(pre.is_empty(), "no records at every photon");
            let ratio = mean_lookup(&pre, side, 9 + in_disc as u64) / truth;
            assert!(
                (ratio - 1.0).abs() < 0.02,
                "{in_disc} photons per disc: mean lookup {ratio} of the irradiance"
            );
        }
    }

    /// A bounce budget below the map's deepest photon leaves the deeper
    /// photons out; one at or above it reads the records.
    #[test]
    fn lookup_within_a_bounce_budget_counts_only_photons_within_it() {
        let photons: Vec<Photon> = (0..400u32)
            .map(|i| {
                Photon::new(
                    Vec3::new((i % 20) as f32 * 0.05, 0.0, (i / 20) as f32 * 0.05),
                    Vec3::Y,
                    Vec3::splat(0.01),
                    Vec3::Y,
                    (i % 2) as u16,
                )
            })
            .collect();
        let pre = PrecomputedIrradiance::build(PhotonMap::new(photons, 400), 1, &Estimate { k: 40, max_radius: 0.3 });
        let bvh = empty_bvh();
        let mut s = Vec::new();
        let x = Vec3::new(0.5, 0.0, 0.5);
        let all = pre.lookup_visible_within(x, Vec3::Y, 1, Part::All, &bvh, &mut s).x;
        assert_eq!(all, pre.lookup_visible(x, Vec3::Y, &bvh, &mut s).x);
        let direct_only = pre.lookup_visible_within(x, Vec3::Y, 0, Part::All, &bvh, &mut s).x;
        assert!((direct_only / all - 0.5).abs() < 0.15, "{direct_only} vs {all}");
    }

    /// issue 12 (the split 1.6 % darker than traditional photon mapping in
    /// the sun room): the low and high maps were estimated apart, each over
    /// its own nearest photons, so next to every voxel face between them
    /// each disc took in the other class's empty side and both estimates
    /// were diluted. Now both parts come from one disc: they add up to the
    /// traditional estimate exactly, and the low part next to the face is
    /// the low photons' true density.
    #[test]
    fn split_parts_share_one_disc_and_add_up_to_the_whole() {
        // A uniform floor x, z ∈ [0, 4], 1 W/m² (1,600 photons of 10 mW at
        // uniformly random points); x < 1 is high.
        let mut rng = sl_geometry::sampling::RandomStream::keyed(7, 0, 0);
        let photons: Vec<Photon> = (0..1600u32)
            .map(|_| {
                Photon::new(
                    Vec3::new(4.0 * rng.uniform(), 0.0, 4.0 * rng.uniform()),
                    Vec3::Y,
                    Vec3::splat(0.01),
                    Vec3::Y,
                    0,
                )
            })
            .collect();
        let high: Vec<bool> = photons.iter().map(|p| p.position.x < 1.0).collect();
        let est = Estimate { k: 30, max_radius: 0.5 };
        let map = PhotonMap::new(photons.clone(), 1600);
        let pre = PrecomputedIrradiance::build_split(map.clone(), high.clone(), 4, &est);
        let bvh = empty_bvh();
        let traditional = PrecomputedIrradiance::build(map, 4, &est);
        let low_only: Vec<Photon> = photons
            .iter()
            .zip(&high)
            .filter(|(_, h)| !**h)
            .map(|(p, _)| *p)
            .collect();
        let apart = PrecomputedIrradiance::build(PhotonMap::new(low_only, 1600), 4, &est);
        let mut s = Vec::new();
        // Across the face, x ∈ [0.5, 3.5] (the floor's own edges, at 0 and
        // 4, are farther than a disc radius): the low photons there carry
        // 2.5 W per metre of z (x ∈ [1, 3.5] at 1 W/m²).
        let (mut low_int, mut apart_int) = (0.0f64, 0.0f64);
        let (nx, nz) = (120, 10);
        for i in 0..nx {
            for j in 0..nz {
                let x = Vec3::new(0.5 + (i as f32 + 0.5) * 3.0 / nx as f32, 0.0, 1.5 + j as f32 * 0.1);
                let parts = [Part::All, Part::Low, Part::High]
                    .map(|p| pre.lookup_visible_within(x, Vec3::Y, 0, p, &bvh, &mut s));
                let whole = traditional.lookup_visible_within(x, Vec3::Y, 0, Part::All, &bvh, &mut s);
                assert_eq!(parts[0], whole);
                assert!(
                    (parts[1] + parts[2] - parts[0]).abs().max_element() <= 1e-6 * parts[0].x,
                    "{parts:?}"
                );
                let dx = 3.0 / nx as f64 / nz as f64;
                low_int += parts[1].x as f64 * dx;
                apart_int += apart.lookup_visible(x, Vec3::Y, &bvh, &mut s).x as f64 * dx;
            }
        }
        assert!(
            (low_int / 2.5 - 1.0).abs() < 0.03,
            "the low part carries {low_int} W/m of 2.5"
        );
        assert!((apart_int / 2.5 - 1.0).abs() > 0.04, "apart: {apart_int} W/m of 2.5");
    }
}
