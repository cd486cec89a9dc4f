//! Flat-shaded triangle meshes for generated scenes: quads, rectangles and
//! axis-aligned boxes whose faces point outward (objects) or inward (rooms).
//!
//! Every face gets its own four vertices, so a vertex NORMAL is its face's
//! normal (flat shading), and every triangle winds counter-clockwise seen
//! from the side its normal points to. That side is the glTF front face: the
//! side an emitter emits from and the side a wall shows to the room.

use glam::Vec3;

/// Geometry of one glTF mesh primitive: indexed triangles with per-vertex
/// normals. Built by the constructors below and combined with [`MeshData::merge`].
#[derive(Clone, Debug, Default, PartialEq)]
pub struct MeshData {
    /// Vertex positions (metres, in the mesh's local frame).
    pub positions: Vec<Vec3>,
    /// Unit vertex normals, one per position.
    pub normals: Vec<Vec3>,
    /// Three indices per triangle, counter-clockwise seen from the front.
    pub indices: Vec<u32>,
}

/// Which way the faces of a box point.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Facing {
    /// Away from the box's centre: a solid object seen from outside.
    Outward,
    /// Towards the box's centre: the walls of a room seen from inside.
    Inward,
}

/// One face of an axis-aligned box, named by the side it lies on
/// (`NegY` = the face at `min.y`: a box's bottom, a room's floor).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Face {
    /// The face at `min.x`.
    NegX,
    /// The face at `max.x`.
    PosX,
    /// The face at `min.y` (floor of a room, bottom of an object).
    NegY,
    /// The face at `max.y` (ceiling of a room, top of an object).
    PosY,
    /// The face at `min.z`.
    NegZ,
    /// The face at `max.z`.
    PosZ,
}

impl Face {
    /// All six faces.
    pub const ALL: [Face; 6] = [Face::NegX, Face::PosX, Face::NegY, Face::PosY, Face::NegZ, Face::PosZ];

    /// The face's normal pointing away from the box, and two tangent axes
    /// `(u, v)` with `u × v` = that normal.
    fn frame(self) -> (Vec3, Vec3, Vec3) {
        match self {
            Face::PosX => (Vec3::X, Vec3::Y, Vec3::Z),
            Face::NegX => (Vec3::NEG_X, Vec3::Z, Vec3::Y),
            Face::PosY => (Vec3::Y, Vec3::Z, Vec3::X),
            Face::NegY => (Vec3::NEG_Y, Vec3::X, Vec3::Z),
            Face::PosZ => (Vec3::Z, Vec3::X, Vec3::Y),
            Face::NegZ => (Vec3::NEG_Z, Vec3::Y, Vec3::X),
        }
    }
}

impl MeshData {
    /// A planar quad with corners `a, b, c, d` in counter-clockwise order
    /// seen from its front; the normal follows from that winding.
    pub fn quad(corners: [Vec3; 4]) -> Self {
        let mut mesh = Self::default();
        mesh.push_quad(corners);
        mesh
    }

    /// A rectangle centred at `center` spanned by the half-edge vectors
    /// `half_u` and `half_v`, facing `half_u × half_v`.
    pub fn rect(center: Vec3, half_u: Vec3, half_v: Vec3) -> Self {
        Self::quad([
            center - half_u - half_v,
            center + half_u - half_v,
            center + half_u + half_v,
            center - half_u + half_v,
        ])
    }

    /// All six faces of the axis-aligned box `[min, max]`.
    pub fn aabb(min: Vec3, max: Vec3, facing: Facing) -> Self {
        Self::aabb_faces(min, max, facing, &Face::ALL)
    }

    /// A box of edge lengths `size` centred at the origin (place it with a
    /// node transform).
    pub fn cuboid(size: Vec3, facing: Facing) -> Self {
        Self::aabb(-0.5 * size, 0.5 * size, facing)
    }

    /// Some faces of the axis-aligned box `[min, max]`, e.g. an open-fronted
    /// room, or one wall of it for its own material.
    pub fn aabb_faces(min: Vec3, max: Vec3, facing: Facing, faces: &[Face]) -> Self {
        assert!(min.cmple(max).all(), "box min {min} must not exceed max {max}");
        // Corner coordinates are taken from `min`/`max` as given (never
        // recomputed as centre ± half-size), so the POSITION bounds are exact.
        let corner = |signs: Vec3| Vec3::select(signs.cmplt(Vec3::ZERO), min, max);
        let mut mesh = Self::default();
        for &face in faces {
            let (n, u, v) = face.frame();
            let mut corners = [n - u - v, n + u - v, n + u + v, n - u + v].map(corner);
            if facing == Facing::Inward {
                corners.reverse();
            }
            mesh.push_quad(corners);
        }
        mesh
    }

    /// A UV sphere of `radius` centred at the origin, facing outward, with
    /// `stacks` bands of latitude and `slices` of longitude and smooth
    /// (radial) vertex normals: the one curved, smooth-shaded mesh here.
    pub fn uv_sphere(radius: f32, stacks: u32, slices: u32) -> Self {
        assert!(radius > 0.0 && stacks >= 2 && slices >= 3);
        let mut mesh = Self::default();
        for i in 0..=stacks {
            let theta = std::f32::consts::PI * i as f32 / stacks as f32;
            for j in 0..=slices {
                let phi = std::f32::consts::TAU * j as f32 / slices as f32;
                let n = Vec3::new(theta.sin() * phi.cos(), theta.cos(), -theta.sin() * phi.sin());
                mesh.positions.push(radius * n);
                mesh.normals.push(n);
            }
        }
        let row = slices + 1;
        for i in 0..stacks {
            for j in 0..slices {
                let (a, b) = (i * row + j, (i + 1) * row + j);
                // Counter-clockwise seen from outside; skip the degenerate
                // triangles at the poles.
                if i != 0 {
                    mesh.indices.extend_from_slice(&[a, b, a + 1]);
                }
                if i + 1 != stacks {
                    mesh.indices.extend_from_slice(&[a + 1, b, b + 1]);
                }
            }
        }
        mesh
    }

