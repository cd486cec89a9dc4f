//! Transmission end to end (issue 16). Thin-walled glass — glTF
//! transmission without a volume — is a pane that passes `(1 − F) ·
//! baseColor` straight through to shadow, camera, gather, explicit and
//! photon rays alike; a solid dielectric with `KHR_materials_volume`
//! attenuates by Beer–Lambert along the path inside.
//!
//! - A pane of ior 1 (no Fresnel reflection) tinted ½ between a light and
//!   a floor passes half the light in every method, directly (shadow rays)
//!   and bounced off a ceiling (gather, explicit and photon rays); a clear
//!   one of ior 1 is invisible.
//! - The sun room with its window glazed (`sl_testkit::scenes::
//!   sun_room_glazed`, through the glTF importer): the photon methods agree
//!   with the path tracer, and so does what the pane takes away; also with
//!   a rough, partly transmissive pane (scattered, not passed straight).
//! - A slab of attenuating glass passes `exp(−σ d)` along a path of
//!   length `d` inside.

use crate::alpha::light_over_sheet;
use crate::photon::render;
use crate::*;
use sl_gather::{FinalGather, GatherScratch, PhotonMaps, SECONDARY_WITHIN};
use sl_render::LoadedConfig;
use sl_scene::{ImportOptions, MaterialKind, load_gltf};
use std::path::Path;

/// The floor under a pane of ior 1 (no Fresnel reflection) tinted
/// `tint` (none when `None`), lit directly or `bounced` off a ceiling
/// (`alpha::light_over_sheet`).
fn scene(tint: Option<f32>, bounced: bool) -> Scene {
    let pane = tint.map(|t| {
        Material::lambertian("pane", Vec3::splat(t)).with_kind(MaterialKind::ThinDielectric {
            ior: 1.0,
            roughness: 0.0,
            transmission: 1.0,
        })
    });
    light_over_sheet(pane, bounced, Vec::new())
}

/// A config in memory: the `[integrator]` method and further sections.
fn config(method: &str, image: &str, sections: &str) -> LoadedConfig {
    let text = format!("scene = \"in-memory.gltf\"\n[integrator]\nmethod = \"{method}\"\n{image}\n{sections}");
    LoadedConfig::from_text(&text, Path::new("/in-memory/config.toml"), &[]).unwrap()
}

/// The photon methods of these tests: traditional and the split.
const PHOTON_METHODS: [(&str, &str); 2] = [
    (
        "photon",
        "[photons]\nglobal = 200000\n[split]\nenabled = false\n[gather]\nstratified = 64\n",
    ),
    (
        "photon",
        "[photons]\nglobal = 200000\n[split]\nenabled = true\n[gather]\nstratified = 32\nexplicit = 64\n",
    ),
];

/// Every method, direct and bounced: a pane tinted ½ passes half the
/// light, a clear one all of it. The tolerance is about 3σ of the ratio's
/// noise (as the alpha tests'); an opaque pane gives 0, one ignored 1.
#[test]
fn a_thin_pane_passes_its_tint_in_every_method() {
    let image = "max_depth = 2\n[image]\nwidth = 32\nheight = 32\nspp = 32";
    let methods = std::iter::once(("path", "")).chain(PHOTON_METHODS);
    for (method, sections) in methods {
        let cfg = config(method, image, sections);
        for bounced in [false, true] {
            let open = mean(&render(&cfg, scene(None, bounced)));
            for tint in [0.5, 1.0] {
                let share = mean(&render(&cfg, scene(Some(tint), bounced))) / open;
                eprintln!("{method} {sections:?} bounced {bounced}: tint {tint} passes {share:.4}");
                assert!(
                    (share - f64::from(tint)).abs() < 0.04,
                    "{method} {sections:?}, bounced {bounced}: a pane tinted {tint} passed {share:.4}"
                );
            }
        }
    }
}

/// The sun room, open and glazed, written by sl-testkit and imported.
fn sun_room(glazed: bool) -> Scene {
    let dir = std::env::temp_dir().join(format!("sl-thin-wall-{}", std::process::id()));
    let builder = if glazed {
        sl_testkit::scenes::sun_room_glazed()
    } else {
        sl_testkit::scenes::ALL
            .iter()
            .find(|s| s.name == "sun-room")
            .map(|s| (s.build)())
            .unwrap()
    };
    let written = builder.write(&dir).unwrap();
    let scene = load_gltf(&written.gltf, &ImportOptions::default()).unwrap();
    if glazed {
        let pane = scene.materials.iter().find(|m| m.name == "window_glass").unwrap();
        assert_eq!(
            pane.kind,
            MaterialKind::ThinDielectric {
                ior: 1.5,
                roughness: 0.0,
                transmission: 1.0,
            }
        );
        assert!(scene.has_pass_through);
    }
    scene
}

