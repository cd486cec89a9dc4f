//! The scenes `cargo xtask scenes` writes into `scenes/`: one function per
//! scene building a [`GltfBuilder`], all listed in [`ALL`].
//!
//! To add a scene, write a function here and add a line to [`ALL`]. Units
//! are metres; +Y is up. Walls of a room are boxes with inward faces, objects
//! boxes with outward faces, so every front face looks into the room.

use std::f64::consts::PI;

use glam::{DVec3, Vec3};

use crate::gltf_writer::{Camera, GltfBuilder, Light, Material, Transform};
use crate::mesh::{Face, Facing, MeshData};

/// A named scene and the function that builds it.
pub struct SceneSpec {
    /// File stem in `scenes/` (`NAME.gltf`, `NAME.bin`).
    pub name: &'static str,
    /// Builds the scene.
    pub build: fn() -> GltfBuilder,
}

/// Every generated scene, in the order they are written.
pub const ALL: &[SceneSpec] = &[
    SceneSpec {
        name: "cornell-box",
        build: cornell_box,
    },
    SceneSpec {
        name: "spotlight-room",
        build: spotlight_room,
    },
];

fn degrees(d: f64) -> f64 {
    d * PI / 180.0
}

/// The Cornell box of `/work/shared/scenes/cornell-area.gltf` with the same
/// geometry, materials, light and camera: a 1 m box (x, z ∈ [−0.5, 0.5],
/// y ∈ [0, 1]) open at +z, lit by a 0.25 × 0.2 m emissive quad of radiance
/// 15 W/sr/m² facing down just under the ceiling. Intended 160×120.
fn cornell_box() -> GltfBuilder {
    let mut b = GltfBuilder::new(
        "cornell-box",
        "Cornell box, 1 m, open front (+z): white floor, ceiling and back wall, red left \
         wall, green right wall, two white blocks. Lit only by a 0.25 x 0.2 m emissive quad \
         under the ceiling facing down, radiance 15 W/sr/m^2. All Lambertian. Camera at \
         z = 1.9 m looking down -z. Intended 160x120. Same geometry as cornell-area.gltf.",
    );
    let white = b.add_material(Material::lambertian("white", [0.725, 0.71, 0.68]));
    let red = b.add_material(Material::lambertian("red", [0.63, 0.065, 0.05]));
    let green = b.add_material(Material::lambertian("green", [0.14, 0.45, 0.091]));
    let light = b.add_material(Material::emitter("light", [15.0; 3]));

    let (min, max) = (Vec3::new(-0.5, 0.0, -0.5), Vec3::new(0.5, 1.0, 0.5));
    let wall = |face| MeshData::aabb_faces(min, max, Facing::Inward, &[face]);
    let here = Transform::IDENTITY;
    b.add_object("wall_floor", wall(Face::NegY), white, here);
    b.add_object("wall_ceiling", wall(Face::PosY), white, here);
    b.add_object("wall_back", wall(Face::NegZ), white, here);
    b.add_object("wall_left", wall(Face::NegX), red, here);
    b.add_object("wall_right", wall(Face::PosX), green, here);
    // u × v = X × Z = −Y: the quad emits downwards.
    let quad = MeshData::rect(Vec3::new(0.0, 0.995, 0.0), 0.125 * Vec3::X, 0.1 * Vec3::Z);
    b.add_object("light_quad", quad, light, here);

    let unit_cube = || MeshData::cuboid(Vec3::ONE, Facing::Outward);
    b.add_object(
        "tall_block",
        unit_cube(),
        white,
        Transform::from_translation(DVec3::new(-0.17, 0.3, -0.15))
            .rotated_y(degrees(18.0))
            .with_scale(DVec3::new(0.29, 0.6, 0.29)),
    );
    b.add_object(
        "short_block",
        unit_cube(),
        white,
        Transform::from_translation(DVec3::new(0.18, 0.15, 0.15))
            .rotated_y(degrees(-17.0))
            .with_scale(DVec3::new(0.29, 0.3, 0.29)),
    );

    b.add_camera(
        Camera::perspective("camera", degrees(40.0), 4.0 / 3.0),
        Transform::from_translation(DVec3::new(0.0, 0.5, 1.9)),
    );
    b
}

/// Room of the spotlight scene: x ∈ [−3, 3], y ∈ [0, 3], z ∈ [−2.5, 2.5].
const ROOM_MIN: Vec3 = Vec3::new(-3.0, 0.0, -2.5);
const ROOM_MAX: Vec3 = Vec3::new(3.0, 3.0, 2.5);
/// Where the spot light stands (on top of its lamp stand) and its intensity.
const SPOT_POSITION: DVec3 = DVec3::new(0.5, 0.52, -1.0);
const SPOT_INTENSITY: f64 = 1500.0; // W/sr → 1500 / 2.48² ≈ 244 W/m² at the ceiling

