//! Ward's irradiance cache (Ward et al. 1988) with gradients (Ward &
//! Heckbert 1992) and neighbour clamping (Křivánek et al. 2006), for the
//! indirect diffuse irradiance of the final gather: low part + high part
//! (paper §4, Fig. 4). Direct light, caustics and specular paths stay per
//! pixel; only `E_indirect(x)` is cached.
//!
//! A record at `x_i` (normal `n_i`) holds the irradiance `E_i` from
//! `gather_rays` stratified gather rays (θ × φ strata, `sin²θ` uniform — the
//! strata Ward & Heckbert's gradient formulas are written for) plus
//! `explicit_rays` explicit rays, the rotational and translational gradients
//! of both parts, and its radius `R_i`: the harmonic mean distance of the
//! gather rays' hits (Ward's split sphere), limited by the translational
//! gradient (`R_i ≤ E_i / ‖∇E_i‖`), clamped by its neighbours
//! (`R_i ≤ R_j + ‖x_i − x_j‖`) and between a minimum and maximum spacing in
//! pixels. A record is reused at `(x, n)` where Ward's error
//! `ε_i = ‖x − x_i‖/R_i + √(1 − n·n_i)` is below the accuracy `a`, `x` is not
//! behind the record's tangent plane, and no surface the record's gather rays
//! saw lies between `x_i` and `x` (its free distance in that direction):
//! records are not reused across creases nor behind a wall.
//!
//! This module knows nothing of images: the caller places records (at pixel
//! footprints) and decides the order; insertion is sequential, so the cache
//! is deterministic whatever the thread count of the caller's record passes.

use crate::dimensions::CAMERA_PATH;
use crate::final_gather::{FinalGather, GatherPoint, PhotonMaps, SampleState, facing, strata};
use crate::walk::{DiffuseHit, WalkEnd, WalkEvent, WalkLimit, walk_to_diffuse};
use glam::{DVec3, I64Vec3, Vec3};
use rustc_hash::FxHashMap;
use sl_geometry::sampling::RandomStream;
use sl_geometry::{Frame, spawn_ray};
use sl_scene::{Scene, luminance};
use std::f32::consts::PI;

/// How the cache places and reuses records.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct CacheSettings {
    /// Ward's accuracy `a`: a record is reused where its error `ε < a`.
    /// Smaller is more accurate and places more records.
    pub accuracy: f32,
    /// Least reach `a·R` of a record, in pixels at the record.
    pub min_spacing: f32,
    /// Greatest reach `a·R` of a record, in pixels at the record.
    pub max_spacing: f32,
    /// Extrapolate with the rotational and translational gradients (and
    /// limit radii by the gradient).
    pub gradients: bool,
}

impl Default for CacheSettings {
    fn default() -> Self {
        Self {
            accuracy: 0.25,
            min_spacing: 2.0,
            max_spacing: 40.0,
            gradients: true,
        }
    }
}

/// Azimuth bins of a record's free distance (the "behind a wall" check).
const FREE_BINS: usize = 16;

/// One irradiance record.
#[derive(Clone, Debug)]
pub struct CacheRecord {
    /// Position `x_i`.
    pub p: Vec3,
    /// Normal `n_i` (facing the side the record was computed on).
    pub n: Vec3,
    /// First tangent of the record's frame (azimuth 0 of `free`).
    pub tangent: Vec3,
    /// Indirect irradiance `E_i` (W/m²), low part + high part.
    pub irradiance: Vec3,
    /// The part of `irradiance` the explicit rays brought (the method's
    /// `indirect.high` pass; 0 without the split).
    pub high: Vec3,
    /// Rotational gradient per channel: `E(n) ≈ E_i + ∇_r·(n_i × n)`.
    pub rotational: [Vec3; 3],
    /// Translational gradient per channel (in the tangent plane):
    /// `E(x) ≈ E_i + ∇_t·(x − x_i)`.
    pub translational: [Vec3; 3],
    /// The record's own radius: harmonic mean hit distance, gradient-limited
    /// and neighbour-clamped (before the spacing clamp).
    pub harmonic_radius: f32,
    /// Metres per pixel at the record (for the spacing clamp).
    pub footprint: f32,
    /// `R_i` used in `ε_i`: `harmonic_radius` clamped so that the reach
    /// `a·R_i` lies between the minimum and maximum spacing.
    pub radius: f32,
    /// Per azimuth bin, the horizontal distance to the nearest surface the
    /// record's gather rays hit there: it is not reused beyond it.
    pub free: [f32; FREE_BINS],
}

