//! Agreement with an independent renderer: Mitsuba 3's path tracer on the
//! Cornell box of `scenes/cornell-area.gltf` (see tests/references/README.md).

use crate::*;
use sl_render::output::read_exr;

/// Mean of each `block × block` block of pixels.
fn block_means(film: &Film, block: u32) -> Vec<Vec3> {
    let (bx, by) = (film.width / block, film.height / block);
    let mut out = vec![Vec3::ZERO; (bx * by) as usize];
    for y in 0..by * block {
        for x in 0..bx * block {
            out[((y / block) * bx + x / block) as usize] += film.get(x, y) / (block * block) as f32;
        }
    }
    out
}

#[test]
fn path_tracer_matches_the_independent_reference() {
    let root = workspace_root();
    let scene = sl_render::load_scene(&root.join("scenes/cornell-area.gltf"), 160, 120).unwrap();
    let reference = read_exr(&root.join("tests/references/cornell-area.ref.exr")).unwrap();
    let film = path_trace(&scene, 160, 120, 256, 11, 64);
    // Pixel noise: Mitsuba itself measures relMSE 8.1e-4 at 256 spp; a
    // convention error (emission, camera, albedo) gives 1e-2 and more.
    let e = sl_render::image_error(&film, &reference);
    assert!(e.relmse < 1.3e-3, "relMSE {} at 256 spp", e.relmse);
    // Bias: 20×20-pixel block means average the noise away (~0.2 %), so a
    // systematic difference of 1.5 % in any region fails.
    for (i, (a, b)) in block_means(&film, 20)
        .iter()
        .zip(block_means(&reference, 20))
        .enumerate()
    {
        for c in 0..3 {
            let rel = (a[c] - b[c]).abs() / b[c].max(0.02);
            assert!(rel < 0.015, "block {i} channel {c}: {} vs reference {}", a[c], b[c]);
        }
    }
}
