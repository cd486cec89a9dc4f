//! sl-geometry: rays, triangle meshes, one BVH over all triangles, and the
//! floating-point care that makes queries on them robust.
//!
//! Its one job is answering "what does this ray hit first?" and "is this
//! segment blocked?" exactly (watertight, no self-intersection, no false
//! occlusion) at any scene scale, plus the geometric sampling warps the
//! renderer builds on. It knows nothing of materials, lights, photons or
//! images: a triangle carries an opaque `material_id` and nothing else; a
//! user that cuts holes in surfaces (alpha masks) supplies an [`AnyHit`]
//! filter, which every query consults on the triangles it filters.
//!
//! Key decisions:
//! - The BVH is obvhs's compressed wide BVH8 (CWBVH); the benchmark
//!   `cargo bench -p sl-geometry` compares it with obvhs's BVH2 on the same rays.
//! - Triangle intersection is pbrt-v4's watertight algorithm (Woop et al.
//!   2013) with its conservative `t > 0` bound, not obvhs's Möller–Trumbore.
//! - Hit points carry an absolute error bound; [`spawn_ray`] and
//!   [`spawn_ray_to`] offset origins by it (pbrt-v4 `OffsetRayOrigin`), so no
//!   fixed epsilon appears anywhere.
//! - Random numbers come from keyed streams, independent (PCG) or a pixel's
//!   Owen-scrambled Sobol sampler (Burley 2020, padded as pbrt-v4 pads
//!   it, written here: it needs only Sobol's first two dimensions).
//!
//! ```
//! use glam::Vec3;
//! use sl_geometry::{Bvh, Ray, TriangleMesh};
//!
//! // One triangle in the plane z = 0, facing +z.
//! let mesh = TriangleMesh::from_triangles(
//!     vec![Vec3::new(-1.0, -1.0, 0.0), Vec3::new(1.0, -1.0, 0.0), Vec3::new(0.0, 1.0, 0.0)],
//!     vec![[0, 1, 2]],
//!     vec![7],
//! );
//! let bvh = Bvh::build(mesh);
//! let ray = Ray::new(Vec3::new(0.0, 0.0, 2.0), Vec3::new(0.0, 0.0, -1.0));
//! let hit = bvh.intersect(&ray, f32::INFINITY).expect("the ray hits");
//! assert!((hit.t - 2.0).abs() < 1e-6);
//! assert_eq!(hit.material_id, 7);
//! assert!(hit.n_geom.z > 0.99);
//! // A ray spawned from the hit towards the light side never re-hits it.
//! let up = sl_geometry::spawn_ray(&hit.surface_point(), Vec3::Z);
//! assert!(bvh.intersect(&up, f32::INFINITY).is_none());
//! ```

mod bounds;
mod bvh;
mod float;
mod frame;
mod mesh;
mod ray;
pub mod sampling;
mod sobol;
mod tangent;
mod triangle;

pub use bounds::Bounds3;
pub use bvh::{AnyHit, Bvh, BvhKind};
pub use float::{gamma, next_float_down, next_float_up};
pub use frame::Frame;
pub use mesh::TriangleMesh;
pub use ray::{Ray, SHADOW_EPSILON, SurfacePoint, offset_ray_origin, spawn_ray, spawn_ray_to, spawn_ray_to_point};
pub use tangent::generate_tangents;
pub use triangle::{SurfaceInteraction, TriangleHit, intersect_triangle};

/// Re-exported so users of this crate name the same vector types.
pub use glam;
