//! A small glTF 2.0 writer for generated scenes: a [`GltfBuilder`] collects
//! materials (with their textures — base colour, metallic-roughness,
//! normal, emissive —, alpha modes and `KHR_texture_transform`), images
//! (embedded as PNG in the buffer), samplers, meshes ([`MeshData`], with
//! any number of TEXCOORD_n sets), nodes with TRS transforms, perspective
//! cameras and KHR_lights_punctual lights, and writes `NAME.gltf` (JSON)
//! with `NAME.bin` (one buffer shared by all meshes and images) beside it.
//!
//! Output is deterministic: the same builder gives byte-identical files (no
//! timestamps, stable ordering, shortest round-trip float printing). Values
//! follow DESIGN.md's conventions: metres, light intensity in W/sr (W/m² for
//! directional), emission as radiance = emissiveFactor × emissiveStrength, and
//! cameras and lights looking down their node's local −Z.

use std::fs;
use std::io;
use std::path::{Path, PathBuf};

use glam::{DMat3, DQuat, DVec3, Vec2, Vec3};
use serde_json::{Map, Value, json};

use crate::mesh::MeshData;

const FLOAT: u32 = 5126;
const UNSIGNED_INT: u32 = 5125;
const ARRAY_BUFFER: u32 = 34962;
const ELEMENT_ARRAY_BUFFER: u32 = 34963;
const TRIANGLES: u32 = 4;

/// A node's translation, rotation and scale (glTF TRS; applied scale first).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Transform {
    /// Position in the parent (here: world) frame, metres.
    pub translation: DVec3,
    /// Unit rotation quaternion.
    pub rotation: DQuat,
    /// Per-axis scale.
    pub scale: DVec3,
}

impl Transform {
    /// No translation, rotation or scale.
    pub const IDENTITY: Self = Self {
        translation: DVec3::ZERO,
        rotation: DQuat::IDENTITY,
        scale: DVec3::ONE,
    };

    /// A pure translation.
    pub fn from_translation(translation: DVec3) -> Self {
        Self {
            translation,
            ..Self::IDENTITY
        }
    }

    /// A camera at `eye` whose local −Z looks at `target` and whose local +Y
    /// is as close to `up` as possible.
    pub fn look_at(eye: DVec3, target: DVec3, up: DVec3) -> Self {
        let forward = (target - eye).normalize();
        let right = forward.cross(up).normalize();
        let true_up = right.cross(forward);
        let rotation = DQuat::from_mat3(&DMat3::from_cols(right, true_up, -forward)).normalize();
        Self {
            translation: eye,
            rotation,
            ..Self::IDENTITY
        }
    }

    /// A light (or camera) at `position` whose local −Z points along `direction`.
    pub fn aim(position: DVec3, direction: DVec3) -> Self {
        Self {
            translation: position,
            rotation: DQuat::from_rotation_arc(DVec3::NEG_Z, direction.normalize()),
            ..Self::IDENTITY
        }
    }

    /// This transform with an extra rotation of `angle` radians about world +Y
    /// (counter-clockwise seen from above) before the translation.
    pub fn rotated_y(self, angle: f64) -> Self {
        Self {
            rotation: (DQuat::from_rotation_y(angle) * self.rotation).normalize(),
            ..self
        }
    }

    /// This transform with its scale replaced.
    pub fn with_scale(self, scale: DVec3) -> Self {
        Self { scale, ..self }
    }

    /// The direction the node's local −Z points to in world space.
    #[cfg(test)]
    pub fn forward(&self) -> DVec3 {
        self.rotation * DVec3::NEG_Z
    }

    /// Adds `translation`/`rotation`/`scale` to a node object, each only
    /// when it differs from the glTF default.
    fn write_to(&self, node: &mut Map<String, Value>) {
        if self.translation != DVec3::ZERO {
            node.insert("translation".into(), numbers(self.translation.to_array()));
        }
        if self.rotation != DQuat::IDENTITY {
            node.insert("rotation".into(), numbers(self.rotation.to_array()));
        }
        if self.scale != DVec3::ONE {
            node.insert("scale".into(), numbers(self.scale.to_array()));
        }
    }
}

/// A glTF metallic-roughness material with the values DESIGN.md maps to our BSDFs.
#[derive(Clone, Debug, PartialEq)]
pub struct Material {
    /// Name in the file.
    pub name: String,
    /// Linear RGB base colour (albedo of a Lambertian surface).
    pub base_color: [f64; 3],
    /// `metallicFactor` (written explicitly: the glTF default is 1).
    pub metallic: f64,
    /// `roughnessFactor` (written explicitly: the glTF default is 1).
    pub roughness: f64,
    /// Emitted radiance in W/sr/m², front face only; written as
    /// emissiveFactor (max component 1) × KHR_materials_emissive_strength.
    pub emission: [f64; 3],
    /// glTF `doubleSided`.
    pub double_sided: bool,
    /// A smooth dielectric (glass), written as KHR_materials_transmission 1
    /// with KHR_materials_ior, and KHR_materials_volume for a solid (none
    /// for a thin wall).
    pub glass: Option<Glass>,
    /// glTF `alphaMode` (with `alphaCutoff` for MASK) and the alpha of
    /// `baseColorFactor`.
    pub alpha: Alpha,
    /// The material's textures.
    pub textures: MaterialTextures,
}

/// How a material's alpha covers it (glTF `alphaMode`).
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum AlphaMode {
    /// Fully opaque (the default; not written).
    Opaque,
    /// Cut out where alpha < `cutoff` (`alphaCutoff`, written unless 0.5).
    Mask {
        /// `alphaCutoff`.
        cutoff: f64,
    },
    /// Blended (stochastic opacity in a ray tracer).
    Blend,
}

/// A material's alpha: its mode and `baseColorFactor`'s fourth component.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Alpha {
    /// `alphaMode`.
    pub mode: AlphaMode,
    /// `baseColorFactor[3]`.
    pub factor: f64,
}

impl Default for Alpha {
    fn default() -> Self {
        Self {
            mode: AlphaMode::Opaque,
            factor: 1.0,
        }
    }
}

