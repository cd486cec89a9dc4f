//! Watertight ray–triangle intersection (Woop, Benthin, Wald 2013, as in
//! pbrt-v4 §6.5.3) and the surface interaction built from its barycentrics.

use crate::float::{difference_of_products, gamma};
use crate::ray::{Ray, SurfacePoint};
use glam::{Mat3A, Vec2, Vec3, Vec3A, Vec3Swizzles};

/// Where a ray meets a triangle: the ray parameter and barycentrics
/// (`p = b0·p0 + b1·p1 + b2·p2`).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct TriangleHit {
    /// Ray parameter of the hit, in units of the ray's `dir`.
    pub t: f32,
    /// Barycentric weight of vertex 0.
    pub b0: f32,
    /// Barycentric weight of vertex 1.
    pub b1: f32,
    /// Barycentric weight of vertex 2.
    pub b2: f32,
}

/// The per-ray part of the watertight test: the axis permutation and shear
/// that map the ray onto +z. Computed once per ray, used for every triangle.
#[derive(Clone, Copy, Debug)]
pub(crate) struct ShearedRay {
    origin: Vec3A,
    /// The ray's direction, for the exact plane test of hits near the origin.
    dir: Vec3,
    /// The axis the ray is mapped onto (its largest direction component);
    /// `kx = kz + 1`, `ky = kz + 2` (mod 3), so the permutation is a rotation.
    kz: usize,
    /// The shear of x and y by z: `(sx, sy, 0)`.
    shear: Vec3A,
    sz: f32,
    /// The origin permuted `(kx, ky, kz)`, each component in every lane:
    /// [`ShearedTriangle`] moves three vertices' x (y, z) at once.
    origin_lanes: [Vec3A; 3],
}

/// A triangle in the ray's frame, one vector per coordinate (lane `i` is
/// vertex `i`): x and y sheared, z not yet scaled by `sz`. Built with the
/// same operations as [`ShearedRay::transform`] of each vertex, so every
/// lane holds that vertex's coordinate bit for bit; the edge functions
/// then read their operands as lane rotations instead of gathering twelve
/// scalars from three per-vertex vectors.
#[derive(Clone, Copy, Debug)]
struct ShearedTriangle {
    x: Vec3A,
    y: Vec3A,
    z: Vec3A,
}

impl ShearedRay {
    #[inline]
    pub(crate) fn new(ray: &Ray) -> Self {
        let ad = ray.dir.abs();
        let kz = if ad.x > ad.y {
            if ad.x > ad.z { 0 } else { 2 }
        } else if ad.y > ad.z {
            1
        } else {
            2
        };
        let kx = if kz == 2 { 0 } else { kz + 1 };
        let ky = if kx == 2 { 0 } else { kx + 1 };
        let d = Vec3::new(ray.dir[kx], ray.dir[ky], ray.dir[kz]);
        // `(−dx/dz, −dy/dz, 1/dz)` in one vector division (IEEE division
        // lane by lane: the same bits as three scalar ones).
        let q = Vec3A::new(-d.x, -d.y, 1.0) / Vec3A::splat(d.z);
        let o = ray.origin;
        Self {
            origin: Vec3A::from(o),
            dir: ray.dir,
            kz,
            shear: Vec3A::new(q.x, q.y, 0.0),
            sz: q.z,
            origin_lanes: [o[kx], o[ky], o[kz]].map(Vec3A::splat),
        }
    }

    /// The triangle `p0 p1 p2` in the ray's frame ([`ShearedTriangle`]):
    /// per lane `p[k] − o[k]` permuted to `(kx, ky, kz)`, then `x + sx·z`
    /// and `y + sy·z` — [`ShearedRay::transform`]'s operations.
    #[inline(always)]
    fn shear_triangle(&self, p0: Vec3A, p1: Vec3A, p2: Vec3A) -> ShearedTriangle {
        let t = Mat3A::from_cols(p0, p1, p2).transpose();
        let (px, py, pz) = (t.x_axis, t.y_axis, t.z_axis);
        // The permutation `transform` applies as `yzx` / `zxy` swizzles.
        let (vx, vy, vz) = match self.kz {
            0 => (py, pz, px),
            1 => (pz, px, py),
            _ => (px, py, pz),
        };
        let [ox, oy, oz] = self.origin_lanes;
        let (vx, vy, vz) = (vx - ox, vy - oy, vz - oz);
        ShearedTriangle {
            x: vx + Vec3A::splat(self.shear.x) * vz,
            y: vy + Vec3A::splat(self.shear.y) * vz,
            z: vz,
        }
    }

