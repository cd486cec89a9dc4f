//! Textures: decoded on first use by a drawn material only, from a file
//! beside the glTF, a bufferView or a data URI — colour textures (base
//! colour, emissive) from sRGB into linear RGB, data textures
//! (metallic-roughness, normal) as stored, and, for a material whose alphaMode is
//! not OPAQUE, the base-colour texture's alpha channel as a coverage
//! texture — each with its texture-coordinate set and
//! `KHR_texture_transform`.

use super::Importer;
use super::buffers::{check_range, uri_file};
use crate::alpha::AlphaMode;
use crate::material::MaterialKind;
use crate::normal_map::NormalTexture;
use crate::spectrum::srgb_to_linear;
use crate::texture::{Filter, MipFilter, Texture, TextureInfo, Wrap};
use glam::{Vec2, Vec3};

/// A decoder of an image's pixels into texels, with the sampler's modes.
type Decode<T> = fn(&gltf::image::Data, gltf::texture::Sampler) -> Result<Texture<T>, String>;

/// How a texture's 8- and 16-bit samples are decoded for its role.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub(super) enum Encoding {
    /// Colour (base colour, emissive): sRGB-encoded, as glTF specifies.
    Srgb,
    /// Data (metallic-roughness, normal): linear.
    Linear,
}

impl Importer<'_> {
    /// Decodes the textures of our material `i` (glTF `m`): base colour
    /// (and its alpha), metallic-roughness, normal and emissive, each where
    /// the material's BSDF and emission use it.
    pub(super) fn resolve_textures(&mut self, i: usize, m: &gltf::Material) -> Result<(), String> {
        let pbr = m.pbr_metallic_roughness();
        let name = self.builder.materials[i].name.clone();
        let kind = self.builder.materials[i].kind;
        let mut notes = Vec::new();
        let mut base = None;
        let mut alpha = None;
        if let Some(info) = pbr.base_color_texture() {
            if matches!(kind, MaterialKind::Dielectric { .. }) {
                notes.push("baseColorTexture ignored (the dielectric is clear)".to_owned());
            } else {
                base = self.texture_info(&info, &name, "base colour", Encoding::Srgb, &mut notes)?;
            }
            if self.builder.materials[i].alpha.mode != AlphaMode::Opaque {
                check_transform(&info, &name, "base colour")?;
                let coverage = self.alpha_texture_index(&info.texture(), &name)?;
                alpha = coverage.map(|t| TextureInfo {
                    texture: t,
                    ..texture_mapping(&info)
                });
            }
        }
        let mut metallic_roughness = None;
        if let Some(info) = pbr.metallic_roughness_texture() {
            if matches!(kind, MaterialKind::MetallicRoughness { .. }) {
                metallic_roughness =
                    self.texture_info(&info, &name, "metallic-roughness", Encoding::Linear, &mut notes)?;
            } else {
                notes.push(format!(
                    "metallicRoughnessTexture ignored (the {} BSDF has no metallic or roughness parameter)",
                    kind.name()
                ));
            }
        }
        let mut emissive = None;
        if let Some(info) = m.emissive_texture()
            && self.builder.materials[i].is_emissive()
        {
            emissive = self.texture_info(&info, &name, "emissive", Encoding::Srgb, &mut notes)?;
        }
        let normal = match m.normal_texture() {
            Some(info) => self.normal_texture(&info, &name, &mut notes)?,
            None => None,
        };
        let material = &mut self.builder.materials[i];
        material.normal_texture = normal;
        material.base_color_texture = base;
        material.alpha.texture = alpha;
        material.metallic_roughness_texture = metallic_roughness;
        material.emissive_texture = emissive;
        if !notes.is_empty() {
            let mut all: Vec<String> = material.approximation.take().into_iter().collect();
            all.extend(notes);
            material.approximation = Some(all.join("; "));
        }
        Ok(())
    }

    /// A material's texture (its `role`, e.g. "emissive") decoded with
    /// `encoding`, with its texture-coordinate set and transform; `None`
    /// with a note for a texture without an image.
    fn texture_info(
        &mut self,
        info: &gltf::texture::Info,
        material: &str,
        role: &str,
        encoding: Encoding,
        notes: &mut Vec<String>,
    ) -> Result<Option<TextureInfo>, String> {
        check_transform(info, material, role)?;
        self.mapped_texture(&info.texture(), texture_mapping(info), material, role, encoding, notes)
    }

    /// A material's normalTexture, decoded as data, with its scale,
    /// texture-coordinate set and `KHR_texture_transform` (which the gltf
    /// crate does not parse on a normal texture: read from the JSON).
    fn normal_texture(
        &mut self,
        info: &gltf::material::NormalTexture,
        material: &str,
        notes: &mut Vec<String>,
    ) -> Result<Option<NormalTexture>, String> {
        let scale = info.scale();
        if !scale.is_finite() {
            return Err(format!(
                "the normal texture of material \"{material}\" has a non-finite scale {scale}. Fix the scale \
                 (1 is glTF's default)."
            ));
        }
        let mapping = normal_mapping(info, material)?;
        let texture = self.mapped_texture(&info.texture(), mapping, material, "normal", Encoding::Linear, notes)?;
        Ok(texture.map(|info| NormalTexture { info, scale }))
    }

    /// Texture `tex` read with `mapping`, decoded with `encoding` (see
    /// [`Importer::texture_info`]).
    fn mapped_texture(
        &mut self,
        tex: &gltf::Texture,
        mapping: TextureInfo,
        material: &str,
        role: &str,
        encoding: Encoding,
        notes: &mut Vec<String>,
    ) -> Result<Option<TextureInfo>, String> {
        let Some(texture) = self.texture_index(tex, material, role, encoding)? else {
            notes.push(format!("{role} texture {} has no image source, ignored", tex.index()));
            return Ok(None);
        };
        Ok(Some(TextureInfo { texture, ..mapping }))
    }

    /// Decodes a texture on first use only: textures no drawn material
    /// refers to are never decoded (one decoding per encoding). `None` for
    /// a texture without an image.
    fn texture_index(
        &mut self,
        tex: &gltf::Texture,
        material: &str,
        role: &str,
        encoding: Encoding,
    ) -> Result<Option<usize>, String> {
        if let Some(&i) = self.texture_map.get(&(tex.index(), encoding)) {
            return Ok(i);
        }
        let decode: Decode<Vec3> = match encoding {
            Encoding::Srgb => decode_srgb,
            Encoding::Linear => decode_linear,
        };
        let i = self
            .load_texture(tex, &format!("the {role} texture of material \"{material}\""), decode)?
            .map(|t| {
                self.builder.textures.push(t);
                self.builder.textures.len() - 1
            });
        self.texture_map.insert((tex.index(), encoding), i);
        Ok(i)
    }

    /// The alpha channel of a texture as a coverage texture, decoded on
    /// first use (1 where the image has no alpha).
    fn alpha_texture_index(&mut self, tex: &gltf::Texture, material: &str) -> Result<Option<usize>, String> {
        if let Some(&i) = self.alpha_map.get(&tex.index()) {
            return Ok(i);
        }
        let used_by = format!("the base colour texture of material \"{material}\"");
        let i = self.load_texture(tex, &used_by, decode_alpha)?.map(|t| {
            self.builder.alpha_textures.push(t);
            self.builder.alpha_textures.len() - 1
        });
        self.alpha_map.insert(tex.index(), i);
        Ok(i)
    }

    /// Loads a texture's image and decodes it with `decode`; `None` for a
    /// texture without an image. `used_by` names its role and material.
    fn load_texture<T>(
        &self,
        tex: &gltf::Texture,
        used_by: &str,
        decode: Decode<T>,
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
                    "image {} ({used_by}) has neither a `uri` nor a `bufferView`. Give it one, or remove the \
                     texture from the material.",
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
                "cannot load {what}, {used_by}: {e}. \
                 Put the image file there, fix its uri, or remove the texture from the material."
            )
        })?;
        decode(&data, tex.sampler())
            .map(Some)
            .map_err(|e| format!("{what}, {used_by}: {e}"))
    }
}

