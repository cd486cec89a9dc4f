//! The bias table's renders (issue 12): each row renders a scene's
//! `configs/bias/<scene>.toml` with a photon method at a photon budget and
//! measures it against the committed path-traced reference
//! (`tests/references/bias/<scene>.exr` with its noise beside it) by the
//! rules of [`sl_testkit::bias`].
//!
//! [`run`] renders the quick rows ([`sl_testkit::bias::QUICK`]) or, with
//! `SL_BIAS_FULL` set (`cargo xtask bias`), every row, recording each when
//! `SL_BIAS_OUT` is set. The test below renders the quick rows in the
//! normal test command and fails unless each meets the contract and
//! `tests/BIAS.md` lists it with the same figures.

use crate::workspace_root;
use glam::Vec3;
use sl_render::output::read_exr;
use sl_render::{Film, LoadedConfig};
use sl_testkit::bias::{self, BiasScene, HalvesNoise, Row};
use sl_testkit::stability::MethodSpec;
use std::path::Path;

/// A committed reference: the image and its noise.
pub struct Reference {
    /// The path-traced image.
    pub film: Film,
    /// Its own noise, from its halves.
    pub noise: HalvesNoise,
}

/// Reads `tests/references/bias/<scene>.exr` and its sidecar.
pub fn reference(root: &Path, scene: &BiasScene) -> Result<Reference, String> {
    let exr = root.join(scene.reference());
    let fix = "render it with `cargo xtask bias --references`";
    let film = read_exr(&exr).map_err(|e| format!("{e} ({fix})"))?;
    let json = exr.with_extension("json");
    let text = std::fs::read_to_string(&json).map_err(|e| format!("{}: {e} ({fix})", json.display()))?;
    let v: serde_json::Value =
        serde_json::from_str(&text).map_err(|e| format!("{}: not valid JSON: {e} ({fix})", json.display()))?;
    let noise = HalvesNoise::from_json(&v)
        .filter(|n| n.blocks.len() == bias::block_means(&film.pixels, film.width, film.height).len())
        .ok_or_else(|| format!("{}: no block noise for this image size ({fix})", json.display()))?;
    Ok(Reference { film, noise })
}

/// Renders one row — as configured, then with `seed` and `photons.seed`
/// one higher each time, in pairs until [`bias::renders_suffice`] — and
/// measures the mean of the even renders and of the odd ones as its halves.
pub fn render_row(
    root: &Path,
    scene: &BiasScene,
    method: &MethodSpec,
    factor: u32,
    r: &Reference,
) -> Result<Row, String> {
    let config = root.join(scene.config());
    let base = LoadedConfig::load(&config, &[])?;
    let (seed, photons) = (base.config.seed, &base.config.photons);
    let photon_seed = photons.seed.unwrap_or(seed);
    let mut sets: Vec<String> = method.overrides.iter().map(|s| s.to_string()).collect();
    sets.extend(bias::budget_overrides(photons.global, photons.caustic, factor));
    let ref_mean = bias::image_mean(&r.film.pixels);
    let mut renders: Vec<Film> = Vec::new();
    let mut ratios = Vec::new();
    let (mut seconds, mut global) = (0.0, 0);
    // In pairs, so the two halves have as many renders each.
    while ratios.len() % 2 == 1 || !bias::renders_suffice(factor, &ratios) {
        let k = renders.len() as u64;
        let mut sets = sets.clone();
        sets.push(format!("seed={}", seed + k));
        sets.push(format!("photons.seed={}", photon_seed + k));
        let loaded = LoadedConfig::load(&config, &sets)?.without_outputs();
        let out = sl_render::render(&loaded, None)?;
        if (out.film.width, out.film.height) != (r.film.width, r.film.height) {
            return Err(format!(
                "{}: renders {}×{} but its reference is {}×{} (re-render it with `cargo xtask bias --references {}`)",
                config.display(),
                out.film.width,
                out.film.height,
                r.film.width,
                r.film.height,
                scene.name
            ));
        }
        seconds += out.report.seconds.total;
        global = loaded.config.photons.global;
        ratios.push(bias::image_mean(&out.film.pixels) / ref_mean);
        renders.push(out.film);
    }
    let half = |parity: usize| {
        let images: Vec<&[Vec3]> = renders.iter().skip(parity).step_by(2).map(|f| &f.pixels[..]).collect();
        bias::mean_image(&images)
    };
    let (a, b) = (half(0), half(1));
    let (width, height) = (r.film.width, r.film.height);
    let measures = bias::measure([&a, &b], &r.film.pixels, &r.noise, width, height);
    let mean = Film {
        width,
        height,
        pixels: bias::mean_image(&[&a, &b]),
    };
    Ok(Row {
        scene: scene.name.into(),
        method: method.name.into(),
        factor,
        photons: global,
        measures,
        render_ratios: ratios,
        relmse: sl_render::image_error(&mean, &r.film).relmse,
        seconds,
        outcome: bias::verdict(factor, &measures),
    })
}

