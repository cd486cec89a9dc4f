//! HDR environment maps end to end (issue 17): the furnace under a
//! constant map, importance sampling against uniform sampling under a
//! small sun, and the config's `[environment] map` with its errors.

use crate::photon::render;
use crate::*;
use sl_render::LoadedConfig;
use sl_scene::EnvironmentMap;
use std::path::Path;

/// A flat-shaded tessellated sphere of radius `r` at the origin: a
/// convex polyhedron.
fn flat_sphere(r: f32, n: u32) -> TriangleMesh {
    let mut m = sphere(Vec3::ZERO, r, n, 0);
    m.normals.clear();
    m
}

fn config(method: &str, sections: &str) -> LoadedConfig {
    let text = format!("scene = \"in-memory.gltf\"\n[integrator]\nmethod = \"{method}\"\n{sections}");
    LoadedConfig::from_text(&text, Path::new("/in-memory/config.toml"), &[]).unwrap()
}

/// The environment furnace: a convex diffuse body of albedo ρ under a
/// constant map of radiance L. Every point sees the whole map over its
/// hemisphere and nothing of the body (convex: no interreflection), so it
/// reflects exactly ρ·L. The camera, close and narrow, sees only the
/// sphere: every pixel is ρ·L, in every method.
#[test]
fn environment_furnace_renders_albedo_times_the_map() {
    let (rho, l) = (0.8f32, 1.5f32);
    let make = || {
        let mut scene = SceneBuilder {
            mesh: flat_sphere(1.0, 24),
            materials: vec![Material::lambertian("white", Vec3::splat(rho))],
            camera: Some(Camera::look_at(Vec3::new(0.0, 0.3, 3.0), Vec3::ZERO, Vec3::Y, 0.15)),
            ..Default::default()
        }
        .build(1.0);
        // A constant map given as texels (intensity 3 × 0.5), turned.
        let map = EnvironmentMap::new(16, 8, vec![Vec3::splat(0.5); 128], 3.0, 40.0).unwrap();
        scene.set_environment_map(map);
        scene
    };
    let image = "[image]\nwidth = 32\nheight = 32\nspp = 64\n";
    for (method, sections) in [
        ("path", image.to_owned()),
        (
            "photon",
            format!("{image}[photons]\nglobal = 100000\n[split]\nenabled = false\n[gather]\nstratified = 32\n"),
        ),
    ] {
        let film = render(&config(method, &sections), make());
        let expect = (rho * l) as f64;
        let m = mean(&film);
        // One unweighted light sample per pixel sample in the photon
        // method: 4 cos θ/… has a relative σ of 1.3 per sample, 0.5 % over
        // these 65 536; the path tracer (MIS) is quieter. A wrong pdf
        // (uniform weight with map sampling, a missing sin θ) is off by more.
        assert!(((m - expect) / expect).abs() < 0.02, "{method}: {m} vs {expect}");
    }
}

/// A dark sky with a small sun 22–28° above the horizon over a diffuse floor.
/// The floor's radiance is known exactly from the map's cells:
/// `ρ/π · Σ L_ij ∫_cell cos θ dω`, with `∫ cos θ dω = (2π/W)(sin²θ₁ − sin²θ₀)/2`.
fn sun_sky() -> (Vec<Vec3>, usize, usize, f64) {
    let (w, h) = (64usize, 32usize);
    let mut texels = vec![Vec3::new(0.02, 0.03, 0.05); w * h];
    let sun_row = 11; // θ from 61.9° to 67.5°
    for j in 20..22 {
        texels[sun_row * w + j] = Vec3::new(3000.0, 2800.0, 2500.0);
    }
    let mut e = 0.0f64;
    for i in 0..h / 2 {
        let (t0, t1) = (
            std::f64::consts::PI * i as f64 / h as f64,
            std::f64::consts::PI * (i + 1) as f64 / h as f64,
        );
        let cell = 2.0 * std::f64::consts::PI / w as f64 * (t1.sin().powi(2) - t0.sin().powi(2)) / 2.0;
        for j in 0..w {
            e += texels[i * w + j].y as f64 * cell;
        }
    }
    (texels, w, h, e)
}

