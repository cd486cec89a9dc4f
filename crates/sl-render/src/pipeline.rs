//! The render pipeline: load the scene, decide the plan, run the
//! integrator over the film, compare with a reference, write outputs and
//! the report.

use crate::config::{Config, EavgMode, EmissionMode, GatherMode, LoadedConfig, Method, PhotonsConfig, SplitConfig};
use crate::error::RenderError;
use crate::film::{Film, render_rows};
use crate::metrics::{ImageError, image_error};
use crate::output::{ExrLayer, read_exr, write_exr_layers, write_json, write_png};
use crate::passes::{PassImage, PassSample};
use crate::report::{
    CacheCounts, Counts, EmissionCounts, ErrorReport, ImageReport, MapCounts, Pass1Counts, Pass1Seconds, PassCounts,
    PhotonCounts, RayReport, Report, Seconds, ShareCounts, SplitCounts, TileReport, VisibilityCounts,
};
use crate::stages::{CacheSource, Pass1, Pass1Source, Stages, job_camera, prepare_scene};
use crate::tiles::Tile;
use sl_gather::{
    EavgRule, EmissionRule, ExplicitShare, FinalGather, GatherScratch, MapSkipped, MapStats, PathTracer, PhotonMaps,
    PhotonPass, PhotonSettings, PhotonStats, Pilot, PilotSettings, RayCounts, SampleState, SplitRule, VisibilityTable,
    VoxelSelection,
};
use sl_scene::{Camera, ImportOptions, Scene, load_gltf};
use sl_split::EmaxRule;
use std::path::Path;
use std::sync::Arc;
use std::time::Instant;

/// A part of the pipeline the plan decides about.
#[derive(Clone, Copy, Debug, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
pub enum PlanPart {
    /// Decoding the textures drawn materials use.
    #[serde(rename = "texture decoding")]
    TextureDecoding,
    /// The reference path tracer as pass 2.
    #[serde(rename = "path tracer")]
    PathTracer,
    /// Pass 1 as a whole: traced, reused from a batch's earlier job, or read.
    #[serde(rename = "pass 1")]
    Pass1,
    /// The global photon map.
    #[serde(rename = "global photon map")]
    GlobalMap,
    /// Christensen's precomputed irradiance over the global map.
    #[serde(rename = "precomputed irradiance")]
    PrecomputedIrradiance,
    /// The caustic photon map.
    #[serde(rename = "caustic photon map")]
    CausticMap,
    /// The paper's low/high-energy split of the global map.
    #[serde(rename = "low/high-energy split")]
    Split,
    /// Explicit rays towards the high-energy voxels (paper eq. 3–5).
    #[serde(rename = "explicit sampling of high-energy voxels")]
    ExplicitSampling,
    /// The visibility table of `gather.selection = "visibility"`.
    #[serde(rename = "visibility of high-energy voxels")]
    Visibility,
    /// Stratified gather rays.
    #[serde(rename = "final gather")]
    FinalGather,
    /// Ward's irradiance cache.
    #[serde(rename = "irradiance cache")]
    IrradianceCache,
}

impl PlanPart {
    /// The parts pass 1 reports (a photon file's plan names only these).
    pub const PASS1: [PlanPart; 5] = [
        PlanPart::PathTracer,
        PlanPart::GlobalMap,
        PlanPart::PrecomputedIrradiance,
        PlanPart::CausticMap,
        PlanPart::Split,
    ];

    /// The part's name in the report.
    pub fn name(self) -> &'static str {
        match self {
            PlanPart::TextureDecoding => "texture decoding",
            PlanPart::PathTracer => "path tracer",
            PlanPart::Pass1 => "pass 1",
            PlanPart::GlobalMap => "global photon map",
            PlanPart::PrecomputedIrradiance => "precomputed irradiance",
            PlanPart::CausticMap => "caustic photon map",
            PlanPart::Split => "low/high-energy split",
            PlanPart::ExplicitSampling => "explicit sampling of high-energy voxels",
            PlanPart::Visibility => "visibility of high-energy voxels",
            PlanPart::FinalGather => "final gather",
            PlanPart::IrradianceCache => "irradiance cache",
        }
    }
}

/// One part of the pipeline, built or left out, and why (the report's `plan`).
#[derive(Clone, Debug, serde::Serialize, serde::Deserialize)]
pub struct PlanItem {
    /// What the part is.
    pub part: PlanPart,
    /// Whether it was built.
    pub built: bool,
    /// Why.
    pub reason: String,
}

/// Everything a render produced.
pub struct RenderOutcome {
    /// The image.
    pub film: Film,
    /// The report (also written to `output.report` when set).
    pub report: Report,
    /// Error against the reference, when one was given.
    pub error: Option<ImageError>,
    /// Where pass 1 came from (`None`: the path tracer needs none).
    pub pass1: Option<Pass1Source>,
}

thread_local! {
    /// Per-worker scratch buffers of the final gather (reused across pixels).
    static GATHER_SCRATCH: std::cell::RefCell<GatherScratch> = std::cell::RefCell::new(GatherScratch::default());
}

/// The pass-1 settings of `cfg` as sl-gather takes them. Every field of
/// `[photons]` and `[split]` is named, so a new one does not compile until
/// it is mapped here (and so joins the pass-1 key, [`crate::stages::Pass1Key`])
/// or is declared no part of pass 1.
pub(crate) fn photon_settings(cfg: &Config) -> PhotonSettings {
    let PhotonsConfig {
        global,
        caustic,
        k,
        radius,
        precompute_every,
        seed,
        emission,
        load: _, // where pass 1 is read from, not what it is
    } = cfg.photons;
    // The pilots see what this image's camera sees.
    let aspect = cfg.image.width as f32 / cfg.image.height as f32;
    let SplitConfig {
        enabled,
        pilot_fraction,
        eavg,
        emax_factor,
        emax,
        voxel_size,
        debug_image: _, // an extra output
    } = cfg.split;
    PhotonSettings {
        global,
        caustic,
        k,
        radius,
        precompute_every,
        seed: seed.unwrap_or(cfg.seed),
        max_depth: cfg.integrator.max_depth,
        split: enabled.then_some(SplitRule {
            pilot_fraction,
            voxel_size,
            emax: match emax {
                Some(e) => EmaxRule::Absolute(e),
                None => EmaxRule::Factor(emax_factor),
            },
            eavg: match eavg {
                EavgMode::Importance => EavgRule::Importance { aspect },
                EavgMode::Scene => EavgRule::Scene,
            },
        }),
        emission: match emission {
            EmissionMode::Importance => EmissionRule::Importance { aspect },
            EmissionMode::Uniform => EmissionRule::Uniform,
        },
    }
}