impl CacheRecord {
    /// The free-distance bin of tangent-plane direction `d` (unnormalised).
    #[inline]
    fn free_bin(&self, d: Vec3) -> usize {
        let bitangent = self.n.cross(self.tangent);
        let phi = d.dot(bitangent).atan2(d.dot(self.tangent));
        let t = (phi / (2.0 * PI)).rem_euclid(1.0);
        ((t * FREE_BINS as f32) as usize).min(FREE_BINS - 1)
    }
}

/// The cache: records in creation order and a spatial index over them.
#[derive(Clone, Debug)]
pub struct IrradianceCache {
    settings: CacheSettings,
    records: Vec<CacheRecord>,
    /// Multi-level hash grid: a record lives at the level whose cells are at
    /// least twice its reach, in every cell its reach sphere overlaps, so a
    /// lookup reads one cell per level.
    cells: FxHashMap<(i32, I64Vec3), Vec<u32>>,
    /// The levels that hold records, ascending.
    levels: Vec<i32>,
}

/// Why a record is not reused at a point: the checks of [`IrradianceCache::lookup`].
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
enum Reuse {
    Accept,
    Reject,
}

impl IrradianceCache {
    /// An empty cache.
    pub fn new(settings: CacheSettings) -> Self {
        Self {
            settings,
            records: Vec::new(),
            cells: FxHashMap::default(),
            levels: Vec::new(),
        }
    }

    /// The settings.
    pub fn settings(&self) -> &CacheSettings {
        &self.settings
    }

    /// The same records with gradient extrapolation switched on or off
    /// (radii are kept: for comparisons at an equal record set).
    pub fn with_gradients(&self, gradients: bool) -> Self {
        let mut c = self.clone();
        c.settings.gradients = gradients;
        c
    }

    /// Number of records.
    pub fn len(&self) -> usize {
        self.records.len()
    }

    /// Whether the cache has no record.
    pub fn is_empty(&self) -> bool {
        self.records.is_empty()
    }

    /// The records, in creation order.
    pub fn records(&self) -> &[CacheRecord] {
        &self.records
    }

    #[inline]
    fn cell_size(level: i32) -> f32 {
        (level as f32).exp2()
    }

    #[inline]
    fn cell_of(level: i32, p: Vec3) -> I64Vec3 {
        (p / Self::cell_size(level)).floor().as_i64vec3()
    }

    /// `R` clamped so the reach `a·R` stays within the spacing bounds.
    fn clamped_radius(&self, harmonic: f32, footprint: f32) -> f32 {
        let a = self.settings.accuracy;
        let lo = self.settings.min_spacing * footprint / a;
        let hi = (self.settings.max_spacing * footprint / a).max(lo);
        harmonic.clamp(lo, hi)
    }

    /// Adds records in the given order. Each new record is clamped against
    /// the records whose reach holds its position, and they against it
    /// (Křivánek et al.: `R_i ≤ R_j + ‖x_i − x_j‖`): a record placed early,
    /// whose split sphere missed a small object (a box on a floor), shrinks
    /// when records next to the object show it. This can uncover points the
    /// caller had seen covered; lookups there find no record (the caller
    /// gathers at the pixel instead).
    pub fn insert(&mut self, new: impl IntoIterator<Item = CacheRecord>) {
        let a = self.settings.accuracy;
        let mut neighbours = Vec::new();
        for mut rec in new {
            neighbours.clear();
            self.for_each_candidate(rec.p, |j, r| {
                let d = r.p.distance(rec.p);
                if d < a * r.radius {
                    neighbours.push((j, d));
                }
            });
            for &(j, d) in &neighbours {
                let other = &self.records[j as usize];
                rec.harmonic_radius = rec.harmonic_radius.min(other.harmonic_radius + d);
            }
            for &(j, d) in &neighbours {
                let other = &self.records[j as usize];
                let harmonic = other.harmonic_radius.min(rec.harmonic_radius + d);
                let radius = other.radius.min(self.clamped_radius(harmonic, other.footprint));
                let other = &mut self.records[j as usize];
                (other.harmonic_radius, other.radius) = (harmonic, radius);
            }
            rec.radius = self.clamped_radius(rec.harmonic_radius, rec.footprint);
            limit_gradients(&mut rec);
            self.index(rec);
        }
    }

