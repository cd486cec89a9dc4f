//! Scale invariance: the spotlight room scaled by s (lights ×s² in
//! intensity) renders the same image.

use crate::*;

/// A copy of `scene` with every length multiplied by `s` and point and
/// spot intensities by `s²` (so irradiance, hence the image, is unchanged).
fn scaled(scene: &Scene, s: f32) -> Scene {
    let mut mesh = scene.mesh().clone();
    for p in &mut mesh.positions {
        *p *= s;
    }
    let lights = scene
        .lights
        .iter()
        .filter_map(|l| match l.clone() {
            Light::Point { position, intensity } => Some(Light::Point {
                position: position * s,
                intensity: intensity * s * s,
            }),
            Light::Spot {
                position,
                direction,
                intensity,
                vers_outer,
                falloff_scale,
            } => Some(Light::Spot {
                position: position * s,
                direction,
                intensity: intensity * s * s,
                vers_outer,
                falloff_scale,
            }),
            Light::Area { .. } => None, // rebuilt from the emissive materials
            other => Some(other),
        })
        .collect();
    let mut camera = scene.camera;
    camera.position *= s;
    SceneBuilder {
        mesh,
        vertex_colors: scene.vertex_colors.clone(),
        materials: scene.materials.clone(),
        textures: scene.textures.iter().map(|t| (**t).clone()).collect(),
        alpha_textures: scene.alpha_textures.to_vec(),
        lights,
        camera: Some(camera),
        notes: Vec::new(),
    }
    .build(4.0 / 3.0)
}

#[test]
fn spotlight_room_is_scale_invariant() {
    let root = workspace_root();
    let scene = sl_render::load_scene(&root.join("scenes/spotlight-room.gltf"), 4, 3).unwrap();
    let (w, h, spp) = (64, 48, 8);
    let base = path_trace(&scene, w, h, spp, 2, 8);
    assert!(mean(&base) > 0.0);
    for s in [1e-3f32, 1e3] {
        let film = path_trace(&scaled(&scene, s), w, h, spp, 2, 8);
        let e = sl_render::image_error(&film, &base);
        assert!(e.relmse < 1e-3, "scale {s}: relMSE {}", e.relmse);
    }
}