/// The paper's strong secondary light (its Fig. 3 setting): a closed
/// 6 × 3 × 5 m room lit only by a narrow spot light standing low and aimed
/// straight up, so nearly all light reaching the room comes from the bright
/// spot it makes on the ceiling. Camera inside the room. Intended 320×240.
fn spotlight_room() -> GltfBuilder {
    let ceiling_distance = f64::from(ROOM_MAX.y) - SPOT_POSITION.y;
    let ceiling_irradiance = SPOT_INTENSITY / (ceiling_distance * ceiling_distance);
    let mut b = GltfBuilder::new(
        "spotlight-room",
        &format!(
            "Closed room 6 x 3 x 5 m (x in [-3,3], y in [0,3], z in [-2.5,2.5]), all walls \
             facing inward: white walls and ceiling (albedo 0.75), terracotta left wall, grey \
             floor; a table, a cabinet, a cube and a lamp stand on the floor. Lit ONLY by a \
             spot light ({SPOT_INTENSITY} W/sr, cone 0.2/0.25 rad) standing on the lamp stand \
             at y = {} m and aimed straight up: the ceiling spot (~{ceiling_irradiance:.0} \
             W/m^2 at its centre) is a strong secondary light that lights the room \
             indirectly. Camera inside near the front wall. Intended 320x240.",
            SPOT_POSITION.y
        ),
    );
    let white = b.add_material(Material::lambertian("wall_white", [0.75; 3]));
    let terracotta = b.add_material(Material::lambertian("wall_terracotta", [0.7, 0.28, 0.2]));
    let floor = b.add_material(Material::lambertian("floor_grey", [0.55, 0.5, 0.45]));
    let wood = b.add_material(Material::lambertian("wood", [0.6, 0.45, 0.3]));
    let green = b.add_material(Material::lambertian("green", [0.25, 0.5, 0.3]));
    let dark = b.add_material(Material::lambertian("dark_grey", [0.15; 3]));

    let room = |faces: &[Face]| MeshData::aabb_faces(ROOM_MIN, ROOM_MAX, Facing::Inward, faces);
    let here = Transform::IDENTITY;
    b.add_object(
        "walls",
        room(&[Face::PosY, Face::NegZ, Face::PosZ, Face::PosX]),
        white,
        here,
    );
    b.add_object("wall_left", room(&[Face::NegX]), terracotta, here);
    b.add_object("floor", room(&[Face::NegY]), floor, here);

    // A box of `size` standing on the floor at (x, z), turned `turn` degrees.
    let mut standing = |name: &str, size: Vec3, x: f64, z: f64, turn: f64, material| {
        let centre = DVec3::new(x, 0.5 * f64::from(size.y), z);
        let place = Transform::from_translation(centre).rotated_y(degrees(turn));
        b.add_object(name, MeshData::cuboid(size, Facing::Outward), material, place);
    };
    standing("table", Vec3::new(1.2, 0.75, 0.8), -1.6, -1.3, 15.0, wood);
    standing("cabinet", Vec3::new(0.6, 1.8, 0.5), 2.2, -1.9, -20.0, white);
    standing("cube", Vec3::splat(0.5), -0.3, -0.4, 35.0, green);
    let stand_height = (SPOT_POSITION.y - 0.02) as f32;
    standing(
        "lamp_stand",
        Vec3::new(0.2, stand_height, 0.2),
        SPOT_POSITION.x,
        SPOT_POSITION.z,
        0.0,
        dark,
    );

    b.add_light(
        Light::spot("spot", SPOT_INTENSITY, 0.2, 0.25),
        Transform::aim(SPOT_POSITION, DVec3::Y),
    );
    b.add_camera(
        Camera::perspective("camera", degrees(70.0), 4.0 / 3.0),
        Transform::look_at(DVec3::new(0.0, 1.3, 2.35), DVec3::new(0.2, 1.55, -2.5), DVec3::Y),
    );
    b
}

#[cfg(test)]
mod tests {
    use super::*;

    /// World-space (position, normal) of every vertex of the mesh `name`.
    fn world_vertices(b: &GltfBuilder, name: &str) -> Vec<(DVec3, DVec3)> {
        let (_, mesh, _, t) = b.objects().find(|o| o.0 == name).expect(name);
        mesh.positions
            .iter()
            .zip(&mesh.normals)
            .map(|(p, n)| {
                let p = t.translation + t.rotation * (t.scale * p.as_dvec3());
                let n = (t.rotation * (n.as_dvec3() / t.scale)).normalize();
                (p, n)
            })
            .collect()
    }

