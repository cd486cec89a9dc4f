//! Precomputed irradiance (Christensen 1999): irradiance estimated once at
//! every Nth photon position, then looked up as the nearest record whose
//! normal agrees — the cheap `E(y)` that final-gather rays read.

use crate::kdtree::{KdTree, Neighbour};
use crate::photon::{Estimate, PhotonMap};
use glam::Vec3;
use rayon::prelude::*;
use sl_geometry::{Bvh, Ray};

/// Irradiance at one photon position.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct IrradianceRecord {
    /// Where (a stored photon's position).
    pub position: Vec3,
    /// The photon's surface normal (side it arrived from).
    pub normal: Vec3,
    /// Irradiance from the map's k nearest photons (W/m²).
    pub irradiance: Vec3,
    /// Squared radius of the disc that estimate covered: the record
    /// stands for the irradiance there and nowhere else.
    pub radius2: f32,
}

/// Records of precomputed irradiance with a kd-tree for lookups.
#[derive(Clone, Debug, Default)]
pub struct PrecomputedIrradiance {
    /// The records, in photon-index order.
    pub records: Vec<IrradianceRecord>,
    tree: KdTree,
    max_radius: f32,
}

/// A record serves a point when their normals are within ~37°.
const LOOKUP_NORMAL_COS_MIN: f32 = 0.8;
/// Records [`PrecomputedIrradiance::lookup_visible`] tries when the
/// nearest one is hidden behind a wall.
const VISIBLE_CANDIDATES: usize = 8;
/// The visibility segment runs this far (relative to its length) above
/// both surfaces, so it cannot graze either.
const VISIBILITY_LIFT: f32 = 0.25;

impl PrecomputedIrradiance {
    /// Estimates irradiance at every `every`-th photon of `map` (in photon
    /// order) with `est`. Parallel, and independent of the thread count.
    pub fn build(map: &PhotonMap, every: usize, est: &Estimate) -> Self {
        let every = every.max(1);
        let sites: Vec<usize> = (0..map.len()).step_by(every).collect();
        let records: Vec<IrradianceRecord> = sites
            .par_chunks(1024)
            .flat_map_iter(|chunk| {
                let mut scratch = Vec::with_capacity(est.k);
                chunk
                    .iter()
                    .map(|&i| {
                        let p = &map.photons[i];
                        let (irradiance, radius2) = map.irradiance_and_radius(p.position, p.normal, est, &mut scratch);
                        IrradianceRecord {
                            position: p.position,
                            normal: p.normal,
                            irradiance,
                            radius2,
                        }
                    })
                    .collect::<Vec<_>>()
            })
            .collect();
        Self::from_records(records, est.max_radius)
    }

    /// Records as [`PrecomputedIrradiance::build`] made them (e.g. read
    /// back from a file), looked up within `max_radius`: the same records
    /// give the same lookups, bit for bit.
    pub fn from_records(records: Vec<IrradianceRecord>, max_radius: f32) -> Self {
        let positions: Vec<Vec3> = records.iter().map(|r| r.position).collect();
        Self {
            tree: KdTree::build(&positions),
            records,
            max_radius,
        }
    }

    /// The lookup radius (the estimate's largest radius).
    pub fn max_radius(&self) -> f32 {
        self.max_radius
    }

    /// Number of records.
    pub fn len(&self) -> usize {
        self.records.len()
    }

    /// True without records.
    pub fn is_empty(&self) -> bool {
        self.records.is_empty()
    }

    /// Irradiance at `x` (normal `n`, on the side of interest): the nearest
    /// record whose normal agrees with `n` and whose estimate's disc holds
    /// `x`; zero where none does (no photon arrived nearby). The disc test
    /// keeps a record inside a small bright spot (coincident photons, a
    /// tiny disc and a huge irradiance) from serving points outside it.
    pub fn lookup(&self, x: Vec3, n: Vec3, scratch: &mut Vec<Neighbour>) -> Vec3 {
        self.nearest(x, n, 1, scratch);
        scratch
            .first()
            .map_or(Vec3::ZERO, |nb| self.records[nb.index as usize].irradiance)
    }