/// Pass 1 of photon mapping ([`PhotonPass::build_until`]) with its part of
/// the report; [`RenderError::Interrupted`] when Ctrl-C came during the
/// scene's loading (checked here, before pass 1 starts) or during pass 1.
fn photon_pass(cfg: &Config, scene: &Scene) -> Result<Pass1, RenderError> {
    crate::interrupt::check()?;
    let (pass, stats) = PhotonPass::build_until(scene, &photon_settings(cfg), crate::interrupt::cancel())?;
    let (plan, counts, seconds) = pass1_report(cfg, &pass, &stats);
    Ok(Pass1 {
        pass,
        plan,
        counts,
        seconds,
    })
}

/// Pass 1's plan items, counts and seconds, in the report's words.
fn pass1_report(cfg: &Config, pass: &PhotonPass, stats: &PhotonStats) -> (Vec<PlanItem>, Pass1Counts, Pass1Seconds) {
    let depth = cfg.integrator.max_depth;
    let map_reason = |m: &MapStats, bounce: &str, key: &str| match *m {
        MapStats::Traced { emitted, stored } => format!("{emitted} photons emitted, {stored} stored"),
        MapStats::Skipped(MapSkipped::TooShallow) => {
            format!("integrator.max_depth = {depth} allows no {bounce} bounce")
        }
        MapStats::Skipped(MapSkipped::NoLights) => "the scene has no lights".into(),
        MapStats::Skipped(MapSkipped::NoSpecularPaths) => {
            "no light can reach a specular surface: the scene has no mirror or glass".into()
        }
        MapStats::Skipped(MapSkipped::NoPhotons) => format!("{key} = 0"),
    };
    let split_reason = match (&stats.split, &pass.high) {
        _ if !cfg.split.enabled => "split.enabled = false: traditional photon mapping".to_owned(),
        (None, _) => "no global photon map".into(),
        (Some(s), None) => format!(
            "no voxel exceeds its threshold (Emax = {:.4} W/m², {:.1} photons per voxel): traditional photon mapping",
            s.emax, s.cmax
        ),
        (Some(s), Some(_)) => format!(
            "{} high-energy voxels of {:.4} m hold {} of {} photons (Emax = {:.4} W/m², cmax = {:.1}; {})",
            s.high_voxels,
            s.voxel_edge,
            s.high_photons,
            stats.global.stored(),
            s.emax,
            s.cmax,
            eavg_words(cfg, s)
        ),
    };
    let item = |part, built, reason| PlanItem { part, built, reason };
    let plan = vec![
        item(PlanPart::PathTracer, false, "integrator.method = \"photon\"".into()),
        item(
            PlanPart::GlobalMap,
            pass.irradiance.is_some(),
            map_reason(&stats.global, "indirect", "photons.global"),
        ),
        item(
            PlanPart::PrecomputedIrradiance,
            pass.irradiance.is_some(),
            match &pass.irradiance {
                Some(_) if cfg.photons.precompute_every < 2 => {
                    "none: photons.precompute_every = 1, every lookup is the density estimate at its point".into()
                }
                Some(p) => format!(
                    "{} records, at every {}th global photon, each estimated at its first lookup",
                    p.len(),
                    cfg.photons.precompute_every
                ),
                None => "no global photon map".into(),
            },
        ),
        item(
            PlanPart::CausticMap,
            pass.caustic.is_some(),
            map_reason(&stats.caustic, "caustic", "photons.caustic"),
        ),
        item(PlanPart::Split, pass.high.is_some(), split_reason),
    ];
    let map = |m: &MapStats| MapCounts {
        emitted: m.emitted(),
        stored: m.stored(),
    };
    let counts = Pass1Counts {
        photons: PhotonCounts {
            global: map(&stats.global),
            caustic: map(&stats.caustic),
            k: pass.estimate.k,
            max_radius: pass.estimate.max_radius as f64,
            precomputed_records: stats.precomputed_records,
        },
        emission: stats.emission.as_ref().map(|e| emission_counts(cfg, e)),
        split: stats.split.as_ref().map(|s| SplitCounts {
            voxel_size: s.voxel_edge as f64,
            eavg: s.eavg,
            eavg_rule: cfg.split.eavg.name().to_owned(),
            eavg_scene: s.eavg_scene,
            eavg_importance: s.eavg_importance,
            emax: s.emax,
            threshold_flux: s.threshold,
            cmax: s.cmax,
            high_voxels: s.high_voxels,
            high_photons: s.high_photons,
            low_photons: s.low_photons,
        }),
    };
    let t = &stats.seconds;
    let seconds = Pass1Seconds {
        photons: t.photons,
        split: t.split,
        precompute: t.precompute,
    };
    (plan, counts, seconds)
}

/// Importance-driven emission's part of the counts.
fn emission_counts(cfg: &Config, e: &sl_gather::EmissionStats) -> EmissionCounts {
    EmissionCounts {
        rule: cfg.photons.emission.name().to_owned(),
        importance_points: e.importance_points,
        reception_radius: f64::from(e.reception_radius),
        pilot_photons: e.guide.pilot_photons,
        guided_lights: e.guide.guided_lights,
        received_share_uniform: e.guide.received_share_uniform,
        received_share: e.received_share,
    }
}

