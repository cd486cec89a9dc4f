//! The example `crates/sl-gather/examples/render_spotlight.rs`, which
//! renders the spotlight room with the split through the library crates
//! only, run at a small size: it draws exactly the image the driver renders
//! from `configs/spotlight-room.toml` — the driver adds no light transport
//! of its own, it maps the config to settings and the stats to the report.

#[allow(dead_code)] // its `main` is the example's command line
#[path = "../../crates/sl-gather/examples/render_spotlight.rs"]
mod render_spotlight;

use crate::workspace_root;
use sl_render::LoadedConfig;

#[test]
fn example_renders_the_spotlight_config_bit_for_bit() {
    let root = workspace_root();
    let (w, h, global) = (24, 18, 20_000);
    let scene = root.join("scenes/spotlight-room.gltf");
    let (pixels, voxels) = render_spotlight::render(&scene, (w, h), global).unwrap();
    let sets = [
        format!("image.width={w}"),
        format!("image.height={h}"),
        format!("photons.global={global}"),
    ];
    let loaded = LoadedConfig::load(&root.join("configs/spotlight-room.toml"), &sets).unwrap();
    let out = sl_render::render(&loaded.without_outputs(), None).unwrap();
    assert_eq!(out.report.counts.split().map(|s| s.high_voxels), Some(voxels));
    assert!(
        voxels > 0,
        "the spotlight's patch on the ceiling is high-energy: the split is on"
    );
    assert!(pixels.iter().any(|p| p.max_element() > 0.0), "a lit room");
    let bits = |p: &[glam::Vec3]| {
        p.iter()
            .flat_map(|v| v.to_array().map(f32::to_bits))
            .collect::<Vec<_>>()
    };
    assert_eq!(
        bits(&out.film.pixels),
        bits(&pixels),
        "the example and the driver differ"
    );
}
