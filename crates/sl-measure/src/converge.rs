//! `secondlight converge`: error against run time. Each config is rendered
//! in-process at a series of budgets against one reference; every point
//! records its wall seconds (total and per stage) and its error (relMSE,
//! RMSE, SSIM). The outputs are a CSV, a log–log plot of relMSE against
//! seconds (SVG and PNG, one curve per config) and a Markdown summary with
//! the fitted log–log slope of each curve.
//!
//! The default series doubles a config's sample counts `steps` times:
//! point `i` sets `image.spp`, `gather.stratified` and `gather.explicit` to
//! `2^i` times the config's values. Doubling all three doubles every ray of
//! pass 2 (each camera sample keeps its `stratified / spp` gather rays);
//! photon counts stay fixed, so a photon-mapping curve flattens at its
//! bias while the path tracer's keeps falling as 1/time. `--sweep
//! key=v1,v2,…` replaces the series: the sweeps are zipped (point `i` sets
//! every swept key to its `i`-th value), so they must have one length.
//!
//! The scene is loaded once per config and reused by its points; its load
//! time is measured once and added to every point's total (a user pays it
//! once per render), and reported as the `load` stage.

use crate::MeasureError;
use crate::plot::{Curve, LogLogPlot, write_plot};
use sl_render::RenderError;
use sl_render::config::{Config, LoadedConfig};
use sl_render::metrics::ImageError;
use sl_render::pipeline::{load_scene, read_reference, render_prepared};
use sl_render::report::Report;
use std::collections::BTreeMap;
use std::fmt::Write as _;
use std::path::{Path, PathBuf};
use std::time::Instant;

/// One config to run at every budget, with its own `--set` overrides.
#[derive(Clone, Debug)]
pub struct ConvergeRun {
    /// The TOML config.
    pub config: PathBuf,
    /// Curve label (e.g. the config's file stem).
    pub label: String,
    /// Overrides applied before the budget's own.
    pub sets: Vec<String>,
}

impl ConvergeRun {
    /// A run labelled by the config's file stem.
    pub fn new(config: &Path, sets: &[String]) -> Self {
        let label = config
            .file_stem()
            .map_or("config".into(), |s| s.to_string_lossy().into_owned());
        Self {
            config: config.to_path_buf(),
            label,
            sets: sets.to_vec(),
        }
    }
}

/// `--sweep key=v1,v2,…`: one key and its values.
#[derive(Clone, Debug, PartialEq)]
pub struct Sweep {
    /// Dotted config key.
    pub key: String,
    /// Its values, one per point.
    pub values: Vec<String>,
}

impl std::str::FromStr for Sweep {
    type Err = MeasureError;
    fn from_str(s: &str) -> Result<Self, MeasureError> {
        let bad = || {
            MeasureError::invalid(format!(
                "--sweep {s}: expected key=v1,v2,…, e.g. --sweep image.spp=4,8,16"
            ))
        };
        let (k, v) = s.split_once('=').ok_or_else(bad)?;
        let values: Vec<String> = v
            .split(',')
            .map(|x| x.trim().to_owned())
            .filter(|x| !x.is_empty())
            .collect();
        if k.trim().is_empty() || values.is_empty() {
            return Err(bad());
        }
        Ok(Self {
            key: k.trim().to_owned(),
            values,
        })
    }
}

/// What to run.
#[derive(Clone, Debug)]
pub struct ConvergeSettings {
    /// The configs.
    pub runs: Vec<ConvergeRun>,
    /// The reference EXR every point is compared with.
    pub reference: PathBuf,
    /// Swept keys (zipped); empty: the default doubling series.
    pub sweeps: Vec<Sweep>,
    /// Points of the default series.
    pub steps: u32,
}

