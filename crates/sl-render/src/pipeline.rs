//! The render pipeline: load the scene, decide the plan, run the
//! integrator over the film, compare with a reference, write outputs and
//! the report.

use crate::config::{AutoLength, Config};
use crate::config::{LoadedConfig, Method};
use crate::film::{Film, render_tiles};
use crate::metrics::{ImageError, image_error};
use crate::output::{read_exr, write_exr, write_json, write_png};
use glam::Vec3;
use serde_json::json;
use sl_gather::{
    ExplicitTarget, FinalGather, GatherScratch, HighEnergy, PathTracer, PhotonMaps, RayCounts, VoxelSelection,
};
use sl_photon::{
    Estimate, MapKind, PhotonMap, PrecomputedIrradiance, TraceSettings, has_specular_paths, trace_photons,
};
use sl_scene::{ImportOptions, Scene, load_gltf};
use sl_split::{EmaxRule, Split, SplitSettings, split_photons};
use std::collections::HashMap;
use std::io::IsTerminal;
use std::path::Path;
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

/// What pass 1 built for the final gather.
struct PhotonPass {
    /// Precomputed irradiance of the global map, or of the low map with the split.
    irradiance: Option<PrecomputedIrradiance>,
    caustic: Option<PhotonMap>,
    estimate: Estimate,
    high: Option<HighPass>,
}

