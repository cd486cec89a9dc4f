//! Sampling warps from the unit square to shapes and directions (pbrt-v4
//! §A.5), a discrete distribution for choosing among weighted items, and
//! the random streams that feed them (independent or Sobol).
//! Every warp states its pdf; the tests check each by a χ² test.

use glam::{Vec2, Vec3};
use rand_pcg::Pcg32;
use rand_pcg::rand_core::Rng;
use std::f32::consts::{FRAC_1_PI, FRAC_PI_2, FRAC_PI_4, PI};

/// A random stream keyed by `(seed, purpose, index)`: the same key gives
/// the same numbers whatever thread draws them, which is what makes renders
/// bit-identical at any thread count. `purpose` separates uses (camera
/// samples, photons, …) so their streams never overlap.
///
/// A stream is either independent (PCG, [`RandomStream::keyed`]) or a
/// pixel's Owen-scrambled Sobol sampler ([`RandomStream::sobol`], the
/// `sobol` module): then its numbers are keyed by (seed, pixel, sample
/// index, dimension) and the integrator says which dimensions each
/// decision draws from ([`RandomStream::use_dimensions`], pbrt's
/// `StartPixelSample` dimension argument), so a path's depth-d decision
/// always reads the same dimensions. Draws beyond a use's dimensions come
/// from a PCG stream hashed from (pixel, sample, use). On an independent
/// stream the sampler calls do nothing and the numbers are what they were.
#[derive(Clone, Debug)]
pub struct RandomStream {
    pcg: Pcg32,
    sobol: Option<SobolState>,
}

/// Where a Sobol stream is in its pixel's samples and dimensions.
#[derive(Clone, Copy, Debug)]
struct SobolState {
    /// Hash of (seed, purpose, pixel).
    key: u64,
    /// The pixel's first sample index (a progressive pass goes on from the
    /// samples of the passes before).
    first: u32,
    /// The pixel's samples from `first` (one pass's).
    samples: u32,
    /// The camera sample being drawn, counted from `first`.
    pixel_sample: u32,
    /// The Sobol points the draws read: the camera sample's, or one of its
    /// sub-samples' ([`RandomStream::use_sub_sample`]).
    index: crate::sobol::SampleIndex,
    /// The next dimension to draw.
    dimension: u32,
    /// The end of the current use's dimensions.
    end: u32,
    /// The use whose fallback stream is yet to be keyed (keyed at its
    /// first fallback draw: most uses never draw past their dimensions).
    unkeyed_use: Option<u32>,
}

impl SobolState {
    /// The camera sample's own Sobol points.
    fn camera_index(&self) -> crate::sobol::SampleIndex {
        crate::sobol::SampleIndex {
            base: self.first,
            local: self.pixel_sample,
            count: self.samples,
        }
    }
}

/// The dimensions one use of a sample draws from: `len` of them from
/// `start` (a 2-D draw takes two).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Dimensions {
    /// The first.
    pub start: u32,
    /// How many.
    pub len: u32,
}

impl Dimensions {
    /// No Sobol dimensions: every draw from the hashed PCG fallback.
    pub const NONE: Self = Self { start: 0, len: 0 };

    /// One past the last.
    pub const fn end(self) -> u32 {
        self.start + self.len
    }
}

/// The dimensions a camera sample's film position draws from; a sample's
/// other uses start after them.
pub const FILM_DIMENSIONS: Dimensions = Dimensions { start: 0, len: 2 };

/// SplitMix64 finaliser: a bijective 64-bit mix.
#[inline]
pub(crate) fn splitmix64(mut z: u64) -> u64 {
    z = z.wrapping_add(0x9E37_79B9_7F4A_7C15);
    z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
    z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
    z ^ (z >> 31)
}

/// The state of the stream keyed `(seed, purpose, index)`.
#[inline]
fn key(seed: u64, purpose: u64, index: u64) -> u64 {
    splitmix64(splitmix64(splitmix64(seed) ^ purpose) ^ index)
}

/// A 0.32 fraction as a float in [0, 1) with its top 24 bits (never 1.0).
#[inline]
fn unit(bits: u32) -> f32 {
    (bits >> 8) as f32 * (1.0 / (1u32 << 24) as f32)
}