/// Records of precomputed irradiance are estimated at their first lookup:
/// `counts.records_estimated` says how many of them this process needed —
/// work, not a pass-1 figure: tiles sum it, and with a pass 1 shared in a
/// batch earlier jobs' lookups count too.
fn count_estimated_records(pass: &PhotonPass, counts: &mut Counts) {
    counts.records_estimated = pass.irradiance.as_ref().map(|pre| pre.estimated());
}

/// Which `Eavg` the split used, with both measures (the plan's words).
fn eavg_words(cfg: &Config, s: &sl_gather::SplitStats) -> String {
    let importance = s
        .eavg_importance
        .map_or_else(|| "not measured".to_owned(), |e| format!("{e:.4} W/m²"));
    let used = match (cfg.split.eavg, s.eavg_importance) {
        (EavgMode::Importance, None) => "scene: the camera pilot reached no diffuse surface",
        (EavgMode::Importance, Some(_)) => "importance",
        (EavgMode::Scene, _) => "scene",
    };
    format!(
        "Eavg = {:.4} W/m² by {used}; camera importance {importance}, all surfaces (eq. 2) {:.4} W/m²",
        s.eavg, s.eavg_scene
    )
}

/// The plan items of pass 2's gathering over `pass`.
fn gather_plan(cfg: &Config, pass: &PhotonPass, explicit: &ExplicitPerSample, plan: &mut Vec<PlanItem>) {
    let (high, irradiance) = (&pass.high, &pass.irradiance);
    plan.push(PlanItem {
        part: PlanPart::ExplicitSampling,
        built: high.is_some(),
        reason: if let Some(h) = high {
            let (asked, voxels) = (cfg.gather.selection, h.split.voxels.len());
            let drawn = asked.resolve(voxels);
            format!(
                "{} rays per pixel{}, selection \"{}\"{}, target \"{}\"",
                cfg.image.spp * explicit.rays,
                explicit.why,
                asked.name(),
                if drawn == asked {
                    String::new()
                } else {
                    format!(" (\"{}\" over {voxels} voxels)", drawn.name())
                },
                cfg.gather.target.name()
            )
        } else {
            "no high-energy voxels".into()
        },
    });
    plan.push(PlanItem {
        part: PlanPart::FinalGather,
        built: irradiance.is_some(),
        reason: match &irradiance {
            Some(global) => format!(
                "{} stratified rays per pixel ({} per camera sample); {}",
                cfg.image.spp * (cfg.gather.stratified / cfg.image.spp).max(1),
                (cfg.gather.stratified / cfg.image.spp).max(1),
                match cfg.gather.secondary_within {
                    0.0 => "every ray reads the photon map where it lands".to_owned(),
                    c => format!(
                        "rays shorter than {c} lookup radii ({:.3} m) bounce once more",
                        c * global.max_radius()
                    ),
                }
            ),
            None => "no global photon map: no indirect light".into(),
        },
    });
}

/// What the irradiance cache is built for: a config over a scene (of
/// digest `digest` when read from a file) seen by `camera`, and pass 1.
#[derive(Clone, Copy)]
struct CacheView<'a> {
    cfg: &'a Config,
    digest: Option<u64>,
    scene: &'a Scene,
    camera: &'a Camera,
    maps: &'a PhotonMaps<'a>,
}

/// The irradiance cache, when `gather.mode = "cache"` and there is
/// indirect light to cache: its records, placed over the whole image.
/// Shared through `stages` (a batch) when the scene came from a file
/// (`digest`): keyed by pass 1 and everything the records depend on.
fn irradiance_cache_pass(
    (pool, stages): (&rayon::ThreadPool, &mut Stages),
    view: &CacheView,
    report: &mut ReportParts,
) -> Result<Option<Arc<crate::stages::SharedCache>>, RenderError> {
    let CacheView {
        cfg,
        digest,
        scene,
        camera,
        maps,
    } = *view;
    let ReportParts {
        plan, counts, seconds, ..
    } = report;
    let why_not = if cfg.gather.mode != GatherMode::Cache {
        Some("gather.mode = \"final\": gathered at every pixel".to_owned())
    } else if maps.global.is_none() {
        Some("no global photon map: no indirect light to cache".to_owned())
    } else {
        None
    };
    if let Some(reason) = why_not {
        plan.push(PlanItem {
            part: PlanPart::IrradianceCache,
            built: false,
            reason,
        });
        return Ok(None);
    }
    let ic = &cfg.irradiance_cache;
    let settings = cache_settings(cfg);
    let record_gather = FinalGather {
        max_depth: cfg.integrator.max_depth,
        gather_rays: ic.stratified.max(1),
        explicit_rays: ic.explicit.max(1),
        secondary_within: cfg.gather.secondary_within,
    };
    let (w, h) = (cfg.image.width, cfg.image.height);
    let bar = crate::progress::stage(
        "irradiance cache",
        "passes",
        crate::cache_pass::pass_strides(ic.max_spacing).len() as u64,
    );
    let t = Instant::now();
    let key = digest.map(|d| crate::stages::CacheKey::of(cfg, d, camera));
    let (shared, source) = stages.cache(cfg, key, || {
        let (cache, stats) = pool.install(|| {
            let job = crate::cache_pass::CacheJob {
                scene,
                camera,
                maps,
                record_gather: &record_gather,
                settings,
                size: (w, h),
                seed: cfg.seed,
            };
            crate::cache_pass::build_cache(&job, &|| bar.advance())
        });
        crate::stages::SharedCache { cache, stats }
    })?;
    bar.finish();
    let built = source == CacheSource::Built;
    seconds.cache = Some(if built { t.elapsed().as_secs_f64() } else { 0.0 });
    if let CacheSource::Loaded(_) = source {
        seconds.cache_load = Some(t.elapsed().as_secs_f64());
    }
    let (cache, stats) = (&shared.cache, &shared.stats);
    plan.push(PlanItem {
        part: PlanPart::IrradianceCache,
        built: true,
        reason: format!(
            "{}{} records ({} stratified + {} explicit rays each), accuracy {}, reach {}–{} px, gradients {}",
            match &source {
                CacheSource::Built => String::new(),
                CacheSource::Reused => "reused: ".into(),
                CacheSource::Loaded(f) => format!("read from {} (irradiance_cache.load): ", f.display()),
            },
            cache.len(),
            record_gather.gather_rays,
            if maps.high.is_some() {
                record_gather.explicit_rays
            } else {
                0
            },
            ic.accuracy,
            ic.min_spacing,
            ic.max_spacing,
            if ic.gradients { "on" } else { "off" }
        ),
    });
    counts.irradiance_cache = Some(CacheCounts {
        records: cache.len(),
        records_per_pass: stats.records_per_pass.clone(),
        record_rays: stats.rays.gather + stats.rays.explicit,
        ..Default::default()
    });
    Ok(Some(shared))
}

