//! Image and report files. Every file is written to a temporary beside it
//! and renamed into place, so an existing output is never left half
//! written (a failed or interrupted render keeps the old file).

use crate::display::{Preview, display_image};
use crate::error::RenderError;
use crate::film::Film;
use exr::meta::header::{ImageAttributes, LayerAttributes};
use glam::Vec3;
use std::path::{Path, PathBuf};

fn temp_path(path: &Path) -> PathBuf {
    let name = path
        .file_name()
        .map(|n| n.to_string_lossy().into_owned())
        .unwrap_or_default();
    path.with_file_name(format!(".{name}.{}.tmp", std::process::id()))
}

/// Writes a file by `write(temp)` then renames it over `path`.
pub fn write_atomically(path: &Path, write: impl FnOnce(&Path) -> Result<(), RenderError>) -> Result<(), RenderError> {
    if let Some(dir) = path.parent()
        && !dir.as_os_str().is_empty()
    {
        std::fs::create_dir_all(dir).map_err(|e| RenderError::io(dir, "cannot create the output directory", e))?;
    }
    let tmp = temp_path(path);
    let result = write(&tmp).and_then(|()| {
        std::fs::rename(&tmp, path).map_err(|e| RenderError::io(path, "cannot move the finished file into place", e))
    });
    if result.is_err() {
        let _ = std::fs::remove_file(&tmp);
    }
    result
}

/// Writes linear float32 RGB OpenEXR (the same pixels give the same bytes).
pub fn write_exr(path: &Path, film: &Film) -> Result<(), RenderError> {
    write_exr_with(path, film, |_, _| {})
}

/// [`write_exr`] with the header's attributes edited by `edit` first (a
/// tile's place and identity). Lossless RLE in 64×64 blocks written in
/// increasing order: blocks are compressed in parallel, and the exr crate's
/// default order ("unspecified") writes them as they finish, so the same
/// pixels could give different bytes.
pub(crate) fn write_exr_with(
    path: &Path,
    film: &Film,
    edit: impl FnOnce(&mut ImageAttributes, &mut LayerAttributes),
) -> Result<(), RenderError> {
    use exr::prelude::{Encoding, Image, LineOrder, SpecificChannels, Vec2, WritableImage};
    let w = film.width as usize;
    let channels = SpecificChannels::rgb(|Vec2(x, y): Vec2<usize>| {
        let p = film.pixels[y * w + x];
        (p.x, p.y, p.z)
    });
    let encoding = Encoding {
        line_order: LineOrder::Increasing,
        ..Encoding::FAST_LOSSLESS
    };
    let mut image = Image::from_encoded_channels((w, film.height as usize), encoding, channels);
    edit(&mut image.attributes, &mut image.layer_data.attributes);
    write_atomically(path, |tmp| {
        image
            .write()
            .to_file(tmp)
            .map_err(|e| RenderError::file(path, format!("cannot write the EXR: {e}")))
    })
}

/// Writes the 8-bit sRGB PNG preview under `preview`'s exposure and view
/// (see `display`).
pub fn write_png(path: &Path, film: &Film, preview: &Preview) -> Result<(), RenderError> {
    let img = display_image(film, preview);
    write_atomically(path, |tmp| {
        img.save_with_format(tmp, image::ImageFormat::Png)
            .map_err(|e| RenderError::file(path, format!("cannot write the PNG: {e}")))
    })
}

/// An extra layer of an EXR: an image and its channel names
/// (`layer.channel`), one per used component of its pixels (x, y, z).
pub struct ExrLayer<'a> {
    /// The channel names.
    pub channels: &'static [&'static str],
    /// The pixels, the size of the beauty image.
    pub film: &'a Film,
}

/// Writes the beauty image with extra layers (the AOVs of `aovs`, the
/// method's passes of `passes`) as float32 or, with `half`, 16-bit half
/// floats. With no layers and float32 this is [`write_exr`], byte for byte.
pub fn write_exr_layers(path: &Path, film: &Film, layers: &[ExrLayer], half: bool) -> Result<(), RenderError> {
    use exr::prelude::{
        AnyChannel, AnyChannels, Encoding, FlatSamples, Image, Layer, LayerAttributes, LineOrder, SmallVec,
        WritableImage, f16,
    };
    if layers.is_empty() && !half {
        return write_exr(path, film);
    }
    let samples = |values: Vec<f32>| {
        if half {
            FlatSamples::F16(values.into_iter().map(f16::from_f32).collect())
        } else {
            FlatSamples::F32(values)
        }
    };
    let component = |f: &Film, c: usize| f.pixels.iter().map(|p| p[c]).collect::<Vec<f32>>();
    let mut channels = SmallVec::new();
    for (c, name) in ["R", "G", "B"].iter().enumerate() {
        channels.push(AnyChannel::new(*name, samples(component(film, c))));
    }
    for layer in layers {
        for (c, name) in layer.channels.iter().enumerate() {
            channels.push(AnyChannel::new(*name, samples(component(layer.film, c))));
        }
    }
    let encoding = Encoding {
        line_order: LineOrder::Increasing,
        ..Encoding::FAST_LOSSLESS
    };
    let size = (film.width as usize, film.height as usize);
    let layer = Layer::new(size, LayerAttributes::default(), encoding, AnyChannels::sort(channels));
    let image = Image::from_layer(layer);
    write_atomically(path, |tmp| {
        image
            .write()
            .to_file(tmp)
            .map_err(|e| RenderError::file(path, format!("cannot write the EXR: {e}")))
    })
}