/// One rendered budget.
#[derive(Clone, Debug)]
pub struct ConvergePoint {
    /// Index in its curve.
    pub index: usize,
    /// The budget's overrides (`key=value`).
    pub overrides: Vec<String>,
    /// `image.spp`, `gather.stratified`, `gather.explicit` as rendered.
    pub counts: [u32; 3],
    /// Wall seconds per stage, with `total` (including the scene load).
    pub seconds: BTreeMap<String, f64>,
    /// Error against the reference.
    pub error: ImageError,
}

/// The points of one config.
#[derive(Clone, Debug)]
pub struct ConvergeCurve {
    /// The run it came from.
    pub run: ConvergeRun,
    /// Its points, in budget order.
    pub points: Vec<ConvergePoint>,
}

impl ConvergeCurve {
    /// (total seconds, relMSE) per point.
    pub fn relmse_against_time(&self) -> Vec<(f64, f64)> {
        self.points
            .iter()
            .map(|p| (p.seconds["total"], p.error.relmse))
            .collect()
    }

    /// Least-squares slope of log relMSE against log seconds over all
    /// points (−1 for an unbiased estimator whose cost is its samples).
    pub fn slope(&self) -> Option<f64> {
        loglog_slope(&self.relmse_against_time())
    }

    /// Slope of the last two points: near 0 where a curve has flattened
    /// at its bias.
    pub fn tail_slope(&self) -> Option<f64> {
        let p = self.relmse_against_time();
        loglog_slope(&p[p.len().saturating_sub(2)..])
    }
}

/// Least-squares slope of `ln y` against `ln x` (None for fewer than two
/// distinct positive x).
pub fn loglog_slope(points: &[(f64, f64)]) -> Option<f64> {
    let l: Vec<(f64, f64)> = points
        .iter()
        .filter(|(x, y)| *x > 0.0 && *y > 0.0)
        .map(|(x, y)| (x.ln(), y.ln()))
        .collect();
    let n = l.len() as f64;
    let (mx, my) = (
        l.iter().map(|p| p.0).sum::<f64>() / n,
        l.iter().map(|p| p.1).sum::<f64>() / n,
    );
    let sxx: f64 = l.iter().map(|p| (p.0 - mx).powi(2)).sum();
    let sxy: f64 = l.iter().map(|p| (p.0 - mx) * (p.1 - my)).sum();
    (l.len() >= 2 && sxx > 0.0).then(|| sxy / sxx)
}

/// The overrides of each budget of `run` (see the module doc).
fn budgets(settings: &ConvergeSettings, base: &LoadedConfig) -> Result<Vec<Vec<String>>, MeasureError> {
    if let Some(first) = settings.sweeps.first() {
        let n = first.values.len();
        if let Some(s) = settings.sweeps.iter().find(|s| s.values.len() != n) {
            return Err(MeasureError::invalid(format!(
                "--sweep {} has {} values but --sweep {} has {n}: zipped sweeps need one length",
                s.key,
                s.values.len(),
                first.key
            )));
        }
        return Ok((0..n)
            .map(|i| {
                settings
                    .sweeps
                    .iter()
                    .map(|s| format!("{}={}", s.key, s.values[i]))
                    .collect()
            })
            .collect());
    }
    let c = &base.config;
    Ok((0..settings.steps.max(1))
        .map(|i| {
            let f = 1u32 << i.min(20);
            vec![
                format!("image.spp={}", c.image.spp.saturating_mul(f)),
                format!("gather.stratified={}", c.gather.stratified.saturating_mul(f)),
            ]
            .into_iter()
            // "auto" keeps its share per gather ray as the gather rays grow.
            .chain(
                c.gather
                    .explicit
                    .per_pixel()
                    .map(|n| format!("gather.explicit={}", n.saturating_mul(f))),
            )
            .collect()
        })
        .collect())
}

/// The explicit rays per pixel a render of `c` took: the config's, or
/// what `"auto"` chose (0 without a split).
fn explicit_per_pixel(c: &Config, report: &Report) -> u32 {
    c.gather.explicit.per_pixel().unwrap_or_else(|| {
        report.counts.explicit_share.map_or(0, |s| {
            let spp = c.image.spp.max(1);
            s.per_gather_ray * (c.gather.stratified / spp).max(1) * spp
        })
    })
}

