//! The render pipeline: load the scene, decide the plan, run the
//! integrator over the film, compare with a reference, write outputs and
//! the report.

use crate::config::{AutoLength, Config};
use crate::config::{LoadedConfig, Method};
use crate::film::{Film, render_rows};
use crate::metrics::{ImageError, image_error};
use crate::output::{read_exr, write_exr, write_json, write_png};
use crate::stages::{CacheSource, Pass1, Pass1Source, Stages, job_camera, prepare_scene};
use crate::tiles::Tile;
use glam::Vec3;
use serde_json::json;
use sl_gather::{
    ExplicitTarget, FinalGather, GatherScratch, HighEnergy, PathTracer, PhotonMaps, RayCounts, VoxelSelection,
};
use sl_photon::{
    Estimate, MapKind, PhotonMap, PrecomputedIrradiance, TraceSettings, has_specular_paths, photon_depth_budget,
    trace_photons,
};
use sl_scene::{Camera, ImportOptions, Scene, load_gltf};
use sl_split::{EmaxRule, Split, SplitSettings, split_photons};
use std::path::Path;
use std::sync::Arc;
use std::time::Instant;

/// One part of the pipeline, built or left out, and why (the report's `plan`).
#[derive(Clone, Debug, serde::Serialize)]
pub struct PlanItem {
    /// What the part is.
    pub part: &'static str,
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
    pub report: serde_json::Value,
    /// Error against the reference, when one was given.
    pub error: Option<ImageError>,
}

thread_local! {
    /// Per-worker scratch buffers of the final gather (reused across pixels).
    static GATHER_SCRATCH: std::cell::RefCell<GatherScratch> = std::cell::RefCell::new(GatherScratch::default());
}

/// What pass 1 built for the final gather (plain data: a photon file holds
/// it, see `photon_file`).
pub(crate) struct PhotonPass {
    /// Precomputed irradiance of the global map (with the split's classes
    /// of its photons when the split is on).
    pub(crate) irradiance: Option<PrecomputedIrradiance>,
    pub(crate) caustic: Option<PhotonMap>,
    pub(crate) estimate: Estimate,
    pub(crate) high: Option<HighPass>,
}

/// The split's high-energy part.
pub(crate) struct HighPass {
    pub(crate) split: Split,
}

/// Automatic estimate radius: twice the radius that holds `k` photons
/// around a typical stored photon (measured in the map, so unlit geometry
/// does not inflate it), capped at a tenth of the scene's size (sparse
/// scenes must not blur across rooms).
fn auto_radius(typical: f32, scene: &Scene) -> f32 {
    let r = 2.0 * typical;
    let cap = 0.1 * scene.radius();
    if r > 0.0 { r.min(cap) } else { cap }
}