/// The texture-coordinate set and `KHR_texture_transform` of a texture
/// reference (the extension's `texCoord` overrides the reference's), for
/// texture 0 (the caller sets the index).
fn texture_mapping(info: &gltf::texture::Info) -> TextureInfo {
    let mut mapping = TextureInfo::new(0);
    mapping.tex_coord = info.tex_coord();
    if let Some(t) = info.texture_transform() {
        mapping = mapping.with_transform(Vec2::from(t.offset()), t.rotation(), Vec2::from(t.scale()));
        mapping.tex_coord = t.tex_coord().unwrap_or(mapping.tex_coord);
    }
    mapping
}

/// The texture-coordinate set and `KHR_texture_transform` of a
/// normalTexture, the extension read from its JSON (numbers checked as
/// [`check_transform`] does).
fn normal_mapping(info: &gltf::material::NormalTexture, material: &str) -> Result<TextureInfo, String> {
    let mut mapping = TextureInfo::new(0);
    mapping.tex_coord = info.tex_coord();
    let Some(t) = info.extension_value("KHR_texture_transform") else {
        return Ok(mapping);
    };
    let number = |key: &str, i: Option<usize>, default: f64| {
        let v = t.get(key);
        let v = match i {
            Some(i) => v.and_then(|a| a.get(i)),
            None => v,
        };
        v.map_or(Some(default), |v| v.as_f64()).map(|x| x as f32)
    };
    let values = [
        number("offset", Some(0), 0.0),
        number("offset", Some(1), 0.0),
        number("rotation", None, 0.0),
        number("scale", Some(0), 1.0),
        number("scale", Some(1), 1.0),
    ];
    let tex_coord = t
        .get("texCoord")
        .map(|v| v.as_u64().and_then(|n| u32::try_from(n).ok()));
    let finite = values.iter().all(|v| v.is_some_and(f32::is_finite));
    if !finite || matches!(tex_coord, Some(None)) {
        return Err(format!(
            "the normal texture of material \"{material}\" has a KHR_texture_transform that is not finite \
             numbers (offset and scale two numbers each, rotation one, texCoord an index): {t}. Fix the \
             transform."
        ));
    }
    let [ox, oy, rotation, sx, sy] = values.map(Option::unwrap_or_default);
    mapping = mapping.with_transform(Vec2::new(ox, oy), rotation, Vec2::new(sx, sy));
    mapping.tex_coord = tex_coord.flatten().unwrap_or(mapping.tex_coord);
    Ok(mapping)
}

