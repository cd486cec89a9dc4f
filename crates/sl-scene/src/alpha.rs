//! Alpha coverage (glTF `alphaMode`): MASK cuts a surface out where its
//! alpha is below the cutoff, BLEND makes it stochastically opaque with
//! probability alpha. Both act as the BVH's [`AnyHit`] filter, so every
//! ray query — camera, shadow, gather, explicit and photon rays — sees the
//! same holes.
//!
//! BLEND as stochastic opacity is unbiased coverage: a ray meeting the
//! surface stops with probability α and passes with 1 − α, so expected
//! transport is α × surface + (1 − α) × what lies behind. The coin is a
//! hash of the ray's bits and the triangle, not a random stream: queries
//! stay pure functions, so renders are bit-identical at any thread count.

use crate::material::Material;
use crate::texture::{Texture, TextureInfo};
use sl_geometry::{AnyHit, Ray, TriangleHit, TriangleMesh};
use std::sync::Arc;

/// How a material's alpha (baseColorFactor.a × baseColorTexture.a) is used.
#[derive(Clone, Copy, Debug, PartialEq, Default)]
pub enum AlphaMode {
    /// Alpha ignored: fully opaque (glTF default).
    #[default]
    Opaque,
    /// Opaque where alpha ≥ `cutoff`, absent elsewhere.
    Mask {
        /// glTF `alphaCutoff` (default 0.5).
        cutoff: f32,
    },
    /// Opaque with probability alpha (stochastic transparency).
    Blend,
}

/// A material's alpha: its mode, factor and coverage texture.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Alpha {
    /// How alpha is used.
    pub mode: AlphaMode,
    /// baseColorFactor's alpha.
    pub factor: f32,
    /// The base-colour texture's alpha channel (in the builder's
    /// `alpha_textures`), read as the base colour is, if any.
    pub texture: Option<TextureInfo>,
}

impl Default for Alpha {
    fn default() -> Self {
        Self::OPAQUE
    }
}

impl Alpha {
    /// Fully opaque.
    pub const OPAQUE: Self = Self {
        mode: AlphaMode::Opaque,
        factor: 1.0,
        texture: None,
    };

    /// True when some ray may pass through a surface of this alpha: the
    /// mode is not opaque and the coverage is not 1 everywhere.
    pub fn can_pass(&self) -> bool {
        match self.mode {
            AlphaMode::Opaque => false,
            AlphaMode::Mask { cutoff } => self.texture.is_some() || self.factor < cutoff,
            AlphaMode::Blend => self.texture.is_some() || self.factor < 1.0,
        }
    }
}

/// The any-hit filter of a scene: per material its [`Alpha`], and the
/// alpha textures they read.
pub(crate) struct AlphaFilter {
    alphas: Vec<Alpha>,
    textures: Arc<[Texture<f32>]>,
}

impl AlphaFilter {
    /// The filter for `materials`, or `None` when no material lets a ray pass.
    pub(crate) fn new(materials: &[Material], textures: Arc<[Texture<f32>]>) -> Option<Self> {
        let alphas: Vec<Alpha> = materials.iter().map(|m| m.alpha).collect();
        alphas.iter().any(Alpha::can_pass).then_some(Self { alphas, textures })
    }

    fn alpha(&self, mesh: &TriangleMesh, triangle: u32, hit: &TriangleHit) -> (AlphaMode, f32) {
        let a = &self.alphas[mesh.material_ids[triangle as usize] as usize];
        let coverage = match a.texture {
            Some(t) => {
                let uv = mesh.texcoord_in(t.tex_coord, triangle, [hit.b0, hit.b1, hit.b2]);
                self.textures[t.texture].eval(t.uv(uv))
            }
            None => 1.0,
        };
        (a.mode, a.factor * coverage)
    }
}

impl AnyHit for AlphaFilter {
    fn filters(&self, mesh: &TriangleMesh, triangle: u32) -> bool {
        self.alphas
            .get(mesh.material_ids[triangle as usize] as usize)
            .is_some_and(Alpha::can_pass)
    }

    fn accept(&self, mesh: &TriangleMesh, ray: &Ray, triangle: u32, hit: &TriangleHit) -> bool {
        match self.alpha(mesh, triangle, hit) {
            (AlphaMode::Opaque, _) => true,
            (AlphaMode::Mask { cutoff }, alpha) => alpha >= cutoff,
            (AlphaMode::Blend, alpha) => opacity_coin(ray, triangle) < alpha,
        }
    }
}