/// The photon maps pass 2 reads, from pass 1 and `cfg`'s gather settings.
fn photon_maps<'a>(cfg: &Config, pass1: &'a PhotonPass, visibility: Option<&'a VisibilityTable>) -> PhotonMaps<'a> {
    pass1.maps(cfg.gather.selection, cfg.gather.target, visibility)
}

/// The visibility table of `gather.selection = "visibility"`, learned from
/// a pilot of `camera` (cfg's seed, so it is part of pass 2: the render
/// identity and the cache key hold the selection, camera and seed), with
/// its plan item, counts and seconds.
fn learn_visibility(
    cfg: &Config,
    (scene, camera): (&Scene, &Camera),
    pass1: &PhotonPass,
    report: &mut ReportParts,
) -> Option<VisibilityTable> {
    if cfg.gather.selection != VoxelSelection::Visibility || pass1.high.is_none() {
        return None;
    }
    let t = Instant::now();
    let pilot = view_pilot(cfg, camera, sl_gather::VISIBILITY_PILOT_WIDTH);
    let table = pass1.learn_visibility(scene, &pilot)?;
    let s = table.stats;
    report.seconds.visibility = Some(t.elapsed().as_secs_f64());
    report.plan.push(PlanItem {
        part: PlanPart::Visibility,
        built: true,
        reason: format!(
            "learned for the light tree's nodes in {} regions of gather points, {} draws each ({} of {} reached their photon)",
            s.regions, s.rays_per_region, s.hits, s.rays
        ),
    });
    report.counts.visibility = Some(VisibilityCounts {
        regions: s.regions,
        rays: s.rays,
        hits: s.hits,
        rays_per_region: s.rays_per_region,
    });
    Some(table)
}

/// A pass-2 pilot of `camera` at `width` rays across (cfg's aspect, bounce
/// budget and seed: a part of pass 2, so the render identity holds it).
fn view_pilot(cfg: &Config, camera: &Camera, width: u32) -> PilotSettings {
    PilotSettings {
        camera: *camera,
        aspect: cfg.image.width as f32 / cfg.image.height as f32,
        width,
        max_depth: cfg.integrator.max_depth,
        seed: cfg.seed,
    }
}

/// The explicit rays a camera sample takes, and why (the plan's words).
struct ExplicitPerSample {
    rays: u32,
    why: String,
}

/// `gather.explicit` per camera sample: `max(1, n / spp)` of a fixed `n`;
/// with `"auto"` the allocation pilot's share per gather ray times
/// `gather`'s gather rays (`sl_gather::ExplicitShare`, traced from
/// `camera` with cfg's seed: part of pass 2), with its counts and seconds.
fn explicit_per_sample(
    cfg: &Config,
    (scene, camera): (&Scene, &Camera),
    (gather, maps): (&FinalGather, &PhotonMaps),
    report: &mut ReportParts,
) -> ExplicitPerSample {
    let fixed = match cfg.gather.explicit.per_pixel() {
        Some(n) => Some((n / cfg.image.spp).max(1)),
        None => maps.high.is_none().then_some(1), // no high part: nothing to share
    };
    if let Some(rays) = fixed {
        return ExplicitPerSample {
            rays,
            why: String::new(),
        };
    }
    let t = Instant::now();
    let pilot = view_pilot(cfg, camera, sl_gather::ALLOCATION_PILOT_WIDTH);
    let points = Pilot::trace(scene, &pilot).gather_points;
    let Some(share) = ExplicitShare::measure(gather, scene, maps, &points, cfg.seed) else {
        return ExplicitPerSample {
            rays: 1,
            why: " (\"auto\": no pilot gather point gathers)".into(),
        };
    };
    report.seconds.explicit_share = Some(t.elapsed().as_secs_f64());
    report.counts.explicit_share = Some(ShareCounts {
        points: share.points,
        low_sigma: share.low_sigma,
        high_sigma: share.high_sigma,
        optimum: share.optimum.is_finite().then_some(share.optimum),
        per_gather_ray: share.per_gather_ray,
    });
    ExplicitPerSample {
        rays: share.per_gather_ray * gather.gather_rays,
        why: format!(
            " (\"auto\": {} per gather ray; at {} pilot points one gather ray's deviation {:.3e}, one explicit ray's {:.3e}: optimum {:.2})",
            share.per_gather_ray, share.points, share.low_sigma, share.high_sigma, share.optimum
        ),
    }
}

/// The `[irradiance_cache]` settings of `cfg` as sl-gather takes them.
pub(crate) fn cache_settings(cfg: &Config) -> sl_gather::CacheSettings {
    let ic = &cfg.irradiance_cache;
    sl_gather::CacheSettings {
        accuracy: ic.accuracy,
        min_spacing: ic.min_spacing,
        max_spacing: ic.max_spacing,
        gradients: ic.gradients,
    }
}

