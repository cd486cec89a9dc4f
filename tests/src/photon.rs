//! Photon mapping with final gathering, end to end: the furnace, energy
//! bookkeeping, caustics, agreement with the reference, determinism.

use crate::*;
use sl_photon::{MapKind, TraceSettings, trace_photons};
use sl_render::LoadedConfig;
use std::path::Path;

/// A photon-method config for a scene built in code.
fn photon_config(extra: &str) -> LoadedConfig {
    let text = format!("scene = \"in-memory.gltf\"\n[integrator]\nmethod = \"photon\"\n{extra}");
    LoadedConfig::from_text(&text, Path::new("/in-memory/config.toml"), &[]).unwrap()
}

pub(crate) fn render(cfg: &LoadedConfig, scene: Scene) -> Film {
    let out = sl_render::render_loaded_scene(cfg, scene).unwrap();
    assert_eq!(out.report.counts.nonfinite_samples, 0);
    out.film
}

fn check_photon_furnace(rho: f32, le: f32) {
    // Photon paths average 1/(1−ρ) bounces: keep stored photons near 1 M.
    let global = (600_000.0 * (1.0 - rho)) as u32;
    let cfg = photon_config(&format!(
        "max_depth = 100000\n[image]\nwidth = 16\nheight = 16\nspp = 4\n[photons]\nglobal = {global}\n[split]\nenabled = false\n[gather]\nstratified = 256\n"
    ));
    let film = render(&cfg, furnace(rho, le));
    let expect = (le / (1.0 - rho)) as f64;
    let m = mean(&film);
    assert!(
        ((m - expect) / expect).abs() < 0.02,
        "photon furnace ρ={rho}: {m} vs {expect}"
    );
}

#[test]
fn photon_furnace_albedo_half() {
    check_photon_furnace(0.5, 1.0);
}

#[test]
fn photon_furnace_albedo_095() {
    check_photon_furnace(0.95, 0.5);
}

/// In a closed room every photon lands somewhere: the first-hit photons
/// carry exactly the lights' power.
#[test]
fn first_hit_photons_carry_the_emitted_power() {
    let mut mesh = box_inward(Vec3::new(-2.0, 0.0, -1.5), Vec3::new(2.0, 2.5, 1.5), 0);
    // An emissive quad on the ceiling, facing down, beside a spot light.
    let q = TriangleMesh::from_triangles(
        vec![
            Vec3::new(-0.2, 2.4, -0.2),
            Vec3::new(0.2, 2.4, -0.2),
            Vec3::new(0.2, 2.4, 0.2),
            Vec3::new(-0.2, 2.4, 0.2),
        ],
        vec![[0, 1, 2], [0, 2, 3]],
        vec![1, 1],
    );
    mesh.append(&q);
    let scene = SceneBuilder {
        mesh,
        materials: vec![
            Material::lambertian("wall", Vec3::splat(0.6)),
            Material::lambertian("lamp", Vec3::splat(0.1)).with_emission(Vec3::new(20.0, 15.0, 10.0)),
        ],
        lights: vec![
            Light::spot(Vec3::new(1.0, 0.3, 0.0), Vec3::Y, Vec3::splat(300.0), 0.2, 0.3),
            Light::Point {
                position: Vec3::new(-1.0, 1.0, 0.5),
                intensity: Vec3::new(5.0, 8.0, 2.0),
            },
        ],
        camera: Some(Camera::look_at(Vec3::new(0.0, 1.0, 1.0), Vec3::ZERO, Vec3::Y, 1.0)),
        ..Default::default()
    }
    .build(1.0);
    let traced = trace_photons(
        &scene,
        &TraceSettings {
            emitted: 200_000,
            seed: 9,
            max_depth: 10,
            kind: MapKind::Global,
            pilot: 0,
        },
    );
    let power: glam::DVec3 = scene.lights.iter().map(|l| l.power(scene.radius()).as_dvec3()).sum();
    assert_eq!(traced.escaped, 0);
    for c in 0..3 {
        let rel = (traced.first_hit_flux[c] - power[c]).abs() / power[c];
        assert!(
            rel < 1e-3,
            "channel {c}: stored {} vs emitted {}",
            traced.first_hit_flux[c],
            power[c]
        );
    }
}

