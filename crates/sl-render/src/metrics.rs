//! Error metrics of an image against a reference (DESIGN.md: relMSE =
//! mean over pixels and channels of (x − ref)² / (ref² + 0.01)).

use crate::film::Film;

/// Error of an image against a reference of the same size.
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize)]
pub struct ImageError {
    /// Relative mean squared error.
    pub relmse: f64,
    /// Root mean squared error.
    pub rmse: f64,
}

/// relMSE and RMSE of `image` against `reference` (same size; checked by the caller).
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
    ImageError {
        relmse: rel / n,
        rmse: (sq / n).sqrt(),
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use glam::Vec3;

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
}
