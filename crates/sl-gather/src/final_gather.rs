//! Photon mapping with final gathering (Jensen; paper §2): at a camera
//! ray's first diffuse hit `x`, direct light by light sampling, caustics
//! from the caustic map, and indirect diffuse light by stratified cosine
//! gather rays that read precomputed irradiance where they land (or, where
//! they land close, bounce once more: [`SECONDARY_WITHIN`]). Specular
//! surfaces are followed, from the camera and along gather rays.
//!
//! Every light path is counted once: `L x` by direct sampling, `L S+ x` by
//! the caustic map, `L … D S* x` by gathering (a gather ray that reaches an
//! emitter or escapes adds nothing — direct sampling counted it).

use crate::IrradianceCache;
use crate::dimensions::{self, CAMERA_PATH, GATHER_WALK};
use crate::passes::{Pass, RadiancePasses};
use crate::path::{DirectMis, RayCounts, direct_light, emission_mis_weight};
use crate::visibility::{DEFENSIVE_FRACTION, VisibilityTable};
use crate::walk::{DiffuseHit, WalkEnd, WalkEvent, WalkLimit, walk_to_diffuse};
use glam::{Vec2, Vec3};
use sl_geometry::sampling::{RandomStream, sample_cosine_hemisphere};
use sl_geometry::{Frame, Ray, SurfaceInteraction, spawn_ray};
use sl_photon::{Estimate, Neighbour, Part, PhotonMap, PrecomputedIrradiance};
use sl_scene::Scene;
use sl_split::{Cluster, HighVoxel, LightTree, Receiver, Split, TreeWalk};
use std::f32::consts::FRAC_1_PI;

/// The photon maps pass 2 reads.
#[derive(Clone, Copy)]
pub struct PhotonMaps<'a> {
    /// Precomputed irradiance of the global map, with the split's classes
    /// when the split is on (gather rays then read its low part where
    /// explicit rays cover the high one; `None`: no indirect light, e.g.
    /// when `max_depth` allows no indirect bounce).
    pub global: Option<&'a PrecomputedIrradiance>,
    /// The caustic map and its estimate (`None`: no specular paths).
    pub caustic: Option<(&'a PhotonMap, Estimate)>,
    /// The high-energy part (`None`: traditional photon mapping).
    pub high: Option<HighEnergy<'a>>,
}

/// How explicit rays are spread over the high-energy voxels.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
#[cfg_attr(feature = "serde", derive(serde::Deserialize), serde(rename_all = "lowercase"))]
pub enum VoxelSelection {
    /// In proportion to the voxel's high-energy photon count (paper).
    Count,
    /// The same for every voxel (the paper's fixed number, in expectation).
    Fixed,
    /// In proportion to an estimate of the voxel's contribution at the
    /// gather point: flux × bounds of both cosines / distance² (ours).
    Contribution,
    /// The light tree's walk with each node's importance times the
    /// visibility learned for it per region of gather points, mixed with
    /// the plain walk as a defensive part (ours; `visibility`; the
    /// contribution's table where no tree is built).
    Visibility,
    /// A stochastic walk down the light tree over the voxels
    /// ([`sl_split::LightTree`], Conty Estevez & Kulla 2018): `p_v` is the
    /// product of the branch probabilities, each child's importance (flux ×
    /// cosine bounds / distance², the contribution's at a leaf) over its
    /// pair's — `O(log n)` per ray instead of `O(n)` per gather point
    /// (ours; `tree`).
    Tree,
    /// `Contribution` over at most [`AUTO_TREE_VOXELS`] high-energy voxels,
    /// `Tree` over more (`auto`; opt-in until the bias table is rendered
    /// with it, see sl-render's default): both draw from the same weights
    /// at the leaves, and below that count the table's `O(n)` per gather
    /// point costs less than the walk's `O(log n)` per ray.
    Auto,
}

/// The voxel count above which `VoxelSelection::Auto` walks the light tree.
/// Measured (issue 14) in renders at the configs' own density of four
/// explicit rays per gather point, where the table's `O(n)` per gather
/// point is shared by four rays only: `render configs/bias/{door-gap,
/// sun-room}.toml --set split.emax_factor=F --set gather.selection=S`
/// (16 spp, one thread, CPU s, two interleaved rounds) — at 55 and 116
/// voxels table and tree cost the same (0.48/0.35 against 0.33/0.38 s;
/// 0.53/0.45 against 0.42/0.44 s), at 143 the tree 1.3× less, at 396 1.9×,
/// at 631 2.8×; at 64 spp over 4 seeds, relMSE × CPU s of the tree against
/// the table's 0.075 / 0.102 (143 voxels, sun room), 0.0176 / 0.0200 (396,
/// door gap), 0.056 / 0.180 (631, sun room). The `scaling` group of
/// `benches/explicit.rs` crosses near 1,000 instead, because it draws 64
/// explicit rays per gather point, over which the table's cost is shared.
pub const AUTO_TREE_VOXELS: usize = 128;

/// Where in the chosen voxel an explicit ray aims.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
#[cfg_attr(feature = "serde", derive(serde::Deserialize), serde(rename_all = "lowercase"))]
pub enum ExplicitTarget {
    /// A random stored high-energy photon of the voxel: it lies on a
    /// surface, and the density estimate cancels (a virtual point light).
    Photon,
    /// A uniformly random point of the voxel's cube; the surface inside is
    /// taken as a disc of area `A = π r²` (paper eq. 5).
    #[cfg_attr(feature = "serde", serde(rename = "voxel"))]
    VoxelPoint,
}

impl VoxelSelection {
    /// The scheme's name in a config (`gather.selection`).
    pub fn name(self) -> &'static str {
        match self {
            VoxelSelection::Count => "count",
            VoxelSelection::Fixed => "fixed",
            VoxelSelection::Contribution => "contribution",
            VoxelSelection::Visibility => "visibility",
            VoxelSelection::Tree => "tree",
            VoxelSelection::Auto => "auto",
        }
    }

    /// The scheme that draws over `voxels` high-energy voxels: `Auto`
    /// resolved (see [`AUTO_TREE_VOXELS`]), any other itself.
    pub fn resolve(self, voxels: usize) -> VoxelSelection {
        match self {
            VoxelSelection::Auto if voxels > AUTO_TREE_VOXELS => VoxelSelection::Tree,
            VoxelSelection::Auto => VoxelSelection::Contribution,
            s => s,
        }
    }
}

impl ExplicitTarget {
    /// The scheme's name in a config (`gather.target`).
    pub fn name(self) -> &'static str {
        match self {
            ExplicitTarget::Photon => "photon",
            ExplicitTarget::VoxelPoint => "voxel",
        }
    }
}

