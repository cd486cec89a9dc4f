//! The scenes of the bias table (issue 12, `cargo xtask bias`), written by
//! `cargo xtask scenes` beside the others (they are listed in
//! [`crate::scenes::ALL`]): each is a case a photon mapper gets wrong in
//! its own way, small enough to path-trace a reference at 64×48.
//!
//! - `door-gap`: two closed rooms sharing a wall; a spot in room A lights
//!   room B (the camera's) only through the 9 cm gap of a half-open door.
//! - `glass-ball`: a solid glass sphere (ior 1.5) on the floor of a closed
//!   room under a small ceiling lamp, with the caustic under it.
//! - `narrow-spot`: a closed room lit only by a 1.5°/2° spot on the wall
//!   behind the camera (glTF falloff band clipped: the light's power).
//! - `low-sofa`: a closed room lit by a spot on the ceiling, a sofa raised
//!   12 cm on legs, seen from low so the floor under it (lit only
//!   indirectly, by few photons) fills part of the image.
//! - `glossy-floor`: a closed room lit by a spot aimed at the ceiling, its
//!   floor polished (glTF metallic 0, roughness 0.3: a GGX coat over a
//!   diffuse base, issue 16), so the camera sees the ceiling's bright spot
//!   and the walls in a glossy floor that stores no photons.
//!
//! Metres, +Y up, rooms are boxes with inward faces, objects outward.

use std::f64::consts::PI;

use glam::{DVec3, Vec3};

use crate::gltf_writer::{Camera, GltfBuilder, Light, Material, Transform};
use crate::mesh::{Face, Facing, MeshData};

fn degrees(d: f64) -> f64 {
    d * PI / 180.0
}

/// A closed room `[min, max]` with white walls and ceiling and a floor of
/// its own material, named `walls` and `floor`; `omit` faces are left out
/// (the caller closes them).
fn room(b: &mut GltfBuilder, prefix: &str, (min, max): (Vec3, Vec3), omit: &[Face], walls: Material, floor: Material) {
    let faces: Vec<Face> = [Face::PosY, Face::NegX, Face::PosX, Face::NegZ, Face::PosZ]
        .into_iter()
        .filter(|f| !omit.contains(f))
        .collect();
    let (walls, floor) = (b.add_material(walls), b.add_material(floor));
    let here = Transform::IDENTITY;
    b.add_object(
        &format!("{prefix}walls"),
        MeshData::aabb_faces(min, max, Facing::Inward, &faces),
        walls,
        here,
    );
    b.add_object(
        &format!("{prefix}floor"),
        MeshData::aabb_faces(min, max, Facing::Inward, &[Face::NegY]),
        floor,
        here,
    );
}

// ------------------------------------------------------------- door gap

/// Room A (the lamp's): x ∈ [−4, −WALL], room B (the camera's): x ∈ [WALL, 4];
/// both y ∈ [0, 2.5], z ∈ [−2, 2]; the shared wall x ∈ [−WALL, WALL].
pub const DOOR_ROOM_A: (Vec3, Vec3) = (Vec3::new(-4.0, 0.0, -2.0), Vec3::new(-DOOR_WALL, 2.5, 2.0));
/// See [`DOOR_ROOM_A`].
pub const DOOR_ROOM_B: (Vec3, Vec3) = (Vec3::new(DOOR_WALL, 0.0, -2.0), Vec3::new(4.0, 2.5, 2.0));
/// Half the shared wall's thickness.
pub const DOOR_WALL: f32 = 0.05;
/// The doorway in the shared wall: z ∈ DOORWAY_Z, y ∈ [0, DOORWAY_TOP].
pub const DOORWAY_Z: [f32; 2] = [0.5, 1.4];
/// See [`DOORWAY_Z`].
pub const DOORWAY_TOP: f32 = 2.1;
/// The gap between the door's free edge and the jamb, metres.
pub const DOOR_GAP: f64 = 0.09;
/// Door leaf thickness, metres.
const DOOR_THICKNESS: f64 = 0.04;

