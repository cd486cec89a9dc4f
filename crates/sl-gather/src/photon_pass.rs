//! Pass 1 of photon mapping as a library: from a scene and typed
//! [`PhotonSettings`] to the owned data that pass 2 reads — the caustic
//! map, the precomputed irradiance of the global map (of the low map with
//! the split), the split's high-energy part — with typed [`PhotonStats`] of
//! what was built or left out and why. The gather borrows from it:
//! [`PhotonPass::maps`].
//!
//! The rules every user of pass 1 gets:
//! - a map is traced when `max_depth` leaves it a bounce to be used at
//!   (`photon_depth_budget`), the scene has a light and photons are asked
//!   for; the caustic map also needs a surface that is not diffuse;
//! - the automatic estimate radius is twice the radius holding `k` photons
//!   around a typical stored photon (measured in the map, so unlit
//!   geometry does not inflate it), capped at a tenth of the scene's size
//!   (sparse scenes must not blur across rooms);
//! - the automatic voxel edge is `2r`, `r` that typical radius (eq. 1's
//!   `A = π r²`), and no edge is below a millionth of the scene's size;
//! - with `EmissionRule::Importance` the global map's photons leave each
//!   light where they reach what the camera receives (importance-driven
//!   emission, `sl_photon::EmissionGuide`): pilot photons scored at the
//!   camera pilot's landings (within [`RECEPTION_RADIUS`] of the scene's
//!   size, facing the same way) teach each light a pdf over its emission
//!   samples, with a defensive floor; photons carry the light's power over
//!   that pdf, so the map is unbiased. The caustic map is emitted by power;
//! - `Eavg` is weighted by camera importance by default: the mean photon
//!   irradiance where a camera pilot's rays and their gather rays land
//!   (`pilot`); the paper's eq. 2 over every surface is `EavgRule::Scene`,
//!   and the default when the pilot reaches no diffuse surface;
//! - when no voxel exceeds its threshold, the split leaves traditional
//!   photon mapping (the global map unsplit);
//! - near-voxel policy: voxels nearer than two edges to a gather point are
//!   gathered there, not sampled explicitly (`1/l²` is unbounded).

use crate::pilot::{Pilot, PilotSettings, importance_eavg};
use crate::{ExplicitTarget, HighEnergy, PhotonMaps, VisibilityTable, VoxelSelection};
use sl_photon::{
    Cancel, Cancelled, EmissionGuide, Estimate, GuideSettings, ImportancePoints, MapKind, PhotonMap,
    PrecomputedIrradiance, TraceSettings, has_specular_paths, photon_depth_budget, trace_photons_until,
};
use sl_scene::Scene;
use sl_split::{EmaxRule, LightTree, Split, SplitSettings, pilot_photons, scene_eavg, split_photons};
use std::time::Instant;

/// A length that pass 1 may choose itself.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Length {
    /// Chosen from the traced photons (see the module's rules).
    Auto,
    /// This many metres.
    Metres(f64),
}

/// A config's `"auto"` or a number of metres (an integer too); anything
/// else is an error that lists both.
#[cfg(feature = "serde")]
impl<'de> serde::Deserialize<'de> for Length {
    fn deserialize<D: serde::Deserializer<'de>>(d: D) -> Result<Self, D::Error> {
        struct LengthVisitor;
        impl serde::de::Visitor<'_> for LengthVisitor {
            type Value = Length;
            fn expecting(&self, f: &mut std::fmt::Formatter) -> std::fmt::Result {
                f.write_str("\"auto\" or a length in metres")
            }
            fn visit_f64<E: serde::de::Error>(self, m: f64) -> Result<Length, E> {
                Ok(Length::Metres(m))
            }
            fn visit_i64<E: serde::de::Error>(self, m: i64) -> Result<Length, E> {
                Ok(Length::Metres(m as f64))
            }
            fn visit_u64<E: serde::de::Error>(self, m: u64) -> Result<Length, E> {
                Ok(Length::Metres(m as f64))
            }
            fn visit_str<E: serde::de::Error>(self, s: &str) -> Result<Length, E> {
                match s {
                    "auto" => Ok(Length::Auto),
                    _ => Err(E::invalid_value(serde::de::Unexpected::Str(s), &self)),
                }
            }
        }
        d.deserialize_any(LengthVisitor)
    }
}

