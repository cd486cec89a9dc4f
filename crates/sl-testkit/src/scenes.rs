//! The scenes `cargo xtask scenes` writes into `scenes/`: one function per
//! scene building a [`GltfBuilder`], all listed in [`ALL`].
//!
//! To add a scene, write a function here and add a line to [`ALL`]. Units
//! are metres; +Y is up. Walls of a room are boxes with inward faces, objects
//! boxes with outward faces, so every front face looks into the room.

use std::f64::consts::PI;

use glam::{DVec3, Vec3};

use crate::gltf_writer::{Camera, GltfBuilder, Light, Material, MaterialId, Transform};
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
    SceneSpec {
        name: "sun-room",
        build: sun_room,
    },
    SceneSpec {
        name: "sun-room-glazed",
        build: sun_room_glazed,
    },
    // The bias table's scenes (issue 12): crate::bias_scenes.
    SceneSpec {
        name: "door-gap",
        build: crate::bias_scenes::door_gap,
    },
    SceneSpec {
        name: "glass-ball",
        build: crate::bias_scenes::glass_ball,
    },
    SceneSpec {
        name: "narrow-spot",
        build: crate::bias_scenes::narrow_spot,
    },
    SceneSpec {
        name: "low-sofa",
        build: crate::bias_scenes::low_sofa,
    },
    SceneSpec {
        name: "glossy-floor",
        build: crate::bias_scenes::glossy_floor,
    },
    // The glossy BSDFs against Mitsuba 3 (issue 16): crate::glossy_scenes.
    SceneSpec {
        name: "glossy-metal",
        build: crate::glossy_scenes::glossy_metal,
    },
    SceneSpec {
        name: "rough-glass",
        build: crate::glossy_scenes::rough_glass,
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
    let white = cornell_shell(&mut b);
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
    cornell_camera(&mut b);
    b
}

/// The Cornell box's shell: its five walls (x, z ∈ [−0.5, 0.5], y ∈ [0, 1],
/// open at +z; white floor, ceiling and back, red left, green right) and
/// its ceiling light. Returns the white material for what stands inside.
pub(crate) fn cornell_shell(b: &mut GltfBuilder) -> MaterialId {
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
    white
}