/// A config with the budget applied and its output files switched off
/// (a sweep must not overwrite the config's images; the reference is the
/// sweep's).
fn load_point(run: &ConvergeRun, overrides: &[String]) -> Result<LoadedConfig, RenderError> {
    let sets: Vec<String> = run.sets.iter().chain(overrides).cloned().collect();
    Ok(LoadedConfig::load(&run.config, &sets)?.without_outputs())
}

/// Runs every config at every budget; `progress` sees each point as it
/// finishes.
pub fn converge(
    settings: &ConvergeSettings,
    mut progress: impl FnMut(&ConvergeRun, &ConvergePoint),
) -> Result<Vec<ConvergeCurve>, MeasureError> {
    if settings.runs.is_empty() {
        return Err(MeasureError::invalid("converge needs at least one config"));
    }
    let mut curves = Vec::new();
    // Check every config and the reference before any render.
    let mut planned = Vec::new();
    for run in &settings.runs {
        let base = load_point(run, &[])?;
        let budgets = budgets(settings, &base)?;
        let first = load_point(run, &budgets[0])?;
        let (w, h) = (first.config.image.width, first.config.image.height);
        let reference = read_reference(&settings.reference, w, h)?;
        planned.push((run, budgets, reference));
    }
    for (run, budgets, reference) in planned {
        let mut scene_key = None;
        let mut scene = None;
        let mut load_seconds = 0.0;
        let mut points = Vec::new();
        for (index, overrides) in budgets.into_iter().enumerate() {
            let loaded = load_point(run, &overrides)?;
            let c = &loaded.config;
            let key = (c.scene.clone(), c.image.width, c.image.height);
            if scene_key.as_ref() != Some(&key) {
                if (c.image.width, c.image.height) != (reference.width, reference.height) {
                    read_reference(&settings.reference, c.image.width, c.image.height)?;
                }
                let t = Instant::now();
                scene = Some(load_scene(&c.scene, c.image.width, c.image.height)?);
                load_seconds = t.elapsed().as_secs_f64();
                scene_key = Some(key);
            }
            let scene = scene.as_mut().expect("loaded above");
            let outcome = render_prepared(&loaded, scene, Some((&reference, &settings.reference)))?;
            let mut seconds: BTreeMap<String, f64> = outcome.report.seconds.by_stage();
            seconds.insert("load".into(), load_seconds);
            *seconds.entry("total".into()).or_default() += load_seconds;
            let point = ConvergePoint {
                index,
                overrides,
                counts: [c.image.spp, c.gather.stratified, explicit_per_pixel(c, &outcome.report)],
                seconds,
                error: outcome.error.expect("rendered with a reference"),
            };
            progress(run, &point);
            points.push(point);
        }
        curves.push(ConvergeCurve {
            run: run.clone(),
            points,
        });
    }
    Ok(curves)
}

fn csv_field(s: &str) -> String {
    if s.contains([',', '"', '\n']) {
        format!("\"{}\"", s.replace('"', "\"\""))
    } else {
        s.to_owned()
    }
}

/// The CSV: one row per point, stage seconds as `seconds_<stage>` columns.
pub fn to_csv(curves: &[ConvergeCurve]) -> String {
    let mut stages: Vec<String> = curves
        .iter()
        .flat_map(|c| c.points.iter().flat_map(|p| p.seconds.keys().cloned()))
        .filter(|k| k != "total")
        .collect();
    stages.sort();
    stages.dedup();
    let mut out = String::from("config,label,point,overrides,spp,stratified,explicit,seconds_total");
    for s in &stages {
        let _ = write!(out, ",seconds_{s}");
    }
    out += ",relmse,rmse,ssim\n";
    for c in curves {
        for p in &c.points {
            let _ = write!(
                out,
                "{},{},{},{},{},{},{},{:.6}",
                csv_field(&c.run.config.display().to_string()),
                csv_field(&c.run.label),
                p.index,
                csv_field(&p.overrides.join(" ")),
                p.counts[0],
                p.counts[1],
                p.counts[2],
                p.seconds["total"]
            );
            for s in &stages {
                let _ = write!(out, ",{:.6}", p.seconds.get(s).copied().unwrap_or(0.0));
            }
            let _ = writeln!(out, ",{:.6e},{:.6e},{:.6}", p.error.relmse, p.error.rmse, p.error.ssim);
        }
    }
    out
}