/// One side of the shared wall (at `x`, facing `face`) as the cells of a
/// grid around the doorway, sharing whole edges (no T-junctions).
fn wall_around_doorway(x: f32, face: Face) -> MeshData {
    let ys = [0.0, DOORWAY_TOP, DOOR_ROOM_A.1.y];
    let zs = [DOOR_ROOM_A.0.z, DOORWAY_Z[0], DOORWAY_Z[1], DOOR_ROOM_A.1.z];
    let mut wall = MeshData::default();
    for i in 0..2 {
        for j in 0..3 {
            if (i, j) == (0, 1) {
                continue;
            }
            let (min, max) = (Vec3::new(x, ys[i], zs[j]), Vec3::new(x, ys[i + 1], zs[j + 1]));
            wall.merge(&MeshData::aabb_faces(min, max, Facing::Inward, &[face]));
        }
    }
    wall
}

/// The shared wall: both faces with the doorway cut out and the doorway's
/// reveals (jambs, lintel, threshold), all facing the rooms.
fn shared_wall() -> MeshData {
    let mut wall = wall_around_doorway(-DOOR_WALL, Face::PosX);
    wall.merge(&wall_around_doorway(DOOR_WALL, Face::NegX));
    // The doorway as a box x ∈ ±WALL seen from inside: its four sides
    // (jambs, lintel, threshold) face into the opening.
    let (min, max) = (
        Vec3::new(-DOOR_WALL, 0.0, DOORWAY_Z[0]),
        Vec3::new(DOOR_WALL, DOORWAY_TOP, DOORWAY_Z[1]),
    );
    wall.merge(&MeshData::aabb_faces(
        min,
        max,
        Facing::Inward,
        &[Face::NegZ, Face::PosZ, Face::PosY, Face::NegY],
    ));
    wall
}

/// The door leaf's opening angle: hinged at the doorway's z = 0.5 edge on
/// room A's side, swung into room A until its free edge stands
/// [`DOOR_GAP`] from the jamb's corner at z = 1.4.
pub fn door_angle() -> f64 {
    let width = f64::from(DOORWAY_Z[1] - DOORWAY_Z[0]);
    (DOOR_GAP / width).asin()
}

/// Lamp of the door-gap scene: a spot in room A aimed at room A's floor by
/// the door, so its light (direct through the gap, and off that bright
/// floor) reaches room B only through the gap.
pub const DOOR_LAMP: DVec3 = DVec3::new(-2.6, 2.3, -1.2);
/// Where the lamp points (room A's floor in front of the door).
pub const DOOR_LAMP_TARGET: DVec3 = DVec3::new(-0.7, 0.0, 1.7);

