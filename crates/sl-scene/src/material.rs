//! Materials as imported: a BSDF kind, its base colour (factor, texture,
//! vertex colours), metallic-roughness and normal textures and emission
//! (factor, texture). [`Scene::bsdf`](crate::Scene::bsdf) resolves one into a
//! [`Bsdf`] at a hit.

use crate::alpha::Alpha;
use crate::bsdf::Bsdf;
use crate::metallic_roughness::MetallicRoughness;
use crate::microfacet::{ALPHA_MIN, TrowbridgeReitz};
use crate::normal_map::NormalTexture;
use crate::rough_dielectric::RoughDielectric;
use crate::texture::TextureInfo;
use crate::thin_dielectric::ThinDielectric;
use glam::Vec3;

/// The BSDF family of a material.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum MaterialKind {
    /// Ideal diffuse.
    Lambertian,
    /// Perfect mirror.
    Mirror,
    /// Smooth glass-like dielectric with index of refraction `ior`.
    Dielectric {
        /// Index of refraction (inside relative to outside).
        ior: f32,
    },
    /// A rough solid dielectric (glTF transmission with a volume and
    /// roughness; [`RoughDielectric`], Walter et al. 2007).
    RoughDielectric {
        /// Index of refraction (inside relative to outside).
        ior: f32,
        /// `roughnessFactor`; `alpha = roughness² ≥ ALPHA_MIN`.
        roughness: f32,
    },
    /// A thin wall (glTF transmission without a volume; [`ThinDielectric`]):
    /// Fresnel reflection over transmission tinted by the base colour and,
    /// where the transmission factor is below 1, a diffuse base.
    ThinDielectric {
        /// `KHR_materials_ior` (1.5 without it).
        ior: f32,
        /// `roughnessFactor` of the reflection and the transmission
        /// (`alpha = roughness²`; a smooth mirror and a straight
        /// pass-through below [`ALPHA_MIN`]).
        roughness: f32,
        /// `transmissionFactor` in (0, 1]: the share under the Fresnel
        /// layer that is transmitted, the rest diffuse.
        transmission: f32,
    },
    /// The glTF metallic-roughness BSDF of a rough surface (GGX lobes over
    /// Lambertian diffuse; [`MetallicRoughness`]), in glTF's parameters.
    MetallicRoughness {
        /// `metallicFactor` in [0, 1].
        metallic: f32,
        /// `roughnessFactor` in [0, 1]; `alpha = roughness²`, raised to
        /// [`ALPHA_MIN`] (the importer notes it where it raises it).
        roughness: f32,
        /// `KHR_materials_ior` (1.5 without it).
        ior: f32,
        /// `KHR_materials_specular` `specularFactor` (1 without it).
        specular: f32,
        /// `KHR_materials_specular` `specularColorFactor` (white without it).
        specular_color: Vec3,
    },
}

impl MaterialKind {
    /// A short name of the kind.
    pub fn name(&self) -> &'static str {
        match self {
            MaterialKind::Lambertian => "lambertian",
            MaterialKind::Mirror => "mirror",
            MaterialKind::Dielectric { .. } => "dielectric",
            MaterialKind::ThinDielectric { .. } => "thin-walled dielectric",
            MaterialKind::RoughDielectric { .. } => "rough dielectric",
            MaterialKind::MetallicRoughness { .. } => "metallic-roughness",
        }
    }

    /// The opaque kind that glTF metallic-roughness factors stand for, the
    /// one rule of the importer and of textured factors per hit: metallic 0
    /// and roughness 1 without the specular extension's tint (specular 1,
    /// white) is Lambertian, metallic 1 with `roughness² < ALPHA_MIN` the
    /// mirror, anything else the GGX BSDF.
    pub fn from_factors(metallic: f32, roughness: f32, ior: f32, specular: f32, specular_color: Vec3) -> Self {
        let exact_specular = specular == 1.0 && specular_color == Vec3::ONE;
        if metallic == 0.0 && roughness == 1.0 && exact_specular {
            MaterialKind::Lambertian
        } else if metallic == 1.0 && roughness * roughness < ALPHA_MIN {
            MaterialKind::Mirror
        } else {
            MaterialKind::MetallicRoughness {
                metallic,
                roughness,
                ior,
                specular,
                specular_color,
            }
        }
    }

    /// The BSDF of this kind for a resolved base colour `color`.
    pub fn bsdf(&self, color: Vec3) -> Bsdf {
        match *self {
            MaterialKind::Lambertian => Bsdf::Lambertian {
                albedo: color.clamp(Vec3::ZERO, Vec3::ONE),
            },
            MaterialKind::Mirror => Bsdf::Mirror {
                reflectance: color.clamp(Vec3::ZERO, Vec3::ONE),
            },
            MaterialKind::Dielectric { ior } => Bsdf::Dielectric { ior },
            MaterialKind::RoughDielectric { ior, roughness } => Bsdf::RoughDielectric(RoughDielectric {
                ior,
                distribution: TrowbridgeReitz {
                    alpha: (roughness * roughness).max(ALPHA_MIN),
                },
            }),
            MaterialKind::ThinDielectric {
                ior,
                roughness,
                transmission,
            } => {
                let alpha = roughness * roughness;
                Bsdf::ThinDielectric(ThinDielectric {
                    ior,
                    tint: color.clamp(Vec3::ZERO, Vec3::ONE),
                    distribution: (alpha >= ALPHA_MIN).then_some(TrowbridgeReitz { alpha }),
                    transmission: transmission.clamp(0.0, 1.0),
                })
            }
            MaterialKind::MetallicRoughness {
                metallic,
                roughness,
                ior,
                specular,
                specular_color,
            } => {
                let f0 = ((ior - 1.0) / (ior + 1.0)).powi(2);
                Bsdf::MetallicRoughness(MetallicRoughness {
                    base_color: color.clamp(Vec3::ZERO, Vec3::ONE),
                    metallic,
                    distribution: TrowbridgeReitz {
                        alpha: (roughness * roughness).max(ALPHA_MIN),
                    },
                    dielectric_f0: (specular_color * f0).min(Vec3::ONE),
                    specular_weight: specular,
                })
            }
        }
    }
}