/// Photons keep no index (issue 15's 24-byte photon): the split's pilot,
/// the first emitted photons, is counted while tracing. The photons the
/// first `m` of 300,000 emitted photons store are exactly those a trace of
/// `m` photons stores (their streams are keyed by index, roulette does not
/// depend on the flux's scale), at a block's start, inside one, in the
/// second wave of blocks and at the end.
#[test]
fn the_pilot_count_is_where_the_pilot_photons_end() {
    let scene = sl_render::load_scene(&workspace_root().join("scenes/spotlight-room.gltf"), 8, 6).unwrap();
    let trace = |emitted: u64, pilot: u64| {
        trace_photons(
            &scene,
            &TraceSettings {
                emitted,
                seed: 4,
                max_depth: 6,
                kind: MapKind::Global,
                pilot,
            },
        )
    };
    let positions = |ps: &[sl_photon::Photon]| ps.iter().map(|p| p.position).collect::<Vec<_>>();
    for m in [0, 4096, 5_000, 270_000, 300_000, 400_000] {
        let all = trace(300_000, m);
        let first = trace(m.min(300_000), 0);
        assert_eq!(all.pilot_stored, first.photons.len(), "pilot of {m}");
        assert_eq!(
            positions(&all.photons[..all.pilot_stored]),
            positions(&first.photons),
            "pilot of {m}"
        );
    }
}

/// A glass ball on a floor under a point light focuses a caustic under
/// itself; without the caustic map that spot is in shadow.
#[test]
fn a_glass_ball_casts_a_caustic_only_with_the_caustic_map() {
    let make = || {
        let mut mesh = floor(3.0, 0);
        mesh.append(&sphere(Vec3::new(0.0, 0.5, 0.0), 0.3, 24, 1));
        SceneBuilder {
            mesh,
            materials: vec![
                Material::lambertian("floor", Vec3::splat(0.7)),
                Material::lambertian("glass", Vec3::ONE).with_kind(sl_scene::MaterialKind::Dielectric { ior: 1.5 }),
            ],
            lights: vec![Light::Point {
                position: Vec3::new(0.0, 3.0, 0.0),
                intensity: Vec3::splat(20.0),
            }],
            camera: Some(Camera::look_at(Vec3::new(1.6, 1.1, 0.0), Vec3::ZERO, Vec3::Y, 0.9)),
            ..Default::default()
        }
        .build(1.0)
    };
    let (w, h) = (48, 36);
    let spot_pixels: Vec<(u32, u32)> = {
        let scene = make();
        let mut v = Vec::new();
        for y in 0..h {
            for x in 0..w {
                let ray = scene
                    .camera
                    .generate_ray(Vec2::new(x as f32 + 0.5, y as f32 + 0.5), w, h);
                if let Some(hit) = scene.bvh.intersect(&ray, f32::INFINITY)
                    && hit.material_id == 0
                    && hit.p.length() < 0.08
                {
                    v.push((x, y));
                }
            }
        }
        v
    };
    assert!(spot_pixels.len() >= 3, "the caustic spot must be in view");
    let spot_mean = |caustic: u32| {
        let cfg = photon_config(&format!(
            "max_depth = 8\n[image]\nwidth = {w}\nheight = {h}\nspp = 4\n[photons]\nglobal = 50000\ncaustic = {caustic}\n[split]\nenabled = false\n[gather]\nstratified = 16\n"
        ));
        let film = render(&cfg, make());
        spot_pixels.iter().map(|&(x, y)| film.get(x, y).x as f64).sum::<f64>() / spot_pixels.len() as f64
    };
    let with = spot_mean(300_000);
    let without = spot_mean(0);
    // Direct light on the floor beside the ball is ρ/π·I/d² ≈ 0.5.
    assert!(
        with > 1.0 && with > 3.0 * without,
        "caustic spot: {with} with the caustic map, {without} without"
    );
}