impl RandomStream {
    /// The independent stream for one `(seed, purpose, index)`.
    #[inline]
    pub fn keyed(seed: u64, purpose: u64, index: u64) -> Self {
        Self {
            pcg: Pcg32::new(key(seed, purpose, index), splitmix64(purpose ^ 0x5EC0_DA11)),
            sobol: None,
        }
    }

    /// The Sobol sampler of pixel `pixel` (keyed with `seed` and `purpose`
    /// as [`RandomStream::keyed`] is) for its `samples` samples from
    /// `first_sample` (a pass's: a multiple of `samples`, so that with a
    /// power of two they are a net). Call
    /// [`RandomStream::start_pixel_sample`] before each sample.
    pub fn sobol(seed: u64, purpose: u64, pixel: u64, (first_sample, samples): (u32, u32)) -> Self {
        let mut s = Self::keyed(seed, purpose, pixel);
        let index = crate::sobol::SampleIndex {
            base: first_sample,
            local: 0,
            count: samples.max(1),
        };
        s.sobol = Some(SobolState {
            key: key(seed, purpose, pixel),
            first: first_sample,
            samples: samples.max(1),
            pixel_sample: 0,
            index,
            dimension: 0,
            end: 0,
            unkeyed_use: None,
        });
        s.start_pixel_sample(0);
        s
    }

    /// True for a Sobol sampler, false for an independent stream.
    #[inline]
    pub fn is_low_discrepancy(&self) -> bool {
        self.sobol.is_some()
    }

    /// Starts the pixel's `sample`-th sample (counted from the stream's
    /// first), at the film position's dimensions ([`FILM_DIMENSIONS`]).
    #[inline]
    pub fn start_pixel_sample(&mut self, sample: u32) {
        if let Some(s) = &mut self.sobol {
            s.pixel_sample = sample;
            s.index = s.camera_index();
        }
        self.use_dimensions(FILM_DIMENSIONS);
    }

    /// The next draws of this sample read `dims` (a draw past their end
    /// reads the fallback stream of this use). With no dimensions
    /// ([`Dimensions::NONE`]) the draws go on along the fallback stream
    /// of the use before: re-keying it would give every such use (each
    /// vertex past the laid-out ones) the same numbers.
    #[inline]
    pub fn use_dimensions(&mut self, dims: Dimensions) {
        if let Some(s) = &mut self.sobol {
            s.dimension = dims.start;
            s.end = dims.end();
            if dims.len > 0 {
                s.unkeyed_use = Some(dims.start);
            }
        }
    }

    /// The fallback stream, keyed by (pixel, sample, use) at the use's
    /// first draw from it.
    #[inline]
    fn fallback(&mut self) -> &mut Pcg32 {
        if let Some(s) = &mut self.sobol
            && let Some(start) = s.unkeyed_use.take()
        {
            let index = s.index.base.wrapping_add(s.index.local);
            let use_key = splitmix64(s.key ^ splitmix64((u64::from(index) << 32) | u64::from(start)));
            self.pcg = Pcg32::new(use_key, 0x5EC0_DA11);
        }
        &mut self.pcg
    }

    /// The next uses draw the `j`-th of `n` sub-samples of the current
    /// camera sample (a gather ray of `n`, say): sub-sample `s·n + j` of
    /// the pixel's `samples · n`, so the sub-samples of all the pixel's
    /// camera samples together are one low-discrepancy set. Follow with
    /// [`RandomStream::use_dimensions`]; [`RandomStream::end_sub_samples`]
    /// returns to the camera sample.
    #[inline]
    pub fn use_sub_sample(&mut self, j: u32, n: u32) {
        if let Some(s) = &mut self.sobol {
            s.index = crate::sobol::SampleIndex {
                base: s.first.wrapping_mul(n),
                local: s.pixel_sample.wrapping_mul(n).wrapping_add(j),
                count: s.samples.wrapping_mul(n).max(1),
            };
        }
    }

    /// Back to the camera sample's own index after [`RandomStream::use_sub_sample`].
    #[inline]
    pub fn end_sub_samples(&mut self) {
        if let Some(s) = &mut self.sobol {
            s.index = s.camera_index();
        }
    }

