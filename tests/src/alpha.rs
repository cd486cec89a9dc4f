//! Alpha cut-outs end to end (issue 17): a checkerboard-masked sheet
//! between the light and a floor passes half the light in every method,
//! through shadow rays (direct light), gather and explicit rays and photon
//! rays (light bounced off a ceiling above the sheet), and so does a
//! sheet of stochastic opacity ½.

use crate::photon::render;
use crate::*;
use sl_photon::{MapKind, TraceSettings, trace_photons};
use sl_render::LoadedConfig;
use sl_scene::{Alpha, AlphaMode, Texture, TextureInfo, Wrap};
use std::path::Path;

/// The square `[-s, s]²` of the plane y = `y`, facing −y, with texture
/// coordinates `0..uv` across it.
pub(crate) fn sheet(s: f32, y: f32, uv: f32, material: u32) -> TriangleMesh {
    let mut m = TriangleMesh::from_triangles(
        vec![
            Vec3::new(-s, y, -s),
            Vec3::new(s, y, -s),
            Vec3::new(s, y, s),
            Vec3::new(-s, y, s),
        ],
        vec![[0, 1, 2], [0, 2, 3]],
        vec![material; 2],
    );
    m.texcoords = vec![Vec2::ZERO, Vec2::new(uv, 0.0), Vec2::splat(uv), Vec2::new(0.0, uv)];
    m
}

/// A 2×2 checkerboard of alpha 1 and 0, tiled. Bilinear filtering turns
/// each cell of four texel centres into `(1−x)(1−y) + xy`, which is ≥ ½ on
/// exactly half its area (it maps to 1 − itself under x → 1 − x): MASK
/// with cutoff ½ leaves exactly half the sheet.
fn checkerboard() -> Texture<f32> {
    Texture::new(2, 2, vec![1.0, 0.0, 0.0, 1.0]).with_wrap(Wrap::Repeat, Wrap::Repeat)
}

/// What hangs between the light and the floor.
#[derive(Clone, Copy, Debug)]
enum Between {
    Nothing,
    /// A black sheet cut out by the checkerboard (alphaMode MASK).
    Checkerboard,
    /// A black sheet of stochastic opacity ½ (alphaMode BLEND).
    HalfOpaque,
}

/// A floor (albedo ½) at y = 0 seen from 0.6 m above, `between` at
/// y = 1, and either a point light at y = 2 (`bounced` false: the floor
/// is lit directly, through shadow rays) or a wide spot at y = 1.1 aimed up at
/// a ceiling at y = 2 (`bounced`: the floor is lit by the ceiling, through
/// gather, explicit and photon rays).
fn scene(between: Between, bounced: bool) -> Scene {
    let mut black = Material::lambertian("sheet", Vec3::ZERO);
    black.alpha = match between {
        Between::Nothing => Alpha::OPAQUE,
        Between::Checkerboard => Alpha {
            mode: AlphaMode::Mask { cutoff: 0.5 },
            factor: 1.0,
            texture: Some(TextureInfo::new(0)),
        },
        Between::HalfOpaque => Alpha {
            mode: AlphaMode::Blend,
            factor: 0.5,
            texture: None,
        },
    };
    let sheet = (!matches!(between, Between::Nothing)).then_some(black);
    light_over_sheet(sheet, bounced, vec![checkerboard()])
}