/// Asserts that a photon method's image mean `m` is within 2 % of the path
/// tracer's `path` (the bias table's bound), after printing both.
fn assert_agrees(what: &str, m: f64, path: f64) {
    eprintln!("{what}: mean {m:.5} ({:.4} of path)", m / path);
    assert!((m / path - 1.0).abs() < 0.02, "{what}: mean {m} vs path {path}");
}

/// The glazed sun room with its pane's `roughnessFactor` and
/// `transmissionFactor` set to these (the written glTF edited, then
/// imported): KHR_materials_transmission's partial and rough thin wall.
fn sun_room_with_pane(roughness: f32, transmission: f32) -> Scene {
    let dir = std::env::temp_dir().join(format!("sl-rough-pane-{}", std::process::id()));
    let written = sl_testkit::scenes::sun_room_glazed().write(&dir).unwrap();
    let text = std::fs::read_to_string(&written.gltf).unwrap();
    let mut doc: serde_json::Value = serde_json::from_str(&text).unwrap();
    let pane = doc["materials"]
        .as_array_mut()
        .unwrap()
        .iter_mut()
        .find(|m| m["name"] == "window_glass")
        .unwrap();
    pane["pbrMetallicRoughness"]["roughnessFactor"] = roughness.into();
    pane["extensions"]["KHR_materials_transmission"]["transmissionFactor"] = transmission.into();
    std::fs::write(&written.gltf, doc.to_string()).unwrap();
    let scene = load_gltf(&written.gltf, &ImportOptions::default()).unwrap();
    let pane = scene.materials.iter().find(|m| m.name == "window_glass").unwrap();
    assert_eq!(
        pane.kind,
        MaterialKind::ThinDielectric {
            ior: 1.5,
            roughness,
            transmission
        }
    );
    assert_eq!(pane.approximation, None, "the extension's model, exactly");
    scene
}

/// The sun-room tests' config in memory: 32×24 at `spp`, `max_depth` 16,
/// `seed` (photons too), `method` and further `sections`.
fn sun_room_config(seed: u32, method: &str, spp: u32, sections: &str) -> LoadedConfig {
    let text = format!(
        "scene = \"in-memory.gltf\"\nseed = {seed}\n[integrator]\nmethod = \"{method}\"\nmax_depth = 16\n\
         [image]\nwidth = 32\nheight = 24\nspp = {spp}\n{sections}"
    );
    LoadedConfig::from_text(&text, Path::new("/in-memory/config.toml"), &[]).unwrap()
}

/// A rough (0.7), partly transmissive (0.6) pane in the sun room's window:
/// it scatters what it transmits, so the sun patch is no longer direct
/// light at the floor (shadow rays stop at the pane) but light sampled at
/// the pane, and photons through it are caustic photons; its diffuse base
/// reflects the rest. Each photon method's image mean, averaged over four
/// seeds, is within 2 % of the path tracer's, and the pane lets in less
/// than the clear smooth one. One photon render's mean is noisy by about
/// 1.2 % here (seeds 1–4), the average by 0.6 %, the path tracer's by
/// 0.1 %.
#[test]
fn a_rough_partly_transmissive_pane_agrees_across_methods() {
    let config = sun_room_config;
    let rough = mean(&render(&config(1, "path", 1024, ""), sun_room_with_pane(0.7, 0.6)));
    let clear = mean(&render(&config(1, "path", 1024, ""), sun_room(true)));
    eprintln!("path: rough partial pane {rough:.5}, clear pane {clear:.5}");
    assert!(rough < 0.9 * clear, "the pane let {rough} in, the clear one {clear}");
    for split in [false, true] {
        let sections = format!(
            "[photons]\nglobal = 400000\ncaustic = 400000\n[split]\nenabled = {split}\n\
             [gather]\nstratified = 64\nexplicit = 256\n"
        );
        let seeds = 1..=4;
        let means: Vec<f64> = seeds
            .map(|seed| {
                mean(&render(
                    &config(seed, "photon", 16, &sections),
                    sun_room_with_pane(0.7, 0.6),
                ))
            })
            .collect();
        let m = means.iter().sum::<f64>() / means.len() as f64;
        assert_agrees(&format!("photon, split {split}, seeds 1–4 {means:.5?}"), m, rough);
    }
}