/// More photons and gather rays bring the image closer to the independent
/// reference (photon mapping is consistent).
#[test]
fn photon_mapping_converges_towards_the_reference() {
    let root = workspace_root();
    let reference = sl_render::output::read_exr(&root.join("tests/references/cornell-area.ref.exr")).unwrap();
    let error = |photons: u32, stratified: u32| {
        let cfg = photon_config(&format!(
            "max_depth = 64\n[image]\nwidth = 160\nheight = 120\nspp = 4\n[photons]\nglobal = {photons}\n[split]\nenabled = false\n[gather]\nstratified = {stratified}\n"
        ));
        let scene = sl_render::load_scene(&root.join("scenes/cornell-area.gltf"), 160, 120).unwrap();
        sl_render::image_error(&render(&cfg, scene), &reference).relmse
    };
    let coarse = error(20_000, 16);
    let fine = error(200_000, 64);
    assert!(fine < 0.7 * coarse, "relMSE {coarse} → {fine}");
    assert!(fine < 0.012, "relMSE {fine}");
}

#[test]
fn photon_renders_are_identical_at_any_thread_count() {
    let root = workspace_root();
    let films: Vec<Film> = [1, 2]
        .iter()
        .map(|t| {
            let text = format!(
                "scene = \"x.gltf\"\nthreads = {t}\n[integrator]\nmethod = \"photon\"\n[image]\nwidth = 40\nheight = 30\nspp = 2\n[photons]\nglobal = 30000\n[gather]\nstratified = 8\n"
            );
            let cfg = LoadedConfig::from_text(&text, Path::new("/in-memory/c.toml"), &[]).unwrap();
            render(&cfg, sl_render::load_scene(&root.join("scenes/spotlight-room.gltf"), 40, 30).unwrap())
        })
        .collect();
    assert_eq!(films[0], films[1]);
    assert!(mean(&films[0]) > 0.0);
}

/// The split partitions the global map: with the same photons, split and
/// unsplit renders converge to the same image — also when everything is
/// high (`Emax = 0`) — and `Emax = ∞` is traditional photon mapping exactly.
#[test]
fn split_and_unsplit_renders_agree_with_the_same_photons() {
    let root = workspace_root();
    let render_with = |seed: u64, split: &str| {
        let text = format!(
            "scene = \"x.gltf\"\nseed = {seed}\n[integrator]\nmethod = \"photon\"\n[image]\nwidth = 40\nheight = 30\nspp = 4\n\
             [photons]\nglobal = 100000\nseed = 5\n[split]\n{split}\n[gather]\nstratified = 256\nexplicit = 256\n"
        );
        let cfg = LoadedConfig::from_text(&text, Path::new("/in-memory/c.toml"), &[]).unwrap();
        let out = sl_render::render_loaded_scene(
            &cfg,
            sl_render::load_scene(&root.join("scenes/spotlight-room.gltf"), 40, 30).unwrap(),
        )
        .unwrap();
        (out.film, out.report)
    };
    let (traditional, _) = render_with(1, "enabled = false");
    let (split, report) = render_with(1, "enabled = true");
    let (split2, _) = render_with(2, "enabled = true");
    assert!(
        report.counts.split().unwrap().high_voxels > 0,
        "the spot must make high voxels"
    );
    let noise = sl_render::image_error(&split, &split2).relmse;
    let e = sl_render::image_error(&traditional, &split).relmse;
    assert!(e < 2.0 * noise, "split vs traditional relMSE {e}, noise {noise}");
    // Energy: the image means agree far more tightly than pixels do
    // (counting the high photons twice, or dropping near voxels, moves
    // the mean by tens of percent).
    // Means over three pass-2 seeds each (the spot is small: one seed's
    // mean still varies by ±2.5 % for the traditional gather).
    let mt =
        (mean(&traditional) + mean(&render_with(2, "enabled = false").0) + mean(&render_with(3, "enabled = false").0))
            / 3.0;
    let ms = (mean(&split) + mean(&split2) + mean(&render_with(3, "enabled = true").0)) / 3.0;
    assert!(
        (ms - mt).abs() < 0.04 * mt,
        "image mean: split {ms} vs traditional {mt}"
    );
    // Emax → 0: everything is high; the estimate is still the same image.
    let (all_high, r0) = render_with(1, "enabled = true\nemax = 0.0");
    assert_eq!(r0.counts.split().unwrap().low_photons, 0);
    let e0 = sl_render::image_error(&traditional, &all_high).relmse;
    assert!(e0 < 3.0 * noise, "Emax = 0: relMSE {e0}, noise {noise}");
    let m0 = mean(&all_high);
    assert!(
        (m0 - mt).abs() < 0.05 * mt,
        "image mean: everything high {m0} vs traditional {mt}"
    );
    // Emax → ∞: nothing is high; the plan leaves the split out and the
    // image is traditional photon mapping, bit for bit.
    let (all_low, rinf) = render_with(1, "enabled = true\nemax = inf");
    let split_item = rinf
        .plan
        .iter()
        .find(|p| p.part == sl_render::pipeline::PlanPart::Split)
        .unwrap();
    assert!(!split_item.built);
    assert!(split_item.reason.contains("no voxel exceeds"));
    assert_eq!(all_low, traditional);
}