/// Two closed rooms side by side sharing a wall with a half-open door: the
/// lamp behind a half-open door.
pub fn door_gap() -> GltfBuilder {
    let mut b = GltfBuilder::new(
        "door-gap",
        &format!(
            "Two closed rooms 3.95 x 2.5 x 4 m side by side (room A: x in [-4,-0.05], room B: x in \
             [0.05,4]; y in [0,2.5], z in [-2,2]) sharing a 10 cm wall with a doorway (z in \
             [0.5,1.4], y in [0,2.1]). The door leaf (0.9 x 2.15 x 0.04 m) is hinged at z = 0.5 \
             on room A's side and stands open {:.1} deg, leaving a {:.0} cm gap at its free edge. \
             Lit ONLY by a spot (300 W/sr, cone 0.5/0.6 rad) high in room A aimed at room A's \
             floor by the door: light reaches room B, where the camera is, only through the \
             gap. All Lambertian: white walls (0.75), grey floors (0.5), wooden door (0.55). \
             Intended 64x48 to 320x240.",
            door_angle().to_degrees(),
            DOOR_GAP * 100.0
        ),
    );
    let white = || Material::lambertian("wall_white", [0.75; 3]);
    let grey = || Material::lambertian("floor_grey", [0.5; 3]);
    room(&mut b, "room_a_", DOOR_ROOM_A, &[Face::PosX], white(), grey());
    room(&mut b, "room_b_", DOOR_ROOM_B, &[Face::NegX], white(), grey());
    let wall = b.add_material(white());
    b.add_object("shared_wall", shared_wall(), wall, Transform::IDENTITY);

    // The leaf: local x = thickness, z = width; its hinge edge at the
    // doorway's z = 0.5 corner, swung about +y into room A (−x).
    let wood = b.add_material(Material::lambertian("door_wood", [0.55, 0.42, 0.3]));
    let (width, height) = (f64::from(DOORWAY_Z[1] - DOORWAY_Z[0]), 2.15);
    let angle = door_angle();
    let hinge = DVec3::new(
        f64::from(-DOOR_WALL) - 0.5 * DOOR_THICKNESS,
        0.0,
        f64::from(DOORWAY_Z[0]),
    );
    // Rotating by −angle about +y turns local +z towards −x.
    let centre = hinge + DVec3::new(-angle.sin(), 0.0, angle.cos()) * (0.5 * width) + DVec3::Y * (0.5 * height);
    let leaf = MeshData::cuboid(
        Vec3::new(DOOR_THICKNESS as f32, height as f32, width as f32),
        Facing::Outward,
    );
    b.add_object(
        "door",
        leaf,
        wood,
        Transform::from_translation(centre).rotated_y(-angle),
    );

    b.add_light(
        Light::spot("lamp", 300.0, 0.5, 0.6),
        Transform::aim(DOOR_LAMP, DOOR_LAMP_TARGET - DOOR_LAMP),
    );
    b.add_camera(
        Camera::perspective("camera", degrees(65.0), 4.0 / 3.0),
        Transform::look_at(DVec3::new(3.6, 1.5, -1.7), DVec3::new(0.0, 0.7, 0.9), DVec3::Y),
    );
    b
}

// ------------------------------------------------------------ glass ball

/// Room of the glass-ball and narrow-spot scenes: x ∈ [−2, 2], y ∈ [0, 2.5], z ∈ [−2, 2].
pub const SMALL_ROOM: (Vec3, Vec3) = (Vec3::new(-2.0, 0.0, -2.0), Vec3::new(2.0, 2.5, 2.0));
/// The glass ball: centre and radius (it rests on the floor).
pub const BALL: (DVec3, f64) = (DVec3::new(0.0, 0.3, -0.3), 0.3);
/// The ceiling lamp over the ball: centre and half-edge (a square emitter
/// facing down, just under the ceiling).
pub const BALL_LAMP: (DVec3, f64) = (DVec3::new(0.35, 2.49, -0.3), 0.15);

/// A solid glass ball (ior 1.5) on the floor of a closed room under a small
/// square ceiling lamp: the caustic it focuses on the floor. The lamp is an
/// area light, not a point or spot: a path tracer (the reference) cannot
/// find light → glass → floor paths from a delta light.
pub fn glass_ball() -> GltfBuilder {
    let mut b = GltfBuilder::new(
        "glass-ball",
        "Closed room 4 x 2.5 x 4 m (x, z in [-2,2], y in [0,2.5]), white walls and ceiling \
         (0.75), light grey floor (0.6). A solid smooth glass ball (ior 1.5, radius 0.3 m) \
         rests on the floor at (0, 0.3, -0.3). Lit ONLY by a 0.3 x 0.3 m emissive square \
         (radiance 400 W/sr/m^2) facing down just under the ceiling, 0.35 m to the side of \
         the ball's axis: the ball focuses a caustic on the floor. Intended 64x48 to 320x240.",
    );
    room(
        &mut b,
        "",
        SMALL_ROOM,
        &[],
        Material::lambertian("wall_white", [0.75; 3]),
        Material::lambertian("floor_grey", [0.6; 3]),
    );
    let glass = b.add_material(Material::glass("glass", 1.5, 2.0 * BALL.1));
    b.add_object(
        "ball",
        MeshData::uv_sphere(BALL.1 as f32, 24, 48),
        glass,
        Transform::from_translation(BALL.0),
    );
    let lamp = b.add_material(Material::emitter("lamp", [400.0; 3]));
    let (c, h) = (BALL_LAMP.0.as_vec3(), BALL_LAMP.1 as f32);
    // u × v = X × Z = −Y: it emits downwards.
    b.add_object(
        "lamp",
        MeshData::rect(c, h * Vec3::X, h * Vec3::Z),
        lamp,
        Transform::IDENTITY,
    );
    b.add_camera(
        Camera::perspective("camera", degrees(55.0), 4.0 / 3.0),
        Transform::look_at(DVec3::new(0.2, 1.4, 1.8), DVec3::new(0.0, 0.2, -0.4), DVec3::Y),
    );
    b
}