/// The textures a material reads (glTF `textureInfo`s).
#[derive(Clone, Debug, Default, PartialEq)]
pub struct MaterialTextures {
    /// `baseColorTexture` (sRGB colour, alpha in its fourth channel).
    pub base_color: Option<TextureRef>,
    /// `metallicRoughnessTexture` (G roughness, B metallic).
    pub metallic_roughness: Option<TextureRef>,
    /// `normalTexture` and its `scale`.
    pub normal: Option<(TextureRef, f64)>,
    /// `emissiveTexture` (sRGB colour).
    pub emissive: Option<TextureRef>,
}

/// A reference to a texture (glTF `textureInfo`): which texture, which
/// TEXCOORD_n, and an optional `KHR_texture_transform`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct TextureRef {
    /// The texture.
    pub texture: TextureId,
    /// `texCoord`.
    pub tex_coord: u32,
    /// `KHR_texture_transform`, if any.
    pub transform: Option<TextureTransform>,
}

impl TextureRef {
    /// Texture `texture` at TEXCOORD_0, untransformed.
    pub fn new(texture: TextureId) -> Self {
        Self {
            texture,
            tex_coord: 0,
            transform: None,
        }
    }
}

/// A `KHR_texture_transform`: `uv' = offset + rotate(rotation) · scale · uv`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct TextureTransform {
    /// `offset`.
    pub offset: [f64; 2],
    /// `rotation` (radians).
    pub rotation: f64,
    /// `scale`.
    pub scale: [f64; 2],
    /// The extension's `texCoord` override, if any.
    pub tex_coord: Option<u32>,
}

impl TextureRef {
    fn to_json(self, extra: Option<(&str, f64)>) -> Value {
        let mut m = Map::new();
        m.insert("index".into(), json!(self.texture.0));
        if self.tex_coord != 0 {
            m.insert("texCoord".into(), json!(self.tex_coord));
        }
        if let Some((key, value)) = extra {
            m.insert(key.into(), num(value));
        }
        if let Some(t) = self.transform {
            let mut e = Map::new();
            e.insert("offset".into(), numbers(t.offset));
            e.insert("rotation".into(), num(t.rotation));
            e.insert("scale".into(), numbers(t.scale));
            if let Some(n) = t.tex_coord {
                e.insert("texCoord".into(), json!(n));
            }
            m.insert("extensions".into(), json!({ TEXTURE_TRANSFORM: Value::Object(e) }));
        }
        Value::Object(m)
    }
}

/// An 8-bit image (grey, grey-alpha, RGB or RGBA), embedded as PNG.
#[derive(Clone, Debug, PartialEq)]
pub struct Image {
    /// Name in the file.
    pub name: String,
    /// Width in pixels.
    pub width: u32,
    /// Height in pixels.
    pub height: u32,
    /// Channels per pixel: 1, 2, 3 or 4.
    pub channels: u8,
    /// Samples, row-major from the top, `channels` per pixel.
    pub pixels: Vec<u8>,
}

impl Image {
    /// An RGBA image of `pixels` (row-major from the top).
    pub fn rgba(name: &str, width: u32, height: u32, pixels: Vec<[u8; 4]>) -> Self {
        assert_eq!(pixels.len(), (width * height) as usize, "one pixel per texel");
        Self {
            name: name.into(),
            width,
            height,
            channels: 4,
            pixels: pixels.into_iter().flatten().collect(),
        }
    }

    /// The PNG file's bytes (deterministic: no time stamp or text chunks).
    pub fn png(&self) -> Vec<u8> {
        use png::{BitDepth, ColorType, Encoder};
        assert_eq!(
            self.pixels.len(),
            (self.width * self.height) as usize * self.channels as usize
        );
        let mut out = Vec::new();
        let mut encoder = Encoder::new(&mut out, self.width, self.height);
        encoder.set_color(match self.channels {
            1 => ColorType::Grayscale,
            2 => ColorType::GrayscaleAlpha,
            3 => ColorType::Rgb,
            4 => ColorType::Rgba,
            n => panic!("an image has 1 to 4 channels, not {n}"),
        });
        encoder.set_depth(BitDepth::Eight);
        let mut writer = encoder.write_header().expect("PNG encoding into memory cannot fail");
        writer
            .write_image_data(&self.pixels)
            .expect("the pixel count was checked");
        writer.finish().expect("PNG encoding into memory cannot fail");
        out
    }
}

/// glTF sampler filter and wrap enums.
pub mod sampler {
    /// `NEAREST` (mag and min filter).
    pub const NEAREST: u32 = 9728;
    /// `LINEAR` (mag and min filter).
    pub const LINEAR: u32 = 9729;
    /// `NEAREST_MIPMAP_NEAREST` (min filter).
    pub const NEAREST_MIPMAP_NEAREST: u32 = 9984;
    /// `LINEAR_MIPMAP_NEAREST` (min filter).
    pub const LINEAR_MIPMAP_NEAREST: u32 = 9985;
    /// `NEAREST_MIPMAP_LINEAR` (min filter).
    pub const NEAREST_MIPMAP_LINEAR: u32 = 9986;
    /// `LINEAR_MIPMAP_LINEAR` (min filter).
    pub const LINEAR_MIPMAP_LINEAR: u32 = 9987;
    /// `CLAMP_TO_EDGE` (wrap).
    pub const CLAMP_TO_EDGE: u32 = 33071;
    /// `MIRRORED_REPEAT` (wrap).
    pub const MIRRORED_REPEAT: u32 = 33648;
    /// `REPEAT` (wrap, the default).
    pub const REPEAT: u32 = 10497;
}

/// A glTF sampler: filters (absent: the renderer's choice) and wrap modes.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Sampler {
    /// `magFilter`.
    pub mag_filter: Option<u32>,
    /// `minFilter`.
    pub min_filter: Option<u32>,
    /// `wrapS`.
    pub wrap_s: u32,
    /// `wrapT`.
    pub wrap_t: u32,
}