/// The split's high-energy part.
struct HighPass {
    split: Split,
    voxel_index: HashMap<sl_split::VoxelKey, u32>,
    irradiance: PrecomputedIrradiance,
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

/// Pass 1 of photon mapping: the plan's photon parts, built or left out.
fn photon_pass(
    cfg: &Config,
    scene: &Scene,
    plan: &mut Vec<PlanItem>,
    seconds: &mut serde_json::Map<String, serde_json::Value>,
    counts: &mut serde_json::Map<String, serde_json::Value>,
) -> PhotonPass {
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
                max_depth: depth,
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
                max_depth: depth,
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
    let mut global = global;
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
                "low_photons": split.low.len(),
            }),
        );
        if split.voxels.is_empty() {
            split_note = Some(format!(
                "no voxel exceeds its threshold (Emax = {:.4} W/m², {:.1} photons per voxel): traditional photon mapping",
                split.emax, split.cmax
            ));
        } else {
            let low_map = PhotonMap::new(split.low.clone(), map.emitted);
            let high_map = PhotonMap::new(split.high.clone(), map.emitted);
            let every = cfg.photons.precompute_every as usize;
            let irradiance = PrecomputedIrradiance::build(&high_map, every, &estimate);
            split_note = Some(format!(
                "{} high-energy voxels of {:.4} m hold {} of {} photons (Emax = {:.4} W/m², cmax = {:.1})",
                split.voxels.len(),
                settings.voxel_edge,
                split.high.len(),
                map.len(),
                split.emax,
                split.cmax
            ));
            high = Some(HighPass {
                voxel_index: split.voxel_index(),
                split,
                irradiance,
            });
            global = Some(low_map);
        }
    }
    seconds.insert("split".into(), json!(t.elapsed().as_secs_f64()));
    let t = Instant::now();
    let irradiance = global
        .as_ref()
        .map(|m| PrecomputedIrradiance::build(m, cfg.photons.precompute_every as usize, &estimate));
    seconds.insert("precompute".into(), json!(t.elapsed().as_secs_f64()));

    plan.push(PlanItem {
        part: "global photon map",
        built: global.is_some(),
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
    counts.insert(
        "photons".into(),
        json!({
            "global": { "emitted": if global.is_some() { cfg.photons.global } else { 0 }, "stored": stored },
            "caustic": { "emitted": if caustic.is_some() { cfg.photons.caustic } else { 0 }, "stored": caustic.as_ref().map_or(0, |c| c.len()) },
            "k": estimate.k,
            "max_radius": estimate.max_radius,
            "precomputed_records": irradiance.as_ref().map_or(0, |p| p.len()),
        }),
    );
    PhotonPass {
        irradiance,
        caustic,
        estimate,
        high,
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

/// Progress on stderr, only when stderr is a terminal.
fn progress_bar(len: u64, what: &str) -> indicatif::ProgressBar {
    if !std::io::stderr().is_terminal() {
        return indicatif::ProgressBar::hidden();
    }
    let bar = indicatif::ProgressBar::new(len);
    if let Ok(style) =
        indicatif::ProgressStyle::with_template("{msg} [{bar:40}] {pos}/{len} tiles, {elapsed} (eta {eta})")
    {
        bar.set_style(style.progress_chars("=> "));
    }
    bar.set_message(what.to_owned());
    bar
}

/// Pass 2: `li` along every camera ray of the film, tile by tile on `pool`,
/// with a progress bar; records the stage's seconds.
fn render_camera_rays(
    pool: &rayon::ThreadPool,
    cfg: &Config,
    scene: &Scene,
    seconds: &mut serde_json::Map<String, serde_json::Value>,
    li: impl Fn(&sl_geometry::Ray, &mut sl_geometry::sampling::RandomStream, &mut RayCounts) -> Vec3 + Sync,
) -> (Film, RayCounts, u64) {
    let (w, h) = (cfg.image.width, cfg.image.height);
    let tiles = (w.div_ceil(crate::film::TILE) * h.div_ceil(crate::film::TILE)) as u64;
    let bar = progress_bar(tiles, "render");
    let t_render = Instant::now();
    let r = pool.install(|| {
        render_tiles(
            w,
            h,
            cfg.image.spp,
            cfg.seed,
            |film, rng, counts| li(&scene.camera.generate_ray(film, w, h), rng, counts),
            &|| bar.inc(1),
        )
    });
    bar.finish_and_clear();
    seconds.insert("render".into(), json!(t_render.elapsed().as_secs_f64()));
    r
}

/// The worker pool: `threads` workers, or one per core for 0.
fn thread_pool(threads: usize) -> Result<rayon::ThreadPool, String> {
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

/// Renders one loaded config: returns the image and the report, and writes
/// the outputs the config names. `reference` overrides `[reference] exr`.
pub fn render(loaded: &LoadedConfig, reference: Option<&Path>) -> Result<RenderOutcome, String> {
    let t_total = Instant::now();
    let cfg = &loaded.config;
    let pool = thread_pool(cfg.threads)?;

    // Read the reference first: a bad reference fails before any work.
    let reference_path = reference.map(Path::to_path_buf).or_else(|| cfg.reference.exr.clone());
    let reference_film = match &reference_path {
        Some(p) => {
            let r = read_exr(p)?;
            if (r.width, r.height) != (cfg.image.width, cfg.image.height) {
                return Err(format!(
                    "{}: the reference is {}×{} but the render is {}×{}. Render at the reference's size \
                     (--set image.width=… --set image.height=…) or give a reference of this size.",
                    p.display(),
                    r.width,
                    r.height,
                    cfg.image.width,
                    cfg.image.height
                ));
            }
            Some(r)
        }
        None => None,
    };

    let t_load = Instant::now();
    let scene = pool.install(|| load_scene(&cfg.scene, cfg.image.width, cfg.image.height))?;
    let load_seconds = t_load.elapsed().as_secs_f64();
    render_scene(
        loaded,
        scene,
        reference_film.map(|f| (f, reference_path.unwrap_or_default())),
        &pool,
        load_seconds,
        t_total,
    )
}

/// Renders an already loaded scene with a config (the config's `scene`
/// path is not read): for tests and tools that build scenes in code.
pub fn render_loaded_scene(loaded: &LoadedConfig, scene: Scene) -> Result<RenderOutcome, String> {
    let cfg = &loaded.config;
    let pool = thread_pool(cfg.threads)?;
    render_scene(loaded, scene, None, &pool, 0.0, Instant::now())
}

fn render_scene(
    loaded: &LoadedConfig,
    mut scene: Scene,
    reference: Option<(Film, std::path::PathBuf)>,
    pool: &rayon::ThreadPool,
    load_seconds: f64,
    t_total: Instant,
) -> Result<RenderOutcome, String> {
    let cfg = &loaded.config;
    let threads = pool.current_num_threads();
    let (reference_film, reference_path) = match reference {
        Some((f, p)) => (Some(f), Some(p)),
        None => (None, None),
    };
    if let Some(env) = &cfg.environment {
        scene.set_environment(Vec3::from(env.radiance));
    }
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
        eprintln!(
            "warning: {}: the scene has no lights; the image is black",
            cfg.scene.display()
        );
    }
    let (w, h, spp) = (cfg.image.width, cfg.image.height, cfg.image.spp);
    let mut seconds = serde_json::Map::new();
    seconds.insert("load".into(), json!(load_seconds));
    let mut counts = serde_json::Map::new();

    let (film, rays, nonfinite): (Film, RayCounts, u64) = match cfg.integrator.method {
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
            render_camera_rays(pool, cfg, &scene, &mut seconds, |ray, rng, counts| {
                tracer.li(&scene, ray, rng, counts)
            })
        }
        Method::Photon => {
            let pass1 = pool.install(|| photon_pass(cfg, &scene, &mut plan, &mut seconds, &mut counts));
            crate::interrupt::check()?;
            let maps = PhotonMaps {
                global: pass1.irradiance.as_ref(),
                caustic: pass1.caustic.as_ref().map(|m| (m, pass1.estimate)),
                high: pass1.high.as_ref().map(|h| HighEnergy {
                    split: &h.split,
                    voxel_index: &h.voxel_index,
                    irradiance: &h.irradiance,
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
            };
            let integrator = FinalGather {
                max_depth: cfg.integrator.max_depth,
                gather_rays: (cfg.gather.stratified / spp).max(1),
                explicit_rays: (cfg.gather.explicit / spp).max(1),
            };
            let r = render_camera_rays(pool, cfg, &scene, &mut seconds, |ray, rng, counts| {
                GATHER_SCRATCH.with_borrow_mut(|s| integrator.li(&scene, &maps, ray, rng, counts, s))
            });
            crate::interrupt::check()?;
            if let (Some(path), Some(h)) = (&cfg.split.debug_image, &pass1.high) {
                crate::debug_image::write_high_photons(path, &r.0, &scene, &h.split.high)?;
            }
            r
        }
    };

    // An interrupted render's film is incomplete: write nothing.
    crate::interrupt::check()?;
    let error = reference_film.as_ref().map(|r| image_error(&film, r));
    let t_out = Instant::now();
    if let Some(p) = &cfg.output.exr {
        write_exr(p, &film)?;
    }
    if let Some(p) = &cfg.output.png {
        write_png(p, &film, cfg.output.exposure)?;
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
        report["error"] = json!({ "relmse": e.relmse, "rmse": e.rmse, "reference": reference_path });
    }
    if let Some(p) = &cfg.output.report {
        write_json(p, &report)?;
    }
    Ok(RenderOutcome { film, report, error })
}
