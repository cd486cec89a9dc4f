//! Renders the spotlight room (`scenes/spotlight-room.gltf`) with the
//! low/high split — pass 1, then final gathering with explicit rays — to
//! an EXR, with the library crates only (no sl-render): the settings of
//! `configs/spotlight-room.toml`, so it draws the same image bit for bit.
//!
//! `cargo run --release -p sl-gather --example render_spotlight -- OUT.exr [WIDTH HEIGHT]`

use glam::{DVec3, Vec2, Vec3};
use rayon::prelude::*;
use sl_gather::{
    EavgRule, ExplicitTarget, FinalGather, GatherScratch, PhotonPass, PhotonSettings, RayCounts, SECONDARY_WITHIN,
    SplitRule, VoxelSelection,
};
use sl_geometry::sampling::RandomStream;
use sl_scene::{ImportOptions, load_gltf};
use std::path::Path;

/// Camera samples per pixel, and the gather and explicit rays per pixel
/// shared among them (the config's `[image] spp`, `[gather]` counts).
const SPP: u32 = 4;
const STRATIFIED: u32 = 48;
const EXPLICIT: u32 = 230;

/// Renders `scene` at `width × height` from `global` photons: the pixels,
/// row-major from the top left, and the number of high-energy voxels.
pub fn render(scene: &Path, (width, height): (u32, u32), global: u64) -> Result<(Vec<Vec3>, usize), String> {
    let aspect = width as f32 / height as f32;
    let scene = load_gltf(scene, &ImportOptions { aspect }).map_err(|e| e.to_string())?;
    // The config's defaults (the split on, Emax = 10 Eavg with Eavg from
    // what the camera sees at this aspect, 16 bounces, seed 1).
    let defaults = PhotonSettings::default();
    let settings = PhotonSettings {
        global,
        split: defaults.split.map(|rule| SplitRule {
            eavg: EavgRule::Importance { aspect },
            ..rule
        }),
        ..defaults
    };
    let (pass, stats) = PhotonPass::build(&scene, &settings);
    // The config's `selection = "contribution"`: no visibility to learn.
    let maps = pass.maps(VoxelSelection::Contribution, ExplicitTarget::Photon, None);
    let gather = FinalGather {
        max_depth: settings.max_depth,
        gather_rays: (STRATIFIED / SPP).max(1),
        explicit_rays: (EXPLICIT / SPP).max(1),
        secondary_within: SECONDARY_WITHIN,
    };
    // One random stream per pixel, keyed by its index (purpose 1: camera
    // samples), each sample jittered in the pixel; means summed in f64.
    let pixel = |i: u32| {
        let mut rng = RandomStream::keyed(settings.seed, 1, i as u64);
        let mut scratch = GatherScratch::default();
        let mut sum = DVec3::ZERO;
        for _ in 0..SPP {
            let film = Vec2::new((i % width) as f32, (i / width) as f32) + rng.uniform2();
            let ray = scene.camera.generate_ray(film, width, height);
            let l = gather.li(&scene, &maps, &ray, &mut rng, &mut RayCounts::default(), &mut scratch);
            sum += if l.is_finite() { l.as_dvec3() } else { DVec3::ZERO };
        }
        (sum / SPP as f64).as_vec3()
    };
    let pixels = (0..width * height).into_par_iter().map(pixel).collect();
    Ok((pixels, stats.split.map_or(0, |s| s.high_voxels)))
}

fn main() -> Result<(), String> {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let out = args.first().ok_or("usage: render_spotlight OUT.exr [WIDTH HEIGHT]")?;
    let size: Vec<u32> = args[1..]
        .iter()
        .map(|a| a.parse().map_err(|e| format!("{a}: {e}")))
        .collect::<Result<_, _>>()?;
    let (w, h) = (*size.first().unwrap_or(&320), *size.get(1).unwrap_or(&240));
    let scene = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../scenes/spotlight-room.gltf");
    let (pixels, voxels) = render(&scene, (w, h), 500_000)?;
    let rgb = |x: usize, y: usize| <(f32, f32, f32)>::from(pixels[y * w as usize + x].to_array());
    // Written to a temporary and renamed: a failed run leaves no half file.
    let tmp = format!("{out}.tmp.exr");
    exr::prelude::write_rgb_file(&tmp, w as usize, h as usize, rgb)
        .and_then(|()| Ok(std::fs::rename(&tmp, out)?))
        .map_err(|e| format!("{out}: {e}"))?;
    println!("wrote {out} ({w}×{h}, {voxels} high-energy voxels)");
    Ok(())
}