/// A whole frame's outputs: the EXR with the AOVs `[output]` asks for
/// (rendered here, by `pass`) and the method's passes (rendered with the
/// beauty image), and the PNG preview.
fn write_frame(
    cfg: &Config,
    (film, passes): (&Film, &[PassImage]),
    pass: &crate::aovs::AovPass,
    pool: &rayon::ThreadPool,
) -> Result<(), RenderError> {
    if let Some(p) = &cfg.output.exr {
        let aovs = pool.install(|| crate::aovs::render_aovs(pass, &cfg.output.aovs));
        crate::interrupt::check()?;
        let aov_layers = aovs.iter().map(|a| ExrLayer {
            channels: a.aov.channels(),
            film: &a.film,
        });
        let pass_layers = passes.iter().map(|p| ExrLayer {
            channels: crate::passes::channels(p.pass),
            film: &p.film,
        });
        let layers: Vec<ExrLayer> = aov_layers.chain(pass_layers).collect();
        write_exr_layers(p, film, &layers, cfg.output.half)?;
    }
    if let Some(p) = &cfg.output.png {
        write_png(p, film, &cfg.output.preview())?;
    }
    Ok(())
}

/// Loads a scene file (.gltf/.glb) for an image of `width × height`.
pub fn load_scene(path: &Path, width: u32, height: u32) -> Result<Scene, RenderError> {
    let ext = path
        .extension()
        .and_then(|e| e.to_str())
        .unwrap_or("")
        .to_ascii_lowercase();
    if ext != "gltf" && ext != "glb" {
        return Err(RenderError::scene(
            path,
            format!("the scene must be a glTF 2.0 file (.gltf or .glb); this one has extension \"{ext}\""),
        ));
    }
    let options = ImportOptions {
        aspect: width as f32 / height as f32,
    };
    Ok(load_gltf(path, &options)?)
}

/// Pass 2: `li` along every camera ray of the film's pixel rows `rows`
/// (the whole image, or a tile's band), tile by tile on `pool`, with a
/// progress bar labelled `label`; records the stage's seconds.
/// With `progressive`, renders passes until its budget instead (and
/// returns the passes: in all, and resumed from a checkpoint). When `li`'s
/// samples carry the method's passes, returns the images of those
/// `[output] passes` asks for.
fn render_camera_rays<V: PassSample>(
    pool: &rayon::ThreadPool,
    cfg: &Config,
    (camera, rows, label, progressive): (&Camera, std::ops::Range<u32>, &str, Option<Passes>),
    seconds: &mut Seconds,
    li: impl Fn(&sl_geometry::Ray, &mut sl_geometry::sampling::RandomStream, &mut RayCounts) -> V + Sync,
) -> Result<CameraRays, RenderError> {
    let (w, h) = (cfg.image.width, cfg.image.height);
    let tile_rows = rows.end.div_ceil(crate::film::TILE) - rows.start / crate::film::TILE;
    let t_render = Instant::now();
    let primary = camera.primary_rays(w, h);
    let sample = |film, rng: &mut _, counts: &mut _| li(&primary.generate(film), rng, counts);
    let r = pool.install(|| match progressive {
        Some((p, setup)) => {
            crate::progressive::render(p, setup, |film, rng, counts| sample(film, rng, counts).beauty())
                .map(|o| (o.film, o.stats, o.nonfinite, Some(o.passes), Vec::new()))
        }
        None => {
            let bar = crate::progress::stage(label, "tiles", (w.div_ceil(crate::film::TILE) * tile_rows) as u64);
            let spp = cfg.image.spp;
            let (sums, counts, nonfinite) = render_rows(w, h, rows, spp, pixel_streams(cfg), sample, &|| bar.advance());
            bar.finish();
            let passes = V::pass_images(&sums, spp as f64, &cfg.output.passes);
            Ok((sums.beauty::<V>(spp as f64), counts, nonfinite, None, passes))
        }
    });
    seconds.render = t_render.elapsed().as_secs_f64();
    r
}

/// The camera samples' random streams: the config's seed and sampler.
fn pixel_streams(cfg: &Config) -> crate::film::PixelStreams {
    crate::film::PixelStreams {
        seed: cfg.seed,
        sampler: cfg.image.sampler,
    }
}

/// A progressive render's settings and setup.
type Passes<'a> = (&'a crate::progressive::Progressive, &'a crate::progressive::PassSetup);
/// Pass 2's film, ray counts, non-finite samples and progressive passes.
type CameraRays = (Film, RayCounts, u64, Option<(u32, u32)>, Vec<PassImage>);

/// The worker pool: `threads` workers, or one per core for 0.
pub(crate) fn thread_pool(threads: usize) -> Result<rayon::ThreadPool, RenderError> {
    let threads = if threads == 0 {
        std::thread::available_parallelism().map_or(1, |n| n.get())
    } else {
        threads
    };
    rayon::ThreadPoolBuilder::new()
        .num_threads(threads)
        .build()
        .map_err(|source| RenderError::Threads { threads, source })
}

/// One render: a config, a reference that overrides `[reference] exr`, and
/// the tile of the image to render (the whole image when `None`).
pub struct Job<'a> {
    /// The config.
    pub loaded: &'a LoadedConfig,
    /// Overrides `[reference] exr`.
    pub reference: Option<&'a Path>,
    /// Render only this tile (`render --tile I/N`).
    pub tile: Option<Tile>,
    /// The progress bar's label.
    pub label: &'a str,
    /// Render progressive passes (`render --time/--passes/--resume`); a
    /// config's `[image] time` asks for them too.
    pub progressive: Option<&'a crate::progressive::Progressive>,
}

/// Renders one loaded config: returns the image and the report, and writes
/// the outputs the config names. `reference` overrides `[reference] exr`.
pub fn render(loaded: &LoadedConfig, reference: Option<&Path>) -> Result<RenderOutcome, RenderError> {
    let job = Job {
        loaded,
        reference,
        tile: None,
        label: "render",
        progressive: None,
    };
    render_job(&mut Stages::default(), &job)
}

