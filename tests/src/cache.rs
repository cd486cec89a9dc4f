//! The irradiance cache end to end: it agrees with final gathering at
//! every pixel for a fraction of the gathers, its gradients pay, it does
//! not leak behind a wall nor across a crease, and it is deterministic.

use crate::*;
use sl_render::{LoadedConfig, image_error};
use std::path::Path;

fn config(extra: &str) -> LoadedConfig {
    let text = format!("scene = \"in-memory.gltf\"\n{extra}\n[integrator]\nmethod = \"photon\"\n");
    LoadedConfig::from_text(&text, Path::new("/in-memory/config.toml"), &[]).unwrap()
}

fn render(cfg: &LoadedConfig, scene: Scene) -> (Film, sl_render::Report) {
    let out = sl_render::render_loaded_scene(cfg, scene).unwrap();
    assert_eq!(out.report.counts.nonfinite_samples, 0);
    (out.film, out.report)
}

fn spotlight_room(w: u32, h: u32) -> Scene {
    sl_render::load_scene(&workspace_root().join("scenes/spotlight-room.gltf"), w, h).unwrap()
}

/// The spotlight room (the split on) at 80×60: the cache with 128 + 64
/// rays per record against final gathering with 128 + 64 rays per camera
/// sample at every pixel. Same photons, same camera samples.
#[test]
fn the_cache_agrees_with_final_gathering_at_every_pixel() {
    let (w, h) = (80, 60);
    let common = format!(
        "[image]\nwidth = {w}\nheight = {h}\nspp = 2\n[photons]\nglobal = 100000\nseed = 5\n[split]\nenabled = true\n"
    );
    let final_cfg = |seed: u64| {
        config(&format!(
            "seed = {seed}\n{common}[gather]\nstratified = 256\nexplicit = 128\n"
        ))
    };
    let (final1, _) = render(&final_cfg(1), spotlight_room(w, h));
    let (final2, _) = render(&final_cfg(2), spotlight_room(w, h));
    let (cached, report) = render(
        &config(&format!(
            "seed = 1\n{common}[gather]\nmode = \"cache\"\nstratified = 128\nexplicit = 64\n"
        )),
        spotlight_room(w, h),
    );
    let ic = report.counts.irradiance_cache.as_ref().unwrap();
    let records = ic.records;
    assert!(records > 20 && records < (w * h / 3) as usize, "{records} records");
    assert!(ic.fallbacks.unwrap() < ic.lookups.unwrap() / 20);
    let noise = image_error(&final2, &final1).relmse;
    let e = image_error(&cached, &final1).relmse;
    // relMSE(final₂, final₁) = 2σ²_final, relMSE(cache, final₁) = σ²_final +
    // σ²_cache + bias²: the cache's error must stay below final gathering's.
    assert!(e < 0.5 * noise, "cache vs final relMSE {e}, final vs final {noise}");
    let (mc, mf) = (mean(&cached), mean(&final1));
    assert!((mc - mf).abs() < 0.03 * mf, "image mean: cache {mc} vs final {mf}");
}