impl Default for Sampler {
    fn default() -> Self {
        Self {
            mag_filter: None,
            min_filter: None,
            wrap_s: sampler::REPEAT,
            wrap_t: sampler::REPEAT,
        }
    }
}

impl Sampler {
    fn to_json(self) -> Value {
        let mut m = Map::new();
        if let Some(f) = self.mag_filter {
            m.insert("magFilter".into(), json!(f));
        }
        if let Some(f) = self.min_filter {
            m.insert("minFilter".into(), json!(f));
        }
        m.insert("wrapS".into(), json!(self.wrap_s));
        m.insert("wrapT".into(), json!(self.wrap_t));
        Value::Object(m)
    }
}

/// Index of an image added to a [`GltfBuilder`].
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct ImageId(usize);

/// Index of a sampler added to a [`GltfBuilder`].
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct SamplerId(usize);

/// Index of a texture added to a [`GltfBuilder`].
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct TextureId(usize);

/// The dielectric of a glass [`Material`].
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Glass {
    /// Index of refraction (KHR_materials_ior).
    pub ior: f64,
    /// KHR_materials_volume `thicknessFactor` in metres (a hint for
    /// rasterisers; ray tracers use the geometry) of a solid; `None`: a
    /// thin wall (no volume extension), its transmission tinted by the
    /// base colour.
    pub thickness: Option<f64>,
}

impl Material {
    /// A Lambertian surface of albedo `albedo` (metallic 0, roughness 1).
    pub fn lambertian(name: &str, albedo: [f64; 3]) -> Self {
        Self {
            name: name.into(),
            base_color: albedo,
            metallic: 0.0,
            roughness: 1.0,
            emission: [0.0; 3],
            double_sided: true,
            glass: None,
            alpha: Alpha::default(),
            textures: MaterialTextures::default(),
        }
    }

    /// A glTF metallic-roughness surface of base colour `base_color` (the
    /// GGX BSDF; metallic 1 is a metal of F0 = `base_color`, metallic 0 a
    /// dielectric coat over a diffuse base).
    pub fn glossy(name: &str, base_color: [f64; 3], metallic: f64, roughness: f64) -> Self {
        assert!((0.0..=1.0).contains(&metallic) && (0.0..=1.0).contains(&roughness));
        Self {
            metallic,
            roughness,
            ..Self::lambertian(name, base_color)
        }
    }

    /// Clear smooth glass of index `ior` (metallic 0, roughness 0,
    /// transmission 1), a solid whose volume is `thickness` metres thick
    /// (KHR_materials_volume's `thicknessFactor`, a hint for rasterisers).
    pub fn glass(name: &str, ior: f64, thickness: f64) -> Self {
        assert!(ior >= 1.0 && thickness > 0.0);
        Self {
            roughness: 0.0,
            glass: Some(Glass {
                ior,
                thickness: Some(thickness),
            }),
            // The volume extension is for closed, one-sided meshes.
            double_sided: false,
            ..Self::lambertian(name, [1.0; 3])
        }
    }

    /// A smooth thin wall of index `ior` (a window pane as one surface:
    /// transmission 1 without KHR_materials_volume), its transmission
    /// tinted by `tint` (the base colour).
    pub fn thin_glass(name: &str, ior: f64, tint: [f64; 3]) -> Self {
        assert!(ior >= 1.0);
        Self {
            roughness: 0.0,
            glass: Some(Glass { ior, thickness: None }),
            ..Self::lambertian(name, tint)
        }
    }

    /// A black, one-sided Lambertian emitter of radiance `radiance` (W/sr/m²).
    pub fn emitter(name: &str, radiance: [f64; 3]) -> Self {
        Self {
            emission: radiance,
            double_sided: false,
            ..Self::lambertian(name, [0.0; 3])
        }
    }

    /// `(emissiveFactor, emissiveStrength)` with the factor's max component ≤ 1.
    fn emissive_parts(&self) -> ([f64; 3], f64) {
        let peak = self.emission.iter().copied().fold(0.0, f64::max);
        if peak <= 1.0 {
            (self.emission, 1.0)
        } else {
            (self.emission.map(|c| c / peak), peak)
        }
    }

    fn to_json(&self) -> Value {
        let [r, g, b] = self.base_color;
        let mut m = Map::new();
        m.insert("name".into(), json!(self.name));
        m.insert("doubleSided".into(), json!(self.double_sided));
        let mut pbr = Map::new();
        pbr.insert("baseColorFactor".into(), numbers([r, g, b, self.alpha.factor]));
        pbr.insert("metallicFactor".into(), num(self.metallic));
        pbr.insert("roughnessFactor".into(), num(self.roughness));
        let t = &self.textures;
        if let Some(info) = t.base_color {
            pbr.insert("baseColorTexture".into(), info.to_json(None));
        }
        if let Some(info) = t.metallic_roughness {
            pbr.insert("metallicRoughnessTexture".into(), info.to_json(None));
        }
        m.insert("pbrMetallicRoughness".into(), Value::Object(pbr));
        if let Some((info, scale)) = t.normal {
            m.insert("normalTexture".into(), info.to_json(Some(("scale", scale))));
        }
        if let Some(info) = t.emissive {
            m.insert("emissiveTexture".into(), info.to_json(None));
        }
        match self.alpha.mode {
            AlphaMode::Opaque => {}
            AlphaMode::Mask { cutoff } => {
                m.insert("alphaMode".into(), json!("MASK"));
                if cutoff != 0.5 {
                    m.insert("alphaCutoff".into(), num(cutoff));
                }
            }
            AlphaMode::Blend => {
                m.insert("alphaMode".into(), json!("BLEND"));
            }
        }
        let (factor, strength) = self.emissive_parts();
        if factor != [0.0; 3] {
            m.insert("emissiveFactor".into(), numbers(factor));
        }
        let mut extensions = Map::new();
        if strength != 1.0 {
            extensions.insert(EMISSIVE_STRENGTH.into(), json!({ "emissiveStrength": num(strength) }));
        }
        if let Some(glass) = self.glass {
            extensions.insert(TRANSMISSION.into(), json!({ "transmissionFactor": 1.0 }));
            extensions.insert(IOR.into(), json!({ "ior": num(glass.ior) }));
            if let Some(thickness) = glass.thickness {
                extensions.insert(VOLUME.into(), json!({ "thicknessFactor": num(thickness) }));
            }
        }
        if !extensions.is_empty() {
            m.insert("extensions".into(), Value::Object(extensions));
        }
        Value::Object(m)
    }

