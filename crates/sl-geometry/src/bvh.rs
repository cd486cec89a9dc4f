//! One BVH over all triangles of a mesh, on obvhs.

use crate::float::gamma;
use crate::mesh::TriangleMesh;
use crate::ray::Ray;
use crate::triangle::{ShearedRay, SurfaceInteraction, TriangleHit, interpolate_point};
use glam::{UVec2, Vec3, Vec3A, Vec4};
use obvhs::BvhBuildParams;
use obvhs::aabb::Aabb;
use obvhs::bvh2::Bvh2;
use obvhs::bvh2::leaf_collapser::collapse;
use obvhs::bvh2::node::Bvh2Node;
use obvhs::bvh2::reinsertion::ReinsertionOptimizer;
use obvhs::cwbvh::CwBvh;
use obvhs::cwbvh::bvh2_to_cwbvh::bvh2_to_cwbvh;
use obvhs::cwbvh::node::CwBvhNode;
use obvhs::ploc::PlocBuilder;
use obvhs::ray::RayHit;
use obvhs::splits::split_aabbs_preset;
use obvhs::triangle::Triangle;
use std::cmp::Ordering;

/// Which obvhs hierarchy backs a [`Bvh`]. CWBVH is the default: on the
/// benchmark `cargo bench -p sl-geometry` it traverses incoherent rays
/// faster than BVH2 (numbers in README "Speed").
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum BvhKind {
    /// obvhs's compressed 8-wide BVH (Ylitie et al. 2017).
    #[default]
    Cwbvh,
    /// obvhs's binary BVH.
    Bvh2,
}

enum Hierarchy {
    Cwbvh(CwBvh),
    Bvh2(Bvh2),
}

/// An any-hit filter: decides, hit by hit, whether a ray stops at a
/// triangle or passes through it (alpha cut-outs, stochastic opacity). The
/// BVH knows nothing of why; the scene supplies one.
pub trait AnyHit: Send + Sync {
    /// True when triangle `triangle` of `mesh` is filtered at all. Asked once per
    /// triangle by [`Bvh::set_any_hit`]; hits on the others always count
    /// and never reach [`AnyHit::accept`].
    fn filters(&self, mesh: &TriangleMesh, triangle: u32) -> bool;

    /// True when the hit of `ray` on triangle `triangle` (of `mesh`) at
    /// `hit` counts; false lets the ray pass as if the triangle were not
    /// there. Must be a pure function of its arguments, so queries stay
    /// deterministic.
    fn accept(&self, mesh: &TriangleMesh, ray: &Ray, triangle: u32, hit: &TriangleHit) -> bool;
}

/// A BVH that owns its [`TriangleMesh`] and answers closest-hit and
/// occlusion queries with watertight triangle tests, every one of them
/// through the [`AnyHit`] filter when one is set.
///
/// Degenerate (zero-area) and non-finite triangles stay in the mesh, so
/// triangle indices are unchanged, but are left out of the hierarchy: no
/// ray can hit them.
pub struct Bvh {
    mesh: TriangleMesh,
    hierarchy: Hierarchy,
    /// Vertices in hierarchy leaf order, so a leaf reads contiguous memory;
    /// 16-byte aligned, so a leaf's vertices load whole into SIMD registers
    /// (as 12-byte `Vec3`s they were copied through the stack, and the
    /// overlapping reloads stalled: 8 % of a path tracer's time).
    leaf_vertices: Vec<[Vec3A; 3]>,
    /// Mesh triangle index and material id of each leaf entry (together,
    /// so a hit reads one cache line for both).
    leaf_triangles: Vec<[u32; 2]>,
    /// The any-hit filter, only when it filters some triangle: without
    /// one, queries run the unfiltered walk (no call, no test per hit).
    any_hit: Option<Box<dyn AnyHit>>,
    /// Per leaf entry, whether its triangle goes through `any_hit`.
    leaf_filtered: Vec<bool>,
}

/// How far a triangle's boxes are widened beyond it: a few ulps of its
/// largest coordinate, so that the quantised boxes of the CWBVH and the
/// slab test's own rounding cannot lose a hit on a triangle that lies
/// exactly in an axis plane (a zero-thickness box), nor the rounding of a
/// split box's clipped corners a hit near the split plane.
fn box_padding(v: &[Vec3; 3]) -> Vec3A {
    let min = v[0].min(v[1]).min(v[2]);
    let max = v[0].max(v[1]).max(v[2]);
    let scale = min.abs().max(max.abs()).max_element().max((max - min).max_element());
    Vec3A::splat(scale * 1e-6)
}

/// The boxes the hierarchy is built over and the triangle (index into
/// `usable`) each bounds. A large triangle gets several boxes, each tight
/// around the part of it in one slab (obvhs's `split_aabbs_preset`, after
/// Embree's pre-splits): a long diagonal triangle's one box spans far more
/// space than the triangle, so rays far from it would still test it. The
/// preset splits only where halving a box saves much (an axis-aligned
/// wall's right triangles stay whole). Leaf entries then name the same
/// triangle more than once; a hit found from either is the same hit.
fn leaf_boxes(mesh: &TriangleMesh, usable: &[u32]) -> (Vec<Aabb>, Vec<u32>) {
    let triangles: Vec<Triangle> = usable
        .iter()
        .map(|&i| {
            let [v0, v1, v2] = mesh.vertices(i).map(Vec3A::from);
            Triangle { v0, v1, v2 }
        })
        .collect();
    let mut boxes: Vec<Aabb> = triangles.iter().map(Triangle::aabb).collect();
    let mut entries: Vec<u32> = (0..usable.len() as u32).collect();
    if !boxes.is_empty() {
        let areas = boxes.iter().map(Aabb::half_area);
        let (sum, largest) = areas.fold((0.0f32, 0.0f32), |(s, l), a| (s + a, l.max(a)));
        let mean = sum / boxes.len() as f32;
        split_aabbs_preset(&mut boxes, &mut entries, &triangles, mean, largest);
    }
    for (b, &k) in boxes.iter_mut().zip(&entries) {
        let pad = box_padding(&mesh.vertices(usable[k as usize]));
        *b = Aabb::new(b.min - pad, b.max + pad);
    }
    (boxes, entries)
}