    /// [`lookup`](Self::lookup) that only takes a record `x` can see: the
    /// segment between the two, lifted off both surfaces, must be free in
    /// `bvh`. Without it a thin wall standing on a floor leaks: records on
    /// the lit side of the floor serve the dark side, in the same plane
    /// with the same normal. When the nearest record is hidden, the
    /// nearest visible one of the next few serves; none gives zero.
    pub fn lookup_visible(&self, x: Vec3, n: Vec3, bvh: &Bvh, scratch: &mut Vec<Neighbour>) -> Vec3 {
        let e = self.lookup(x, n, scratch);
        match scratch.first() {
            None => return Vec3::ZERO,
            Some(nb) if self.visible(x, n, nb.index, bvh) => return e,
            Some(_) => {}
        }
        self.nearest(x, n, VISIBLE_CANDIDATES, scratch);
        scratch
            .iter()
            .skip(1)
            .find(|nb| self.visible(x, n, nb.index, bvh))
            .map_or(Vec3::ZERO, |nb| self.records[nb.index as usize].irradiance)
    }

    /// The `k` nearest records that may serve `x` (normal `n`) into `scratch`.
    fn nearest(&self, x: Vec3, n: Vec3, k: usize, scratch: &mut Vec<Neighbour>) {
        let r = self.max_radius;
        self.tree.knn(
            x,
            // The tests run inside the search, so the nearest accepted
            // records are found directly (k = 1 prunes hardest).
            k,
            r * r,
            |i| {
                let rec = &self.records[i as usize];
                rec.normal.dot(n) > LOOKUP_NORMAL_COS_MIN && rec.position.distance_squared(x) <= rec.radius2
            },
            scratch,
        );
    }

    /// Whether record `i` is in view of surface point `x` (normal `n`).
    fn visible(&self, x: Vec3, n: Vec3, i: u32, bvh: &Bvh) -> bool {
        let rec = &self.records[i as usize];
        let l = rec.position.distance(x);
        // Above the positions' own rounding (relative to their magnitude).
        let eps = 64.0 * f32::EPSILON * x.abs().max_element().max(rec.position.abs().max_element());
        if l <= eps {
            return true;
        }
        let lift = (VISIBILITY_LIFT * l).max(eps);
        let a = x + n * lift;
        let b = rec.position + rec.normal * lift;
        !bvh.occluded(&Ray::new(a, b - a), 1.0)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::photon::Photon;

    #[test]
    fn lookup_takes_the_nearest_record_with_an_agreeing_normal() {
        let mut photons = Vec::new();
        for i in 0..400u32 {
            let (x, z) = ((i % 20) as f32 * 0.05, (i / 20) as f32 * 0.05);
            photons.push(Photon {
                position: Vec3::new(x, 0.0, z),
                wi: Vec3::Y,
                flux: Vec3::splat(0.01),
                normal: Vec3::Y,
                index: i,
            });
        }
        let map = PhotonMap::new(photons, 400);
        let est = Estimate { k: 20, max_radius: 0.3 };
        let pre = PrecomputedIrradiance::build(&map, 4, &est);
        assert_eq!(pre.len(), 100);
        let mut s = Vec::new();
        let e = pre.lookup(Vec3::new(0.5, 0.0, 0.5), Vec3::Y, &mut s);
        // 0.01 W per 0.0025 m² = 4 W/m² in the interior.
        assert!((e.x - 4.0).abs() < 1.5, "{e}");
        // The other side of the surface has no record: zero, not a leak.
        assert_eq!(pre.lookup(Vec3::new(0.5, 0.0, 0.5), -Vec3::Y, &mut s), Vec3::ZERO);
        assert_eq!(pre.lookup(Vec3::new(5.0, 0.0, 5.0), Vec3::Y, &mut s), Vec3::ZERO);
    }

    /// A one-polygon wall standing on a floor: records on its lit side
    /// must not serve the floor behind it (same plane, same normal).
    #[test]
    fn lookup_visible_does_not_see_through_a_wall() {
        let photons: Vec<Photon> = (0..400u32)
            .map(|i| Photon {
                position: Vec3::new(-0.01 - (i % 20) as f32 * 0.01, 0.0, (i / 20) as f32 * 0.01),
                wi: Vec3::Y,
                flux: Vec3::splat(0.01),
                normal: Vec3::Y,
                index: i,
            })
            .collect();
        let map = PhotonMap::new(photons, 400);
        let pre = PrecomputedIrradiance::build(&map, 1, &Estimate { k: 40, max_radius: 0.3 });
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
        assert!(pre.lookup(behind, Vec3::Y, &mut s).x > 0.0, "the plain lookup leaks");
        assert_eq!(pre.lookup_visible(behind, Vec3::Y, &bvh, &mut s), Vec3::ZERO);
        let front = Vec3::new(-0.05, 0.0, 0.1);
        assert_eq!(
            pre.lookup_visible(front, Vec3::Y, &bvh, &mut s),
            pre.lookup(front, Vec3::Y, &mut s)
        );
    }
}