/// The high-energy map and how to sample it.
#[derive(Clone, Copy)]
pub struct HighEnergy<'a> {
    /// The split (high photons grouped by voxel, the voxels, the grid).
    pub split: &'a Split,
    /// Precomputed irradiance of the global map with the split's classes
    /// (the same as [`PhotonMaps::global`]): its high part at a voxel point.
    pub irradiance: &'a PrecomputedIrradiance,
    /// Voxel selection scheme.
    pub selection: VoxelSelection,
    /// Target scheme.
    pub target: ExplicitTarget,
    /// High photons nearer than this to the gather point are not sampled
    /// explicitly (`1/l²` is unbounded there): gather rays landing nearer
    /// read the whole estimate, low and high, instead of the low part.
    /// A sphere, not a set of voxels, so the density estimate's blur across
    /// its boundary cancels (in as much as out), where a voxel's faces
    /// would lose the high photons' blur outside them.
    pub near_distance: f32,
    /// What each region of gather points sees (`VoxelSelection::Visibility`;
    /// `None`: not learned, the contribution alone).
    pub visibility: Option<&'a VisibilityTable>,
    /// The light tree over the split's voxels (`VoxelSelection::Tree`;
    /// `None`: not built, the contribution's `O(n)` table instead).
    pub tree: Option<&'a LightTree>,
}

impl HighEnergy<'_> {
    /// Whether surface point `y` is near the gather point `x`: gathered,
    /// not sampled explicitly.
    #[inline]
    pub(crate) fn is_near(&self, x: Vec3, y: Vec3) -> bool {
        x.distance_squared(y) < self.near_distance * self.near_distance
    }

    /// What the selection's bounds see of gather point `x` (normal `n`).
    #[inline]
    pub(crate) fn receiver(&self, x: Vec3, n: Vec3) -> Receiver {
        Receiver {
            x,
            n,
            near_distance: self.near_distance,
            edge: self.split.grid.expect("voxels imply a grid").edge,
        }
    }

    /// Unnormalised selection weight of voxel `v` seen from `x` (normal `n`).
    /// Zero only where the voxel cannot contribute: every photon near `x`,
    /// below its tangent plane or (contribution) facing away
    /// ([`sl_split::Cluster`] holds the bounds, shared with the tree).
    #[inline]
    pub(crate) fn weight(&self, x: Vec3, n: Vec3, v: &HighVoxel) -> f64 {
        let (r, c) = (self.receiver(x, n), Cluster::of_voxel(v));
        let Some(reach) = c.reach(&r) else {
            return 0.0;
        };
        match self.selection {
            VoxelSelection::Count => v.count as f64,
            VoxelSelection::Fixed => 1.0,
            VoxelSelection::Contribution | VoxelSelection::Visibility | VoxelSelection::Tree | VoxelSelection::Auto => {
                c.importance(&r, reach)
            }
        }
    }
}

/// How the explicit rays at one gather point pick voxels.
#[derive(Clone, Copy, Debug)]
pub(crate) enum VoxelSampler<'a> {
    /// `p_v = w_v / Σ w` over every voxel; their cumulative weights are in
    /// `GatherScratch::cdf`.
    Weighted {
        /// `Σ w`.
        total: f64,
    },
    /// `VoxelSelection::Visibility` in a learned region (the `visibility`
    /// module): `p_v = α p_tree + (1 − α) p_f`, the plain walk's
    /// probability mixed with the walk's whose node importances are scaled
    /// by the region's learned factors `f`; the node importances at `x` in
    /// `GatherScratch::tree_walk`.
    Learned {
        /// The light tree.
        tree: &'a LightTree,
        /// The region's factors, one per node.
        factor: &'a [f32],
    },
    /// `VoxelSelection::Tree`: `p_v` the product of the branch
    /// probabilities of the walk down the tree, its node importances at `x`
    /// kept in `GatherScratch::tree_walk`.
    Tree(&'a LightTree),
}

impl VoxelSampler<'_> {
    /// The uniform number one draw consumes: the tree's walk rescales it at
    /// every branch, so it takes 48 random bits (two draws) where the
    /// tables take one draw's 24.
    #[inline]
    pub(crate) fn uniform(&self, rng: &mut RandomStream) -> f64 {
        match self {
            VoxelSampler::Tree(_) | VoxelSampler::Learned { .. } => {
                rng.uniform() as f64 + rng.uniform() as f64 / (1u64 << 24) as f64
            }
            VoxelSampler::Weighted { .. } => rng.uniform() as f64,
        }
    }
}

impl HighEnergy<'_> {
    /// The voxel sampler at `x` (normal `n`), its cumulative weights in
    /// `scratch`; `None` when no voxel can contribute.
    pub(crate) fn voxel_sampler(&self, x: Vec3, n: Vec3, scratch: &mut GatherScratch) -> Option<VoxelSampler<'_>> {
        let voxels = &self.split.voxels;
        if matches!(self.selection, VoxelSelection::Tree | VoxelSelection::Visibility)
            && let Some(tree) = self.tree
        {
            let root = tree.begin(&self.receiver(x, n), &mut scratch.tree_walk);
            let learned = self.visibility.filter(|_| self.selection == VoxelSelection::Visibility);
            return (root > 0.0).then(|| match learned.and_then(|t| t.region(x, n)) {
                Some(factor) => VoxelSampler::Learned { tree, factor },
                None => VoxelSampler::Tree(tree),
            });
        }
        scratch.cdf.clear();
        let mut total = 0.0f64;
        for v in voxels {
            total += self.weight(x, n, v);
            scratch.cdf.push(total);
        }
        (total > 0.0).then_some(VoxelSampler::Weighted { total })
    }

    /// The voxel `u ∈ [0, 1)` (from [`VoxelSampler::uniform`]) draws from
    /// `sampler` (made for the gather point) and its probability `p_v` (see
    /// [`VoxelSampler`]); `None` when a tree walk ends at two culled
    /// children: no ray.
    pub(crate) fn sample_voxel(
        &self,
        sampler: &VoxelSampler,
        u: f64,
        scratch: &mut GatherScratch,
    ) -> Option<(usize, f64)> {
        let (tree, factor) = match *sampler {
            VoxelSampler::Weighted { total } => return Some(pick(&scratch.cdf, total, u)),
            VoxelSampler::Tree(tree) => return tree.sample(u, &mut scratch.tree_walk),
            VoxelSampler::Learned { tree, factor } => (tree, factor),
        };
        let a = DEFENSIVE_FRACTION;
        let (i, _) = if u < a {
            tree.sample((u / a).min(1.0 - f64::EPSILON), &mut scratch.tree_walk)
        } else {
            tree.sample_scaled(
                ((u - a) / (1.0 - a)).min(1.0 - f64::EPSILON),
                &mut scratch.tree_walk,
                factor,
            )
        }?;
        let (plain, scaled) = tree.pdfs(i, &mut scratch.tree_walk, factor);
        Some((i, a * plain + (1.0 - a) * scaled))
    }
}