    fn index(&mut self, rec: CacheRecord) {
        let reach = self.settings.accuracy * rec.radius;
        let level = (2.0 * reach).max(f32::MIN_POSITIVE).log2().ceil() as i32;
        let (lo, hi) = (
            Self::cell_of(level, rec.p - Vec3::splat(reach)),
            Self::cell_of(level, rec.p + Vec3::splat(reach)),
        );
        let id = self.records.len() as u32;
        for z in lo.z..=hi.z {
            for y in lo.y..=hi.y {
                for x in lo.x..=hi.x {
                    self.cells.entry((level, I64Vec3::new(x, y, z))).or_default().push(id);
                }
            }
        }
        if let Err(at) = self.levels.binary_search(&level) {
            self.levels.insert(at, level);
        }
        self.records.push(rec);
    }

    /// Calls `f` for every record indexed in a cell holding `p`, each once,
    /// in a fixed order (levels ascending, then insertion order).
    #[inline]
    fn for_each_candidate(&self, p: Vec3, mut f: impl FnMut(u32, &CacheRecord)) {
        for &level in &self.levels {
            if let Some(ids) = self.cells.get(&(level, Self::cell_of(level, p))) {
                for &i in ids {
                    f(i, &self.records[i as usize]);
                }
            }
        }
    }

    /// Ward's error of record `r` at `(p, n)` and whether it may be reused
    /// there — and within `margin` metres of `p` (the record is then taken
    /// `margin` farther than it is).
    #[inline]
    fn reuse(&self, r: &CacheRecord, p: Vec3, n: Vec3, margin: f32) -> (f32, Reuse) {
        let a = self.settings.accuracy;
        let d = p - r.p;
        let dist = d.length();
        let e = (dist + margin) / r.radius + (1.0 - n.dot(r.n)).max(0.0).sqrt();
        if e >= a {
            return (e, Reuse::Reject);
        }
        // Not behind the record's tangent plane (Ward's in-front test):
        // across a crease, or a step, the record sees other light.
        if d.dot(n + r.n) * 0.5 < -0.05 * a * r.radius {
            return (e, Reuse::Reject);
        }
        // Not beyond the nearest surface the record's gather rays saw in
        // x's direction: a wall between them, or a corner.
        let tangential = d - r.n * d.dot(r.n);
        if tangential.length_squared() > 0.0 && tangential.length() + margin > r.free[r.free_bin(tangential)] {
            return (e, Reuse::Reject);
        }
        (e, Reuse::Accept)
    }

    /// Whether some record may be reused at `(p, n)` and everywhere within
    /// `margin` of `p` (e.g. over the pixel whose centre `p` is seen in).
    pub fn covers(&self, p: Vec3, n: Vec3, margin: f32) -> bool {
        let mut any = false;
        self.for_each_candidate(p, |_, r| any |= self.reuse(r, p, n, margin).1 == Reuse::Accept);
        any
    }

    /// The interpolated indirect irradiance at `(p, n)`, or `None` where no
    /// record may be reused. Weights `1/ε − 1/a` fall to zero at the edge of
    /// each record's reach, so the interpolation has no seams.
    pub fn lookup(&self, p: Vec3, n: Vec3) -> Option<Vec3> {
        self.lookup_parts(p, n).map(|(e, _)| e)
    }

    /// [`IrradianceCache::lookup`], and the part of it the explicit rays
    /// brought: the records' explicit parts interpolated with the same
    /// weights, as a share of their irradiance per channel (so the
    /// gradients scale both alike), times the irradiance. The part lies in
    /// `[0, E]`.
    pub fn lookup_parts(&self, p: Vec3, n: Vec3) -> Option<(Vec3, Vec3)> {
        let a = self.settings.accuracy;
        let mut sum = DVec3::ZERO;
        let mut weights = 0.0f64;
        let (mut high, mut plain) = (DVec3::ZERO, DVec3::ZERO);
        self.for_each_candidate(p, |_, r| {
            let (e, reuse) = self.reuse(r, p, n, 0.0);
            if reuse == Reuse::Reject {
                return;
            }
            let w = (1.0 / e.max(1e-3 * a) - 1.0 / a) as f64;
            high += r.high.as_dvec3() * w;
            plain += r.irradiance.as_dvec3() * w;
            let mut value = r.irradiance;
            if self.settings.gradients {
                let (axis, d) = (r.n.cross(n), p - r.p);
                for c in 0..3 {
                    value[c] += r.rotational[c].dot(axis) + r.translational[c].dot(d);
                }
                value = value.max(Vec3::ZERO);
            }
            sum += value.as_dvec3() * w;
            weights += w;
        });
        (weights > 0.0).then(|| {
            let e = (sum / weights).as_vec3();
            let share = DVec3::select(plain.cmpgt(DVec3::ZERO), high / plain, DVec3::ZERO);
            (
                e,
                (e.as_dvec3() * share.clamp(DVec3::ZERO, DVec3::ONE)).as_vec3().min(e),
            )
        })
    }
}