    /// A vertex in the ray's frame: moved to the origin, permuted `(kx,
    /// ky, kz)` (a rotation of the components) and sheared in x and y, z
    /// kept (pbrt's `p0t.x += sx * p0t.z`, lane by lane).
    #[cfg(test)]
    fn transform(&self, p: Vec3A) -> Vec3A {
        let v = p - self.origin;
        let v = match self.kz {
            0 => v.yzx(),
            1 => v.zxy(),
            _ => v,
        };
        let mut t = v + self.shear * Vec3A::splat(v.z);
        t.z = v.z;
        t
    }

    /// pbrt-v4 `IntersectTriangle`: the hit with `0 < t < t_max`, if any.
    /// Edges shared by two triangles are never missed by both (watertight),
    /// from either side.
    #[inline(always)]
    pub(crate) fn intersect(&self, p0: Vec3A, p1: Vec3A, p2: Vec3A, t_max: f32) -> Option<TriangleHit> {
        self.intersect_guarded(p0, p1, p2, t_max, true)
    }

    /// [`intersect`](Self::intersect) with `guard_origin = false`: hits
    /// that the conservative error bound cannot place in front of the
    /// origin count too. For segments whose ends are already held off every
    /// surface, where a missed blocker is worse than a spurious one: the
    /// bound grows as (triangle size / |dir|)², so a wall a few µm from the
    /// origin of a unit ray (a few tenths of a millimetre along a short
    /// unnormalised one) is otherwise never found.
    #[inline(always)]
    pub(crate) fn intersect_guarded(
        &self,
        p0: Vec3A,
        p1: Vec3A,
        p2: Vec3A,
        t_max: f32,
        guard_origin: bool,
    ) -> Option<TriangleHit> {
        let st = self.shear_triangle(p0, p1, p2);
        let (xt, yt) = (st.x, st.y);
        if certainly_outside_lanes(xt, yt) {
            return None;
        }
        // Edge functions with exact signs (`difference_of_products` works in
        // f64), so pbrt's f64 re-evaluation of zero edge values is already
        // done: a shared edge gets opposite signs in its two triangles, or
        // zero in both, and zero counts as inside. No ray falls through.
        // (Lane i of `xt`, `yt` is pbrt's `pit.x`, `pit.y`.)
        let e0 = difference_of_products(xt.y, yt.z, yt.y, xt.z);
        let e1 = difference_of_products(xt.z, yt.x, yt.z, xt.x);
        let e2 = difference_of_products(xt.x, yt.y, yt.x, xt.y);
        if (e0 < 0.0 || e1 < 0.0 || e2 < 0.0) && (e0 > 0.0 || e1 > 0.0 || e2 > 0.0) {
            return None;
        }
        let det = e0 + e1 + e2;
        if det == 0.0 {
            return None;
        }

        let zt = st.z * Vec3A::splat(self.sz);
        let t_scaled = e0 * zt.x + e1 * zt.y + e2 * zt.z;
        if det < 0.0 && (t_scaled >= 0.0 || t_scaled < t_max * det) {
            return None;
        }
        if det > 0.0 && (t_scaled <= 0.0 || t_scaled > t_max * det) {
            return None;
        }

        let inv_det = 1.0 / det;
        let (b0, b1, b2) = (e0 * inv_det, e1 * inv_det, e2 * inv_det);
        let t = t_scaled * inv_det;
        if t.partial_cmp(&t_max) != Some(std::cmp::Ordering::Less) {
            return None;
        }
        if !guard_origin {
            return Some(TriangleHit { t, b0, b1, b2 });
        }

        // Conservative bound on t's error: reject hits that may be behind
        // the origin (pbrt-v4 §6.8.7). This is what makes spawned rays safe.
        let max_zt = zt.x.abs().max(zt.y.abs()).max(zt.z.abs());
        let delta_z = gamma(3) * max_zt;
        let max_xt = xt.x.abs().max(xt.y.abs()).max(xt.z.abs());
        let max_yt = yt.x.abs().max(yt.y.abs()).max(yt.z.abs());
        let delta_x = gamma(5) * (max_xt + max_zt);
        let delta_y = gamma(5) * (max_yt + max_zt);
        let delta_e = 2.0 * (gamma(2) * max_xt * max_yt + delta_y * max_xt + delta_x * max_yt);
        let max_e = e0.abs().max(e1.abs()).max(e2.abs());
        let delta_t = 3.0 * (gamma(3) * max_e * max_zt + delta_e * max_zt + delta_z * max_e) * inv_det.abs();
        if t <= delta_t && !plane_ahead(self.origin.into(), self.dir, p0.into(), p1.into(), p2.into()) {
            return None;
        }
        Some(TriangleHit { t, b0, b1, b2 })
    }
}