/// A floor (albedo ½) at y = 0 seen from 0.6 m above, a sheet of material
/// `between` at y = 1 (none when `None`; 32 texture repeats across it, 64
/// checker cells of 12.5 cm), and either a point light at y = 2
/// (`bounced` false: direct light, through shadow rays) or a wide spot at
/// y = 1.1 aimed up at a ceiling at y = 2 (`bounced`: the floor is lit by
/// the ceiling, through gather, explicit and photon rays). The sheet's
/// material may read `alpha_textures`.
pub(crate) fn light_over_sheet(between: Option<Material>, bounced: bool, alpha_textures: Vec<Texture<f32>>) -> Scene {
    let mut mesh = floor(3.0, 0);
    let mut lights = Vec::new();
    if bounced {
        mesh.append(&sheet(4.0, 2.0, 1.0, 1));
        // A wide cone just above the sheet lights most of the ceiling
        // evenly (a small bright disc would make the ratio noisy).
        lights.push(Light::spot(
            Vec3::new(0.0, 1.1, 0.0),
            Vec3::Y,
            Vec3::splat(10.0),
            1.2,
            1.35,
        ));
    } else {
        lights.push(Light::Point {
            position: Vec3::new(0.0, 2.0, 0.0),
            intensity: Vec3::splat(10.0),
        });
    }
    let mut materials = vec![
        Material::lambertian("floor", Vec3::splat(0.5)),
        Material::lambertian("ceiling", Vec3::splat(0.8)),
    ];
    if let Some(m) = between {
        mesh.append(&sheet(4.0, 1.0, 32.0, 2));
        materials.push(m);
    }
    SceneBuilder {
        mesh,
        materials,
        alpha_textures,
        lights,
        camera: Some(Camera::look_at(Vec3::new(0.0, 0.6, 0.0), Vec3::ZERO, Vec3::Z, 1.2)),
        ..Default::default()
    }
    .build(1.0)
}

/// The image mean with `between` over the mean with nothing between, for
/// the `[integrator]` method `method` and the sections `sections`.
fn passed_share(between: Between, bounced: bool, method: &str, sections: &str) -> f64 {
    let text = format!(
        "scene = \"in-memory.gltf\"\n[integrator]\nmethod = \"{method}\"\nmax_depth = 2\n\
         [image]\nwidth = 32\nheight = 32\nspp = 32\n{sections}"
    );
    let cfg = LoadedConfig::from_text(&text, Path::new("/in-memory/config.toml"), &[]).unwrap();
    mean(&render(&cfg, scene(between, bounced))) / mean(&render(&cfg, scene(Between::Nothing, bounced)))
}

/// Every method, the direct and the bounced scene, both alpha modes: half
/// the light passes. The tolerance is about 3σ of the ratio's noise at
/// these budgets; an ignored mask gives 0 (black sheet), a sheet that lets
/// everything through 1.
#[test]
fn a_checkerboard_mask_passes_half_the_light_in_every_method() {
    let methods = [
        ("path", ""),
        (
            "photon",
            "[photons]\nglobal = 200000\n[split]\nenabled = false\n[gather]\nstratified = 64\n",
        ),
        (
            "photon",
            "[photons]\nglobal = 200000\n[split]\nenabled = true\n[gather]\nstratified = 32\nexplicit = 64\n",
        ),
    ];
    for (method, sections) in methods {
        for bounced in [false, true] {
            for between in [Between::Checkerboard, Between::HalfOpaque] {
                let share = passed_share(between, bounced, method, sections);
                eprintln!("{method} {sections:?} {between:?} bounced {bounced}: share {share:.4}");
                assert!(
                    (share - 0.5).abs() < 0.04,
                    "{method} {sections:?}, {between:?}, bounced {bounced}: {share:.4} of the light passed"
                );
            }
        }
    }
}

/// Photon rays: the flux stored on the floor behind the checkerboard is
/// half of what lands there with nothing between (σ of the share about
/// 0.2 % at this count).
#[test]
fn photons_pass_a_checkerboard_mask_half_the_time() {
    let floor_flux = |between| {
        let s = scene(between, false);
        let traced = trace_photons(
            &s,
            &TraceSettings {
                emitted: 200_000,
                seed: 3,
                max_depth: 0,
                kind: MapKind::Global,
                pilot: 0,
            },
        );
        // The floor's photons (y = 0): the sheet keeps the ones it stops.
        let on_floor = traced.photons.iter().filter(|p| p.position.y < 0.5);
        on_floor.map(|p| p.flux().x as f64).sum::<f64>()
    };
    for between in [Between::Checkerboard, Between::HalfOpaque] {
        let share = floor_flux(between) / floor_flux(Between::Nothing);
        eprintln!("photons {between:?}: share {share:.4}");
        assert!((share - 0.5).abs() < 0.01, "{between:?}: {share:.4}");
    }
}