impl FinalGather {
    /// Where [`FinalGather::li_cached`] reads the cache for a camera ray: its
    /// first diffuse hit, specular surfaces followed, while two bounces are
    /// left; with the normal facing the viewer and the path length from the
    /// camera (for the pixel footprint).
    pub fn gather_point(
        &self,
        scene: &Scene,
        ray: &sl_geometry::Ray,
        rng: &mut RandomStream,
    ) -> Option<(GatherPoint, f32)> {
        let mut length = 0.0;
        // Followed as `li_cached` follows it, Russian roulette included.
        let walk = walk_to_diffuse(
            scene,
            (*ray, CAMERA_PATH),
            WalkLimit::Bounces(self.max_depth),
            rng,
            |event| {
                if let WalkEvent::Hit { hit, ray, .. } = event {
                    length += hit.p.distance(ray.origin);
                }
            },
        );
        let WalkEnd::Diffuse(DiffuseHit { hit, wo, depth, .. }) = walk.end else {
            return None;
        };
        let n = facing(hit.n_shading, wo);
        (self.max_depth - depth >= 2).then_some((GatherPoint { hit, n, depth }, length))
    }

    /// Computes a record at gather point `gp` (normal `n` facing the viewer;
    /// its depth sets the photons' bounce budget): the
    /// indirect irradiance of the low map by `gather_rays` stratified rays
    /// and of the high map by `explicit_rays` explicit rays, with gradients
    /// and radius. `footprint` is the size of a pixel at `x`, in metres.
    /// Its radius is not yet clamped: [`IrradianceCache::insert`] does that.
    pub fn irradiance_record(
        &self,
        scene: &Scene,
        maps: &PhotonMaps,
        gp: &GatherPoint,
        footprint: f32,
        gradients: bool,
        state: &mut SampleState,
    ) -> CacheRecord {
        let (x, n) = (&gp.hit, gp.n);
        // M θ-strata (sin²θ uniform: cosine-weighted) × N φ-strata.
        let (m, nphi) = strata(self.gather_rays);
        let (m, nphi) = (m as usize, nphi as usize);
        let frame = Frame::from_z(n);
        let sp = x.surface_point();
        let mut radiance = vec![Vec3::ZERO; m * nphi];
        let mut distance = vec![f32::INFINITY; m * nphi];
        let mut free = [f32::INFINITY; FREE_BINS];
        let mut sum = DVec3::ZERO;
        let mut rotational = [DVec3::ZERO; 3];
        let mut inverse_distances = 0.0f64;
        let weight = PI / (m * nphi) as f32; // projected solid angle per stratum
        if let Some(global) = maps.global {
            for j in 0..m {
                for k in 0..nphi {
                    let sin2 = (j as f32 + state.rng.uniform()) / m as f32;
                    let phi = 2.0 * PI * (k as f32 + state.rng.uniform()) / nphi as f32;
                    let (sin_t, cos_t) = (sin2.sqrt(), (1.0 - sin2).max(0.0).sqrt());
                    let local = Vec3::new(phi.cos() * sin_t, phi.sin() * sin_t, cos_t);
                    let dir = frame.to_world(local);
                    if dir.dot(x.n_geom) * n.dot(x.n_geom) <= 0.0 {
                        continue; // below the geometric surface
                    }
                    let (l, r) = self.gather_ray(scene, (maps, global), gp, spawn_ray(&sp, dir), state);
                    radiance[j * nphi + k] = l;
                    distance[j * nphi + k] = r;
                    sum += l.as_dvec3();
                    if r.is_finite() && r > 0.0 {
                        inverse_distances += 1.0 / r as f64;
                        let bin = ((phi / (2.0 * PI) * FREE_BINS as f32) as usize).min(FREE_BINS - 1);
                        free[bin] = free[bin].min(r * sin_t);
                    }
                    // ∂E/∂(rotation about axis a) = Σ L dω (a · n × ω).
                    let axis = n.cross(dir) * (weight / cos_t.max(1e-4));
                    for (c, g) in rotational.iter_mut().enumerate() {
                        *g += (axis * l[c]).as_dvec3();
                    }
                }
            }
        }
        let mut irradiance = sum * weight as f64;
        let mut explicit = DVec3::ZERO;
        let mut translational = [DVec3::ZERO; 3];
        if gradients {
            ward_heckbert_translational(&frame, m, nphi, &radiance, &distance, &mut translational);
        }
        if let Some(high) = &maps.high {
            let inv = 1.0 / self.explicit_rays.max(1) as f32;
            self.explicit_samples(scene, high, gp, state, |s| {
                let c = s.irradiance * inv;
                irradiance += c.as_dvec3();
                explicit += c.as_dvec3();
                let (rot, trans) = point_source_gradients(n, s.dir, s.distance, s.n_y);
                for ch in 0..3 {
                    rotational[ch] += (rot * c[ch]).as_dvec3();
                    translational[ch] += (trans * c[ch]).as_dvec3();
                }
            });
        }
        let traced = (m * nphi) as f64;
        let mut harmonic = if inverse_distances > 0.0 {
            (traced / inverse_distances) as f32
        } else {
            f32::INFINITY
        };
        let translational = translational.map(|g| g.as_vec3());
        if gradients {
            // Gradient limiting: over its radius the extrapolation may not
            // change the record's luminance by more than itself.
            let g = translational[0] * 0.2126 + translational[1] * 0.7152 + translational[2] * 0.0722;
            let e = luminance(irradiance.as_vec3());
            if g.length() > 0.0 && e > 0.0 {
                harmonic = harmonic.min(e / g.length());
            }
        }
        CacheRecord {
            p: x.p,
            n,
            tangent: frame.x,
            irradiance: irradiance.as_vec3(),
            high: explicit.as_vec3().min(irradiance.as_vec3()),
            rotational: rotational.map(|g| g.as_vec3()),
            translational,
            harmonic_radius: harmonic,
            footprint,
            radius: harmonic,
            free,
        }
    }
}