/// A uniform number in [0, 1) that is a pure function of the ray and the
/// triangle: the coin of stochastic opacity.
fn opacity_coin(ray: &Ray, triangle: u32) -> f32 {
    let words = [
        ray.origin.x.to_bits(),
        ray.origin.y.to_bits(),
        ray.origin.z.to_bits(),
        ray.dir.x.to_bits(),
        ray.dir.y.to_bits(),
        ray.dir.z.to_bits(),
        triangle,
    ];
    let mut h = 0x9e37_79b9_7f4a_7c15u64;
    for w in words {
        h = mix64(h ^ w as u64);
    }
    (h >> 40) as f32 * (1.0 / (1u64 << 24) as f32)
}

/// splitmix64's finaliser: every input bit flips each output bit with
/// probability about ½.
fn mix64(mut z: u64) -> u64 {
    z = z.wrapping_add(0x9e37_79b9_7f4a_7c15);
    z = (z ^ (z >> 30)).wrapping_mul(0xbf58_476d_1ce4_e5b9);
    z = (z ^ (z >> 27)).wrapping_mul(0x94d0_49bb_1331_11eb);
    z ^ (z >> 31)
}

#[cfg(test)]
mod tests {
    use super::*;
    use glam::{Vec2, Vec3};

    fn quad(material: u32) -> TriangleMesh {
        let mut m = TriangleMesh::from_triangles(
            vec![Vec3::ZERO, Vec3::X, Vec3::new(1.0, 1.0, 0.0), Vec3::Y],
            vec![[0, 1, 2], [0, 2, 3]],
            vec![material; 2],
        );
        m.texcoords = vec![Vec2::ZERO, Vec2::X, Vec2::ONE, Vec2::Y];
        m
    }

    fn material(alpha: Alpha) -> Material {
        let mut m = Material::lambertian("m", Vec3::ONE);
        m.alpha = alpha;
        m
    }

    /// The coin is uniform: its mean and its share below ¼ over many rays.
    #[test]
    fn opacity_coin_is_uniform() {
        let n = 100_000;
        let (mut sum, mut below) = (0.0f64, 0usize);
        for i in 0..n {
            let ray = Ray::new(Vec3::new(i as f32 * 1e-3, 0.5, -1.0), Vec3::new(0.0, 0.1, 1.0));
            let c = opacity_coin(&ray, 7);
            assert!((0.0..1.0).contains(&c));
            sum += c as f64;
            below += usize::from(c < 0.25);
        }
        // σ of the mean is 1/√(12n) ≈ 0.0009; of the share √(3/16/n) ≈ 0.0014.
        assert!((sum / n as f64 - 0.5).abs() < 0.005, "mean {}", sum / n as f64);
        assert!((below as f64 / n as f64 - 0.25).abs() < 0.007);
    }

    #[test]
    fn mask_cuts_by_texture_alpha_and_blend_passes_a_share() {
        // Left half of the texture transparent (alpha 0), right half opaque.
        let tex = Texture::new(2, 1, vec![0.0, 1.0]).with_wrap(crate::Wrap::ClampToEdge, crate::Wrap::ClampToEdge);
        let mask = Alpha {
            mode: AlphaMode::Mask { cutoff: 0.5 },
            factor: 1.0,
            texture: Some(TextureInfo::new(0)),
        };
        let blend = Alpha {
            mode: AlphaMode::Blend,
            factor: 0.3,
            texture: None,
        };
        let f = AlphaFilter::new(
            &[material(mask), material(blend), material(Alpha::OPAQUE)],
            vec![tex].into(),
        )
        .unwrap();
        let ray = Ray::new(Vec3::ZERO, Vec3::Z);
        let at = |u: f32| TriangleHit {
            t: 1.0,
            b0: 1.0 - u,
            b1: u,
            b2: 0.0,
        };
        let m = quad(0);
        assert!(f.filters(&m, 0));
        assert!(!f.accept(&m, &ray, 0, &at(0.1)));
        assert!(f.accept(&m, &ray, 0, &at(0.9)));
        assert!(!f.filters(&quad(2), 0), "opaque triangles are not filtered");
        let m = quad(1);
        let n = 20_000;
        let stopped = (0..n)
            .filter(|&i| f.accept(&m, &Ray::new(Vec3::new(i as f32, 0.0, 0.0), Vec3::Z), 0, &at(0.5)))
            .count();
        // σ = √(0.3 · 0.7 / n) ≈ 0.0032.
        assert!((stopped as f64 / n as f64 - 0.3).abs() < 0.015, "{stopped}");
        assert!(
            AlphaFilter::new(&[material(Alpha::OPAQUE)], Vec::new().into()).is_none(),
            "no filter when nothing passes"
        );
    }
}
