//! Error metrics of an image against a reference (DESIGN.md: relMSE =
//! mean over pixels and channels of (x − ref)² / (ref² + 0.01)), plus RMSE
//! and SSIM (Wang et al. 2004) as the perceptual metric.
//!
//! SSIM needs display values, so both images are tone-mapped the same way
//! first: luminance, scaled so that the reference's mean luminance is 0.18,
//! Reinhard `y / (1 + y)`, then sRGB-encoded. The window is Wang's 11-tap
//! Gaussian (σ = 1.5, clamped at the image border), with `K1 = 0.01`,
//! `K2 = 0.03`, `L = 1`; the result is the mean over all pixels.

use crate::film::Film;
use glam::Vec3;
use sl_scene::linear_to_srgb;

/// Error of an image against a reference of the same size.
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize)]
pub struct ImageError {
    /// Relative mean squared error.
    pub relmse: f64,
    /// Root mean squared error.
    pub rmse: f64,
    /// Structural similarity of the tone-mapped luminance (1 = identical).
    pub ssim: f64,
}

/// relMSE, RMSE and SSIM of `image` against `reference` (same size;
/// checked by the caller).
pub fn image_error(image: &Film, reference: &Film) -> ImageError {
    assert_eq!((image.width, image.height), (reference.width, reference.height));
    let (mut rel, mut sq) = (0.0f64, 0.0f64);
    for (x, r) in image.pixels.iter().zip(&reference.pixels) {
        for c in 0..3 {
            let (x, r) = (x[c] as f64, r[c] as f64);
            let d2 = (x - r) * (x - r);
            rel += d2 / (r * r + 0.01);
            sq += d2;
        }
    }
    let n = (image.pixels.len() * 3).max(1) as f64;
    let (a, b) = tone_map_pair(image, reference);
    ImageError {
        relmse: rel / n,
        rmse: (sq / n).sqrt(),
        ssim: ssim_planes(&a, &b, image.width as usize, image.height as usize),
    }
}

fn luminance(p: Vec3) -> f64 {
    0.2126 * p.x as f64 + 0.7152 * p.y as f64 + 0.0722 * p.z as f64
}

/// Both images tone-mapped to display values in [0, 1] with the
/// reference's exposure (see the module doc).
fn tone_map_pair(image: &Film, reference: &Film) -> (Vec<f64>, Vec<f64>) {
    let mean = reference.pixels.iter().map(|&p| luminance(p)).sum::<f64>() / reference.pixels.len().max(1) as f64;
    let key = if mean > 0.0 && mean.is_finite() {
        0.18 / mean
    } else {
        1.0
    };
    let map = |f: &Film| -> Vec<f64> {
        f.pixels
            .iter()
            .map(|&p| {
                let y = (luminance(p) * key).max(0.0);
                let y = if y.is_finite() { y / (1.0 + y) } else { 1.0 };
                linear_to_srgb(y as f32) as f64
            })
            .collect()
    };
    (map(image), map(reference))
}

/// Separable Gaussian blur (σ = 1.5, 11 taps), clamped at the border.
fn gaussian_blur(v: &[f64], w: usize, h: usize) -> Vec<f64> {
    const R: isize = 5;
    let taps: Vec<f64> = (-R..=R).map(|i| (-(i * i) as f64 / (2.0 * 1.5 * 1.5)).exp()).collect();
    let norm: f64 = taps.iter().sum();
    let clamp = |i: isize, n: usize| i.clamp(0, n as isize - 1) as usize;
    let mut tmp = vec![0.0; v.len()];
    for y in 0..h {
        for x in 0..w {
            tmp[y * w + x] = (-R..=R)
                .map(|d| taps[(d + R) as usize] * v[y * w + clamp(x as isize + d, w)])
                .sum::<f64>()
                / norm;
        }
    }
    let mut out = vec![0.0; v.len()];
    for y in 0..h {
        for x in 0..w {
            out[y * w + x] = (-R..=R)
                .map(|d| taps[(d + R) as usize] * tmp[clamp(y as isize + d, h) * w + x])
                .sum::<f64>()
                / norm;
        }
    }
    out
}