/// The Cornell box's camera: at z = 1.9 m, 0.5 m up, looking down −z.
pub(crate) fn cornell_camera(b: &mut GltfBuilder) {
    b.add_camera(
        Camera::perspective("camera", degrees(40.0), 4.0 / 3.0),
        Transform::from_translation(DVec3::new(0.0, 0.5, 1.9)),
    );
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

/// Room of the sun scene: x ∈ [−2.5, 2.5], y ∈ [0, 3], z ∈ [−2, 2].
const SUN_ROOM_MIN: Vec3 = Vec3::new(-2.5, 0.0, -2.0);
const SUN_ROOM_MAX: Vec3 = Vec3::new(2.5, 3.0, 2.0);
/// The window: a rectangular gap in the +x wall, y ∈ [0.9, 2.3], z ∈ [−1.4, 0].
const WINDOW_Y: [f32; 2] = [0.9, 2.3];
const WINDOW_Z: [f32; 2] = [-1.4, 0.0];
/// The sun: elevation above the horizon, azimuth of its travel turned from
/// −x towards +z, and irradiance on a surface facing it.
const SUN_ELEVATION_DEG: f64 = 40.0;
const SUN_AZIMUTH_DEG: f64 = 25.0;
const SUN_IRRADIANCE: f64 = 100.0; // W/m² → 100 · sin 40° ≈ 64 W/m² on the floor

/// Unit direction the sunlight travels: in through the +x window, down.
fn sun_direction() -> DVec3 {
    let (e, a) = (degrees(SUN_ELEVATION_DEG), degrees(SUN_AZIMUTH_DEG));
    DVec3::new(-e.cos() * a.cos(), -e.sin(), e.cos() * a.sin())
}

/// The +x wall of the sun room as the eight cells of a 3 × 3 grid around
/// the window (the centre cell is the gap), facing the room (−x). Cells
/// share whole edges, so the wall has no T-junctions to leak light through.
fn wall_with_window() -> MeshData {
    let x = SUN_ROOM_MAX.x;
    let ys = [SUN_ROOM_MIN.y, WINDOW_Y[0], WINDOW_Y[1], SUN_ROOM_MAX.y];
    let zs = [SUN_ROOM_MIN.z, WINDOW_Z[0], WINDOW_Z[1], SUN_ROOM_MAX.z];
    let mut wall = MeshData::default();
    for i in 0..3 {
        for j in 0..3 {
            if (i, j) == (1, 1) {
                continue;
            }
            let (min, max) = (Vec3::new(x, ys[i], zs[j]), Vec3::new(x, ys[i + 1], zs[j + 1]));
            wall.merge(&MeshData::aabb_faces(min, max, Facing::Inward, &[Face::PosX]));
        }
    }
    wall
}

/// Sun through a window onto a floor: a closed 5 × 3 × 4 m room whose only
/// opening is a 1.4 × 1.4 m window in the +x wall, lit only by a directional
/// sun coming down at 40° through it. All direct light lands in one bright
/// patch on the floor, a strong secondary light for the rest of the room.
/// Camera inside in the far corner. Intended 320×240.
fn sun_room() -> GltfBuilder {
    sun_room_with("sun-room", "no glass", None)
}

/// The sun room with its window glazed: one quad of clear glass (ior 1.5)
/// in the gap, a thin wall (KHR_materials_transmission without
/// KHR_materials_volume), so the sun reaches the floor through it by
/// next-event estimation. A bias-table scene (issue 16): the photon methods
/// against the path tracer where the sun reaches the floor through glass.
pub fn sun_room_glazed() -> GltfBuilder {
    let pane = Material::thin_glass("window_glass", 1.5, [1.0; 3]);
    sun_room_with("sun-room-glazed", "glazed with a thin pane of ior 1.5", Some(pane))
}

/// The sun room named `name`, its window `glazing` (the description's
/// words) and its `pane`, if any.
fn sun_room_with(name: &str, glazing: &str, pane: Option<Material>) -> GltfBuilder {
    let floor_irradiance = SUN_IRRADIANCE * -sun_direction().y;
    let mut b = GltfBuilder::new(
        name,
        &format!(
            "Closed room 5 x 3 x 4 m (x in [-2.5,2.5], y in [0,3], z in [-2,2]), all walls \
             facing inward: white walls and ceiling (albedo 0.7), warm light floor (~0.6); \
             a table, a cabinet, a cube and a bench on the floor. The only opening is a \
             window gap in the +x wall (y in [{}, {}], z in [{}, {}], {glazing}). Lit ONLY by \
             a directional sun ({SUN_IRRADIANCE} W/m^2, {SUN_ELEVATION_DEG} deg elevation) \
             shining in through the window: all direct light falls in one patch on the floor \
             (~{floor_irradiance:.0} W/m^2), a strong secondary light that lights the room \
             indirectly. Camera inside in the corner opposite the window. Intended 320x240.",
            WINDOW_Y[0], WINDOW_Y[1], WINDOW_Z[0], WINDOW_Z[1]
        ),
    );
    let white = b.add_material(Material::lambertian("wall_white", [0.7; 3]));
    let floor = b.add_material(Material::lambertian("floor_warm", [0.68, 0.58, 0.45]));
    let wood = b.add_material(Material::lambertian("wood", [0.55, 0.4, 0.28]));
    let blue = b.add_material(Material::lambertian("blue", [0.2, 0.3, 0.5]));
    let green = b.add_material(Material::lambertian("green", [0.25, 0.5, 0.3]));

    let room = |faces: &[Face]| MeshData::aabb_faces(SUN_ROOM_MIN, SUN_ROOM_MAX, Facing::Inward, faces);
    let here = Transform::IDENTITY;
    b.add_object(
        "walls",
        room(&[Face::PosY, Face::NegX, Face::NegZ, Face::PosZ]),
        white,
        here,
    );
    b.add_object("wall_window", wall_with_window(), white, here);
    if let Some(pane) = pane {
        let (x, [y0, y1], [z0, z1]) = (SUN_ROOM_MAX.x, WINDOW_Y, WINDOW_Z);
        let glass = b.add_material(pane);
        let quad = MeshData::aabb_faces(
            Vec3::new(x, y0, z0),
            Vec3::new(x, y1, z1),
            Facing::Inward,
            &[Face::PosX],
        );
        b.add_object("window_pane", quad, glass, here);
    }
    b.add_object("floor", room(&[Face::NegY]), floor, here);

    // A box of `size` standing on the floor at (x, z), turned `turn` degrees.
    let mut standing = |name: &str, size: Vec3, x: f64, z: f64, turn: f64, material| {
        let centre = DVec3::new(x, 0.5 * f64::from(size.y), z);
        let place = Transform::from_translation(centre).rotated_y(degrees(turn));
        b.add_object(name, MeshData::cuboid(size, Facing::Outward), material, place);
    };
    standing("table", Vec3::new(1.2, 0.75, 0.8), -1.0, -1.2, 10.0, wood);
    standing("cabinet", Vec3::new(0.8, 1.8, 0.4), 1.6, -1.78, 0.0, white);
    standing("cube", Vec3::splat(0.5), -1.1, 0.2, 30.0, green);
    standing("bench", Vec3::new(0.9, 0.45, 0.5), 1.7, 1.65, 0.0, blue);

    let window_centre = DVec3::new(
        f64::from(SUN_ROOM_MAX.x),
        0.5 * f64::from(WINDOW_Y[0] + WINDOW_Y[1]),
        0.5 * f64::from(WINDOW_Z[0] + WINDOW_Z[1]),
    );
    b.add_light(
        Light::directional("sun", SUN_IRRADIANCE),
        Transform::aim(window_centre, sun_direction()),
    );
    b.add_camera(
        Camera::perspective("camera", degrees(70.0), 4.0 / 3.0),
        Transform::look_at(DVec3::new(-2.2, 1.6, 1.7), DVec3::new(0.5, 0.6, -1.2), DVec3::Y),
    );
    b
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::gltf_writer::LightKind;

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

    /// `cargo xtask scenes` reproduces the committed `scenes/` byte for byte.
    #[test]
    fn committed_scenes_are_what_the_generators_write() {
        let dir = crate::workspace_root().join("scenes");
        for spec in ALL {
            let b = (spec.build)();
            let (json, bin) = b.encode(&format!("{}.bin", spec.name));
            let read = |ext: &str| std::fs::read(dir.join(format!("{}.{ext}", spec.name))).unwrap();
            assert!(
                read("gltf") == json.as_bytes(),
                "scenes/{}.gltf differs: run cargo xtask scenes",
                spec.name
            );
            assert!(
                read("bin") == bin,
                "scenes/{}.bin differs: run cargo xtask scenes",
                spec.name
            );
        }
    }

    /// The scenes made for glossy materials (issue 16); every other scene
    /// is Lambertian and smooth glass only.
    const GLOSSY: [&str; 3] = ["glossy-floor", "glossy-metal", "rough-glass"];

    #[test]
    fn names_match_and_every_scene_builds() {
        for spec in ALL {
            let b = (spec.build)();
            assert_eq!(b.name(), spec.name);
            assert!(b.triangle_count() > 0);
            assert_eq!(b.cameras().count(), 1, "{}: one camera", spec.name);
            let glossy = |m: &Material| m.roughness != if m.glass.is_some() { 0.0 } else { 1.0 } || m.metallic != 0.0;
            let any_glossy = b.objects().any(|(_, _, m, _)| glossy(m));
            assert_eq!(
                any_glossy,
                GLOSSY.contains(&spec.name),
                "{}: glossy materials only in the glossy scenes, and there",
                spec.name
            );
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

    /// World bounds `(min, max)` of the mesh `name`.
    fn world_bounds(b: &GltfBuilder, name: &str) -> (DVec3, DVec3) {
        let ps = world_vertices(b, name).into_iter().map(|(p, _)| p);
        ps.fold((DVec3::INFINITY, DVec3::NEG_INFINITY), |(lo, hi), p| {
            (lo.min(p), hi.max(p))
        })
    }

    /// World-space triangles of the mesh `name`.
    fn world_triangles(b: &GltfBuilder, name: &str) -> Vec<[DVec3; 3]> {
        let ps: Vec<_> = world_vertices(b, name).into_iter().map(|(p, _)| p).collect();
        let (_, mesh, _, _) = b.objects().find(|o| o.0 == name).expect(name);
        mesh.indices
            .chunks_exact(3)
            .map(|t| [ps[t[0] as usize], ps[t[1] as usize], ps[t[2] as usize]])
            .collect()
    }

    /// Distance along `o + t d` to triangle `tri`, if the ray hits it.
    fn hit(o: DVec3, d: DVec3, tri: &[DVec3; 3]) -> Option<f64> {
        let (e1, e2) = (tri[1] - tri[0], tri[2] - tri[0]);
        let p = d.cross(e2);
        let det = e1.dot(p);
        if det.abs() < 1e-12 {
            return None;
        }
        let s = o - tri[0];
        let u = s.dot(p) / det;
        let q = s.cross(e1);
        let v = d.dot(q) / det;
        let t = e2.dot(q) / det;
        (u >= 0.0 && v >= 0.0 && u + v <= 1.0 && t > 1e-9).then_some(t)
    }

    /// The first thing a ray hits: (object name, distance, the triangle's
    /// front-face normal).
    fn first_hit(b: &GltfBuilder, o: DVec3, d: DVec3) -> Option<(String, f64, DVec3)> {
        let mut best: Option<(String, f64, DVec3)> = None;
        for name in all_names(b) {
            for tri in world_triangles(b, &name) {
                if let Some(t) = hit(o, d, &tri)
                    && best.as_ref().is_none_or(|(_, bt, _)| t < *bt)
                {
                    let normal = (tri[1] - tri[0]).cross(tri[2] - tri[0]).normalize();
                    best = Some((name.clone(), t, normal));
                }
            }
        }
        best
    }

    #[test]
    fn sun_room_is_closed_but_for_the_window_and_faces_inward() {
        let b = sun_room();
        let (min, max) = (SUN_ROOM_MIN.as_dvec3(), SUN_ROOM_MAX.as_dvec3());
        let centre = 0.5 * (min + max);
        let mut wall_normals = Vec::new();
        for name in ["walls", "wall_window", "floor"] {
            for (p, n) in world_vertices(&b, name) {
                assert!((centre - p).dot(n) > 0.0, "{name} faces outward");
                if !wall_normals.contains(&n) {
                    wall_normals.push(n);
                }
            }
        }
        assert_eq!(wall_normals.len(), 6, "six walls");
        // Every point of the +x wall is covered by exactly one triangle of
        // `wall_window`, except the window, which is covered by none.
        let window = world_triangles(&b, "wall_window");
        let (wy, wz) = (WINDOW_Y.map(f64::from), WINDOW_Z.map(f64::from));
        let steps = 100; // samples at 0.02 + 0.04 k m never sit on a cell edge
        for i in 0..steps {
            for j in 0..steps {
                let y = min.y + (max.y - min.y) * (i as f64 + 0.5) / steps as f64;
                let z = min.z + (max.z - min.z) * (j as f64 + 0.5) / steps as f64;
                let o = DVec3::new(max.x - 1.0, y, z);
                let hits = window.iter().filter(|t| hit(o, DVec3::X, t).is_some()).count();
                let in_window = (wy[0]..wy[1]).contains(&y) && (wz[0]..wz[1]).contains(&z);
                assert_eq!(hits, usize::from(!in_window), "wall at y = {y}, z = {z}");
            }
        }
        // Everything lies inside the room, the sun's node too.
        for name in all_names(&b) {
            for (p, _) in world_vertices(&b, &name) {
                let inside = p.cmpge(min - 1e-6).all() && p.cmple(max + 1e-6).all();
                assert!(inside, "{name} vertex {p} outside the room");
            }
        }
        let (_, sun_at) = b.lights().next().unwrap();
        assert!(sun_at.translation.cmpge(min).all() && sun_at.translation.cmple(max).all());
    }

    #[test]
    fn sun_room_sun_lands_only_in_a_floor_patch_in_view() {
        let b = sun_room();
        let (min, max) = (SUN_ROOM_MIN.as_dvec3(), SUN_ROOM_MAX.as_dvec3());
        let lights: Vec<_> = b.lights().collect();
        assert_eq!(lights.len(), 1, "the sun is the only light");
        let (sun, at) = lights[0];
        assert_eq!(sun.kind, LightKind::Directional);
        assert_eq!((sun.intensity, sun.color), (SUN_IRRADIANCE, [1.0; 3]));
        let d = at.forward();
        assert!(d.abs_diff_eq(sun_direction(), 1e-12));
        let elevation = (-d.y).asin().to_degrees();
        assert!((35.0..=45.0).contains(&elevation), "sun elevation {elevation}°");
        assert!(d.x < 0.0, "the sun shines in through the +x window");

        // The patch: where the rays through the window's corners meet the
        // floor. The lit volume is convex (window swept along `d`), so if its
        // corners land on the floor, every ray through the window does, and
        // meets no wall on the way.
        let (wy, wz) = (WINDOW_Y.map(f64::from), WINDOW_Z.map(f64::from));
        let corners = [(wy[0], wz[0]), (wy[0], wz[1]), (wy[1], wz[0]), (wy[1], wz[1])];
        let window = corners.map(|(y, z)| DVec3::new(max.x, y, z));
        let patch = window.map(|w| w + d * (w.y / -d.y));
        let margin = 0.25;
        for p in patch {
            assert!(p.y.abs() < 1e-9);
            let on_floor = p.x > min.x + margin && p.x < max.x - margin && p.z > min.z + margin && p.z < max.z - margin;
            assert!(on_floor, "patch corner {p} not well inside the floor");
        }
        // No object stands in the sunbeam (conservatively: its bounds).
        let beam = window
            .iter()
            .chain(&patch)
            .fold((DVec3::INFINITY, DVec3::NEG_INFINITY), |(lo, hi), p| {
                (lo.min(*p), hi.max(*p))
            });
        for name in ["table", "cabinet", "cube", "bench"] {
            let (lo, hi) = world_bounds(&b, name);
            let apart = hi.x < beam.0.x || lo.x > beam.1.x || hi.z < beam.0.z || lo.z > beam.1.z;
            assert!(apart, "{name} stands in the sunbeam");
        }
        // And by ray casting: sun rays through a grid over the window hit
        // the floor (nothing stands in the beam).
        let steps = 9;
        for i in 0..steps {
            for j in 0..steps {
                let y = wy[0] + (wy[1] - wy[0]) * (i as f64 + 0.5) / steps as f64;
                let z = wz[0] + (wz[1] - wz[0]) * (j as f64 + 0.5) / steps as f64;
                let o = DVec3::new(max.x, y, z) - 10.0 * d;
                let (name, _, normal) = first_hit(&b, o, d).expect("the sun ray enters");
                assert_eq!(name, "floor", "a sun ray through the window hit {name}");
                assert!(normal.dot(d) < 0.0, "it lights the floor's top");
            }
        }
        // Sun rays over the whole disc the renderer emits photons from: any
        // that meets a surface from the room's side (a front face) meets the
        // floor; all others meet the outside of the shell or miss the room.
        let radius = (max - min).length() / 2.0;
        let (u, v) = d.any_orthonormal_pair();
        let n = 80;
        let mut lit_inside = 0;
        for i in 0..=n {
            for j in 0..=n {
                let (a, c) = (2.0 * i as f64 / n as f64 - 1.0, 2.0 * j as f64 / n as f64 - 1.0);
                let o = 0.5 * (min + max) - 2.0 * radius * d + radius * (a * u + c * v);
                if let Some((name, _, normal)) = first_hit(&b, o, d)
                    && normal.dot(d) < 0.0
                {
                    assert_eq!(name, "floor", "direct sun on the inside of {name}");
                    lit_inside += 1;
                }
            }
        }
        assert!(lit_inside > 10, "{lit_inside} sun rays reach the floor");

        // The camera is inside, out of the beam, and sees the whole patch.
        let (cam, cam_at) = b.cameras().next().unwrap();
        let eye = cam_at.translation;
        assert!(eye.cmpgt(min).all() && eye.cmplt(max).all(), "camera inside");
        assert!(eye.x < beam.0.x || eye.z > beam.1.z, "camera outside the sunbeam");
        let tan_y = (0.5 * cam.yfov).tan();
        let tan_x = tan_y * cam.aspect_ratio;
        for p in patch {
            let v = cam_at.rotation.inverse() * (p - eye);
            assert!(v.z < 0.0, "patch corner {p} behind the camera");
            let (sx, sy) = (v.x / -v.z, v.y / -v.z);
            assert!(
                sx.abs() < 0.95 * tan_x && sy.abs() < 0.95 * tan_y,
                "patch corner {p} out of view"
            );
            let (name, _, _) = first_hit(&b, eye, (p - eye).normalize()).unwrap();
            assert_eq!(
                name, "floor",
                "the camera's view of patch corner {p} is blocked by {name}"
            );
        }
        // It looks across the room: its view axis meets nothing near.
        let (name, t, _) = first_hit(&b, eye, cam_at.forward()).unwrap();
        assert!(t > 3.0, "the view axis meets {name} at {t} m");

        // Objects stand on the floor without overlapping.
        let objects = ["table", "cabinet", "cube", "bench"];
        let bounds: Vec<_> = objects.iter().map(|name| world_bounds(&b, name)).collect();
        for (i, a) in bounds.iter().enumerate() {
            assert!(a.0.y.abs() < 1e-6, "{} stands on the floor", objects[i]);
            for (j, c) in bounds.iter().enumerate().skip(i + 1) {
                let apart = a.1.x < c.0.x || c.1.x < a.0.x || a.1.z < c.0.z || c.1.z < a.0.z;
                assert!(apart, "{} overlaps {}", objects[i], objects[j]);
            }
        }
        assert!(b.triangle_count() <= 100, "{} triangles", b.triangle_count());
    }
}