/// [`certainly_outside_lanes`] of three transformed vertices (the tests'
/// form).
#[cfg(test)]
fn certainly_outside(p0t: Vec3A, p1t: Vec3A, p2t: Vec3A) -> bool {
    let xt = Vec3A::new(p0t.x, p1t.x, p2t.x);
    let yt = Vec3A::new(p0t.y, p1t.y, p2t.y);
    certainly_outside_lanes(xt, yt)
}

/// True when the three edge functions of the transformed triangle (vertex
/// `i`'s x and y in lane `i` of `xt` and `yt`), each computed in f32 with
/// its rounding error bounded, certainly have opposite signs: the exact
/// (f64) test would reject the ray too. Most triangles a walk tests are
/// such misses, and this skips their f64 work; every other case goes on
/// to the exact test, so no hit changes by a bit.
#[inline(always)]
fn certainly_outside_lanes(xt: Vec3A, yt: Vec3A) -> bool {
    // Lane i holds edge i's `a·b − c·d` (as in the exact test below):
    // a = (x1, x2, x0), b = (y2, y0, y1), c = (y1, y2, y0), d = (x2, x0, x1).
    let (a, b, c, d) = (xt.yzx(), yt.zxy(), yt.yzx(), xt.zxy());
    let (ab, cd) = (a * b, c * d);
    let e = ab - cd;
    // |e − exact| ≤ γ(2)(|a·b| + |c·d|) for the three roundings; γ(3) on
    // the rounded products covers that and the bound's own rounding, and
    // the absolute term products that underflow. NaN compares false: no
    // rejection.
    let bound = (ab.abs() + cd.abs()) * gamma(3) + Vec3A::splat(f32::MIN_POSITIVE);
    e.cmplt(-bound).any() && e.cmpgt(bound).any()
}

/// Whether the plane of triangle `p0 p1 p2` is certainly crossed ahead of
/// `o` along `d` (`t > 0`), decided in f64 from the exact f32 inputs: the
/// watertight test's error bound on `t` grows as (triangle size / |d|)², so
/// by itself it cannot place a wall a few µm from the origin in front, and
/// rays spawned in a concave corner passed through the perpendicular wall
/// (photons escaped a closed box). The plane's side is exact to ~1e-15
/// relative, far below the offset of a spawned origin above its own
/// surface, so that surface (which the ray leaves) is still never re-hit.
#[inline(never)]
fn plane_ahead(o: Vec3, d: Vec3, p0: Vec3, p1: Vec3, p2: Vec3) -> bool {
    let (o, d, p0) = (o.as_dvec3(), d.as_dvec3(), p0.as_dvec3());
    let n = (p1.as_dvec3() - p0).cross(p2.as_dvec3() - p0);
    let rel = o - p0;
    let dist = n.dot(rel);
    let cos = n.dot(d);
    // Origin strictly off the plane (beyond f64 rounding) and moving towards it.
    dist.abs() > 1e-12 * n.length() * rel.length() && dist * cos < 0.0
}

/// Intersects one ray with one triangle (watertight, `0 < t < t_max`).
/// For many triangles use [`crate::Bvh`], which shears the ray once.
pub fn intersect_triangle(ray: &Ray, t_max: f32, p: [Vec3; 3]) -> Option<TriangleHit> {
    let [p0, p1, p2] = p.map(Vec3A::from);
    ShearedRay::new(ray).intersect(p0, p1, p2, t_max)
}

/// What a renderer needs to know about a ray's hit (pbrt's
/// `SurfaceInteraction`): the point with its error bound, the normals, the
/// texture coordinates, and which triangle and material it is on.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct SurfaceInteraction {
    /// Ray parameter of the hit.
    pub t: f32,
    /// Hit point, from the barycentrics (more accurate than `o + t·d`).
    pub p: Vec3,
    /// Per-axis absolute error bound of `p`.
    pub p_error: Vec3,
    /// Unit geometric normal from the winding, `(p1 − p0) × (p2 − p0)`:
    /// the front side, used for offsets and emission.
    pub n_geom: Vec3,
    /// Unit shading normal: interpolated vertex normals, or `n_geom`.
    pub n_shading: Vec3,
    /// Interpolated texture coordinates (zero when the mesh has none).
    pub uv: Vec2,
    /// Index of the triangle in its [`crate::TriangleMesh`].
    pub triangle: u32,
    /// The triangle's opaque material id.
    pub material_id: u32,
    /// Width (metres) on the surface of the cone of the ray that found
    /// the hit ([`crate::Ray::spread`] × distance / |cos θ|, the cone's
    /// footprint along its longer axis); zero — a point — from the BVH,
    /// which knows no cones; the caller that does fills it in.
    pub footprint: f32,
}

