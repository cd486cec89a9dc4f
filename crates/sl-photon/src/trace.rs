//! Photon emission and tracing (Jensen's pass 1).

use crate::cancel::{Cancel, Cancelled};
use crate::emission::EmissionGuide;
use crate::photon::Photon;
use glam::{DVec3, Vec2, Vec3};
use rayon::prelude::*;
use sl_geometry::sampling::RandomStream;
use sl_geometry::{Ray, spawn_ray};
use sl_scene::{MAX_PASS_THROUGH, Scene, TransportMode, adjoint_correction, luminance, shading_cosine_ratio};

/// Which photon map a tracing pass fills.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum MapKind {
    /// Every diffuse hit, including the first from the light.
    Global,
    /// Only the first diffuse hit after one or more specular bounces
    /// (paths L S+ D); other paths end without storing.
    Caustic,
}

impl MapKind {
    /// Random-stream purpose of this pass (see `RandomStream::keyed`).
    pub fn purpose(self) -> u64 {
        match self {
            MapKind::Global => 0x6c0b,
            MapKind::Caustic => 0xca05,
        }
    }
}

/// Settings of one tracing pass.
#[derive(Clone, Copy, Debug)]
pub struct TraceSettings {
    /// Photons emitted.
    pub emitted: u64,
    /// Seed of every photon's random stream.
    pub seed: u64,
    /// Most bounces before a photon is stored (0: only where light lands
    /// first). A renderer with a path budget of `D` bounces traces the
    /// global map with `D − 2` (the gather point and the gather hit take
    /// two) and the caustic map with `D − 1` (see [`photon_depth_budget`]).
    pub max_depth: u32,
    /// Which map is filled.
    pub kind: MapKind,
    /// The first this many emitted photons (by index) are a pilot whose
    /// stored photons [`TraceResult::pilot_stored`] counts (the split's
    /// `Eavg`, eq. 2); photons keep no index of their own.
    pub pilot: u64,
}

/// What a pass produced.
#[derive(Clone, Debug, Default)]
pub struct TraceResult {
    /// Stored photons, ordered by photon index (then by bounce).
    pub photons: Vec<Photon>,
    /// Photons emitted.
    pub emitted: u64,
    /// Total flux of photons stored at their first hit (energy bookkeeping).
    pub first_hit_flux: DVec3,
    /// Photons that left the scene without any hit.
    pub escaped: u64,
    /// How many of `photons` (the first ones) the first
    /// [`TraceSettings::pilot`] emitted photons stored.
    pub pilot_stored: usize,
}

/// Photons per parallel work item: results are concatenated in block
/// order, so the map does not depend on the thread count.
pub(crate) const BLOCK: u64 = 4096;
/// Blocks traced at once. Each wave's photons are appended to the map
/// before the next is traced, so besides the map only one wave's photons
/// are alive (issue 15: concatenating every block at the end held the
/// photons twice at the peak).
const WAVE: u64 = 64;

/// Emits `settings.emitted` photons from the scene's lights (chosen by
/// power, so all photons carry equal flux) and traces them.
pub fn trace_photons(scene: &Scene, settings: &TraceSettings) -> TraceResult {
    never_cancelled(trace_photons_until(scene, settings, None, Cancel::NEVER))
}

/// [`trace_photons`] with each light's emission drawn from what `guide`
/// learned (importance-driven emission): photons carry their light's
/// power over `N · p`, `p` the guide's density of their emission sample
/// relative to the light's own ([`EmissionGuide`]), so each map stays an
/// unbiased record of the light's flux.
pub fn trace_photons_guided(scene: &Scene, settings: &TraceSettings, guide: &EmissionGuide) -> TraceResult {
    never_cancelled(trace_photons_until(scene, settings, Some(guide), Cancel::NEVER))
}

