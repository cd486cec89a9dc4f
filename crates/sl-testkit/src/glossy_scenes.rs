//! The scenes that check the glossy BSDFs (issue 16) against an
//! independent renderer, Mitsuba 3 (`scripts/mitsuba/glossy.py`), written
//! by `cargo xtask scenes` beside the others (listed in
//! [`crate::scenes::ALL`]). Both are the Cornell box's shell with its
//! ceiling light ([`crate::scenes`]) and glossy objects of the materials
//! for which Mitsuba has an exact counterpart:
//!
//! - `glossy-metal`: two white-metal spheres (metallic 1, base colour 1),
//!   roughness 0.3 and 0.7. Schlick's Fresnel with F0 = 1 is 1 at every
//!   angle, so the BSDF is GGX with height-correlated masking alone —
//!   Mitsuba's `roughconductor` with `material = "none"` but for its
//!   masking term, which the converter swaps.
//! - `rough-glass`: a solid rough glass sphere (roughness 0.2) on the floor
//!   and a rough glass block (roughness 0.5) just above it, ior 1.5
//!   (`KHR_materials_volume`: a solid): Walter et al.'s rough dielectric,
//!   Mitsuba's `roughdielectric` but for its masking term.
//!
//! Intended 64×48: small enough for a few minutes per render in each
//! renderer.

use glam::DVec3;

use crate::gltf_writer::{GltfBuilder, Material, Transform};
use crate::mesh::{Facing, MeshData};
use crate::scenes::{cornell_camera, cornell_shell};

/// The rough white-metal spheres: centre, radius, roughness.
pub const METAL_SPHERES: [(DVec3, f64, f64); 2] = [
    (DVec3::new(-0.22, 0.2, -0.15), 0.2, 0.3),
    (DVec3::new(0.22, 0.18, 0.12), 0.18, 0.7),
];

/// The Cornell box with two rough white-metal spheres.
pub fn glossy_metal() -> GltfBuilder {
    let mut b = GltfBuilder::new(
        "glossy-metal",
        "Cornell box, 1 m, open front (+z): white floor, ceiling and back wall, red left wall, \
         green right wall, lit only by a 0.25 x 0.2 m emissive quad under the ceiling (radiance \
         15 W/sr/m^2). Two white-metal spheres (glTF metallic 1, base colour 1: GGX with F = 1) \
         on the floor: radius 0.2 m at roughness 0.3 (left, back) and radius 0.18 m at \
         roughness 0.7 (right, front). Made to compare the GGX BSDF with Mitsuba 3. Intended \
         64x48.",
    );
    cornell_shell(&mut b);
    for (i, (centre, radius, roughness)) in METAL_SPHERES.into_iter().enumerate() {
        let metal = b.add_material(Material::glossy(
            &format!("white_metal_{roughness}"),
            [1.0; 3],
            1.0,
            roughness,
        ));
        b.add_object(
            &format!("sphere_{i}"),
            MeshData::uv_sphere(radius as f32, 24, 48),
            metal,
            Transform::from_translation(centre),
        );
    }
    cornell_camera(&mut b);
    b
}

/// The rough glass sphere: centre, radius, roughness.
pub const GLASS_SPHERE: (DVec3, f64, f64) = (DVec3::new(-0.2, 0.2, -0.05), 0.2, 0.2);
/// The rough glass block: centre, edge lengths, roughness. It stands
/// [`BLOCK_GAP`] above the floor: a face coplanar with the floor would
/// leave which of the two a ray meets to each renderer's tie-breaking (the
/// first comparison, with the block on the floor, differed by 4 % there).
pub const GLASS_BLOCK: (DVec3, DVec3, f64) = (DVec3::new(0.22, 0.15 + BLOCK_GAP, -0.2), DVec3::new(0.3, 0.3, 0.1), 0.5);
/// The air gap under the glass block, metres.
pub const BLOCK_GAP: f64 = 0.01;

/// The Cornell box with a rough glass sphere and a rough glass block.
pub fn rough_glass() -> GltfBuilder {
    let mut b = GltfBuilder::new(
        "rough-glass",
        "Cornell box, 1 m, open front (+z): white floor, ceiling and back wall, red left wall, \
         green right wall, lit only by a 0.25 x 0.2 m emissive quad under the ceiling (radiance \
         15 W/sr/m^2). On the floor, solid rough glass of ior 1.5 (KHR_materials_volume): a \
         sphere of radius 0.2 m at roughness 0.2 (left) and a 0.3 x 0.3 x 0.1 m block at \
         roughness 0.5 (right, turned 20 deg, 1 cm above the floor). Made to compare the rough dielectric with \
         Mitsuba 3. Intended 64x48.",
    );
    cornell_shell(&mut b);
    let (centre, radius, roughness) = GLASS_SPHERE;
    let glass = |name: &str, thickness: f64, roughness: f64| Material {
        roughness,
        ..Material::glass(name, 1.5, thickness)
    };
    let sphere = b.add_material(glass("rough_glass_0.2", 2.0 * radius, roughness));
    b.add_object(
        "sphere",
        MeshData::uv_sphere(radius as f32, 24, 48),
        sphere,
        Transform::from_translation(centre),
    );
    let (centre, size, roughness) = GLASS_BLOCK;
    let block = b.add_material(glass("rough_glass_0.5", size.z, roughness));
    b.add_object(
        "block",
        MeshData::cuboid(size.as_vec3(), Facing::Outward),
        block,
        Transform::from_translation(centre).rotated_y(20f64.to_radians()),
    );
    cornell_camera(&mut b);
    b
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Every object stands inside the box on its floor (the glass block
    /// just above it), none overlapping.
    #[test]
    fn objects_rest_on_the_floor_inside_the_box() {
        let inside = |c: DVec3, r: f64| c.x.abs() + r < 0.5 && c.z.abs() + r < 0.5 && (c.y - r).abs() < 1e-9;
        for (c, r, _) in METAL_SPHERES {
            assert!(inside(c, r), "{c} r {r}");
        }
        let [(a, ra, _), (b, rb, _)] = METAL_SPHERES;
        assert!(a.distance(b) > ra + rb);
        let (c, r, _) = GLASS_SPHERE;
        assert!(inside(c, r));
        let (bc, size, _) = GLASS_BLOCK;
        // The block's bounding circle in plan, and its bottom off the floor.
        let plan = 0.5 * DVec3::new(size.x, 0.0, size.z).length();
        assert!(bc.x.abs() + plan < 0.5 && bc.z.abs() + plan < 0.5);
        assert!((bc.y - 0.5 * size.y - BLOCK_GAP).abs() < 1e-9 && BLOCK_GAP >= 0.005);
        assert!(DVec3::new(bc.x - c.x, 0.0, bc.z - c.z).length() > plan + r);
    }
}
