//! The split's debug image (like the paper's Fig. 1): the render, dimmed
//! and grey, with every visible high-energy photon drawn as a red dot.

use crate::film::Film;
use crate::output::write_atomically;
use sl_geometry::{SHADOW_EPSILON, SurfacePoint, spawn_ray_to_point};
use sl_photon::Photon;
use sl_scene::{Scene, linear_to_srgb, luminance};
use std::path::Path;

/// Writes the debug PNG: `film` as a grey background, high photons (their
/// places `high` among the global map's `photons`) seen by the camera
/// (unoccluded) in red.
pub fn write_high_photons(
    path: &Path,
    film: &Film,
    scene: &Scene,
    (high, photons): (&[u32], &[Photon]),
) -> Result<(), crate::error::RenderError> {
    let (w, h) = (film.width, film.height);
    // Grey background normalised to the image's mean brightness.
    let mean = film.pixels.iter().map(|p| luminance(*p) as f64).sum::<f64>() / film.pixels.len().max(1) as f64;
    let scale = if mean > 0.0 { 0.18 / mean as f32 } else { 1.0 };
    let mut img = image::RgbImage::new(w, h);
    for (i, px) in img.pixels_mut().enumerate() {
        let g = (linear_to_srgb((luminance(film.pixels[i]) * scale).clamp(0.0, 1.0)) * 180.0) as u8;
        *px = image::Rgb([g, g, g]);
    }
    let cam = &scene.camera;
    let tan_half = (cam.yfov * 0.5).tan();
    let aspect = w as f32 / h as f32;
    // At most ~200k dots: a debug picture, not a census.
    let step = (high.len() / 200_000).max(1);
    for p in high.iter().step_by(step).map(|&i| &photons[i as usize]) {
        let d = p.position - cam.position;
        let z = d.dot(cam.forward);
        if z <= 0.0 {
            continue;
        }
        let ndc_x = d.dot(cam.right) / (z * tan_half * aspect);
        let ndc_y = d.dot(cam.up) / (z * tan_half);
        if ndc_x.abs() >= 1.0 || ndc_y.abs() >= 1.0 {
            continue;
        }
        let from = SurfacePoint {
            p: p.position,
            p_error: p.position.abs() * 1e-6,
            n: p.normal(),
        };
        if scene
            .bvh
            .occluded(&spawn_ray_to_point(&from, cam.position), 1.0 - SHADOW_EPSILON)
        {
            continue;
        }
        let x = ((ndc_x + 1.0) * 0.5 * w as f32) as u32;
        let y = ((1.0 - ndc_y) * 0.5 * h as f32) as u32;
        img.put_pixel(x.min(w - 1), y.min(h - 1), image::Rgb([220, 20, 20]));
    }
    write_atomically(path, |tmp| {
        img.save_with_format(tmp, image::ImageFormat::Png)
            .map_err(|e| crate::error::RenderError::file(path, format!("cannot write the debug image: {e}")))
    })
}
