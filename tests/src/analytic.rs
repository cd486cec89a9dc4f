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

/// The furnace's photon map (issue 12's seam loss): the incident
/// irradiance is `π·Le/(1 − ρ)` on every wall, up to its edges and into its
/// corners. Records within half a lookup radius of a face's edge — where
/// the neighbouring face stands across their discs — read it within 2.5 %
/// (their mean over 40,000 lookups; the photons' noise there is about 1 %);
/// the face's middle within 1.5 %. Blind to the walls (an empty BVH), the
/// same bands read more than 10 % dark: half of an edge's disc holds no
/// photon of its face.
#[test]
fn furnace_records_read_its_irradiance_up_to_the_walls() {
    use sl_geometry::Bvh;
    let (rho, le) = (0.5f32, 1.0f32);
    let scene = furnace(rho, le);
    let expect = std::f64::consts::PI * (le / (1.0 - rho)) as f64;
    let settings = sl_gather::PhotonSettings {
        global: 1_000_000,
        caustic: 0,
        max_depth: 1000,
        ..Default::default()
    };
    let (pass, _) = sl_gather::PhotonPass::build(&scene, &settings);
    let r = pass.estimate.max_radius;
    // The box is [−1, 1]³: a point on face `f` (axis f / 2, side f % 2) at
    // in-face coordinates (u, v) ∈ [−1, 1]², and the inward normal.
    let on_face = |f: usize, u: f32, v: f32| {
        let (axis, side) = (f / 2, if f.is_multiple_of(2) { -1.0 } else { 1.0 });
        let mut p = [0.0f32; 3];
        p[axis] = side;
        p[(axis + 1) % 3] = u;
        p[(axis + 2) % 3] = v;
        let mut n = [0.0f32; 3];
        n[axis] = -side;
        (Vec3::from(p), Vec3::from(n))
    };
    // Mean lookup over points within `band` of a face's edge (`near`) or
    // at least 2r from every edge, with fresh records for each BVH (they
    // memoise their estimates at the first lookup).
    let mean_ratio = |bvh: &Bvh, near: bool| {
        let (pass, _) = sl_gather::PhotonPass::build(&scene, &settings);
        let pre = pass.irradiance.as_ref().expect("records");
        let mut q = sl_geometry::sampling::RandomStream::keyed(3, 1, 0);
        let (mut s, m, band) = (Vec::new(), 40_000, 0.5 * r);
        let sum: f64 = (0..m)
            .map(|_| {
                let f = ((q.uniform() * 6.0) as usize).min(5);
                let (mut u, mut v) = (q.uniform() * 2.0 - 1.0, q.uniform() * 2.0 - 1.0);
                if near {
                    // Onto one of the four edges' bands.
                    let d = 1.0 - q.uniform() * band;
                    match ((q.uniform() * 4.0) as usize).min(3) {
                        0 => u = d,
                        1 => u = -d,
                        2 => v = d,
                        _ => v = -d,
                    }
                } else {
                    let inner = 1.0 - 2.0 * r;
                    (u, v) = (u * inner, v * inner);
                }
                let (x, n) = on_face(f, u, v);
                pre.lookup_visible(x, n, bvh, &mut s).x as f64
            })
            .sum();
        sum / m as f64 / expect
    };
    let middle = mean_ratio(&scene.bvh, false);
    let edges = mean_ratio(&scene.bvh, true);
    assert!(
        (middle - 1.0).abs() < 0.015,
        "a face's middle: {middle} of π·Le/(1 − ρ)"
    );
    assert!((edges - 1.0).abs() < 0.025, "a face's edges: {edges} of π·Le/(1 − ρ)");
    let blind = mean_ratio(&Bvh::build(TriangleMesh::default()), true);
    assert!(blind < 0.9, "blind to the walls, a face's edges: {blind}");
}