/// Stiff splits: voxels far smaller than the photon spacing (one photon
/// each), one voxel holding every photon (the gather point inside it), and
/// everything high: finite, no NaN, and the same energy.
#[test]
fn extreme_voxel_sizes_stay_finite_and_keep_the_energy() {
    let root = workspace_root();
    let render_with = |split: &str| {
        let text = format!(
            "scene = \"x.gltf\"\n[integrator]\nmethod = \"photon\"\n[image]\nwidth = 24\nheight = 18\nspp = 2\n\
             [photons]\nglobal = 40000\nseed = 5\n[split]\n{split}\n[gather]\nstratified = 64\nexplicit = 64\n"
        );
        let cfg = LoadedConfig::from_text(&text, Path::new("/in-memory/c.toml"), &[]).unwrap();
        render(
            &cfg,
            sl_render::load_scene(&root.join("scenes/spotlight-room.gltf"), 24, 18).unwrap(),
        )
    };
    let base = mean(&render_with("enabled = false"));
    for split in [
        "enabled = true\nvoxel_size = 0.0001\nemax = 0.0",
        "enabled = true\nvoxel_size = 100.0\nemax_factor = 0.5",
        "enabled = true\nvoxel_size = 100.0\nemax = 0.0",
    ] {
        let film = render_with(split);
        assert!(film.pixels.iter().all(|p| p.is_finite()), "{split}");
        let m = mean(&film);
        assert!(
            (m - base).abs() < 0.15 * base,
            "{split}: mean {m} vs traditional {base}"
        );
    }
}

/// The spotlight room with a glossy floor (a rough grey metal) and a glossy
/// table (rough plastic): surfaces photon mapping follows like mirrors.
fn glossy_spotlight_room(width: u32, height: u32) -> Scene {
    let root = workspace_root();
    let mut scene = sl_render::load_scene(&root.join("scenes/spotlight-room.gltf"), width, height).unwrap();
    for m in &mut scene.materials {
        let (metallic, roughness) = match m.name.as_str() {
            "floor_grey" => (1.0, 0.35),
            "wood" => (0.0, 0.5),
            _ => continue,
        };
        m.kind = sl_scene::MaterialKind::MetallicRoughness {
            metallic,
            roughness,
            ior: 1.5,
            specular: 1.0,
            specular_color: Vec3::ONE,
        };
    }
    scene
}

/// Each light path counted once with glossy surfaces: the camera walk
/// takes light samples at glossy vertices (MIS against their BSDF rays),
/// photons pass glossy surfaces into the caustic map, gather rays follow
/// them. A path counted twice or dropped (e.g. `L G x` in no estimator,
/// or light sampled at a glossy vertex without MIS) moves the image mean
/// by far more than the 2 % allowed here.
#[test]
fn photon_methods_agree_with_the_path_tracer_on_glossy_surfaces() {
    check_photon_methods_agree_with_the_path_tracer("glossy spotlight room", 512, glossy_spotlight_room);
}

