//! sl-gather: pass-2 integrators — what radiance arrives along a camera ray.
//!
//! Two integrators: the reference [`PathTracer`] — unbiased, with
//! next-event estimation, multiple importance sampling (power heuristic)
//! between light and BSDF sampling for emissive triangles and the
//! environment, delta lights, specular chains, and Russian roulette; the
//! ground truth — and [`FinalGather`], Jensen's photon mapping: direct light
//! sampled, caustics from the caustic map, indirect diffuse by stratified
//! gather rays reading precomputed irradiance — at every pixel, or at the
//! sparse records of an [`IrradianceCache`]. Beside them, [`surface_features`]:
//! what a camera ray sees (albedo, normal, depth) for a denoiser's
//! auxiliary images. [`FinalGather::li_cached`] returns the sample's
//! radiance taken apart by estimator as well: the method's passes
//! ([`RadiancePasses`]: direct, caustic, indirect low and high), which add
//! up to the beauty value.
//!
//! Glossy surfaces (the metallic-roughness BSDF, a rough thin wall, a thin
//! wall with a diffuse base) in photon mapping: only a wholly
//! diffuse surface ([`sl_scene::Bsdf::is_diffuse`], Lambertian) stores
//! photons and is gathered at, because `ρ/π · E` needs a reflectance that
//! does not depend on where the light comes from. A glossy surface is
//! followed like a mirror — by camera rays, gather rays, cache placement
//! and photons alike — so `L (S|G)+ x` is in the caustic map, `L … D
//! (S|G)* x` is gathered, and the camera path takes a light sample at each
//! glossy vertex (MIS against the BSDF ray, whose emission it weights
//! unless a delta lobe of the vertex was sampled), so
//! `L G… camera` is counted once, by direct sampling or emission. The
//! irradiance cache holds only diffuse irradiance: glossy parts are
//! evaluated per camera sample. Cost: a glossy floor's indirect light is
//! one BSDF sample per camera sample, not a gather, and rough-glossy
//! caustics are blurred density estimates.
//!
//! It reads photon maps from
//! sl-photon and knows nothing of images, tiles, files or configs (that is
//! sl-render).
//!
//! ```
//! use glam::{Vec2, Vec3};
//! use sl_geometry::{TriangleMesh, sampling::RandomStream};
//! use sl_gather::{PathTracer, RayCounts};
//! use sl_scene::{Light, Material, SceneBuilder};
//!
//! // A large floor, albedo 0.5, under a 10 W/sr point light 1 m up.
//! let s = 100.0;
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
//! let pt = PathTracer { max_depth: 5 };
//! let ray = sl_geometry::Ray::new(Vec3::new(0.0, 0.5, 0.0), -Vec3::Y);
//! let mut counts = RayCounts::default();
//! let l = pt.li(&scene, &ray, &mut RandomStream::keyed(1, 0, 0), &mut counts);
//! // Directly below the light: ρ/π · I · cosθ / d² = 0.5/π · 10.
//! assert!((l.x - 0.5 / std::f32::consts::PI * 10.0).abs() < 1e-4);
//! ```

mod allocation;
mod aov;
mod dimensions;
mod final_gather;
mod irradiance_cache;
mod passes;
mod path;
mod photon_pass;
mod pilot;
mod visibility;
mod walk;

pub use allocation::{
    ALLOCATION_PILOT_WIDTH, ALLOCATION_RAYS, ExplicitShare, GATHER_COST_IN_EXPLICIT_RAYS, MAX_EXPLICIT_PER_GATHER_RAY,
};
pub use aov::{SurfaceFeatures, surface_features};
pub use final_gather::{
    AUTO_TREE_VOXELS, ExplicitTarget, FinalGather, GatherPoint, GatherScratch, HighEnergy, PhotonMaps,
    SECONDARY_WITHIN, SampleState, VoxelSelection, strata,
};
pub use irradiance_cache::{CacheRecord, CacheSettings, IrradianceCache};
pub use passes::{Pass, RadiancePasses};
pub use path::{DirectMis, PathTracer, RayCounts, direct_light, power_heuristic, shadow_transmittance};
pub use photon_pass::{
    EavgRule, EmissionRule, EmissionStats, HighPass, Length, MapSkipped, MapStats, PassSeconds, PhotonPass,
    PhotonSettings, PhotonStats, RECEPTION_RADIUS, SplitRule, SplitStats, emission_pilot_photons,
};
pub use pilot::{Landing, PILOT_GATHER_RAYS, PILOT_WIDTH, Pilot, PilotSettings, importance_eavg};
/// The stop flag of [`PhotonPass::build_until`] and what it returns when
/// raised, from sl-photon.
pub use sl_photon::{Cancel, Cancelled};
/// The `Emax` rule of [`SplitRule`], from sl-split.
pub use sl_split::EmaxRule;
pub use visibility::{
    DEFENSIVE_FRACTION, REGION_EDGE_IN_VOXELS, VISIBILITY_PILOT_WIDTH, VisibilityStats, VisibilityTable,
};
