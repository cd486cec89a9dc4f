//! High-sample path-traced references with their own noise level.
//!
//! A reference is the mean of two independent halves: the config rendered
//! by the path tracer (`integrator.method = "path"`) at `spp / 2` samples
//! per pixel, once with seed `1000 + 2·seed` and once with `1001 + 2·seed`
//! (both differ from the config's own seed, so a render at that seed is
//! independent of its reference). The relMSE between the halves is the
//! reference's noise, recorded beside it: for independent halves of equal
//! variance, the mean's own relMSE against the truth is about a quarter of
//! it (`estimated_relmse`).

use serde_json::json;
use sl_render::RenderError;
use sl_render::config::LoadedConfig;
use sl_render::film::Film;
use sl_render::metrics::image_error;
use sl_render::output::{write_exr, write_json};
use sl_render::pipeline::{load_scene, render_prepared};
use std::path::Path;
use std::time::Instant;

/// A rendered reference.
pub struct Reference {
    /// The mean of the two halves.
    pub film: Film,
    /// relMSE of one half against the other.
    pub halves_relmse: f64,
    /// The two independent halves (for noise measures beyond relMSE, e.g.
    /// per block: `cargo xtask bias`).
    pub halves: [Film; 2],
    /// What is written beside the EXR.
    pub provenance: serde_json::Value,
}

impl Reference {
    /// The noise of the mean, estimated from the halves (a quarter of
    /// their relMSE).
    pub fn estimated_relmse(&self) -> f64 {
        self.halves_relmse / 4.0
    }
}

/// Path-traces `config` (with `sets`) at `spp` samples per pixel in two
/// halves. The config's output files are not written.
pub fn render_reference(config: &Path, sets: &[String], spp: u32) -> Result<Reference, RenderError> {
    let t = Instant::now();
    let half = (spp / 2).max(1);
    let load = |seed: Option<u64>| -> Result<LoadedConfig, RenderError> {
        let mut s = sets.to_vec();
        s.push("integrator.method=path".into());
        s.push(format!("image.spp={half}"));
        let mut loaded = LoadedConfig::load(config, &s)?.without_outputs();
        if let Some(seed) = seed {
            loaded.config.seed = seed;
        }
        Ok(loaded)
    };
    let base = load(None)?;
    let c = &base.config;
    let mut scene = load_scene(&c.scene, c.image.width, c.image.height)?;
    let seeds = [1000 + 2 * c.seed, 1001 + 2 * c.seed];
    let mut halves = Vec::new();
    for seed in seeds {
        halves.push(render_prepared(&load(Some(seed))?, &mut scene, None)?.film);
    }
    let halves_relmse = image_error(&halves[0], &halves[1]).relmse;
    let mut film = halves[0].clone();
    for (p, q) in film.pixels.iter_mut().zip(&halves[1].pixels) {
        *p = (*p + *q) * 0.5;
    }
    // Paths relative to the working directory, so a committed sidecar
    // names no machine's folders.
    let shown = std::env::current_dir()
        .ok()
        .and_then(|d| config.strip_prefix(d).ok().map(Path::to_path_buf))
        .unwrap_or_else(|| config.to_path_buf());
    let provenance = json!({
        "config": shown,
        "sets": sets,
        "method": "path",
        "max_depth": c.integrator.max_depth,
        "width": c.image.width,
        "height": c.image.height,
        "spp": 2 * half,
        "halves": { "spp": half, "seeds": seeds },
        "halves_relmse": halves_relmse,
        "estimated_relmse": halves_relmse / 4.0,
        "seconds": t.elapsed().as_secs_f64(),
        "command": format!(
            "cargo xtask reference {} --spp {}{}",
            shown.display(),
            2 * half,
            sets.iter().map(|s| format!(" --set {s}")).collect::<String>()
        ),
    });
    let halves: [Film; 2] = halves
        .try_into()
        .map_err(|_| RenderError::bug("a reference has two halves"))?;
    Ok(Reference {
        film,
        halves_relmse,
        provenance,
        halves,
    })
}

/// Writes the reference EXR and its provenance (`<stem>.json`) beside it.
pub fn write_reference(reference: &Reference, exr: &Path) -> Result<(), RenderError> {
    write_exr(exr, &reference.film)?;
    write_json(&exr.with_extension("json"), &reference.provenance)
}