// ----------------------------------------------------------- narrow spot

/// The narrow spot: position, target on the +z wall behind the camera,
/// inner and outer cone half-angles (degrees) and intensity (W/sr).
pub const NARROW_SPOT: (DVec3, DVec3, f64, f64, f64) = (
    DVec3::new(-0.5, 2.2, -1.8),
    DVec3::new(0.3, 1.2, 2.0),
    1.5,
    2.0,
    20000.0,
);

/// A closed room lit only by a very narrow spot (1.5°/2°, the glTF falloff
/// band clipped) aimed at the wall behind the camera: the small bright
/// patch there lights the room the camera sees, so the image measures the
/// spot's power as photons carry it.
pub fn narrow_spot() -> GltfBuilder {
    let (at, target, inner, outer, intensity) = NARROW_SPOT;
    let mut b = GltfBuilder::new(
        "narrow-spot",
        &format!(
            "Closed room 4 x 2.5 x 4 m (x, z in [-2,2], y in [0,2.5]), white walls and ceiling \
             (0.75), grey floor (0.5), a blue box on the floor. Lit ONLY by a narrow spot \
             ({intensity} W/sr, cone {inner}/{outer} deg half-angles) at {at} aimed at {target} on \
             the +z wall behind the camera: its ~0.13 m patch lights the room indirectly, and \
             the camera never sees it. Intended 64x48 to 320x240."
        ),
    );
    room(
        &mut b,
        "",
        SMALL_ROOM,
        &[],
        Material::lambertian("wall_white", [0.75; 3]),
        Material::lambertian("floor_grey", [0.5; 3]),
    );
    let blue = b.add_material(Material::lambertian("blue", [0.2, 0.3, 0.6]));
    b.add_object(
        "box",
        MeshData::cuboid(Vec3::new(0.6, 0.6, 0.6), Facing::Outward),
        blue,
        Transform::from_translation(DVec3::new(0.6, 0.3, -0.8)).rotated_y(degrees(25.0)),
    );
    b.add_light(
        Light::spot("narrow_spot", intensity, degrees(inner), degrees(outer)),
        Transform::aim(at, target - at),
    );
    b.add_camera(
        Camera::perspective("camera", degrees(65.0), 4.0 / 3.0),
        Transform::look_at(DVec3::new(0.0, 1.4, 1.7), DVec3::new(0.0, 0.9, -2.0), DVec3::Y),
    );
    b
}

// -------------------------------------------------------------- low sofa

/// Room of the sofa scene: x ∈ [−2.5, 2.5], y ∈ [0, 2.6], z ∈ [−2, 2].
pub const SOFA_ROOM: (Vec3, Vec3) = (Vec3::new(-2.5, 0.0, -2.0), Vec3::new(2.5, 2.6, 2.0));
/// The sofa's body: min and max corners (it stands on legs: its bottom is
/// [`SOFA_CLEARANCE`] above the floor).
pub const SOFA: (Vec3, Vec3) = (Vec3::new(-1.0, SOFA_CLEARANCE, -1.7), Vec3::new(1.0, 0.55, -0.8));
/// Height of the gap under the sofa, metres.
pub const SOFA_CLEARANCE: f32 = 0.12;