/// Entry `i` drawn from the cumulative weights `cdf` (of sum `total > 0`)
/// by `u ∈ [0, 1)`, and its probability.
#[inline]
pub(crate) fn pick(cdf: &[f64], total: f64, u: f64) -> (usize, f64) {
    let i = cdf.partition_point(|&c| c <= u * total).min(cdf.len() - 1);
    let lo = if i == 0 { 0.0 } else { cdf[i - 1] };
    (i, (cdf[i] - lo) / total)
}

/// The final-gather integrator.
#[derive(Clone, Copy, Debug)]
pub struct FinalGather {
    /// Maximum bounces (specular chains included).
    pub max_depth: u32,
    /// Gather rays per camera sample, stratified over the hemisphere.
    pub gather_rays: u32,
    /// Explicit rays per camera sample towards high-energy voxels.
    pub explicit_rays: u32,
    /// A gather ray shorter than this many lookup radii (the density
    /// estimate's largest disc) bounces once more instead of reading the
    /// estimate where it lands (Jensen's secondary gather for short rays;
    /// 0: never). See [`SECONDARY_WITHIN`].
    pub secondary_within: f32,
}

/// Default [`FinalGather::secondary_within`]: one lookup radius. A density
/// estimate blurs over its disc, and where a gather ray is short its
/// landing `y` is so close to `x` that the blur is not averaged out:
/// beside a bright patch, `x` reads the patch spread towards it. One bounce
/// on — direct light sampled at `y`, its caustics, one cosine ray reading
/// the map where it lands — is unbiased, at the variance of that one ray.
/// Measured (`seed = photons.seed`, 6 seeds; regress 4): the glazed sun
/// room's traditional ×1 worst block, beside the sun patch, 1.154 ± 0.015
/// of the path tracer with no bounce, 1.062 ± 0.016 at 1 radius, 1.054 ±
/// 0.017 at 2; the wall test of `secondlight-tests` (a spot's patch beside
/// a wall) 1.167 / 1.073 / 1.025 (0.998 at 3); the regression case
/// spotlight-split's relMSE 3.45e-2 / 3.71e-2 / 4.43e-2 (its short rays'
/// one bounce sees the bright ceiling patch without explicit sampling).
/// The radius is the lookup's largest, not the disc a lookup read: a
/// record at a patch's edge serves the dark beside it with its small disc
/// (the wall test: 1.164 at 1 such radius).
pub const SECONDARY_WITHIN: f32 = 1.0;

/// Splits `n` samples into an `nx × ny` grid with `nx·ny = n`, `nx` the
/// largest divisor of `n` not above `√n` (48 → 6×8, 768 → 24×32).
pub fn strata(n: u32) -> (u32, u32) {
    let n = n.max(1);
    let mut nx = (n as f64).sqrt() as u32;
    while nx > 1 && !n.is_multiple_of(nx) {
        nx -= 1;
    }
    (nx.max(1), n / nx.max(1))
}

/// Scratch buffers of one worker, reused across queries.
#[derive(Default)]
pub struct GatherScratch {
    neighbours: Vec<Neighbour>,
    /// The voxels' cumulative selection weights (`VoxelSampler::Weighted`).
    pub(crate) cdf: Vec<f64>,
    /// The tree's node importances at the gather point (`VoxelSampler::Tree`
    /// and `Learned`).
    pub(crate) tree_walk: TreeWalk,
}

/// What a camera sample carries through the estimators and writes to as
/// it goes (pbrt's sampler and scratch buffer, which travel together): its
/// random stream, the rays it traces by kind, and its worker's buffers.
pub struct SampleState<'a> {
    /// The sample's random stream.
    pub rng: &'a mut RandomStream,
    /// Rays traced, by kind.
    pub counts: &'a mut RayCounts,
    /// The worker's reusable buffers.
    pub scratch: &'a mut GatherScratch,
}

impl FinalGather {
    /// Radiance along a camera ray.
    pub fn li(
        &self,
        scene: &Scene,
        maps: &PhotonMaps,
        ray: &Ray,
        rng: &mut RandomStream,
        counts: &mut RayCounts,
        scratch: &mut GatherScratch,
    ) -> Vec3 {
        let mut state = SampleState { rng, counts, scratch };
        self.li_cached(scene, maps, None, ray, &mut state).total
    }

    /// Radiance along a camera ray, whole and by pass (see `passes`), the
    /// indirect diffuse part interpolated from `cache` where one of its
    /// records may be reused (and gathered as by [`FinalGather::li`] where
    /// none may, or without a cache).
    pub fn li_cached(
        &self,
        scene: &Scene,
        maps: &PhotonMaps,
        cache: Option<&IrradianceCache>,
        ray: &Ray,
        state: &mut SampleState,
    ) -> RadiancePasses {
        state.counts.camera += 1;
        let mut radiance = RadiancePasses::default();
        let walk = walk_to_diffuse(
            scene,
            (*ray, CAMERA_PATH),
            WalkLimit::Bounces(self.max_depth),
            state.rng,
            // A glossy vertex is followed like a specular one, but it also
            // takes a light sample, MIS-weighted against its BSDF ray (as in
            // the path tracer): no photon map holds `L G` seen from here.
            |event| match event {
                WalkEvent::Hit {
                    hit,
                    ray,
                    beta,
                    mis_from,
                    ..
                } => {
                    let le = scene.emitted(hit, -ray.dir);
                    if le != Vec3::ZERO {
                        let w = emission_mis_weight(scene, mis_from, Some(hit), ray.dir);
                        radiance.add(Pass::Direct, beta * le * w);
                    }
                }
                WalkEvent::Glossy {
                    hit,
                    wo,
                    bsdf,
                    beta,
                    rng,
                } => {
                    let l = direct_light(scene, hit, wo, bsdf, rng, state.counts, DirectMis::PowerHeuristic);
                    radiance.add(Pass::Direct, beta * l);
                }
            },
        );
        state.counts.bounce += u64::from(walk.rays - 1);
        let DiffuseHit {
            hit,
            wo,
            bsdf,
            depth,
            beta,
            vertex,
            ..
        } = match walk.end {
            WalkEnd::Diffuse(d) => d,
            // Seen directly or through specular and glossy surfaces only.
            WalkEnd::Escaped { beta, dir, mis_from } => {
                let w = emission_mis_weight(scene, mis_from, None, dir);
                radiance.add(Pass::Direct, beta * scene.environment(dir.normalize()) * w);
                return radiance;
            }
            WalkEnd::Ended => return radiance,
        };
        let albedo = bsdf.diffuse_albedo();
        let remaining = self.max_depth - depth;
        if remaining >= 1 {
            // No MIS: gather rays never count emission, so light sampling
            // alone carries all direct light.
            CAMERA_PATH.light(state.rng, vertex);
            let l = direct_light(scene, &hit, wo, &bsdf, state.rng, state.counts, DirectMis::None);
            radiance.add(Pass::Direct, beta * l);
        }
        if remaining >= 2 {
            let n = facing(hit.n_shading, wo);
            if let Some(e) = caustic_irradiance(scene, maps, &hit, wo, remaining - 1, state) {
                radiance.add(Pass::Caustic, beta * albedo * FRAC_1_PI * e);
            }
            let cached = maps.global.and(cache).and_then(|c| {
                state.counts.cache_lookups += 1;
                c.lookup_parts(hit.p, n)
            });
            if let Some((e, e_high)) = cached {
                // The same factors on both, so `high ≤ term` stays true.
                radiance.add_indirect(beta * albedo * FRAC_1_PI * e, beta * albedo * FRAC_1_PI * e_high);
                return radiance;
            }
            if cache.is_some() && maps.global.is_some() {
                state.counts.cache_fallbacks += 1;
            }
            let x = GatherPoint { hit, n, depth };
            if let Some(global) = maps.global {
                let l = self.gather(scene, (maps, global), &x, state);
                radiance.add(Pass::IndirectLow, beta * albedo * l);
            }
            if let Some(high) = &maps.high {
                let l = self.explicit(scene, high, &x, state);
                radiance.add(Pass::IndirectHigh, beta * albedo * FRAC_1_PI * l);
            }
        }
        radiance
    }

