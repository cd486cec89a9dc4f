//! An HDR environment map: equirectangular radiance around the scene,
//! importance-sampled by a 2D piecewise-constant distribution (pbrt-v4's
//! `ImageInfiniteLight`: a marginal distribution over rows and one
//! conditional per row, each texel weighted by its luminance × sin θ).
//!
//! Texels are piecewise constant over their cell, and a sample is uniform
//! in solid angle inside its cell (uniform in φ and in cos θ: the sin θ
//! Jacobian integrated exactly), so the density is `pmf / ΔΩ` per cell —
//! exactly proportional to luminance, a constant map is sampled uniformly,
//! and a small bright sun gets nearly all samples.

use crate::spectrum::luminance;
use glam::{Vec2, Vec3};
use sl_geometry::sampling::{Distribution1d, UNIFORM_SPHERE_PDF, sample_uniform_sphere};
use std::f32::consts::PI;

/// Equirectangular radiance: texel row 0 looks up (+Y), the last row down;
/// column `u` looks along the direction of azimuth `φ = 2π u` measured
/// from −Z towards +X (so the image centre looks along +Z), all turned by
/// `rotation` about +Y.
#[derive(Clone, Debug)]
pub struct EnvironmentMap {
    width: usize,
    height: usize,
    /// Radiance (W/sr/m²) per texel, intensity applied, row-major from the top.
    texels: Vec<Vec3>,
    /// Rotation about +Y (radians).
    rotation: f32,
    /// Rows by their summed weight.
    marginal: Distribution1d,
    /// Per row, its texels by weight (`None`: the row is black).
    conditional: Vec<Option<Distribution1d>>,
    /// `∫ L dω` over the sphere, per channel.
    integral: Vec3,
    /// False: directions are sampled uniformly on the sphere instead (the
    /// baseline importance sampling is measured against).
    importance: bool,
}

impl PartialEq for EnvironmentMap {
    fn eq(&self, other: &Self) -> bool {
        // The distributions are derived from these.
        (self.width, self.height, self.rotation) == (other.width, other.height, other.rotation)
            && self.texels == other.texels
    }
}

/// The solid angle of a texel of row `i` of `h` rows and `w` columns.
fn texel_solid_angle(i: usize, w: usize, h: usize) -> f64 {
    let t0 = std::f64::consts::PI * i as f64 / h as f64;
    let t1 = std::f64::consts::PI * (i + 1) as f64 / h as f64;
    2.0 * std::f64::consts::PI / w as f64 * (t0.cos() - t1.cos())
}

impl EnvironmentMap {
    /// A map of `width × height` texels of radiance (row-major from the
    /// top), scaled by `intensity` and turned by `rotation_degrees` about
    /// +Y. `None` when the sizes disagree or a texel is negative or not
    /// finite. An all-black map is allowed (it emits nothing).
    pub fn new(width: usize, height: usize, texels: Vec<Vec3>, intensity: f32, rotation_degrees: f32) -> Option<Self> {
        if width == 0 || height == 0 || texels.len() != width * height {
            return None;
        }
        if texels.iter().any(|t| !(t.is_finite() && t.min_element() >= 0.0)) || intensity.is_nan() || intensity < 0.0 {
            return None;
        }
        let texels: Vec<Vec3> = texels.into_iter().map(|t| t * intensity).collect();
        let mut integral = glam::DVec3::ZERO;
        let mut row_weights = Vec::with_capacity(height);
        let mut conditional = Vec::with_capacity(height);
        for i in 0..height {
            let row = &texels[i * width..(i + 1) * width];
            let d_omega = texel_solid_angle(i, width, height);
            integral += row.iter().map(|t| t.as_dvec3()).sum::<glam::DVec3>() * d_omega;
            // Weight ∝ luminance × solid angle (sin θ per row) of the cell.
            let c = Distribution1d::new(row.iter().map(|t| luminance(*t) as f64 * d_omega));
            row_weights.push(c.as_ref().map_or(0.0, |c| c.total()));
            conditional.push(c);
        }
        let marginal = Distribution1d::new(row_weights).unwrap_or_default();
        Some(Self {
            width,
            height,
            texels,
            rotation: rotation_degrees.to_radians(),
            marginal,
            conditional,
            integral: integral.as_vec3(),
            importance: true,
        })
    }