/// What pass 1 traces and how it estimates.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct PhotonSettings {
    /// Photons emitted for the global map.
    pub global: u64,
    /// Photons emitted for the caustic map.
    pub caustic: u64,
    /// Photons per density estimate.
    pub k: u32,
    /// Largest radius of a density estimate.
    pub radius: Length,
    /// Precomputed irradiance at every Nth stored photon (Christensen).
    pub precompute_every: u32,
    /// Seed of the photon streams.
    pub seed: u64,
    /// Bounces of the longest path (the path tracer's `max_depth`); each
    /// map is traced to what its use leaves of it.
    pub max_depth: u32,
    /// The low/high split (paper §3); `None`: traditional photon mapping.
    pub split: Option<SplitRule>,
    /// Where the global map's photons leave the lights.
    pub emission: EmissionRule,
}

/// Where the global map's photons leave the lights.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum EmissionRule {
    /// By power alone: every photon carries an equal share of the flux.
    Uniform,
    /// Importance-driven: each light's emission learned from where pilot
    /// photons reach what the scene camera (for an image of this aspect,
    /// width / height) receives (see the module's rules).
    Importance {
        /// The image's aspect.
        aspect: f32,
    },
}

/// Reception radius of the camera pilot's landings for the emission
/// guide, as a fraction of the scene's bounding radius: a pilot photon
/// stored this near a landing (facing the same way) counts as received.
pub const RECEPTION_RADIUS: f32 = 0.03;

/// Pilot photons the emission guide learns from for `global` photons: a
/// quarter of them, at least 2¹⁵ (so a fine grid gets a few per cell) and
/// at most 2¹⁸.
pub fn emission_pilot_photons(global: u64) -> u64 {
    (global / 4).clamp(1 << 15, 1 << 18)
}

impl Default for PhotonSettings {
    /// The config's defaults: half a million global and 200,000 caustic
    /// photons, `k = 50`, automatic radius and voxel edge, irradiance at
    /// every 4th photon, 16 bounces, the split with `Emax = 10 Eavg` from a
    /// tenth of the photons.
    fn default() -> Self {
        Self {
            global: 500_000,
            caustic: 200_000,
            k: 50,
            radius: Length::Auto,
            precompute_every: 4,
            seed: 1,
            max_depth: 16,
            split: Some(SplitRule {
                pilot_fraction: 0.1,
                voxel_size: Length::Auto,
                emax: EmaxRule::Factor(10.0),
                eavg: EavgRule::Importance { aspect: 4.0 / 3.0 },
            }),
            emission: EmissionRule::Uniform,
        }
    }
}

/// How the split divides the global photons.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct SplitRule {
    /// Fraction of the photons (by index) that estimate `Eavg`.
    pub pilot_fraction: f64,
    /// Voxel edge.
    pub voxel_size: Length,
    /// The `Emax` rule.
    pub emax: EmaxRule,
    /// Where `Eavg` comes from.
    pub eavg: EavgRule,
}

/// Where the split's `Eavg` comes from.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum EavgRule {
    /// The paper's eq. 2: the pilot photons' flux over every surface.
    Scene,
    /// Weighted by camera importance: the mean photon irradiance where
    /// the scene camera's pilot rays (for an image of this aspect, width /
    /// height) and their gather rays land (`pilot::importance_eavg`).
    Importance {
        /// The image's aspect.
        aspect: f32,
    },
}

/// Why a photon map was not traced.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum MapSkipped {
    /// `max_depth` leaves no bounce at which the map could be used.
    TooShallow,
    /// The scene has no lights.
    NoLights,
    /// No light can reach a surface that is not diffuse (the caustic map).
    NoSpecularPaths,
    /// No photons were asked for.
    NoPhotons,
}

/// A photon map, traced or not.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum MapStats {
    /// Traced.
    Traced {
        /// Photons emitted.
        emitted: u64,
        /// Photons stored (before any split).
        stored: usize,
    },
    /// Not traced, and why.
    Skipped(MapSkipped),
}

impl MapStats {
    /// Photons emitted (zero when not traced).
    pub fn emitted(&self) -> u64 {
        match *self {
            MapStats::Traced { emitted, .. } => emitted,
            MapStats::Skipped(_) => 0,
        }
    }

    /// Photons stored (zero when not traced).
    pub fn stored(&self) -> usize {
        match *self {
            MapStats::Traced { stored, .. } => stored,
            MapStats::Skipped(_) => 0,
        }
    }
}