    /// Mean radiance arriving at `x` over the cosine-weighted hemisphere of
    /// `n`: `(1/N) Σ L(yᵢ)`, so that `ρ · gather` is the reflected indirect
    /// radiance of a Lambertian `x` (the cosine and π cancel with the pdf).
    fn gather(
        &self,
        scene: &Scene,
        maps: (&PhotonMaps, &PrecomputedIrradiance),
        gp: &GatherPoint,
        state: &mut SampleState,
    ) -> Vec3 {
        let (x, n) = (&gp.hit, gp.n);
        let (nx, ny) = strata(self.gather_rays);
        let frame = Frame::from_z(n);
        let sp = x.surface_point();
        let mut sum = glam::DVec3::ZERO;
        for j in 0..ny {
            for i in 0..nx {
                // A Sobol sampler's sub-samples are stratified over this
                // sample's rays and all the pixel's samples at once; an
                // independent stream jitters the grid's cells.
                let u = if state.rng.is_low_discrepancy() {
                    dimensions::gather_ray(state.rng, j * nx + i, nx * ny);
                    state.rng.uniform2()
                } else {
                    Vec2::new(
                        (i as f32 + state.rng.uniform()) / nx as f32,
                        (j as f32 + state.rng.uniform()) / ny as f32,
                    )
                };
                sum += self
                    .gather_direction(scene, maps, gp, (&sp, &frame, u), state)
                    .as_dvec3();
            }
        }
        state.rng.end_sub_samples();
        (sum / (nx * ny) as f64).as_vec3()
    }

    /// One gather ray's radiance at `gp` from a uniform cosine direction:
    /// one term of [`FinalGather::gather`]'s mean, unstratified (the
    /// allocation pilot's samples).
    pub(crate) fn gather_sample(
        &self,
        scene: &Scene,
        maps: (&PhotonMaps, &PrecomputedIrradiance),
        gp: &GatherPoint,
        state: &mut SampleState,
    ) -> Vec3 {
        let (sp, frame) = (gp.hit.surface_point(), Frame::from_z(gp.n));
        let u = state.rng.uniform2();
        self.gather_direction(scene, maps, gp, (&sp, &frame, u), state)
    }

    /// The radiance of the gather ray of `gp` along the cosine-hemisphere
    /// direction of `u` in `frame` (around `gp.n`), spawned at `sp`; zero
    /// below the geometric surface.
    fn gather_direction(
        &self,
        scene: &Scene,
        maps: (&PhotonMaps, &PrecomputedIrradiance),
        gp: &GatherPoint,
        (sp, frame, u): (&sl_geometry::SurfacePoint, &Frame, Vec2),
        state: &mut SampleState,
    ) -> Vec3 {
        let (x, n) = (&gp.hit, gp.n);
        let dir = frame.to_world(sample_cosine_hemisphere(u));
        if dir.dot(x.n_geom) * n.dot(x.n_geom) <= 0.0 {
            return Vec3::ZERO; // below the geometric surface: no light from there
        }
        self.gather_ray(scene, maps, gp, spawn_ray(sp, dir), state).0
    }

    /// Radiance a gather ray brings back: the precomputed irradiance at its
    /// first diffuse hit `y` times `ρ(y)/π`, following specular surfaces;
    /// and the distance to its first hit (infinite when it escapes).
    /// With the split, `y` reads the low part only where explicit sampling
    /// from `x` covers the high one: far from `x` and in its direct view
    /// (explicit rays reach no photon through a specular bounce or a thin
    /// wall).
    /// Photons count where the whole path fits `max_depth`: the camera
    /// path to `x`, `x`, the specular bounces, `y`, and the photon's own.
    pub(crate) fn gather_ray(
        &self,
        scene: &Scene,
        (maps, global): (&PhotonMaps, &PrecomputedIrradiance),
        gp: &GatherPoint,
        ray: Ray,
        state: &mut SampleState,
    ) -> (Vec3, f32) {
        let mut first_distance = f32::INFINITY;
        // Bounces left for the photon at y: none left ends the ray.
        let Some(last) = self.max_depth.checked_sub(gp.depth + 2) else {
            return (Vec3::ZERO, first_distance);
        };
        let x = gp.hit.p;
        let walk = walk_to_diffuse(
            scene,
            (ray, GATHER_WALK),
            WalkLimit::Vertices(last),
            state.rng,
            |event| {
                // The first hit only (a thin wall passed is also at depth 0).
                if let WalkEvent::Hit { depth: 0, hit, ray, .. } = event
                    && first_distance == f32::INFINITY
                {
                    first_distance = hit.p.distance(ray.origin);
                }
            },
        );
        state.counts.gather += u64::from(walk.rays);
        let WalkEnd::Diffuse(DiffuseHit {
            hit,
            wo,
            bsdf,
            depth: bounce,
            beta,
            passed_wall,
            vertex,
        }) = walk.end
        else {
            return (Vec3::ZERO, first_distance);
        };
        let budget = last - bounce;
        let n = facing(hit.n_geom, wo);
        // Explicit rays cover the high photons far from x and in its direct
        // view (they stop at a thin wall); the gather covers the rest.
        let part = match maps.high.as_ref() {
            Some(h) if bounce == 0 && !passed_wall && !h.is_near(x, hit.p) => Part::Low,
            _ => Part::All,
        };
        // A ray shorter than a few lookup radii bounces once more (see
        // `SECONDARY_WITHIN`); only where the gather reads every photon at
        // `y`: where it reads the low part, explicit rays take the rest, and
        // `y`'s whole light would count twice.
        let short = first_distance < self.secondary_within * global.max_radius();
        if short && part == Part::All && bounce == 0 && !passed_wall {
            let l = self.radiance_one_bounce_on(scene, (maps, global), (&hit, wo, &bsdf, vertex), budget, state);
            return (beta * l, first_distance);
        }
        let e = global.lookup_visible_within(hit.p, n, budget, part, &scene.bvh, &mut state.scratch.neighbours);
        (beta * bsdf.diffuse_albedo() * FRAC_1_PI * e, first_distance)
    }

