//! The display transform of the PNG preview: linear radiance → 8-bit sRGB.
//! The EXR is never touched; only the preview is exposed and tone mapped.
//!
//! - Exposure: `[output] exposure` in stops when given, else from the
//!   image: the median luminance of the lit pixels is brought to middle
//!   grey (0.18), so a frame shows its room whatever the light's units.
//!   The median, not the mean, so a sun patch or a visible lamp (a few
//!   pixels thousands of times brighter) does not darken the rest.
//! - View `"filmic"` (the default): Stephen Hill's fit of the ACES
//!   reference rendering transform and sRGB output transform (the
//!   `ACESFitted` of MJP and David Neubelt's BakingLab, `ACES.hlsl`, MIT
//!   licensed): sRGB → ACES AP1-ish input matrix, a rational fit of
//!   RRT + ODT, output matrix back to linear sRGB, clamped. Highlights roll
//!   off to white instead of clipping, so a sun patch keeps its shape.
//!   View `"clip"`: exposure then clamp to [0, 1] (the preview before this
//!   module; configs that give `exposure` and `view = "clip"` keep it).

use crate::film::Film;
use glam::{Mat3, Vec3};
use sl_scene::{linear_to_srgb, luminance};

/// How linear radiance becomes display values.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, serde::Deserialize, serde::Serialize)]
#[serde(rename_all = "lowercase")]
pub enum View {
    /// The ACES fit: highlights compressed to white.
    #[default]
    Filmic,
    /// Exposure then clamp.
    Clip,
}

/// What the preview needs: the view and the exposure (`None`: from the image).
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Preview {
    /// The view transform.
    pub view: View,
    /// Exposure in stops; `None` picks it from the image ([`auto_exposure`]).
    pub exposure: Option<f32>,
}

/// Middle grey: where the median lit pixel lands before the view transform.
const MIDDLE_GREY: f32 = 0.18;

/// The exposure in stops that brings the median luminance of `film`'s lit
/// (finite, positive) pixels to middle grey; 0 for a black image.
pub fn auto_exposure(film: &Film) -> f32 {
    let mut lum: Vec<f32> = film
        .pixels
        .iter()
        .map(|&p| luminance(p))
        .filter(|l| l.is_finite() && *l > 0.0)
        .collect();
    if lum.is_empty() {
        return 0.0;
    }
    let mid = lum.len() / 2;
    let (_, median, _) = lum.select_nth_unstable_by(mid, f32::total_cmp);
    (MIDDLE_GREY / *median).log2()
}

/// Stephen Hill's ACES fit (BakingLab `ACES.hlsl`): linear sRGB in,
/// display-linear sRGB in [0, 1] out.
pub fn aces_fitted(c: Vec3) -> Vec3 {
    // sRGB → XYZ → D65→D60 → AP1 → RRT saturation (rows as in the HLSL).
    let input = Mat3::from_cols_array(&[
        0.59719, 0.07600, 0.02840, 0.35458, 0.90834, 0.13383, 0.04823, 0.01566, 0.83777,
    ]);
    // ODT saturation → XYZ → D60→D65 → sRGB.
    let output = Mat3::from_cols_array(&[
        1.60475, -0.10208, -0.00327, -0.53108, 1.10813, -0.07276, -0.07367, -0.00605, 1.07602,
    ]);
    let v = input * c;
    // The rational fit of RRT + ODT, per channel.
    let a = v * (v + 0.0245786) - 0.000090537;
    let b = v * (0.983729 * v + 0.432951) + 0.238081;
    (output * (a / b)).clamp(Vec3::ZERO, Vec3::ONE)
}

/// The 8-bit sRGB preview of `film` under `preview`.
pub fn display_image(film: &Film, preview: &Preview) -> image::RgbImage {
    let stops = preview.exposure.unwrap_or_else(|| auto_exposure(film));
    let scale = 2f32.powf(stops);
    let mut img = image::RgbImage::new(film.width, film.height);
    for (px, &p) in img.pixels_mut().zip(&film.pixels) {
        let v = if p.is_finite() {
            (p * scale).max(Vec3::ZERO)
        } else {
            Vec3::ZERO
        };
        let d = match preview.view {
            View::Filmic => aces_fitted(v),
            View::Clip => v.min(Vec3::ONE),
        };
        let enc = |c: f32| (linear_to_srgb(c) * 255.0 + 0.5) as u8;
        *px = image::Rgb([enc(d.x), enc(d.y), enc(d.z)]);
    }
    img
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn auto_exposure_brings_the_median_to_middle_grey() {
        // 5 pixels: black (ignored), three at 0.5, one sun pixel at 1e4.
        let mut f = Film::new(5, 1);
        f.pixels = vec![
            Vec3::ZERO,
            Vec3::splat(0.5),
            Vec3::splat(0.5),
            Vec3::splat(1e4),
            Vec3::splat(0.5),
        ];
        let stops = auto_exposure(&f);
        assert!((0.5 * 2f32.powf(stops) - 0.18).abs() < 1e-6, "{stops}");
        assert_eq!(auto_exposure(&Film::new(3, 3)), 0.0);
    }

    #[test]
    fn aces_fit_is_monotone_black_at_zero_and_white_far_up() {
        assert!(aces_fitted(Vec3::ZERO).max_element() < 1e-3);
        assert_eq!(aces_fitted(Vec3::splat(1e4)), Vec3::ONE);
        // Middle grey lands near the ACES 1.0 SDR output's ~0.10 display value.
        let g = aces_fitted(Vec3::splat(0.18));
        assert!((g.x - 0.106).abs() < 5e-3 && (g.x - g.z).abs() < 2e-3, "{g}");
        let mut last = -1.0;
        for i in 0..200 {
            let y = aces_fitted(Vec3::splat(i as f32 * 0.05)).y;
            assert!(y >= last, "not monotone at {i}");
            last = y;
        }
    }

    #[test]
    fn clip_view_is_the_old_preview_and_filmic_keeps_highlight_detail() {
        let mut f = Film::new(3, 1);
        f.pixels = vec![Vec3::splat(0.5), Vec3::splat(4.0), Vec3::splat(8.0)];
        let clip = display_image(
            &f,
            &Preview {
                view: View::Clip,
                exposure: Some(0.0),
            },
        );
        assert_eq!(clip.get_pixel(0, 0)[0], (linear_to_srgb(0.5) * 255.0 + 0.5) as u8);
        assert_eq!(clip.get_pixel(1, 0), clip.get_pixel(2, 0), "clip: both white");
        let filmic = display_image(
            &f,
            &Preview {
                view: View::Filmic,
                exposure: Some(0.0),
            },
        );
        assert!(
            filmic.get_pixel(1, 0)[0] < filmic.get_pixel(2, 0)[0],
            "filmic: 4 and 8 stay apart"
        );
    }
}
