//! Triangle meshes as plain data.

use crate::Bounds3;
use crate::ray::SurfacePoint;
use crate::sampling::sample_uniform_triangle;
use crate::triangle::interpolate_point;
use glam::{Vec2, Vec3, Vec4};

/// All triangles of a scene in world space, as flat arrays: positions,
/// optional per-vertex normals and texture-coordinate sets, index triples,
/// and one opaque material id per triangle.
#[derive(Clone, Debug, Default)]
pub struct TriangleMesh {
    /// Vertex positions.
    pub positions: Vec<Vec3>,
    /// Unit vertex normals, one per position, or empty (flat shading).
    pub normals: Vec<Vec3>,
    /// Texture coordinates (glTF TEXCOORD_0), one per position, or empty.
    /// Hits carry these ([`SurfaceInteraction::uv`](crate::SurfaceInteraction::uv)).
    pub texcoords: Vec<Vec2>,
    /// The further texture-coordinate sets: `texcoord_sets[n − 1]` is
    /// TEXCOORD_n, one per position or empty.
    pub texcoord_sets: Vec<Vec<Vec2>>,
    /// Unit tangents with the bitangent's sign in `w` (glTF TANGENT:
    /// bitangent = `w · normal × tangent`, the normal map's +y, towards
    /// −v), one per position, or empty.
    /// Only what a normal map needs: zero where a vertex has none.
    pub tangents: Vec<Vec4>,
    /// Vertex indices of each triangle; winding gives the front side.
    pub indices: Vec<[u32; 3]>,
    /// The material id of each triangle (opaque to this crate).
    pub material_ids: Vec<u32>,
}

impl TriangleMesh {
    /// A mesh from positions and triangles, flat-shaded, no texcoords.
    pub fn from_triangles(positions: Vec<Vec3>, indices: Vec<[u32; 3]>, material_ids: Vec<u32>) -> Self {
        assert_eq!(indices.len(), material_ids.len(), "one material id per triangle");
        Self {
            positions,
            normals: Vec::new(),
            texcoords: Vec::new(),
            texcoord_sets: Vec::new(),
            tangents: Vec::new(),
            indices,
            material_ids,
        }
    }

    /// Appends another mesh (its indices shifted). Normals and texcoords
    /// stay consistent: a side that lacks them gets flat normals
    /// (geometric) and zero texcoords.
    pub fn append(&mut self, other: &TriangleMesh) {
        let base = self.positions.len() as u32;
        let (mine, theirs) = (self.positions.len(), other.positions.len());
        extend_attribute(&mut self.normals, &other.normals, mine, theirs);
        extend_attribute(&mut self.texcoords, &other.texcoords, mine, theirs);
        extend_attribute(&mut self.tangents, &other.tangents, mine, theirs);
        let sets = self.texcoord_sets.len().max(other.texcoord_sets.len());
        self.texcoord_sets.resize(sets, Vec::new());
        for (n, set) in self.texcoord_sets.iter_mut().enumerate() {
            extend_attribute(set, other.texcoord_sets.get(n).map_or(&[], |s| &s[..]), mine, theirs);
        }
        self.positions.extend_from_slice(&other.positions);
        self.indices
            .extend(other.indices.iter().map(|t| [t[0] + base, t[1] + base, t[2] + base]));
        self.material_ids.extend_from_slice(&other.material_ids);
    }

    /// Number of triangles.
    pub fn len(&self) -> usize {
        self.indices.len()
    }

    /// True when the mesh has no triangles.
    pub fn is_empty(&self) -> bool {
        self.indices.is_empty()
    }

    /// The three vertex positions of triangle `i`.
    #[inline]
    pub fn vertices(&self, i: u32) -> [Vec3; 3] {
        let [a, b, c] = self.indices[i as usize];
        [
            self.positions[a as usize],
            self.positions[b as usize],
            self.positions[c as usize],
        ]
    }

    /// `(p1 − p0) × (p2 − p0)`: twice the area times the front normal.
    #[inline]
    pub fn area_vector(&self, i: u32) -> Vec3 {
        let [p0, p1, p2] = self.vertices(i);
        (p1 - p0).cross(p2 - p0)
    }

    /// Area of triangle `i` (computed in f64 so slivers in big scenes stay exact-ish).
    pub fn area(&self, i: u32) -> f64 {
        let [p0, p1, p2] = self.vertices(i);
        let (a, b) = ((p1 - p0).as_dvec3(), (p2 - p0).as_dvec3());
        a.cross(b).length() * 0.5
    }

    /// Summed area of all triangles.
    pub fn total_area(&self) -> f64 {
        (0..self.len() as u32).map(|i| self.area(i)).sum()
    }

    /// Bounds of all vertices referenced by triangles.
    pub fn bounds(&self) -> Bounds3 {
        Bounds3::from_points(self.indices.iter().flatten().map(|&v| self.positions[v as usize]))
    }

    /// Unit geometric normal of triangle `i` (front side by winding), or
    /// zero for a degenerate triangle.
    #[inline]
    pub fn geometric_normal(&self, i: u32) -> Vec3 {
        self.area_vector(i).normalize_or_zero()
    }