/// Renders `job`, taking the scene and pass 1 from `stages` when an earlier
/// job left them there (and leaving its own there for later jobs).
pub fn render_job(stages: &mut Stages, job: &Job) -> Result<RenderOutcome, RenderError> {
    let t_total = Instant::now();
    let cfg = &job.loaded.config;
    let pool = thread_pool(cfg.threads)?;
    // A bad reference or tile fails before any work. A tile has no error
    // metrics: compare the assembled image.
    let reference = match job.tile {
        Some(tile) => {
            tile.check(cfg)?;
            if job.reference.is_some() || cfg.reference.exr.is_some() {
                crate::progress::warn(crate::progress::Warning::TileHasNoMetrics);
            }
            None
        }
        None => job_reference(cfg, job.reference)?,
    };
    let (scene, loaded_now) = one_step_stage("scene", || stages.scene(cfg, &pool))?;
    let load_seconds = if loaded_now { scene.load_seconds } else { 0.0 };
    let timing = (load_seconds, t_total);
    render_scene(job, &scene.scene, Some(scene.digest), reference, &pool, stages, timing)
}

/// The reference image of a job (`reference`, else `[reference] exr`),
/// checked against the render's size.
fn job_reference(cfg: &Config, reference: Option<&Path>) -> Result<Option<(Film, std::path::PathBuf)>, RenderError> {
    let Some(p) = reference.map(Path::to_path_buf).or_else(|| cfg.reference.exr.clone()) else {
        return Ok(None);
    };
    Ok(Some((read_reference(&p, cfg.image.width, cfg.image.height)?, p)))
}

/// Reads a reference EXR for a render of `width × height`: the error names
/// the file and the fix (missing file, non-finite pixels, another size).
pub fn read_reference(path: &Path, width: u32, height: u32) -> Result<Film, RenderError> {
    let r = read_exr(path)?;
    if (r.width, r.height) != (width, height) {
        return Err(RenderError::file(
            path,
            format!(
                "the reference is {}×{} but the render is {width}×{height}. Render at the reference's size \
                 (--set image.width=… --set image.height=…) or give a reference of this size.",
                r.width, r.height,
            ),
        ));
    }
    Ok(r)
}

/// Renders a config with a scene loaded once and reused (convergence
/// sweeps render one scene many times; its load time is not in the
/// report's `seconds`). `reference` is an already read image and its path.
pub fn render_prepared(
    loaded: &LoadedConfig,
    scene: &mut Scene,
    reference: Option<(&Film, &Path)>,
) -> Result<RenderOutcome, RenderError> {
    let pool = thread_pool(loaded.config.threads)?;
    prepare_scene(scene, &loaded.config)?;
    let job = Job {
        loaded,
        reference: None,
        tile: None,
        label: "render",
        progressive: None,
    };
    let reference = reference.map(|(f, p)| (f.clone(), p.to_path_buf()));
    let timing = (0.0, Instant::now());
    render_scene(&job, scene, None, reference, &pool, &mut Stages::default(), timing)
}

/// `secondlight photons CONFIG --out FILE`: traces pass 1 of a config and
/// writes it to a photon file for `photons.load`; returns a summary line.
pub fn write_photon_file(loaded: &LoadedConfig, out: &Path) -> Result<String, RenderError> {
    let cfg = &loaded.config;
    if cfg.integrator.method == Method::Path {
        return Err(RenderError::Config {
            file: Some(loaded.path.clone()),
            key: Some("integrator.method".into()),
            message: format!(
                "{}: integrator.method = \"path\" traces no photons; use a photon-mapping config",
                loaded.path.display()
            ),
        });
    }
    let pool = thread_pool(cfg.threads)?;
    let t = Instant::now();
    let (scene, _) = Stages::default().scene(cfg, &pool)?;
    let pass1 = pool.install(|| photon_pass(cfg, &scene.scene))?;
    let key = crate::stages::Pass1Key::of(cfg, scene.digest);
    let bytes = crate::photon_file::write(out, &key, &pass1)?;
    Ok(format!(
        "wrote {} ({:.1} MB) in {:.2} s",
        out.display(),
        bytes as f64 / 1e6,
        t.elapsed().as_secs_f64()
    ))
}

/// `secondlight cache CONFIG --out FILE`: builds the irradiance cache of a
/// `gather.mode = "cache"` config over the whole image (pass 1 traced, or
/// read from `photons.load`) and writes it to a cache file for
/// `irradiance_cache.load`; returns a summary line.
pub fn write_cache_file(loaded: &LoadedConfig, out: &Path) -> Result<String, RenderError> {
    let mut cfg = loaded.config.clone();
    if cfg.integrator.method != Method::Photon || cfg.gather.mode != GatherMode::Cache {
        return Err(RenderError::config(
            &loaded.path,
            format!(
                "{}: `secondlight cache` builds the irradiance cache of gather.mode = \"cache\", but this config has \
             integrator.method = \"{}\", gather.mode = \"{}\". Use a cache config, or add --set gather.mode=cache",
                loaded.path.display(),
                if cfg.integrator.method == Method::Path {
                    "path"
                } else {
                    "photon"
                },
                cfg.gather.mode.name()
            ),
        ));
    }
    cfg.irradiance_cache.load = None; // built here, never read
    let pool = thread_pool(cfg.threads)?;
    let t = Instant::now();
    let mut stages = Stages::default();
    let (scene, _) = stages.scene(&cfg, &pool)?;
    let mut report = ReportParts::default();
    let pass1 = shared_pass1(
        &mut stages,
        &cfg,
        (&scene.scene, Some(scene.digest)),
        &pool,
        &mut report,
    )?;
    crate::interrupt::check()?;
    let camera = job_camera(&scene.scene, &cfg);
    let table = pool.install(|| learn_visibility(&cfg, (&scene.scene, &camera), &pass1.pass, &mut report));
    let maps = photon_maps(&cfg, &pass1.pass, table.as_ref());
    let view = CacheView {
        cfg: &cfg,
        digest: Some(scene.digest),
        scene: &scene.scene,
        camera: &camera,
        maps: &maps,
    };
    let shared = irradiance_cache_pass((&pool, &mut stages), &view, &mut report)?.ok_or_else(|| {
        RenderError::invalid(format!(
            "{}: the scene has no global photon map (no indirect light): there is no irradiance cache to write",
            loaded.path.display()
        ))
    })?;
    // An interrupted build is incomplete: write nothing.
    crate::interrupt::check()?;
    let key = crate::stages::CacheKey::of(&cfg, scene.digest, &camera);
    let bytes = crate::cache_file::write(out, &key, &shared)?;
    let cache_seconds = report.seconds.cache.unwrap_or(0.0);
    Ok(format!(
        "wrote {} ({} records, {:.2} MB) in {:.2} s (cache {:.2} s)",
        out.display(),
        shared.cache.len(),
        bytes as f64 / 1e6,
        t.elapsed().as_secs_f64(),
        cache_seconds
    ))
}