/// Pass 1 of photon mapping: the plan's photon parts, built or left out,
/// with their plan items, counts and seconds.
fn photon_pass(cfg: &Config, scene: &Scene) -> Pass1 {
    let mut plan = Vec::new();
    let mut seconds = serde_json::Map::new();
    let mut counts = serde_json::Map::new();
    plan.push(PlanItem {
        part: "path tracer",
        built: false,
        reason: "integrator.method = \"photon\"".into(),
    });
    let depth = cfg.integrator.max_depth;
    let has_lights = scene.light_sampler.sample(0.5).is_some();
    let global_why_not = if depth < 2 {
        Some(format!("integrator.max_depth = {depth} allows no indirect bounce"))
    } else if !has_lights {
        Some("the scene has no lights".into())
    } else if cfg.photons.global == 0 {
        Some("photons.global = 0".into())
    } else {
        None
    };
    let t = Instant::now();
    let global = global_why_not.is_none().then(|| {
        let traced = trace_photons(
            scene,
            &TraceSettings {
                emitted: cfg.photons.global,
                seed: cfg.photons.seed.unwrap_or(cfg.seed),
                // Paths of at most max_depth bounces, as the path tracer's.
                max_depth: photon_depth_budget(MapKind::Global, depth).unwrap_or(0),
                kind: MapKind::Global,
            },
        );
        PhotonMap::new(traced.photons, traced.emitted)
    });
    let stored = global.as_ref().map_or(0, |m| m.len());
    let typical = global
        .as_ref()
        .map_or(0.0, |m| m.typical_radius(cfg.photons.k as usize));
    let max_radius = match cfg.photons.radius {
        AutoLength::Metres(m) => m as f32,
        _ => auto_radius(typical, scene),
    };
    let estimate = Estimate {
        k: cfg.photons.k as usize,
        max_radius,
    };
    let caustic_why_not = if depth < 2 {
        Some(format!("integrator.max_depth = {depth} allows no caustic bounce"))
    } else if !has_specular_paths(scene) {
        Some("no light can reach a specular surface: the scene has no mirror or glass".into())
    } else if cfg.photons.caustic == 0 {
        Some("photons.caustic = 0".into())
    } else {
        None
    };
    let caustic = caustic_why_not.is_none().then(|| {
        let traced = trace_photons(
            scene,
            &TraceSettings {
                emitted: cfg.photons.caustic,
                seed: cfg.photons.seed.unwrap_or(cfg.seed),
                max_depth: photon_depth_budget(MapKind::Caustic, depth).unwrap_or(0),
                kind: MapKind::Caustic,
            },
        );
        PhotonMap::new(traced.photons, traced.emitted)
    });
    seconds.insert("photons".into(), json!(t.elapsed().as_secs_f64()));

    // The split (paper §3): low and high maps from the global photons.
    let t = Instant::now();
    let area = scene.mesh().total_area();
    let mut split_note = if cfg.split.enabled {
        None
    } else {
        Some("split.enabled = false: traditional photon mapping".to_owned())
    };
    let mut high = None;
    if let (Some(map), true) = (&global, cfg.split.enabled) {
        let edge = match cfg.split.voxel_size {
            AutoLength::Metres(m) => m as f32,
            // The voxel edge 2r, r the radius holding k photons (eq. 1's A = π r²).
            _ => 2.0 * typical,
        };
        let settings = SplitSettings {
            voxel_edge: edge.max(1e-6 * scene.radius()),
            pilot_fraction: cfg.split.pilot_fraction,
            emax: match cfg.split.emax {
                Some(e) => EmaxRule::Absolute(e),
                None => EmaxRule::Factor(cfg.split.emax_factor),
            },
        };
        let split = split_photons(&map.photons, map.emitted, area, &settings);
        counts.insert(
            "split".into(),
            json!({
                "voxel_size": settings.voxel_edge,
                "eavg": split.eavg,
                "emax": split.emax,
                "threshold_flux": split.threshold,
                "cmax": if split.cmax.is_finite() { json!(split.cmax) } else { json!("inf") },
                "high_voxels": split.voxels.len(),
                "high_photons": split.high.len(),
                "low_photons": split.low_count(),
            }),
        );
        if split.voxels.is_empty() {
            split_note = Some(format!(
                "no voxel exceeds its threshold (Emax = {:.4} W/m², {:.1} photons per voxel): traditional photon mapping",
                split.emax, split.cmax
            ));
        } else {
            split_note = Some(format!(
                "{} high-energy voxels of {:.4} m hold {} of {} photons (Emax = {:.4} W/m², cmax = {:.1})",
                split.voxels.len(),
                settings.voxel_edge,
                split.high.len(),
                map.len(),
                split.emax,
                split.cmax
            ));
            high = Some(HighPass { split });
        }
    }
    seconds.insert("split".into(), json!(t.elapsed().as_secs_f64()));
    let t = Instant::now();
    let global_built = global.is_some();
    let every = cfg.photons.precompute_every as usize;
    let irradiance = global.map(|m| {
        // One estimate over all photons: the split's parts share their
        // neighbours (see `sl_photon::Part`).
        let classes = high.as_ref().map_or_else(Vec::new, |h| h.split.is_high.clone());
        PrecomputedIrradiance::build_split(m, classes, every, &estimate)
    });
    seconds.insert("precompute".into(), json!(t.elapsed().as_secs_f64()));

    plan.push(PlanItem {
        part: "global photon map",
        built: global_built,
        reason: global_why_not
            .clone()
            .unwrap_or_else(|| format!("{} photons emitted, {stored} stored", cfg.photons.global)),
    });
    plan.push(PlanItem {
        part: "precomputed irradiance",
        built: irradiance.is_some(),
        reason: match &irradiance {
            Some(p) => format!(
                "{} records, at every {}th global photon",
                p.len(),
                cfg.photons.precompute_every
            ),
            None => "no global photon map".into(),
        },
    });
    plan.push(PlanItem {
        part: "caustic photon map",
        built: caustic.is_some(),
        reason: caustic_why_not.unwrap_or_else(|| {
            format!(
                "{} photons emitted, {} stored",
                cfg.photons.caustic,
                caustic.as_ref().map_or(0, |c| c.len())
            )
        }),
    });
    plan.push(PlanItem {
        part: "low/high-energy split",
        built: high.is_some(),
        reason: split_note.unwrap_or_else(|| "no global photon map".into()),
    });
    counts.insert(
        "photons".into(),
        json!({
            "global": { "emitted": if global_built { cfg.photons.global } else { 0 }, "stored": stored },
            "caustic": { "emitted": if caustic.is_some() { cfg.photons.caustic } else { 0 }, "stored": caustic.as_ref().map_or(0, |c| c.len()) },
            "k": estimate.k,
            "max_radius": estimate.max_radius,
            "precomputed_records": irradiance.as_ref().map_or(0, |p| p.len()),
        }),
    );
    Pass1 {
        pass: PhotonPass {
            irradiance,
            caustic,
            estimate,
            high,
        },
        plan,
        counts,
        seconds,
    }
}