    /// This map sampled uniformly over the sphere rather than by its
    /// radiance: the baseline that shows what importance sampling gains.
    pub fn with_uniform_sampling(mut self) -> Self {
        self.importance = false;
        self
    }

    /// `∫ L(ω) dω` over the sphere, per channel.
    pub fn integral(&self) -> Vec3 {
        self.integral
    }

    /// The (u, v) ∈ [0,1)² of world direction `dir` (unit).
    fn uv(&self, dir: Vec3) -> Vec2 {
        // Undo the rotation about +Y, then azimuth from −Z towards +X.
        let (s, c) = (-self.rotation).sin_cos();
        let x = c * dir.x + s * dir.z;
        let z = -s * dir.x + c * dir.z;
        let phi = x.atan2(-z); // ∈ (−π, π]
        let u = (phi / (2.0 * PI)).rem_euclid(1.0);
        let v = dir.y.clamp(-1.0, 1.0).acos() / PI;
        Vec2::new(u, v)
    }

    /// The world direction of azimuth `2π u` and polar cosine `cos_t`.
    fn direction(&self, u: f32, cos_t: f32) -> Vec3 {
        let sin_t = (1.0 - cos_t * cos_t).max(0.0).sqrt();
        let (sin_p, cos_p) = (u * 2.0 * PI).sin_cos();
        let (x, z) = (sin_t * sin_p, -sin_t * cos_p);
        let (s, c) = self.rotation.sin_cos();
        Vec3::new(c * x + s * z, cos_t, -s * x + c * z)
    }

    fn texel(&self, uv: Vec2) -> (usize, usize) {
        let j = ((uv.x * self.width as f32) as usize).min(self.width - 1);
        let i = ((uv.y * self.height as f32) as usize).min(self.height - 1);
        (i, j)
    }

    /// Radiance arriving from direction `dir` (unit, pointing away from the scene).
    pub fn eval(&self, dir: Vec3) -> Vec3 {
        let (i, j) = self.texel(self.uv(dir));
        self.texels[i * self.width + j]
    }

    /// Solid-angle density with which [`EnvironmentMap::sample`] gives `dir`.
    pub fn pdf(&self, dir: Vec3) -> f32 {
        if !self.importance {
            return UNIFORM_SPHERE_PDF;
        }
        let (i, j) = self.texel(self.uv(dir));
        match &self.conditional[i] {
            Some(c) => (self.marginal.pmf(i) * c.pmf(j) / texel_solid_angle(i, self.width, self.height)) as f32,
            None => 0.0,
        }
    }

    /// A direction from `u ∈ [0,1)²` with its radiance and solid-angle
    /// pdf; `None` for a black map.
    pub fn sample(&self, u: Vec2) -> Option<(Vec3, Vec3, f32)> {
        if self.marginal.is_empty() {
            return None;
        }
        if !self.importance {
            let dir = sample_uniform_sphere(u);
            return Some((dir, self.eval(dir), UNIFORM_SPHERE_PDF));
        }
        let (i, pi) = self.marginal.sample(u.y);
        let c = self.conditional[i].as_ref()?;
        let (j, pj) = c.sample(u.x);
        // Reuse the uniforms inside the chosen cell: a uniform point of it.
        let lo_v = self.row_cdf(i);
        let fv = (((u.y as f64 - lo_v) / pi) as f32).clamp(0.0, 1.0 - f32::EPSILON);
        let fu = (((u.x as f64 - cdf_before(c, j)) / pj) as f32).clamp(0.0, 1.0 - f32::EPSILON);
        // Uniform in cos θ across the row: uniform in solid angle.
        let h = self.height as f64;
        let (c0, c1) = (
            (std::f64::consts::PI * i as f64 / h).cos(),
            (std::f64::consts::PI * (i + 1) as f64 / h).cos(),
        );
        let cos_t = (c0 + (c1 - c0) * fv as f64) as f32;
        let dir = self.direction((j as f32 + fu) / self.width as f32, cos_t);
        // The cell's radiance and density (a direction rounding onto a
        // neighbouring cell is looked up there, consistently with `pdf`).
        let pdf = self.pdf(dir);
        (pdf > 0.0).then(|| (dir, self.eval(dir), pdf))
    }

