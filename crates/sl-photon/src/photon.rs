//! Photons and photon maps (plain data) with density estimation.

use crate::boundary::DiscRegion;
use crate::kdtree::{IndexedKdTree, Neighbour};
use glam::Vec3;
use sl_geometry::Bvh;

/// One stored photon in 24 bytes (issue 15: a third of the memory of
/// pass 1 at 10 M photons). Layout, and what the encoding loses:
///
/// | field | bytes | encoding | error |
/// |---|---|---|---|
/// | position | 12 | `f32` × 3 | none |
/// | flux | 6 | shared-exponent RGB: 13-bit mantissas, one 9-bit exponent | relative to the largest channel ≤ 2⁻¹³ ≈ 1.2·10⁻⁴ |
/// | incident direction | 2 | octahedral, 8 + 8 bits | ≤ [`DIRECTION_ERROR_DEG`] |
/// | normal | 2 | octahedral, 8 + 8 bits | ≤ [`DIRECTION_ERROR_DEG`]; the six axis directions exact |
/// | depth | 2 | `u16` | none |
///
/// The flux keeps every `f32` magnitude (the exponent spans 2⁻²⁵⁵…2²⁵⁶,
/// so scene units and light powers need no scale); rounding is to
/// nearest, so a channel's absolute error is at most 2⁻¹⁴ of a power of
/// two above the largest channel. Axis-aligned walls keep exact normals,
/// so their photons fall in the same voxels and pass the same normal
/// tests as before the encoding. The photon's path index is not stored:
/// maps are in photon-index order, and the one use of the index (the
/// split's pilot, the first emitted photons) counts where it ends while
/// tracing (`TraceResult::pilot_stored`).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Photon {
    /// Hit point on a diffuse surface.
    pub position: Vec3,
    flux: [u16; 3],
    wi: u16,
    normal: u16,
    depth: u16,
}

/// A bound on the angle (degrees) between a unit vector and its octahedral
/// 16-bit encoding, decoded: the largest measured over the sphere is about
/// 0.95° (mean 0.34°), which `directions_round_trip_within_their_bound`
/// checks.
pub const DIRECTION_ERROR_DEG: f32 = 1.0;

impl Photon {
    /// A photon at `position` arriving from unit direction `wi` with flux
    /// `flux` (W per RGB channel, not negative) on a surface of unit
    /// geometric normal `normal` (on `wi`'s side), stored after `depth`
    /// bounces (0: straight from the light). A path that reads this photon
    /// at a gather hit has `depth + 1` more vertices on the light's side,
    /// which `max_depth` budgets (DESIGN.md: the same path length in every
    /// method).
    pub fn new(position: Vec3, wi: Vec3, flux: Vec3, normal: Vec3, depth: u16) -> Self {
        Self {
            position,
            flux: encode_flux(flux),
            wi: encode_direction(wi),
            normal: encode_direction(normal),
            depth,
        }
    }

    /// Unit direction towards where the photon came from.
    #[inline]
    pub fn wi(&self) -> Vec3 {
        decode_direction(self.wi)
    }

    /// Flux (W) per RGB channel.
    #[inline]
    pub fn flux(&self) -> Vec3 {
        decode_flux(self.flux)
    }

    /// Unit geometric normal at the hit, on the side the photon arrived from.
    #[inline]
    pub fn normal(&self) -> Vec3 {
        decode_direction(self.normal)
    }

    /// Bounces before it was stored: 0 straight from the light.
    #[inline]
    pub fn depth(&self) -> u16 {
        self.depth
    }

    /// The encoded fields as plain integers (flux words, direction, normal,
    /// depth), for files that store photons exactly as they are in memory.
    pub fn bits(&self) -> ([u16; 3], u16, u16, u16) {
        (self.flux, self.wi, self.normal, self.depth)
    }

    /// The photon whose encoded fields are `bits` ([`bits`](Self::bits)).
    pub fn from_bits(position: Vec3, (flux, wi, normal, depth): ([u16; 3], u16, u16, u16)) -> Self {
        Self {
            position,
            flux,
            wi,
            normal,
            depth,
        }
    }
}

/// The largest error of a stored photon's flux, relative to its largest
/// channel: half a unit in the 13th bit of a mantissa that has at least
/// 12 (2⁻¹³).
pub const FLUX_RELATIVE_ERROR: f32 = 1.0 / 8192.0;