/// A closed room lit by a spot aimed at the ceiling, with a sofa raised
/// 12 cm on four legs; the camera sits low so the floor under the sofa —
/// lit only indirectly, through the gap — is in view.
pub fn low_sofa() -> GltfBuilder {
    let mut b = GltfBuilder::new(
        "low-sofa",
        "Closed room 5 x 2.6 x 4 m (x in [-2.5,2.5], y in [0,2.6], z in [-2,2]), white walls \
         and ceiling (0.75), light floor (0.6). A sofa body 2 x 0.43 x 0.9 m stands on four \
         5 x 5 cm legs, its bottom 12 cm above the floor, near the back wall. Lit ONLY by a \
         spot (400 W/sr, cone 0.3/0.4 rad) on the floor in the front-right corner aimed at the \
         ceiling. The camera sits low (0.3 m) in front of the sofa and sees the floor under \
         it, lit only indirectly through the gap. Intended 64x48 to 320x240.",
    );
    room(
        &mut b,
        "",
        SOFA_ROOM,
        &[],
        Material::lambertian("wall_white", [0.75; 3]),
        Material::lambertian("floor_light", [0.6, 0.55, 0.5]),
    );
    let fabric = b.add_material(Material::lambertian("sofa_fabric", [0.45, 0.25, 0.2]));
    b.add_object(
        "sofa",
        MeshData::aabb(SOFA.0, SOFA.1, Facing::Outward),
        fabric,
        Transform::IDENTITY,
    );
    let dark = b.add_material(Material::lambertian("legs", [0.1; 3]));
    let mut legs = MeshData::default();
    for (x, z) in [
        (SOFA.0.x, SOFA.0.z),
        (SOFA.1.x, SOFA.0.z),
        (SOFA.0.x, SOFA.1.z),
        (SOFA.1.x, SOFA.1.z),
    ] {
        // 5 cm legs inset 5 cm from the corners, from the floor to the body.
        let (cx, cz) = (
            x - 0.075 * x.signum(),
            z + 0.075 * if z == SOFA.0.z { 1.0 } else { -1.0 },
        );
        let (min, max) = (
            Vec3::new(cx - 0.025, 0.0, cz - 0.025),
            Vec3::new(cx + 0.025, SOFA_CLEARANCE, cz + 0.025),
        );
        legs.merge(&MeshData::aabb_faces(
            min,
            max,
            Facing::Outward,
            &[Face::NegX, Face::PosX, Face::NegZ, Face::PosZ],
        ));
    }
    b.add_object("sofa_legs", legs, dark, Transform::IDENTITY);
    let spot = DVec3::new(1.9, 0.05, 1.4);
    b.add_light(Light::spot("spot", 400.0, 0.3, 0.4), Transform::aim(spot, DVec3::Y));
    b.add_camera(
        Camera::perspective("camera", degrees(60.0), 4.0 / 3.0),
        Transform::look_at(DVec3::new(-0.3, 0.3, 1.6), DVec3::new(0.0, 0.25, -1.2), DVec3::Y),
    );
    b
}

// ---------------------------------------------------------- glossy floor

/// Room of the glossy-floor scene: x ∈ [−2.5, 2.5], y ∈ [0, 2.6], z ∈ [−2, 2].
pub const GLOSSY_ROOM: (Vec3, Vec3) = (Vec3::new(-2.5, 0.0, -2.0), Vec3::new(2.5, 2.6, 2.0));
/// The floor's glTF factors: base colour, metallic, roughness.
pub const GLOSSY_FLOOR: ([f64; 3], f64, f64) = ([0.5, 0.38, 0.26], 0.0, 0.3);
/// The spot on the floor aimed at the ceiling: position, intensity (W/sr).
pub const GLOSSY_SPOT: (DVec3, f64) = (DVec3::new(-1.4, 0.05, -1.2), 400.0);