/// A `KHR_texture_transform` of finite numbers.
fn check_transform(info: &gltf::texture::Info, material: &str, role: &str) -> Result<(), String> {
    let Some(t) = info.texture_transform() else {
        return Ok(());
    };
    let values = [t.offset()[0], t.offset()[1], t.rotation(), t.scale()[0], t.scale()[1]];
    if values.iter().all(|v| v.is_finite()) {
        return Ok(());
    }
    Err(format!(
        "the {role} texture of material \"{material}\" has a KHR_texture_transform with a non-finite offset, \
         rotation or scale ({values:?}). Fix the transform."
    ))
}

/// The sampler's magnification filter: `magFilter`, else the level
/// filter of `minFilter`, else bilinear.
fn filter(sampler: &gltf::texture::Sampler) -> Filter {
    use gltf::texture::MagFilter;
    match (sampler.mag_filter(), min_filter(sampler)) {
        (Some(MagFilter::Nearest), _) => Filter::Nearest,
        (Some(MagFilter::Linear), _) => Filter::Linear,
        (None, Some((level, _))) => level,
        (None, None) => Filter::Linear,
    }
}

/// The sampler's `minFilter` as (filter inside a level, between levels);
/// `None` when it has none.
fn min_filter(sampler: &gltf::texture::Sampler) -> Option<(Filter, MipFilter)> {
    use gltf::texture::MinFilter;
    Some(match sampler.min_filter()? {
        MinFilter::Nearest => (Filter::Nearest, MipFilter::None),
        MinFilter::Linear => (Filter::Linear, MipFilter::None),
        MinFilter::NearestMipmapNearest => (Filter::Nearest, MipFilter::Nearest),
        MinFilter::LinearMipmapNearest => (Filter::Linear, MipFilter::Nearest),
        MinFilter::NearestMipmapLinear => (Filter::Nearest, MipFilter::Linear),
        MinFilter::LinearMipmapLinear => (Filter::Linear, MipFilter::Linear),
    })
}

/// How minified lookups filter: `minFilter`; without one (glTF leaves it
/// to the renderer) mip-mapped, as magnified inside a level and between
/// levels — trilinear for a bilinear `magFilter`, nearest throughout for
/// a NEAREST one, so pixel art stays crisp.
fn minification(sampler: &gltf::texture::Sampler) -> (Filter, MipFilter) {
    min_filter(sampler).unwrap_or_else(|| match filter(sampler) {
        Filter::Nearest => (Filter::Nearest, MipFilter::Nearest),
        Filter::Linear => (Filter::Linear, MipFilter::Linear),
    })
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

    /// The texture of `texels` with the sampler's wrap and filter modes.
    fn texture<T: crate::texture::Texel>(&self, texels: Vec<T>, sampler: &gltf::texture::Sampler) -> Texture<T> {
        let (min, mip) = minification(sampler);
        Texture::new(self.data.width as usize, self.data.height as usize, texels)
            .with_wrap(wrap(sampler.wrap_s()), wrap(sampler.wrap_t()))
            .with_filter(filter(sampler))
            .with_min_filter(min, mip)
    }
}

/// Pixels of a colour texture → linear RGB: 8- and 16-bit images are
/// sRGB-encoded (glTF spec); float images are taken as linear.
fn decode_srgb(data: &gltf::image::Data, sampler: gltf::texture::Sampler) -> Result<Texture, String> {
    decode_rgb(data, sampler, Encoding::Srgb)
}

/// Pixels of a data texture → RGB as stored (scaled to [0, 1]).
fn decode_linear(data: &gltf::image::Data, sampler: gltf::texture::Sampler) -> Result<Texture, String> {
    decode_rgb(data, sampler, Encoding::Linear)
}

fn decode_rgb(
    data: &gltf::image::Data,
    sampler: gltf::texture::Sampler,
    encoding: Encoding,
) -> Result<Texture, String> {
    let px = Pixels::new(data)?;
    let srgb = encoding == Encoding::Srgb && px.bytes_per != 4;
    let value = |i: usize| {
        let v = px.raw(i);
        if srgb { srgb_to_linear(v) } else { v }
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