    /// The texture references of this material.
    fn texture_refs(&self) -> impl Iterator<Item = TextureRef> + '_ {
        let t = &self.textures;
        [t.base_color, t.metallic_roughness, t.normal.map(|(r, _)| r), t.emissive]
            .into_iter()
            .flatten()
    }
}

const EMISSIVE_STRENGTH: &str = "KHR_materials_emissive_strength";
const TEXTURE_TRANSFORM: &str = "KHR_texture_transform";
const LIGHTS_PUNCTUAL: &str = "KHR_lights_punctual";
const TRANSMISSION: &str = "KHR_materials_transmission";
const IOR: &str = "KHR_materials_ior";
const VOLUME: &str = "KHR_materials_volume";

/// A perspective camera (glTF `cameras[]`, type "perspective").
#[derive(Clone, Debug, PartialEq)]
pub struct Camera {
    /// Name in the file.
    pub name: String,
    /// Vertical field of view, radians.
    pub yfov: f64,
    /// Width / height.
    pub aspect_ratio: f64,
    /// Near clip distance, metres.
    pub znear: f64,
    /// Far clip distance, metres.
    pub zfar: f64,
}

impl Camera {
    /// A perspective camera with `znear` 0.01 m and `zfar` 100 m.
    pub fn perspective(name: &str, yfov: f64, aspect_ratio: f64) -> Self {
        Self {
            name: name.into(),
            yfov,
            aspect_ratio,
            znear: 0.01,
            zfar: 100.0,
        }
    }

    fn to_json(&self) -> Value {
        json!({
            "name": self.name,
            "type": "perspective",
            "perspective": {
                "yfov": num(self.yfov),
                "aspectRatio": num(self.aspect_ratio),
                "znear": num(self.znear),
                "zfar": num(self.zfar),
            },
        })
    }
}

/// The kind of a KHR_lights_punctual light.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum LightKind {
    /// Omnidirectional point light; intensity in W/sr.
    Point,
    /// Spot light; intensity in W/sr, cone half-angles in radians.
    Spot {
        /// Full intensity inside this half-angle.
        inner_cone_angle: f64,
        /// Zero intensity outside this half-angle.
        outer_cone_angle: f64,
    },
    /// Directional light along local −Z; intensity = irradiance in W/m².
    Directional,
}

/// A KHR_lights_punctual light (it shines down its node's local −Z).
#[derive(Clone, Debug, PartialEq)]
pub struct Light {
    /// Name in the file.
    pub name: String,
    /// Kind and cone.
    pub kind: LightKind,
    /// Linear RGB colour multiplying `intensity`.
    pub color: [f64; 3],
    /// W/sr (point, spot) or W/m² (directional).
    pub intensity: f64,
}

impl Light {
    /// A white spot light of `intensity` W/sr.
    pub fn spot(name: &str, intensity: f64, inner_cone_angle: f64, outer_cone_angle: f64) -> Self {
        assert!(0.0 <= inner_cone_angle && inner_cone_angle < outer_cone_angle);
        assert!(outer_cone_angle <= std::f64::consts::FRAC_PI_2);
        Self {
            name: name.into(),
            kind: LightKind::Spot {
                inner_cone_angle,
                outer_cone_angle,
            },
            color: [1.0; 3],
            intensity,
        }
    }

    /// A white point light of `intensity` W/sr.
    pub fn point(name: &str, intensity: f64) -> Self {
        assert!(intensity >= 0.0);
        Self {
            name: name.into(),
            kind: LightKind::Point,
            color: [1.0; 3],
            intensity,
        }
    }

    /// A white directional light (the sun) of irradiance `irradiance` W/m²
    /// on a surface facing it; it shines down its node's local −Z.
    pub fn directional(name: &str, irradiance: f64) -> Self {
        assert!(irradiance >= 0.0);
        Self {
            name: name.into(),
            kind: LightKind::Directional,
            color: [1.0; 3],
            intensity: irradiance,
        }
    }

    fn to_json(&self) -> Value {
        let mut m = Map::new();
        m.insert("name".into(), json!(self.name));
        m.insert("color".into(), numbers(self.color));
        m.insert("intensity".into(), num(self.intensity));
        let kind = match self.kind {
            LightKind::Point => "point",
            LightKind::Directional => "directional",
            LightKind::Spot {
                inner_cone_angle,
                outer_cone_angle,
            } => {
                m.insert(
                    "spot".into(),
                    json!({
                        "innerConeAngle": num(inner_cone_angle),
                        "outerConeAngle": num(outer_cone_angle),
                    }),
                );
                "spot"
            }
        };
        m.insert("type".into(), json!(kind));
        Value::Object(m)
    }
}

/// Index of a material added to a [`GltfBuilder`].
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct MaterialId(usize);

/// What a node carries.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
enum NodeContent {
    Mesh(usize),
    Camera(usize),
    Light(usize),
}

#[derive(Clone, Debug)]
struct Node {
    name: String,
    transform: Transform,
    content: NodeContent,
}

#[derive(Clone, Debug)]
struct Mesh {
    name: String,
    data: MeshData,
    /// TEXCOORD_0, TEXCOORD_1, … (one coordinate per position each).
    uv_sets: Vec<Vec<Vec2>>,
    material: MaterialId,
}

/// Collects one glTF scene and serialises it (see the module doc).
#[derive(Clone, Debug)]
pub struct GltfBuilder {
    name: String,
    description: String,
    materials: Vec<Material>,
    images: Vec<Image>,
    samplers: Vec<Sampler>,
    /// (image, sampler) of each texture.
    textures: Vec<(ImageId, SamplerId)>,
    meshes: Vec<Mesh>,
    cameras: Vec<Camera>,
    lights: Vec<Light>,
    nodes: Vec<Node>,
}

