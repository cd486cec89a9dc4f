//! Regression tests, one per bug the stability suite (`stress`) found,
//! each named after the bug with a line on what broke.

use crate::stress::{
    default_settings_toml, huge_and_tiny, light_in_closed_box_scene, mirror_box_scene, mirror_box_settings_toml,
    spot_room, spot_room_plus,
};
use crate::*;
use glam::Vec3;
use sl_photon::{Estimate, Photon, PhotonMap, PrecomputedIrradiance};
use sl_testkit::stability::METHODS;

fn photon_methods() -> impl Iterator<Item = &'static sl_testkit::stability::MethodSpec> {
    METHODS.iter().filter(|m| m.name != "path")
}

/// Final gathering followed mirror and glass chains without Russian
/// roulette: in a box of mirrors every camera ray made `max_depth`
/// (100 000) bounces — 190 s for a 16×16 image instead of 0.06 s.
#[test]
fn mirror_chains_in_final_gathering_end_by_russian_roulette() {
    for m in photon_methods() {
        let out = crate::stress::render(mirror_box_scene(), m, &mirror_box_settings_toml()).unwrap();
        let rays = &out.report.counts.rays;
        let (camera, bounce) = (rays.by_kind.camera as f64, rays.by_kind.bounce as f64);
        // Σ 0.9ⁿ: about 10 bounces per camera ray, not 100 000.
        assert!(
            bounce < 30.0 * camera,
            "{}: {bounce} bounces for {camera} camera rays",
            m.name
        );
    }
}

/// Precomputed-irradiance lookups took the nearest record even behind a
/// wall: a light inside a closed box lit the floor outside it (up to 32
/// W/sr/m²), a one-polygon wall let light through to a dark room.
#[test]
fn precomputed_irradiance_does_not_leak_through_walls() {
    for m in photon_methods() {
        let film = crate::stress::render(light_in_closed_box_scene(), m, &default_settings_toml())
            .unwrap()
            .film;
        let max = film.pixels.iter().map(|p| p.max_element()).fold(0.0f32, f32::max);
        assert_eq!(max, 0.0, "{}: light leaked out of the closed box", m.name);
    }
}

/// The automatic estimate radius and voxel size came from the scene's
/// total area: a 100 km ground outside a closed room (never lit) made them
/// huge and biased the room's image by 55 %.
#[test]
fn unlit_huge_geometry_does_not_inflate_the_automatic_radius() {
    for m in photon_methods() {
        let radius = |scene: Scene| {
            let out = crate::stress::render(scene, m, &default_settings_toml()).unwrap();
            out.report.counts.pass1.unwrap().photons.max_radius
        };
        let clean = radius(spot_room(1.0, 100.0));
        let huge = radius(spot_room_plus(huge_and_tiny()));
        assert!(
            (huge / clean - 1.0).abs() < 0.2,
            "{}: radius {huge} with the huge ground vs {clean}",
            m.name
        );
    }
}

/// A precomputed-irradiance record served every point nearer to it than
/// to any other record, far outside the disc its estimate covered: the
/// record of a 4 mm spot (coincident photons, a huge irradiance) lit the
/// floor around it, and the split rendered a 10 mrad spot 41 % too bright.
#[test]
fn a_bright_spot_record_does_not_serve_points_outside_its_disc() {
    // A dim floor photon every 10 cm, and 1000 photons on one point.
    let mut photons: Vec<Photon> = (0..100u32)
        .map(|i| {
            Photon::new(
                Vec3::new((i % 10) as f32 * 0.1, 0.0, (i / 10) as f32 * 0.1),
                Vec3::Y,
                Vec3::splat(1e-3),
                Vec3::Y,
                0,
            )
        })
        .collect();
    photons
        .extend((0..1000u32).map(|_| Photon::new(Vec3::new(0.55, 0.0, 0.55), Vec3::Y, Vec3::splat(1e-3), Vec3::Y, 0)));
    let map = PhotonMap::new(photons, 1100);
    // Records at every other photon (with one at every photon there are
    // none: a lookup is the density estimate at its own point).
    let pre = PrecomputedIrradiance::build(map, 2, &Estimate { k: 10, max_radius: 0.5 });
    let mut s = Vec::new();
    // A bare floor: nothing bounds the discs.
    let bvh = sl_geometry::Bvh::build(sl_geometry::TriangleMesh::from_triangles(
        vec![
            Vec3::new(-1.0, 0.0, -1.0),
            Vec3::new(2.0, 0.0, -1.0),
            Vec3::new(-1.0, 0.0, 2.0),
        ],
        vec![[0, 2, 1]],
        vec![0],
    ));
    let spot = pre.lookup(Vec3::new(0.55, 0.0, 0.55), Vec3::Y, &bvh, &mut s).x;
    // 2 cm from the spot: the floor's irradiance, not the spot's.
    let beside = pre.lookup(Vec3::new(0.57, 0.0, 0.55), Vec3::Y, &bvh, &mut s).x;
    assert!(spot > 1e3 * beside, "spot {spot}, beside {beside}");
}
