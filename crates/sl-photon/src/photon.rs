//! Photons and photon maps (plain data) with density estimation.

use crate::kdtree::{KdTree, Neighbour};
use glam::Vec3;

/// One stored photon: where it landed, where it came from, what it carries.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Photon {
    /// Hit point on a diffuse surface.
    pub position: Vec3,
    /// Unit direction towards where the photon came from.
    pub wi: Vec3,
    /// Flux (W) per RGB channel.
    pub flux: Vec3,
    /// Unit geometric normal at the hit, on the side the photon arrived from.
    pub normal: Vec3,
    /// Index of the emitted photon (path) that stored it.
    pub index: u32,
}

/// Parameters of a density estimate.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Estimate {
    /// Photons per estimate (k nearest).
    pub k: usize,
    /// Largest search radius (m).
    pub max_radius: f32,
}

impl Estimate {
    /// The smallest radius used for the estimate's area, a fraction of the
    /// largest: thousands of coincident photons give a large but finite
    /// irradiance instead of a division by zero.
    pub fn min_radius(&self) -> f32 {
        self.max_radius * 1e-3
    }
}

/// Photons at most this far off the query's tangent plane, relative to the
/// search radius, count (a disc kernel, not a sphere).
const DISC_THICKNESS: f32 = 0.25;
/// Photons whose surface normal differs from the query's by more than
/// ~60° (other side of a thin wall, a perpendicular face) do not count.
const NORMAL_COS_MIN: f32 = 0.5;

/// Photons with a kd-tree over their positions.
#[derive(Clone, Debug, Default)]
pub struct PhotonMap {
    /// The photons, in photon-index order.
    pub photons: Vec<Photon>,
    /// Photons emitted to build this map (flux normalisation already applied).
    pub emitted: u64,
    tree: KdTree,
}

impl PhotonMap {
    /// A map over `photons` (in photon-index order) from `emitted` emitted photons.
    pub fn new(photons: Vec<Photon>, emitted: u64) -> Self {
        let positions: Vec<Vec3> = photons.iter().map(|p| p.position).collect();
        Self {
            tree: KdTree::build(&positions),
            photons,
            emitted,
        }
    }

    /// Number of stored photons.
    pub fn len(&self) -> usize {
        self.photons.len()
    }

    /// True when no photon is stored.
    pub fn is_empty(&self) -> bool {
        self.photons.is_empty()
    }

    /// The k nearest photons around surface point `x` (normal `n`, either
    /// side) that lie on the same surface: within the disc of the search
    /// radius, with a normal that agrees and arriving from `n`'s side.
    pub fn gather(&self, x: Vec3, n: Vec3, est: &Estimate, out: &mut Vec<Neighbour>) {
        let r = est.max_radius;
        let thickness = DISC_THICKNESS * r;
        self.tree.knn(
            x,
            est.k,
            r * r,
            |i| {
                let p = &self.photons[i as usize];
                p.normal.dot(n) > NORMAL_COS_MIN && p.wi.dot(n) > 0.0 && (p.position - x).dot(n).abs() <= thickness
            },
            out,
        );
    }

    /// The radius that holds `k` photons at the map's density over the
    /// area photons actually cover: each photon covers about `π r_k² / k`
    /// (`r_k` the distance to its `k`-th nearest neighbour), so the covered
    /// area is `N · mean(π r_k² / k)` and the radius holding `k` photons at
    /// that density is the root mean square of `r_k` — over up to 255
    /// photons spread evenly through the map, the largest 5 % dropped (a
    /// stray photon far from the rest). Zero for an empty map. Unlike
    /// `stored / total area` it is not diluted by geometry no photon
    /// reaches (a huge ground plane outside a closed room), and unlike a
    /// median it is not pulled down by a small, very bright spot.
    pub fn typical_radius(&self, k: usize) -> f32 {
        if self.photons.is_empty() {
            return 0.0;
        }
        let step = self.photons.len().div_ceil(255);
        let mut scratch = Vec::with_capacity(k);
        let mut r2: Vec<f64> = (0..self.photons.len())
            .step_by(step)
            .map(|i| {
                self.tree.knn(
                    self.photons[i].position,
                    k.max(1),
                    f32::INFINITY,
                    |_| true,
                    &mut scratch,
                );
                scratch.last().map_or(0.0, |nb| nb.d2 as f64)
            })
            .collect();
        r2.sort_by(f64::total_cmp);
        let kept = &r2[..r2.len() - r2.len() / 20];
        (kept.iter().sum::<f64>() / kept.len() as f64).sqrt() as f32
    }

    /// Irradiance (W/m²) at `x` with normal `n` facing the side of interest:
    /// `E = Σ Φ_p / (π r²)`, `r` the distance of the k-th photon found, or
    /// the maximum radius when fewer are in range (a disc kernel).
    pub fn irradiance(&self, x: Vec3, n: Vec3, est: &Estimate, scratch: &mut Vec<Neighbour>) -> Vec3 {
        self.irradiance_and_radius(x, n, est, scratch).0
    }