/// A closed room with a polished floor, lit by a spot aimed at the
/// ceiling: the ceiling's bright patch lights the room and shows in the
/// floor as a glossy reflection, which the photon methods reach only by
/// sampling the floor's BSDF (a glossy surface stores no photons).
pub fn glossy_floor() -> GltfBuilder {
    let (base, metallic, roughness) = GLOSSY_FLOOR;
    let (spot, intensity) = GLOSSY_SPOT;
    let mut b = GltfBuilder::new(
        "glossy-floor",
        &format!(
            "Closed room 5 x 2.6 x 4 m (x in [-2.5,2.5], y in [0,2.6], z in [-2,2]), white walls \
             and ceiling (0.75); the floor is polished: glTF base colour {base:?}, metallic \
             {metallic}, roughness {roughness} (GGX coat over a diffuse base). A blue-grey \
             cabinet 0.8 x 1.0 x 0.5 m stands by the back wall. Lit ONLY by a spot ({intensity} \
             W/sr, cone 0.3/0.4 rad) on the floor in the back-left corner aimed at the ceiling. \
             The camera looks down at the floor, where the ceiling's bright patch and the walls \
             show as glossy reflections. Intended 64x48 to 320x240."
        ),
    );
    room(
        &mut b,
        "",
        GLOSSY_ROOM,
        &[],
        Material::lambertian("wall_white", [0.75; 3]),
        Material::glossy("floor_polished", base, metallic, roughness),
    );
    let cabinet = b.add_material(Material::lambertian("cabinet", [0.3, 0.35, 0.45]));
    b.add_object(
        "cabinet",
        MeshData::cuboid(Vec3::new(0.8, 1.0, 0.5), Facing::Outward),
        cabinet,
        Transform::from_translation(DVec3::new(0.9, 0.5, -1.65)).rotated_y(degrees(-10.0)),
    );
    b.add_light(Light::spot("spot", intensity, 0.3, 0.4), Transform::aim(spot, DVec3::Y));
    b.add_camera(
        Camera::perspective("camera", degrees(60.0), 4.0 / 3.0),
        Transform::look_at(DVec3::new(0.4, 1.6, 1.8), DVec3::new(-0.4, 0.0, -0.5), DVec3::Y),
    );
    b
}

#[cfg(test)]
mod tests {
    use super::*;

    /// World-space triangles of every mesh of `b`, with their object names.
    fn triangles(b: &GltfBuilder) -> Vec<(String, [DVec3; 3])> {
        let mut out = Vec::new();
        for (name, mesh, _, t) in b.objects() {
            let world = |i: u32| t.translation + t.rotation * (t.scale * mesh.positions[i as usize].as_dvec3());
            for tri in mesh.indices.chunks_exact(3) {
                out.push((name.to_owned(), [world(tri[0]), world(tri[1]), world(tri[2])]));
            }
        }
        out
    }

    /// Distance along `o + t d` to `tri`, if hit.
    fn hit(o: DVec3, d: DVec3, tri: &[DVec3; 3]) -> Option<f64> {
        let (e1, e2) = (tri[1] - tri[0], tri[2] - tri[0]);
        let p = d.cross(e2);
        let det = e1.dot(p);
        if det.abs() < 1e-12 {
            return None;
        }
        let s = o - tri[0];
        let (u, q) = (s.dot(p) / det, s.cross(e1));
        let (v, t) = (d.dot(q) / det, e2.dot(q) / det);
        (u >= 0.0 && v >= 0.0 && u + v <= 1.0 && t > 1e-9).then_some(t)
    }

    /// The first object a ray meets, and whether it meets its front face.
    fn first_hit(tris: &[(String, [DVec3; 3])], o: DVec3, d: DVec3) -> Option<(String, bool)> {
        let mut best: Option<(f64, String, bool)> = None;
        for (name, tri) in tris {
            if let Some(t) = hit(o, d, tri)
                && best.as_ref().is_none_or(|b| t < b.0)
            {
                let front = (tri[1] - tri[0]).cross(tri[2] - tri[0]).dot(d) < 0.0;
                best = Some((t, name.clone(), front));
            }
        }
        best.map(|(_, n, f)| (n, f))
    }