/// Environment variable limiting [`run`] to some scenes (comma-separated
/// names), to re-measure them alone.
pub const SCENES_ENV: &str = "SL_BIAS_SCENES";

/// Renders the quick rows, or every row when `full`; in table order.
/// A scene whose reference cannot be read fails the whole run with the fix.
pub fn run(full: bool) -> Result<Vec<Row>, String> {
    let root = workspace_root();
    let only = std::env::var(SCENES_ENV).ok();
    let mut rows = Vec::new();
    for scene in bias::SCENES {
        if only.as_ref().is_some_and(|o| !o.split(',').any(|n| n == scene.name)) {
            continue;
        }
        let wanted = |m: &MethodSpec, f: u32| full || bias::QUICK.contains(&(scene.name, m.name, f));
        if !bias::methods().any(|m| bias::BUDGETS.iter().any(|&f| wanted(m, f))) {
            continue;
        }
        let r = reference(&root, scene)?;
        for method in bias::methods() {
            for factor in bias::BUDGETS.into_iter().filter(|&f| wanted(method, f)) {
                let row = render_row(&root, scene, method, factor, &r)?;
                eprintln!(
                    "bias: {} × {} × {}: mean ratio {} worst block {} relMSE {:.3e} ({:.2} s) {}",
                    row.scene,
                    row.method,
                    row.factor,
                    row.mean_text(),
                    row.block_text(),
                    row.relmse,
                    row.seconds,
                    row.result()
                );
                bias::record(&row).map_err(|e| format!("recording a bias row: {e}"))?;
                rows.push(row);
            }
        }
    }
    Ok(rows)
}

#[cfg(test)]
mod bias_tests {
    use super::*;
    use sl_testkit::stability::Outcome;

    /// The quick rows meet the accuracy contract and `tests/BIAS.md` lists
    /// them with the same figures. With `SL_BIAS_FULL` (`cargo xtask bias`)
    /// every row is rendered and recorded, and the test fails if any row
    /// breaks the contract.
    #[test]
    fn bias_rows_meet_the_contract_and_are_listed() {
        let rows = run(bias::full_run()).unwrap_or_else(|e| panic!("{e}"));
        assert!(!rows.is_empty());
        let failed: Vec<String> = rows
            .iter()
            .filter_map(|r| match &r.outcome {
                Outcome::Fail(why) => Some(format!("{} × {} × {}: {why}", r.scene, r.method, r.factor)),
                _ => None,
            })
            .collect();
        if std::env::var_os(bias::OUT_ENV).is_none() {
            let md = std::fs::read_to_string(workspace_root().join("tests/BIAS.md")).unwrap_or_default();
            bias::check_listed(&rows, &md).unwrap();
        }
        assert!(
            failed.is_empty(),
            "bias rows break the contract:\n{}",
            failed.join("\n")
        );
    }

    /// Every scene has a config and a committed reference with its noise,
    /// small enough to commit, whose image-mean noise is far below the 1 %
    /// the table tests.
    #[test]
    fn every_bias_scene_has_a_quiet_reference() {
        let root = workspace_root();
        for scene in bias::SCENES {
            assert!(root.join(scene.config()).exists(), "{} is missing", scene.config());
            let r = reference(&root, scene).unwrap_or_else(|e| panic!("{e}"));
            assert!(
                r.noise.mean < 3e-3,
                "{}: reference mean noise {:.2e}",
                scene.name,
                r.noise.mean
            );
            let bytes = std::fs::metadata(root.join(scene.reference())).unwrap().len();
            assert!(bytes < 100_000, "{}: reference of {bytes} bytes", scene.name);
        }
    }
}
