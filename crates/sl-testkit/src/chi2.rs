//! χ² tests of direction samplers against their pdf, as pbrt-v4's
//! `chi2` tests do: sampled directions are binned in (cosθ, φ) around an
//! axis — equal solid angle per bin, inside a cone of half-angle
//! `theta_max` so that a narrow lobe spreads over many bins — and the
//! counts are compared with the pdf integrated numerically over each bin.
//! Directions outside the cone (and samples that fail) fall in no bin.
//! Also a quadrature over the sphere refined towards an axis
//! ([`sphere_integral`]), for integrating narrow lobes.

use glam::Vec3;
use std::f32::consts::PI;

/// The bins: `nt` rings of equal solid angle within `theta_max` of `axis`,
/// each cut into `np` sectors.
#[derive(Clone, Copy, Debug)]
pub struct DirectionBins {
    /// Tangent, bitangent and axis of the binning frame.
    frame: [Vec3; 3],
    cos_max: f32,
    nt: usize,
    np: usize,
}

impl DirectionBins {
    /// Bins around unit `axis` within `theta_max` (≤ π) radians.
    pub fn new(axis: Vec3, theta_max: f32, nt: usize, np: usize) -> Self {
        let z = axis.normalize();
        let helper = if z.x.abs() < 0.9 { Vec3::X } else { Vec3::Y };
        let x = helper.cross(z).normalize();
        let y = z.cross(x);
        Self {
            frame: [x, y, z],
            cos_max: theta_max.min(PI).cos(),
            nt,
            np,
        }
    }

    /// Number of bins.
    pub fn len(&self) -> usize {
        self.nt * self.np
    }

    /// Always false: there is at least one bin.
    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }

    /// The bin of unit direction `d`, `None` outside the cone.
    pub fn index(&self, d: Vec3) -> Option<usize> {
        let [x, y, z] = self.frame;
        let cos = d.dot(z);
        if cos < self.cos_max {
            return None;
        }
        let t = ((1.0 - cos) / (1.0 - self.cos_max) * self.nt as f32) as usize;
        let phi = d.dot(y).atan2(d.dot(x)).rem_euclid(2.0 * PI);
        let p = (phi / (2.0 * PI) * self.np as f32) as usize;
        Some(t.min(self.nt - 1) * self.np + p.min(self.np - 1))
    }

    /// Expected counts of `n` samples: `n ∫_bin pdf dω`, by the midpoint
    /// rule on `sub × sub` points per bin.
    pub fn expected(&self, pdf: impl Fn(Vec3) -> f32, n: usize, sub: usize) -> Vec<f64> {
        let [x, y, z] = self.frame;
        let dcos = (1.0 - self.cos_max) as f64 / self.nt as f64;
        let dphi = 2.0 * std::f64::consts::PI / self.np as f64;
        (0..self.len())
            .map(|b| {
                let (t, p) = (b / self.np, b % self.np);
                let mut acc = 0.0f64;
                for i in 0..sub {
                    for j in 0..sub {
                        let cos = 1.0 - (t as f64 + (i as f64 + 0.5) / sub as f64) * dcos;
                        let phi = (p as f64 + (j as f64 + 0.5) / sub as f64) * dphi;
                        let sin = (1.0 - cos * cos).max(0.0).sqrt();
                        let d = x * (sin * phi.cos()) as f32 + y * (sin * phi.sin()) as f32 + z * cos as f32;
                        acc += pdf(d.normalize()) as f64;
                    }
                }
                acc / (sub * sub) as f64 * dcos * dphi * n as f64
            })
            .collect()
    }
}

/// `∫ f(ω) dω` over the whole sphere by the midpoint rule in
/// (`s`, φ) with `cosθ = 1 − 2s²` around unit `axis`: rings crowd near the
/// axis, so a lobe there as narrow as `1/rings` radians is resolved.
pub fn sphere_integral(axis: Vec3, f: impl Fn(Vec3) -> f64, rings: usize, sectors: usize) -> f64 {
    let bins = DirectionBins::new(axis, PI, 1, 1);
    let [x, y, z] = bins.frame;
    let tau = 2.0 * std::f64::consts::PI;
    let mut sum = 0.0;
    for i in 0..rings {
        let (s0, s1) = (i as f64 / rings as f64, (i + 1) as f64 / rings as f64);
        let s = 0.5 * (s0 + s1);
        let cos = 1.0 - 2.0 * s * s;
        let dcos = 4.0 * s * (s1 - s0);
        let sin = (1.0 - cos * cos).max(0.0).sqrt();
        for j in 0..sectors {
            let phi = tau * (j as f64 + 0.5) / sectors as f64;
            let d = x * (sin * phi.cos()) as f32 + y * (sin * phi.sin()) as f32 + z * cos as f32;
            sum += f(d.normalize()) * dcos * tau / sectors as f64;
        }
    }
    sum
}

/// Why samples failed a χ² test.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Chi2Failure {
    /// Too few bins expect more than 5 samples for a test: the bins are
    /// too narrow for the sample count.
    TooFewBins {
        /// Bins that do.
        bins: i32,
    },
    /// The statistic reaches the bound: the samples do not follow the pdf.
    Rejected {
        /// Pearson's χ².
        chi2: f64,
        /// Bins tested.
        bins: i32,
        /// The quantile it had to stay below.
        bound: f64,
    },
    /// A sampler returned a direction that is not of unit length.
    NotUnit {
        /// Which sample.
        sample: usize,
        /// What it returned.
        direction: Vec3,
    },
}

