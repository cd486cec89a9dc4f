//! Material textures end to end (issue 17): a metallic-roughness texture
//! renders each of its regions exactly like the uniform material of its
//! values, and an emissive texture is a light whose power and photons
//! follow the texture, agreeing between the path tracer and photon mapping.

use crate::alpha::sheet;
use crate::photon::check_photon_methods_agree_with_the_path_tracer;
use crate::*;
use sl_photon::{MapKind, TraceSettings, trace_photons};
use sl_scene::{Filter, MaterialKind, Texture, TextureInfo, Wrap};
use std::f32::consts::PI;

/// `floor(1, 0)` with texture coordinates `((x + 1)/2, (z + 1)/2)`.
fn textured_floor() -> TriangleMesh {
    let mut m = floor(1.0, 0);
    m.texcoords = vec![Vec2::ZERO, Vec2::X, Vec2::ONE, Vec2::Y];
    m
}

/// The floor under a point light and a constant sky, seen straight down
/// with image right = +x, so the half x < 0 fills the image's left half.
fn floor_scene(material: Material, textures: Vec<Texture>) -> Scene {
    let mut scene = SceneBuilder {
        mesh: textured_floor(),
        materials: vec![material],
        textures,
        lights: vec![Light::Point {
            position: Vec3::new(0.3, 1.5, 0.2),
            intensity: Vec3::splat(4.0),
        }],
        camera: Some(Camera::look_at(Vec3::new(0.0, 2.0, 0.0), Vec3::ZERO, Vec3::NEG_Z, 0.6)),
        ..Default::default()
    }
    .build(1.0);
    scene.set_environment(Vec3::new(0.5, 0.6, 0.7));
    scene
}

/// A metallic-roughness texture of two texels (nearest): left (x < 0)
/// green 1, blue 0 — roughness 1, metallic 0, the Lambertian — and right
/// green 0, blue 1 — the smooth metal, a mirror. Each half of the image
/// is bit-identical to the floor made uniformly of that half's material:
/// the BSDF per hit is exactly the uniform one (a swapped channel, an
/// sRGB decoding or a lookup at the wrong coordinates breaks it). Rays
/// leaving the floor only meet the sky, so neither half sees the other.
#[test]
fn metallic_roughness_texture_half_rough_half_mirror_renders_each_half_like_the_uniform_material() {
    let base = Vec3::new(0.9, 0.7, 0.5);
    let mut textured = Material::lambertian("half and half", base).with_kind(MaterialKind::MetallicRoughness {
        metallic: 1.0,
        roughness: 1.0,
        ior: 1.5,
        specular: 1.0,
        specular_color: Vec3::ONE,
    });
    textured.metallic_roughness_texture = Some(TextureInfo::new(0));
    let texture = Texture::new(2, 1, vec![Vec3::new(0.0, 1.0, 0.0), Vec3::new(0.0, 0.0, 1.0)])
        .with_wrap(Wrap::ClampToEdge, Wrap::ClampToEdge)
        .with_filter(Filter::Nearest);
    let (w, h, spp) = (32, 32, 16);
    let render = |m: Material, t: Vec<Texture>| path_trace(&floor_scene(m, t), w, h, spp, 3, 5);
    let half = render(textured, vec![texture]);
    let rough = render(Material::lambertian("rough", base), Vec::new());
    let mirror = render(
        Material::lambertian("mirror", base).with_kind(MaterialKind::Mirror),
        Vec::new(),
    );
    assert!(mean(&rough) > 0.0 && mean(&mirror) > 0.0);
    let (mut left, mut right) = (0, 0);
    for y in 0..h {
        // The two columns at the seam (x = 0) are left out.
        for x in (0..w).filter(|&x| x + 1 < w / 2 || x > w / 2) {
            let i = (y * w + x) as usize;
            let uniform = if x < w / 2 { &rough } else { &mirror };
            assert_eq!(half.pixels[i], uniform.pixels[i], "pixel ({x}, {y})");
            *(if x < w / 2 { &mut left } else { &mut right }) += 1;
        }
    }
    assert_eq!((left, right), (15 * 32, 15 * 32));
    // The two uniform images differ: the check above can tell them apart.
    assert_ne!(rough.pixels[0], mirror.pixels[0]);
}