impl Bvh {
    /// Builds the default hierarchy (CWBVH) over `mesh`.
    pub fn build(mesh: TriangleMesh) -> Self {
        Self::build_with(mesh, BvhKind::Cwbvh)
    }

    /// Builds the given kind of hierarchy over `mesh`.
    pub fn build_with(mesh: TriangleMesh, kind: BvhKind) -> Self {
        let usable: Vec<u32> = (0..mesh.len() as u32)
            .filter(|&i| {
                let v = mesh.vertices(i);
                v.iter().all(|p| p.is_finite()) && mesh.area_vector(i).length_squared() > 0.0
            })
            .collect();
        let (boxes, entries) = leaf_boxes(&mesh, &usable);
        let params = BvhBuildParams::medium_build();
        let (hierarchy, order) = if boxes.is_empty() {
            (Hierarchy::Cwbvh(CwBvh::default()), Vec::new())
        } else {
            // obvhs's own builders (`build_cwbvh`, `build_bvh2`) take one box
            // per primitive; with split boxes several name one triangle, so
            // the same steps run here on (box, triangle) pairs.
            let mut bvh2 = PlocBuilder::with_capacity(boxes.len()).build(
                params.ploc_search_distance,
                &boxes,
                entries,
                params.sort_precision,
                params.search_depth_threshold,
            );
            bvh2.uses_spatial_splits = boxes.len() > usable.len();
            let mut reinsertion = ReinsertionOptimizer::default();
            reinsertion.run(&mut bvh2, params.reinsertion_batch_ratio, None);
            match kind {
                BvhKind::Cwbvh => {
                    let b = bvh2_to_cwbvh(&bvh2, params.max_prims_per_leaf.clamp(1, 3), true, false);
                    let order = b.primitive_indices.clone();
                    (Hierarchy::Cwbvh(b), order)
                }
                BvhKind::Bvh2 => {
                    collapse(
                        &mut bvh2,
                        params.max_prims_per_leaf.clamp(1, 255),
                        params.collapse_traversal_cost,
                    );
                    let ratio =
                        params.reinsertion_batch_ratio * params.post_collapse_reinsertion_batch_ratio_multiplier;
                    reinsertion.run(&mut bvh2, ratio, None);
                    let order = bvh2.primitive_indices.clone();
                    (Hierarchy::Bvh2(bvh2), order)
                }
            }
        };
        let leaf_triangles: Vec<[u32; 2]> = order
            .iter()
            .map(|&k| {
                let i = usable[k as usize];
                [i, mesh.material_ids[i as usize]]
            })
            .collect();
        let leaf_vertices = leaf_triangles
            .iter()
            .map(|&[i, _]| mesh.vertices(i).map(Vec3A::from))
            .collect();
        Self {
            mesh,
            hierarchy,
            leaf_vertices,
            leaf_triangles,
            any_hit: None,
            leaf_filtered: Vec::new(),
        }
    }

    /// Makes every query (closest hit, occlusion, segments) consult
    /// `filter` on the triangles it [filters](AnyHit::filters). A filter
    /// that filters no triangle is dropped, so such a BVH stays exactly as
    /// fast as one without.
    pub fn set_any_hit(&mut self, filter: Box<dyn AnyHit>) {
        let filtered: Vec<bool> = self
            .leaf_triangles
            .iter()
            .map(|&[t, _]| filter.filters(&self.mesh, t))
            .collect();
        if filtered.iter().any(|&f| f) {
            self.any_hit = Some(filter);
            self.leaf_filtered = filtered;
        } else {
            self.any_hit = None;
            self.leaf_filtered = Vec::new();
        }
    }

    /// True when an any-hit filter is in use.
    pub fn has_any_hit(&self) -> bool {
        self.any_hit.is_some()
    }

    /// The leaf filter for `ray`: the filtered walk when there is one.
    #[inline(always)]
    fn filtered<'a>(&'a self, ray: &'a Ray) -> Option<Filtered<'a>> {
        self.any_hit.as_deref().map(|filter| Filtered {
            filter,
            ray,
            mesh: &self.mesh,
            leaf_triangles: &self.leaf_triangles,
            leaf_filtered: &self.leaf_filtered,
        })
    }

    /// The mesh this BVH was built over.
    pub fn mesh(&self) -> &TriangleMesh {
        &self.mesh
    }

    /// Which hierarchy backs this BVH.
    pub fn kind(&self) -> BvhKind {
        match self.hierarchy {
            Hierarchy::Cwbvh(_) => BvhKind::Cwbvh,
            Hierarchy::Bvh2(_) => BvhKind::Bvh2,
        }
    }

    /// The ray in obvhs's form. Its inverse direction is `1/d` with zero
    /// components replaced by ±1e-30 (not obvhs's `±1/ε` clamp, which makes
    /// slabs too narrow for near-axis rays in large scenes).
    fn obvhs_ray(ray: &Ray, t_max: f32) -> obvhs::ray::Ray {
        let safe = |x: f32| {
            if x.abs() < 1e-30 { 1e-30f32.copysign(x) } else { x }
        };
        // `+ 0.0` turns −0.0 into +0.0: obvhs picks the traversal octant
        // by `d < 0.0` (−0.0 counts as positive) while `copysign` would
        // give −1e30 — the node test then reads the wrong slab planes and
        // misses (a ray along `-Vec3::Z` fell through a quad).
        let d = ray.dir + Vec3::ZERO;
        obvhs::ray::Ray {
            origin: Vec3A::from(ray.origin),
            direction: Vec3A::from(d),
            // One vector division, lane by lane the same as three scalar ones.
            inv_direction: Vec3A::ONE / Vec3A::new(safe(d.x), safe(d.y), safe(d.z)),
            tmin: 0.0,
            tmax: t_max,
        }
    }