/// Mantissa bits of each flux channel.
const FLUX_MANTISSA: u32 = 13;
/// The shared exponent's bias: stored `e + FLUX_BIAS` in 9 bits, three in
/// the top of each channel's word.
const FLUX_BIAS: i32 = 255;

/// `2^e` as an `f64` (exact for the exponents a flux encoding uses).
#[inline]
fn pow2(e: i32) -> f64 {
    f64::from_bits(((e + 1023) as u64) << 52)
}

/// Shared-exponent RGB (like rgb9e5, with 13-bit mantissas and a 9-bit
/// exponent): `e` is the exponent with `max < 2^e ≤ 2·max`, each channel
/// is `round(c · 2^(13 − e))`, so the largest has at least 12 significant
/// bits. Zero, negative and non-finite values encode as zero (photons
/// with such flux are never stored).
fn encode_flux(flux: Vec3) -> [u16; 3] {
    let c = flux
        .to_array()
        .map(|v| if v > 0.0 && v.is_finite() { v as f64 } else { 0.0 });
    let max = c[0].max(c[1]).max(c[2]);
    if max <= 0.0 {
        return [0; 3];
    }
    // max = f · 2^e with f in [0.5, 1): the f64 exponent field, unbiased.
    let mut e = ((max.to_bits() >> 52) & 0x7ff) as i32 - 1022;
    let mut q = c.map(|v| round_mantissa(v * pow2(FLUX_MANTISSA as i32 - e)));
    if q.iter().any(|&m| m >> FLUX_MANTISSA != 0) {
        // The largest rounded up to 2^13: one exponent more.
        e += 1;
        q = c.map(|v| round_mantissa(v * pow2(FLUX_MANTISSA as i32 - e)));
    }
    let stored = (e + FLUX_BIAS) as u32;
    debug_assert!(stored < 512, "an f32 flux has an exponent in range");
    std::array::from_fn(|i| (q[i] | ((stored >> (3 * i)) & 7) << FLUX_MANTISSA) as u16)
}

/// `x.round() as u32` for `0 ≤ x ≤ 2^14` (a scaled flux channel), without
/// the libm call `round` is on x86-64's baseline (no SSE4.1): the
/// truncation is exact and so is `x − t`, the fraction below 2^14.
#[inline(always)]
fn round_mantissa(x: f64) -> u32 {
    let t = x as u32;
    t + u32::from(x - f64::from(t) >= 0.5)
}

#[inline]
fn decode_flux(words: [u16; 3]) -> Vec3 {
    let mask = (1u16 << FLUX_MANTISSA) - 1;
    let stored = (0..3).fold(0i32, |e, i| e | (((words[i] >> FLUX_MANTISSA) as i32) << (3 * i)));
    let scale = pow2(stored - FLUX_BIAS - FLUX_MANTISSA as i32);
    Vec3::new(
        ((words[0] & mask) as f64 * scale) as f32,
        ((words[1] & mask) as f64 * scale) as f32,
        ((words[2] & mask) as f64 * scale) as f32,
    )
}

/// Steps of each octahedral coordinate on each side of zero: `q / 127`
/// represents −1, 0 and 1 exactly, so axis directions round-trip.
const OCT_STEPS: f32 = 127.0;

#[inline]
fn sign_not_zero(v: f32) -> f32 {
    if v >= 0.0 { 1.0 } else { -1.0 }
}

/// The octahedral encoding (Cigolle et al. 2014) of a direction, 8 bits a
/// coordinate; a zero or non-finite vector encodes as +z.
fn encode_direction(v: Vec3) -> u16 {
    let l1 = v.x.abs() + v.y.abs() + v.z.abs();
    if !(l1 > 0.0 && l1.is_finite()) {
        return encode_direction(Vec3::Z);
    }
    let (mut x, mut y) = (v.x / l1, v.y / l1);
    if v.z < 0.0 {
        (x, y) = ((1.0 - y.abs()) * sign_not_zero(x), (1.0 - x.abs()) * sign_not_zero(y));
    }
    let q = |c: f32| (round_octahedral(c.clamp(-1.0, 1.0) * OCT_STEPS) as i8) as u8 as u16;
    q(x) | q(y) << 8
}

