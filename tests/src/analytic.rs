//! Scenes with a known answer.

use crate::*;
use std::f32::consts::PI;

fn check_furnace(rho: f32, le: f32, spp: u32, tolerance: f64) {
    let scene = furnace(rho, le);
    let film = path_trace(&scene, 16, 16, spp, 3, 100_000);
    let expect = (le / (1.0 - rho)) as f64;
    let m = mean(&film);
    assert!(
        ((m - expect) / expect).abs() < tolerance,
        "furnace ρ={rho}: mean {m} vs {expect}"
    );
    // Every 4×4 block (uniform everywhere: a wrong direction or wall
    // would show), with room for the block's own noise.
    for by in 0..4 {
        for bx in 0..4 {
            let mut sum = 0.0f64;
            for y in 0..4 {
                for x in 0..4 {
                    sum += film.get(bx * 4 + x, by * 4 + y).x as f64 / 16.0;
                }
            }
            assert!(
                ((sum - expect) / expect).abs() < 4.0 * tolerance,
                "block ({bx},{by}): {sum} vs {expect}"
            );
        }
    }
}

#[test]
fn furnace_albedo_half_gives_twice_the_emission() {
    check_furnace(0.5, 1.0, 64, 0.01);
}

#[test]
fn furnace_albedo_095_gives_twenty_times_the_emission() {
    check_furnace(0.95, 0.5, 256, 0.01);
}

#[test]
fn furnace_fails_when_bounces_are_cut() {
    // The check above must be able to fail: 4 bounces lose ρ⁵ of the answer.
    let scene = furnace(0.95, 0.5);
    let film = path_trace(&scene, 8, 8, 16, 3, 4);
    assert!(mean(&film) < 0.5 / 0.05 * 0.9);
}

/// Radiance of a Lambertian plane under a point light: ρ/π · I cosθ / d².
#[test]
fn point_light_over_plane_matches_the_analytic_radiance() {
    let (rho, intensity, h) = (0.6, 25.0, 2.0);
    // Looking straight down from 1 m above the floor with a narrow view, so
    // each pixel covers a small patch of the floor.
    let camera = Camera::look_at(Vec3::new(0.5, 1.0, 0.0), Vec3::new(0.5, 0.0, 0.0), Vec3::Z, 1.2);
    let scene = point_over_plane(rho, intensity, h, camera);
    let (w, hgt) = (64, 64);
    let film = path_trace(&scene, w, hgt, 16, 5, 1);
    for &(px, py) in &[(32u32, 32u32), (5, 7), (60, 30), (20, 58)] {
        // The floor point seen through the pixel centre.
        let ray = scene
            .camera
            .generate_ray(Vec2::new(px as f32 + 0.5, py as f32 + 0.5), w, hgt);
        let t = -ray.origin.y / ray.dir.y;
        let p = ray.at(t);
        let to_light = Vec3::new(0.0, h, 0.0) - p;
        let d2 = to_light.length_squared();
        let cos = to_light.y / d2.sqrt();
        let expect = rho / PI * intensity * cos / d2;
        let got = film.get(px, py).x;
        assert!(
            ((got - expect) / expect).abs() < 0.01,
            "pixel ({px},{py}): {got} vs {expect}"
        );
    }
}

/// The mean lookup of a furnace's records over `m` points `at` draws
/// (position and normal, from a random stream), over the irradiance there,
/// `π·Le/(1 − ρ)`; records estimated afresh (they memoise their estimates
/// at the first lookup) against `bvh`.
fn furnace_lookup_ratio(
    scene: &Scene,
    settings: &sl_gather::PhotonSettings,
    expect: f64,
    bvh: &sl_geometry::Bvh,
    mut at: impl FnMut(&mut sl_geometry::sampling::RandomStream) -> (Vec3, Vec3),
) -> f64 {
    let (pass, _) = sl_gather::PhotonPass::build(scene, settings);
    let pre = pass.irradiance.as_ref().expect("records");
    let mut q = sl_geometry::sampling::RandomStream::keyed(3, 1, 0);
    let (mut s, m) = (Vec::new(), 40_000);
    let sum: f64 = (0..m)
        .map(|_| {
            let (x, n) = at(&mut q);
            pre.lookup_visible(x, n, bvh, &mut s).x as f64
        })
        .sum();
    sum / m as f64 / expect
}

/// A point of the square `[−1, 1]²` within `band` of its edges (`near`)
/// or at least `margin` from them.
fn square_point(q: &mut sl_geometry::sampling::RandomStream, near: bool, band: f32, margin: f32) -> (f32, f32) {
    let (mut u, mut v) = (q.uniform() * 2.0 - 1.0, q.uniform() * 2.0 - 1.0);
    if near {
        let d = 1.0 - q.uniform() * band;
        match ((q.uniform() * 4.0) as usize).min(3) {
            0 => u = d,
            1 => u = -d,
            2 => v = d,
            _ => v = -d,
        }
    } else {
        (u, v) = (u * (1.0 - margin), v * (1.0 - margin));
    }
    (u, v)
}