    /// Radiance leaving diffuse `y` towards `wo` one bounce on:
    /// direct light sampled, caustics from the caustic map, and one cosine
    /// gather ray whose landing reads the global map, instead of the
    /// density estimate at `y` (photons of at most `budget` bounces at `y`).
    fn radiance_one_bounce_on(
        &self,
        scene: &Scene,
        (maps, global): (&PhotonMaps, &PrecomputedIrradiance),
        (y, wo, bsdf, vertex): (&SurfaceInteraction, Vec3, &sl_scene::Bsdf, u32),
        budget: u32,
        state: &mut SampleState,
    ) -> Vec3 {
        let rho = bsdf.diffuse_albedo();
        GATHER_WALK.light(state.rng, vertex);
        let mut l = direct_light(scene, y, wo, bsdf, state.rng, state.counts, DirectMis::None);
        if let Some(e) = caustic_irradiance(scene, maps, y, wo, budget, state) {
            l += rho * FRAC_1_PI * e;
        }
        let Some(last) = budget.checked_sub(1) else {
            return l;
        };
        GATHER_WALK.scatter(state.rng, vertex);
        let ns = facing(y.n_shading, wo);
        let dir = Frame::from_z(ns).to_world(sample_cosine_hemisphere(state.rng.uniform2()));
        if dir.dot(y.n_geom) * ns.dot(y.n_geom) <= 0.0 {
            return l;
        }
        let walk = walk_to_diffuse(
            scene,
            (spawn_ray(&y.surface_point(), dir), GATHER_WALK.starting_at(vertex + 1)),
            WalkLimit::Vertices(last),
            state.rng,
            |_| {},
        );
        state.counts.gather += u64::from(walk.rays);
        if let WalkEnd::Diffuse(z) = walk.end {
            let nz = facing(z.hit.n_geom, z.wo);
            let e = global.lookup_visible_within(
                z.hit.p,
                nz,
                last - z.depth,
                Part::All,
                &scene.bvh,
                &mut state.scratch.neighbours,
            );
            l += rho * z.beta * z.bsdf.diffuse_albedo() * FRAC_1_PI * e;
        }
        l
    }
}

impl FinalGather {
    /// The high part at `x` (paper eq. 3–5): the irradiance that the
    /// high-energy voxels not near `x` send directly to it, estimated with
    /// `explicit_rays` rays spread over the voxels by the selection scheme.
    /// Returns `E_high(x)` so that `ρ/π ·` it is the reflected radiance.
    fn explicit(&self, scene: &Scene, high: &HighEnergy, gp: &GatherPoint, state: &mut SampleState) -> Vec3 {
        let mut sum = glam::DVec3::ZERO;
        self.explicit_samples(scene, high, gp, state, |s| sum += s.irradiance.as_dvec3());
        (sum / self.explicit_rays.max(1) as f64).as_vec3()
    }

    /// The explicit rays' samples at `x`, each passed to `on_sample`: the
    /// high part is their sum over `explicit_rays` (rays with V = 0 pass
    /// nothing). The irradiance cache also takes their gradients.
    ///
    /// One sample: voxel `v` with probability `p_v` (the selection,
    /// `HighEnergy::sample_voxel`), then
    /// - `Photon`: a uniformly chosen high photon `p` of `v`; V = 1 only
    ///   when the ray's first hit is `p`'s own surface point (an occluder
    ///   inside the cell does not receive its flux). The photon density
    ///   cancels: `ρ(y)/π · Φ_v · cosθ_x cosθ_y / l² / p_v` (DESIGN.md).
    /// - `VoxelPoint`: a uniform point of `v`'s cube aims the ray, which
    ///   is traced to its first hit `y`; V = 1 when `y` lies in `v`. The
    ///   direction's solid-angle pdf is that of a uniform point of the cube
    ///   seen from `x`, `p_ω = (t₁³ − t₀³) / (3 V_cube)` over the ray's
    ///   interval `[t₀, t₁]` in the cube — exact, where the paper's disc of
    ///   area `π r²` (eq. 5) is not — so the sample is
    ///   `ρ(y)/π · E_h(y) · cosθ_x / (p_ω p_v)`.
    ///
    /// Directions below the geometric surface at `x` (possible with shading
    /// normals) bring nothing, as for gather rays; photons beyond the
    /// path's bounce budget neither.
    pub(crate) fn explicit_samples(
        &self,
        scene: &Scene,
        high: &HighEnergy,
        gp: &GatherPoint,
        state: &mut SampleState,
        mut on_sample: impl FnMut(ExplicitSample),
    ) {
        let (x, n) = (&gp.hit, gp.n);
        let voxels = &high.split.voxels;
        let Some(grid) = high.split.grid else {
            return;
        };
        // The photon at y takes what is left after the camera path, x and y.
        let Some(budget) = self.max_depth.checked_sub(gp.depth + 2) else {
            return;
        };
        if voxels.is_empty() || self.explicit_rays == 0 {
            return;
        }
        let Some(sampler) = high.voxel_sampler(x.p, n, state.scratch) else {
            return;
        };
        let sp = x.surface_point();
        let below = |w: Vec3| w.dot(x.n_geom) * n.dot(x.n_geom) <= 0.0;
        for k in 0..self.explicit_rays {
            dimensions::explicit_ray(state.rng, k, self.explicit_rays);
            let u = sampler.uniform(state.rng);
            let Some((i, p_v)) = high.sample_voxel(&sampler, u, state.scratch) else {
                continue; // a voxel that cannot contribute here: no ray
            };
            state.counts.explicit += 1;
            let v = &voxels[i];
            let p_v = p_v as f32;
            if p_v <= 0.0 {
                state.counts.explicit_missed += 1;
                continue;
            }
            let sample = match high.target {
                ExplicitTarget::Photon => {
                    let p = high.split.sample_photon(v, &high.irradiance.map().photons, state.rng);
                    if p.depth() as u32 > budget || below(p.position - x.p) || high.is_near(x.p, p.position) {
                        continue; // no contribution, but not a miss
                    }
                    photon_sample(scene, &sp, x.p, n, p, v.count, p_v)
                }
                ExplicitTarget::VoxelPoint => {
                    let target = high.split.sample_point(v, state.rng);
                    if below(target - x.p) {
                        continue;
                    }
                    let aim = VoxelAim {
                        voxel: v,
                        cube: grid.cell_bounds(glam::IVec3::from_array(v.key.cell)),
                        target,
                        p_v,
                    };
                    voxel_point_sample(scene, high, gp, &aim, budget, state.scratch)
                }
            };
            match sample {
                Some(s) => on_sample(s),
                None => state.counts.explicit_missed += 1,
            }
        }
        state.rng.end_sub_samples();
    }
}