/// What [`GltfBuilder::write`] wrote.
#[derive(Clone, Debug)]
pub struct Written {
    /// The `.gltf` file.
    pub gltf: PathBuf,
    /// The `.bin` buffer beside it.
    pub bin: PathBuf,
}

impl GltfBuilder {
    /// An empty scene; `description` goes into the scene's `extras`.
    pub fn new(name: &str, description: &str) -> Self {
        Self {
            name: name.into(),
            description: description.into(),
            materials: Vec::new(),
            images: Vec::new(),
            samplers: Vec::new(),
            textures: Vec::new(),
            meshes: Vec::new(),
            cameras: Vec::new(),
            lights: Vec::new(),
            nodes: Vec::new(),
        }
    }

    /// The scene's name.
    pub fn name(&self) -> &str {
        &self.name
    }

    /// Adds a material for meshes to use.
    pub fn add_material(&mut self, material: Material) -> MaterialId {
        self.materials.push(material);
        MaterialId(self.materials.len() - 1)
    }

    /// Adds a mesh of one material and a node named `name` placing it.
    pub fn add_object(&mut self, name: &str, data: MeshData, material: MaterialId, transform: Transform) {
        self.add_textured_object(name, (data, Vec::new()), material, transform);
    }

    /// [`GltfBuilder::add_object`] of a mesh with texture-coordinate sets
    /// (TEXCOORD_0, TEXCOORD_1, …; one coordinate per position each).
    pub fn add_textured_object(
        &mut self,
        name: &str,
        (data, uv_sets): (MeshData, Vec<Vec<Vec2>>),
        material: MaterialId,
        transform: Transform,
    ) {
        assert!(material.0 < self.materials.len());
        assert_eq!(data.positions.len(), data.normals.len());
        assert!(!data.indices.is_empty() && data.indices.len().is_multiple_of(3));
        assert!(data.indices.iter().all(|&i| (i as usize) < data.positions.len()));
        assert!(uv_sets.iter().all(|uv| uv.len() == data.positions.len()));
        self.meshes.push(Mesh {
            name: name.into(),
            data,
            uv_sets,
            material,
        });
        self.push_node(name, transform, NodeContent::Mesh(self.meshes.len() - 1));
    }

    /// Adds an image (embedded in the buffer as PNG).
    pub fn add_image(&mut self, image: Image) -> ImageId {
        self.images.push(image);
        ImageId(self.images.len() - 1)
    }

    /// Adds a sampler.
    pub fn add_sampler(&mut self, sampler: Sampler) -> SamplerId {
        self.samplers.push(sampler);
        SamplerId(self.samplers.len() - 1)
    }

    /// Adds a texture: `image` read through `sampler`.
    pub fn add_texture(&mut self, image: ImageId, sampler: SamplerId) -> TextureId {
        assert!(image.0 < self.images.len() && sampler.0 < self.samplers.len());
        self.textures.push((image, sampler));
        TextureId(self.textures.len() - 1)
    }

    /// Adds a camera and its node. The first camera is the one renderers use.
    pub fn add_camera(&mut self, camera: Camera, transform: Transform) {
        let name = camera.name.clone();
        self.cameras.push(camera);
        self.push_node(&name, transform, NodeContent::Camera(self.cameras.len() - 1));
    }

    /// Adds a punctual light and its node.
    pub fn add_light(&mut self, light: Light, transform: Transform) {
        let name = light.name.clone();
        self.lights.push(light);
        self.push_node(&name, transform, NodeContent::Light(self.lights.len() - 1));
    }

    fn push_node(&mut self, name: &str, transform: Transform, content: NodeContent) {
        self.nodes.push(Node {
            name: name.into(),
            transform,
            content,
        });
    }

    /// Total number of triangles over all mesh nodes.
    pub fn triangle_count(&self) -> usize {
        self.meshes.iter().map(|m| m.data.triangle_count()).sum()
    }

    /// The meshes with their node transforms and materials (for tests).
    #[cfg(test)]
    pub fn objects(&self) -> impl Iterator<Item = (&str, &MeshData, &Material, &Transform)> {
        self.nodes.iter().filter_map(|n| match n.content {
            NodeContent::Mesh(i) => {
                let mesh = &self.meshes[i];
                Some((
                    n.name.as_str(),
                    &mesh.data,
                    &self.materials[mesh.material.0],
                    &n.transform,
                ))
            }
            _ => None,
        })
    }

    /// The lights with their node transforms (for tests).
    #[cfg(test)]
    pub fn lights(&self) -> impl Iterator<Item = (&Light, &Transform)> {
        self.nodes.iter().filter_map(|n| match n.content {
            NodeContent::Light(i) => Some((&self.lights[i], &n.transform)),
            _ => None,
        })
    }

    /// The cameras with their node transforms (for tests).
    #[cfg(test)]
    pub fn cameras(&self) -> impl Iterator<Item = (&Camera, &Transform)> {
        self.nodes.iter().filter_map(|n| match n.content {
            NodeContent::Camera(i) => Some((&self.cameras[i], &n.transform)),
            _ => None,
        })
    }