/// [`trace_photons`] (emitted as `guide` learned, if given) that stops
/// once `cancel` is raised: blocks not yet started are skipped, so the
/// stop comes within one block of photons per thread. Uncancelled, the
/// map is the same bit for bit.
pub fn trace_photons_until(
    scene: &Scene,
    settings: &TraceSettings,
    guide: Option<&EmissionGuide>,
    cancel: Cancel,
) -> Result<TraceResult, Cancelled> {
    let n = settings.emitted;
    if n == 0 || scene.light_sampler.sample(0.5).is_none() {
        return Ok(TraceResult {
            emitted: n,
            ..Default::default()
        });
    }
    let mut out = TraceResult {
        emitted: n,
        ..Default::default()
    };
    let blocks = n.div_ceil(BLOCK);
    for wave in (0..blocks).step_by(WAVE as usize) {
        let parts: Vec<TraceResult> = (wave..(wave + WAVE).min(blocks))
            .into_par_iter()
            .map(|b| {
                let mut part = TraceResult::default();
                if cancel.requested() {
                    return part; // dropped below
                }
                for i in b * BLOCK..((b + 1) * BLOCK).min(n) {
                    if i == settings.pilot {
                        part.pilot_stored = part.photons.len();
                    }
                    let mut rng = RandomStream::keyed(settings.seed, settings.kind.purpose(), i);
                    if let Some(e) = emit(scene, n, guide, &mut rng) {
                        trace_path(scene, settings, e, &mut rng, &mut part);
                    }
                }
                part
            })
            .collect();
        cancel.check()?;
        for (b, p) in (wave..).zip(parts) {
            if (b * BLOCK..(b + 1) * BLOCK).contains(&settings.pilot) {
                out.pilot_stored = out.photons.len() + p.pilot_stored;
            }
            out.photons.extend_from_slice(&p.photons);
            out.first_hit_flux += p.first_hit_flux;
            out.escaped += p.escaped;
        }
    }
    if settings.pilot >= n {
        out.pilot_stored = out.photons.len();
    }
    Ok(out)
}

/// The result of a pass given [`Cancel::NEVER`], which cannot be cancelled.
fn never_cancelled(traced: Result<TraceResult, Cancelled>) -> TraceResult {
    traced.unwrap_or_else(|Cancelled| unreachable!("Cancel::NEVER is never raised"))
}

/// A photon leaving a light: which light, the light's primary sample
/// (`u1`, `u2` of [`sl_scene::Light::sample_le`], after any guide moved
/// it), the first ray and the flux it carries.
pub(crate) struct Emitted {
    pub light: usize,
    pub u1: Vec2,
    pub u2: Vec2,
    pub ray: Ray,
    pub flux: Vec3,
}

/// Emits one of `emitted` photons: a light by power, its primary sample
/// (moved by `guide` when it guides that light) and the ray it gives.
pub(crate) fn emit(
    scene: &Scene,
    emitted: u64,
    guide: Option<&EmissionGuide>,
    rng: &mut RandomStream,
) -> Option<Emitted> {
    let (li, pmf) = scene.light_sampler.sample(rng.uniform())?;
    let light = &scene.lights[li];
    let (mut u1, mut u2) = (rng.uniform2(), rng.uniform2());
    // The guide's density of the moved sample relative to the light's own
    // (1 without a guide: no extra random number, so unguided maps stay
    // bit-identical to tracing without guides).
    let density = match guide.and_then(|g| g.light(li)) {
        Some(g) => g.warp(rng.uniform(), &mut u1, &mut u2),
        None => 1.0,
    };
    let e = light.sample_le(u1, u2, &scene.bounds)?;
    // Equal flux: P_light / (pmf · N), whose luminance is the same for all;
    // a guided photon carries that over the guide's density.
    let mut flux = light.power(scene.radius()) / (pmf * emitted as f32) * e.weight;
    if density != 1.0 {
        flux /= density;
    }
    let ray = if e.on_surface {
        spawn_ray(&e.origin, e.dir)
    } else {
        Ray::new(e.origin.p, e.dir)
    };
    Some(Emitted {
        light: li,
        u1,
        u2,
        ray,
        flux,
    })
}

