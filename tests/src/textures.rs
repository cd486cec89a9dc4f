//! Material textures end to end (issue 17): a metallic-roughness texture
//! renders each of its regions exactly like the uniform material of its
//! values, and an emissive texture is a light whose power and photons
//! follow the texture, agreeing between the path tracer and photon mapping.

use crate::alpha::sheet;
use crate::photon::check_photon_methods_agree_with_the_path_tracer;
use crate::*;
use sl_photon::{MapKind, TraceSettings, trace_photons};
use sl_scene::{Filter, MaterialKind, MipFilter, Texture, TextureInfo, Wrap};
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

/// A hot spot of emission: an 8 × 8 nearest-filtered texture, dim (0.2)
/// but for one texel of 60 — ≈ 90 % of the light from 1/64 of the area.
fn hot_spot_texture() -> Texture {
    let mut texels = vec![Vec3::splat(0.2); 64];
    texels[5 * 8 + 2] = Vec3::new(60.0, 50.0, 40.0);
    Texture::new(8, 8, texels).with_filter(Filter::Nearest)
}

/// A floor (albedo 0.5) under a 0.8 m square lamp facing down, emissive
/// through the hot-spot texture, seen at an angle from below the lamp.
fn hot_spot_lamp_floor() -> Scene {
    let mut mesh = floor(1.5, 0);
    mesh.append(&sheet(0.4, 1.0, 1.0, 1));
    let mut lamp = Material::lambertian("lamp", Vec3::splat(0.2)).with_emission(Vec3::ONE);
    lamp.emissive_texture = Some(TextureInfo::new(0));
    SceneBuilder {
        mesh,
        materials: vec![Material::lambertian("floor", Vec3::splat(0.5)), lamp],
        textures: vec![hot_spot_texture()],
        camera: Some(Camera::look_at(Vec3::new(0.0, 0.8, 2.2), Vec3::ZERO, Vec3::Y, 1.0)),
        ..Default::default()
    }
    .build(1.0)
}

/// The same scene with its textured lights sampled uniformly in area
/// (the baseline luminance sampling is measured against).
fn sampled_uniformly(mut scene: Scene) -> Scene {
    for light in &mut scene.lights {
        if let Light::Area { texture: Some(t), .. } = light {
            *t = std::sync::Arc::new(t.as_ref().clone().sampled_uniformly());
        }
    }
    scene
}

/// The mean of an image's mean over 16 renders of 16 spp (seeds `seed`,
/// `seed + 1`, …) and its standard error.
fn image_mean_with_error(scene: &Scene, (w, h, depth): (u32, u32, u32), seed: u64) -> (f64, f64) {
    let means: Vec<f64> = (0..16)
        .map(|k| mean(&path_trace(scene, w, h, 16, seed + k, depth)))
        .collect();
    let m = means.iter().sum::<f64>() / 16.0;
    let var = means.iter().map(|x| (x - m) * (x - m)).sum::<f64>() / 15.0;
    (m, (var / 16.0).sqrt())
}

/// Issue 17, emissive sampling by texel luminance: the floor under the
/// hot-spot lamp, path traced at 4 spp, is at least 5× closer (relMSE)
/// to a 256-spp reference with light samples placed by the texture's
/// luminance than placed uniformly over the lamp's area, and the two
/// samplers' image means over 256 spp agree within 4 standard errors
/// (each measured from 16 renders of 16 spp). Measured: see the report
/// line the test prints (`--nocapture`).
#[test]
fn luminance_sampled_emissive_texture_beats_uniform_area_sampling() {
    let by_luminance = hot_spot_lamp_floor();
    let uniform = sampled_uniformly(hot_spot_lamp_floor());
    assert_ne!(by_luminance.lights[0], uniform.lights[0], "the baseline differs");
    let (w, h, depth) = (48, 48, 3);
    let (m, sm) = image_mean_with_error(&by_luminance, (w, h, depth), 100);
    let (mu, su) = image_mean_with_error(&uniform, (w, h, depth), 200);
    let sigma = (sm * sm + su * su).sqrt();
    assert!(
        m > 0.0 && (m - mu).abs() < 4.0 * sigma,
        "means: by luminance {m} ± {sm}, uniform {mu} ± {su}"
    );
    let reference = path_trace(&by_luminance, w, h, 256, 1, depth);
    let error = |scene: &Scene| sl_render::image_error(&path_trace(scene, w, h, 4, 3, depth), &reference).relmse;
    let (e_luminance, e_uniform) = (error(&by_luminance), error(&uniform));
    eprintln!(
        "hot-spot lamp, 4 spp: relMSE {e_luminance:.3e} by luminance, {e_uniform:.3e} uniform ({:.1}×); \
         image means {m:.5} ± {sm:.5} and {mu:.5} ± {su:.5}",
        e_uniform / e_luminance
    );
    assert!(
        e_uniform > 5.0 * e_luminance,
        "relMSE at 4 spp: by luminance {e_luminance}, uniform {e_uniform}"
    );
}