/// The same records with and without gradient extrapolation: gradients
/// lower the error against a dense final gather.
#[test]
fn gradients_lower_the_error_at_an_equal_record_count() {
    use sl_gather::{CacheSettings, FinalGather, GatherScratch, RayCounts, SECONDARY_WITHIN, SampleState};
    // A floor lit by a point light: the indirect light from a bright wall
    // beside it falls off across the floor, smoothly — what gradients are for.
    let mut mesh = floor(2.0, 0);
    mesh.append(&TriangleMesh::from_triangles(
        vec![
            Vec3::new(-1.0, 0.0, -2.0),
            Vec3::new(-1.0, 0.0, 2.0),
            Vec3::new(-1.0, 2.0, 2.0),
            Vec3::new(-1.0, 2.0, -2.0),
        ],
        vec![[0, 1, 2], [0, 2, 3]],
        vec![0; 2],
    ));
    let scene = SceneBuilder {
        mesh,
        materials: vec![Material::lambertian("white", Vec3::splat(0.8))],
        lights: vec![Light::Point {
            position: Vec3::new(-0.5, 1.0, 0.0),
            intensity: Vec3::splat(10.0),
        }],
        camera: Some(Camera::look_at(Vec3::new(1.5, 3.0, 0.0), Vec3::ZERO, Vec3::Y, 1.2)),
        ..Default::default()
    }
    .build(1.0);
    let traced = sl_photon::trace_photons(
        &scene,
        &sl_photon::TraceSettings {
            emitted: 100_000,
            seed: 3,
            max_depth: 8,
            kind: sl_photon::MapKind::Global,
            pilot: 0,
        },
    );
    let map = sl_photon::PhotonMap::new(traced.photons, traced.emitted);
    let est = sl_photon::Estimate { k: 50, max_radius: 0.2 };
    let irradiance = sl_photon::PrecomputedIrradiance::build(map.clone(), 2, &est);
    let maps = sl_gather::PhotonMaps {
        global: Some(&irradiance),
        caustic: None,
        high: None,
    };
    let (w, h) = (64, 48);
    let record_gather = FinalGather {
        max_depth: 8,
        gather_rays: 256,
        explicit_rays: 1,
        secondary_within: SECONDARY_WITHIN,
    };
    let settings = CacheSettings {
        accuracy: 0.4,
        min_spacing: 4.0,
        max_spacing: 32.0,
        gradients: true,
    };
    let (with, _) = sl_render::cache_pass::build_cache(
        &sl_render::cache_pass::CacheJob {
            scene: &scene,
            camera: &scene.camera,
            maps: &maps,
            record_gather: &record_gather,
            settings,
            size: (w, h),
            seed: 1,
        },
        &|| {},
    );
    let without = with.with_gradients(false);
    // Indirect irradiance at each pixel centre's gather point: cached with
    // and without gradients, and gathered there with 4096 rays.
    let dense = FinalGather {
        gather_rays: 4096,
        ..record_gather
    };
    let (mut err_with, mut err_without, mut n) = (0.0f64, 0.0f64, 0);
    let mut scratch = GatherScratch::default();
    for y in (0..h).step_by(3) {
        for x in (0..w).step_by(3) {
            let ray = scene
                .camera
                .generate_ray(Vec2::new(x as f32 + 0.5, y as f32 + 0.5), w, h);
            let mut rng = sl_geometry::sampling::RandomStream::keyed(9, 0, (y * w + x) as u64);
            let Some((gp, _)) = record_gather.gather_point(&scene, &ray, &mut rng) else {
                continue;
            };
            let (Some(a), Some(b)) = (with.lookup(gp.hit.p, gp.n), without.lookup(gp.hit.p, gp.n)) else {
                continue;
            };
            let truth = dense
                .irradiance_record(
                    &scene,
                    &maps,
                    &gp,
                    1.0,
                    false,
                    &mut SampleState {
                        rng: &mut rng,
                        counts: &mut RayCounts::default(),
                        scratch: &mut scratch,
                    },
                )
                .irradiance;
            let rel = |v: Vec3| (((v - truth).length_squared()) / (truth.length_squared() + 1e-4)) as f64;
            err_with += rel(a);
            err_without += rel(b);
            n += 1;
        }
    }
    assert!(n > 200, "{n} points");
    let (ew, eo) = (err_with / n as f64, err_without / n as f64);
    assert!(
        ew < 0.8 * eo,
        "relative squared error with gradients {ew} vs without {eo}"
    );
}

/// Two rooms side by side on one floor, split by a wall of zero thickness
/// and open at the top; the light is in room A, below the wall's top, so
/// no light reaches room B at all. Floor albedo 0.8, walls 0.3.
fn two_rooms(camera: Camera, light: Light) -> Scene {
    let quad = |p: [Vec3; 4], m: u32| TriangleMesh::from_triangles(p.to_vec(), vec![[0, 1, 2], [0, 2, 3]], vec![m; 2]);
    let (x0, x1, z0, z1, top) = (-2.0, 2.0, -1.0, 1.0, 1.5);
    let v = Vec3::new;
    let mut mesh = quad([v(x0, 0.0, z0), v(x0, 0.0, z1), v(x1, 0.0, z1), v(x1, 0.0, z0)], 0);
    for wall in [
        [v(0.0, 0.0, z0), v(0.0, 0.0, z1), v(0.0, top, z1), v(0.0, top, z0)], // the thin wall
        [v(x0, 0.0, z0), v(x0, 0.0, z1), v(x0, top, z1), v(x0, top, z0)],
        [v(x1, 0.0, z0), v(x1, 0.0, z1), v(x1, top, z1), v(x1, top, z0)],
        [v(x0, 0.0, z0), v(x1, 0.0, z0), v(x1, top, z0), v(x0, top, z0)],
        [v(x0, 0.0, z1), v(x1, 0.0, z1), v(x1, top, z1), v(x0, top, z1)],
    ] {
        mesh.append(&quad(wall, 1));
    }
    SceneBuilder {
        mesh,
        materials: vec![
            Material::lambertian("floor", Vec3::splat(0.8)),
            Material::lambertian("wall", Vec3::splat(0.3)),
        ],
        lights: vec![light],
        camera: Some(camera),
        ..Default::default()
    }
    .build(4.0 / 3.0)
}

/// A point light in room A.
fn bulb() -> Light {
    Light::Point {
        position: Vec3::new(-0.6, 0.8, 0.0),
        intensity: Vec3::splat(20.0),
    }
}

/// A spot in room A aimed down at the floor 1.4 m from the thin wall:
/// the wall and the floor next to it get indirect light only.
fn spot_away_from_the_wall() -> Light {
    let (inner, outer) = (20f32.to_radians(), 25f32.to_radians());
    Light::spot(Vec3::new(-1.4, 1.2, 0.0), -Vec3::Y, Vec3::splat(40.0), inner, outer)
}