/// Emissive texture texels (linear): red, green, blue and black, tiled
/// once across the lamp (repeat, bilinear: its mean over the lamp is the
/// texel mean, 0.35 per channel).
fn lamp_texture() -> Texture {
    let t = |r, g, b| Vec3::new(r, g, b);
    Texture::new(
        2,
        2,
        vec![t(1.0, 0.2, 0.2), t(0.2, 1.0, 0.2), t(0.2, 0.2, 1.0), t(0.0, 0.0, 0.0)],
    )
}

/// The lamp's emissiveFactor and size: a 0.6 m square.
const LAMP_FACTOR: f32 = 20.0;
const LAMP_HALF: f32 = 0.3;

/// A closed room (walls of albedo 0.6) lit only by a textured emissive
/// quad on its ceiling, facing down.
fn textured_lamp_room(aspect: f32) -> Scene {
    let mut mesh = box_inward(Vec3::new(-1.0, 0.0, -1.0), Vec3::new(1.0, 2.0, 1.0), 0);
    let (s, y) = (LAMP_HALF, 1.95);
    // Facing down, its texture coordinates 0..1 across.
    let lamp = sheet(s, y, 1.0, 1);
    mesh.append(&lamp);
    let mut lamp_material = Material::lambertian("lamp", Vec3::splat(0.2)).with_emission(Vec3::splat(LAMP_FACTOR));
    lamp_material.emissive_texture = Some(TextureInfo::new(0));
    SceneBuilder {
        mesh,
        materials: vec![Material::lambertian("wall", Vec3::splat(0.6)), lamp_material],
        textures: vec![lamp_texture()],
        camera: Some(Camera::look_at(
            Vec3::new(0.0, 0.8, 0.95),
            Vec3::new(0.0, 1.4, -0.5),
            Vec3::Y,
            1.4,
        )),
        ..Default::default()
    }
    .build(aspect)
}

/// The furnace-style check of an emissive-textured quad: its lights'
/// power, and the flux its photons carry to their first hits in the closed
/// room, equal π × area × factor × the texture's mean.
#[test]
fn emissive_textured_quad_emits_the_texture_average_times_area_times_pi() {
    let scene = textured_lamp_room(1.0);
    let area = (2.0 * LAMP_HALF) * (2.0 * LAMP_HALF);
    let expect = (PI * area * LAMP_FACTOR * 0.35) as f64;
    let power: glam::DVec3 = scene.lights.iter().map(|l| l.power(scene.radius()).as_dvec3()).sum();
    assert_eq!(scene.lights.len(), 2, "one light per lamp triangle");
    for c in 0..3 {
        assert!((power[c] - expect).abs() < 2e-3 * expect, "power {power} vs {expect}");
    }
    let traced = trace_photons(
        &scene,
        &TraceSettings {
            emitted: 200_000,
            seed: 4,
            max_depth: 10,
            kind: MapKind::Global,
            pilot: 0,
        },
    );
    assert_eq!(traced.escaped, 0);
    // Photon weights L(y)/mean L vary from 0 to ≈ 3: σ ≈ 0.2 % here.
    for c in 0..3 {
        let rel = (traced.first_hit_flux[c] - expect).abs() / expect;
        assert!(
            rel < 0.01,
            "channel {c}: photons carry {} vs {expect}",
            traced.first_hit_flux[c]
        );
    }
}

/// The path tracer (light sampling of the textured triangles with MIS
/// against BSDF rays that see the texture) and photon mapping (photons
/// weighted by the texture) agree on the textured-lamp room within 2 %
/// of the image mean, split and unsplit.
#[test]
fn photon_methods_agree_with_the_path_tracer_under_an_emissive_texture() {
    check_photon_methods_agree_with_the_path_tracer("textured lamp room", 256, |w, h| {
        textured_lamp_room(w as f32 / h as f32)
    });
}