/// The photon method, split and unsplit (4 spp, 200 000 photons per map,
/// 64 + 64 gather rays), renders `make(width, height)` at 32×24 with an
/// image mean within 2 % of the path tracer's at `path_spp` (two seeds,
/// whose difference must show the reference's noise below 0.5 %).
pub(crate) fn check_photon_methods_agree_with_the_path_tracer(name: &str, path_spp: u32, make: fn(u32, u32) -> Scene) {
    let (w, h) = (32, 24);
    let render_with = |method: &str, extra: &str, seed: u64| {
        let text = format!(
            "scene = \"x.gltf\"\nseed = {seed}\n[integrator]\nmethod = \"{method}\"\n[image]\nwidth = {w}\nheight = {h}\n{extra}"
        );
        let cfg = LoadedConfig::from_text(&text, Path::new("/in-memory/c.toml"), &[]).unwrap();
        mean(&render(&cfg, make(w, h)))
    };
    let path: Vec<f64> = (1..=2)
        .map(|s| render_with("path", &format!("spp = {path_spp}\n"), s))
        .collect();
    let reference = 0.5 * (path[0] + path[1]);
    // The two halves' difference bounds the reference's own noise.
    let noise = (path[0] - path[1]).abs() / 2.0;
    assert!(noise < 0.005 * reference, "{name}: path tracer too noisy: {path:?}");
    let photons = "spp = 4\n[photons]\nglobal = 200000\ncaustic = 200000\n[gather]\nstratified = 64\nexplicit = 64\n";
    for split in ["false", "true"] {
        let m = render_with("photon", &format!("{photons}[split]\nenabled = {split}\n"), 1);
        let rel = (m - reference) / reference;
        println!(
            "{name}: split {split}: photon mean {m:.5}, path {reference:.5} ± {noise:.5} ({:+.2} %)",
            100.0 * rel
        );
        assert!(
            rel.abs() < 0.02,
            "{name}: split {split}: photon mean {m} vs path {reference} ({:+.2} %)",
            100.0 * rel
        );
    }
}

/// Issue 14 item 4 (sun photons where they matter): in the sun room, sun
/// photons emitted over the disc covering the scene mostly land on the
/// outside of the shell (an eighth of the stored ones inside); importance-driven
/// emission sends at least half of the stored global photons inside.
/// Inside: the photon, moved 1 cm along the normal of the side it arrived
/// from, lies within the room's box (the shell's faces have no thickness).
/// Both keep the flux that enters: the first hits inside (the floor patch)
/// carry the sun's `E · A_window · cos θ` within 4 σ.
#[test]
fn importance_emission_puts_most_sun_photons_inside_the_sun_room() {
    use sl_gather::{EmissionRule, PhotonPass, PhotonSettings};
    let scene = sl_render::load_scene(&workspace_root().join("scenes/sun-room.gltf"), 64, 48).unwrap();
    let (min, max) = (Vec3::new(-2.5, 0.0, -2.0), Vec3::new(2.5, 3.0, 2.0));
    // The window: 1.4 × 1.4 m in the +x wall.
    let Light::Directional { direction, irradiance } = scene.lights[0] else {
        panic!("the sun room's light is the sun")
    };
    let entering = f64::from(irradiance.x) * 1.4 * 1.4 * f64::from(direction.x.abs());
    let emitted = 100_000u64;
    let inside_share = |emission| {
        let settings = PhotonSettings {
            global: emitted,
            split: None,
            emission,
            ..PhotonSettings::default()
        };
        let (pass, stats) = PhotonPass::build(&scene, &settings);
        let photons = &pass.irradiance.as_ref().unwrap().map().photons;
        let is_inside = |p: &&sl_photon::Photon| {
            let q = p.position + 0.01 * p.normal();
            q.cmpgt(min).all() && q.cmplt(max).all()
        };
        let inside = photons.iter().filter(is_inside).count();
        let share = inside as f64 / photons.len() as f64;
        let (mut flux, mut flux2) = (0.0f64, 0.0f64);
        for p in photons.iter().filter(is_inside).filter(|p| p.depth() == 0) {
            flux += f64::from(p.flux().x);
            flux2 += f64::from(p.flux().x).powi(2);
        }
        let sigma = (flux2 - flux * flux / emitted as f64).max(0.0).sqrt();
        eprintln!(
            "sun room, {emission:?}: {inside} of {} stored global photons inside ({:.1} %); \
             first-hit flux inside {flux:.3} W ± {sigma:.3} vs {entering:.3} W entering; {:?}",
            photons.len(),
            100.0 * share,
            stats.emission
        );
        assert!(
            (flux - entering).abs() < 4.0 * sigma,
            "{emission:?}: {flux} W enter, not {entering} W (σ {sigma})"
        );
        share
    };
    let uniform = inside_share(EmissionRule::Uniform);
    let guided = inside_share(EmissionRule::Importance { aspect: 4.0 / 3.0 });
    assert!(
        uniform < 0.2,
        "uniform emission: {uniform} inside (expected about an eighth)"
    );
    assert!(guided >= 0.5, "importance emission: only {guided} inside");
}