/// Traces an emitted photon (drawing from `rng`) and stores its diffuse
/// hits in `out`.
pub(crate) fn trace_path(
    scene: &Scene,
    s: &TraceSettings,
    emitted: Emitted,
    rng: &mut RandomStream,
    out: &mut TraceResult,
) {
    let (mut ray, mut flux) = (emitted.ray, emitted.flux);
    let mut specular_path = false;
    // A thin wall's pass-through is no bounce (shadow rays pass the wall
    // too): it keeps the depth and whether the path is a caustic one.
    let (mut depth, mut passes) = (0, 0);
    loop {
        let Some(hit) = scene.intersect(&ray, f32::INFINITY) else {
            if depth == 0 && passes == 0 {
                out.escaped += 1;
            }
            return;
        };
        flux *= scene.medium_transmittance(&hit, &ray);
        let wi = -ray.dir.normalize();
        let bsdf = scene.bsdf(&hit);
        let diffuse = bsdf.is_diffuse();
        if diffuse {
            let store = match s.kind {
                MapKind::Global => true,
                MapKind::Caustic => specular_path,
            };
            if store {
                let normal = if hit.n_geom.dot(wi) < 0.0 {
                    -hit.n_geom
                } else {
                    hit.n_geom
                };
                out.photons.push(Photon::new(
                    hit.p,
                    wi,
                    flux * shading_cosine_ratio(wi, hit.n_shading, hit.n_geom), // per geometric area
                    normal,
                    depth as u16,
                ));
                if depth == 0 {
                    out.first_hit_flux += flux.as_dvec3();
                }
            }
            if s.kind == MapKind::Caustic {
                return; // L S+ D ends at its first diffuse hit
            }
        }
        if depth == s.max_depth && !bsdf.has_pass_through() {
            return;
        }
        let Some(bs) = bsdf.sample(
            wi,
            hit.n_shading,
            hit.n_geom,
            rng.uniform2(),
            rng.uniform(),
            TransportMode::Importance,
        ) else {
            return;
        };
        if depth == s.max_depth && !bs.pass_through {
            return;
        }
        // Russian roulette by the reflectance of the adjoint BSDF (Veach §5.3): survivors
        // keep the luminance of their flux, so it stays constant in expectation.
        let weight = bs.weight * adjoint_correction(wi, bs.wi, hit.n_shading, hit.n_geom);
        let survive = luminance(weight).clamp(0.0, 1.0);
        if survive <= 0.0 || rng.uniform() >= survive {
            return;
        }
        flux *= weight / survive;
        if !flux.is_finite() {
            return;
        }
        ray = spawn_ray(&hit.surface_point(), bs.wi);
        if bs.pass_through {
            passes += 1;
            if passes > MAX_PASS_THROUGH {
                return;
            }
            continue;
        }
        // L (S|G)+: every bounce so far off a surface that is not diffuse
        // (glossy bounces are not delta, but photons pass them too).
        specular_path = !diffuse;
        depth += 1;
    }
}

/// The `max_depth` to trace a map with for paths of at most `path_depth`
/// bounces (the path tracer's `max_depth`), `None` when no path of that
/// length can use the map. A global photon at `y` reached from a diffuse
/// gather point `x` has its own bounces plus two (`y` and `x`); a caustic
/// photon at `x` its own plus one.
pub fn photon_depth_budget(kind: MapKind, path_depth: u32) -> Option<u32> {
    match kind {
        MapKind::Global => path_depth.checked_sub(2),
        // L S+ D: at least one specular bounce before it is stored.
        MapKind::Caustic => path_depth.checked_sub(1).filter(|&d| d >= 1),
    }
}

/// Rough scene-scale estimate of the search radius holding `k` photons at
/// the average density of `stored` photons over area `area` (m²).
pub fn radius_for_density(k: usize, stored: usize, area: f64) -> f32 {
    if stored == 0 || area <= 0.0 {
        return 0.0;
    }
    (k as f64 * area / (std::f64::consts::PI * stored as f64)).sqrt() as f32
}

/// True when some light can reach a specular surface: the scene has a
/// material that is not diffuse ([`sl_scene::Bsdf::is_diffuse`], the
/// question tracing and gathering ask) on at least one triangle and at
/// least one light. (Conservative: it does not test visibility.)
pub fn has_specular_paths(scene: &Scene) -> bool {
    // Whether a material is diffuse does not depend on its colour.
    let followed: Vec<bool> = scene
        .materials
        .iter()
        .map(|m| !m.bsdf(glam::Vec3::ONE).is_diffuse())
        .collect();
    !scene.lights.is_empty() && scene.mesh().material_ids.iter().any(|&m| followed[m as usize])
}