/// `x.round() as i32` (halves away from zero) for `|x| ≤ 127`, inline (see
/// [`round_mantissa`]): the truncation towards zero is exact, and so is
/// the fraction `x − t`.
#[inline(always)]
fn round_octahedral(x: f32) -> i32 {
    let t = x as i32;
    let f = x - t as f32;
    t + i32::from(f >= 0.5) - i32::from(f <= -0.5)
}

#[inline]
fn decode_direction(code: u16) -> Vec3 {
    let (mut x, mut y) = (
        (code as u8 as i8) as f32 / OCT_STEPS,
        ((code >> 8) as u8 as i8) as f32 / OCT_STEPS,
    );
    let z = 1.0 - x.abs() - y.abs();
    if z < 0.0 {
        (x, y) = ((1.0 - y.abs()) * sign_not_zero(x), (1.0 - x.abs()) * sign_not_zero(y));
    }
    Vec3::new(x, y, z).normalize()
}

/// Parameters of a density estimate.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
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

/// What a disc estimate counts apart and what bounds its disc.
#[derive(Clone, Copy, Default)]
pub struct EstimateScope<'a> {
    /// The photons (by map position) whose part is counted apart.
    pub high: Option<&'a [bool]>,
    /// The scene, whose surfaces cut the disc to the query's region
    /// ([`DiscRegion`]).
    pub bounds: Option<&'a Bvh>,
}

/// A density estimate and the part of it that the photons of one class
/// (the split's high-energy photons) contribute, over the same disc: the
/// rest is the low-energy part, and the two add up to the whole, as the
/// split's partition of the photons does (issue 12: estimating each class
/// over its own neighbours dilutes both at every voxel face between them).
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Parts {
    /// The estimate over every photon.
    pub all: Vec3,
    /// The part of `all` from the marked (high-energy) photons.
    pub high: Vec3,
}

impl Parts {
    /// The part of `all` from the unmarked (low-energy) photons.
    pub fn low(&self) -> Vec3 {
        (self.all - self.high).max(Vec3::ZERO)
    }

    pub(crate) fn scaled(self, s: f64) -> Self {
        Self {
            all: (self.all.as_dvec3() * s).as_vec3(),
            high: (self.high.as_dvec3() * s).as_vec3(),
        }
    }
}

/// Photons with a kd-tree over their positions.
#[derive(Clone, Debug, Default)]
pub struct PhotonMap {
    /// The photons, in photon-index order.
    pub photons: Vec<Photon>,
    /// Photons emitted to build this map (flux normalisation already applied).
    pub emitted: u64,
    /// Over the photons' positions, read from `photons` (no copy).
    tree: IndexedKdTree,
}