/// The furnace's photon map (issue 12's seam loss): the incident
/// irradiance is `π·Le/(1 − ρ)` on every surface, up to its edges — where
/// a wall stands across an estimate's disc (the box's faces meet) or the
/// surface ends in the air (a 4 cm slab hung inside, like a door leaf:
/// every surface emits and reflects alike, so the radiance is still
/// uniform). Records within half a lookup radius of the edges read it
/// within 3.5 % (their mean over 40,000 lookups; measured at 1 M / 200 k
/// photons: box 1.009 / 1.008, slab 0.985 / 0.975 — at 200 k the disc is
/// wider than the slab is thick), the middles within 1.5 % (box 1.000 /
/// 1.000, slab 1.003 / 1.001). Blind to the walls and edges (an empty
/// BVH), the edge bands read more than 10 % dark (box 0.751 / 0.746, slab
/// 0.714 / 0.695): half of an edge's disc holds no photon of its face.
#[test]
fn furnace_records_read_its_irradiance_up_to_walls_and_edges() {
    use sl_geometry::Bvh;
    let (rho, le) = (0.5f32, 1.0f32);
    let expect = std::f64::consts::PI * (le / (1.0 - rho)) as f64;
    let blind = Bvh::build(TriangleMesh::default());
    // The slab, wound outwards: x ∈ [−0.5, 0.5], y ∈ [−0.4, 0.4], z ∈ ±0.02.
    let slab = box_inward(Vec3::new(-0.5, -0.4, -0.02), Vec3::new(0.5, 0.4, 0.02), 0);
    let outward: Vec<[u32; 3]> = slab.indices.iter().map(|t| [t[0], t[2], t[1]]).collect();
    let scene = furnace_around(
        rho,
        le,
        &TriangleMesh::from_triangles(slab.positions.clone(), outward, vec![0; slab.len()]),
    );
    for global in [1_000_000u64, 200_000] {
        let settings = sl_gather::PhotonSettings {
            global,
            caustic: 0,
            max_depth: 1000,
            ..Default::default()
        };
        let r = sl_gather::PhotonPass::build(&scene, &settings).0.estimate.max_radius;
        // A box face `f` (axis f / 2, side f % 2) with its inward normal;
        // the slab's two large faces.
        let on_box = |near: bool| {
            move |q: &mut sl_geometry::sampling::RandomStream| {
                let f = ((q.uniform() * 6.0) as usize).min(5);
                let (u, v) = square_point(q, near, 0.5 * r, 2.0 * r);
                let (axis, side) = (f / 2, if f.is_multiple_of(2) { -1.0 } else { 1.0 });
                let (mut p, mut n) = ([0.0f32; 3], [0.0f32; 3]);
                (p[axis], p[(axis + 1) % 3], p[(axis + 2) % 3], n[axis]) = (side, u, v, -side);
                (Vec3::from(p), Vec3::from(n))
            }
        };
        let on_slab = |near: bool| {
            move |q: &mut sl_geometry::sampling::RandomStream| {
                let side = if q.uniform() < 0.5 { -1.0f32 } else { 1.0 };
                let (u, v) = square_point(q, near, 0.5 * r / 0.5, 2.5 * r / 0.4);
                (Vec3::new(0.5 * u, 0.4 * v, 0.02 * side), Vec3::Z * side)
            }
        };
        for (name, middle, edges, blind_edges) in [
            (
                "box",
                furnace_lookup_ratio(&scene, &settings, expect, &scene.bvh, on_box(false)),
                furnace_lookup_ratio(&scene, &settings, expect, &scene.bvh, on_box(true)),
                furnace_lookup_ratio(&scene, &settings, expect, &blind, on_box(true)),
            ),
            (
                "slab",
                furnace_lookup_ratio(&scene, &settings, expect, &scene.bvh, on_slab(false)),
                furnace_lookup_ratio(&scene, &settings, expect, &scene.bvh, on_slab(true)),
                furnace_lookup_ratio(&scene, &settings, expect, &blind, on_slab(true)),
            ),
        ] {
            let at = format!("{global} photons, the {name}'s");
            assert!((middle - 1.0).abs() < 0.015, "{at} middles: {middle} of π·Le/(1 − ρ)");
            assert!((edges - 1.0).abs() < 0.035, "{at} edges: {edges} of π·Le/(1 − ρ)");
            assert!(blind_edges < 0.9, "{at} edges blind to them: {blind_edges}");
        }
    }
}