    /// The glTF JSON text (referring to its buffer as `bin_uri`) and the
    /// buffer's bytes.
    pub fn encode(&self, bin_uri: &str) -> (String, Vec<u8>) {
        let mut bin = Vec::new();
        let (meshes, accessors, mut views) = self.encode_meshes(&mut bin);
        let images = self.encode_images(&mut bin, &mut views);
        let nodes = self.encode_nodes();

        let mut root = Map::new();
        root.insert(
            "asset".into(),
            json!({ "version": "2.0", "generator": "secondlight xtask (cargo xtask scenes)" }),
        );
        root.insert("scene".into(), json!(0));
        root.insert(
            "scenes".into(),
            json!([{
                "name": self.name,
                "nodes": (0..nodes.len()).collect::<Vec<_>>(),
                "extras": {
                    "description": self.description,
                    "triangle_count": self.triangle_count(),
                },
            }]),
        );
        root.insert("nodes".into(), Value::Array(nodes));
        root.insert("meshes".into(), Value::Array(meshes));
        root.insert(
            "materials".into(),
            self.materials.iter().map(Material::to_json).collect(),
        );
        if !self.cameras.is_empty() {
            root.insert("cameras".into(), self.cameras.iter().map(Camera::to_json).collect());
        }
        if !self.images.is_empty() {
            root.insert("images".into(), Value::Array(images));
            root.insert("samplers".into(), self.samplers.iter().map(|s| s.to_json()).collect());
            let textures = self
                .textures
                .iter()
                .map(|(i, s)| json!({ "source": i.0, "sampler": s.0 }));
            root.insert("textures".into(), textures.collect());
        }
        root.insert("accessors".into(), Value::Array(accessors));
        root.insert("bufferViews".into(), Value::Array(views));
        root.insert("buffers".into(), json!([{ "byteLength": bin.len(), "uri": bin_uri }]));

        let mut extensions_used = Vec::new();
        if !self.lights.is_empty() {
            extensions_used.push(LIGHTS_PUNCTUAL);
            root.insert(
                "extensions".into(),
                json!({ LIGHTS_PUNCTUAL: {
                    "lights": self.lights.iter().map(Light::to_json).collect::<Vec<_>>(),
                } }),
            );
        }
        if self.materials.iter().any(|m| m.emissive_parts().1 != 1.0) {
            extensions_used.push(EMISSIVE_STRENGTH);
        }
        if self.materials.iter().any(|m| m.glass.is_some()) {
            extensions_used.extend([TRANSMISSION, IOR]);
        }
        if self
            .materials
            .iter()
            .any(|m| m.glass.is_some_and(|g| g.thickness.is_some()))
        {
            extensions_used.push(VOLUME);
        }
        let refs = || self.materials.iter().flat_map(Material::texture_refs);
        assert!(
            refs().all(|r| r.texture.0 < self.textures.len()),
            "a material refers to a texture not added"
        );
        if refs().any(|r| r.transform.is_some()) {
            extensions_used.push(TEXTURE_TRANSFORM);
        }
        if !extensions_used.is_empty() {
            root.insert("extensionsUsed".into(), json!(extensions_used));
        }

        let mut text = serde_json::to_string_pretty(&Value::Object(root)).expect("a JSON value always serialises");
        text.push('\n');
        (text, bin)
    }

    /// The meshes, their accessors and bufferViews, with the data appended
    /// to `bin`.
    fn encode_meshes(&self, bin: &mut Vec<u8>) -> (Vec<Value>, Vec<Value>, Vec<Value>) {
        let mut views = Vec::new();
        let mut accessors = Vec::new();
        // Appends `bytes` as a bufferView and returns its index.
        let mut push_view = |bin: &mut Vec<u8>, bytes: Vec<u8>, target: u32| {
            debug_assert!(bin.len().is_multiple_of(4), "views stay 4-byte aligned");
            views.push(json!({
                "buffer": 0,
                "byteOffset": bin.len(),
                "byteLength": bytes.len(),
                "target": target,
            }));
            bin.extend_from_slice(&bytes);
            views.len() - 1
        };

        let mut meshes = Vec::new();
        for mesh in &self.meshes {
            let d = &mesh.data;
            let view = push_view(bin, vec3_bytes(&d.positions), ARRAY_BUFFER);
            let min = d.positions.iter().fold(Vec3::INFINITY, |a, p| a.min(*p));
            let max = d.positions.iter().fold(Vec3::NEG_INFINITY, |a, p| a.max(*p));
            accessors.push(json!({
                "bufferView": view,
                "componentType": FLOAT,
                "count": d.positions.len(),
                "type": "VEC3",
                "min": numbers(min.to_array().map(f64::from)),
                "max": numbers(max.to_array().map(f64::from)),
            }));
            let view = push_view(bin, vec3_bytes(&d.normals), ARRAY_BUFFER);
            accessors.push(json!({
                "bufferView": view,
                "componentType": FLOAT,
                "count": d.normals.len(),
                "type": "VEC3",
            }));
            let index_bytes = d.indices.iter().flat_map(|i| i.to_le_bytes()).collect();
            let view = push_view(bin, index_bytes, ELEMENT_ARRAY_BUFFER);
            accessors.push(json!({
                "bufferView": view,
                "componentType": UNSIGNED_INT,
                "count": d.indices.len(),
                "type": "SCALAR",
            }));
            let first = accessors.len() - 3;
            let mut attributes = Map::new();
            attributes.insert("POSITION".into(), json!(first));
            attributes.insert("NORMAL".into(), json!(first + 1));
            for (n, uv) in mesh.uv_sets.iter().enumerate() {
                let bytes = uv
                    .iter()
                    .flat_map(|v| v.to_array())
                    .flat_map(f32::to_le_bytes)
                    .collect();
                let view = push_view(bin, bytes, ARRAY_BUFFER);
                accessors.push(json!({
                    "bufferView": view,
                    "componentType": FLOAT,
                    "count": uv.len(),
                    "type": "VEC2",
                }));
                attributes.insert(format!("TEXCOORD_{n}"), json!(accessors.len() - 1));
            }
            meshes.push(json!({
                "name": mesh.name,
                "primitives": [{
                    "attributes": Value::Object(attributes),
                    "indices": first + 2,
                    "material": mesh.material.0,
                    "mode": TRIANGLES,
                }],
            }));
        }
        (meshes, accessors, views)
    }

    /// The images as PNG in bufferViews appended to `bin` and `views`.
    fn encode_images(&self, bin: &mut Vec<u8>, views: &mut Vec<Value>) -> Vec<Value> {
        self.images
            .iter()
            .map(|image| {
                let png = image.png();
                views.push(json!({ "buffer": 0, "byteOffset": bin.len(), "byteLength": png.len() }));
                bin.extend_from_slice(&png);
                // The next view starts 4-byte aligned.
                bin.resize(bin.len().next_multiple_of(4), 0);
                json!({ "name": image.name, "bufferView": views.len() - 1, "mimeType": "image/png" })
            })
            .collect()
    }