/// The plan items of pass 2's gathering over `pass`.
fn gather_plan(cfg: &Config, pass: &PhotonPass, plan: &mut Vec<PlanItem>) {
    let (high, irradiance) = (&pass.high, &pass.irradiance);
    plan.push(PlanItem {
        part: "explicit sampling of high-energy voxels",
        built: high.is_some(),
        reason: if high.is_some() {
            format!(
                "{} rays per pixel, selection \"{}\", target \"{}\"",
                cfg.image.spp * (cfg.gather.explicit / cfg.image.spp).max(1),
                cfg.gather.selection,
                cfg.gather.target
            )
        } else {
            "no high-energy voxels".into()
        },
    });
    plan.push(PlanItem {
        part: "final gather",
        built: irradiance.is_some(),
        reason: match &irradiance {
            Some(_) => format!(
                "{} stratified rays per pixel ({} per camera sample)",
                cfg.image.spp * (cfg.gather.stratified / cfg.image.spp).max(1),
                (cfg.gather.stratified / cfg.image.spp).max(1)
            ),
            None => "no global photon map: no indirect light".into(),
        },
    });
}

/// The irradiance cache, when `gather.mode = "cache"` and there is
/// indirect light to cache: its records, placed over the whole image.
/// Shared through `stages` (a batch) when the scene came from a file
/// (`digest`): keyed by pass 1 and everything the records depend on.
#[allow(clippy::too_many_arguments)]
fn irradiance_cache_pass(
    pool: &rayon::ThreadPool,
    stages: &mut Stages,
    (cfg, digest): (&Config, Option<u64>),
    scene: &Scene,
    camera: &Camera,
    maps: &PhotonMaps,
    plan: &mut Vec<PlanItem>,
    seconds: &mut serde_json::Map<String, serde_json::Value>,
    counts: &mut serde_json::Map<String, serde_json::Value>,
) -> Result<Option<Arc<crate::stages::SharedCache>>, String> {
    let why_not = if cfg.gather.mode != "cache" {
        Some("gather.mode = \"final\": gathered at every pixel".to_owned())
    } else if maps.global.is_none() {
        Some("no global photon map: no indirect light to cache".to_owned())
    } else {
        None
    };
    if let Some(reason) = why_not {
        plan.push(PlanItem {
            part: "irradiance cache",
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
            crate::cache_pass::build_cache(scene, camera, maps, &record_gather, settings, w, h, cfg.seed, &|| {
                bar.advance()
            })
        });
        crate::stages::SharedCache { cache, stats }
    })?;
    bar.finish();
    let built = source == CacheSource::Built;
    seconds.insert(
        "cache".into(),
        json!(if built { t.elapsed().as_secs_f64() } else { 0.0 }),
    );
    if let CacheSource::Loaded(_) = source {
        seconds.insert("cache_load".into(), json!(t.elapsed().as_secs_f64()));
    }
    let (cache, stats) = (&shared.cache, &shared.stats);
    plan.push(PlanItem {
        part: "irradiance cache",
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
    counts.insert(
        "irradiance_cache".into(),
        json!({
            "records": cache.len(),
            "records_per_pass": stats.records_per_pass,
            "record_rays": stats.rays.gather + stats.rays.explicit,
        }),
    );
    Ok(Some(shared))
}

/// The photon maps pass 2 reads, from pass 1 and `cfg`'s gather settings.
fn photon_maps<'a>(cfg: &Config, pass1: &'a PhotonPass) -> PhotonMaps<'a> {
    PhotonMaps {
        global: pass1.irradiance.as_ref(),
        caustic: pass1.caustic.as_ref().map(|m| (m, pass1.estimate)),
        high: pass1
            .high
            .as_ref()
            .zip(pass1.irradiance.as_ref())
            .map(|(h, irradiance)| HighEnergy {
                split: &h.split,
                irradiance,
                selection: match cfg.gather.selection.as_str() {
                    "count" => VoxelSelection::Count,
                    "fixed" => VoxelSelection::Fixed,
                    _ => VoxelSelection::Contribution,
                },
                target: if cfg.gather.target == "voxel" {
                    ExplicitTarget::VoxelPoint
                } else {
                    ExplicitTarget::Photon
                },
                near_distance: 2.0 * h.split.grid.map_or(0.0, |g| g.edge),
            }),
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

/// Loads a scene file (.gltf/.glb) for an image of `width × height`.
pub fn load_scene(path: &Path, width: u32, height: u32) -> Result<Scene, String> {
    let ext = path
        .extension()
        .and_then(|e| e.to_str())
        .unwrap_or("")
        .to_ascii_lowercase();
    if ext != "gltf" && ext != "glb" {
        return Err(format!(
            "{}: the scene must be a glTF 2.0 file (.gltf or .glb); this one has extension \"{ext}\"",
            path.display()
        ));
    }
    let options = ImportOptions {
        aspect: width as f32 / height as f32,
    };
    load_gltf(path, &options).map_err(|e| e.to_string())
}

/// Pass 2: `li` along every camera ray of the film's pixel rows `rows`
/// (the whole image, or a tile's band), tile by tile on `pool`, with a
/// progress bar labelled `label`; records the stage's seconds.
/// With `progressive`, renders passes until its budget instead (and
/// returns the passes: in all, and resumed from a checkpoint).
fn render_camera_rays(
    pool: &rayon::ThreadPool,
    cfg: &Config,
    (camera, rows, label, progressive): (&Camera, std::ops::Range<u32>, &str, Option<Passes>),
    seconds: &mut serde_json::Map<String, serde_json::Value>,
    li: impl Fn(&sl_geometry::Ray, &mut sl_geometry::sampling::RandomStream, &mut RayCounts) -> Vec3 + Sync,
) -> Result<CameraRays, String> {
    let (w, h) = (cfg.image.width, cfg.image.height);
    let tile_rows = rows.end.div_ceil(crate::film::TILE) - rows.start / crate::film::TILE;
    let bar = crate::progress::stage(label, "tiles", (w.div_ceil(crate::film::TILE) * tile_rows) as u64);
    let t_render = Instant::now();
    let sample = |film, rng: &mut _, counts: &mut _| li(&camera.generate_ray(film, w, h), rng, counts);
    let r = pool.install(|| match progressive {
        Some((p, setup)) => {
            crate::progressive::render(p, setup, sample).map(|o| (o.film, o.stats, o.nonfinite, Some(o.passes)))
        }
        None => {
            let (film, counts, nonfinite) = render_rows(w, h, rows, cfg.image.spp, cfg.seed, sample, &|| bar.advance());
            Ok((film, counts, nonfinite, None))
        }
    });
    bar.finish();
    seconds.insert("render".into(), json!(t_render.elapsed().as_secs_f64()));
    r
}

/// A progressive render's settings and setup.
type Passes<'a> = (&'a crate::progressive::Progressive, &'a crate::progressive::PassSetup);
/// Pass 2's film, ray counts, non-finite samples and progressive passes.
type CameraRays = (Film, RayCounts, u64, Option<(u32, u32)>);

/// The worker pool: `threads` workers, or one per core for 0.
pub(crate) fn thread_pool(threads: usize) -> Result<rayon::ThreadPool, String> {
    let threads = if threads == 0 {
        std::thread::available_parallelism().map_or(1, |n| n.get())
    } else {
        threads
    };
    rayon::ThreadPoolBuilder::new()
        .num_threads(threads)
        .build()
        .map_err(|e| format!("cannot start {threads} worker threads: {e}"))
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
pub fn render(loaded: &LoadedConfig, reference: Option<&Path>) -> Result<RenderOutcome, String> {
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
pub fn render_job(stages: &mut Stages, job: &Job) -> Result<RenderOutcome, String> {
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
    let (scene, loaded_now) = stages.scene(cfg, &pool)?;
    let load_seconds = if loaded_now { scene.load_seconds } else { 0.0 };
    let timing = (load_seconds, t_total);
    render_scene(job, &scene.scene, Some(scene.digest), reference, &pool, stages, timing)
}

/// The reference image of a job (`reference`, else `[reference] exr`),
/// checked against the render's size.
fn job_reference(cfg: &Config, reference: Option<&Path>) -> Result<Option<(Film, std::path::PathBuf)>, String> {
    let Some(p) = reference.map(Path::to_path_buf).or_else(|| cfg.reference.exr.clone()) else {
        return Ok(None);
    };
    Ok(Some((read_reference(&p, cfg.image.width, cfg.image.height)?, p)))
}

/// Reads a reference EXR for a render of `width × height`: the error names
/// the file and the fix (missing file, non-finite pixels, another size).
pub fn read_reference(path: &Path, width: u32, height: u32) -> Result<Film, String> {
    let r = read_exr(path)?;
    if (r.width, r.height) != (width, height) {
        return Err(format!(
            "{}: the reference is {}×{} but the render is {width}×{height}. Render at the reference's size \
             (--set image.width=… --set image.height=…) or give a reference of this size.",
            path.display(),
            r.width,
            r.height,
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
) -> Result<RenderOutcome, String> {
    let pool = thread_pool(loaded.config.threads)?;
    prepare_scene(scene, &loaded.config);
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
pub fn write_photon_file(loaded: &LoadedConfig, out: &Path) -> Result<String, String> {
    let cfg = &loaded.config;
    if cfg.integrator.method == Method::Path {
        return Err(format!(
            "{}: integrator.method = \"path\" traces no photons; use a photon-mapping config",
            loaded.path.display()
        ));
    }
    let pool = thread_pool(cfg.threads)?;
    let t = Instant::now();
    let (scene, _) = Stages::default().scene(cfg, &pool)?;
    let pass1 = pool.install(|| photon_pass(cfg, &scene.scene));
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
pub fn write_cache_file(loaded: &LoadedConfig, out: &Path) -> Result<String, String> {
    let mut cfg = loaded.config.clone();
    if cfg.integrator.method != Method::Photon || cfg.gather.mode != "cache" {
        return Err(format!(
            "{}: `secondlight cache` builds the irradiance cache of gather.mode = \"cache\", but this config has \
             integrator.method = \"{}\", gather.mode = \"{}\". Use a cache config, or add --set gather.mode=cache",
            loaded.path.display(),
            if cfg.integrator.method == Method::Path {
                "path"
            } else {
                "photon"
            },
            cfg.gather.mode
        ));
    }
    cfg.irradiance_cache.load = None; // built here, never read
    let pool = thread_pool(cfg.threads)?;
    let t = Instant::now();
    let mut stages = Stages::default();
    let (scene, _) = stages.scene(&cfg, &pool)?;
    let (mut plan, mut counts, mut seconds) = (Vec::new(), JsonMap::new(), JsonMap::new());
    let report = (&mut plan, &mut counts, &mut seconds);
    let pass1 = shared_pass1(&mut stages, &cfg, (&scene.scene, Some(scene.digest)), &pool, report)?;
    crate::interrupt::check()?;
    let camera = job_camera(&scene.scene, &cfg);
    let maps = photon_maps(&cfg, &pass1.pass);
    let shared = irradiance_cache_pass(
        &pool,
        &mut stages,
        (&cfg, Some(scene.digest)),
        &scene.scene,
        &camera,
        &maps,
        &mut plan,
        &mut seconds,
        &mut counts,
    )?
    .ok_or_else(|| {
        format!(
            "{}: the scene has no global photon map (no indirect light): there is no irradiance cache to write",
            loaded.path.display()
        )
    })?;
    // An interrupted build is incomplete: write nothing.
    crate::interrupt::check()?;
    let key = crate::stages::CacheKey::of(&cfg, scene.digest, &camera);
    let bytes = crate::cache_file::write(out, &key, &shared)?;
    let cache_seconds = seconds.get("cache").and_then(|v| v.as_f64()).unwrap_or(0.0);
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
pub fn render_loaded_scene(loaded: &LoadedConfig, mut scene: Scene) -> Result<RenderOutcome, String> {
    let cfg = &loaded.config;
    let pool = thread_pool(cfg.threads)?;
    prepare_scene(&mut scene, cfg);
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

type JsonMap = serde_json::Map<String, serde_json::Value>;

/// Pass 1 of `cfg` from `stages` (traced, reused or read from a file),
/// with its plan items, counts and seconds added to the report's.
fn shared_pass1(
    stages: &mut Stages,
    cfg: &Config,
    (scene, digest): (&Scene, Option<u64>),
    pool: &rayon::ThreadPool,
    (plan, counts, seconds): (&mut Vec<PlanItem>, &mut JsonMap, &mut JsonMap),
) -> Result<Arc<Pass1>, String> {
    let t = Instant::now();
    let (pass1, source) = stages.pass1(cfg, digest, || pool.install(|| photon_pass(cfg, scene)))?;
    plan.extend(pass1.plan.iter().cloned());
    counts.extend(pass1.counts.clone());
    if source == Pass1Source::Traced {
        seconds.extend(pass1.seconds.clone());
    } else {
        for stage in ["photons", "split", "precompute"] {
            seconds.insert(stage.into(), json!(0.0));
        }
        seconds.insert("pass1_load".into(), json!(t.elapsed().as_secs_f64()));
    }
    plan.push(PlanItem {
        part: "pass 1",
        built: source == Pass1Source::Traced,
        reason: match &source {
            Pass1Source::Traced => "traced by this render".into(),
            Pass1Source::Reused => "reused: an earlier job of the batch has the same scene and pass-1 settings".into(),
            Pass1Source::Loaded(f) => format!("read from {} (photons.load)", f.display()),
        },
    });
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
) -> Result<RenderOutcome, String> {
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
        seed: cfg.seed,
        identity: crate::tiles::render_identity(cfg, digest.unwrap_or(0)),
        started: t_total,
    });
    let view = (
        &camera,
        rows.clone(),
        job.label,
        progressive.as_ref().zip(setup.as_ref()),
    );
    let mut plan = Vec::new();
    plan.push(PlanItem {
        part: "texture decoding",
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
    let mut seconds = serde_json::Map::new();
    seconds.insert("load".into(), json!(load_seconds));
    let mut counts = serde_json::Map::new();

    let (film, rays, nonfinite, passes): CameraRays = match cfg.integrator.method {
        Method::Path => {
            plan.push(PlanItem {
                part: "path tracer",
                built: true,
                reason: "integrator.method = \"path\"".into(),
            });
            for part in [
                "global photon map",
                "caustic photon map",
                "low/high-energy split",
                "final gather",
            ] {
                plan.push(PlanItem {
                    part,
                    built: false,
                    reason: "the path tracer needs no photons".into(),
                });
            }
            let tracer = PathTracer {
                max_depth: cfg.integrator.max_depth,
            };
            render_camera_rays(pool, cfg, view, &mut seconds, |ray, rng, counts| {
                tracer.li(scene, ray, rng, counts)
            })?
        }
        Method::Photon => {
            let shared = shared_pass1(
                stages,
                cfg,
                (scene, digest),
                pool,
                (&mut plan, &mut counts, &mut seconds),
            )?;
            let pass1 = &shared.pass;
            gather_plan(cfg, pass1, &mut plan);
            crate::interrupt::check()?;
            let maps = photon_maps(cfg, pass1);
            let integrator = FinalGather {
                max_depth: cfg.integrator.max_depth,
                gather_rays: (cfg.gather.stratified / spp).max(1),
                explicit_rays: (cfg.gather.explicit / spp).max(1),
            };
            let cache = irradiance_cache_pass(
                pool,
                stages,
                (cfg, digest),
                scene,
                &camera,
                &maps,
                &mut plan,
                &mut seconds,
                &mut counts,
            )?;
            let (mut r, cache_rays) = (
                render_camera_rays(pool, cfg, view, &mut seconds, |ray, rng, counts| {
                    GATHER_SCRATCH.with_borrow_mut(|s| {
                        integrator.li_cached(scene, &maps, cache.as_ref().map(|c| &c.cache), ray, rng, counts, s)
                    })
                })?,
                cache.as_ref().map(|c| c.stats.rays),
            );
            crate::interrupt::check()?;
            if let Some(c) = &cache_rays {
                let gathered = c.gather + c.explicit + r.1.gather + r.1.explicit;
                let pixels = cfg.image.width as f64 * rows.len() as f64;
                if let Some(ic) = counts.get_mut("irradiance_cache") {
                    ic["lookups"] = json!(r.1.cache_lookups);
                    ic["fallbacks"] = json!(r.1.cache_fallbacks);
                    ic["gather_rays_per_pixel"] = json!(gathered as f64 / pixels);
                }
                r.1.add(c);
            }
            if let (Some(path), Some(h), None) = (&cfg.split.debug_image, &pass1.high, job.tile) {
                crate::debug_image::write_high_photons(path, &r.0, scene, &h.split.high)?;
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
        (None, exr) => {
            if let Some(p) = exr {
                write_exr(p, &film)?;
            }
            if let Some(p) = &cfg.output.png {
                write_png(p, &film, cfg.output.exposure)?;
            }
        }
    }
    seconds.insert("output".into(), json!(t_out.elapsed().as_secs_f64()));
    seconds.insert("total".into(), json!(t_total.elapsed().as_secs_f64()));
    let summary = scene.summary();
    counts.insert("triangles".into(), json!(summary.triangles));
    counts.insert("lights".into(), json!(scene.lights.len()));
    counts.insert(
        "rays".into(),
        json!({
            "camera": rays.camera,
            "bounce": rays.bounce,
            "shadow": rays.shadow,
            "gather": rays.gather,
            "explicit": rays.explicit,
            "explicit_missed": rays.explicit_missed,
            "total": rays.total(),
        }),
    );
    counts.insert("nonfinite_samples".into(), json!(nonfinite));
    if let Some((n, resumed)) = passes {
        counts.insert(
            "passes".into(),
            json!({ "total": n, "resumed": resumed, "spp_total": n as u64 * spp as u64 }),
        );
    }
    let mut report = json!({
        "config": loaded.path,
        "scene": cfg.scene,
        "method": cfg.integrator.method,
        "image": { "width": w, "height": h, "spp": spp },
        "seed": cfg.seed,
        "threads": threads,
        "seconds": seconds,
        "plan": plan,
        "counts": counts,
        "notes": scene.notes,
    });
    if let Some(e) = &error {
        report["error"] = json!({ "relmse": e.relmse, "rmse": e.rmse, "ssim": e.ssim, "reference": reference_path });
    }
    if let Some(tile) = job.tile {
        report["tile"] = json!({ "index": tile.index, "count": tile.count, "rows": [rows.start, rows.end] });
    }
    if let Some(p) = &report_path {
        write_json(p, &report)?;
    }
    Ok(RenderOutcome { film, report, error })
}