/// What the split found, when it ran.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct SplitStats {
    /// Voxel edge (m).
    pub voxel_edge: f32,
    /// `Eavg` (W/m²) the split used.
    pub eavg: f64,
    /// The paper's `Eavg` over every surface (eq. 2).
    pub eavg_scene: f64,
    /// `Eavg` weighted by camera importance, when asked for and the pilot
    /// reached a diffuse surface.
    pub eavg_importance: Option<f64>,
    /// `Emax` (W/m²).
    pub emax: f64,
    /// The flux threshold `Emax · A` (W).
    pub threshold: f64,
    /// Photons a voxel may hold before it is high (eq. 1; may be infinite).
    pub cmax: f64,
    /// High-energy voxels.
    pub high_voxels: usize,
    /// Photons in them.
    pub high_photons: usize,
    /// Photons left in the low map.
    pub low_photons: usize,
}

/// Seconds each stage of pass 1 took.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct PassSeconds {
    /// Tracing both maps.
    pub photons: f64,
    /// The split.
    pub split: f64,
    /// Precomputing irradiance of the global (or low) map.
    pub precompute: f64,
}

/// What importance-driven emission learned and reached.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct EmissionStats {
    /// The camera pilot's landings (importance points).
    pub importance_points: usize,
    /// Their reception radius (m).
    pub reception_radius: f32,
    /// What learning found (pilot photons, guided lights, and the share
    /// of the uniformly emitted pilot photons' hits the camera receives).
    pub guide: sl_photon::GuideStats,
    /// The share of the global map's stored photons the camera receives.
    pub received_share: f64,
}

/// What pass 1 built, left out and measured.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct PhotonStats {
    /// The global map.
    pub global: MapStats,
    /// The caustic map.
    pub caustic: MapStats,
    /// The split's figures, when it ran (asked for, over a global map).
    pub split: Option<SplitStats>,
    /// Importance-driven emission's figures, when it ran.
    pub emission: Option<EmissionStats>,
    /// Records of precomputed irradiance of the global map.
    pub precomputed_records: usize,
    /// Stage times.
    pub seconds: PassSeconds,
}

/// The split's high-energy part.
pub struct HighPass {
    /// The split: which photons are high, the high ones by voxel, the
    /// voxels, the grid.
    pub split: Split,
    /// The light tree over its voxels (`VoxelSelection::Tree`), built from
    /// them: a photon file need not hold it.
    pub tree: LightTree,
}

impl HighPass {
    /// The high-energy part of `split`, with its light tree.
    pub fn new(split: Split) -> Self {
        let tree = LightTree::build(&split.voxels);
        HighPass { split, tree }
    }
}

/// Pass 1 as pass 2 reads it (plain data: sl-render's photon file holds it).
pub struct PhotonPass {
    /// Precomputed irradiance of the global map, with the split's classes
    /// of its photons when the split is on (`None`: no global map).
    pub irradiance: Option<PrecomputedIrradiance>,
    /// The caustic map.
    pub caustic: Option<PhotonMap>,
    /// The density estimate both maps use.
    pub estimate: Estimate,
    /// The high-energy part (`None`: traditional photon mapping).
    pub high: Option<HighPass>,
}

impl PhotonPass {
    /// Traces and builds pass 1 of `scene` (in the current rayon pool).
    /// The stats describe this build; a pass read back from a file has none.
    pub fn build(scene: &Scene, s: &PhotonSettings) -> (PhotonPass, PhotonStats) {
        Self::build_until(scene, s, Cancel::NEVER)
            .unwrap_or_else(|Cancelled| unreachable!("Cancel::NEVER is never raised"))
    }