/// Writes a value (a report) as JSON, pretty-printed.
pub fn write_json(path: &Path, value: &impl serde::Serialize) -> Result<(), RenderError> {
    let text = serde_json::to_string_pretty(value)
        .map_err(|e| RenderError::file(path, format!("cannot encode the JSON: {e}")))?;
    write_atomically(path, |tmp| {
        std::fs::write(tmp, text + "\n").map_err(|e| RenderError::io(path, "cannot write", e))
    })
}

/// The R, G, B channels of an EXR's first layer (its data window) as a
/// film, with the file's header attributes.
pub(crate) fn read_exr_layer(
    path: &Path,
) -> exr::error::Result<exr::prelude::PixelImage<Film, exr::prelude::RgbaChannels>> {
    exr::prelude::read_first_rgba_layer_from_file(
        path,
        |res, _| Film::new(res.width() as u32, res.height() as u32),
        |film: &mut Film, pos, (r, g, b, _a): (f32, f32, f32, f32)| {
            let i = pos.y() * film.width as usize + pos.x();
            film.pixels[i] = Vec3::new(r, g, b);
        },
    )
}

/// Reads the RGB channels of the first layer of an EXR. Rejects files with
/// non-finite pixels (a reference must be a finished image).
pub fn read_exr(path: &Path) -> Result<Film, RenderError> {
    if !path.exists() {
        return Err(RenderError::file(
            path,
            "the EXR does not exist. Check the path.".into(),
        ));
    }
    let image = read_exr_layer(path).map_err(|e| {
        RenderError::file(
            path,
            format!("cannot read the EXR: {e}. It must be an OpenEXR image with R, G, B channels."),
        )
    })?;
    let film = image.layer_data.channel_data.pixels;
    if let Some(i) = film.pixels.iter().position(|p| !p.is_finite()) {
        return Err(RenderError::file(
            path,
            format!(
                "pixel ({}, {}) is not finite (NaN or Inf); a reference must be a finished, finite image",
                i as u32 % film.width,
                i as u32 / film.width
            ),
        ));
    }
    Ok(film)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn exr_round_trips_bit_exactly() {
        let dir = std::env::temp_dir().join(format!("sl-output-test-{}", std::process::id()));
        let mut f = Film::new(5, 3);
        for (i, p) in f.pixels.iter_mut().enumerate() {
            *p = Vec3::new(i as f32 * 0.1, 1e-7, 3e4);
        }
        let p = dir.join("a.exr");
        write_exr(&p, &f).unwrap();
        assert_eq!(read_exr(&p).unwrap(), f);
        write_png(&dir.join("a.png"), &f, &Preview::default()).unwrap();
        // No temporaries are left behind.
        let left: Vec<_> = std::fs::read_dir(&dir)
            .unwrap()
            .filter_map(|e| e.ok())
            .filter(|e| e.file_name().to_string_lossy().ends_with(".tmp"))
            .collect();
        assert!(left.is_empty());
    }

    /// Regression: EXR blocks were written in the order parallel
    /// compression finished them, so renders with equal pixels could give
    /// different bytes under load.
    #[test]
    fn equal_pixels_give_equal_exr_bytes() {
        let dir = std::env::temp_dir().join(format!("sl-output-test3-{}", std::process::id()));
        let mut f = Film::new(300, 200);
        let mut r = sl_geometry::sampling::RandomStream::keyed(1, 2, 3);
        for (i, p) in f.pixels.iter_mut().enumerate() {
            // Flat areas and noise: blocks take very different times to compress.
            *p = if (i / 4096) % 2 == 0 {
                Vec3::ONE
            } else {
                Vec3::splat(r.uniform())
            };
        }
        let first = dir.join("first.exr");
        write_exr(&first, &f).unwrap();
        for i in 0..12 {
            let again = dir.join(format!("again{i}.exr"));
            write_exr(&again, &f).unwrap();
            assert!(std::fs::read(&again).unwrap() == std::fs::read(&first).unwrap());
        }
    }

    #[test]
    fn a_failed_write_keeps_the_old_file() {
        let dir = std::env::temp_dir().join(format!("sl-output-test2-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let p = dir.join("keep.txt");
        std::fs::write(&p, "old").unwrap();
        let r = write_atomically(&p, |tmp| {
            std::fs::write(tmp, "half").unwrap();
            Err(RenderError::Interrupted {
                partial: crate::error::Partial::Nothing,
            })
        });
        assert!(r.is_err());
        assert_eq!(std::fs::read_to_string(&p).unwrap(), "old");
    }
}