    /// The hash of the next `width` Sobol dimensions, advancing past them;
    /// `None` when they are not all in the current use (or the stream is
    /// independent).
    #[inline]
    fn next_dimensions(&mut self, width: u32) -> Option<(crate::sobol::SampleIndex, u64)> {
        let s = self.sobol.as_mut()?;
        if s.dimension + width > s.end {
            return None;
        }
        let hash = splitmix64(s.key ^ splitmix64(u64::from(s.dimension) ^ 0xD1B5_4A32_D192_ED03));
        s.dimension += width;
        Some((s.index, hash))
    }

    /// 32 uniform bits: the next Sobol dimension, or the PCG stream.
    #[inline]
    fn bits(&mut self) -> u32 {
        match self.next_dimensions(1) {
            Some((index, hash)) => crate::sobol::sample_1d(index, hash),
            None => self.fallback().next_u32(),
        }
    }

    /// A uniform float in [0, 1) with 24 random bits (never 1.0).
    #[inline]
    pub fn uniform(&mut self) -> f32 {
        unit(self.bits())
    }

    /// Two uniform floats in [0, 1) (on a Sobol stream, one 2-D point of
    /// a (0,2)-sequence).
    #[inline]
    pub fn uniform2(&mut self) -> Vec2 {
        if let Some((index, hash)) = self.next_dimensions(2) {
            let [x, y] = crate::sobol::sample_2d(index, hash);
            return Vec2::new(unit(x), unit(y));
        }
        let x = self.uniform();
        Vec2::new(x, self.uniform())
    }

    /// A uniform integer in `0..n` (n > 0), by Lemire's multiply-shift
    /// (on a Sobol stream, stratified over the samples).
    #[inline]
    pub fn below(&mut self, n: u32) -> u32 {
        ((self.bits() as u64 * n as u64) >> 32) as u32
    }
}

/// Uniform barycentrics on a triangle (pbrt-v4 `SampleUniformTriangle`,
/// Heitz 2019: area-preserving, no square root).
#[inline]
pub fn sample_uniform_triangle(u: Vec2) -> [f32; 3] {
    let (b0, b1) = if u.x < u.y {
        let b0 = u.x / 2.0;
        (b0, u.y - b0)
    } else {
        let b1 = u.y / 2.0;
        (u.x - b1, b1)
    };
    [b0, b1, 1.0 - b0 - b1]
}

/// A triangle seen from a point as a spherical triangle of the unit
/// directions to its vertices, for sampling directions uniform in the
/// solid angle it subtends (Arvo 1995, "Stratified sampling of spherical
/// triangles"). Computed in f64: the angles' excess over π is the area,
/// and in f32 it would be rounding noise below a few millisteradians.
#[derive(Clone, Copy, Debug)]
pub struct SphericalTriangle {
    /// The triangle.
    v: [Vec3; 3],
    /// The point it is seen from.
    p: Vec3,
    /// Unit directions from `p` to the vertices.
    dirs: [glam::DVec3; 3],
    /// The angle at the first vertex.
    alpha: f64,
    /// The solid angle (sr).
    pub area: f64,
}

impl SphericalTriangle {
    /// Triangle `v` seen from `p`; `None` when it subtends no solid angle
    /// (seen edge-on, degenerate, or `p` on a vertex).
    pub fn new(v: [Vec3; 3], p: Vec3) -> Option<Self> {
        let [a, b, c] = v.map(|x| (x - p).as_dvec3().normalize_or_zero());
        let unit = |x: glam::DVec3| (x.length_squared() > 0.0).then(|| x.normalize());
        // The great circles through each pair of vertices, by their normals.
        let (n_ab, n_bc, n_ca) = (unit(a.cross(b))?, unit(b.cross(c))?, unit(c.cross(a))?);
        let angle = |x: glam::DVec3, y: glam::DVec3| x.cross(y).length().atan2(x.dot(y));
        // The angles at a, b and c; the area is their excess over π (Girard).
        let alpha = angle(n_ab, -n_ca);
        let area = alpha + angle(n_bc, -n_ab) + angle(n_ca, -n_bc) - std::f64::consts::PI;
        (area > 0.0).then_some(SphericalTriangle {
            v,
            p,
            dirs: [a, b, c],
            alpha,
            area,
        })
    }