/// The glazed sun room: each photon method's image mean within 2 % of the
/// path tracer's, and the share of light the pane lets in the same in
/// every method (sunlight at 50° from the pane's normal keeps
/// `1 − F ≈ 0.95` of itself; the indirect light is cut once more on the
/// way out through the window, which nothing reflects back in). The
/// path tracer's mean is noisy by about 0.5 % at this budget, the photon
/// methods' mean of four seeds by about 0.5 %.
#[test]
fn the_glazed_sun_room_agrees_across_methods() {
    let image = "max_depth = 16\n[image]\nwidth = 32\nheight = 24";
    let path = config("path", &format!("{image}\nspp = 1024"), "");
    let path_glazed = mean(&render(&path, sun_room(true)));
    let path_share = path_glazed / mean(&render(&path, sun_room(false)));
    eprintln!("path: glazed {path_glazed:.5}, share {path_share:.4}");
    assert!(
        (0.85..0.97).contains(&path_share),
        "the pane let {path_share:.4} of the light in"
    );
    let photon_methods = [
        "[photons]\nglobal = 200000\ncaustic = 50000\n[split]\nenabled = false\n[gather]\nstratified = 64\n",
        "[photons]\nglobal = 200000\ncaustic = 50000\n[split]\nenabled = true\nemax = 20.0\n[gather]\nstratified = 64\nexplicit = 256\n",
    ];
    // One photon render's mean is noisy by about 1 % here, on top of the
    // traditional estimate's +1.1–1.7 % in this room (records beside the
    // sun patch, tests/BIAS.md): a mean over seeds 1–4, as the rough
    // pane's test takes.
    let mean_over_seeds = |sections: &str, glazed: bool| {
        let seeds = 1..=4u32;
        let n = seeds.clone().count() as f64;
        seeds
            .map(|seed| {
                mean(&render(
                    &sun_room_config(seed, "photon", 16, sections),
                    sun_room(glazed),
                ))
            })
            .sum::<f64>()
            / n
    };
    for sections in photon_methods {
        let m = mean_over_seeds(sections, true);
        let share = m / mean_over_seeds(sections, false);
        assert_agrees(
            &format!("photon {sections:?}: glazed, share {share:.4}"),
            m,
            path_glazed,
        );
        assert!(
            (share / path_share - 1.0).abs() < 0.015,
            "{sections:?}: the pane let {share:.4} in, {path_share:.4} in the path tracer"
        );
    }
}

/// A slab x, z ∈ [−1, 1], y ∈ [0.5, 1.5] of a dielectric of ior 1 (no
/// Fresnel reflection, no bending) with attenuation `sigma` per metre,
/// under an emitter of radiance 1 at y = 3 facing down.
fn slab(sigma: Vec3) -> Scene {
    let mut mesh = box_inward(Vec3::new(-1.0, 0.5, -1.0), Vec3::new(1.0, 1.5, 1.0), 0);
    for t in &mut mesh.indices {
        t.swap(1, 2); // outward: the dielectric's normal points outside
    }
    // The lamp: a floor quad lifted to y = 3 and turned to face down.
    let mut lamp = floor(20.0, 1);
    for p in &mut lamp.positions {
        p.y = 3.0;
    }
    for t in &mut lamp.indices {
        t.swap(1, 2);
    }
    mesh.append(&lamp);
    let glass = Material::lambertian("glass", Vec3::ONE)
        .with_kind(MaterialKind::Dielectric { ior: 1.0 })
        .with_attenuation(sigma);
    SceneBuilder {
        mesh,
        materials: vec![glass, Material::lambertian("lamp", Vec3::ZERO).with_emission(Vec3::ONE)],
        ..Default::default()
    }
    .build(1.0)
}

#[test]
fn a_slab_passes_beer_lambert() {
    let sigma = Vec3::new(0.5, 1.0, 2.0);
    let s = slab(sigma);
    let tracer = PathTracer { max_depth: 8 };
    let mut counts = RayCounts::default();
    for dir in [Vec3::Y, Vec3::new(0.3, 1.0, 0.1), Vec3::new(-0.6, 1.0, 0.5)] {
        let dir = dir.normalize();
        // Unit thickness: the path inside is 1 / cos θ long.
        let expect = (-sigma / dir.y).exp();
        let ray = sl_geometry::Ray::new(Vec3::new(0.1, 0.0, 0.2), dir);
        let l = tracer.li(
            &s,
            &ray,
            &mut sl_geometry::sampling::RandomStream::keyed(1, 2, 3),
            &mut counts,
        );
        assert!(
            (l - expect).abs().max_element() < 1e-4,
            "{dir}: {l} vs exp(−σd) = {expect}"
        );
        // The photon method's camera walk (the specular walk) likewise.
        let fg = FinalGather {
            max_depth: 8,
            gather_rays: 1,
            explicit_rays: 0,
            secondary_within: SECONDARY_WITHIN,
        };
        let maps = PhotonMaps {
            global: None,
            caustic: None,
            high: None,
        };
        let mut rng = sl_geometry::sampling::RandomStream::keyed(1, 2, 3);
        let l = fg.li(&s, &maps, &ray, &mut rng, &mut counts, &mut GatherScratch::default());
        assert!(
            (l - expect).abs().max_element() < 1e-4,
            "final gather {dir}: {l} vs {expect}"
        );
    }
    // A clear slab passes everything.
    let clear = tracer.li(
        &slab(Vec3::ZERO),
        &sl_geometry::Ray::new(Vec3::new(0.1, 0.0, 0.2), Vec3::Y),
        &mut sl_geometry::sampling::RandomStream::keyed(1, 2, 3),
        &mut counts,
    );
    assert!((clear - Vec3::ONE).abs().max_element() < 1e-6);
}