/// Renders an already loaded scene with a config (the config's `scene`
/// path is not read): for tests and tools that build scenes in code.
pub fn render_loaded_scene(loaded: &LoadedConfig, mut scene: Scene) -> Result<RenderOutcome, RenderError> {
    let cfg = &loaded.config;
    let pool = thread_pool(cfg.threads)?;
    prepare_scene(&mut scene, cfg)?;
    let job = Job {
        loaded,
        reference: None,
        tile: None,
        label: "render",
        progressive: None,
    };
    let timing = (0.0, Instant::now());
    render_scene(&job, &scene, None, None, &pool, &mut Stages::default(), timing)
}

/// The report's plan, counts and seconds, as a render's stages add to them.
#[derive(Default)]
struct ReportParts {
    plan: Vec<PlanItem>,
    counts: Counts,
    seconds: Seconds,
    /// Where pass 1 came from (`None`: no photons, the path tracer).
    pass1: Option<Pass1Source>,
}

/// Runs `work` as a progress stage of one step named `what` (so a log
/// shows where a render is between the tile stages).
fn one_step_stage<T>(what: &str, work: impl FnOnce() -> Result<T, RenderError>) -> Result<T, RenderError> {
    let stage = crate::progress::stage(what, "step", 1);
    let result = work();
    if result.is_ok() {
        stage.advance();
    }
    stage.finish();
    result
}

/// Pass 1 of `cfg` from `stages` (traced, reused or read from a file),
/// with its plan items, counts and seconds added to the report's.
fn shared_pass1(
    stages: &mut Stages,
    cfg: &Config,
    (scene, digest): (&Scene, Option<u64>),
    pool: &rayon::ThreadPool,
    report: &mut ReportParts,
) -> Result<Arc<Pass1>, RenderError> {
    let ReportParts {
        plan,
        counts,
        seconds,
        pass1: pass1_source,
    } = report;
    let t = Instant::now();
    let (pass1, source) = one_step_stage("pass 1", || {
        stages.pass1(cfg, digest, || pool.install(|| photon_pass(cfg, scene)))
    })?;
    plan.extend(pass1.plan.iter().cloned());
    counts.pass1 = Some(pass1.counts.clone());
    if source == Pass1Source::Traced {
        seconds.pass1 = Some(pass1.seconds);
    } else {
        seconds.pass1 = Some(Pass1Seconds::default());
        seconds.pass1_load = Some(t.elapsed().as_secs_f64());
    }
    plan.push(PlanItem {
        part: PlanPart::Pass1,
        built: source == Pass1Source::Traced,
        reason: match &source {
            Pass1Source::Traced => "traced by this render".into(),
            Pass1Source::Reused => "reused: an earlier job of the batch has the same scene and pass-1 settings".into(),
            Pass1Source::Loaded(f) => format!("read from {} (photons.load)", f.display()),
        },
    });
    *pass1_source = Some(source);
    Ok(pass1)
}