/// Relative gradients of a point source's irradiance at `x` (normal `n`):
/// an explicit sample `c = K (n·d)(−n_y·d)/l⁴` with `d = y − x = l·w`
/// changes with `n` by `c/cos_x · (n × w)` (rotational) and with `x`, in the
/// tangent plane, by `c · (n_y,t/(l cos_y) + 4 w_t/l)` (translational).
/// Returns both per unit `c`.
fn point_source_gradients(n: Vec3, w: Vec3, l: f32, n_y: Vec3) -> (Vec3, Vec3) {
    let cos_x = n.dot(w).max(1e-4);
    let cos_y = (-n_y.dot(w)).max(1e-4);
    let rotational = n.cross(w) / cos_x;
    let n_y_t = n_y - n * n_y.dot(n);
    let w_t = w - n * w.dot(n);
    (rotational, n_y_t / (l * cos_y) + w_t * (4.0 / l))
}

/// Gradient limiting: over its reach (`a·R` in position, `√2·a` radians in
/// normal) the extrapolation may change a record's value by at most `a`
/// times itself, per channel. The radius is already gradient-limited where
/// the split sphere allowed, but the minimum spacing can stretch it, and
/// next to a crease the translational gradient (walls of strata a few
/// millimetres from the surface seen) is large: unscaled, it would overshoot.
fn limit_gradients(rec: &mut CacheRecord) {
    for c in 0..3 {
        let e = rec.irradiance[c].max(0.0);
        let (t, r) = (rec.translational[c].length(), rec.rotational[c].length());
        if t * rec.radius > e {
            rec.translational[c] *= e / (t * rec.radius);
        }
        if r * std::f32::consts::SQRT_2 > e {
            rec.rotational[c] *= e / (r * std::f32::consts::SQRT_2);
        }
    }
}

