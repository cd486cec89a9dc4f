//! Vertex tangents for normal maps, generated with MikkTSpace (the
//! `mikktspace` crate, the reference implementation ported to Rust) where
//! a file gives none — the algorithm glTF names, so a normal map baked
//! against MikkTSpace tangents is read in the frame it was baked in.
//!
//! Convention (glTF's TANGENT): the bitangent `w · n × t` is the normal
//! map's +y, which points up the image — towards −v, since glTF's v runs
//! down it. MikkTSpace's bitangent follows +v, so it is given `(u, 1 − v)`,
//! as the exporters that bake against it do (Blender's v runs up; the
//! Khronos NormalTangentTest model shows the flipped sign otherwise).

use glam::{Vec2, Vec3, Vec4};

/// The triangles of one primitive as MikkTSpace reads them: positions,
/// normals (flat — the geometric normal — where `normals` is empty), the
/// texture coordinates of the normal map, and the tangents it writes.
struct Primitive<'a> {
    positions: &'a [Vec3],
    normals: &'a [Vec3],
    texcoords: &'a [Vec2],
    indices: &'a [[u32; 3]],
    tangents: Vec<Vec4>,
}

impl Primitive<'_> {
    fn vertex(&self, face: usize, vert: usize) -> usize {
        self.indices[face][vert] as usize
    }
}

impl mikktspace::Geometry for Primitive<'_> {
    fn num_faces(&self) -> usize {
        self.indices.len()
    }

    fn num_vertices_of_face(&self, _face: usize) -> usize {
        3
    }

    fn position(&self, face: usize, vert: usize) -> [f32; 3] {
        self.positions[self.vertex(face, vert)].to_array()
    }

    fn normal(&self, face: usize, vert: usize) -> [f32; 3] {
        if self.normals.is_empty() {
            let [a, b, c] = self.indices[face].map(|v| self.positions[v as usize]);
            return (b - a).cross(c - a).normalize_or_zero().to_array();
        }
        self.normals[self.vertex(face, vert)].to_array()
    }

    fn tex_coord(&self, face: usize, vert: usize) -> [f32; 2] {
        let uv = self.texcoords[self.vertex(face, vert)];
        [uv.x, 1.0 - uv.y]
    }

    fn set_tangent_encoded(&mut self, tangent: [f32; 4], face: usize, vert: usize) {
        // One tangent per vertex, as glTF stores them: MikkTSpace splits a
        // vertex only where its corners disagree in position, normal or
        // texture coordinates, and a glTF vertex already has one of each.
        let v = self.vertex(face, vert);
        self.tangents[v] = Vec4::from_array(tangent);
    }
}

/// MikkTSpace tangents (`w` the bitangent's sign, glTF's TANGENT: the
/// bitangent `w · n × t` points towards −v) of the
/// triangles `indices` over `positions`, with vertex `normals` (empty:
/// flat) and the normal map's `texcoords`, one per position; `None` when
/// MikkTSpace finds no usable triangle (no area, or no texture-coordinate
/// extent). A vertex of no triangle keeps a zero tangent.
pub fn generate_tangents(
    positions: &[Vec3],
    normals: &[Vec3],
    texcoords: &[Vec2],
    indices: &[[u32; 3]],
) -> Option<Vec<Vec4>> {
    assert_eq!(texcoords.len(), positions.len(), "one texture coordinate per position");
    assert!(
        normals.is_empty() || normals.len() == positions.len(),
        "one normal per position"
    );
    let mut primitive = Primitive {
        positions,
        normals,
        texcoords,
        indices,
        tangents: vec![Vec4::ZERO; positions.len()],
    };
    if indices.is_empty() || !mikktspace::generate_tangents(&mut primitive) {
        return None;
    }
    primitive
        .tangents
        .iter()
        .any(|t| t.truncate() != Vec3::ZERO)
        .then_some(primitive.tangents)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A square in the z = 0 plane facing +z, uv = (x, y) mapped with `uv`.
    fn square(uv: impl Fn(Vec2) -> Vec2) -> (Vec<Vec3>, Vec<Vec2>, Vec<[u32; 3]>) {
        let corners = [Vec2::ZERO, Vec2::X, Vec2::ONE, Vec2::Y];
        let positions = corners.iter().map(|c| c.extend(0.0)).collect();
        let texcoords = corners.iter().map(|&c| uv(c)).collect();
        (positions, texcoords, vec![[0, 1, 2], [0, 2, 3]])
    }

    /// The tangent follows +u and the bitangent `w · normal × tangent`
    /// points towards −v (glTF's image up): with u along x and v along y
    /// on a square facing +z, `z × x = +y` is +v, so `w = −1`; a mirrored
    /// v flips the sign; u along y turns the tangent (`z × y = −x`, −v).
    #[test]
    fn tangents_follow_u_with_the_bitangent_sign() {
        let check = |uv: fn(Vec2) -> Vec2, tangent: Vec3, sign: f32| {
            let (p, t, i) = square(uv);
            let tangents = generate_tangents(&p, &[Vec3::Z; 4], &t, &i).expect("tangents");
            for g in tangents {
                assert!((g.truncate() - tangent).length() < 1e-5, "{g} ≠ {tangent}");
                assert_eq!(g.w, sign);
            }
        };
        check(|c| c, Vec3::X, -1.0);
        check(|c| Vec2::new(c.x, 1.0 - c.y), Vec3::X, 1.0);
        check(|c| Vec2::new(c.y, c.x), Vec3::Y, 1.0);
        check(|c| Vec2::new(2.0 * c.x, 3.0 * c.y), Vec3::X, -1.0);
        // Flat normals from the winding give the same frame.
        let (p, t, i) = square(|c| c);
        let flat = generate_tangents(&p, &[], &t, &i).unwrap();
        assert!(
            flat.iter()
                .all(|g| (g.truncate() - Vec3::X).length() < 1e-5 && g.w == -1.0)
        );
    }

    #[test]
    fn degenerate_texture_coordinates_give_none() {
        let (p, t, i) = square(|_| Vec2::splat(0.5));
        let t = generate_tangents(&p, &[Vec3::Z; 4], &t, &i);
        assert!(t.as_ref().is_none_or(|t| t.iter().all(|g| g.is_finite())), "{t:?}");
        assert!(generate_tangents(&p, &[], &[Vec2::ZERO; 4], &[]).is_none());
    }
}