fn render_scene(
    job: &Job,
    scene: &Scene,
    digest: Option<u64>,
    reference: Option<(Film, std::path::PathBuf)>,
    pool: &rayon::ThreadPool,
    stages: &mut Stages,
    (load_seconds, t_total): (f64, Instant),
) -> Result<RenderOutcome, RenderError> {
    let (loaded, cfg) = (job.loaded, &job.loaded.config);
    let threads = pool.current_num_threads();
    let (reference_film, reference_path) = match reference {
        Some((f, p)) => (Some(f), Some(p)),
        None => (None, None),
    };
    let rows = match job.tile {
        Some(tile) => tile.rows(cfg.image.height)?,
        None => 0..cfg.image.height,
    };
    let camera = job_camera(scene, cfg);
    let progressive = crate::progressive::Progressive::of_job(job.progressive, cfg.image.time);
    let setup = progressive.as_ref().map(|_| crate::progressive::PassSetup {
        size: (cfg.image.width, cfg.image.height),
        rows: rows.clone(),
        spp: cfg.image.spp,
        streams: pixel_streams(cfg),
        identity: crate::tiles::render_identity(cfg, digest.unwrap_or(0)),
        started: t_total,
        label: job.label.to_owned(),
    });
    let view = (
        &camera,
        rows.clone(),
        job.label,
        progressive.as_ref().zip(setup.as_ref()),
    );
    let mut report = ReportParts::default();
    report.plan.push(PlanItem {
        part: PlanPart::TextureDecoding,
        built: !scene.textures.is_empty(),
        reason: format!(
            "{} texture(s) decoded: only those a drawn material uses",
            scene.textures.len()
        ),
    });
    if scene.lights.is_empty() {
        crate::progress::warn(crate::progress::Warning::NoLights {
            scene: cfg.scene.clone(),
        });
    }
    let (w, h, spp) = (cfg.image.width, cfg.image.height, cfg.image.spp);
    report.seconds.load = load_seconds;

    if progressive.is_some() && !cfg.output.passes.is_empty() {
        return Err(RenderError::Config {
            file: Some(loaded.path.clone()),
            key: Some("output.passes".into()),
            message: "output.passes: the method's passes are written for one-shot renders only; a progressive \
                      render (--time, --passes, [image] time) keeps the beauty image's sums alone. Remove them \
                      with --set output.passes=[]"
                .into(),
        });
    }
    let (film, rays, nonfinite, passes, pass_images): CameraRays = match cfg.integrator.method {
        Method::Path => {
            report.plan.push(PlanItem {
                part: PlanPart::PathTracer,
                built: true,
                reason: "integrator.method = \"path\"".into(),
            });
            for part in [
                PlanPart::GlobalMap,
                PlanPart::CausticMap,
                PlanPart::Split,
                PlanPart::FinalGather,
            ] {
                report.plan.push(PlanItem {
                    part,
                    built: false,
                    reason: "the path tracer needs no photons".into(),
                });
            }
            let tracer = PathTracer {
                max_depth: cfg.integrator.max_depth,
            };
            render_camera_rays(pool, cfg, view, &mut report.seconds, |ray, rng, counts| {
                tracer.li(scene, ray, rng, counts)
            })?
        }
        Method::Photon => {
            let shared = shared_pass1(stages, cfg, (scene, digest), pool, &mut report)?;
            let pass1 = &shared.pass;
            crate::interrupt::check()?;
            let table = pool.install(|| learn_visibility(cfg, (scene, &camera), pass1, &mut report));
            let maps = photon_maps(cfg, pass1, table.as_ref());
            let mut integrator = FinalGather {
                max_depth: cfg.integrator.max_depth,
                gather_rays: (cfg.gather.stratified / spp).max(1),
                explicit_rays: 1,
                secondary_within: cfg.gather.secondary_within,
            };
            let explicit =
                pool.install(|| explicit_per_sample(cfg, (scene, &camera), (&integrator, &maps), &mut report));
            integrator.explicit_rays = explicit.rays;
            gather_plan(cfg, pass1, &explicit, &mut report.plan);
            let cache_view = CacheView {
                cfg,
                digest,
                scene,
                camera: &camera,
                maps: &maps,
            };
            let cache = irradiance_cache_pass((pool, stages), &cache_view, &mut report)?;
            let li = |ray: &sl_geometry::Ray, rng: &mut _, counts: &mut _| {
                GATHER_SCRATCH.with_borrow_mut(|scratch| {
                    let mut state = SampleState { rng, counts, scratch };
                    integrator.li_cached(scene, &maps, cache.as_ref().map(|c| &c.cache), ray, &mut state)
                })
            };
            // Only with passes asked for does the film sum them (4× the memory).
            let mut r = if cfg.output.passes.is_empty() {
                render_camera_rays(pool, cfg, view, &mut report.seconds, |ray, rng, counts| {
                    li(ray, rng, counts).total
                })?
            } else {
                render_camera_rays(pool, cfg, view, &mut report.seconds, li)?
            };
            let cache_rays = cache.as_ref().map(|c| c.stats.rays);
            crate::interrupt::check()?;
            count_estimated_records(pass1, &mut report.counts);
            if let Some(c) = &cache_rays {
                let gathered = c.gather + c.explicit + r.1.gather + r.1.explicit;
                let pixels = cfg.image.width as f64 * rows.len() as f64;
                if let Some(ic) = report.counts.irradiance_cache.as_mut() {
                    ic.lookups = Some(r.1.cache_lookups);
                    ic.fallbacks = Some(r.1.cache_fallbacks);
                    ic.gather_rays_per_pixel = Some(gathered as f64 / pixels);
                }
                r.1.add(c);
            }
            if let (Some(path), Some(h), Some(global), None) =
                (&cfg.split.debug_image, &pass1.high, &pass1.irradiance, job.tile)
            {
                let photons = &global.map().photons[..];
                crate::debug_image::write_high_photons(path, &r.0, scene, (&h.split.high, photons))?;
            }
            r
        }
    };

    // An interrupted render's film is incomplete: write nothing.
    crate::interrupt::check()?;
    let error = reference_film.as_ref().map(|r| image_error(&film, r));
    let t_out = Instant::now();
    let mut report_path = cfg.output.report.clone();
    match (job.tile, &cfg.output.exr) {
        (Some(tile), Some(p)) => {
            let mut identity = crate::tiles::render_identity(cfg, digest.unwrap_or(0));
            if let Some((n, _)) = passes {
                // Tiles of one frame must have the same samples.
                identity += &format!(" {n} passes");
            }
            crate::tiles::write_tile_exr(&tile.path(p), &film, tile, (cfg.image.height, rows.start), &identity)?;
            report_path = report_path.map(|r| tile.path(&r));
        }
        (Some(_), None) => {}
        (None, _) => {
            let pass = crate::aovs::AovPass {
                scene,
                camera: &camera,
                size: (w, h),
                rows: rows.clone(),
                spp,
                seed: cfg.seed,
                max_depth: cfg.integrator.max_depth,
            };
            write_frame(cfg, (&film, &pass_images), &pass, pool)?;
        }
    }
    report.seconds.output = t_out.elapsed().as_secs_f64();
    report.seconds.total = t_total.elapsed().as_secs_f64();
    let counts = &mut report.counts;
    (counts.triangles, counts.lights) = (scene.summary().triangles, scene.lights.len());
    (counts.rays, counts.nonfinite_samples) = (RayReport::from(&rays), nonfinite);
    counts.passes = passes.map(|(total, resumed)| PassCounts {
        total,
        resumed,
        spp_total: total as u64 * spp as u64,
    });
    let pass1_source = report.pass1.take();
    let report = Report {
        config: loaded.path.clone(),
        scene: cfg.scene.clone(),
        method: cfg.integrator.method,
        image: ImageReport {
            width: w,
            height: h,
            spp,
        },
        seed: cfg.seed,
        threads: Some(threads),
        seconds: report.seconds,
        plan: report.plan,
        counts: report.counts,
        notes: scene.notes.clone(),
        error: error.as_ref().map(|e| ErrorReport::of(e, reference_path)),
        tile: job.tile.map(|tile| TileReport {
            index: tile.index,
            count: tile.count,
            rows: [rows.start, rows.end],
        }),
        tiles: None,
    };
    if let Some(p) = &report_path {
        write_json(p, &report)?;
    }
    Ok(RenderOutcome {
        film,
        report,
        error,
        pass1: pass1_source,
    })
}