/// Mean of the pixels whose centre's primary hit satisfies `inside`.
fn region_mean(film: &Film, scene: &Scene, inside: impl Fn(Vec3, Vec3) -> bool) -> (f64, usize) {
    let (mut sum, mut n) = (0.0, 0);
    for y in 0..film.height {
        for x in 0..film.width {
            let ray = scene
                .camera
                .generate_ray(Vec2::new(x as f32 + 0.5, y as f32 + 0.5), film.width, film.height);
            if let Some(hit) = scene.bvh.intersect(&ray, f32::INFINITY)
                && inside(hit.p, hit.n_geom)
            {
                let p = film.get(x, y);
                sum += (p.x + p.y + p.z) as f64 / 3.0;
                n += 1;
            }
        }
    }
    (sum / n.max(1) as f64, n)
}

fn two_room_renders(camera: Camera, light: Light, extra: &str) -> (Film, Film, Scene) {
    let common = "[image]\nwidth = 64\nheight = 48\nspp = 2\n[photons]\nglobal = 200000\nseed = 5\nradius = 0.05\n\
                  [split]\nenabled = false\n";
    let (final_film, _) = render(
        &config(&format!("{common}[gather]\nstratified = 128\n")),
        two_rooms(camera, light.clone()),
    );
    let (cached, _) = render(
        &config(&format!(
            "{common}[gather]\nmode = \"cache\"\nstratified = 128\n[irradiance_cache]\n{extra}"
        )),
        two_rooms(camera, light.clone()),
    );
    (final_film, cached, two_rooms(camera, light.clone()))
}

/// Seen from above: room B's floor next to the wall stays as dark as final
/// gathering makes it, although the spacing clamp (8 px ≈ 0.6 m here)
/// stretches records of room A far past the wall — the records' free
/// distance stops them at it.
#[test]
fn no_light_leaks_through_a_thin_wall() {
    let camera = Camera::look_at(Vec3::new(0.05, 6.0, 0.02), Vec3::ZERO, Vec3::Z, 0.9);
    let (final_film, cached, scene) = two_room_renders(
        camera,
        bulb(),
        "accuracy = 0.3\nmin_spacing = 8.0\nmax_spacing = 32.0\n",
    );
    let strip_b = |p: Vec3, n: Vec3| n.y.abs() > 0.9 && p.x > 0.0 && p.x < 0.5;
    let strip_a = |p: Vec3, n: Vec3| n.y.abs() > 0.9 && p.x < 0.0 && p.x > -0.5;
    let (b_final, nb) = region_mean(&final_film, &scene, strip_b);
    let (b_cached, _) = region_mean(&cached, &scene, strip_b);
    let (a_final, na) = region_mean(&final_film, &scene, strip_a);
    assert!(nb > 30 && na > 30, "{nb} / {na} pixels");
    // Room A's side is bright (direct light); B's has only what photon
    // density estimation itself leaks under the wall.
    assert!(b_final < 0.05 * a_final, "B {b_final} vs A {a_final}");
    assert!(
        b_cached < b_final + 0.01 * a_final,
        "room B next to the wall: cache {b_cached} vs final {b_final} (room A: {a_final})"
    );
}

/// Seen at an angle into room A: the thin wall's foot, lit (indirectly
/// only) by the bright patch on the floor, is not shaded with the floor's
/// records, which see only the dim walls (and vice versa).
#[test]
fn no_splotches_where_the_wall_meets_the_floor() {
    let camera = Camera::look_at(Vec3::new(-1.9, 1.4, 0.0), Vec3::new(0.0, 0.2, 0.0), Vec3::Y, 1.1);
    let (final_film, cached, scene) = two_room_renders(
        camera,
        spot_away_from_the_wall(),
        "accuracy = 0.3\nmin_spacing = 4.0\nmax_spacing = 32.0\n",
    );
    let wall_foot = |p: Vec3, n: Vec3| n.x.abs() > 0.9 && p.x.abs() < 1e-3 && p.y < 0.3;
    let floor_near = |p: Vec3, n: Vec3| n.y.abs() > 0.9 && p.x > -0.3 && p.x < 0.0;
    for (name, region) in [
        ("wall foot", &wall_foot as &dyn Fn(Vec3, Vec3) -> bool),
        ("floor by the wall", &floor_near),
    ] {
        let (f, n) = region_mean(&final_film, &scene, region);
        let (c, _) = region_mean(&cached, &scene, region);
        assert!(n > 30, "{name}: {n} pixels");
        assert!((c - f).abs() < 0.12 * f, "{name}: cache {c} vs final {f}");
    }
}

/// The cache is built in parallel passes: the image is bit-identical at
/// one and two threads.
#[test]
fn cached_renders_are_identical_at_any_thread_count() {
    let render_with = |threads: u32| {
        let cfg = config(&format!(
            "threads = {threads}\n[image]\nwidth = 48\nheight = 36\nspp = 2\n[photons]\nglobal = 50000\n\
             [gather]\nmode = \"cache\"\nstratified = 64\nexplicit = 32\n"
        ));
        render(&cfg, spotlight_room(48, 36)).0
    };
    assert_eq!(render_with(1), render_with(2));
}