    fn all_names(b: &GltfBuilder) -> Vec<String> {
        b.objects().map(|o| o.0.to_string()).collect()
    }

    #[test]
    fn names_match_and_every_scene_builds() {
        for spec in ALL {
            let b = (spec.build)();
            assert_eq!(b.name(), spec.name);
            assert!(b.triangle_count() > 0);
            assert_eq!(b.cameras().count(), 1, "{}: one camera", spec.name);
            for (_, _, m, _) in b.objects() {
                assert_eq!((m.metallic, m.roughness), (0.0, 1.0), "Lambertian only");
            }
        }
    }

    #[test]
    fn cornell_walls_face_the_interior_and_the_light_faces_down() {
        let b = cornell_box();
        let centre = DVec3::new(0.0, 0.5, 0.0);
        for name in ["wall_floor", "wall_ceiling", "wall_back", "wall_left", "wall_right"] {
            for (p, n) in world_vertices(&b, name) {
                assert!((centre - p).dot(n) > 0.0, "{name} faces outward");
            }
        }
        for (_, n) in world_vertices(&b, "light_quad") {
            assert_eq!(n, DVec3::NEG_Y);
        }
        assert_eq!(b.triangle_count(), 36);
    }

    #[test]
    fn spotlight_room_is_closed_inward_and_lit_by_an_upward_spot() {
        let b = spotlight_room();
        let (min, max) = (ROOM_MIN.as_dvec3(), ROOM_MAX.as_dvec3());
        let centre = 0.5 * (min + max);
        // Six walls, all facing the room.
        let mut wall_normals = Vec::new();
        for name in ["walls", "wall_left", "floor"] {
            for (p, n) in world_vertices(&b, name) {
                assert!((centre - p).dot(n) > 0.0, "{name} faces outward");
                if !wall_normals.contains(&n) {
                    wall_normals.push(n);
                }
            }
        }
        assert_eq!(wall_normals.len(), 6, "the room is closed");
        // Everything else lies inside the room, and on or above the floor.
        for name in all_names(&b) {
            for (p, _) in world_vertices(&b, &name) {
                let inside = p.cmpge(min - 1e-6).all() && p.cmple(max + 1e-6).all();
                assert!(inside, "{name} vertex {p} outside the room");
            }
        }
        // The objects on the floor do not overlap (their world bounds are disjoint).
        let objects = ["table", "cabinet", "cube", "lamp_stand"];
        let bounds: Vec<_> = objects
            .iter()
            .map(|name| {
                let ps = world_vertices(&b, name).into_iter().map(|(p, _)| p);
                ps.fold((DVec3::INFINITY, DVec3::NEG_INFINITY), |(lo, hi), p| {
                    (lo.min(p), hi.max(p))
                })
            })
            .collect();
        for (i, a) in bounds.iter().enumerate() {
            assert!(a.0.y.abs() < 1e-6, "{} stands on the floor", objects[i]);
            for (j, c) in bounds.iter().enumerate().skip(i + 1) {
                let apart = a.1.x < c.0.x || c.1.x < a.0.x || a.1.z < c.0.z || c.1.z < a.0.z;
                assert!(apart, "{} overlaps {}", objects[i], objects[j]);
            }
        }
        let (cam, cam_at) = b.cameras().next().unwrap();
        assert!(cam_at.translation.cmpgt(min).all() && cam_at.translation.cmplt(max).all());
        // The ceiling spot must be in view: within the camera's half field of view.
        let spot_on_ceiling = DVec3::new(SPOT_POSITION.x, max.y, SPOT_POSITION.z);
        let to_spot = (cam_at.rotation.inverse() * (spot_on_ceiling - cam_at.translation)).normalize();
        assert!(to_spot.z < 0.0, "spot in front of the camera");
        assert!((to_spot.y / -to_spot.z) < (0.5 * cam.yfov).tan() * 0.9, "spot in view");

        let lights: Vec<_> = b.lights().collect();
        assert_eq!(lights.len(), 1);
        let (light, at) = lights[0];
        assert!(at.forward().abs_diff_eq(DVec3::Y, 1e-12), "the spot aims straight up");
        let d = max.y - at.translation.y;
        let irradiance = light.intensity / (d * d);
        assert!((100.0..1000.0).contains(&irradiance), "{irradiance} W/m²");
    }
}