    /// Appends a planar quad (see [`MeshData::quad`]).
    pub fn push_quad(&mut self, corners: [Vec3; 4]) {
        let [a, b, c, d] = corners;
        let normal = (b - a).cross(c - a).normalize();
        assert!(normal.is_finite(), "degenerate quad {corners:?}");
        debug_assert!(
            (d - a).dot(normal).abs() <= 1e-5 * (c - a).length(),
            "quad {corners:?} is not planar"
        );
        let base = u32::try_from(self.positions.len()).expect("mesh too large for u32 indices");
        self.positions.extend_from_slice(&corners);
        self.normals.extend_from_slice(&[normal; 4]);
        self.indices
            .extend_from_slice(&[base, base + 1, base + 2, base, base + 2, base + 3]);
    }

    /// Appends another mesh's triangles.
    pub fn merge(&mut self, other: &MeshData) {
        let base = u32::try_from(self.positions.len()).expect("mesh too large for u32 indices");
        self.positions.extend_from_slice(&other.positions);
        self.normals.extend_from_slice(&other.normals);
        self.indices.extend(other.indices.iter().map(|i| base + i));
    }

    /// Number of triangles.
    pub fn triangle_count(&self) -> usize {
        self.indices.len() / 3
    }

    /// Each triangle's unit geometric normal, from its winding.
    #[cfg(test)]
    pub fn winding_normals(&self) -> Vec<Vec3> {
        self.indices
            .chunks_exact(3)
            .map(|t| {
                let [a, b, c] = [0, 1, 2].map(|k| self.positions[t[k] as usize]);
                (b - a).cross(c - a).normalize()
            })
            .collect()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Every triangle's stored vertex normals equal its winding normal.
    fn check_winding_matches_normals(mesh: &MeshData) {
        for (t, n) in mesh.indices.chunks_exact(3).zip(mesh.winding_normals()) {
            for &i in t {
                let stored = mesh.normals[i as usize];
                assert!(stored.abs_diff_eq(n, 1e-6), "normal {stored} vs winding {n}");
            }
        }
    }

    #[test]
    fn box_faces_point_out_or_in_and_wind_counter_clockwise() {
        let (min, max) = (Vec3::new(-1.0, 0.0, 2.0), Vec3::new(3.0, 0.5, 2.25));
        let centre = 0.5 * (min + max);
        for facing in [Facing::Outward, Facing::Inward] {
            let mesh = MeshData::aabb(min, max, facing);
            assert_eq!(mesh.triangle_count(), 12);
            check_winding_matches_normals(&mesh);
            for (p, n) in mesh.positions.iter().zip(&mesh.normals) {
                let outward = (*p - centre).dot(*n) > 0.0;
                assert_eq!(outward, facing == Facing::Outward);
            }
            let lo = mesh.positions.iter().fold(Vec3::INFINITY, |a, p| a.min(*p));
            let hi = mesh.positions.iter().fold(Vec3::NEG_INFINITY, |a, p| a.max(*p));
            assert_eq!((lo, hi), (min, max));
        }
    }

    #[test]
    fn single_face_lies_on_its_side() {
        let room = MeshData::aabb_faces(Vec3::ZERO, Vec3::ONE, Facing::Inward, &[Face::NegY]);
        assert!(room.positions.iter().all(|p| p.y == 0.0));
        assert!(room.normals.iter().all(|n| *n == Vec3::Y), "a floor faces up");
        check_winding_matches_normals(&room);
    }

    #[test]
    fn rect_faces_u_cross_v() {
        let light = MeshData::rect(Vec3::Y, 0.5 * Vec3::X, 0.25 * Vec3::Z);
        assert!(light.normals.iter().all(|n| *n == Vec3::NEG_Y));
        check_winding_matches_normals(&light);
    }

    #[test]
    fn sphere_faces_outward_on_its_radius() {
        let s = MeshData::uv_sphere(0.5, 8, 12);
        assert_eq!(s.triangle_count(), 2 * 12 * (8 - 1));
        for (t, n) in s.indices.chunks_exact(3).zip(s.winding_normals()) {
            let centroid = t.iter().map(|&i| s.positions[i as usize]).sum::<Vec3>() / 3.0;
            assert!(n.dot(centroid) > 0.0, "triangle {t:?} faces inward");
        }
        assert!(s.positions.iter().all(|p| (p.length() - 0.5).abs() < 1e-6));
    }

    #[test]
    fn merge_offsets_indices() {
        let mut a = MeshData::rect(Vec3::ZERO, Vec3::X, Vec3::Y);
        a.merge(&MeshData::rect(Vec3::Z, Vec3::X, Vec3::Y));
        assert_eq!(a.indices[6..], [4, 5, 6, 4, 6, 7]);
        check_winding_matches_normals(&a);
    }
}