/// A gather point: the first diffuse hit of a camera path, its shading
/// normal facing the viewer, and the bounces the path took to reach it
/// (the specular chain before it), which the `max_depth` budget counts.
#[derive(Clone, Copy, Debug)]
pub struct GatherPoint {
    /// The hit.
    pub hit: SurfaceInteraction,
    /// Shading normal on the viewer's side.
    pub n: Vec3,
    /// Bounces of the camera path before the hit.
    pub depth: u32,
}

/// An explicit ray's hit is the photon's surface when the normals agree
/// within ~26° (the photon's normal is its surface's shading-side normal).
const PHOTON_SURFACE_COS_MIN: f32 = 0.9;

/// The explicit sample aimed at high photon `p` of a voxel of `count`
/// photons (eq. 4–5 as a virtual point light), `None` when V = 0: the ray's
/// first hit is not `p`'s surface point (near it, on the side the photon
/// arrived on), or either side faces away.
pub(crate) fn photon_sample(
    scene: &Scene,
    sp: &sl_geometry::SurfacePoint,
    x: Vec3,
    n: Vec3,
    p: &sl_photon::Photon,
    count: u32,
    p_v: f32,
) -> Option<ExplicitSample> {
    let ray = spawn_ray(sp, p.position - x);
    // A little past the photon so its own surface is reached; the hit must
    // be that surface point (relative to the segment's length).
    let y = scene.intersect(&ray, 1.0 + 1e-3)?;
    let d = y.p - x;
    let l2 = d.length_squared();
    if y.p.distance_squared(p.position) > 1e-6 * l2 {
        return None;
    }
    let w = d / l2.sqrt();
    let bsdf_y = scene.bsdf(&y);
    if !bsdf_y.is_diffuse() {
        return None;
    }
    let rho_y = bsdf_y.diffuse_albedo();
    let n_y = facing(y.n_geom, -w);
    // The hit's side facing x must be the side the photon arrived on: the
    // distance test alone took the outside of a wall for a photon just
    // inside it (light leaked out of a closed box).
    if n_y.dot(p.normal()) < PHOTON_SURFACE_COS_MIN {
        return None;
    }
    let (cos_x, cos_y) = (n.dot(w), n_y.dot(-w));
    if cos_x <= 0.0 || cos_y <= 0.0 || p.normal().dot(-w) <= 0.0 {
        return None;
    }
    // ρ(y)/π · Φ_v in place of Li · A (Φ_v ≈ count · the photon's flux).
    Some(ExplicitSample {
        irradiance: rho_y * FRAC_1_PI * p.flux() * count as f32 * (cos_x * cos_y / (l2 * p_v)),
        dir: w,
        distance: l2.sqrt(),
        n_y,
    })
}

/// Where a `VoxelPoint` explicit ray aims (paper eq. 3): the voxel
/// chosen, with the probability `p_v` of choosing it, and a uniform point
/// of its cube.
struct VoxelAim<'a> {
    /// The voxel.
    voxel: &'a HighVoxel,
    /// Its cell of the grid.
    cube: sl_geometry::Bounds3,
    /// The point aimed at.
    target: Vec3,
    /// The selection probability of the voxel.
    p_v: f32,
}

/// The explicit sample from gather point `gp` through `aim`'s point: the
/// first hit `y`, accepted when it lies in the voxel, weighted by the
/// exact solid-angle pdf of the direction (see `explicit_samples`).
fn voxel_point_sample(
    scene: &Scene,
    high: &HighEnergy,
    gp: &GatherPoint,
    aim: &VoxelAim,
    budget: u32,
    scratch: &mut GatherScratch,
) -> Option<ExplicitSample> {
    let (sp, x, n) = (&gp.hit.surface_point(), gp.hit.p, gp.n);
    let (v, target, p_v) = (aim.voxel, aim.target, aim.p_v);
    let grid = high.split.grid?;
    let to = target - x;
    let w = to.normalize();
    let (t0, t1) = slab_interval(x, w, &aim.cube)?;
    let volume = (grid.edge as f64).powi(3);
    let p_omega = ((t1 as f64).powi(3) - (t0 as f64).powi(3)) / (3.0 * volume);
    let y = scene.intersect(&spawn_ray(sp, w), f32::INFINITY)?;
    let d = y.p - x;
    let n_y = facing(y.n_geom, -w);
    if grid.key(y.p, n_y) != v.key || high.is_near(x, y.p) {
        return None;
    }
    let bsdf_y = scene.bsdf(&y);
    if !bsdf_y.is_diffuse() {
        return None;
    }
    let rho_y = bsdf_y.diffuse_albedo();
    let cos_x = n.dot(w);
    if cos_x <= 0.0 || n_y.dot(-w) <= 0.0 || p_omega <= 0.0 {
        return None;
    }
    let e_h = high
        .irradiance
        .lookup_visible_within(y.p, n_y, budget, Part::High, &scene.bvh, &mut scratch.neighbours);
    Some(ExplicitSample {
        irradiance: rho_y * FRAC_1_PI * e_h * (cos_x as f64 / (p_omega * p_v as f64)) as f32,
        dir: w,
        distance: d.length(),
        n_y,
    })
}

/// The interval `[t₀, t₁]` (`t₀ ≥ 0`) of the ray `o + t·w` (unit `w`)
/// inside box `b`, `None` when it misses.
fn slab_interval(o: Vec3, w: Vec3, b: &sl_geometry::Bounds3) -> Option<(f32, f32)> {
    let inv = w.recip();
    let (a, c) = ((b.min - o) * inv, (b.max - o) * inv);
    let (lo, hi) = (a.min(c), a.max(c));
    let t0 = lo.max_element().max(0.0);
    let t1 = hi.min_element();
    (t1 > t0).then_some((t0, t1))
}