    /// Walks the hierarchy, calling `visitor.visit(leaf_index, t_max)` for
    /// every leaf entry whose box the ray meets; it returns the new `t_max`
    /// (a hit shortens the ray) or `None` to stop the walk (any-hit).
    #[inline(always)]
    fn traverse(&self, ray: &Ray, t_max: f32, visitor: &mut impl Visitor) {
        let mut oray = Self::obvhs_ray(ray, t_max);
        match &self.hierarchy {
            Hierarchy::Cwbvh(b) => {
                let mut state = b.new_traversal(oray.direction);
                let mut node: &CwBvhNode;
                // The label matters: a bare `break` in the primitive block
                // only leaves the current leaf, and the walk would go on.
                'walk: {
                    obvhs::traverse!(b, node, state, intersect_node(node, &oray, state.oct_inv4), {
                        match visitor.visit(state.primitive_id as usize, oray.tmax) {
                            Some(t) => oray.tmax = t,
                            None => break 'walk,
                        }
                    });
                }
            }
            Hierarchy::Bvh2(b) => {
                let mut hit = RayHit::none();
                // obvhs's own stack choice (`Bvh2::ray_traverse`); the leaf
                // callback returns false to end the walk.
                let mut leaf = |node: &Bvh2Node, r: &mut obvhs::ray::Ray, _: &mut RayHit| {
                    for id in node.first_index..node.first_index + node.prim_count {
                        match visitor.visit(id as usize, r.tmax) {
                            Some(t) => r.tmax = t,
                            None => return false,
                        }
                    }
                    true
                };
                obvhs::fast_stack!(u32, (96, 192), b.max_depth, stack, {
                    b.ray_traverse_dynamic(&mut stack, oray, &mut hit, &mut leaf)
                });
            }
        }
    }

    /// The per-ray state of the triangle tests at the leaves.
    #[inline(always)]
    fn leaf_tests(&self, ray: &Ray) -> LeafTests<'_> {
        LeafTests {
            sheared: ShearedRay::new(ray),
            leaf_vertices: &self.leaf_vertices,
            leaf_triangles: &self.leaf_triangles,
            last: u32::MAX,
        }
    }

    /// The closest hit with `0 < t < t_max` as a leaf entry and its hit.
    #[inline(always)]
    fn closest(&self, ray: &Ray, t_max: f32) -> Option<(usize, TriangleHit)> {
        // NaN `t_max` too: only a positive one can be hit.
        if self.leaf_vertices.is_empty() || t_max.partial_cmp(&0.0) != Some(Ordering::Greater) {
            return None;
        }
        // Two monomorphic walks: the unfiltered one is the code of a BVH
        // that has never heard of filters.
        match self.filtered(ray) {
            None => self.closest_with(ray, t_max, Unfiltered),
            Some(filter) => self.closest_with(ray, t_max, filter),
        }
    }

    #[inline(always)]
    fn closest_with(&self, ray: &Ray, t_max: f32, filter: impl LeafFilter) -> Option<(usize, TriangleHit)> {
        let mut v = ClosestHit {
            leaves: self.leaf_tests(ray),
            best: None,
            filter,
        };
        self.traverse(ray, t_max, &mut v);
        v.best
    }

    /// The closest hit with `0 < t < t_max` as the triangle index and its
    /// [`TriangleHit`]; the cheap core of [`Bvh::intersect`].
    #[inline]
    pub fn intersect_triangle_hit(&self, ray: &Ray, t_max: f32) -> Option<(u32, TriangleHit)> {
        self.closest(ray, t_max).map(|(id, h)| (self.leaf_triangles[id][0], h))
    }

    /// The closest hit with `0 < t < t_max`, as a full surface interaction.
    #[inline]
    pub fn intersect(&self, ray: &Ray, t_max: f32) -> Option<SurfaceInteraction> {
        let (id, h) = self.closest(ray, t_max)?;
        // The leaf copy of the vertices is in cache already; the mesh's
        // index and position arrays would be two more random reads.
        let [tri, material_id] = self.leaf_triangles[id];
        Some(self.interaction_with(tri, material_id, self.leaf_vertices[id].map(Vec3::from), h))
    }

    /// The surface interaction of a known hit on triangle `tri`.
    pub fn interaction(&self, tri: u32, h: TriangleHit) -> SurfaceInteraction {
        let material_id = self.mesh.material_ids[tri as usize];
        self.interaction_with(tri, material_id, self.mesh.vertices(tri), h)
    }

    /// [`Bvh::interaction`] given the triangle's material and vertices `v`.
    #[inline(always)]
    fn interaction_with(&self, tri: u32, material_id: u32, v: [Vec3; 3], h: TriangleHit) -> SurfaceInteraction {
        let m = &self.mesh;
        let b = [h.b0, h.b1, h.b2];
        let (p, p_error) = interpolate_point(v, b, 7);
        // As `TriangleMesh::geometric_normal`, from the same vertices.
        let n_geom = (v[1] - v[0]).cross(v[2] - v[0]).normalize_or_zero();
        SurfaceInteraction {
            t: h.t,
            p,
            p_error,
            n_geom,
            n_shading: m.shading_normal(tri, b, n_geom),
            uv: m.texcoord(tri, b),
            triangle: tri,
            material_id,
            footprint: 0.0,
        }
    }

    /// True when any triangle lies on the ray with `0 < t < t_max`. Stops at
    /// the first one found (any-hit).
    #[inline]
    pub fn occluded(&self, ray: &Ray, t_max: f32) -> bool {
        self.any_hit(ray, t_max, true)
    }

    /// True when any triangle lies strictly between `a` and `b`, however
    /// near either end — for points already held off every surface (the
    /// ends of a visibility test lifted off theirs), where [`occluded`]
    /// (Self::occluded), which must not re-hit a spawned ray's own surface,
    /// would miss a wall within its error bound of `a`.
    pub fn segment_occluded(&self, a: Vec3, b: Vec3) -> bool {
        let d = b - a;
        let len = d.length();
        if len.partial_cmp(&0.0) != Some(Ordering::Greater) {
            return false;
        }
        self.any_hit(&Ray::new(a, d / len), len, false)
    }

    fn any_hit(&self, ray: &Ray, t_max: f32, guard_origin: bool) -> bool {
        // NaN `t_max` too: only a positive one can be hit.
        if self.leaf_vertices.is_empty() || t_max.partial_cmp(&0.0) != Some(Ordering::Greater) {
            return false;
        }
        match self.filtered(ray) {
            None => self.any_hit_with(ray, t_max, guard_origin, Unfiltered),
            Some(filter) => self.any_hit_with(ray, t_max, guard_origin, filter),
        }
    }

    #[inline(always)]
    fn any_hit_with(&self, ray: &Ray, t_max: f32, guard_origin: bool, filter: impl LeafFilter) -> bool {
        let mut v = FirstHit {
            leaves: self.leaf_tests(ray),
            blocked: false,
            guard_origin,
            filter,
        };
        self.traverse(ray, t_max, &mut v);
        v.blocked
    }

    /// The obvhs CWBVH and the leaf-ordered vertices, for benchmarking bare
    /// obvhs traversal against [`Bvh::intersect`] on the same hierarchy.
    pub fn raw_cwbvh(&self) -> Option<(&CwBvh, &[[Vec3A; 3]])> {
        match &self.hierarchy {
            Hierarchy::Cwbvh(b) => Some((b, &self.leaf_vertices)),
            Hierarchy::Bvh2(_) => None,
        }
    }
}