/// A 100 m floor checkered 0.1 / 0.9 at 160 texels a metre (an 8 × 8
/// texel checker repeated), lit straight down by a directional light of
/// 1 W/m²: a Lambertian point there sends exactly albedo/π, so an image
/// pixel differs from another only through the texture.
fn checker_floor(camera: Camera, mip: MipFilter) -> Scene {
    let mut mesh = floor(50.0, 0);
    let k = 2000.0;
    mesh.texcoords = vec![Vec2::ZERO, Vec2::new(k, 0.0), Vec2::splat(k), Vec2::new(0.0, k)];
    let checker = (0..64).map(|i| Vec3::splat(if (i % 8 + i / 8) % 2 == 0 { 0.1 } else { 0.9 }));
    let texture = Texture::new(8, 8, checker.collect()).with_min_filter(Filter::Linear, mip);
    let mut material = Material::lambertian("checker", Vec3::ONE);
    material.base_color_texture = Some(TextureInfo::new(0));
    SceneBuilder {
        mesh,
        materials: vec![material],
        textures: vec![texture],
        lights: vec![Light::Directional {
            direction: Vec3::NEG_Y,
            irradiance: Vec3::ONE,
        }],
        camera: Some(camera),
        ..Default::default()
    }
    .build(1.0)
}

/// The relative standard deviation and the mean of an image's pixels
/// that see the floor (the sky is black).
fn floor_pixel_spread(film: &sl_render::Film) -> (f64, f64) {
    let v: Vec<f64> = film.pixels.iter().filter(|p| p.x > 0.0).map(|p| p.x as f64).collect();
    assert!(v.len() > film.pixels.len() / 3, "{} floor pixels", v.len());
    let m = v.iter().sum::<f64>() / v.len() as f64;
    let var = v.iter().map(|x| (x - m) * (x - m)).sum::<f64>() / v.len() as f64;
    (var.sqrt() / m, m)
}

/// Issue 17, texture filtering: the checker floor seen towards the
/// horizon (the nearest point 3 m away, 14 texels or more a pixel) at
/// 1 spp. Mip-mapped, every floor pixel is the checker's mean (0.5/π
/// within 0.5 %, spread across pixels under 1 %); without mip-maps
/// (minFilter LINEAR) it aliases (spread over 15 %: the bilinear
/// checker's values have a relative spread of 27 %). Seen from 0.3 m
/// straight down (a quarter of a texel a pixel: magnification) the
/// mip-mapped image is bit for bit the one without.
#[test]
fn mip_mapping_turns_a_far_checker_into_its_mean_and_leaves_a_close_one_alone() {
    let far = Camera::look_at(Vec3::new(0.0, 0.5, 0.0), Vec3::new(0.0, 0.0, -30.0), Vec3::Y, 0.3);
    let render = |camera, mip| path_trace(&checker_floor(camera, mip), 64, 64, 1, 7, 1);
    let (spread, m) = floor_pixel_spread(&render(far, MipFilter::Linear));
    let expect = 0.5 / PI as f64;
    assert!((m - expect).abs() < 5e-3 * expect, "mean {m} vs {expect}");
    assert!(spread < 0.01, "mip-mapped: relative spread {spread}");
    let (aliased, _) = floor_pixel_spread(&render(far, MipFilter::None));
    assert!(aliased > 0.15, "without mip-maps: relative spread {aliased}");
    let close = Camera::look_at(Vec3::new(0.2, 0.3, 0.1), Vec3::new(0.2, 0.0, 0.1), Vec3::NEG_Z, 0.3);
    let (mipped, single) = (render(close, MipFilter::Linear), render(close, MipFilter::None));
    assert_eq!(mipped.pixels, single.pixels);
    let (close_spread, _) = floor_pixel_spread(&mipped);
    eprintln!(
        "checker floor, 1 spp: far mean {m:.5} (expected {expect:.5}), relative spread {spread:.2e} \
         mip-mapped, {aliased:.3} without; close-up spread {close_spread:.3}, identical"
    );
    assert!(
        close_spread > 0.15,
        "the close-up shows the checker: spread {close_spread}"
    );
}