impl std::fmt::Display for Chi2Failure {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match *self {
            Chi2Failure::TooFewBins { bins } => {
                write!(f, "only {bins} bins expect more than 5 samples: widen the bins")
            }
            Chi2Failure::Rejected { chi2, bins, bound } => {
                write!(f, "χ² = {chi2:.1} over {bins} bins, bound {bound:.1}")
            }
            Chi2Failure::NotUnit { sample, direction } => {
                write!(f, "sample {sample} is not a unit vector: {direction}")
            }
        }
    }
}

impl std::error::Error for Chi2Failure {}

/// Pearson's χ² of `observed` against `expected` over the bins expecting
/// more than 5 samples, below the 0.999 quantile for that many degrees of
/// freedom less one (Wilson–Hilferty); `Err` names the statistic and bound.
pub fn chi2_test(observed: &[f64], expected: &[f64]) -> Result<(), Chi2Failure> {
    chi2_test_at(observed, expected, 3.09) // 0.999 one-sided
}

/// [`chi2_test`] below the quantile of the standard normal's `z` instead
/// of 0.999's (3.09): one of many tests run together takes a larger `z`
/// so that the family's false-failure rate stays small (z = 5: 3·10⁻⁷
/// each).
pub fn chi2_test_at(observed: &[f64], expected: &[f64], z: f64) -> Result<(), Chi2Failure> {
    let mut chi2 = 0.0;
    let mut dof = 0i32;
    for (o, e) in observed.iter().zip(expected) {
        if *e > 5.0 {
            chi2 += (o - e) * (o - e) / e;
            dof += 1;
        }
    }
    if dof < 2 {
        return Err(Chi2Failure::TooFewBins { bins: dof });
    }
    let k = (dof - 1) as f64;
    let bound = k * (1.0 - 2.0 / (9.0 * k) + z * (2.0 / (9.0 * k)).sqrt()).powi(3);
    if chi2 < bound {
        Ok(())
    } else {
        Err(Chi2Failure::Rejected { chi2, bins: dof, bound })
    }
}

/// Draws `n` directions with `sample(i)` (`None`: a failed sample), bins
/// them, and runs [`chi2_test`] against `pdf` integrated over the bins
/// (64 × 64 points per bin: a bin that a lobe's horizon cuts needs them).
pub fn check_direction_sampler(
    bins: &DirectionBins,
    mut sample: impl FnMut(usize) -> Option<Vec3>,
    pdf: impl Fn(Vec3) -> f32,
    n: usize,
) -> Result<(), Chi2Failure> {
    let mut observed = vec![0.0; bins.len()];
    for i in 0..n {
        if let Some(d) = sample(i) {
            if (d.length() - 1.0).abs() > 1e-4 {
                return Err(Chi2Failure::NotUnit {
                    sample: i,
                    direction: d,
                });
            }
            if let Some(b) = bins.index(d) {
                observed[b] += 1.0;
            }
        }
    }
    chi2_test(&observed, &bins.expected(pdf, n, 64))
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A deterministic uniform sequence (an LCG), enough for these checks.
    fn uniforms(seed: u64) -> impl FnMut() -> f32 {
        let mut s = seed;
        move || {
            s = s.wrapping_mul(6364136223846793005).wrapping_add(1442695040888963407);
            (s >> 40) as f32 / (1u64 << 24) as f32
        }
    }

    fn uniform_sphere(u: &mut impl FnMut() -> f32) -> Vec3 {
        let z = 1.0 - 2.0 * u();
        let r = (1.0 - z * z).max(0.0).sqrt();
        let phi = 2.0 * PI * u();
        Vec3::new(r * phi.cos(), r * phi.sin(), z)
    }

    #[test]
    fn accepts_a_right_pdf_and_rejects_a_wrong_one() {
        let bins = DirectionBins::new(Vec3::new(0.3, -0.2, 0.9), PI, 10, 20);
        let mut u = uniforms(3);
        let right = |_: Vec3| 0.25 / PI;
        assert!(check_direction_sampler(&bins, |_| Some(uniform_sphere(&mut u)), right, 200_000).is_ok());
        // 10 % more density towards +z than the sampler produces.
        let mut u = uniforms(4);
        let wrong = |d: Vec3| 0.25 / PI * (1.0 + 0.1 * d.z);
        let r = check_direction_sampler(&bins, |_| Some(uniform_sphere(&mut u)), wrong, 200_000);
        assert!(matches!(r, Err(Chi2Failure::Rejected { .. })), "{r:?}");
    }

    #[test]
    fn a_narrow_cone_bins_only_what_falls_inside() {
        let bins = DirectionBins::new(Vec3::Z, 0.1, 4, 8);
        assert_eq!(bins.index(Vec3::X), None);
        assert_eq!(bins.index(Vec3::Z), Some(0));
        let e: f64 = bins.expected(|_| 1.0, 1, 4).iter().sum();
        let cap = 2.0 * std::f64::consts::PI * (1.0 - 0.1f64.cos());
        assert!((e - cap).abs() < 1e-4 * cap, "{e} vs {cap}");
    }

    #[test]
    fn sphere_integral_of_a_narrow_cone_and_of_the_cosine() {
        let axis = Vec3::new(0.0, 0.6, 0.8);
        let cap = 2.0 * std::f64::consts::PI * (1.0 - 0.01f64.cos());
        let inside = |d: Vec3| if d.dot(axis) as f64 >= 0.01f64.cos() { 1.0 } else { 0.0 };
        let got = sphere_integral(axis, inside, 4000, 16);
        assert!((got - cap).abs() < 1e-2 * cap, "{got} vs {cap}");
        let cosine = sphere_integral(Vec3::X, |d| d.z.max(0.0) as f64, 1000, 256);
        assert!((cosine - std::f64::consts::PI).abs() < 1e-3, "{cosine}");
    }
}
