//! The render pipeline: load the scene, decide the plan, run the
//! integrator over the film, compare with a reference, write outputs and
//! the report.

use crate::config::{LoadedConfig, Method};
use crate::film::{Film, render_tiles};
use crate::metrics::{ImageError, image_error};
use crate::output::{read_exr, write_exr, write_json, write_png};
use glam::Vec3;
use serde_json::json;
use sl_gather::{PathTracer, RayCounts};
use sl_scene::{ImportOptions, Scene, load_gltf};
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

/// Loads a scene file (.gltf/.glb) for an image of `width × height`.
pub fn load_scene(path: &Path, width: u32, height: u32) -> Result<Scene, String> {
    let ext = path.extension().and_then(|e| e.to_str()).unwrap_or("").to_ascii_lowercase();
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
    if let Ok(style) = indicatif::ProgressStyle::with_template("{msg} [{bar:40}] {pos}/{len} tiles, {elapsed} (eta {eta})") {
        bar.set_style(style.progress_chars("=> "));
    }
    bar.set_message(what.to_owned());
    bar
}

/// Renders one loaded config: returns the image and the report, and writes
/// the outputs the config names. `reference` overrides `[reference] exr`.
pub fn render(loaded: &LoadedConfig, reference: Option<&Path>) -> Result<RenderOutcome, String> {
    let t_total = Instant::now();
    let cfg = &loaded.config;
    let threads = if cfg.threads == 0 { std::thread::available_parallelism().map_or(1, |n| n.get()) } else { cfg.threads };
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(threads)
        .build()
        .map_err(|e| format!("cannot start {threads} worker threads: {e}"))?;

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
    let mut scene = pool.install(|| load_scene(&cfg.scene, cfg.image.width, cfg.image.height))?;
    if let Some(env) = &cfg.environment {
        scene.set_environment(Vec3::from(env.radiance));
    }
    let load_seconds = t_load.elapsed().as_secs_f64();

    let mut plan = Vec::new();
    let method = match cfg.integrator.method {
        Method::Path => "path",
        Method::Photon => {
            return Err(format!(
                "{}: integrator.method = \"photon\" is not available in this build yet; use \"path\"",
                loaded.path.display()
            ));
        }
    };
    plan.push(PlanItem {
        part: "path tracer",
        built: true,
        reason: "integrator.method = \"path\"".into(),
    });
    for part in ["global photon map", "caustic photon map", "low/high-energy split", "final gather"] {
        plan.push(PlanItem {
            part,
            built: false,
            reason: "the path tracer needs no photons".into(),
        });
    }
    plan.push(PlanItem {
        part: "texture decoding",
        built: !scene.textures.is_empty(),
        reason: format!("{} texture(s) decoded: only those a drawn material uses", scene.textures.len()),
    });
    if scene.lights.is_empty() {
        eprintln!("warning: {}: the scene has no lights; the image is black", cfg.scene.display());
    }

    let (w, h, spp) = (cfg.image.width, cfg.image.height, cfg.image.spp);
    let tracer = PathTracer {
        max_depth: cfg.integrator.max_depth,
    };
    let tiles = (w.div_ceil(crate::film::TILE) * h.div_ceil(crate::film::TILE)) as u64;
    let bar = progress_bar(tiles, "render");
    let t_render = Instant::now();
    let (film, rays, nonfinite): (Film, RayCounts, u64) = pool.install(|| {
        render_tiles(
            w,
            h,
            spp,
            cfg.seed,
            |film, rng, counts| {
                let ray = scene.camera.generate_ray(film, w, h);
                tracer.li(&scene, &ray, rng, counts)
            },
            &|| bar.inc(1),
        )
    });
    bar.finish_and_clear();
    let render_seconds = t_render.elapsed().as_secs_f64();

    let error = reference_film.as_ref().map(|r| image_error(&film, r));
    let t_out = Instant::now();
    if let Some(p) = &cfg.output.exr {
        write_exr(p, &film)?;
    }
    if let Some(p) = &cfg.output.png {
        write_png(p, &film, cfg.output.exposure)?;
    }
    let output_seconds = t_out.elapsed().as_secs_f64();
    let summary = scene.summary();
    let mut report = json!({
        "config": loaded.path,
        "scene": cfg.scene,
        "method": method,
        "image": { "width": w, "height": h, "spp": spp },
        "seed": cfg.seed,
        "threads": threads,
        "seconds": {
            "load": load_seconds,
            "render": render_seconds,
            "output": output_seconds,
            "total": t_total.elapsed().as_secs_f64(),
        },
        "plan": plan,
        "counts": {
            "triangles": summary.triangles,
            "lights": scene.lights.len(),
            "rays": { "camera": rays.camera, "bounce": rays.bounce, "shadow": rays.shadow, "total": rays.total() },
            "nonfinite_samples": nonfinite,
        },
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
