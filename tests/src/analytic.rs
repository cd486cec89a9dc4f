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