/// What a walk does at each leaf entry it reaches. A trait rather than a
/// closure so that `#[inline(always)]` keeps the triangle test inside the
/// traversal loop (LLVM left a closure out of line, a call per triangle).
trait Visitor {
    /// Tests leaf entry `id` against the ray up to `t_max`; returns the new
    /// `t_max`, or `None` to end the walk.
    fn visit(&mut self, id: usize, t_max: f32) -> Option<f32>;
}

/// Whether a walk drops a hit on a leaf entry (the any-hit filter's say).
trait LeafFilter {
    /// True when the hit `h` on leaf entry `id` does not count.
    fn rejects(&self, id: usize, h: &TriangleHit) -> bool;
}

/// No filter: every hit counts, and the test folds away.
struct Unfiltered;

impl LeafFilter for Unfiltered {
    #[inline(always)]
    fn rejects(&self, _: usize, _: &TriangleHit) -> bool {
        false
    }
}

/// The BVH's [`AnyHit`] filter for one ray, asked only about the leaf
/// entries it filters.
struct Filtered<'a> {
    filter: &'a dyn AnyHit,
    ray: &'a Ray,
    mesh: &'a TriangleMesh,
    leaf_triangles: &'a [[u32; 2]],
    leaf_filtered: &'a [bool],
}

impl LeafFilter for Filtered<'_> {
    #[inline(always)]
    fn rejects(&self, id: usize, h: &TriangleHit) -> bool {
        self.leaf_filtered[id] && !self.filter.accept(self.mesh, self.ray, self.leaf_triangles[id][0], h)
    }
}

/// The triangle tests of one walk: the sheared ray, and which triangle
/// the last test was on. A split triangle has several leaf entries; when
/// the walk meets one right after another, the second test could only
/// repeat the first one's answer (a miss misses again, and a hit is no
/// longer closer than itself), so it is skipped: no result changes.
struct LeafTests<'a> {
    sheared: ShearedRay,
    leaf_vertices: &'a [[Vec3A; 3]],
    leaf_triangles: &'a [[u32; 2]],
    last: u32,
}

impl LeafTests<'_> {
    /// The vertices of leaf entry `id`, or `None` when its triangle is the
    /// one just tested.
    #[inline(always)]
    fn untested(&mut self, id: usize) -> Option<[Vec3A; 3]> {
        let triangle = self.leaf_triangles[id][0];
        if triangle == self.last {
            return None;
        }
        self.last = triangle;
        Some(self.leaf_vertices[id])
    }
}

/// Closest hit: every hit shortens the ray.
struct ClosestHit<'a, F> {
    leaves: LeafTests<'a>,
    best: Option<(usize, TriangleHit)>,
    filter: F,
}

impl<F: LeafFilter> Visitor for ClosestHit<'_, F> {
    #[inline(always)]
    fn visit(&mut self, id: usize, t_max: f32) -> Option<f32> {
        let Some([p0, p1, p2]) = self.leaves.untested(id) else {
            return Some(t_max);
        };
        Some(match self.leaves.sheared.intersect(p0, p1, p2, t_max) {
            Some(h) if !self.filter.rejects(id, &h) => {
                self.best = Some((id, h));
                h.t
            }
            _ => t_max,
        })
    }
}

/// Any hit: the first one that counts ends the walk.
struct FirstHit<'a, F> {
    leaves: LeafTests<'a>,
    blocked: bool,
    /// Reject hits the error bound cannot place in front of the origin.
    guard_origin: bool,
    filter: F,
}

impl<F: LeafFilter> Visitor for FirstHit<'_, F> {
    #[inline(always)]
    fn visit(&mut self, id: usize, t_max: f32) -> Option<f32> {
        let Some([p0, p1, p2]) = self.leaves.untested(id) else {
            return Some(t_max);
        };
        if self
            .leaves
            .sheared
            .intersect_guarded(p0, p1, p2, t_max, self.guard_origin)
            .is_some_and(|h| !self.filter.rejects(id, &h))
        {
            self.blocked = true;
            None
        } else {
            Some(t_max)
        }
    }
}