    /// The barycentrics of the point on the triangle's plane that the
    /// direction of `u` meets (uniform in solid angle: pdf `1/area`). The
    /// sub-triangle of area `u.x · area` fixes its third vertex `c'` on the
    /// arc from `a` to `c` (its angle at `c'` by Girard), and `u.y` places
    /// the direction on the arc from `b` to `c'` so that area stays uniform.
    pub fn sample(&self, u: Vec2) -> [f32; 3] {
        use glam::DVec3;
        let [a, b, c] = self.dirs;
        let unit = |x: DVec3| x.try_normalize().unwrap_or(DVec3::ZERO);
        let (sin_alpha, cos_alpha) = self.alpha.sin_cos();
        let (sin_sub, cos_sub) = (std::f64::consts::PI + u.x as f64 * self.area).sin_cos();
        let sin_phi = sin_sub * cos_alpha - cos_sub * sin_alpha;
        let cos_phi = cos_sub * cos_alpha + sin_sub * sin_alpha;
        let k1 = cos_phi + cos_alpha;
        let k2 = sin_phi - sin_alpha * a.dot(b);
        let denominator = (k2 * sin_phi + k1 * cos_phi) * sin_alpha;
        let cos_arc = if denominator == 0.0 {
            1.0
        } else {
            ((k2 + (k2 * cos_phi - k1 * sin_phi) * cos_alpha) / denominator).clamp(-1.0, 1.0)
        };
        let sin_arc = (1.0 - cos_arc * cos_arc).max(0.0).sqrt();
        let c_sub = cos_arc * a + sin_arc * unit(c - c.dot(a) * a);
        let cos_theta = 1.0 - u.y as f64 * (1.0 - c_sub.dot(b));
        let sin_theta = (1.0 - cos_theta * cos_theta).max(0.0).sqrt();
        let w = cos_theta * b + sin_theta * unit(c_sub - c_sub.dot(b) * b);
        // Where w meets the triangle's plane (Möller–Trumbore), clamped
        // into the triangle against rounding.
        let v = self.v.map(Vec3::as_dvec3);
        let (e1, e2) = (v[1] - v[0], v[2] - v[0]);
        let s1 = w.cross(e2);
        let divisor = s1.dot(e1);
        if divisor == 0.0 {
            return [1.0 / 3.0; 3];
        }
        let o = self.p.as_dvec3() - v[0];
        let b1 = (o.dot(s1) / divisor).clamp(0.0, 1.0);
        let b2 = (w.dot(o.cross(e1)) / divisor).clamp(0.0, 1.0);
        let (b1, b2) = if b1 + b2 > 1.0 {
            (b1 / (b1 + b2), b2 / (b1 + b2))
        } else {
            (b1, b2)
        };
        [(1.0 - b1 - b2) as f32, b1 as f32, b2 as f32]
    }
}

/// A point on the unit disc, uniform in area (Shirley–Chiu concentric map).
#[inline]
pub fn sample_uniform_disk_concentric(u: Vec2) -> Vec2 {
    let o = u * 2.0 - Vec2::ONE;
    if o.x == 0.0 && o.y == 0.0 {
        return Vec2::ZERO;
    }
    let (r, theta) = if o.x.abs() > o.y.abs() {
        (o.x, FRAC_PI_4 * (o.y / o.x))
    } else {
        (o.y, FRAC_PI_2 - FRAC_PI_4 * (o.x / o.y))
    };
    Vec2::new(theta.cos(), theta.sin()) * r
}

/// A cosine-distributed direction about local +z (Malley's method).
/// pdf = cosθ/π per steradian.
#[inline]
pub fn sample_cosine_hemisphere(u: Vec2) -> Vec3 {
    let d = sample_uniform_disk_concentric(u);
    let z = (1.0 - d.x * d.x - d.y * d.y).max(0.0).sqrt();
    Vec3::new(d.x, d.y, z)
}

/// The pdf of [`sample_cosine_hemisphere`] per steradian.
#[inline]
pub fn cosine_hemisphere_pdf(cos_theta: f32) -> f32 {
    cos_theta.max(0.0) * FRAC_1_PI
}

/// A uniform direction on the unit sphere; pdf `1/(4π)`.
#[inline]
pub fn sample_uniform_sphere(u: Vec2) -> Vec3 {
    let z = 1.0 - 2.0 * u.x;
    let r = (1.0 - z * z).max(0.0).sqrt();
    let phi = 2.0 * PI * u.y;
    Vec3::new(r * phi.cos(), r * phi.sin(), z)
}

/// The pdf of [`sample_uniform_sphere`].
pub const UNIFORM_SPHERE_PDF: f32 = 1.0 / (4.0 * PI);