/// One explicit ray that reached its voxel (V = 1): its unnormalised
/// irradiance term `dE/p_v` (eq. 4–5) and the geometry it came from.
#[derive(Clone, Copy, Debug)]
pub(crate) struct ExplicitSample {
    /// `dE / p_v`: the high part is the mean of these over all explicit rays.
    pub irradiance: Vec3,
    /// Unit direction from `x` to the hit `y`.
    pub dir: Vec3,
    /// `‖y − x‖`.
    pub distance: f32,
    /// Normal at `y`, facing `x`.
    pub n_y: Vec3,
}

/// `n` flipped to the side of `w`.
#[inline]
pub(crate) fn facing(n: Vec3, w: Vec3) -> Vec3 {
    if n.dot(w) < 0.0 { -n } else { n }
}

/// Irradiance from the caustic map at a diffuse hit, over the photons of
/// at most `budget` bounces (`None`: no caustic map). L S+ x: the photon's
/// bounces, x and the path to the camera fit `max_depth` (the map is traced
/// with max_depth − 1, so only paths behind a specular chain drop some).
/// Over the part of the disc in front of the surfaces that bound it, as
/// the global map's records ([`sl_photon::DiscRegion`]).
fn caustic_irradiance(
    scene: &Scene,
    maps: &PhotonMaps,
    hit: &SurfaceInteraction,
    wo: Vec3,
    budget: u32,
    state: &mut SampleState,
) -> Option<Vec3> {
    let (map, est) = maps.caustic.as_ref()?;
    let parts = map.irradiance_filtered_parts(
        hit.p,
        facing(hit.n_geom, wo),
        est,
        |p| (p.depth() as u32) <= budget,
        sl_photon::EstimateScope {
            high: None,
            bounds: Some(&scene.bvh),
        },
        &mut state.scratch.neighbours,
    );
    Some(parts.all)
}

#[cfg(test)]
pub(crate) mod tests {
    use super::*;

    #[test]
    fn strata_factor_exactly() {
        assert_eq!(strata(48), (6, 8));
        assert_eq!(strata(768), (24, 32));
        assert_eq!(strata(300), (15, 20));
        assert_eq!(strata(7), (1, 7));
        assert_eq!(strata(0), (1, 1));
    }

    /// `auto` is the table up to `AUTO_TREE_VOXELS` voxels and the tree
    /// beyond; every other scheme stands for itself.
    #[test]
    fn auto_walks_the_tree_only_over_many_voxels() {
        use VoxelSelection::*;
        assert_eq!(Auto.resolve(0), Contribution);
        assert_eq!(Auto.resolve(AUTO_TREE_VOXELS), Contribution);
        assert_eq!(Auto.resolve(AUTO_TREE_VOXELS + 1), Tree);
        for s in [Count, Fixed, Contribution, Visibility, Tree] {
            assert_eq!(s.resolve(1), s);
            assert_eq!(s.resolve(100_000), s);
        }
    }

    /// issue 14 (3): the light tree's walk estimates the same high part as
    /// the contribution's `O(n)` table — explicit means at three gather
    /// points of a walled room with 24 hot spots on both sides of the wall
    /// agree within 4σ (50 batches of 4,000 rays each) — and wastes few
    /// draws on walks that end at culled children.
    #[test]
    fn tree_selection_is_unbiased() {
        use crate::visibility::tests::{explicit_batches, high, hot_spots, walled_room};
        let centres: Vec<Vec3> = (0..24)
            .map(|s| Vec3::new((s % 6) as f32 * 0.6 - 1.6, 0.0, (s / 6) as f32 * 0.45 - 0.7))
            .collect();
        let pass = hot_spots(&centres);
        let tree = LightTree::build(&pass.0.voxels);
        let (scene, points) = walled_room();
        let fg = FinalGather {
            max_depth: 16,
            gather_rays: 1,
            explicit_rays: 4000,
            secondary_within: SECONDARY_WITHIN,
        };
        for x in [points[0], points[27], points[60]] {
            let run = |selection| {
                let h = HighEnergy {
                    tree: Some(&tree),
                    ..high(&pass, selection, None)
                };
                let (mean, sigma, counts) = explicit_batches(&fg, (&scene, &x), &h, 11);
                (mean, sigma, counts.explicit as f64 / (50 * fg.explicit_rays) as f64)
            };
            let (m_c, s_c, _) = run(VoxelSelection::Contribution);
            let (m_t, s_t, traced) = run(VoxelSelection::Tree);
            assert!(
                m_c > 0.0 && (m_c - m_t).abs() < 4.0 * (s_c * s_c + s_t * s_t).sqrt(),
                "at {}: contribution {m_c} ± {s_c}, tree {m_t} ± {s_t}",
                x.hit.p
            );
            // The spread of a 4,000-ray mean: a few per cent, so 4σ is a
            // bound a lost voxel (a twenty-fourth of the light) breaks.
            assert!(s_c < 0.01 * m_c && s_t < 0.01 * m_t, "{s_c} / {m_c}, {s_t} / {m_t}");
            assert!(traced > 0.9, "walks that end at culled children: {}", 1.0 - traced);
        }
    }

    /// The door gap of the bias table (`configs/bias/door-gap.toml`): its
    /// scene, its ×1 pass 1 (100,000 photons, photon seed 1, the automatic
    /// Emax: thousands of voxels, all in the lamp's room) and the camera
    /// pilot's gather points (64 × 48 rays through the config's camera), in
    /// both rooms — where the tree read lower than the contribution's
    /// table (issue 14).
    pub(crate) fn door_gap() -> (Scene, crate::PhotonPass, Vec<GatherPoint>) {
        use crate::{Pilot, PilotSettings};
        let path = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../../scenes/door-gap.gltf");
        let aspect = 64.0 / 48.0; // = the settings' default 4:3
        let scene = sl_scene::load_gltf(&path, &sl_scene::ImportOptions { aspect }).unwrap();
        // The defaults (k = 50, automatic radius and voxel edge, Emax = 10
        // Eavg of the camera importance at 4:3, photon seed 1) at its counts.
        let settings = crate::PhotonSettings {
            global: 100_000,
            caustic: 50_000,
            ..Default::default()
        };
        let (pass, _) = crate::PhotonPass::build(&scene, &settings);
        let pilot = PilotSettings {
            camera: scene.camera_for_aspect(aspect),
            aspect,
            width: crate::PILOT_WIDTH,
            max_depth: 16,
            seed: 7,
        };
        let points = Pilot::trace(&scene, &pilot).gather_points;
        (scene, pass, points)
    }