/// Ray against the eight quantised child boxes of a CWBVH node; returns
/// obvhs's hit mask. Unlike obvhs's own test it clamps entry at `t = 0`
/// (obvhs clamps at a fixed 1e-4, which culls every box of a scene smaller
/// than that) and widens exit by `1 + 2γ(3)` (pbrt-v4's conservative slab
/// test), so no box a ray touches is skipped.
///
/// It is as fast as obvhs's SSE test without `unsafe`: four children per
/// glam `Vec4` (SSE lanes on x86; LLVM turns the byte-to-float loads into
/// vector unpacks), near and far planes picked once per node from the
/// ray's octant, and the hit mask assembled without branches.
#[inline(always)]
fn intersect_node(node: &CwBvhNode, ray: &obvhs::ray::Ray, oct_inv4: u32) -> u32 {
    hit_mask(node, child_mask(node, ray), oct_inv4)
}

/// The quantised near and far planes per axis, `[near_x, far_x, near_y,
/// far_y, near_z, far_z]`, for the ray's octant.
#[inline(always)]
fn planes<'a>(node: &'a CwBvhNode, ray: &obvhs::ray::Ray) -> [&'a [u8; 8]; 6] {
    let (near_x, far_x) = if ray.direction.x < 0.0 {
        (&node.child_max_x, &node.child_min_x)
    } else {
        (&node.child_min_x, &node.child_max_x)
    };
    let (near_y, far_y) = if ray.direction.y < 0.0 {
        (&node.child_max_y, &node.child_min_y)
    } else {
        (&node.child_min_y, &node.child_max_y)
    };
    let (near_z, far_z) = if ray.direction.z < 0.0 {
        (&node.child_max_z, &node.child_min_z)
    } else {
        (&node.child_min_z, &node.child_max_z)
    };
    [near_x, far_x, near_y, far_y, near_z, far_z]
}

/// Bit `k` set when the ray meets child `k`'s box within `[0, t_max]`.
#[inline(always)]
fn child_mask(node: &CwBvhNode, ray: &obvhs::ray::Ray) -> u32 {
    let adj_dir_inv = node.compute_extent() * ray.inv_direction;
    let adj_origin = (Vec3A::from(node.p) - ray.origin) * ray.inv_direction;
    let widen = Vec4::splat(1.0 + 2.0 * gamma(3));
    let t_max = Vec4::splat(ray.tmax);
    let [near_x, far_x, near_y, far_y, near_z, far_z] = planes(node, ray);
    let (sx, sy, sz) = (
        Vec4::splat(adj_dir_inv.x),
        Vec4::splat(adj_dir_inv.y),
        Vec4::splat(adj_dir_inv.z),
    );
    let (ox, oy, oz) = (
        Vec4::splat(adj_origin.x),
        Vec4::splat(adj_origin.y),
        Vec4::splat(adj_origin.z),
    );
    #[inline(always)]
    fn q(v: &[u8; 8], i: usize) -> Vec4 {
        Vec4::new(v[i] as f32, v[i + 1] as f32, v[i + 2] as f32, v[i + 3] as f32)
    }
    let mut child_mask = 0u32;
    for i in [0, 4] {
        let t_near_x = q(near_x, i) * sx + ox;
        let t_far_x = q(far_x, i) * sx + ox;
        let t_near_y = q(near_y, i) * sy + oy;
        let t_far_y = q(far_y, i) * sy + oy;
        let t_near_z = q(near_z, i) * sz + oz;
        let t_far_z = q(far_z, i) * sz + oz;
        let t_enter = t_near_x.max(t_near_y).max(t_near_z).max(Vec4::ZERO);
        let t_exit = (t_far_x.min(t_far_y).min(t_far_z) * widen).min(t_max);
        child_mask |= t_enter.cmple(t_exit).bitmask() << i;
    }
    child_mask
}

