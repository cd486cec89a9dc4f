//! Textures: decoded on first use by a drawn material only, from a file
//! beside the glTF, a bufferView or a data URI, into linear RGB texels.

use super::Importer;
use super::buffers::{check_range, uri_file};
use crate::material::MaterialKind;
use crate::spectrum::srgb_to_linear;
use crate::texture::{Texture, Wrap};
use glam::Vec3;

impl Importer<'_> {
    /// Decodes the base-colour texture of our material `i` (glTF `m`).
    pub(super) fn resolve_texture(&mut self, i: usize, m: &gltf::Material) -> Result<(), String> {
        let Some(info) = m.pbr_metallic_roughness().base_color_texture() else {
            return Ok(());
        };
        let mut notes = Vec::new();
        let texture = if matches!(self.builder.materials[i].kind, MaterialKind::Dielectric { .. }) {
            notes.push("baseColorTexture ignored (the dielectric is clear)".to_owned());
            None
        } else {
            if info.tex_coord() != 0 {
                notes.push(format!(
                    "base colour texture uses TEXCOORD_{}; TEXCOORD_0 used",
                    info.tex_coord()
                ));
            }
            let name = self.builder.materials[i].name.clone();
            let t = self.texture_index(&info.texture(), &name)?;
            if t.is_none() {
                notes.push(format!(
                    "base colour texture {} has no image source, ignored",
                    info.texture().index()
                ));
            }
            t
        };
        let material = &mut self.builder.materials[i];
        material.base_color_texture = texture;
        if !notes.is_empty() {
            let mut all: Vec<String> = material.approximation.take().into_iter().collect();
            all.extend(notes);
            material.approximation = Some(all.join("; "));
        }
        Ok(())
    }

    /// Decodes a texture on first use only: textures no drawn material
    /// refers to are never decoded. `None` for a texture without an image.
    pub(super) fn texture_index(&mut self, tex: &gltf::Texture, material: &str) -> Result<Option<usize>, String> {
        if let Some(&i) = self.texture_map.get(&tex.index()) {
            return Ok(i);
        }
        let Some(image) = tex.source() else {
            self.texture_map.insert(tex.index(), None);
            return Ok(None);
        };
        // What `Image::source` unwraps.
        let json = &self.doc.as_json().images[image.index()];
        match (&json.buffer_view, &json.uri, &json.mime_type) {
            (Some(_), _, None) => {
                return Err(format!(
                    "image {} is stored in a bufferView but has no `mimeType` (glTF requires one there). Add \
                     \"mimeType\": \"image/png\" or \"image/jpeg\".",
                    image.index()
                ));
            }
            (None, None, _) => {
                return Err(format!(
                    "image {} has neither a `uri` nor a `bufferView`. Give it one, or remove the texture from \
                     material \"{material}\".",
                    image.index()
                ));
            }
            _ => {}
        }
        let what = match image.source() {
            gltf::image::Source::Uri { uri, .. } if !uri.starts_with("data:") => {
                let file = uri_file(self.base, uri, &format!("image {}", image.index()))?;
                format!("image {} (\"{uri}\", looked up at {})", image.index(), file.display())
            }
            gltf::image::Source::View { view, .. } => {
                let what = format!("image {} (in bufferView {})", image.index(), view.index());
                check_range(self.buffers, &view, 0, 1, view.length(), &what)?;
                what
            }
            _ => format!("image {} (embedded base64)", image.index()),
        };
        let data = gltf::image::Data::from_source(image.source(), Some(self.base), self.buffers).map_err(|e| {
            format!(
                "cannot load {what}, the base colour texture of material \"{material}\": {e}. \
                 Put the image file there, fix its uri, or remove the texture from the material."
            )
        })?;
        let texture = decode_texture(&data, tex.sampler()).map_err(|e| format!("{what}: {e}"))?;
        let i = self.builder.textures.len();
        self.builder.textures.push(texture);
        self.texture_map.insert(tex.index(), Some(i));
        Ok(Some(i))
    }
}

fn wrap(mode: gltf::texture::WrappingMode) -> Wrap {
    match mode {
        gltf::texture::WrappingMode::ClampToEdge => Wrap::ClampToEdge,
        gltf::texture::WrappingMode::MirroredRepeat => Wrap::MirroredRepeat,
        gltf::texture::WrappingMode::Repeat => Wrap::Repeat,
    }
}

/// Pixels → linear RGB. 8- and 16-bit base-colour images are sRGB-encoded
/// (glTF spec); float images are taken as linear.
fn decode_texture(data: &gltf::image::Data, sampler: gltf::texture::Sampler) -> Result<Texture, String> {
    use gltf::image::Format;
    let (w, h) = (data.width as usize, data.height as usize);
    let (channels, bytes_per) = match data.format {
        Format::R8 => (1, 1),
        Format::R8G8 => (2, 1),
        Format::R8G8B8 => (3, 1),
        Format::R8G8B8A8 => (4, 1),
        Format::R16 => (1, 2),
        Format::R16G16 => (2, 2),
        Format::R16G16B16 => (3, 2),
        Format::R16G16B16A16 => (4, 2),
        Format::R32G32B32FLOAT => (3, 4),
        Format::R32G32B32A32FLOAT => (4, 4),
    };
    if w == 0 || h == 0 || data.pixels.len() < w * h * channels * bytes_per {
        return Err("the decoded image is empty or shorter than its size says. Re-export the image.".into());
    }
    let px = &data.pixels;
    // The image crate stores 16- and 32-bit samples in native byte order.
    let value = |i: usize| -> f32 {
        match bytes_per {
            1 => srgb_to_linear(px[i] as f32 / 255.0),
            2 => srgb_to_linear(u16::from_ne_bytes([px[2 * i], px[2 * i + 1]]) as f32 / 65535.0),
            _ => {
                let v = f32::from_ne_bytes([px[4 * i], px[4 * i + 1], px[4 * i + 2], px[4 * i + 3]]);
                if v.is_finite() { v.max(0.0) } else { 0.0 }
            }
        }
    };
    let texels = (0..w * h)
        .map(|p| {
            let b = p * channels;
            match channels {
                1 | 2 => Vec3::splat(value(b)),
                _ => Vec3::new(value(b), value(b + 1), value(b + 2)),
            }
        })
        .collect();
    Ok(Texture {
        width: w,
        height: h,
        texels,
        wrap_u: wrap(sampler.wrap_s()),
        wrap_v: wrap(sampler.wrap_t()),
    })
}
