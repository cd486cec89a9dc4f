//! `secondlight compare`: the metrics of one image against another, and a
//! false-colour difference image.
//!
//! The difference image shows, per pixel, the signed relative difference of
//! luminance `d = (a − b) / sqrt(b² + 0.01)` (the per-pixel term of relMSE,
//! with its sign): red where A is brighter than B, blue where it is darker,
//! black where they agree, full colour at |d| ≥ 1 on a square-root scale so
//! that small differences show.

use crate::MeasureError;
use sl_render::RenderError;
use sl_render::film::Film;
use sl_render::metrics::{ImageError, image_error};
use sl_render::output::{read_exr, write_atomically};
use std::path::Path;

/// The false-colour difference of `image` against `reference` (same size).
pub fn difference_image(image: &Film, reference: &Film) -> image::RgbImage {
    assert_eq!((image.width, image.height), (reference.width, reference.height));
    let lum = |p: glam::Vec3| 0.2126 * p.x + 0.7152 * p.y + 0.0722 * p.z;
    let mut img = image::RgbImage::new(image.width, image.height);
    for (i, px) in img.pixels_mut().enumerate() {
        let (a, b) = (lum(image.pixels[i]), lum(reference.pixels[i]));
        let d = (a - b) / (b * b + 0.01).sqrt();
        let v = if d.is_finite() { d.abs().min(1.0).sqrt() } else { 1.0 };
        let c = (v * 255.0 + 0.5) as u8;
        let soft = (v * 64.0) as u8;
        *px = if d > 0.0 || !d.is_finite() {
            image::Rgb([c, soft, soft / 2])
        } else {
            image::Rgb([soft / 2, soft, c])
        };
    }
    img
}

/// Writes [`difference_image`] as a PNG.
pub fn write_difference_png(path: &Path, image: &Film, reference: &Film) -> Result<(), RenderError> {
    let img = difference_image(image, reference);
    write_atomically(path, |tmp| {
        img.save_with_format(tmp, image::ImageFormat::Png)
            .map_err(|e| RenderError::file(path, format!("cannot write the PNG: {e}")))
    })
}

/// Reads two EXRs and returns the error of `a` against the reference `b`;
/// writes the difference image to `diff` when given.
pub fn compare_files(a: &Path, b: &Path, diff: Option<&Path>) -> Result<ImageError, MeasureError> {
    let image = read_exr(a)?;
    let reference = read_exr(b)?;
    if (image.width, image.height) != (reference.width, reference.height) {
        return Err(MeasureError::file(
            a,
            format!(
                "the image is {}×{} but the reference {} is {}×{}. Compare images of one size.",
                image.width,
                image.height,
                b.display(),
                reference.width,
                reference.height
            ),
        ));
    }
    if let Some(p) = diff {
        write_difference_png(p, &image, &reference)?;
    }
    Ok(image_error(&image, &reference))
}

#[cfg(test)]
mod tests {
    use super::*;
    use glam::Vec3;

    #[test]
    fn difference_colours_by_sign() {
        let mut a = Film::new(3, 1);
        let mut b = Film::new(3, 1);
        a.pixels = vec![Vec3::splat(2.0), Vec3::splat(0.5), Vec3::splat(1.0)];
        b.pixels = vec![Vec3::splat(1.0), Vec3::splat(1.0), Vec3::splat(1.0)];
        let d = difference_image(&a, &b);
        assert!(
            d.get_pixel(0, 0)[0] > 200 && d.get_pixel(0, 0)[2] < 50,
            "brighter is red"
        );
        assert!(
            d.get_pixel(1, 0)[2] > 150 && d.get_pixel(1, 0)[0] < 50,
            "darker is blue"
        );
        assert_eq!(d.get_pixel(2, 0).0, [0, 0, 0], "equal is black");
    }
}