/// Mean SSIM of two `w × h` planes of display values in [0, 1].
pub fn ssim_planes(x: &[f64], y: &[f64], w: usize, h: usize) -> f64 {
    assert_eq!(x.len(), w * h);
    assert_eq!(y.len(), w * h);
    if x.is_empty() {
        return 1.0;
    }
    let (c1, c2) = (0.01f64.powi(2), 0.03f64.powi(2));
    let prod = |a: &[f64], b: &[f64]| -> Vec<f64> { a.iter().zip(b).map(|(a, b)| a * b).collect() };
    let (mx, my) = (gaussian_blur(x, w, h), gaussian_blur(y, w, h));
    let (mxx, myy, mxy) = (
        gaussian_blur(&prod(x, x), w, h),
        gaussian_blur(&prod(y, y), w, h),
        gaussian_blur(&prod(x, y), w, h),
    );
    let mut sum = 0.0;
    for i in 0..x.len() {
        let (sx, sy, sxy) = (mxx[i] - mx[i] * mx[i], myy[i] - my[i] * my[i], mxy[i] - mx[i] * my[i]);
        sum += (2.0 * mx[i] * my[i] + c1) * (2.0 * sxy + c2) / ((mx[i] * mx[i] + my[i] * my[i] + c1) * (sx + sy + c2));
    }
    sum / x.len() as f64
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn known_values() {
        let mut a = Film::new(2, 1);
        let mut b = Film::new(2, 1);
        assert_eq!(image_error(&a, &b).relmse, 0.0);
        a.pixels[0] = Vec3::splat(1.1);
        b.pixels[0] = Vec3::splat(1.0);
        let e = image_error(&a, &b);
        // Three channels of one pixel differ by 0.1: (0.01/1.01)·3/6.
        assert!((e.relmse - 0.01 / 1.01 * 0.5).abs() < 1e-8);
        assert!((e.rmse - (0.01f64 * 0.5).sqrt()).abs() < 1e-6);
    }

    #[test]
    fn ssim_known_values() {
        let (w, h) = (16, 12);
        // Identical images: exactly 1, whatever the content.
        let x: Vec<f64> = (0..w * h).map(|i| ((i * 37) % 11) as f64 / 10.0).collect();
        assert!((ssim_planes(&x, &x, w, h) - 1.0).abs() < 1e-12);
        // Two constant images: no variance, so SSIM is the luminance term
        // (2ab + C1) / (a² + b² + C1) alone.
        let (a, b) = (vec![0.2; w * h], vec![0.6; w * h]);
        let expect = (2.0 * 0.2 * 0.6 + 1e-4) / (0.04 + 0.36 + 1e-4);
        assert!((ssim_planes(&a, &b, w, h) - expect).abs() < 1e-9);
        // Symmetric, and noise lowers it.
        let y: Vec<f64> = x
            .iter()
            .enumerate()
            .map(|(i, v)| v * 0.5 + ((i * 7) % 5) as f64 * 0.05)
            .collect();
        let (s1, s2) = (ssim_planes(&x, &y, w, h), ssim_planes(&y, &x, w, h));
        assert!((s1 - s2).abs() < 1e-12 && s1 < 0.95, "{s1} {s2}");
        // On films: a 10 % brighter image keeps SSIM close to 1.
        let mut f = Film::new(w as u32, h as u32);
        for (i, p) in f.pixels.iter_mut().enumerate() {
            *p = Vec3::splat(x[i] as f32);
        }
        let mut g = f.clone();
        g.pixels.iter_mut().for_each(|p| *p *= 1.1);
        let s = image_error(&g, &f).ssim;
        assert!(s > 0.98 && s < 1.0, "{s}");
    }
}