impl PhotonMap {
    /// A map over `photons` (in photon-index order) from `emitted` emitted photons.
    pub fn new(photons: Vec<Photon>, emitted: u64) -> Self {
        Self {
            tree: IndexedKdTree::build(photons.len(), |i| photons[i as usize].position),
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
        self.gather_where(x, n, est, |_| true, out);
    }

    /// [`gather`](Self::gather) over the photons whose index `take` accepts
    /// (tested during the search, so the k nearest of those are found).
    fn gather_where(&self, x: Vec3, n: Vec3, est: &Estimate, take: impl Fn(u32) -> bool, out: &mut Vec<Neighbour>) {
        let r = est.max_radius;
        let thickness = DISC_THICKNESS * r;
        self.tree.knn(
            |i| self.photons[i as usize].position,
            x,
            est.k,
            r * r,
            |i| {
                let p = &self.photons[i as usize];
                take(i)
                    && p.normal().dot(n) > NORMAL_COS_MIN
                    && p.wi().dot(n) > 0.0
                    && (p.position - x).dot(n).abs() <= thickness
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
                    |j| self.photons[j as usize].position,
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

    /// Irradiance (W/m²) at `x` with normal `n` facing the side of interest,
    /// over a disc kernel: see [`irradiance_and_radius`](Self::irradiance_and_radius).
    pub fn irradiance(&self, x: Vec3, n: Vec3, est: &Estimate, scratch: &mut Vec<Neighbour>) -> Vec3 {
        self.irradiance_and_radius(x, n, est, scratch).0
    }

    /// Irradiance at a point `x` that is not a photon, with the squared
    /// radius of the disc it was estimated over (zero when no photon is in
    /// range). `E = Σ Φ_p / (π r²)` over the photons strictly inside the
    /// disc of the k-th photon found: for photons scattered as a Poisson
    /// process the k-th lies on the boundary and `E[(k−1)/(π r_k²)] = λ`,
    /// while counting it too gives `λ·k/(k−1)` (the bias issue's density
    /// bias). With fewer than k in range the disc is the largest one, and
    /// every photon in it counts.
    pub fn irradiance_and_radius(&self, x: Vec3, n: Vec3, est: &Estimate, scratch: &mut Vec<Neighbour>) -> (Vec3, f32) {
        self.gather(x, n, est, scratch);
        let (e, r2) = self.disc_estimate(est, None, |_| true, None, None, scratch);
        (e.all, r2)
    }

    /// Irradiance at stored photon `site`, a precomputed-irradiance record
    /// among the sites `0, every, 2·every, …`, with its disc's squared
    /// radius; the part of it from the photons `high` marks (map positions;
    /// `None`: no such part) beside the whole.
    ///
    /// A record serves the points nearer to it than to any other record, so
    /// lookups weight it by its Voronoi cell, which is large where photons
    /// happen to be sparse — exactly where an estimate from the same photons
    /// is low (−1.5 % to −2 % measured in a furnace). So with `every ≥ 2` a
    /// record is estimated from the photons that are *not* sites only, an
    /// independent thinning of the map: its cell and its estimate do not
    /// correlate, and the count ratio `n / (n − sites)` restores the full
    /// density. With `every = 1` the site's own photon is left out (the
    /// others form a Poisson process, Slivnyak: `E[(k−2)/(π r²)] = λ`;
    /// counting it and the boundary photon too gave `λ·k/(k−2)`, +4 % at
    /// k = 50), and the Voronoi bias remains — so
    /// [`PrecomputedIrradiance`](crate::PrecomputedIrradiance) places no
    /// records at `every = 1`.
    pub fn irradiance_at_photon(
        &self,
        site: usize,
        every: usize,
        est: &Estimate,
        scope: EstimateScope,
        scratch: &mut Vec<Neighbour>,
    ) -> (Parts, f32) {
        let p = &self.photons[site];
        let (high, boundary) = (scope.high, scope.bounds.map(|bvh| (bvh, p.position, p.normal())));
        if every >= 2 && self.photons.len() > 1 {
            let scale = self.gather_non_sites(p.position, p.normal(), est, every, scratch);
            let (e, r2) = self.disc_estimate(est, None, |_| true, high, boundary, scratch);
            // No other photon in range is an estimate too — zero over the
            // largest disc — and the record serves that disc like any
            // other: were it left out, lookups would skip exactly the
            // records that read zero (+28 % where ~2 photons fall in a
            // disc, issue 12).
            let r2 = if scratch.is_empty() {
                est.max_radius * est.max_radius
            } else {
                r2
            };
            return (e.scaled(scale), r2);
        }
        self.gather(p.position, p.normal(), est, scratch);
        self.disc_estimate(est, Some(site as u32), |_| true, high, boundary, scratch)
    }

    /// The photons near `x` (normal `n`) that are not sites of precomputed
    /// irradiance (`0, every, 2·every, …`; `every ≥ 2`) into `scratch`, as
    /// [`gather`](Self::gather) finds them, and the factor `n / (n − sites)`
    /// that scales their density to that of all photons (zero when every
    /// photon is a site). The non-sites are an independent thinning of the
    /// map, so an estimate over them does not depend on where the sites
    /// happen to lie: it is the one a record and a lookup that no record
    /// serves may use without bias. (A lookup falls back exactly where no
    /// site is near, so an estimate over every photon there counts the
    /// non-sites only and reads `1 − 1/every` of the density: −4 % over the
    /// sun room at k = 20, issue 12.)
    pub(crate) fn gather_non_sites(
        &self,
        x: Vec3,
        n: Vec3,
        est: &Estimate,
        every: usize,
        scratch: &mut Vec<Neighbour>,
    ) -> f64 {
        let every = every.max(1);
        let others = self.photons.len() - self.photons.len().div_ceil(every);
        if every < 2 || others == 0 {
            scratch.clear();
            return 0.0;
        }
        let every = every as u32;
        self.gather_where(x, n, est, |i| !i.is_multiple_of(every), scratch);
        self.photons.len() as f64 / others as f64
    }

    /// [`irradiance`](Self::irradiance) over the photons that `accept`
    /// takes (e.g. a bounce budget, or those in view of `x`); the k nearest
    /// are found first, `accept` then drops some of them, and the disc stays
    /// that of the k-th, so the estimate is of the accepted photons' density.
    pub fn irradiance_filtered(
        &self,
        x: Vec3,
        n: Vec3,
        est: &Estimate,
        accept: impl FnMut(&Photon) -> bool,
        scratch: &mut Vec<Neighbour>,
    ) -> Vec3 {
        self.irradiance_filtered_parts(x, n, est, accept, EstimateScope::default(), scratch)
            .all
    }

    /// [`irradiance_filtered`](Self::irradiance_filtered) with the part
    /// from the photons `scope.high` marks (map positions) beside the
    /// whole: one disc for both, so the parts add up to the whole estimate
    /// exactly. With `scope.bounds`, over the part of the disc in front of
    /// the surfaces that bound it ([`DiscRegion`]).
    pub fn irradiance_filtered_parts(
        &self,
        x: Vec3,
        n: Vec3,
        est: &Estimate,
        accept: impl FnMut(&Photon) -> bool,
        scope: EstimateScope,
        scratch: &mut Vec<Neighbour>,
    ) -> Parts {
        self.gather(x, n, est, scratch);
        let boundary = scope.bounds.map(|bvh| (bvh, x, n));
        self.disc_estimate(est, None, accept, scope.high, boundary, scratch).0
    }

    /// The disc estimate over the neighbours in `scratch` (as [`gather`]
    /// found them, nearest first): the boundary photon and `site` excluded,
    /// the rest counted where `accept` takes them; the photons `high` marks
    /// also counted apart. With a `boundary` (the scene, the disc's centre
    /// and normal), over the region of the disc in front of the surfaces
    /// that bound it: the photons in it over its area ([`DiscRegion`]).
    pub(crate) fn disc_estimate(
        &self,
        est: &Estimate,
        site: Option<u32>,
        mut accept: impl FnMut(&Photon) -> bool,
        high: Option<&[bool]>,
        boundary: Option<(&Bvh, Vec3, Vec3)>,
        scratch: &[Neighbour],
    ) -> (Parts, f32) {
        if scratch.is_empty() {
            return (Parts::default(), 0.0);
        }
        let full = scratch.len() == est.k;
        let (r2, inside) = if full {
            (scratch[scratch.len() - 1].d2, &scratch[..scratch.len() - 1])
        } else {
            (est.max_radius * est.max_radius, scratch)
        };
        let r2 = r2.max(est.min_radius() * est.min_radius());
        // The region is probed at the first photon that counts: an estimate
        // with none is zero whatever its region, and the probe's rays are
        // most of a sparse estimate's cost.
        let mut region: Option<Option<DiscRegion>> = None;
        let (mut flux, mut flux_high) = (glam::DVec3::ZERO, glam::DVec3::ZERO);
        for nb in inside {
            let p = &self.photons[nb.index as usize];
            if Some(nb.index) == site || !accept(p) {
                continue;
            }
            let region = region.get_or_insert_with(|| {
                boundary.and_then(|(bvh, x, n)| DiscRegion::probe(bvh, x, n, r2.sqrt(), NORMAL_COS_MIN))
            });
            if region.as_ref().is_none_or(|r| r.contains(p.position)) {
                let f = p.flux().as_dvec3();
                flux += f;
                if high.is_some_and(|h| h[nb.index as usize]) {
                    flux_high += f;
                }
            }
        }
        let area = std::f64::consts::PI * r2 as f64 * region.flatten().map_or(1.0, |r| r.share());
        (
            Parts {
                all: (flux / area).as_vec3(),
                high: (flux_high / area).as_vec3(),
            },
            r2,
        )
    }

    /// The most bounces any stored photon took (0 for an empty map).
    pub fn max_depth(&self) -> u16 {
        self.photons.iter().map(|p| p.depth).max().unwrap_or(0)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use sl_geometry::sampling::RandomStream;

    /// The inline roundings are std's `round` bit for bit over their
    /// ranges: every halfway point, its neighbours one ulp away, and
    /// random values.
    #[test]
    fn inline_roundings_are_std_round() {
        let mut rng = RandomStream::keyed(3, 9, 0);
        for i in -254i32..=254 {
            let half = i as f32 * 0.5;
            for x in [half, half.next_down(), half.next_up()] {
                if x.abs() <= 127.0 {
                    assert_eq!(round_octahedral(x), x.round() as i32, "{x}");
                }
            }
        }
        for _ in 0..100_000 {
            let x = (rng.uniform() * 2.0 - 1.0) * 127.0;
            assert_eq!(round_octahedral(x), x.round() as i32, "{x}");
            let y = f64::from(rng.uniform()) * 8192.0;
            assert_eq!(round_mantissa(y), y.round() as u32, "{y}");
        }
        for i in 0..=16_384u32 {
            let half = f64::from(i) * 0.5;
            for y in [half, half.next_down(), half.next_up()] {
                if y >= 0.0 {
                    assert_eq!(round_mantissa(y), y.round() as u32, "{y}");
                }
            }
        }
    }

    fn photon(position: Vec3, normal: Vec3, flux: f32) -> Photon {
        Photon::new(position, normal, Vec3::splat(flux), normal, 0)
    }

    /// `n` photons uniform on the 2 m × 2 m square of y = 0, 1 W in all:
    /// E = 0.25 W/m².
    fn uniform_square(n: u32, r: &mut RandomStream) -> PhotonMap {
        let photons: Vec<Photon> = (0..n)
            .map(|_| {
                photon(
                    Vec3::new(r.uniform() * 2.0, 0.0, r.uniform() * 2.0),
                    Vec3::Y,
                    1.0 / n as f32,
                )
            })
            .collect();
        PhotonMap::new(photons, n as u64)
    }

    /// Uniformly spread photons on a plane estimate the irradiance they carry.
    #[test]
    fn uniform_photons_give_their_irradiance() {
        let map = uniform_square(200_000, &mut RandomStream::keyed(4, 4, 4));
        let est = Estimate {
            k: 400,
            max_radius: 0.3,
        };
        let mut s = Vec::new();
        let e = map.irradiance(Vec3::new(1.0, 0.0, 1.0), Vec3::Y, &est, &mut s);
        assert!((e.x - 0.25).abs() < 0.25 * 0.1, "{e}");
    }

    /// issue 12 (density bias): the disc estimate is unbiased for a Poisson
    /// density, at arbitrary points and at photon sites. Counting the k-th
    /// photon (and the site's own) made it λ·k/(k−1) ≈ +2 % at points and
    /// λ·k/(k−2) ≈ +4 % at sites for k = 50; the mean over 4000 estimates
    /// has a noise of about 0.25 %, so a 1 % bound catches either.
    #[test]
    fn density_estimate_is_unbiased_at_points_and_at_photon_sites() {
        let mut r = RandomStream::keyed(7, 7, 7);
        let n = 200_000u32;
        let map = uniform_square(n, &mut r);
        let est = Estimate { k: 50, max_radius: 0.3 };
        let mut s = Vec::new();
        let (mut at_points, mut at_sites, mut at_sites4, mut m) = (0.0f64, 0.0f64, 0.0f64, 0);
        for i in 0..n as usize {
            let p = map.photons[i].position;
            if m == 4000 || (p.x - 1.0).abs() > 0.5 || (p.z - 1.0).abs() > 0.5 {
                continue;
            }
            m += 1;
            at_sites += map
                .irradiance_at_photon(i, 1, &est, EstimateScope::default(), &mut s)
                .0
                .all
                .x as f64;
            at_sites4 += map
                .irradiance_at_photon(i - i % 4, 4, &est, EstimateScope::default(), &mut s)
                .0
                .all
                .x as f64;
            let q = Vec3::new(0.5 + r.uniform(), 0.0, 0.5 + r.uniform());
            at_points += map.irradiance(q, Vec3::Y, &est, &mut s).x as f64;
        }
        let norm = |v: f64| v / m as f64 / 0.25;
        let (at_points, at_sites, at_sites4) = (norm(at_points), norm(at_sites), norm(at_sites4));
        assert!((at_points - 1.0).abs() < 0.01, "points: {at_points}");
        assert!((at_sites - 1.0).abs() < 0.01, "sites: {at_sites}");
        assert!((at_sites4 - 1.0).abs() < 0.01, "sites of every 4th: {at_sites4}");
    }

    #[test]
    fn thin_walls_and_perpendicular_faces_do_not_leak() {
        // Photons under a wall at y = 0 (facing −y), the query on top (facing +y),
        // and photons on a perpendicular face at x = 0.
        let mut photons = Vec::new();
        for i in 0..1000 {
            let f = i as f32 / 1000.0;
            photons.push(photon(Vec3::new(f, -0.001, f * 0.7), -Vec3::Y, 1.0));
            photons.push(photon(Vec3::new(0.0, f * 0.1, f), Vec3::X, 1.0));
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
        let photons: Vec<Photon> = (0..5000).map(|_| photon(Vec3::ONE, Vec3::Y, 1.0)).collect();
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
                )
            })
            .collect();
        let r = PhotonMap::new(photons.clone(), 10_000).typical_radius(50);
        assert!((r - 0.04).abs() < 0.005, "{r}");
        let mut spot = photons;
        spot.extend((0..10_000u32).map(|_| photon(Vec3::splat(0.5), Vec3::Y, 1.0)));
        let r_spot = PhotonMap::new(spot, 20_000).typical_radius(50);
        assert!(r_spot > 0.6 * r && r_spot <= r, "{r_spot} vs {r}");
        assert_eq!(PhotonMap::new(Vec::new(), 0).typical_radius(50), 0.0);
    }

    /// Flux round-trips within 2⁻¹³ of its largest channel, at every
    /// magnitude an f32 holds (subnormal to huge), and zero stays zero.
    #[test]
    fn flux_round_trips_within_its_bound() {
        let mut r = RandomStream::keyed(9, 9, 9);
        let mut worst = 0.0f64;
        for i in 0..200_000 {
            let scale = 2f32.powi(i % 250 - 140);
            let f = Vec3::new(r.uniform(), r.uniform(), r.uniform()) * scale;
            let back = Photon::new(Vec3::ZERO, Vec3::Y, f, Vec3::Y, 0).flux();
            let max = f.max_element() as f64;
            if max > 0.0 && max > f32::MIN_POSITIVE as f64 {
                let err = (back - f).abs().max_element() as f64 / max;
                worst = worst.max(err);
            }
        }
        assert!(worst <= FLUX_RELATIVE_ERROR as f64 * 1.0001, "{worst}");
        assert!(worst > 2f64.powi(-15), "rounding happens: {worst}");
        for f in [Vec3::ZERO, Vec3::new(-1.0, 0.0, 0.0), Vec3::splat(f32::NAN)] {
            assert_eq!(Photon::new(Vec3::ZERO, Vec3::Y, f, Vec3::Y, 0).flux(), Vec3::ZERO);
        }
        // Values with few bits round-trip exactly (equal-flux photons of
        // a round light power keep it).
        for f in [Vec3::splat(0.25), Vec3::new(3.0, 1.5, 0.0), Vec3::splat(2f32.powi(100))] {
            assert_eq!(Photon::new(Vec3::ZERO, Vec3::Y, f, Vec3::Y, 0).flux(), f);
        }
        assert_eq!(std::mem::size_of::<Photon>(), 24);
    }

    /// Directions round-trip within `DIRECTION_ERROR_DEG` everywhere on the
    /// sphere, the six axis directions exactly.
    #[test]
    fn directions_round_trip_within_their_bound() {
        let mut r = RandomStream::keyed(10, 10, 10);
        let mut worst = 0.0f32;
        for _ in 0..400_000 {
            let v = sl_geometry::sampling::sample_uniform_sphere(r.uniform2());
            let p = Photon::new(Vec3::ZERO, v, Vec3::ONE, v, 0);
            for back in [p.wi(), p.normal()] {
                assert!((back.length() - 1.0).abs() < 1e-6);
                worst = worst.max(back.dot(v).clamp(-1.0, 1.0).acos().to_degrees());
            }
        }
        assert!(worst <= DIRECTION_ERROR_DEG, "{worst}°");
        assert!(worst > 0.5 * DIRECTION_ERROR_DEG, "the bound is tight: {worst}°");
        for a in [Vec3::X, Vec3::Y, Vec3::Z, -Vec3::X, -Vec3::Y, -Vec3::Z] {
            let p = Photon::new(Vec3::ZERO, a, Vec3::ONE, a, 3);
            assert_eq!((p.wi(), p.normal(), p.depth()), (a, a, 3));
        }
    }
}
