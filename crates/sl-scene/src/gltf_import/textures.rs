//! Textures: decoded on first use by a drawn material only, from a file
//! beside the glTF, a bufferView or a data URI, into linear RGB texels
//! (and, for a material whose alphaMode is not OPAQUE, the base-colour
//! texture's alpha channel as a coverage texture).

use super::Importer;
use super::buffers::{check_range, uri_file};
use crate::alpha::AlphaMode;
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
        let alpha_texture = if self.builder.materials[i].alpha.mode == AlphaMode::Opaque {
            None
        } else {
            let name = self.builder.materials[i].name.clone();
            self.alpha_texture_index(&info.texture(), &name)?
        };
        let material = &mut self.builder.materials[i];
        material.base_color_texture = texture;
        material.alpha.texture = alpha_texture;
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
        let i = self.load_texture(tex, material, decode_texture)?.map(|t| {
            self.builder.textures.push(t);
            self.builder.textures.len() - 1
        });
        self.texture_map.insert(tex.index(), i);
        Ok(i)
    }

    /// The alpha channel of a texture as a coverage texture, decoded on
    /// first use (1 where the image has no alpha).
    fn alpha_texture_index(&mut self, tex: &gltf::Texture, material: &str) -> Result<Option<usize>, String> {
        if let Some(&i) = self.alpha_map.get(&tex.index()) {
            return Ok(i);
        }
        let i = self.load_texture(tex, material, decode_alpha)?.map(|t| {
            self.builder.alpha_textures.push(t);
            self.builder.alpha_textures.len() - 1
        });
        self.alpha_map.insert(tex.index(), i);
        Ok(i)
    }

    /// Loads a texture's image and decodes it with `decode`; `None` for a
    /// texture without an image.
    fn load_texture<T>(
        &self,
        tex: &gltf::Texture,
        material: &str,
        decode: fn(&gltf::image::Data, gltf::texture::Sampler) -> Result<Texture<T>, String>,
    ) -> Result<Option<Texture<T>>, String> {
        let Some(image) = tex.source() else {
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
        decode(&data, tex.sampler())
            .map(Some)
            .map_err(|e| format!("{what}: {e}"))
    }
}

fn wrap(mode: gltf::texture::WrappingMode) -> Wrap {
    match mode {
        gltf::texture::WrappingMode::ClampToEdge => Wrap::ClampToEdge,
        gltf::texture::WrappingMode::MirroredRepeat => Wrap::MirroredRepeat,
        gltf::texture::WrappingMode::Repeat => Wrap::Repeat,
    }
}

/// A decoded image's samples: `channels` per pixel of `bytes_per` bytes.
struct Pixels<'a> {
    data: &'a gltf::image::Data,
    channels: usize,
    bytes_per: usize,
}

impl<'a> Pixels<'a> {
    fn new(data: &'a gltf::image::Data) -> Result<Self, String> {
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
        Ok(Self {
            data,
            channels,
            bytes_per,
        })
    }

    fn len(&self) -> usize {
        self.data.width as usize * self.data.height as usize
    }

    /// Sample `i` as stored: integers scaled to [0, 1], floats as they are
    /// (non-finite and negative ones as 0). The image crate stores 16- and
    /// 32-bit samples in native byte order.
    fn raw(&self, i: usize) -> f32 {
        let px = &self.data.pixels;
        match self.bytes_per {
            1 => px[i] as f32 / 255.0,
            2 => u16::from_ne_bytes([px[2 * i], px[2 * i + 1]]) as f32 / 65535.0,
            _ => {
                let v = f32::from_ne_bytes([px[4 * i], px[4 * i + 1], px[4 * i + 2], px[4 * i + 3]]);
                if v.is_finite() { v.max(0.0) } else { 0.0 }
            }
        }
    }

    /// The texture of `texels` with the sampler's wrap modes.
    fn texture<T>(&self, texels: Vec<T>, sampler: &gltf::texture::Sampler) -> Texture<T> {
        Texture {
            width: self.data.width as usize,
            height: self.data.height as usize,
            texels,
            wrap_u: wrap(sampler.wrap_s()),
            wrap_v: wrap(sampler.wrap_t()),
        }
    }
}

/// Pixels → linear RGB. 8- and 16-bit base-colour images are sRGB-encoded
/// (glTF spec); float images are taken as linear.
fn decode_texture(data: &gltf::image::Data, sampler: gltf::texture::Sampler) -> Result<Texture, String> {
    let px = Pixels::new(data)?;
    let value = |i: usize| {
        let v = px.raw(i);
        if px.bytes_per == 4 { v } else { srgb_to_linear(v) }
    };
    let texels = (0..px.len())
        .map(|p| {
            let b = p * px.channels;
            match px.channels {
                1 | 2 => Vec3::splat(value(b)),
                _ => Vec3::new(value(b), value(b + 1), value(b + 2)),
            }
        })
        .collect();
    Ok(px.texture(texels, &sampler))
}

/// Pixels → alpha coverage: the last channel of grey-alpha and RGBA
/// images (linear, as glTF stores alpha), 1 for images without alpha.
fn decode_alpha(data: &gltf::image::Data, sampler: gltf::texture::Sampler) -> Result<Texture<f32>, String> {
    let px = Pixels::new(data)?;
    let texels = (0..px.len())
        .map(|p| match px.channels {
            2 | 4 => px.raw(p * px.channels + px.channels - 1).min(1.0),
            _ => 1.0,
        })
        .collect();
    Ok(px.texture(texels, &sampler))
}