/// A uniform direction in the cone about +z with half-angle
/// `acos(cos_max)`; pdf `1/(2π(1 − cos_max))`.
#[inline]
pub fn sample_uniform_cone(u: Vec2, cos_max: f32) -> Vec3 {
    let cos_theta = (1.0 - u.x) + u.x * cos_max;
    let sin_theta = (1.0 - cos_theta * cos_theta).max(0.0).sqrt();
    let phi = u.y * 2.0 * PI;
    Vec3::new(phi.cos() * sin_theta, phi.sin() * sin_theta, cos_theta)
}

/// A discrete distribution over items with non-negative weights, sampled
/// by inverting its CDF. Weights sum in f64 so millions of small items
/// (emissive triangles, photons) keep their share.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Distribution1d {
    cdf: Vec<f64>,
    total: f64,
}

impl Distribution1d {
    /// A distribution from weights; `None` when none is positive or a
    /// weight is negative or not finite.
    pub fn new(weights: impl IntoIterator<Item = f64>) -> Option<Self> {
        let mut cdf = Vec::new();
        let mut total = 0.0f64;
        for w in weights {
            if !(w >= 0.0 && w.is_finite()) {
                return None;
            }
            total += w;
            cdf.push(total);
        }
        (total > 0.0).then_some(Self { cdf, total })
    }

    /// Number of items.
    pub fn len(&self) -> usize {
        self.cdf.len()
    }

    /// True when there are no items.
    pub fn is_empty(&self) -> bool {
        self.cdf.is_empty()
    }

    /// Sum of all weights.
    pub fn total(&self) -> f64 {
        self.total
    }

    /// Probability of item `i`.
    pub fn pmf(&self, i: usize) -> f64 {
        let lo = if i == 0 { 0.0 } else { self.cdf[i - 1] };
        (self.cdf[i] - lo) / self.total
    }

    /// An item for `u ∈ [0,1)`, with its probability. Items of zero weight
    /// are never returned.
    pub fn sample(&self, u: f32) -> (usize, f64) {
        let target = u as f64 * self.total;
        // First index whose cdf exceeds target.
        let i = self.cdf.partition_point(|&c| c <= target).min(self.cdf.len() - 1);
        // Rounding at u→1 may land on a trailing zero-weight item: step back.
        let mut i = i;
        while self.pmf(i) == 0.0 && i > 0 {
            i -= 1;
        }
        (i, self.pmf(i))
    }