    /// [`build`](Self::build) that stops once `cancel` is raised: photon
    /// tracing checks it per block of photons, and every later stage (the
    /// camera pilot, the split, the precomputed irradiance) before it
    /// starts, so a stop is noticed within one stage's step rather than
    /// after the pass. Uncancelled, the pass is the same bit for bit.
    pub fn build_until(
        scene: &Scene,
        s: &PhotonSettings,
        cancel: Cancel,
    ) -> Result<(PhotonPass, PhotonStats), Cancelled> {
        let t = Instant::now();
        let has_lights = scene.light_sampler.sample(0.5).is_some();
        // One camera pilot serves the emission guide and the importance Eavg
        // when both look through the same aspect.
        let mut pilot = None;
        let mut emission = None;
        let guide = match s.emission {
            EmissionRule::Importance { aspect } if has_lights && s.global > 0 && s.max_depth >= 2 => {
                let p = camera_pilot(scene, s, aspect);
                let (guide, importance, stats) = learn_emission(scene, s, &p);
                cancel.check()?;
                pilot = Some((aspect, p));
                emission = Some((importance, stats));
                Some(guide)
            }
            _ => None,
        };
        let global = trace_map(scene, s, (MapKind::Global, s.global), (guide.as_ref(), cancel), || {
            has_lights
        })?;
        let caustic = trace_map(scene, s, (MapKind::Caustic, s.caustic), (None, cancel), || {
            has_specular_paths(scene)
        })?;
        let (global, global_stats, pilot_stored) = global;
        let emission = emission.map(|(importance, stats)| EmissionStats {
            received_share: global.as_ref().map_or(0.0, |m| importance.received_share(&m.photons)),
            ..stats
        });
        let (caustic, caustic_stats, _) = caustic;
        let typical = global.as_ref().map_or(0.0, |m| m.typical_radius(s.k as usize));
        let estimate = Estimate {
            k: s.k as usize,
            max_radius: match s.radius {
                Length::Metres(m) => m as f32,
                Length::Auto => auto_radius(typical, scene),
            },
        };
        let photons = t.elapsed().as_secs_f64();

        let t = Instant::now();
        let (mut high, mut split_stats) = (None, None);
        if let (Some(map), Some(rule)) = (&global, &s.split) {
            cancel.check()?;
            let (h, stats) = split_map(
                scene,
                (map, pilot_stored, &estimate),
                (rule, s, pilot.as_ref()),
                typical,
            );
            split_stats = Some(stats);
            high = h;
        }
        let split = t.elapsed().as_secs_f64();
        cancel.check()?;

        let t = Instant::now();
        let every = s.precompute_every as usize;
        let irradiance = global.map(|m| {
            // One estimate over all photons: the split's parts share their
            // neighbours (see `sl_photon::Part`).
            let classes = high
                .as_ref()
                .map_or_else(Vec::new, |h: &HighPass| h.split.is_high.clone());
            PrecomputedIrradiance::build_split(m, classes, every, &estimate)
        });
        cancel.check()?;
        let stats = PhotonStats {
            global: global_stats,
            caustic: caustic_stats,
            split: split_stats,
            emission,
            precomputed_records: irradiance.as_ref().map_or(0, |p| p.len()),
            seconds: PassSeconds {
                photons,
                split,
                precompute: t.elapsed().as_secs_f64(),
            },
        };
        let pass = PhotonPass {
            irradiance,
            caustic,
            estimate,
            high,
        };
        Ok((pass, stats))
    }

    /// The maps pass 2 reads, borrowed from this pass, with explicit rays
    /// spread by `selection` (`Auto` resolved by the voxel count; over what
    /// `visibility` learned, with `VoxelSelection::Visibility`) and aimed
    /// at `target`.
    pub fn maps<'a>(
        &'a self,
        selection: VoxelSelection,
        target: ExplicitTarget,
        visibility: Option<&'a VisibilityTable>,
    ) -> PhotonMaps<'a> {
        PhotonMaps {
            global: self.irradiance.as_ref(),
            caustic: self.caustic.as_ref().map(|m| (m, self.estimate)),
            high: self
                .high
                .as_ref()
                .zip(self.irradiance.as_ref())
                .map(|(h, irradiance)| HighEnergy {
                    split: &h.split,
                    irradiance,
                    selection: selection.resolve(h.split.voxels.len()),
                    target,
                    near_distance: 2.0 * h.split.grid.map_or(0.0, |g| g.edge),
                    visibility,
                    tree: Some(&h.tree),
                }),
        }
    }

    /// What the view of `pilot` sees of the high-energy voxels, learned for
    /// `VoxelSelection::Visibility` (`None`: no high-energy voxels).
    pub fn learn_visibility(&self, scene: &Scene, pilot: &PilotSettings) -> Option<VisibilityTable> {
        let maps = self.maps(VoxelSelection::Visibility, ExplicitTarget::Photon, None);
        let high = maps.high?;
        let points = Pilot::trace(scene, pilot).gather_points;
        VisibilityTable::learn(&high, scene, &points, pilot.max_depth, pilot.seed)
    }
}

/// The camera pilot of pass 1 for an image of `aspect`.
fn camera_pilot(scene: &Scene, s: &PhotonSettings, aspect: f32) -> Pilot {
    let pilot = PilotSettings {
        camera: scene.camera_for_aspect(aspect),
        aspect,
        width: crate::PILOT_WIDTH,
        max_depth: s.max_depth,
        seed: s.seed,
    };
    Pilot::trace(scene, &pilot)
}

