//! secondlight-tests: end-to-end checks of the whole renderer — scenes
//! whose radiance is known analytically, the independent reference image,
//! scale invariance, determinism, the numerical-stability suite
//! ([`stress`], public so `cargo xtask stress` runs the same cases), the
//! bias table against path-traced references ([`bias`], run in full by
//! `cargo xtask bias`) and
//! regression tests named after the bugs it found. Helpers here build the test scenes;
//! the tests are in the `#[cfg(test)]` modules.

use glam::{Vec2, Vec3};
use sl_gather::{PathTracer, RayCounts};
use sl_geometry::TriangleMesh;
use sl_render::Film;
use sl_render::film::{PixelStreams, Sampler, render_tiles};
use sl_scene::{Camera, Light, Material, Scene, SceneBuilder};
use std::path::PathBuf;

#[cfg(test)]
mod alpha;
#[cfg(test)]
mod analytic;
#[cfg(test)]
mod cache;
#[cfg(test)]
mod converge;
#[cfg(test)]
mod determinism;
#[cfg(test)]
mod environment;
#[cfg(test)]
mod example;
#[cfg(test)]
mod normal_map;
#[cfg(test)]
mod photon;
#[cfg(test)]
mod reference;
#[cfg(test)]
mod regress;
#[cfg(test)]
mod regression;
#[cfg(test)]
mod scale;
#[cfg(test)]
mod textures;
#[cfg(test)]
mod tidy;
#[cfg(test)]
mod transmission;

pub mod bias;
pub mod stress;

/// The workspace root (for scenes/ and tests/references/).
pub fn workspace_root() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
        .parent()
        .expect("tests/ sits in the workspace")
        .to_path_buf()
}

/// The six faces of an axis-aligned box as 12 triangles, wound so their
/// front faces point inwards.
pub fn box_inward(min: Vec3, max: Vec3, material: u32) -> TriangleMesh {
    let c = |i: u32| {
        Vec3::new(
            if i & 1 == 0 { min.x } else { max.x },
            if i & 2 == 0 { min.y } else { max.y },
            if i & 4 == 0 { min.z } else { max.z },
        )
    };
    let positions: Vec<Vec3> = (0..8).map(c).collect();
    // Quads listed counter-clockwise seen from inside.
    let quads = [
        [0, 1, 3, 2],
        [4, 6, 7, 5],
        [0, 4, 5, 1],
        [2, 3, 7, 6],
        [0, 2, 6, 4],
        [1, 5, 7, 3],
    ];
    let mut indices = Vec::new();
    for q in quads {
        indices.push([q[0], q[1], q[2]]);
        indices.push([q[0], q[2], q[3]]);
    }
    let n = indices.len();
    TriangleMesh::from_triangles(positions, indices, vec![material; n])
}

/// A tessellated sphere of radius `r` at `c`, outward winding.
pub fn sphere(c: Vec3, r: f32, n: u32, material: u32) -> TriangleMesh {
    let mut positions = Vec::new();
    let mut normals = Vec::new();
    for i in 0..=n {
        for j in 0..=2 * n {
            let th = std::f32::consts::PI * i as f32 / n as f32;
            let ph = std::f32::consts::PI * j as f32 / n as f32;
            let d = Vec3::new(th.sin() * ph.cos(), th.cos(), th.sin() * ph.sin());
            positions.push(c + d * r);
            normals.push(d);
        }
    }
    let w = 2 * n + 1;
    let mut indices = Vec::new();
    for i in 0..n {
        for j in 0..2 * n {
            let a = i * w + j;
            indices.push([a, a + 1, a + w]);
            indices.push([a + 1, a + w + 1, a + w]);
        }
    }
    let k = indices.len();
    let mut m = TriangleMesh::from_triangles(positions, indices, vec![material; k]);
    m.normals = normals;
    m
}

/// Renders a scene with the path tracer.
pub fn path_trace(scene: &Scene, width: u32, height: u32, spp: u32, seed: u64, max_depth: u32) -> Film {
    let tracer = PathTracer { max_depth };
    let (film, _, nonfinite) = render_tiles::<RayCounts, _>(
        width,
        height,
        spp,
        PixelStreams {
            seed,
            sampler: Sampler::Independent,
        },
        |p: Vec2, rng, counts| {
            let ray = scene.camera.generate_ray(p, width, height);
            tracer.li(scene, &ray, rng, counts)
        },
        &|| {},
    );
    assert_eq!(nonfinite, 0, "non-finite samples");
    film
}

/// The furnace: a closed box whose walls all have albedo `rho` and emit
/// `le`, seen from its centre. Radiance is `le / (1 − rho)` everywhere.
pub fn furnace(rho: f32, le: f32) -> Scene {
    furnace_around(rho, le, &TriangleMesh::default())
}

/// [`furnace`] with `inside` (of the walls' material: it emits and
/// reflects alike, so the radiance is still `le / (1 − rho)` everywhere)
/// in the box `[−1, 1]³`, clear of the camera at (0.1, 0.05, 0.2).
pub fn furnace_around(rho: f32, le: f32, inside: &TriangleMesh) -> Scene {
    let mut mesh = box_inward(Vec3::splat(-1.0), Vec3::splat(1.0), 0);
    mesh.append(inside);
    SceneBuilder {
        mesh,
        materials: vec![Material::lambertian("wall", Vec3::splat(rho)).with_emission(Vec3::splat(le))],
        camera: Some(Camera::look_at(
            Vec3::new(0.1, 0.05, 0.2),
            Vec3::new(0.3, -0.2, -1.0),
            Vec3::Y,
            1.5,
        )),
        ..Default::default()
    }
    .build(1.0)
}

/// The square `[-s, s]²` of the plane y = 0 as two triangles facing +y.
pub fn floor(s: f32, material: u32) -> TriangleMesh {
    TriangleMesh::from_triangles(
        vec![
            Vec3::new(-s, 0.0, -s),
            Vec3::new(s, 0.0, -s),
            Vec3::new(s, 0.0, s),
            Vec3::new(-s, 0.0, s),
        ],
        vec![[0, 2, 1], [0, 3, 2]],
        vec![material; 2],
    )
}

/// A large Lambertian floor (y = 0, albedo `rho`) under a point light of
/// intensity `intensity` at height `height`, with a camera looking down.
pub fn point_over_plane(rho: f32, intensity: f32, height: f32, camera: Camera) -> Scene {
    let mesh = floor(1000.0, 0);
    SceneBuilder {
        mesh,
        materials: vec![Material::lambertian("floor", Vec3::splat(rho))],
        lights: vec![Light::Point {
            position: Vec3::new(0.0, height, 0.0),
            intensity: Vec3::splat(intensity),
        }],
        camera: Some(camera),
        ..Default::default()
    }
    .build(1.0)
}

/// Mean of all pixels and channels.
pub fn mean(film: &Film) -> f64 {
    film.pixels.iter().map(|p| (p.x + p.y + p.z) as f64).sum::<f64>() / (3 * film.pixels.len()) as f64
}
