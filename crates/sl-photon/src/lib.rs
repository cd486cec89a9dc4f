//! sl-photon: pass 1 of photon mapping — photons emitted from the lights in
//! proportion to power (equal flux), or where a pilot found the camera
//! receives them (importance-driven emission, `EmissionGuide`: flux over
//! the learned pdf, still unbiased), traced through the scene with Russian
//! roulette, stored at diffuse hits in the global and caustic photon maps;
//! k-nearest-neighbour search in a balanced kd-tree, density estimation
//! with a disc kernel and a normal test — the disc cut, where a wall or a
//! step crosses it or its surface ends (a table's edge), to the region on
//! the query's side (`DiscRegion`), so photons of the next room do not
//! leak in and a corner's or an edge's disc is not counted as half empty
//! — and precomputed irradiance (Christensen 1999).
//!
//! A photon map is plain data (positions, incident directions, RGB flux,
//! normals, photon indices) that sl-split and sl-gather read. Depends on
//! sl-geometry and sl-scene only; it knows nothing of the split, gathering,
//! images or configs. Every photon's random stream is keyed by its index,
//! and maps are ordered by photon index, so they do not depend on the
//! thread count. A caller may stop tracing from another thread through a
//! [`Cancel`] flag it owns (`trace_photons_until`); the flag never touches
//! a random stream, so an uncancelled map is the same bit for bit.
//!
//! ```
//! use glam::Vec3;
//! use sl_photon::{Estimate, MapKind, PhotonMap, TraceSettings, trace_photons};
//! use sl_scene::{Light, Material, SceneBuilder};
//! use sl_geometry::TriangleMesh;
//!
//! // A floor under a point light: the map's irradiance below the light is
//! // I·cosθ/d² = 10 W/m² (direct photons), give or take estimation noise.
//! let s = 4.0;
//! let mesh = TriangleMesh::from_triangles(
//!     vec![Vec3::new(-s, 0.0, -s), Vec3::new(s, 0.0, -s), Vec3::new(s, 0.0, s), Vec3::new(-s, 0.0, s)],
//!     vec![[0, 2, 1], [0, 3, 2]],
//!     vec![0, 0],
//! );
//! let scene = SceneBuilder {
//!     mesh,
//!     materials: vec![Material::lambertian("floor", Vec3::splat(0.5))],
//!     lights: vec![Light::Point { position: Vec3::Y, intensity: Vec3::splat(10.0) }],
//!     ..Default::default()
//! }
//! .build(1.0);
//! let traced = trace_photons(&scene, &TraceSettings { emitted: 200_000, seed: 1, max_depth: 4, kind: MapKind::Global, pilot: 0 });
//! let map = PhotonMap::new(traced.photons, traced.emitted);
//! let e = map.irradiance(Vec3::ZERO, Vec3::Y, &Estimate { k: 500, max_radius: 0.3 }, &mut Vec::new());
//! assert!((e.x - 10.0).abs() < 1.0, "{e}");
//! ```

mod boundary;
mod cancel;
mod emission;
mod irradiance;
mod kdtree;
mod photon;
mod trace;

pub use boundary::DiscRegion;
pub use cancel::{Cancel, Cancelled};
pub use emission::{DEFENSIVE_FLOOR, EmissionGuide, GuideSettings, GuideStats, ImportancePoints, LightGuide, MIN_GAIN};
pub use irradiance::{IrradianceRecord, Part, PrecomputedIrradiance};
pub use kdtree::{IndexedKdTree, KdTree, Neighbour};
pub use photon::{DIRECTION_ERROR_DEG, Estimate, EstimateScope, FLUX_RELATIVE_ERROR, Parts, Photon, PhotonMap};
pub use trace::{
    MapKind, TraceResult, TraceSettings, has_specular_paths, photon_depth_budget, radius_for_density, trace_photons,
    trace_photons_guided, trace_photons_until,
};