    /// [`irradiance`](Self::irradiance) with the squared radius of the disc
    /// it was estimated over (zero when no photon is in range).
    pub fn irradiance_and_radius(&self, x: Vec3, n: Vec3, est: &Estimate, scratch: &mut Vec<Neighbour>) -> (Vec3, f32) {
        self.gather(x, n, est, scratch);
        if scratch.is_empty() {
            return (Vec3::ZERO, 0.0);
        }
        let r2 = if scratch.len() == est.k {
            scratch[scratch.len() - 1].d2
        } else {
            est.max_radius * est.max_radius
        };
        let r2 = r2.max(est.min_radius() * est.min_radius());
        let mut flux = glam::DVec3::ZERO;
        for nb in scratch.iter() {
            flux += self.photons[nb.index as usize].flux.as_dvec3();
        }
        ((flux / (std::f64::consts::PI * r2 as f64)).as_vec3(), r2)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use sl_geometry::sampling::RandomStream;

    fn photon(position: Vec3, normal: Vec3, flux: f32, index: u32) -> Photon {
        Photon {
            position,
            wi: normal,
            flux: Vec3::splat(flux),
            normal,
            index,
        }
    }

    /// Uniformly spread photons on a plane estimate the irradiance they carry.
    #[test]
    fn uniform_photons_give_their_irradiance() {
        let mut r = RandomStream::keyed(4, 4, 4);
        let n = 200_000;
        // 1 W total on a 2 m × 2 m square: E = 0.25 W/m².
        let photons: Vec<Photon> = (0..n)
            .map(|i| {
                photon(
                    Vec3::new(r.uniform() * 2.0, 0.0, r.uniform() * 2.0),
                    Vec3::Y,
                    1.0 / n as f32,
                    i,
                )
            })
            .collect();
        let map = PhotonMap::new(photons, n as u64);
        let est = Estimate {
            k: 400,
            max_radius: 0.3,
        };
        let mut s = Vec::new();
        let e = map.irradiance(Vec3::new(1.0, 0.0, 1.0), Vec3::Y, &est, &mut s);
        assert!((e.x - 0.25).abs() < 0.25 * 0.1, "{e}");
    }

    #[test]
    fn thin_walls_and_perpendicular_faces_do_not_leak() {
        // Photons under a wall at y = 0 (facing −y), the query on top (facing +y),
        // and photons on a perpendicular face at x = 0.
        let mut photons = Vec::new();
        for i in 0..1000 {
            let f = i as f32 / 1000.0;
            photons.push(photon(Vec3::new(f, -0.001, f * 0.7), -Vec3::Y, 1.0, i));
            photons.push(photon(Vec3::new(0.0, f * 0.1, f), Vec3::X, 1.0, 1000 + i));
        }
        let map = PhotonMap::new(photons, 2000);
        let est = Estimate { k: 50, max_radius: 0.2 };
        let mut s = Vec::new();
        assert_eq!(
            map.irradiance(Vec3::new(0.05, 0.0, 0.05), Vec3::Y, &est, &mut s),
            Vec3::ZERO
        );
        // From below, the wall's own photons count.
        assert!(map.irradiance(Vec3::new(0.5, -0.001, 0.35), -Vec3::Y, &est, &mut s).x > 0.0);
    }

    #[test]
    fn stiff_neighbourhoods_stay_finite() {
        let photons: Vec<Photon> = (0..5000).map(|i| photon(Vec3::ONE, Vec3::Y, 1.0, i)).collect();
        let map = PhotonMap::new(photons, 5000);
        let est = Estimate { k: 50, max_radius: 0.1 };
        let mut s = Vec::new();
        let e = map.irradiance(Vec3::ONE, Vec3::Y, &est, &mut s);
        assert!(e.is_finite() && e.x > 0.0);
        assert_eq!(map.irradiance(Vec3::ZERO, Vec3::Y, &est, &mut s), Vec3::ZERO);
        let empty = PhotonMap::new(Vec::new(), 0);
        assert_eq!(empty.irradiance(Vec3::ZERO, Vec3::Y, &est, &mut s), Vec3::ZERO);
    }

    /// The typical radius measures where photons are: a 100 × 100 grid on
    /// a unit square holds k = 50 within √(50 / (π · 10⁴)) ≈ 0.04 m,
    /// whatever else the scene contains — and 10 000 more photons on one
    /// point (a laser spot) change that by less than 40 %.
    #[test]
    fn typical_radius_is_the_k_nearest_distance_where_photons_land() {
        let photons: Vec<Photon> = (0..10_000u32)
            .map(|i| {
                photon(
                    Vec3::new((i % 100) as f32 / 100.0, 0.0, (i / 100) as f32 / 100.0),
                    Vec3::Y,
                    1.0,
                    i,
                )
            })
            .collect();
        let r = PhotonMap::new(photons.clone(), 10_000).typical_radius(50);
        assert!((r - 0.04).abs() < 0.005, "{r}");
        let mut spot = photons;
        spot.extend((0..10_000u32).map(|i| photon(Vec3::splat(0.5), Vec3::Y, 1.0, 10_000 + i)));
        let r_spot = PhotonMap::new(spot, 20_000).typical_radius(50);
        assert!(r_spot > 0.6 * r && r_spot <= r, "{r_spot} vs {r}");
        assert_eq!(PhotonMap::new(Vec::new(), 0).typical_radius(50), 0.0);
    }
}
