//! Sampling warps from the unit square to shapes and directions (pbrt-v4
//! §A.5), and a discrete distribution for choosing among weighted items.
//! Every warp states its pdf; the tests check each by a χ² test.

use glam::{Vec2, Vec3};
use rand_pcg::Pcg32;
use rand_pcg::rand_core::Rng;
use std::f32::consts::{FRAC_1_PI, FRAC_PI_2, FRAC_PI_4, PI};

/// A random stream keyed by `(seed, purpose, index)`: the same key gives
/// the same numbers whatever thread draws them, which is what makes renders
/// bit-identical at any thread count. `purpose` separates uses (camera
/// samples, photons, …) so their streams never overlap.
#[derive(Clone, Debug)]
pub struct RandomStream(Pcg32);

/// SplitMix64 finaliser: a bijective 64-bit mix.
#[inline]
fn splitmix64(mut z: u64) -> u64 {
    z = z.wrapping_add(0x9E37_79B9_7F4A_7C15);
    z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
    z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
    z ^ (z >> 31)
}

impl RandomStream {
    /// The stream for one `(seed, purpose, index)`.
    #[inline]
    pub fn keyed(seed: u64, purpose: u64, index: u64) -> Self {
        let state = splitmix64(splitmix64(splitmix64(seed) ^ purpose) ^ index);
        Self(Pcg32::new(state, splitmix64(purpose ^ 0x5EC0_DA11)))
    }

    /// A uniform float in [0, 1) with 24 random bits (never 1.0).
    #[inline]
    pub fn uniform(&mut self) -> f32 {
        (self.0.next_u32() >> 8) as f32 * (1.0 / (1u32 << 24) as f32)
    }

    /// Two uniform floats in [0, 1).
    #[inline]
    pub fn uniform2(&mut self) -> Vec2 {
        let x = self.uniform();
        Vec2::new(x, self.uniform())
    }

    /// A uniform integer in `0..n` (n > 0), by Lemire's multiply-shift.
    #[inline]
    pub fn below(&mut self, n: u32) -> u32 {
        ((self.0.next_u32() as u64 * n as u64) >> 32) as u32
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
#[derive(Clone, Debug, Default)]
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
}