/// The Markdown summary: per curve its slope over all points and over the
/// last two, and its first and last points.
pub fn summary_markdown(curves: &[ConvergeCurve], reference: &Path) -> String {
    let fmt = |v: Option<f64>| v.map_or("–".into(), |s| format!("{s:.2}"));
    let mut md = format!(
        "Reference: `{}`. Slope: least-squares fit of ln relMSE against ln seconds \
         (−1 = unbiased, error ∝ 1/time); tail: the last two points (≈ 0 = flat at the bias).\n\n\
         | config | points | slope | tail slope | first: s, relMSE | last: s, relMSE | last SSIM |\n\
         |---|---|---|---|---|---|---|\n",
        reference.display()
    );
    for c in curves {
        let (Some(a), Some(b)) = (c.points.first(), c.points.last()) else {
            continue;
        };
        let _ = writeln!(
            md,
            "| {} | {} | {} | {} | {:.3}, {:.3e} | {:.3}, {:.3e} | {:.4} |",
            c.run.label,
            c.points.len(),
            fmt(c.slope()),
            fmt(c.tail_slope()),
            a.seconds["total"],
            a.error.relmse,
            b.seconds["total"],
            b.error.relmse,
            b.error.ssim
        );
    }
    md
}

/// Writes `converge.csv`, `converge.svg`, `converge.png` and `converge.md`
/// into `dir`.
pub fn write_outputs(curves: &[ConvergeCurve], reference: &Path, dir: &Path, title: &str) -> Result<(), MeasureError> {
    let text = |name: &str, body: String| {
        let p = dir.join(name);
        sl_render::output::write_atomically(&p, |tmp| {
            std::fs::write(tmp, &body).map_err(|e| RenderError::io(&p, "cannot write", e))
        })
    };
    text("converge.csv", to_csv(curves))?;
    text("converge.md", summary_markdown(curves, reference))?;
    let plot = LogLogPlot {
        title: title.to_owned(),
        x_label: "wall seconds (total)".into(),
        y_label: "relMSE".into(),
        curves: curves
            .iter()
            .map(|c| Curve {
                label: c.run.label.clone(),
                points: c.relmse_against_time(),
            })
            .collect(),
    };
    write_plot(&plot, Some(&dir.join("converge.svg")), Some(&dir.join("converge.png")))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn slope_of_a_power_law() {
        let p: Vec<(f64, f64)> = (0..5).map(|i| (2f64.powi(i), 3.0 / 2f64.powi(i))).collect();
        assert!((loglog_slope(&p).unwrap() + 1.0).abs() < 1e-12);
        assert_eq!(loglog_slope(&p[..1]), None);
    }

    #[test]
    fn sweeps_parse_and_must_zip() {
        let s: Sweep = "image.spp=4, 8,16".parse().unwrap();
        assert_eq!(s.values, ["4", "8", "16"]);
        assert!(
            "image.spp"
                .parse::<Sweep>()
                .unwrap_err()
                .to_string()
                .contains("key=v1,v2")
        );
        assert!("=1".parse::<Sweep>().is_err());
    }

    #[test]
    fn csv_quotes_fields() {
        assert_eq!(csv_field("a,b"), "\"a,b\"");
        assert_eq!(csv_field("ab"), "ab");
    }
}