    /// The nodes, each with its transform and content.
    fn encode_nodes(&self) -> Vec<Value> {
        self.nodes
            .iter()
            .map(|n| {
                let mut m = Map::new();
                m.insert("name".into(), json!(n.name));
                n.transform.write_to(&mut m);
                match n.content {
                    NodeContent::Mesh(i) => {
                        m.insert("mesh".into(), json!(i));
                    }
                    NodeContent::Camera(i) => {
                        m.insert("camera".into(), json!(i));
                    }
                    NodeContent::Light(i) => {
                        m.insert("extensions".into(), json!({ LIGHTS_PUNCTUAL: { "light": i } }));
                    }
                }
                Value::Object(m)
            })
            .collect()
    }

    /// Writes `dir/NAME.gltf` and `dir/NAME.bin`, creating `dir` if needed.
    pub fn write(&self, dir: &Path) -> io::Result<Written> {
        fs::create_dir_all(dir)?;
        let bin_name = format!("{}.bin", self.name);
        let (text, bin) = self.encode(&bin_name);
        let written = Written {
            gltf: dir.join(format!("{}.gltf", self.name)),
            bin: dir.join(bin_name),
        };
        fs::write(&written.gltf, text)?;
        fs::write(&written.bin, bin)?;
        Ok(written)
    }
}

/// A binary glTF (.glb): the JSON chunk (space-padded) and the BIN chunk
/// (zero-padded) in the GLB 2 container. `json` must not name a buffer URI
/// for buffer 0 (the BIN chunk is that buffer).
pub fn glb(json: &str, bin: &[u8]) -> Vec<u8> {
    glb_chunks(json.as_bytes(), Some(bin))
}

/// [`glb`] of raw JSON bytes — which an importer's tests may break on
/// purpose — with the BIN chunk left out when `bin` is `None`.
pub fn glb_chunks(json: &[u8], bin: Option<&[u8]>) -> Vec<u8> {
    let mut chunks = Vec::new();
    let mut chunk = |kind: &[u8; 4], data: &[u8], pad: u8| {
        let mut data = data.to_vec();
        data.resize(data.len().next_multiple_of(4), pad);
        chunks.extend((data.len() as u32).to_le_bytes());
        chunks.extend(kind);
        chunks.extend(data);
    };
    chunk(b"JSON", json, b' ');
    if let Some(bin) = bin {
        chunk(b"BIN\0", bin, 0);
    }
    let mut out = Vec::with_capacity(12 + chunks.len());
    out.extend(b"glTF");
    out.extend(2u32.to_le_bytes());
    out.extend((12 + chunks.len() as u32).to_le_bytes());
    out.extend(chunks);
    out
}

/// Standard base64 with padding (RFC 4648), as glTF `data:` URIs use.
pub fn base64(bytes: &[u8]) -> String {
    const ALPHABET: &[u8; 64] = b"ABCDEFGHIJKLMNOPQRSTUVWXYZabcdefghijklmnopqrstuvwxyz0123456789+/";
    let mut out = String::with_capacity(bytes.len().div_ceil(3) * 4);
    for chunk in bytes.chunks(3) {
        let b = [chunk[0], *chunk.get(1).unwrap_or(&0), *chunk.get(2).unwrap_or(&0)];
        let n = (b[0] as u32) << 16 | (b[1] as u32) << 8 | b[2] as u32;
        for k in 0..4 {
            if k <= chunk.len() {
                out.push(ALPHABET[(n >> (18 - 6 * k) & 63) as usize] as char);
            } else {
                out.push('=');
            }
        }
    }
    out
}

/// A JSON number, with −0 written as 0.
fn num(x: f64) -> Value {
    assert!(x.is_finite(), "non-finite number {x} in a glTF file");
    json!(x + 0.0)
}

/// A JSON array of numbers.
fn numbers<const N: usize>(xs: [f64; N]) -> Value {
    Value::Array(xs.into_iter().map(num).collect())
}