    /// Rays in every direction from `inside` meet a front face: the
    /// enclosure is closed and faces inward.
    fn check_closed(b: &GltfBuilder, inside: DVec3) {
        let tris = triangles(b);
        let n = 40;
        for i in 0..n {
            for j in 0..2 * n {
                let (theta, phi) = (PI * (i as f64 + 0.5) / n as f64, PI * j as f64 / n as f64);
                let d = DVec3::new(theta.sin() * phi.cos(), theta.cos(), theta.sin() * phi.sin());
                let (name, front) =
                    first_hit(&tris, inside, d).unwrap_or_else(|| panic!("{}: ray {d} escapes", b.name()));
                assert!(front, "{}: ray {d} meets the back of {name}", b.name());
            }
        }
    }

    #[test]
    fn every_bias_scene_is_closed_from_its_camera() {
        for build in [door_gap, glass_ball, narrow_spot, low_sofa, glossy_floor] {
            let b = build();
            let (_, cam) = b.cameras().next().unwrap();
            check_closed(&b, cam.translation);
        }
        check_closed(&door_gap(), DOOR_LAMP);
    }

    #[test]
    fn door_gap_rooms_meet_only_through_the_gap_by_the_door() {
        let b = door_gap();
        let tris = triangles(&b);
        // Head-on (along +x) the leaf covers the doorway but for a sliver
        // at the free edge: the leaf swings only a few degrees.
        let mut open = Vec::new();
        for k in 0..180 {
            let z = f64::from(DOORWAY_Z[0]) + 0.005 * (k as f64 + 0.5);
            let (name, _) = first_hit(&tris, DVec3::new(-1.0, 1.0, z), DVec3::X).unwrap();
            if name.starts_with("room_b") {
                open.push(z);
            }
        }
        assert!(open.iter().all(|z| *z > 1.38), "open head-on at {open:?}");
        // The free edge stands DOOR_GAP from the jamb's corner.
        let (_, mesh, _, t) = b.objects().find(|o| o.0 == "door").unwrap();
        let corner = DVec3::new(f64::from(-DOOR_WALL), 1.0, f64::from(DOORWAY_Z[1]));
        let nearest = mesh
            .positions
            .iter()
            .map(|p| t.translation + t.rotation * (t.scale * p.as_dvec3()))
            .filter(|p| p.z > 1.2)
            .map(|p| DVec3::new(p.x, 1.0, p.z).distance(corner))
            .fold(f64::INFINITY, f64::min);
        assert!((0.07..=0.11).contains(&nearest), "gap {nearest} m");
        // Through the gap's middle a ray from room A reaches room B.
        let edge = corner - DVec3::X * DOOR_GAP;
        let through = 0.5 * (edge + corner);
        let from = DVec3::new(-1.5, 1.0, 1.9);
        let d = (through - from).normalize();
        let (name, _) = first_hit(&tris, from, d).unwrap();
        assert!(name.starts_with("room_b") || name == "shared_wall", "{name}");
        assert!(DOOR_LAMP.x < f64::from(DOOR_ROOM_A.1.x));
        let (_, cam) = b.cameras().next().unwrap();
        assert!(cam.translation.x > f64::from(DOOR_ROOM_B.0.x));
    }

    #[test]
    fn the_camera_sees_under_the_sofa_and_never_the_narrow_spot_patch() {
        let b = low_sofa();
        let tris = triangles(&b);
        let (_, cam) = b.cameras().next().unwrap();
        let under = DVec3::new(0.0, 0.0, f64::from(0.5 * (SOFA.0.z + SOFA.1.z)));
        let (name, _) = first_hit(&tris, cam.translation, (under - cam.translation).normalize()).unwrap();
        assert_eq!(name, "floor", "the floor under the sofa is in view");
        let (_, _, _, outer, _) = NARROW_SPOT;
        assert!(outer <= 2.0);
        let room = narrow_spot();
        let (_, cam) = room.cameras().next().unwrap();
        let to_patch = (NARROW_SPOT.1 - cam.translation).normalize();
        assert!(to_patch.dot(cam.forward()) < 0.0, "the patch is behind the camera");
    }
}