/// obvhs's hit mask (inner children in the top byte, leaf triangles in the
/// low 24 bits) from the set of hit children.
#[inline(always)]
fn hit_mask(node: &CwBvhNode, child_mask: u32, oct_inv4: u32) -> u32 {
    let (child_bits8, bit_index8) = node.get_child_and_index_bits(oct_inv4);
    let mut hit_mask = 0u32;
    // Without branches: which children a ray meets is as good as random,
    // and eight mispredicted branches per node cost more than the
    // arithmetic (7 % of a path tracer's time as `if`s).
    for k in 0..8 {
        let keep = 0u32.wrapping_sub((child_mask >> k) & 1);
        let child_bits = ((child_bits8 >> (k * 8)) as u32) & 0xff;
        // At most 31: obvhs masks each byte of `bit_index8` to 5 bits.
        let bit_index = ((bit_index8 >> (k * 8)) as u32) & 0x1f;
        hit_mask |= (child_bits << bit_index) & keep;
    }
    hit_mask
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::ray::{SHADOW_EPSILON, spawn_ray, spawn_ray_to};
    use crate::sampling::sample_uniform_sphere;
    use glam::Vec2;
    use rand_pcg::Pcg32;
    use rand_pcg::rand_core::Rng;

    fn uf(r: &mut Pcg32) -> f32 {
        (r.next_u32() >> 8) as f32 * (1.0 / (1u32 << 24) as f32)
    }

    /// A closed unit cube (12 triangles, outward winding), scaled and moved.
    fn cube(scale: f32, offset: Vec3) -> TriangleMesh {
        let p: Vec<Vec3> = (0..8)
            .map(|i| (Vec3::new((i & 1) as f32, ((i >> 1) & 1) as f32, ((i >> 2) & 1) as f32) - 0.5) * scale + offset)
            .collect();
        let quads = [
            [0, 2, 3, 1],
            [4, 5, 7, 6],
            [0, 1, 5, 4],
            [2, 6, 7, 3],
            [0, 4, 6, 2],
            [1, 3, 7, 5],
        ];
        let mut idx = Vec::new();
        for q in quads {
            idx.push([q[0], q[1], q[2]]);
            idx.push([q[0], q[2], q[3]]);
        }
        let n = idx.len();
        TriangleMesh::from_triangles(p, idx, vec![0; n])
    }

    /// A tessellated sphere: many small triangles at random orientations.
    fn sphere(scale: f32, offset: Vec3, n: usize) -> TriangleMesh {
        let mut pos = Vec::new();
        let mut idx = Vec::new();
        for i in 0..=n {
            for j in 0..=2 * n {
                let th = std::f32::consts::PI * i as f32 / n as f32;
                let ph = std::f32::consts::PI * j as f32 / n as f32;
                pos.push(Vec3::new(th.sin() * ph.cos(), th.sin() * ph.sin(), th.cos()) * scale + offset);
            }
        }
        let w = 2 * n as u32 + 1;
        for i in 0..n as u32 {
            for j in 0..2 * n as u32 {
                let a = i * w + j;
                idx.push([a, a + w, a + 1]);
                idx.push([a + 1, a + w, a + w + 1]);
            }
        }
        let k = idx.len();
        TriangleMesh::from_triangles(pos, idx, vec![1; k])
    }

    /// Regression: a direction with −0.0 components (`-Vec3::Z`) chose
    /// obvhs's octant for +0.0 but slab planes for −0.0 and missed.
    #[test]
    fn negative_zero_direction_components_do_not_miss() {
        let quad = TriangleMesh::from_triangles(
            vec![
                Vec3::new(0.0, 0.0, 0.0),
                Vec3::new(1.0, 0.0, 0.0),
                Vec3::new(1.0, 1.0, 0.0),
                Vec3::new(0.0, 1.0, 0.0),
            ],
            vec![[0, 1, 2], [0, 2, 3]],
            vec![0, 0],
        );
        for kind in [BvhKind::Cwbvh, BvhKind::Bvh2] {
            let bvh = Bvh::build_with(quad.clone(), kind);
            for dir in [-Vec3::Z, Vec3::new(-0.0, -0.0, 1.0), Vec3::new(-0.0, 0.0, -1.0)] {
                let o = Vec3::new(0.3, 0.6, -dir.z);
                assert!(
                    bvh.intersect(&Ray::new(o, dir), f32::INFINITY).is_some(),
                    "{kind:?} {dir:?}"
                );
                assert!(bvh.occluded(&Ray::new(o, dir), f32::INFINITY), "{kind:?} {dir:?}");
            }
        }
    }

    #[test]
    fn every_ray_from_inside_a_closed_cube_hits_it() {
        for kind in [BvhKind::Cwbvh, BvhKind::Bvh2] {
            for scale in [1e-4f32, 1.0, 1e5] {
                let bvh = Bvh::build_with(cube(scale, Vec3::splat(scale * 0.3)), kind);
                let mut rng = Pcg32::new(1, 1);
                for _ in 0..20_000 {
                    let o = Vec3::new(uf(&mut rng), uf(&mut rng), uf(&mut rng)) - 0.5;
                    let o = o * 0.999 * scale + Vec3::splat(scale * 0.3);
                    let d = sample_uniform_sphere(Vec2::new(uf(&mut rng), uf(&mut rng)));
                    assert!(
                        bvh.intersect(&Ray::new(o, d), f32::INFINITY).is_some(),
                        "{kind:?} {scale}"
                    );
                }
                // Rays aimed exactly at edges and corners.
                let c = Vec3::splat(scale * 0.3);
                for corner in 0..8 {
                    let t = (Vec3::new(
                        (corner & 1) as f32,
                        ((corner >> 1) & 1) as f32,
                        ((corner >> 2) & 1) as f32,
                    ) - 0.5)
                        * scale
                        + c;
                    assert!(bvh.intersect(&Ray::new(c, t - c), f32::INFINITY).is_some());
                    let e = Vec3::new(t.x, t.y, c.z);
                    assert!(bvh.intersect(&Ray::new(c, e - c), f32::INFINITY).is_some());
                }
            }
        }
    }

    #[test]
    fn intersect_agrees_with_brute_force() {
        let mut mesh = sphere(1.0, Vec3::ZERO, 12);
        mesh.append(&cube(3.0, Vec3::ZERO));
        let bvh = Bvh::build(mesh.clone());
        let mut rng = Pcg32::new(9, 9);
        for _ in 0..3000 {
            let o = (Vec3::new(uf(&mut rng), uf(&mut rng), uf(&mut rng)) - 0.5) * 2.5;
            let d = sample_uniform_sphere(Vec2::new(uf(&mut rng), uf(&mut rng)));
            let ray = Ray::new(o, d);
            let brute = (0..mesh.len() as u32)
                .filter_map(|i| crate::intersect_triangle(&ray, f32::INFINITY, mesh.vertices(i)).map(|h| (i, h.t)))
                .min_by(|a, b| a.1.total_cmp(&b.1));
            let got = bvh.intersect(&ray, f32::INFINITY).map(|s| (s.triangle, s.t));
            assert_eq!(got.map(|g| g.1), brute.map(|b| b.1));
            assert_eq!(bvh.occluded(&ray, f32::INFINITY), brute.is_some());
        }
    }

    /// pbrt's re-intersection test: rays leaving random points of random
    /// triangles, in random directions, never hit the triangle they leave.
    #[test]
    fn spawned_rays_never_rehit_their_triangle_at_any_scale() {
        let mut rng = Pcg32::new(4, 2);
        for scale in [1e-4f32, 1e-2, 1.0, 1e2, 1e5] {
            for _ in 0..200 {
                let v: [Vec3; 3] = std::array::from_fn(|_| {
                    (Vec3::new(uf(&mut rng), uf(&mut rng), uf(&mut rng)) - 0.5) * scale * 10.0
                        + Vec3::splat(scale * 3.0)
                });
                let mesh = TriangleMesh::from_triangles(v.to_vec(), vec![[0, 1, 2]], vec![0]);
                if mesh.area(0) < (scale as f64 * scale as f64) * 1e-6 {
                    continue;
                }
                let bvh = Bvh::build(mesh);
                for _ in 0..100 {
                    let (sp, _) = bvh.mesh().sample_area(0, Vec2::new(uf(&mut rng), uf(&mut rng)));
                    let d = sample_uniform_sphere(Vec2::new(uf(&mut rng), uf(&mut rng)));
                    let ray = spawn_ray(&sp, d);
                    assert!(bvh.intersect(&ray, f32::INFINITY).is_none(), "scale {scale}: self-hit");
                }
            }
        }
    }

    /// pbrt's no-false-occlusion test: two points on two facing triangles,
    /// with nothing between them, are mutually visible at any scale.
    #[test]
    fn spawn_ray_to_is_never_falsely_occluded() {
        let mut rng = Pcg32::new(8, 3);
        for scale in [1e-4f32, 1e-2, 1.0, 1e2, 1e5] {
            let mut mesh = cube(scale, Vec3::splat(scale * 2.0));
            mesh.append(&sphere(scale * 0.01, Vec3::splat(scale * 2.0 + scale * 0.45), 4));
            let bvh = Bvh::build(mesh);
            let n = bvh.mesh().len() as u32;
            let mut tested = 0;
            while tested < 2000 {
                let (i, j) = (rng.next_u32() % n, rng.next_u32() % n);
                let (a, _) = bvh.mesh().sample_area(i, Vec2::new(uf(&mut rng), uf(&mut rng)));
                let (b, _) = bvh.mesh().sample_area(j, Vec2::new(uf(&mut rng), uf(&mut rng)));
                // Only pairs known to see each other: both inside faces of
                // the cube (the cube's inward side), away from the sphere.
                if i >= 12 || j >= 12 || a.n.dot(b.n) > -0.5 {
                    continue;
                }
                let ray = spawn_ray_to(&a, &b);
                if bvh
                    .intersect(&ray, 1.0 - SHADOW_EPSILON)
                    .map(|h| h.triangle >= 12)
                    .unwrap_or(false)
                {
                    continue; // the small sphere really is in the way
                }
                assert!(
                    !bvh.occluded(&ray, 1.0 - SHADOW_EPSILON),
                    "scale {scale}: false occlusion"
                );
                tested += 1;
            }
        }
    }

    /// Long thin triangles across a room's diagonals (whose one box would
    /// be the whole room) get split boxes: more leaf entries than
    /// triangles. Every query still agrees with brute force, rays grazing
    /// along the floor included. (obvhs's preset leaves axis-aligned walls
    /// whole: halving a right triangle's box saves too little.)
    #[test]
    fn split_boxes_of_large_triangles_keep_every_hit() {
        let mut mesh = cube(10.0, Vec3::ZERO);
        for k in 0..8 {
            mesh.append(&cube(0.3, Vec3::new(k as f32 - 3.5, -4.8, (k % 3) as f32 - 1.0)));
        }
        let slivers = [
            [Vec3::splat(-4.9), Vec3::splat(4.9), Vec3::new(-4.7, -4.9, -4.9)],
            [
                Vec3::new(-4.9, 4.9, -4.9),
                Vec3::new(4.9, -4.9, 4.9),
                Vec3::new(-4.9, 4.7, -4.9),
            ],
            [
                Vec3::new(4.9, 4.9, -4.9),
                Vec3::new(-4.9, -4.9, 4.9),
                Vec3::new(4.9, 4.9, -4.7),
            ],
        ];
        for v in slivers {
            mesh.append(&TriangleMesh::from_triangles(v.to_vec(), vec![[0, 1, 2]], vec![2]));
        }
        for kind in [BvhKind::Cwbvh, BvhKind::Bvh2] {
            let bvh = Bvh::build_with(mesh.clone(), kind);
            assert!(
                bvh.leaf_triangles.len() >= mesh.len() + slivers.len(),
                "{kind:?}: {} leaf entries for {} triangles",
                bvh.leaf_triangles.len(),
                mesh.len()
            );
            let mut rng = Pcg32::new(3, 8);
            for i in 0..4000 {
                let mut o = (Vec3::new(uf(&mut rng), uf(&mut rng), uf(&mut rng)) - 0.5) * 9.9;
                let mut d = sample_uniform_sphere(Vec2::new(uf(&mut rng), uf(&mut rng)));
                if i % 2 == 0 {
                    // Just inside the floor, nearly parallel to it.
                    o.y = -4.999;
                    d = Vec3::new(d.x, -1e-3 * uf(&mut rng), d.z).normalize();
                }
                let ray = Ray::new(o, d);
                let brute = (0..mesh.len() as u32)
                    .filter_map(|t| crate::intersect_triangle(&ray, f32::INFINITY, mesh.vertices(t)).map(|h| h.t))
                    .min_by(f32::total_cmp);
                let got = bvh.intersect(&ray, f32::INFINITY).map(|s| s.t);
                assert_eq!(got, brute, "{kind:?} ray {i}");
                assert_eq!(bvh.occluded(&ray, f32::INFINITY), brute.is_some(), "{kind:?} ray {i}");
            }
        }
    }

    #[test]
    fn degenerate_and_nan_triangles_are_left_out() {
        let mut mesh = cube(1.0, Vec3::ZERO);
        let base = mesh.positions.len() as u32;
        mesh.positions.extend([Vec3::ZERO, Vec3::X, Vec3::X * 2.0, Vec3::NAN]);
        mesh.indices
            .extend([[base, base + 1, base + 2], [base, base + 1, base + 3]]);
        mesh.material_ids.extend([5, 5]);
        let bvh = Bvh::build(mesh);
        let hit = bvh.intersect(&Ray::new(Vec3::ZERO, Vec3::Y), f32::INFINITY).unwrap();
        assert_ne!(hit.material_id, 5);
        assert!((hit.t - 0.5).abs() < 1e-6);
        let empty = Bvh::build(TriangleMesh::default());
        assert!(empty.intersect(&Ray::new(Vec3::ZERO, Vec3::Y), f32::INFINITY).is_none());
        assert!(!empty.occluded(&Ray::new(Vec3::ZERO, Vec3::Y), f32::INFINITY));
    }

    #[test]
    fn hit_point_error_bound_contains_the_exact_point() {
        let mesh = sphere(1e3, Vec3::splat(5e3), 8);
        let bvh = Bvh::build(mesh);
        let mut rng = Pcg32::new(2, 2);
        let c = Vec3::splat(5e3);
        for _ in 0..1000 {
            let d = sample_uniform_sphere(Vec2::new(uf(&mut rng), uf(&mut rng)));
            let h = bvh.intersect(&Ray::new(c, d), f32::INFINITY).unwrap();
            // The exact point (in f64) on the hit triangle's plane along the ray.
            let [p0, p1, p2] = bvh.mesh().vertices(h.triangle).map(|v| v.as_dvec3());
            let n = (p1 - p0).cross(p2 - p0);
            let (o, dd) = (c.as_dvec3(), d.as_dvec3());
            let t = (p0 - o).dot(n) / dd.dot(n);
            let exact = o + dd * t;
            let diff = (h.p.as_dvec3() - exact).abs();
            // The bound covers the barycentric interpolation; allow the
            // (tiny) error of the f32 barycentrics themselves on top.
            assert!(
                diff.cmple(h.p_error.as_dvec3() * 4.0 + 1e-3).all(),
                "{diff:?} vs {:?}",
                h.p_error
            );
        }
    }

    /// Rejects hits on even triangles where `b1 > 0.5` (a cut-out corner).
    struct CutCorner;

    impl AnyHit for CutCorner {
        fn filters(&self, _: &TriangleMesh, triangle: u32) -> bool {
            triangle.is_multiple_of(2)
        }
        fn accept(&self, _: &TriangleMesh, _: &Ray, _: u32, hit: &TriangleHit) -> bool {
            hit.b1 <= 0.5
        }
    }

    /// The filtered walk agrees with brute force that skips the same hits,
    /// in closest-hit, occlusion and segment queries, on both hierarchies.
    #[test]
    fn any_hit_filter_agrees_with_brute_force() {
        let mut mesh = sphere(1.0, Vec3::ZERO, 10);
        mesh.append(&cube(3.0, Vec3::ZERO));
        for kind in [BvhKind::Cwbvh, BvhKind::Bvh2] {
            let mut bvh = Bvh::build_with(mesh.clone(), kind);
            bvh.set_any_hit(Box::new(CutCorner));
            assert!(bvh.has_any_hit());
            let mut rng = Pcg32::new(5, 7);
            let mut passed = 0;
            for _ in 0..3000 {
                let o = (Vec3::new(uf(&mut rng), uf(&mut rng), uf(&mut rng)) - 0.5) * 2.5;
                let d = sample_uniform_sphere(Vec2::new(uf(&mut rng), uf(&mut rng)));
                let ray = Ray::new(o, d);
                let hits: Vec<(u32, TriangleHit)> = (0..mesh.len() as u32)
                    .filter_map(|i| crate::intersect_triangle(&ray, f32::INFINITY, mesh.vertices(i)).map(|h| (i, h)))
                    .collect();
                let brute = hits
                    .iter()
                    .filter(|(i, h)| !CutCorner.filters(&mesh, *i) || CutCorner.accept(&mesh, &ray, *i, h))
                    .min_by(|a, b| a.1.t.total_cmp(&b.1.t));
                let nearest = hits.iter().min_by(|a, b| a.1.t.total_cmp(&b.1.t));
                passed += usize::from(nearest.map(|n| n.0) != brute.map(|b| b.0));
                let got = bvh.intersect(&ray, f32::INFINITY).map(|s| s.triangle);
                assert_eq!(got, brute.map(|b| b.0), "{kind:?}");
                assert_eq!(bvh.occluded(&ray, f32::INFINITY), brute.is_some());
                if let Some((_, h)) = nearest {
                    // A segment just short of the nearest hit's far side.
                    let end = o + d * (h.t * 1.0001);
                    let blocked_before = hits.iter().any(|(i, g)| {
                        g.t < h.t * 1.0001 && (!CutCorner.filters(&mesh, *i) || CutCorner.accept(&mesh, &ray, *i, g))
                    });
                    assert_eq!(bvh.segment_occluded(o, end), blocked_before, "{kind:?}");
                }
            }
            assert!(passed > 100, "the filter let {passed} rays through");
        }
    }

    /// A filter that filters no triangle is dropped: the fast path stays.
    #[test]
    fn a_filter_of_nothing_is_dropped() {
        struct Nothing;
        impl AnyHit for Nothing {
            fn filters(&self, _: &TriangleMesh, _: u32) -> bool {
                false
            }
            fn accept(&self, _: &TriangleMesh, _: &Ray, _: u32, _: &TriangleHit) -> bool {
                unreachable!("never asked")
            }
        }
        let mut bvh = Bvh::build(cube(1.0, Vec3::ZERO));
        bvh.set_any_hit(Box::new(Nothing));
        assert!(!bvh.has_any_hit());
        assert!(bvh.intersect(&Ray::new(Vec3::ZERO, Vec3::X), f32::INFINITY).is_some());
    }

    /// issue 12 (light leaked through a wall next to the query point): a
    /// segment whose start lies 2 µm in front of a 1 m wall crosses it; the
    /// guarded any-hit test cannot place that hit in front of the origin,
    /// `segment_occluded` counts it, in both directions.
    #[test]
    fn segment_occluded_finds_a_wall_microns_from_its_start() {
        let wall = TriangleMesh::from_triangles(
            vec![
                Vec3::new(0.5, 0.0, -0.5),
                Vec3::new(0.5, 1.0, 0.5),
                Vec3::new(0.5, 0.0, 0.5),
                Vec3::new(0.5, 1.0, -0.5),
            ],
            vec![[0, 1, 2], [0, 3, 1]],
            vec![0, 0],
        );
        let bvh = Bvh::build(wall);
        let a = Vec3::new(0.500_002_2, 0.0012, -0.482);
        let b = Vec3::new(0.495, 0.0012, -0.4818);
        assert!(bvh.segment_occluded(a, b));
        assert!(bvh.segment_occluded(b, a));
        assert!(!bvh.segment_occluded(a, a + Vec3::X * 0.1), "away from the wall");
        assert!(!bvh.segment_occluded(a, a));
    }
}