/// Ward & Heckbert's translational gradient from `M × N` cosine-weighted
/// strata (`sin²θ_j = j/M`, `φ_k = 2πk/N`): as `x` moves, the walls between
/// strata sweep over the scene, and the radiance on one side replaces the
/// other's in proportion to the swept projected solid angle over the
/// distance to the surface seen there.
fn ward_heckbert_translational(
    frame: &Frame,
    m: usize,
    nphi: usize,
    radiance: &[Vec3],
    distance: &[f32],
    out: &mut [DVec3; 3],
) {
    let at = |j: usize, k: usize| j * nphi + k;
    let mut add = |dir: Vec3, coef: f32, dl: Vec3| {
        if coef.is_finite() && coef != 0.0 {
            for c in 0..3 {
                out[c] += (dir * (coef * dl[c])).as_dvec3();
            }
        }
    };
    for k in 0..nphi {
        let phi_mid = 2.0 * PI * (k as f32 + 0.5) / nphi as f32;
        let phi_wall = 2.0 * PI * k as f32 / nphi as f32;
        let u = frame.to_world(Vec3::new(phi_mid.cos(), phi_mid.sin(), 0.0));
        let v = frame.to_world(Vec3::new(-phi_wall.sin(), phi_wall.cos(), 0.0));
        let km = (k + nphi - 1) % nphi;
        for j in 0..m {
            let sin_lo = (j as f32 / m as f32).sqrt();
            let sin_hi = ((j + 1) as f32 / m as f32).sqrt();
            if j > 0 {
                // Wall between rings j−1 and j at θ_j−.
                let cos2 = 1.0 - sin_lo * sin_lo;
                let r = distance[at(j, k)].min(distance[at(j - 1, k)]);
                let coef = 2.0 * PI / nphi as f32 * sin_lo * cos2 / r;
                add(u, coef, radiance[at(j, k)] - radiance[at(j - 1, k)]);
            }
            // Wall between azimuth strata k−1 and k.
            if nphi > 1 {
                let r = distance[at(j, k)].min(distance[at(j, km)]);
                let coef = (sin_hi - sin_lo) / r;
                add(v, coef, radiance[at(j, k)] - radiance[at(j, km)]);
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A field seen from a floor point `x` (normal +z) under a ceiling at
    /// height `h` whose radiance is 1 for ceiling x > 0 and 0 elsewhere: the
    /// irradiance is `π/2 (1 + s/√(s² + h²))` at `x = (s, 0, 0)`.
    fn half_bright_ceiling(x: Vec3, n: Vec3, m: usize, nphi: usize, h: f32) -> (Vec3, [DVec3; 3], [DVec3; 3]) {
        let frame = Frame::from_z(n);
        let mut radiance = vec![Vec3::ZERO; m * nphi];
        let mut distance = vec![f32::INFINITY; m * nphi];
        let mut rng = RandomStream::keyed(3, 0, 0);
        let weight = PI / (m * nphi) as f32;
        let mut e = DVec3::ZERO;
        let mut rotational = [DVec3::ZERO; 3];
        for j in 0..m {
            for k in 0..nphi {
                let sin2 = (j as f32 + rng.uniform()) / m as f32;
                let phi = 2.0 * PI * (k as f32 + rng.uniform()) / nphi as f32;
                let (sin_t, cos_t) = (sin2.sqrt(), (1.0 - sin2).sqrt());
                let dir = frame.to_world(Vec3::new(phi.cos() * sin_t, phi.sin() * sin_t, cos_t));
                if dir.z <= 0.0 {
                    continue;
                }
                let t = (h - x.z) / dir.z;
                let y = x + dir * t;
                let l = if y.x > 0.0 { Vec3::ONE } else { Vec3::ZERO };
                radiance[j * nphi + k] = l;
                distance[j * nphi + k] = t;
                e += l.as_dvec3() * weight as f64;
                let axis = n.cross(dir) * (weight / cos_t.max(1e-4));
                for c in 0..3 {
                    rotational[c] += (axis * l[c]).as_dvec3();
                }
            }
        }
        let mut translational = [DVec3::ZERO; 3];
        ward_heckbert_translational(&frame, m, nphi, &radiance, &distance, &mut translational);
        (e.as_vec3(), rotational, translational)
    }

    #[test]
    fn translational_gradient_matches_the_analytic_derivative() {
        let h = 1.0;
        for s in [-0.5f32, 0.0, 0.7] {
            let (e, _, grad) = half_bright_ceiling(Vec3::new(s, 0.0, 0.0), Vec3::Z, 60, 190, h);
            let exact_e = PI / 2.0 * (1.0 + s / (s * s + h * h).sqrt());
            let exact_de = PI / 2.0 * h * h / (s * s + h * h).powf(1.5);
            assert!(
                (e.x - exact_e).abs() < 0.01 * exact_e.max(0.3),
                "E at s = {s}: {} vs {exact_e}",
                e.x
            );
            let g = grad[0].as_vec3();
            assert!(
                (g.x - exact_de).abs() < 0.05 * exact_de,
                "dE/ds at s = {s}: {} vs {exact_de}",
                g.x
            );
            assert!(g.y.abs() < 0.05 * exact_de && g.z.abs() < 1e-6, "{g}");
        }
    }

    #[test]
    fn rotational_gradient_matches_a_tilted_normal() {
        // Tilting the normal towards the bright half (about −y) raises E.
        let h = 1.0;
        let (e0, grad, _) = half_bright_ceiling(Vec3::ZERO, Vec3::Z, 60, 190, h);
        let angle = 0.05f32;
        let n1 = Vec3::new(angle.sin(), 0.0, angle.cos());
        let (e1, _, _) = half_bright_ceiling(Vec3::ZERO, n1, 60, 190, h);
        let predicted = e0.x + grad[0].as_vec3().dot(Vec3::Z.cross(n1));
        let change = e1.x - e0.x;
        assert!(change > 0.0);
        assert!(
            (predicted - e1.x).abs() < 0.1 * change,
            "{predicted} vs {} (from {})",
            e1.x,
            e0.x
        );
    }

    #[test]
    fn point_source_gradients_match_finite_differences() {
        // A virtual point light at y with normal n_y, seen from x on a plane.
        let (y, n_y) = (Vec3::new(0.7, 1.3, -0.4), Vec3::new(-0.3, -0.9, 0.2).normalize());
        let c = |x: Vec3, n: Vec3| {
            let d = y - x;
            n.dot(d) * (-n_y.dot(d)) / d.length_squared().powi(2)
        };
        let (x, n) = (Vec3::new(0.1, 0.0, 0.2), Vec3::Y);
        let d = y - x;
        let (rot, trans) = point_source_gradients(n, d.normalize(), d.length(), n_y);
        let (c0, h) = (c(x, n), 1e-3);
        for t in [Vec3::X, Vec3::Z] {
            let numeric = (c(x + t * h, n) - c(x - t * h, n)) / (2.0 * h);
            assert!(
                (numeric - c0 * trans.dot(t)).abs() < 1e-3 * c0,
                "{t}: {numeric} vs {}",
                c0 * trans.dot(t)
            );
            // Rotating n about axis t by a small angle.
            let tilted = |a: f32| (n * a.cos() + t.cross(n) * a.sin()).normalize();
            let numeric = (c(x, tilted(h)) - c(x, tilted(-h))) / (2.0 * h);
            assert!(
                (numeric - c0 * rot.dot(t)).abs() < 1e-3 * c0,
                "{t}: {numeric} vs {}",
                c0 * rot.dot(t)
            );
        }
    }

    /// A cache of accuracy 0.5 whose spacing bounds never clamp a radius.
    fn unclamped(gradients: bool) -> IrradianceCache {
        IrradianceCache::new(CacheSettings {
            accuracy: 0.5,
            min_spacing: 0.0,
            max_spacing: 1e9,
            gradients,
        })
    }

    fn record(p: Vec3, n: Vec3, e: f32, harmonic: f32) -> CacheRecord {
        CacheRecord {
            p,
            n,
            tangent: Frame::from_z(n).x,
            irradiance: Vec3::splat(e),
            high: Vec3::ZERO,
            rotational: [Vec3::ZERO; 3],
            translational: [Vec3::ZERO; 3],
            harmonic_radius: harmonic,
            footprint: 1e-3,
            radius: harmonic,
            free: [f32::INFINITY; FREE_BINS],
        }
    }

    #[test]
    fn lookup_interpolates_and_rejects_creases_and_far_points() {
        let mut cache = unclamped(true);
        cache.insert([
            record(Vec3::ZERO, Vec3::Z, 1.0, 1.0),
            record(Vec3::X * 0.2, Vec3::Z, 3.0, 1.0),
        ]);
        let mid = cache.lookup(Vec3::X * 0.1, Vec3::Z).unwrap();
        assert!((mid.x - 2.0).abs() < 1e-5, "{mid}");
        let near0 = cache.lookup(Vec3::X * 0.01, Vec3::Z).unwrap();
        assert!(near0.x < 1.5);
        // A wall's normal at the same point, or a point beyond the reach.
        assert!(cache.lookup(Vec3::ZERO, Vec3::X).is_none());
        assert!(cache.lookup(Vec3::new(3.0, 0.0, 0.0), Vec3::Z).is_none());
        // Behind the tangent plane (a step down).
        assert!(cache.lookup(Vec3::new(0.0, 0.0, -0.2), Vec3::Z).is_none());
    }

    #[test]
    fn lookup_parts_interpolates_the_explicit_share_with_the_same_weights() {
        let mut cache = unclamped(true);
        let mut a = record(Vec3::ZERO, Vec3::Z, 1.0, 1.0);
        a.high = Vec3::new(0.5, 0.0, 1.0); // half, none, all of E
        let mut b = record(Vec3::X * 0.2, Vec3::Z, 3.0, 1.0);
        b.high = Vec3::new(1.5, 0.0, 3.0);
        // A gradient that raises E towards +x: both parts scale alike.
        b.translational = [Vec3::X; 3];
        cache.insert([a, b]);
        for x in [0.01, 0.1, 0.15] {
            let (e, high) = cache.lookup_parts(Vec3::X * x, Vec3::Z).unwrap();
            assert_eq!(Some(e), cache.lookup(Vec3::X * x, Vec3::Z));
            assert!((high.x - 0.5 * e.x).abs() <= 1e-6 * e.x, "x = {x}: {high} of {e}");
            assert_eq!((high.y, high.z), (0.0, e.z), "x = {x}");
        }
    }

    #[test]
    fn free_distance_stops_reuse_behind_a_wall() {
        let mut cache = unclamped(false);
        let mut r = record(Vec3::ZERO, Vec3::Z, 1.0, 1.0);
        // A wall at x = 0.1 in the bins towards +x.
        let bin = r.free_bin(Vec3::X);
        r.free[bin] = 0.1;
        cache.insert([r]);
        assert!(cache.lookup(Vec3::new(0.05, 0.0, 0.0), Vec3::Z).is_some());
        assert!(cache.lookup(Vec3::new(0.2, 0.0, 0.0), Vec3::Z).is_none());
        assert!(cache.lookup(Vec3::new(-0.2, 0.0, 0.0), Vec3::Z).is_some());
    }

    #[test]
    fn neighbour_clamping_shrinks_large_records_next_to_small_ones() {
        let mut cache = unclamped(false);
        cache.insert([record(Vec3::ZERO, Vec3::Z, 1.0, 1.0)]);
        cache.insert([
            record(Vec3::X * 0.4, Vec3::Z, 1.0, 10.0),
            record(Vec3::X * 3.0, Vec3::Z, 1.0, 10.0),
        ]);
        let r = cache.records();
        assert!((r[0].radius - 1.0).abs() < 1e-6);
        assert!((r[1].radius - 1.4).abs() < 1e-5, "{}", r[1].radius);
        assert!((r[2].radius - 10.0).abs() < 1e-5, "out of reach: not clamped");
        // A later small record shrinks the earlier large one around it.
        cache.insert([record(Vec3::X * 4.0, Vec3::Z, 1.0, 0.1)]);
        let r = cache.records();
        assert!((r[2].radius - 1.1).abs() < 1e-5, "{}", r[2].radius);
        assert!((r[3].radius - 0.1).abs() < 1e-6);
    }

    #[test]
    fn spacing_clamps_the_reach_in_pixels() {
        let cache = IrradianceCache::new(CacheSettings {
            accuracy: 0.25,
            min_spacing: 2.0,
            max_spacing: 8.0,
            gradients: false,
        });
        // footprint 1 mm: reach between 2 mm and 8 mm.
        assert!((cache.clamped_radius(1e-6, 1e-3) * 0.25 - 2e-3).abs() < 1e-8);
        assert!((cache.clamped_radius(1e6, 1e-3) * 0.25 - 8e-3).abs() < 1e-8);
        assert!((cache.clamped_radius(0.02, 1e-3) - 0.02).abs() < 1e-8);
    }
}