/// The emission guide learned from where `pilot` landed, with those
/// landings as importance points and what learning found (the share the
/// map's photons reach is filled in once it is traced).
fn learn_emission(
    scene: &Scene,
    s: &PhotonSettings,
    pilot: &Pilot,
) -> (EmissionGuide, ImportancePoints, EmissionStats) {
    let radius = RECEPTION_RADIUS * scene.radius();
    let importance = ImportancePoints::new(pilot.landings.iter().map(|l| (l.p, l.n)), radius);
    let settings = GuideSettings {
        photons: emission_pilot_photons(s.global),
        seed: s.seed,
        max_depth: photon_depth_budget(MapKind::Global, s.max_depth).unwrap_or(0),
    };
    let (guide, stats) = EmissionGuide::learn(scene, &importance, &settings);
    let stats = EmissionStats {
        importance_points: importance.len(),
        reception_radius: importance.radius(),
        guide: stats,
        received_share: 0.0,
    };
    (guide, importance, stats)
}

/// One photon map of `kind` from `emitted` photons (emitted as `guide`
/// learned, if given, until `cancel` is raised), or why not: `reachable`
/// says whether light can reach where the map stores; with how many of
/// its photons the split's pilot (the first photons emitted) stored.
fn trace_map(
    scene: &Scene,
    s: &PhotonSettings,
    (kind, emitted): (MapKind, u64),
    (guide, cancel): (Option<&EmissionGuide>, Cancel),
    reachable: impl FnOnce() -> bool,
) -> Result<(Option<PhotonMap>, MapStats, usize), Cancelled> {
    let skipped = if s.max_depth < 2 {
        Some(MapSkipped::TooShallow)
    } else if !reachable() {
        Some(match kind {
            MapKind::Global => MapSkipped::NoLights,
            MapKind::Caustic => MapSkipped::NoSpecularPaths,
        })
    } else if emitted == 0 {
        Some(MapSkipped::NoPhotons)
    } else {
        None
    };
    if let Some(why) = skipped {
        return Ok((None, MapStats::Skipped(why), 0));
    }
    let settings = TraceSettings {
        emitted,
        seed: s.seed,
        // Paths of at most max_depth bounces, as the path tracer's.
        max_depth: photon_depth_budget(kind, s.max_depth).unwrap_or(0),
        kind,
        pilot: s.split.map_or(0, |rule| pilot_photons(emitted, rule.pilot_fraction)),
    };
    let traced = trace_photons_until(scene, &settings, guide, cancel)?;
    let pilot = traced.pilot_stored;
    let map = PhotonMap::new(traced.photons, traced.emitted);
    let stored = map.len();
    Ok((Some(map), MapStats::Traced { emitted, stored }, pilot))
}

/// The split of the global map (paper §3): its figures, and — when some
/// voxel is high — the high part (the photons stay in the global map).
/// `Eavg` is measured here, by the rule, over the map and its estimate
/// (with `pilot`, the camera pilot already traced for an aspect).
fn split_map(
    scene: &Scene,
    (map, pilot_stored, estimate): (&PhotonMap, usize, &Estimate),
    (rule, s, pilot): (&SplitRule, &PhotonSettings, Option<&(f32, Pilot)>),
    typical: f32,
) -> (Option<HighPass>, SplitStats) {
    let edge = match rule.voxel_size {
        Length::Metres(m) => m as f32,
        Length::Auto => 2.0 * typical,
    };
    let area = scene.mesh().total_area();
    let eavg_scene = scene_eavg(&map.photons[..pilot_stored], area, rule.pilot_fraction);
    let eavg_importance = match rule.eavg {
        EavgRule::Scene => None,
        EavgRule::Importance { aspect } => match pilot {
            Some((a, p)) if a.to_bits() == aspect.to_bits() => importance_eavg(p, map, estimate),
            _ => importance_eavg(&camera_pilot(scene, s, aspect), map, estimate),
        },
    };
    let settings = SplitSettings {
        voxel_edge: edge.max(1e-6 * scene.radius()),
        pilot_fraction: rule.pilot_fraction,
        emax: rule.emax,
        eavg: Some(eavg_importance.unwrap_or(eavg_scene)),
    };
    let split = split_photons(&map.photons, pilot_stored, area, &settings);
    let stats = SplitStats {
        voxel_edge: settings.voxel_edge,
        eavg: split.eavg,
        eavg_scene,
        eavg_importance,
        emax: split.emax,
        threshold: split.threshold,
        cmax: split.cmax,
        high_voxels: split.voxels.len(),
        high_photons: split.high.len(),
        low_photons: split.low_count(),
    };
    if split.voxels.is_empty() {
        return (None, stats);
    }
    (Some(HighPass::new(split)), stats)
}

/// The automatic estimate radius (see the module's rules).
fn auto_radius(typical: f32, scene: &Scene) -> f32 {
    let r = 2.0 * typical;
    let cap = 0.1 * scene.radius();
    if r > 0.0 { r.min(cap) } else { cap }
}