    fn row_cdf(&self, i: usize) -> f64 {
        cdf_before(&self.marginal, i)
    }
}

/// The probability of items before `i`.
fn cdf_before(d: &Distribution1d, i: usize) -> f64 {
    (0..i).map(|k| d.pmf(k)).sum()
}

#[cfg(test)]
mod tests {
    use super::*;
    use sl_geometry::sampling::RandomStream;

    /// A 16×8 map, dark but for one bright texel, turned by 30°.
    fn sun_map() -> EnvironmentMap {
        let mut t = vec![Vec3::splat(0.1); 16 * 8];
        t[2 * 16 + 5] = Vec3::new(400.0, 300.0, 200.0);
        EnvironmentMap::new(16, 8, t, 2.0, 30.0).unwrap()
    }

    #[test]
    fn directions_and_texels_round_trip() {
        let m = sun_map();
        let mut rng = RandomStream::keyed(3, 1, 0);
        for _ in 0..1000 {
            let uv = Vec2::new(rng.uniform(), rng.uniform() * 0.98 + 0.01);
            let back = m.uv(m.direction(uv.x, (uv.y * PI).cos()));
            assert!((back - uv).abs().max_element() < 1e-4, "{uv} → {back}");
        }
        // Row 0 looks up, the centre of an unrotated map along +Z.
        let flat = EnvironmentMap::new(4, 2, vec![Vec3::ONE; 8], 1.0, 0.0).unwrap();
        assert!(flat.direction(0.5, 1.0).y > 0.999);
        assert!((flat.direction(0.5, 0.0) - Vec3::Z).length() < 1e-5);
    }

    /// The estimator `L/pdf` of sampled directions integrates the map
    /// (`∫ L dω`, known exactly), and the pdf integrates to 1.
    #[test]
    fn sampling_integrates_the_map_and_pdf_is_normalised() {
        let m = sun_map();
        let mut rng = RandomStream::keyed(7, 2, 0);
        let n = 200_000;
        let mut sum = glam::DVec3::ZERO;
        for _ in 0..n {
            let (dir, l, pdf) = m.sample(rng.uniform2()).unwrap();
            assert!((m.pdf(dir) - pdf).abs() <= 1e-4 * pdf);
            assert_eq!(m.eval(dir), l);
            sum += (l / pdf).as_dvec3();
        }
        let est = sum / n as f64;
        let exact = m.integral().as_dvec3();
        assert!(((est - exact) / exact).abs().max_element() < 0.01, "{est} vs {exact}");
        // ∫ pdf dω by uniform sphere sampling: 4π · E[pdf].
        let mut s = 0.0f64;
        for _ in 0..n {
            let d = sl_geometry::sampling::sample_uniform_sphere(rng.uniform2());
            s += m.pdf(d) as f64;
        }
        let total = s / n as f64 * 4.0 * std::f64::consts::PI;
        // The bright texel holds most of the mass in ~1 % of the sphere:
        // uniform probing has σ ≈ 2 % here.
        assert!((total - 1.0).abs() < 0.08, "∫ pdf = {total}");
    }

    #[test]
    fn constant_map_integral_is_four_pi_radiance() {
        let m = EnvironmentMap::new(8, 4, vec![Vec3::splat(0.5); 32], 2.0, 0.0).unwrap();
        assert!((m.integral() - Vec3::splat(4.0 * PI)).abs().max_element() < 1e-4);
        // Constant radiance: the pdf is uniform over the sphere.
        for d in [Vec3::X, Vec3::new(0.3, 0.8, -0.2).normalize(), -Vec3::Z] {
            assert!((m.pdf(d) * 4.0 * PI - 1.0).abs() < 1e-5, "{}", m.pdf(d));
        }
        assert!(EnvironmentMap::new(2, 2, vec![Vec3::ONE; 3], 1.0, 0.0).is_none());
        assert!(EnvironmentMap::new(1, 1, vec![Vec3::splat(f32::NAN)], 1.0, 0.0).is_none());
    }
}