/// Little-endian f32 triples.
fn vec3_bytes(vs: &[Vec3]) -> Vec<u8> {
    vs.iter()
        .flat_map(|v| v.to_array())
        .flat_map(f32::to_le_bytes)
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::mesh::Facing;

    fn sample() -> GltfBuilder {
        let mut b = GltfBuilder::new("sample", "a test scene");
        let white = b.add_material(Material::lambertian("white", [0.5; 3]));
        let lamp = b.add_material(Material::emitter("lamp", [15.0, 7.5, 0.0]));
        b.add_object(
            "room",
            MeshData::aabb(Vec3::ZERO, Vec3::ONE, Facing::Inward),
            white,
            Transform::IDENTITY,
        );
        b.add_object(
            "panel",
            MeshData::rect(Vec3::new(0.5, 0.99, 0.5), 0.1 * Vec3::X, 0.1 * Vec3::Z),
            lamp,
            Transform::IDENTITY,
        );
        b.add_light(
            Light::spot("spot", 10.0, 0.2, 0.25),
            Transform::aim(DVec3::splat(0.5), DVec3::Y),
        );
        b.add_camera(
            Camera::perspective("camera", 1.0, 1.0),
            Transform::look_at(DVec3::splat(0.5), DVec3::ZERO, DVec3::Y),
        );
        b
    }

    #[test]
    fn encoding_is_deterministic() {
        assert_eq!(sample().encode("x.bin"), sample().encode("x.bin"));
    }

    #[test]
    fn emission_splits_into_unit_factor_and_strength() {
        let (text, bin) = sample().encode("x.bin");
        let v: Value = serde_json::from_str(&text).unwrap();
        let lamp = &v["materials"][1];
        assert_eq!(lamp["emissiveFactor"], json!([1.0, 0.5, 0.0]));
        assert_eq!(lamp["extensions"][EMISSIVE_STRENGTH]["emissiveStrength"], json!(15.0));
        assert!(v["materials"][0].get("emissiveFactor").is_none());
        assert_eq!(v["extensionsUsed"], json!([LIGHTS_PUNCTUAL, EMISSIVE_STRENGTH]));
        assert_eq!(v["buffers"][0]["byteLength"], json!(bin.len()));
        // 6 + 1 faces × (4 positions + 4 normals) × 12 bytes + 6 indices × 4 bytes.
        assert_eq!(bin.len(), 7 * (2 * 4 * 12 + 6 * 4));
    }

    /// A textured material's JSON: every texture info where glTF puts it,
    /// the transform as the extension (listed as used), the alpha mode,
    /// TEXCOORD_1 on the mesh, and the image a PNG in the buffer that
    /// decodes to the pixels given; a file without textures has no images.
    #[test]
    fn textures_images_and_samplers_are_written() {
        let mut b = sample();
        let pixels = vec![[255, 0, 0, 255], [0, 255, 0, 128], [0, 0, 255, 0], [9, 9, 9, 9]];
        let image = b.add_image(Image::rgba("img", 2, 2, pixels.clone()));
        let s = b.add_sampler(Sampler {
            mag_filter: Some(sampler::NEAREST),
            min_filter: Some(sampler::LINEAR_MIPMAP_LINEAR),
            wrap_s: sampler::CLAMP_TO_EDGE,
            ..Sampler::default()
        });
        let t = b.add_texture(image, s);
        let transform = TextureTransform {
            offset: [0.5, 0.0],
            rotation: 0.25,
            scale: [2.0, 2.0],
            tex_coord: Some(1),
        };
        let mut m = Material::lambertian("textured", [1.0; 3]);
        m.alpha = Alpha {
            mode: AlphaMode::Mask { cutoff: 0.25 },
            factor: 0.5,
        };
        m.textures = MaterialTextures {
            base_color: Some(TextureRef {
                transform: Some(transform),
                ..TextureRef::new(t)
            }),
            metallic_roughness: Some(TextureRef::new(t)),
            normal: Some((TextureRef::new(t), 0.5)),
            emissive: Some(TextureRef {
                tex_coord: 1,
                ..TextureRef::new(t)
            }),
        };
        let m = b.add_material(m);
        let quad = MeshData::rect(Vec3::ZERO, Vec3::X, Vec3::Y);
        b.add_textured_object(
            "quad",
            (quad, vec![vec![Vec2::ZERO; 4], vec![Vec2::ONE; 4]]),
            m,
            Transform::IDENTITY,
        );
        let (text, bin) = b.encode("x.bin");
        let v: Value = serde_json::from_str(&text).unwrap();
        let mat = &v["materials"][2];
        let pbr = &mat["pbrMetallicRoughness"];
        assert_eq!(pbr["baseColorFactor"][3], json!(0.5));
        assert_eq!(
            pbr["baseColorTexture"]["extensions"][TEXTURE_TRANSFORM]["texCoord"],
            json!(1)
        );
        assert_eq!(
            pbr["baseColorTexture"]["extensions"][TEXTURE_TRANSFORM]["rotation"],
            json!(0.25)
        );
        assert_eq!(pbr["metallicRoughnessTexture"], json!({ "index": 0 }));
        assert_eq!(mat["normalTexture"], json!({ "index": 0, "scale": 0.5 }));
        assert_eq!(mat["emissiveTexture"], json!({ "index": 0, "texCoord": 1 }));
        assert_eq!((&mat["alphaMode"], &mat["alphaCutoff"]), (&json!("MASK"), &json!(0.25)));
        assert_eq!(
            v["samplers"][0],
            json!({ "magFilter": 9728, "minFilter": 9987, "wrapS": 33071, "wrapT": 10497 })
        );
        assert_eq!(v["textures"][0], json!({ "source": 0, "sampler": 0 }));
        assert!(
            v["extensionsUsed"]
                .as_array()
                .unwrap()
                .contains(&json!(TEXTURE_TRANSFORM))
        );
        let attributes = &v["meshes"][2]["primitives"][0]["attributes"];
        assert_eq!(
            v["accessors"][attributes["TEXCOORD_1"].as_u64().unwrap() as usize]["type"],
            json!("VEC2")
        );
        let view = &v["bufferViews"][v["images"][0]["bufferView"].as_u64().unwrap() as usize];
        let (start, len) = (
            view["byteOffset"].as_u64().unwrap() as usize,
            view["byteLength"].as_u64().unwrap() as usize,
        );
        let decoder = png::Decoder::new(std::io::Cursor::new(&bin[start..start + len]));
        let mut reader = decoder.read_info().unwrap();
        let mut decoded = vec![0; reader.output_buffer_size().unwrap()];
        reader.next_frame(&mut decoded).unwrap();
        assert_eq!(decoded, pixels.concat());
        assert_eq!(v["buffers"][0]["byteLength"], json!(bin.len()));
        let (plain, _) = sample().encode("x.bin");
        assert!(!plain.contains("images") && !plain.contains("TEXCOORD"));
    }

    #[test]
    fn aim_and_look_at_point_local_minus_z() {
        let up = Transform::aim(DVec3::ZERO, DVec3::Y);
        assert!(up.forward().abs_diff_eq(DVec3::Y, 1e-12));
        let eye = DVec3::new(1.0, 2.0, 3.0);
        let cam = Transform::look_at(eye, DVec3::new(-1.0, 1.0, 0.0), DVec3::Y);
        let want = (DVec3::new(-1.0, 1.0, 0.0) - eye).normalize();
        assert!(cam.forward().abs_diff_eq(want, 1e-12));
        let cam_up = cam.rotation * DVec3::Y;
        assert!(cam_up.y > 0.0 && cam_up.dot(want).abs() < 1e-12);
        let level = Transform::look_at(DVec3::ZERO, DVec3::NEG_Z, DVec3::Y);
        assert!(level.rotation.abs_diff_eq(DQuat::IDENTITY, 1e-15));
    }
}
