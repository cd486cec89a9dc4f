//! What a camera ray sees, for the auxiliary images (AOVs) a denoiser or a
//! compositor reads beside the beauty image: the albedo and shading normal
//! at the first non-specular hit, and the distance to the first hit.
//!
//! The conventions are Intel Open Image Denoise's for its `albedo` and
//! `normal` inputs: through mirrors and glass the features are those of the
//! surface seen through the specular chain (the albedo times the chain's
//! throughput), the normal is world-space, unit length, facing the ray, and
//! a ray that hits nothing diffuse has albedo and normal 0.

use glam::Vec3;
use sl_geometry::sampling::RandomStream;
use sl_geometry::{Ray, spawn_ray};
use sl_scene::{Bsdf, Scene, TransportMode};

/// The features of one camera ray.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct SurfaceFeatures {
    /// Distance from the camera to the first surface, any kind (`None`: the
    /// ray escapes).
    pub depth: Option<f32>,
    /// Reflectance at the first diffuse hit times the specular chain's
    /// throughput before it, in [0, 1]; 0 where no diffuse surface is seen.
    pub albedo: Vec3,
    /// Shading normal at the first diffuse hit, facing the ray; 0 where none.
    pub normal: Vec3,
}

/// Follows `ray` through at most `max_depth` specular bounces to its first
/// diffuse hit. A smooth dielectric picks reflection or refraction by
/// Fresnel (one `rng` draw per bounce), so the pixel mean is the
/// Fresnel-weighted blend, as in the beauty image. No Russian roulette:
/// the albedo must stay a reflectance, not a roulette-scaled estimate.
pub fn surface_features(scene: &Scene, ray: &Ray, max_depth: u32, rng: &mut RandomStream) -> SurfaceFeatures {
    let mut features = SurfaceFeatures::default();
    let (mut ray, mut throughput) = (*ray, Vec3::ONE);
    for bounce in 0..=max_depth {
        let Some(hit) = scene.intersect(&ray, f32::INFINITY) else {
            break;
        };
        if bounce == 0 {
            features.depth = Some(hit.t * ray.dir.length());
        }
        let wo = -ray.dir;
        let bsdf = scene.bsdf(&hit);
        if let Bsdf::Lambertian { albedo } = bsdf {
            features.albedo = (throughput * albedo).clamp(Vec3::ZERO, Vec3::ONE);
            let n = hit.n_shading;
            features.normal = if n.dot(wo) < 0.0 { -n } else { n };
            break;
        }
        // Importance mode: the refraction weight carries no 1/η², so the
        // throughput stays a reflectance/transmittance.
        let (u, uc) = (rng.uniform2(), rng.uniform());
        let Some(bs) = bsdf.sample(wo, hit.n_shading, hit.n_geom, u, uc, TransportMode::Importance) else {
            break;
        };
        throughput *= bs.weight;
        ray = spawn_ray(&hit.surface_point(), bs.wi);
    }
    features
}

#[cfg(test)]
mod tests {
    use super::*;
    use sl_geometry::TriangleMesh;
    use sl_scene::{Material, MaterialKind, SceneBuilder};

    /// A floor (albedo 0.25, 0.5, 0.75) at y = 0 and, when `mirror`, a
    /// mirror wall at x = 1 facing −x.
    fn scene(mirror: bool) -> Scene {
        let s = 10.0;
        let mut v = vec![
            Vec3::new(-s, 0.0, -s),
            Vec3::new(s, 0.0, -s),
            Vec3::new(s, 0.0, s),
            Vec3::new(-s, 0.0, s),
        ];
        let mut idx = vec![[0, 2, 1], [0, 3, 2]];
        let mut mat = vec![0, 0];
        if mirror {
            v.extend([
                Vec3::new(1.0, -s, -s),
                Vec3::new(1.0, s, -s),
                Vec3::new(1.0, s, s),
                Vec3::new(1.0, -s, s),
            ]);
            idx.extend([[4, 5, 6], [4, 6, 7]]);
            mat.extend([1, 1]);
        }
        let mirror_material = Material::lambertian("mirror", Vec3::splat(0.8)).with_kind(MaterialKind::Mirror);
        SceneBuilder {
            mesh: TriangleMesh::from_triangles(v, idx, mat),
            materials: vec![
                Material::lambertian("floor", Vec3::new(0.25, 0.5, 0.75)),
                mirror_material,
            ],
            ..Default::default()
        }
        .build(1.0)
    }

    #[test]
    fn a_diffuse_hit_gives_its_albedo_normal_and_distance() {
        let s = scene(false);
        let ray = Ray::new(Vec3::new(0.0, 2.0, 0.0), Vec3::new(0.6, -0.8, 0.0));
        let f = surface_features(&s, &ray, 16, &mut RandomStream::keyed(1, 2, 3));
        assert!((f.depth.unwrap() - 2.5).abs() < 1e-5, "{f:?}");
        assert_eq!(f.albedo, Vec3::new(0.25, 0.5, 0.75));
        assert!((f.normal - Vec3::Y).length() < 1e-6);
        let up = Ray::new(Vec3::new(0.0, 2.0, 0.0), Vec3::Y);
        let f = surface_features(&s, &up, 16, &mut RandomStream::keyed(1, 2, 3));
        assert_eq!(f, SurfaceFeatures::default(), "an escaping ray has no features");
    }

    #[test]
    fn through_a_mirror_the_floor_is_seen_tinted_and_depth_is_the_mirrors() {
        let s = scene(true);
        // From (0, 1, 0) towards the mirror at x = 1, down 1 in 2: the mirror
        // at (1, 0.5, 0), distance √1.25, then the floor at (0, 0, 0) after
        // the reflection.
        let ray = Ray::new(Vec3::new(0.0, 1.0, 0.0), Vec3::new(1.0, -0.5, 0.0).normalize());
        let f = surface_features(&s, &ray, 16, &mut RandomStream::keyed(1, 2, 3));
        assert!((f.depth.unwrap() - 1.25f32.sqrt()).abs() < 1e-5, "{f:?}");
        let want = 0.8 * Vec3::new(0.25, 0.5, 0.75);
        assert!((f.albedo - want).length() < 1e-5, "{f:?}");
        assert!((f.normal - Vec3::Y).length() < 1e-6);
        // No specular bounce allowed: the chain ends at the mirror.
        let f = surface_features(&s, &ray, 0, &mut RandomStream::keyed(1, 2, 3));
        assert_eq!((f.albedo, f.normal), (Vec3::ZERO, Vec3::ZERO));
    }
}