impl SurfaceInteraction {
    /// The point, its error and geometric normal, for spawning rays.
    #[inline]
    pub fn surface_point(&self) -> SurfacePoint {
        SurfacePoint {
            p: self.p,
            p_error: self.p_error,
            n: self.n_geom,
        }
    }
}

/// A point from barycentrics with its error bound: `γ(n)·Σ|bᵢ·pᵢ|`, with
/// `n = 7` for barycentrics from intersection and `n = 6` for sampled ones.
#[inline]
pub(crate) fn interpolate_point(p: [Vec3; 3], b: [f32; 3], gamma_n: i32) -> (Vec3, Vec3) {
    let (a, c, d) = (p[0] * b[0], p[1] * b[1], p[2] * b[2]);
    let point = a + c + d;
    let err = (a.abs() + c.abs() + d.abs()) * gamma(gamma_n);
    (point, err)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn tri() -> [Vec3; 3] {
        [
            Vec3::new(0.0, 0.0, 0.0),
            Vec3::new(1.0, 0.0, 0.0),
            Vec3::new(0.0, 1.0, 0.0),
        ]
    }

    #[test]
    fn hits_from_both_sides_with_correct_barycentrics() {
        for dz in [-1.0f32, 1.0] {
            let ray = Ray::new(Vec3::new(0.25, 0.5, 3.0 * -dz), Vec3::new(0.0, 0.0, dz));
            let h = intersect_triangle(&ray, f32::INFINITY, tri()).expect("hit");
            assert!((h.t - 3.0).abs() < 1e-6);
            assert!((h.b1 - 0.25).abs() < 1e-6 && (h.b2 - 0.5).abs() < 1e-6);
            assert!((h.b0 + h.b1 + h.b2 - 1.0).abs() < 1e-6);
        }
    }

    #[test]
    fn misses_outside_behind_and_beyond_t_max() {
        let t = tri();
        let z = Vec3::new(0.0, 0.0, -1.0);
        assert!(intersect_triangle(&Ray::new(Vec3::new(0.8, 0.8, 1.0), z), f32::INFINITY, t).is_none());
        assert!(intersect_triangle(&Ray::new(Vec3::new(0.2, 0.2, -1.0), z), f32::INFINITY, t).is_none());
        assert!(intersect_triangle(&Ray::new(Vec3::new(0.2, 0.2, 1.0), z), 0.99, t).is_none());
        assert!(intersect_triangle(&Ray::new(Vec3::new(0.2, 0.2, 1.0), z), 1.01, t).is_some());
    }

    #[test]
    fn degenerate_triangles_are_never_hit() {
        let line = [Vec3::ZERO, Vec3::X, Vec3::X * 2.0];
        let ray = Ray::new(Vec3::new(0.5, 0.0, 1.0), -Vec3::Z);
        assert!(intersect_triangle(&ray, f32::INFINITY, line).is_none());
    }

    /// Rays through the shared edge of two triangles hit exactly one or
    /// both, never neither — from either side, at any position on the edge.
    #[test]
    fn shared_edges_are_watertight() {
        let (a, b, c, d) = (
            Vec3::new(-1.3, -0.7, 0.1),
            Vec3::new(1.1, 0.9, -0.2),
            Vec3::new(-0.4, 1.7, 0.3),
            Vec3::new(0.6, -1.5, -0.1),
        );
        let t1 = [a, b, c];
        let t2 = [b, a, d];
        for i in 0..10_000 {
            let s = 0.01 + 0.98 * (i as f32 + 0.5) / 10_000.0;
            let on_edge = a + (b - a) * s;
            for dir in [Vec3::new(0.01, 0.02, -1.0), Vec3::new(-0.3, 0.1, 1.0)] {
                let ray = Ray::new(on_edge - dir * 5.0, dir);
                let h1 = intersect_triangle(&ray, f32::INFINITY, t1).is_some();
                let h2 = intersect_triangle(&ray, f32::INFINITY, t2).is_some();
                assert!(h1 || h2, "ray through edge point {s} fell through");
            }
        }
    }

    /// The lane-wise shear is the per-vertex transform bit for bit, for
    /// every axis the ray can be mapped onto and for origins and vertices
    /// far from each other (where rounding would show a reordering).
    #[test]
    fn sheared_lanes_are_the_per_vertex_transform_bit_for_bit() {
        let mut rng = rand_pcg::Pcg32::new(3, 7);
        let mut u = move || {
            use rand_pcg::rand_core::Rng;
            (rng.next_u32() >> 8) as f32 / (1u32 << 24) as f32 - 0.5
        };
        let mut axes = [0usize; 3];
        for case in 0..30_000 {
            let scale = [1e-3f32, 1.0, 1e4][case % 3];
            let v = [0, 1, 2].map(|_| Vec3A::new(u(), u(), u()) * scale);
            let ray = Ray::new(Vec3::new(u(), u(), u()) * 3.0 * scale, Vec3::new(u(), u(), u()));
            let sheared = ShearedRay::new(&ray);
            axes[sheared.kz] += 1;
            let lanes = sheared.shear_triangle(v[0], v[1], v[2]);
            for (i, p) in v.into_iter().enumerate() {
                let t = sheared.transform(p);
                let got = [lanes.x[i], lanes.y[i], lanes.z[i]];
                assert_eq!(
                    got.map(f32::to_bits),
                    [t.x, t.y, t.z].map(f32::to_bits),
                    "case {case} vertex {i}"
                );
            }
        }
        assert!(axes.iter().all(|&n| n > 5_000), "every axis tested: {axes:?}");
    }

    /// The f32 prefilter rejects a triangle only where the exact (f64)
    /// edge test rejects it too: on near-degenerate edges (a vertex a
    /// rounded multiple of another, so `a·b − c·d` cancels), where f32
    /// often cannot tell the sign at all (rounding is monotonic, so a naive
    /// f32 value is never of the wrong sign, but it is zero where the exact
    /// one is not: counted, so the test can tell it met such cases), and
    /// on random rays at random triangles, most of whose misses it must
    /// catch.
    #[test]
    fn the_f32_prefilter_rejects_only_what_the_exact_test_rejects() {
        use rand_pcg::Pcg32;
        use rand_pcg::rand_core::Rng;
        let mut rng = Pcg32::new(12, 34);
        let mut u = move || (rng.next_u32() >> 8) as f32 / (1u32 << 24) as f32 - 0.5;
        let exact = |p: [Vec3A; 3]| {
            [
                difference_of_products(p[1].x, p[2].y, p[1].y, p[2].x),
                difference_of_products(p[2].x, p[0].y, p[2].y, p[0].x),
                difference_of_products(p[0].x, p[1].y, p[0].y, p[1].x),
            ]
        };
        let opposite = |e: [f32; 3]| e.iter().any(|&x| x < 0.0) && e.iter().any(|&x| x > 0.0);
        let mut unresolved = 0;
        for case in 0..100_000 {
            let scale = [1e-3f32, 1.0, 1e3][case % 3];
            let p0 = Vec3A::new(u(), u(), u()) * scale;
            let p1 = Vec3A::new(u(), u(), u()) * scale;
            let p2 = p1 * (2.0 + u());
            let p = [p0, p1, p2];
            let e = exact(p);
            let naive = p1.x * p2.y - p1.y * p2.x;
            assert!(
                naive * e[0] >= 0.0,
                "case {case}: naive f32 edge {naive} against exact {}",
                e[0]
            );
            unresolved += usize::from(naive == 0.0 && e[0] != 0.0);
            if certainly_outside(p0, p1, p2) {
                assert!(opposite(e), "case {case}: {p:?} rejected, exact edges {e:?}");
            }
        }
        assert!(
            unresolved > 100,
            "only {unresolved} edges whose sign f32 cannot resolve: the test lost its edge cases"
        );
        let (mut misses, mut prefiltered) = (0, 0);
        for _ in 0..100_000 {
            let v = [0, 1, 2].map(|_| Vec3::new(u(), u(), u()));
            let ray = Ray::new(Vec3::new(u(), u(), u()) * 4.0, Vec3::new(u(), u(), u()));
            let sheared = ShearedRay::new(&ray);
            let p = v.map(|x| sheared.transform(Vec3A::from(x)));
            let e = exact(p);
            misses += usize::from(opposite(e));
            if certainly_outside(p[0], p[1], p[2]) {
                prefiltered += 1;
                assert!(opposite(e), "{p:?} rejected, exact edges {e:?}");
            }
        }
        assert!(prefiltered * 2 > misses, "prefiltered {prefiltered} of {misses} misses");
    }
}