/// Importance sampling against uniform sampling at equal samples: the
/// relMSE against the exact floor radiance drops by more than 10×.
#[test]
fn sun_map_importance_sampling_beats_uniform_tenfold() {
    let (texels, w, h, e) = sun_sky();
    let rho = 0.5f32;
    let exact = rho as f64 / std::f64::consts::PI * e; // green channel
    let render_with = |map: EnvironmentMap| {
        let mut scene = SceneBuilder {
            mesh: floor(50.0, 0),
            materials: vec![Material::lambertian("floor", Vec3::splat(rho))],
            camera: Some(Camera::look_at(Vec3::new(0.0, 1.0, 0.0), Vec3::ZERO, Vec3::Z, 0.5)),
            ..Default::default()
        }
        .build(1.0);
        scene.set_environment_map(map);
        // One bounce: the floor lit by the sky alone (nothing else to see).
        path_trace(&scene, 16, 16, 4, 5, 1)
    };
    let rel_mse = |film: &Film| {
        film.pixels
            .iter()
            .map(|p| (p.y as f64 - exact).powi(2) / (exact * exact + 0.01))
            .sum::<f64>()
            / film.pixels.len() as f64
    };
    let map = || EnvironmentMap::new(w, h, texels.clone(), 1.0, 0.0).unwrap();
    let importance = rel_mse(&render_with(map()));
    let uniform = rel_mse(&render_with(map().with_uniform_sampling()));
    assert!(
        uniform > 10.0 * importance,
        "relMSE: importance {importance:.3e}, uniform {uniform:.3e}"
    );
    // And the importance-sampled image is right, not just quiet.
    let film = render_with(map());
    let m = film.pixels.iter().map(|p| p.y as f64).sum::<f64>() / film.pixels.len() as f64;
    assert!(((m - exact) / exact).abs() < 0.02, "{m} vs {exact}");
    eprintln!("relMSE at 4 spp: importance {importance:.3e}, uniform {uniform:.3e}");
}

/// `[environment] map` through the config: a map file renders, and bad
/// ones are refused naming the file and the key.
#[test]
fn environment_map_from_the_config_and_its_errors() {
    let dir = std::env::temp_dir().join(format!("sl-envmap-test-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let mut sky = Film::new(8, 4);
    sky.pixels.iter_mut().for_each(|p| *p = Vec3::splat(0.25));
    sl_render::output::write_exr(&dir.join("sky.exr"), &sky).unwrap();
    std::fs::write(dir.join("broken.exr"), b"not an exr").unwrap();
    // The same sky as a Radiance file: flat RGBE texels (128, 128, 128,
    // 127) = 128 · 2^(127 − 136) = 0.25 exactly.
    let mut hdr = b"#?RADIANCE\nFORMAT=32-bit_rle_rgbe\n\n-Y 4 +X 8\n".to_vec();
    hdr.extend([128u8, 128, 128, 127].repeat(32));
    std::fs::write(dir.join("sky.hdr"), hdr).unwrap();
    std::fs::write(dir.join("broken.hdr"), b"#?RADIANCE\nnot an hdr").unwrap();
    std::fs::write(dir.join("sky.png"), b"png").unwrap();
    let load = |env: &str| {
        let text = format!(
            "scene = \"in-memory.gltf\"\n[integrator]\nmethod = \"path\"\n[image]\nwidth = 8\nheight = 8\nspp = 4\n[environment]\n{env}"
        );
        LoadedConfig::from_text(&text, &dir.join("config.toml"), &[])
    };
    let scene = || {
        SceneBuilder {
            mesh: flat_sphere(1.0, 8),
            materials: vec![Material::lambertian("white", Vec3::splat(0.5))],
            camera: Some(Camera::look_at(Vec3::new(0.0, 0.0, 3.0), Vec3::ZERO, Vec3::Y, 1.2)),
            ..Default::default()
        }
        .build(1.0)
    };
    // A miss sees the map: 0.25 × intensity 4 = 1 in the image corners,
    // from an OpenEXR and a Radiance map alike.
    for map in ["sky.exr", "sky.hdr"] {
        let cfg = load(&format!("map = \"{map}\"\nintensity = 4.0\nrotation = 90.0\n")).unwrap();
        let film = render(&cfg, scene());
        assert!((film.pixels[0].x - 1.0).abs() < 1e-6, "{map}: {}", film.pixels[0]);
    }
    for (env, words) in [
        (
            "map = \"missing.exr\"\n",
            vec!["missing.exr", "environment.map", "does not exist"],
        ),
        (
            "map = \"broken.exr\"\n",
            vec!["broken.exr", "environment.map", "cannot be read"],
        ),
        (
            "map = \"broken.hdr\"\n",
            vec!["broken.hdr", "environment.map", "cannot be read"],
        ),
        (
            "map = \"sky.png\"\n",
            vec!["sky.png", "environment.map", "OpenEXR", "Radiance"],
        ),
    ] {
        let err = match sl_render::render_loaded_scene(&load(env).unwrap(), scene()) {
            Ok(_) => panic!("{env} rendered"),
            Err(e) => e.to_string(),
        };
        for w in words {
            assert!(err.contains(w), "{err:?} lacks {w:?}");
        }
    }
    let err = load("map = \"sky.exr\"\nradiance = [1.0, 1.0, 1.0]\n")
        .err()
        .unwrap()
        .to_string();
    assert!(
        err.contains("environment.radiance") && err.contains("environment.map"),
        "{err}"
    );
    let err = load("map = \"sky.exr\"\nintensity = -1.0\n").err().unwrap().to_string();
    assert!(err.contains("environment.intensity"), "{err}");
    std::fs::remove_dir_all(&dir).ok();
}