    /// Shading normal at barycentrics `b`: interpolated vertex normals,
    /// falling back to the geometric normal where they are absent or vanish.
    #[inline]
    pub fn shading_normal(&self, i: u32, b: [f32; 3], n_geom: Vec3) -> Vec3 {
        if self.normals.is_empty() {
            return n_geom;
        }
        let [a, c, d] = self.indices[i as usize];
        let n = self.normals[a as usize] * b[0] + self.normals[c as usize] * b[1] + self.normals[d as usize] * b[2];
        let n = n.normalize_or_zero();
        if n == Vec3::ZERO { n_geom } else { n }
    }

    /// Texture coordinates at barycentrics `b` (zero without texcoords).
    #[inline]
    pub fn texcoord(&self, i: u32, b: [f32; 3]) -> Vec2 {
        if self.texcoords.is_empty() {
            return Vec2::ZERO;
        }
        let [a, c, d] = self.indices[i as usize];
        self.texcoords[a as usize] * b[0] + self.texcoords[c as usize] * b[1] + self.texcoords[d as usize] * b[2]
    }

    /// Texture coordinates of set `set` (TEXCOORD_`set`) at barycentrics
    /// `b` (zero where the mesh has no such set).
    #[inline]
    pub fn texcoord_in(&self, set: u32, i: u32, b: [f32; 3]) -> Vec2 {
        if set == 0 {
            return self.texcoord(i, b);
        }
        match self.texcoord_sets.get(set as usize - 1) {
            Some(uv) if !uv.is_empty() => {
                let [a, c, d] = self.indices[i as usize];
                uv[a as usize] * b[0] + uv[c as usize] * b[1] + uv[d as usize] * b[2]
            }
            _ => Vec2::ZERO,
        }
    }

    /// The tangent frame at barycentrics `b` for a normal map: the
    /// interpolated tangent made orthogonal to the shading normal `n`
    /// (Gram–Schmidt) and the bitangent `w · n × t`, or `None` where the
    /// mesh has no tangents or they vanish there.
    #[inline]
    pub fn tangent_frame(&self, i: u32, b: [f32; 3], n: Vec3) -> Option<(Vec3, Vec3)> {
        if self.tangents.is_empty() {
            return None;
        }
        let [a, c, d] = self.indices[i as usize];
        let t = self.tangents[a as usize] * b[0] + self.tangents[c as usize] * b[1] + self.tangents[d as usize] * b[2];
        let tangent = (t.truncate() - n * n.dot(t.truncate())).normalize_or_zero();
        // The sign is the same at the three corners of a well-formed
        // triangle; interpolated across a mirror seam it is the majority's.
        let sign = if t.w < 0.0 { -1.0 } else { 1.0 };
        (tangent != Vec3::ZERO).then(|| (tangent, n.cross(tangent) * sign))
    }

    /// A uniformly distributed point on triangle `i` from `u ∈ [0,1)²`
    /// (pdf `1/area` with respect to area), with its error bound and the
    /// geometric normal, and the barycentrics used.
    pub fn sample_area(&self, i: u32, u: Vec2) -> (SurfacePoint, [f32; 3]) {
        let b = sample_uniform_triangle(u);
        let v = self.vertices(i);
        let (p, p_error) = interpolate_point(v, b, 6);
        (
            SurfacePoint {
                p,
                p_error,
                n: self.geometric_normal(i),
            },
            b,
        )
    }
}

/// Appends `theirs` vertices' attribute `other` to `mine` vertices'
/// `attribute`, keeping it one per position: empty when both sides lack
/// it, zero-filled on the side that does.
fn extend_attribute<T: Copy + Default>(attribute: &mut Vec<T>, other: &[T], mine: usize, theirs: usize) {
    if attribute.is_empty() && other.is_empty() {
        return;
    }
    attribute.resize(mine, T::default());
    if other.is_empty() {
        attribute.resize(mine + theirs, T::default());
    } else {
        attribute.extend_from_slice(other);
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn append_keeps_attributes_aligned() {
        let mut a = TriangleMesh::from_triangles(vec![Vec3::ZERO, Vec3::X, Vec3::Y], vec![[0, 1, 2]], vec![0]);
        let mut b = a.clone();
        b.normals = vec![Vec3::Z; 3];
        a.append(&b);
        assert_eq!(a.positions.len(), 6);
        assert_eq!(a.normals.len(), 6);
        assert_eq!(a.indices[1], [3, 4, 5]);
        assert!((a.total_area() - 1.0).abs() < 1e-12);
        // The first half had no normals: the shading normal falls back to geometric.
        assert_eq!(a.shading_normal(0, [1.0 / 3.0; 3], Vec3::Z), Vec3::Z);
        // A second texture-coordinate set on one side only: zero on the other.
        let mut c = b.clone();
        c.texcoord_sets = vec![Vec::new(), vec![Vec2::ONE, Vec2::X, Vec2::Y]];
        a.append(&c);
        assert_eq!(a.texcoord_sets.len(), 2);
        assert!(a.texcoord_sets[0].is_empty());
        assert_eq!(a.texcoord_sets[1].len(), 9);
        assert_eq!(a.texcoord_in(2, 0, [1.0, 0.0, 0.0]), Vec2::ZERO);
        assert_eq!(a.texcoord_in(2, 2, [0.5, 0.5, 0.0]), Vec2::new(1.0, 0.5));
        assert_eq!(a.texcoord_in(3, 2, [0.5, 0.5, 0.0]), Vec2::ZERO, "a set the mesh lacks");
    }
}