/// A wall standing on a floor beside the patch a spot light makes there:
/// the wall receives only the patch's reflected light, and the camera sees
/// the wall's foot, whose gather rays land on the floor within a few disc
/// radii of their origin. Sparse photons (large discs) make the blur show.
fn wall_beside_a_patch() -> Scene {
    let mut mesh = floor(3.0, 0);
    // The wall x = 0 (z in [-3, 3], y in [0, 2]), facing +x.
    mesh.append(&TriangleMesh::from_triangles(
        vec![
            Vec3::new(0.0, 0.0, -3.0),
            Vec3::new(0.0, 0.0, 3.0),
            Vec3::new(0.0, 2.0, 3.0),
            Vec3::new(0.0, 2.0, -3.0),
        ],
        vec![[0, 1, 2], [0, 2, 3]],
        vec![1, 1],
    ));
    SceneBuilder {
        mesh,
        materials: vec![
            Material::lambertian("floor", Vec3::splat(0.8)),
            Material::lambertian("wall", Vec3::splat(0.5)),
        ],
        // A 0.2 m patch whose edge passes 5 cm from the wall.
        lights: vec![Light::spot(
            Vec3::new(0.25, 2.0, 0.0),
            -Vec3::Y,
            Vec3::splat(40.0),
            0.09,
            0.1,
        )],
        camera: Some(Camera::look_at(
            Vec3::new(1.2, 0.2, 0.0),
            Vec3::new(0.0, 0.2, 0.0),
            Vec3::Y,
            0.25,
        )),
        ..Default::default()
    }
    .build(1.0)
}

/// The mean of the wall's foot (`wall_beside_a_patch`) by final gathering
/// with short gather rays bounced on (`secondary_within` lookup radii) or
/// not (0), against the path tracer's.
fn wall_foot_ratio(secondary_within: f32, reference: f64) -> f64 {
    let cfg = photon_config(&format!(
        "max_depth = 16\n[image]\nwidth = 16\nheight = 16\nspp = 4\n[photons]\nglobal = 3000\ncaustic = 0\n[split]\nenabled = false\n[gather]\nstratified = 256\nsecondary_within = {secondary_within}\n"
    ));
    mean(&render(&cfg, wall_beside_a_patch())) / reference
}

/// Short gather rays: where `x` is within a few lookup radii of a bright
/// patch, the density estimate's blur spreads the patch towards `x` and
/// the gather does not average it out (the glazed sun room's worst block
/// read +15 %). Bounced once more they are unbiased: bouncing every ray
/// shorter than 3 radii, the wall's foot agrees with the path tracer;
/// read where they land, it is too bright; the default (1 radius, for
/// less variance) removes at least half of it.
#[test]
fn short_gather_rays_do_not_spread_a_patch_onto_the_wall_beside_it() {
    let reference = mean(&path_trace(&wall_beside_a_patch(), 16, 16, 4096, 3, 16));
    let read = wall_foot_ratio(0.0, reference);
    let default = wall_foot_ratio(sl_gather::SECONDARY_WITHIN, reference);
    let bounced = wall_foot_ratio(3.0, reference);
    eprintln!("wall foot / path tracer: read {read:.4}, default {default:.4}, within 3 radii {bounced:.4}");
    assert!(
        read > 1.1,
        "read where they land: {read} (the witness: the blur must show)"
    );
    assert!(
        (default - 1.0).abs() < (read - 1.0) / 2.0,
        "default: {default} against {read}"
    );
    assert!((bounced - 1.0).abs() < 0.025, "bounced within 3 radii: {bounced}");
}
