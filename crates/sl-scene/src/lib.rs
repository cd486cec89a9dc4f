//! sl-scene: what is rendered — geometry, materials (BSDFs), lights and
//! their sampling, the camera — and glTF 2.0 import into it.
//!
//! A [`Scene`] is plain data that integrators read; it knows nothing of
//! photons, integrators or images. Import sits behind the default cargo
//! feature `gltf`: without it a user builds scenes in code with
//! [`SceneBuilder`] and pulls in neither gltf nor image.
//!
//! Conventions (DESIGN.md): metres; linear RGB; point/spot intensity in
//! W/sr, directional irradiance in W/m², emission as radiance in W/sr/m²
//! from the front face; glTF metallic-roughness as the spec's Appendix B
//! BSDF (GGX, [`MetallicRoughness`]) where rough, the mirror or smooth
//! dielectric where smooth or transmissive (a volume), the thin wall
//! ([`ThinDielectric`], KHR_materials_transmission's partial and rough
//! transmission) for transmission without a volume, Lambertian for
//! metallic 0 and roughness 1; a note says where a material is
//! approximated.
//!
//! ```
//! use glam::Vec3;
//! use sl_geometry::TriangleMesh;
//! use sl_scene::{Light, Material, SceneBuilder};
//!
//! // A unit floor quad facing up, lit by a point light 1 m above it.
//! let mesh = TriangleMesh::from_triangles(
//!     vec![Vec3::new(-1.0, 0.0, -1.0), Vec3::new(1.0, 0.0, -1.0), Vec3::new(1.0, 0.0, 1.0), Vec3::new(-1.0, 0.0, 1.0)],
//!     vec![[0, 2, 1], [0, 3, 2]],
//!     vec![0, 0],
//! );
//! let scene = SceneBuilder {
//!     mesh,
//!     materials: vec![Material::lambertian("floor", Vec3::splat(0.5))],
//!     lights: vec![Light::Point { position: Vec3::Y, intensity: Vec3::splat(10.0) }],
//!     ..Default::default()
//! }
//! .build(1.0);
//! assert_eq!(scene.summary().triangles, 2);
//! let sample = scene.lights[0].sample_li(Vec3::ZERO, glam::Vec2::ZERO).unwrap();
//! assert!((sample.li.x - 10.0).abs() < 1e-5); // I / d² with d = 1 m
//! ```

mod alpha;
mod bsdf;
mod camera;
mod environment;
#[cfg(feature = "gltf")]
mod gltf_import;
mod light;
mod material;
mod metallic_roughness;
mod microfacet;
mod normal_map;
mod rough_dielectric;
mod scene;
mod spectrum;
mod texture;
mod thin_dielectric;

pub use alpha::{Alpha, AlphaMode};
pub use bsdf::{Bsdf, BsdfSample, MAX_PASS_THROUGH, TransportMode, fresnel_dielectric, reflect};
pub use camera::{Camera, PrimaryRays};
pub use environment::EnvironmentMap;
#[cfg(feature = "gltf")]
pub use gltf_import::{ImportOptions, load_gltf, percent_decode};
pub use light::{EmissionSample, Light, LightSample, LightSampler, ShadowTarget, spot_falloff};
pub use material::{Material, MaterialKind};
pub use metallic_roughness::{MetallicRoughness, fresnel_schlick};
pub use microfacet::{ALPHA_MIN, TrowbridgeReitz};
pub use normal_map::{NormalTexture, adjoint_correction, keep_reflection_above, mapped_normal, shading_cosine_ratio};
pub use rough_dielectric::RoughDielectric;
pub use scene::{Scene, SceneBuilder, SceneSummary};
pub use spectrum::{linear_to_srgb, luminance, srgb_to_linear};
pub use texture::{Filter, MipFilter, Texel, Texture, TextureInfo, Wrap};
pub use thin_dielectric::ThinDielectric;

/// A scene that cannot be loaded: which file, and what is wrong with it
/// (the message says where in the file and how to fix it).
#[derive(Debug, thiserror::Error)]
#[error("{}: {message}", file.display())]
pub struct SceneError {
    /// The file that failed.
    pub file: std::path::PathBuf,
    /// One paragraph: the problem, where it is, the fix.
    pub message: String,
}