    /// issue 14: at the door gap's gather points every voxel whose
    /// contribution weight is positive has a positive tree probability (a
    /// voxel the walk could never draw would be light lost: a bias) unless
    /// every photon of it faces away from the point (the tree's box-and-cone
    /// test; such a voxel brings nothing), none whose weight is zero is
    /// drawn, and the probabilities sum to at most
    /// 1 (the rest: walks that end at two culled children, no ray). Prints
    /// how far the tree's draws are from the table's: `Σ q²/p` over the
    /// voxels, `q` the table's probability (1 where they agree; the factor
    /// by which the tree's draws widen an estimate the table's would make).
    #[test]
    fn the_tree_keeps_every_contributing_voxel_at_the_door_gaps_gather_points() {
        let (_, pass, points) = door_gap();
        let maps = pass.maps(VoxelSelection::Tree, ExplicitTarget::Photon, None);
        let high = maps.high.unwrap();
        let tree = high.tree.unwrap();
        let voxels = &high.split.voxels;
        assert!(
            voxels.len() > 2000,
            "the door gap splits thousands of voxels: {}",
            voxels.len()
        );
        assert!(points.len() > 3000, "{}", points.len());
        let photons = &high.irradiance.map().photons;
        let mut walk = TreeWalk::default();
        let (mut kept, mut culled, mut lost) = (0u64, 0u64, 0.0f64);
        let mut spread = Vec::new();
        for gp in &points {
            let (x, n) = (gp.hit.p, gp.n);
            // A voxel the tree culls where the weight does not must face
            // away with every photon (its box and cone say so; checked on
            // the photons themselves): it brings nothing.
            let faces_away = |v: &sl_split::HighVoxel| {
                high.split.high[v.first as usize..(v.first + v.count) as usize]
                    .iter()
                    .all(|&k| photons[k as usize].normal().dot(x - photons[k as usize].position) < 0.0)
            };
            let weights: Vec<f64> = voxels
                .iter()
                .map(|v| {
                    let w = high.weight(x, n, v);
                    if w > 0.0 && faces_away(v) { -w } else { w }
                })
                .collect();
            if tree.begin(&high.receiver(x, n), &mut walk) <= 0.0 {
                assert!(weights.iter().all(|&w| w <= 0.0), "at {x} (n {n}): root culled");
                culled += voxels.len() as u64;
                continue;
            }
            // The table's probabilities over the voxels that can contribute.
            let sum: f64 = weights.iter().filter(|&&w| w > 0.0).sum();
            let (mut total, mut chi) = (0.0, 0.0);
            for (i, &w) in weights.iter().enumerate() {
                let p = tree.pdf(i, &mut walk);
                assert!(
                    p == 0.0 || w != 0.0,
                    "voxel {i} at {x} (n {n}): weight {w}, tree pdf {p}"
                );
                assert!(p > 0.0 || w <= 0.0, "voxel {i} at {x} (n {n}) is lost: weight {w}");
                if w > 0.0 {
                    kept += 1;
                    chi += (w / sum).powi(2) / p;
                } else {
                    culled += 1;
                }
                total += p;
            }
            assert!(total <= 1.0 + 1e-9, "at {x}: Σ p = {total}");
            lost += 1.0 - total;
            spread.push((chi, x, n));
        }
        // Both cases occur at these points, so the check tests something.
        assert!(kept > 100_000 && culled > 100_000, "{kept} kept, {culled} culled");
        spread.sort_unstable_by(|a, b| a.0.total_cmp(&b.0));
        let quantile = |q: f64| spread[((spread.len() - 1) as f64 * q) as usize].0;
        eprintln!(
            "door gap: {} voxels, {} gather points, {kept} pairs kept, {culled} culled; mass of walks \
             ending culled {:.3} (mean); Σ q²/p median {:.2}, p90 {:.2}, p99 {:.2}, max {:.2}",
            voxels.len(),
            points.len(),
            lost / points.len() as f64,
            quantile(0.5),
            quantile(0.9),
            quantile(0.99),
            quantile(1.0)
        );
        for (chi, x, n) in spread.iter().rev().take(3) {
            eprintln!("  Σ q²/p {chi:.1} at {x} (n {n})");
        }
    }

    /// issue 14: at the door gap's gather points, the tree's walk and the
    /// contribution's table estimate the same high part — the summed
    /// `E_high` of its 3,072 gather points (1,024 explicit rays each, per
    /// selection) agrees within 4σ of the per-point differences. Isolates
    /// the explicit estimator from the image's gather and photon noise,
    /// which render pairs cannot: there the tree read 1–3 % lower.
    #[test]
    fn tree_and_table_agree_on_the_door_gaps_high_part() {
        use rayon::prelude::*;
        let (scene, pass, points) = door_gap();
        let fg = FinalGather {
            max_depth: 16,
            gather_rays: 1,
            explicit_rays: 1024,
            secondary_within: SECONDARY_WITHIN,
        };
        let estimate = |selection, gp: &GatherPoint, seed: u64| {
            let maps = pass.maps(selection, ExplicitTarget::Photon, None);
            let (mut counts, mut scratch) = (RayCounts::default(), GatherScratch::default());
            let mut rng = RandomStream::keyed(seed, 0x14, 0);
            let mut state = SampleState {
                rng: &mut rng,
                counts: &mut counts,
                scratch: &mut scratch,
            };
            let mut sum = 0.0f64;
            fg.explicit_samples(&scene, maps.high.as_ref().unwrap(), gp, &mut state, |s| {
                sum += sl_scene::luminance(s.irradiance) as f64
            });
            sum / fg.explicit_rays as f64
        };
        // In point order whatever the threads: the sums are deterministic.
        let pairs: Vec<(f64, f64)> = points
            .par_iter()
            .enumerate()
            .map(|(i, gp)| {
                (
                    estimate(VoxelSelection::Contribution, gp, i as u64),
                    estimate(VoxelSelection::Tree, gp, i as u64),
                )
            })
            .collect();
        let n = pairs.len() as f64;
        let (table, tree) = pairs.iter().fold((0.0, 0.0), |(a, b), (c, t)| (a + c, b + t));
        let mean_diff = (tree - table) / n;
        let var = pairs.iter().map(|(c, t)| (t - c - mean_diff).powi(2)).sum::<f64>() / (n - 1.0);
        let sigma = (var / n).sqrt();
        eprintln!(
            "door gap high part over {n} gather points: table {:.5}, tree {:.5}, tree − table {:+.5} ± {sigma:.5} ({:+.2} %)",
            table / n,
            tree / n,
            mean_diff,
            100.0 * mean_diff * n / table
        );
        assert!(table > 0.0, "the lamp's room lights the gather points");
        assert!(mean_diff.abs() < 4.0 * sigma, "tree − table {mean_diff} ± {sigma}");
        // 4σ is a bound a lost 6 % of the high part (1.5 % of this image,
        // what the render pairs suggested) breaks.
        assert!(
            4.0 * sigma < 0.06 * table / n,
            "σ {sigma} against the mean {}",
            table / n
        );
    }
}