    /// [`Distribution1d::sample`], and where `u` fell inside the item's
    /// share of [0, 1), rescaled to [0, 1): a fresh uniform number, so one
    /// number chooses the item and places the sample inside it (pbrt's
    /// `SampleDiscrete` with `uRemapped`) and a stratified `u` stays
    /// stratified within each item.
    pub fn sample_remapped(&self, u: f32) -> (usize, f64, f32) {
        let (i, pmf) = self.sample(u);
        let lo = if i == 0 { 0.0 } else { self.cdf[i - 1] };
        let rest = (u as f64 * self.total - lo) / (self.cdf[i] - lo);
        // Below 1 so the caller's warp never sees its open end.
        (i, pmf, (rest as f32).clamp(0.0, 1.0 - f32::EPSILON / 2.0))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn u2(rng: &mut Pcg32) -> Vec2 {
        let f = |r: &mut Pcg32| (r.next_u32() >> 8) as f32 * (1.0 / (1u32 << 24) as f32);
        Vec2::new(f(rng), f(rng))
    }

    fn chi2_passes(observed: &[f64], expected: &[f64]) -> bool {
        sl_testkit::chi2::chi2_test(observed, expected).is_ok()
    }

    /// Bins directions by (cosθ, φ) over the sphere and compares with the
    /// pdf integrated over each bin (numerically).
    fn check_direction_sampler(sample: impl Fn(Vec2) -> Vec3, pdf: impl Fn(Vec3) -> f32) {
        let bins = sl_testkit::chi2::DirectionBins::new(Vec3::Z, PI, 10, 20);
        let mut rng = Pcg32::new(7, 11);
        let r = sl_testkit::chi2::check_direction_sampler(&bins, |_| Some(sample(u2(&mut rng))), pdf, 400_000);
        assert!(r.is_ok(), "{r:?}");
    }

    #[test]
    fn cosine_hemisphere_matches_its_pdf() {
        check_direction_sampler(sample_cosine_hemisphere, |d| cosine_hemisphere_pdf(d.z));
    }

    #[test]
    fn uniform_sphere_matches_its_pdf() {
        check_direction_sampler(sample_uniform_sphere, |_| UNIFORM_SPHERE_PDF);
    }

    #[test]
    fn uniform_cone_matches_its_pdf() {
        let cos_max = 0.6f32;
        check_direction_sampler(
            |u| sample_uniform_cone(u, cos_max),
            |d| {
                if d.z >= cos_max {
                    1.0 / (2.0 * PI * (1.0 - cos_max))
                } else {
                    0.0
                }
            },
        );
    }

    #[test]
    fn a_wrong_pdf_fails_the_test() {
        // The χ² helper must be able to fail: uniform samples against a cosine pdf.
        let r = std::panic::catch_unwind(|| check_direction_sampler(sample_uniform_sphere, |d| d.z.max(0.0) / PI));
        assert!(r.is_err());
    }

    #[test]
    fn triangle_samples_are_uniform() {
        // Bin the unit right triangle into a grid of squares; expected counts
        // are proportional to each square's area inside the triangle.
        let (g, n) = (10usize, 200_000usize);
        let mut rng = Pcg32::new(3, 5);
        let mut obs = vec![0.0; g * g];
        for _ in 0..n {
            let b = sample_uniform_triangle(u2(&mut rng));
            assert!(b.iter().all(|&x| (0.0..=1.0).contains(&x)));
            let (x, y) = (b[1], b[2]);
            let (i, j) = (
                ((x * g as f32) as usize).min(g - 1),
                ((y * g as f32) as usize).min(g - 1),
            );
            obs[i * g + j] += 1.0;
        }
        let exp: Vec<f64> = (0..g * g)
            .map(|k| {
                let (i, j) = (k / g, k % g);
                let s = i + j;
                let area = if s + 1 < g {
                    1.0
                } else if s + 1 == g {
                    0.5
                } else {
                    0.0
                };
                area / (g * g) as f64 * 2.0 * n as f64
            })
            .collect();
        assert!(chi2_passes(&obs, &exp));
    }

    #[test]
    fn keyed_streams_are_reproducible_and_distinct() {
        let a: Vec<f32> = (0..4)
            .map({
                let mut r = RandomStream::keyed(1, 2, 3);
                move |_| r.uniform()
            })
            .collect();
        let b: Vec<f32> = (0..4)
            .map({
                let mut r = RandomStream::keyed(1, 2, 3);
                move |_| r.uniform()
            })
            .collect();
        let c: Vec<f32> = (0..4)
            .map({
                let mut r = RandomStream::keyed(1, 2, 4);
                move |_| r.uniform()
            })
            .collect();
        let d: Vec<f32> = (0..4)
            .map({
                let mut r = RandomStream::keyed(1, 3, 3);
                move |_| r.uniform()
            })
            .collect();
        assert_eq!(a, b);
        assert_ne!(a, c);
        assert_ne!(a, d);
        let mut r = RandomStream::keyed(0, 0, 0);
        let mean: f64 = (0..100_000).map(|_| r.uniform() as f64).sum::<f64>() / 1e5;
        assert!((mean - 0.5).abs() < 0.005);
        assert!((0..1000).all(|_| r.below(7) < 7));
    }

    /// The 2-D draws of one use over the 2^m samples of pixel `pixel`.
    fn pixel_points(pixel: u64, dims: Dimensions, m: u32) -> Vec<Vec2> {
        let mut r = RandomStream::sobol(5, 1, pixel, (0, 1 << m));
        (0..1u32 << m)
            .map(|s| {
                r.start_pixel_sample(s);
                r.use_dimensions(dims);
                r.uniform2()
            })
            .collect()
    }

    #[test]
    fn a_pixels_sobol_samples_fill_every_elementary_interval_once() {
        // (0,2)-sequence: for 2^m samples and each split of m into a + b,
        // each of the 2^a × 2^b cells holds exactly one point.
        for (pixel, dims) in [
            (0, FILM_DIMENSIONS),
            (77, Dimensions { start: 9, len: 2 }),
            (1 << 40, Dimensions { start: 31, len: 4 }),
        ] {
            for m in 0..=8u32 {
                let pts = pixel_points(pixel, dims, m);
                for a in 0..=m {
                    let (nx, ny) = ((1u32 << a) as f32, (1u32 << (m - a)) as f32);
                    let mut cells: Vec<u32> = pts
                        .iter()
                        .map(|p| (p.x * nx) as u32 * (1 << (m - a)) + (p.y * ny) as u32)
                        .collect();
                    cells.sort_unstable();
                    assert!(
                        cells.iter().enumerate().all(|(i, &c)| c == i as u32),
                        "pixel {pixel} m {m} a {a}"
                    );
                }
            }
        }
        // Scrambled: another pixel's points are not the same.
        assert_ne!(pixel_points(0, FILM_DIMENSIONS, 4), pixel_points(1, FILM_DIMENSIONS, 4));
    }

    /// χ² of the joint distribution of every pair of 1-D draws (the film's
    /// two, then `uses` of `len` dimensions each, drawn one at a time) over
    /// `pixels` × `spp` samples in 8 × 8 bins: pairs that alias or
    /// correlate fail. z = 5 keeps thousands of pairs from failing by chance.
    fn pairwise_uniform(uses: &[(Dimensions, u32)], pixels: u64, spp: u32) -> Result<(), String> {
        let mut draws: Vec<Vec<f32>> = Vec::new();
        for p in 0..pixels {
            let mut r = RandomStream::sobol(3, 1, p, (0, spp));
            for s in 0..spp {
                r.start_pixel_sample(s);
                let mut row = vec![r.uniform(), r.uniform()];
                for &(d, n) in uses {
                    r.use_dimensions(d);
                    row.extend((0..n).map(|_| r.uniform()));
                }
                draws.push(row);
            }
        }
        let k = draws[0].len();
        let expected = vec![draws.len() as f64 / 64.0; 64];
        for a in 0..k {
            for b in a + 1..k {
                let mut obs = vec![0.0; 64];
                for row in &draws {
                    obs[(row[a] * 8.0) as usize * 8 + (row[b] * 8.0) as usize] += 1.0;
                }
                sl_testkit::chi2::chi2_test_at(&obs, &expected, 5.0)
                    .map_err(|e| format!("dimensions {a} and {b}: {e}"))?;
            }
        }
        Ok(())
    }

    #[test]
    fn sobol_dimensions_are_pairwise_uniform() {
        // Ten uses of 7 dimensions, as a path's vertices take them, one
        // drawing past its end, then three vertices past the layout.
        let mut uses: Vec<(Dimensions, u32)> = (0..10)
            .map(|v| {
                (
                    Dimensions {
                        start: 2 + 7 * v,
                        len: 7,
                    },
                    7,
                )
            })
            .collect();
        uses[3].1 = 9;
        uses.extend([(Dimensions::NONE, 3); 3]);
        pairwise_uniform(&uses, 64, 16).unwrap();
        // Two uses that overlap (a broken allocation) read one number twice.
        let d = |start| (Dimensions { start, len: 3 }, 3);
        assert!(pairwise_uniform(&[d(2), d(4)], 64, 16).is_err());
    }

    #[test]
    fn a_pixels_draws_of_two_uses_are_paired_at_random() {
        // Per pixel, not pooled over pixels: a structured pairing (as an
        // Owen-scrambled index gives) correlates two uses in some pixels.
        let dims = |start| Dimensions { start, len: 2 };
        let expected = vec![16.0; 16];
        for pixel in 0..64 {
            let mut r = RandomStream::sobol(8, 1, pixel, (0, 256));
            let draws: Vec<[Vec2; 4]> = (0..256)
                .map(|s| {
                    r.start_pixel_sample(s);
                    [2, 9, 12, 40].map(|d| {
                        r.use_dimensions(dims(d));
                        r.uniform2()
                    })
                })
                .collect();
            for (a, b) in [(0, 1), (0, 2), (1, 2), (2, 3), (0, 3), (1, 3)] {
                for (ca, cb) in [(0, 0), (1, 1), (0, 1)] {
                    let mut obs = vec![0.0; 16];
                    for d in &draws {
                        obs[(d[a][ca] * 4.0) as usize * 4 + (d[b][cb] * 4.0) as usize] += 1.0;
                    }
                    sl_testkit::chi2::chi2_test_at(&obs, &expected, 5.0)
                        .unwrap_or_else(|e| panic!("pixel {pixel}, uses {a} and {b}: {e}"));
                }
            }
        }
    }

    #[test]
    fn sobol_draws_past_a_use_and_sub_samples_are_their_own() {
        let mut r = RandomStream::sobol(1, 1, 2, (0, 4));
        r.start_pixel_sample(3);
        let d = Dimensions { start: 10, len: 1 };
        r.use_dimensions(d);
        let (a, past) = (r.uniform(), r.uniform());
        r.use_dimensions(d);
        assert_eq!(
            (r.uniform(), r.uniform()),
            (a, past),
            "a use draws the same numbers again"
        );
        r.use_dimensions(Dimensions { start: 11, len: 1 });
        assert_ne!(
            r.uniform(),
            past,
            "past its end a use draws hashed PCG, not the next dimension"
        );
        r.use_sub_sample(1, 4);
        r.use_dimensions(d);
        let sub = r.uniform();
        r.end_sub_samples();
        r.use_dimensions(d);
        assert_eq!(r.uniform(), a);
        assert_ne!(sub, a);
        // Progressive passes go on from their first sample.
        let mut q = RandomStream::sobol(1, 1, 2, (4, 4));
        q.start_pixel_sample(3);
        q.use_dimensions(d);
        assert_ne!(q.uniform(), a, "the next pass draws other points");
        // The sampler's calls leave an independent stream as it was.
        let mut i = RandomStream::keyed(1, 1, 2);
        let mut j = i.clone();
        j.start_pixel_sample(3);
        j.use_dimensions(d);
        j.use_sub_sample(1, 4);
        assert_eq!(
            (i.uniform(), i.uniform2(), i.below(9)),
            (j.uniform(), j.uniform2(), j.below(9))
        );
        assert!(!i.is_low_discrepancy() && r.is_low_discrepancy());
    }

    #[test]
    fn distribution_samples_in_proportion() {
        let w = [1.0, 0.0, 3.0, 6.0, 0.0];
        let d = Distribution1d::new(w).unwrap();
        let mut rng = Pcg32::new(1, 2);
        let mut obs = [0.0; 5];
        let n = 100_000;
        for _ in 0..n {
            let (i, p) = d.sample(u2(&mut rng).x);
            assert!((p - w[i] / 10.0).abs() < 1e-12);
            obs[i] += 1.0;
        }
        assert_eq!(obs[1], 0.0);
        assert_eq!(obs[4], 0.0);
        let exp: Vec<f64> = w.iter().map(|x| x / 10.0 * n as f64).collect();
        assert!(chi2_passes(&obs, &exp));
        assert_eq!(d.sample(0.999_999_9).0, 3);
        assert!(Distribution1d::new([0.0, 0.0]).is_none());
        assert!(Distribution1d::new([1.0, f64::NAN]).is_none());
    }

    /// The remapped number is where `u` fell inside the chosen item's
    /// share, rescaled: known values at the shares' ends and middle, and
    /// uniform within each item (its histogram over 10 bins per item
    /// passes χ²); it never reaches 1.
    #[test]
    fn remapped_number_is_uniform_inside_each_item() {
        let d = Distribution1d::new([1.0, 0.0, 3.0]).unwrap();
        let check = |u: f32, item: usize, rest: f32| {
            let (i, _, r) = d.sample_remapped(u);
            assert!(
                i == item && (r - rest).abs() < 1e-6,
                "u = {u}: ({i}, {r}), expected ({item}, {rest})"
            );
        };
        check(0.0, 0, 0.0);
        check(0.125, 0, 0.5);
        check(0.25, 2, 0.0);
        check(0.625, 2, 0.5);
        assert!(d.sample_remapped(1.0 - f32::EPSILON / 2.0).2 < 1.0);
        let mut rng = Pcg32::new(3, 4);
        let mut obs = [[0.0f64; 10]; 3];
        let n = 60_000;
        for _ in 0..n {
            let (i, _, r) = d.sample_remapped(u2(&mut rng).x);
            obs[i][(r * 10.0) as usize] += 1.0;
        }
        for (i, w) in [(0, 0.25), (2, 0.75)] {
            assert!(
                chi2_passes(&obs[i], &[w * n as f64 / 10.0; 10]),
                "item {i}: {:?}",
                obs[i]
            );
        }
    }
}