/// A material of the scene.
#[derive(Clone, Debug, PartialEq)]
pub struct Material {
    /// Name from the file (or generated).
    pub name: String,
    /// BSDF family.
    pub kind: MaterialKind,
    /// Linear base colour factor (albedo or reflectance before textures).
    pub base_color: Vec3,
    /// The base-colour texture (sRGB-decoded, in the scene's textures), if any.
    pub base_color_texture: Option<TextureInfo>,
    /// The metallic-roughness texture (linear, in the scene's textures):
    /// blue × `metallic`, green × `roughness` at each hit. Only a
    /// [`MaterialKind::MetallicRoughness`] material has one.
    pub metallic_roughness_texture: Option<TextureInfo>,
    /// The normal map (linear, in the scene's textures) with its scale:
    /// the shading normal at each hit, in the mesh's tangent frame
    /// ([`Scene::intersect`](crate::Scene::intersect) applies it).
    pub normal_texture: Option<NormalTexture>,
    /// Emitted radiance (W/sr/m²) from the front face: emissiveFactor ×
    /// strength, times the emissive texture where there is one.
    pub emission: Vec3,
    /// The emissive texture (sRGB-decoded, in the scene's textures), if any.
    pub emissive_texture: Option<TextureInfo>,
    /// Alpha coverage (glTF alphaMode), honoured by every ray query.
    pub alpha: Alpha,
    /// Beer–Lambert attenuation coefficient `σ` (per metre, per channel)
    /// of the medium inside a solid dielectric (`KHR_materials_volume`:
    /// `σ = −ln(attenuationColor) / attenuationDistance`); zero: clear.
    /// Light crossing a length `d` of it keeps `exp(−σ d)`
    /// ([`Scene::medium_transmittance`](crate::Scene::medium_transmittance)).
    pub attenuation: Vec3,
    /// Why this material is an approximation of what the file asked for, if it is.
    pub approximation: Option<String>,
}

impl Material {
    /// A plain Lambertian material.
    pub fn lambertian(name: &str, albedo: Vec3) -> Self {
        Self {
            name: name.to_owned(),
            kind: MaterialKind::Lambertian,
            base_color: albedo,
            base_color_texture: None,
            metallic_roughness_texture: None,
            normal_texture: None,
            emission: Vec3::ZERO,
            emissive_texture: None,
            alpha: Alpha::OPAQUE,
            attenuation: Vec3::ZERO,
            approximation: None,
        }
    }

    /// This material with emitted radiance `radiance`.
    pub fn with_emission(mut self, radiance: Vec3) -> Self {
        self.emission = radiance;
        self
    }

    /// This material with BSDF family `kind`.
    pub fn with_kind(mut self, kind: MaterialKind) -> Self {
        self.kind = kind;
        self
    }

    /// This material with the medium attenuation coefficient `sigma` (per metre).
    pub fn with_attenuation(mut self, sigma: Vec3) -> Self {
        self.attenuation = sigma;
        self
    }

    /// True when it emits light.
    pub fn is_emissive(&self) -> bool {
        self.emission.max_element() > 0.0
    }

    /// The BSDF for a resolved base colour `color`.
    pub fn bsdf(&self, color: Vec3) -> Bsdf {
        self.kind.bsdf(color)
    }

    /// The BSDF for base colour `color` and a metallic-roughness texel
    /// `texel` (blue scales metallic, green roughness, as glTF packs them).
    /// The textured factors map to a BSDF by the importer's rule for
    /// uniform ones, so a texel region renders as the uniform material of
    /// its values: metallic 0 and roughness 1 (no specular extension) is
    /// Lambertian, metallic 1 with `roughness² < ALPHA_MIN` the mirror.
    pub fn bsdf_textured(&self, color: Vec3, texel: Vec3) -> Bsdf {
        let MaterialKind::MetallicRoughness {
            metallic,
            roughness,
            ior,
            specular,
            specular_color,
        } = self.kind
        else {
            return self.bsdf(color);
        };
        let metallic = (metallic * texel.z).clamp(0.0, 1.0);
        let roughness = (roughness * texel.y).clamp(0.0, 1.0);
        MaterialKind::from_factors(metallic, roughness, ior, specular, specular_color).bsdf(color)
    }
}
