//! The numerical-stability suite's render cases (issue 7): a library of
//! stiff and extreme scenes, each run on every method of
//! [`sl_testkit::stability::METHODS`], each asserting finite output with no
//! non-finite sample, an error bounded against an analytic value or a
//! reference rendered in the same run, and a bounded time.
//!
//! [`CASES`] is the table (one line per case, in `cases.rs`); [`run`] runs
//! a part of it and returns one [`Row`] per case × method. The fast part
//! runs in the normal test command (`stress_tests` below); `cargo xtask
//! stress` runs everything with `SL_STRESS_LONG` set and writes
//! `tests/STABILITY.md` from the recorded rows.

mod cases;

pub use cases::CASES;
#[cfg(test)]
pub(crate) use cases::{
    default_settings_toml, huge_and_tiny, light_in_closed_box_scene, mirror_box_scene, mirror_box_settings_toml,
    spot_room, spot_room_plus,
};

use crate::*;
use sl_render::{LoadedConfig, RenderOutcome};
use sl_testkit::stability::{self, MethodSpec, Outcome, Part, Row};
use std::path::Path;
use std::time::Instant;

/// Which methods a case is about.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Applies {
    /// Every method.
    All,
    /// Photon mapping only (photon settings mean nothing to the path tracer).
    Photon,
    /// The split only (split settings mean nothing without it).
    Split,
}

/// One stress case.
pub struct Case {
    /// The group ("scale", "stiff transport", …).
    pub group: &'static str,
    /// What the case is, as the report names it.
    pub name: &'static str,
    /// Fast (normal test command) or long (`cargo xtask stress`).
    pub part: Part,
    /// Work relative to the baseline case: its time bound is this many
    /// baseline budgets.
    pub work: f64,
    /// Which methods it is about; on the others its row is "n/a".
    pub applies: Applies,
    /// Renders and checks; `Ok(figure)` or `Err(what failed, with the figure)`.
    pub run: fn(&MethodSpec) -> Result<String, String>,
}

impl Case {
    fn applies_to(&self, m: &MethodSpec) -> bool {
        match self.applies {
            Applies::All => true,
            Applies::Photon => m.name != "path",
            Applies::Split => m.split,
        }
    }
}

/// Time bound of a case: `TIME_FACTOR × work × baseline + TIME_SLACK`
/// seconds, the baseline being the first case's time per unit of its work
/// on the same method in the same run (the machine is shared: only a
/// blow-up should fail).
pub const TIME_FACTOR: f64 = 60.0;
/// See [`TIME_FACTOR`].
pub const TIME_SLACK: f64 = 30.0;

/// Runs the cases of `part` (and the fast ones too when `part` is long)
/// on every method; rows in table order, methods in table order.
pub fn run(include_long: bool) -> Vec<Row> {
    // The baseline's path-traced reference is rendered once, here, so its
    // time counts in no case's (the baseline's time bounds the others').
    let _ = cases::baseline_reference();
    let mut rows = Vec::new();
    for method in stability::METHODS {
        let mut baseline = None;
        for case in CASES {
            if case.part == Part::Long && !include_long {
                continue;
            }
            let row = run_one(case, method, baseline);
            if baseline.is_none() {
                // One baseline budget: the first case's time per unit of its work.
                baseline = Some((row.seconds / case.work).max(0.05));
            }
            eprintln!(
                "stress: {} × {}: {} — {} ({:.2} s)",
                row.case,
                row.method,
                row.result(),
                row.figure,
                row.seconds
            );
            let _ = stability::record(&row);
            rows.push(row);
        }
    }
    rows
}

/// Runs one case on one method, timing it and measuring peak memory.
pub fn run_one(case: &Case, method: &MethodSpec, baseline: Option<f64>) -> Row {
    let mut row = Row {
        part: case.part,
        group: case.group.into(),
        case: case.name.into(),
        method: method.name.into(),
        outcome: Outcome::Pass,
        figure: String::new(),
        seconds: 0.0,
        peak_rss: None,
    };
    if !case.applies_to(method) {
        row.outcome = Outcome::NotApplicable;
        row.figure = match case.applies {
            Applies::Split => "split settings only apply with the split".into(),
            _ => "photon settings do not apply to the path tracer".into(),
        };
        return row;
    }
    let measured = stability::reset_peak_rss();
    let t = Instant::now();
    let result = std::panic::catch_unwind(|| (case.run)(method));
    row.seconds = t.elapsed().as_secs_f64();
    row.peak_rss = measured.then(stability::peak_rss).flatten();
    match result {
        Ok(Ok(figure)) => row.figure = figure,
        Ok(Err(why)) => {
            row.figure = why.clone();
            row.outcome = Outcome::Fail(why);
        }
        Err(panic) => {
            let why = panic
                .downcast_ref::<String>()
                .cloned()
                .or_else(|| panic.downcast_ref::<&str>().map(|s| s.to_string()))
                .unwrap_or_else(|| "panicked".into());
            row.figure = format!("panic: {why}");
            row.outcome = Outcome::Fail(row.figure.clone());
        }
    }
    if let Some(b) = baseline {
        let bound = TIME_FACTOR * case.work * b + TIME_SLACK;
        if row.seconds > bound && row.outcome == Outcome::Pass {
            row.outcome = Outcome::Fail(format!(
                "{:.1} s > {bound:.0} s (time bound: {TIME_FACTOR} × {} × baseline {b:.2} s + {TIME_SLACK} s)",
                row.seconds, case.work
            ));
        }
    }
    row
}

/// A config for a scene built in code: `toml` (sections as in a config
/// file) with the method's overrides applied on top.
pub fn config(method: &MethodSpec, toml: &str) -> LoadedConfig {
    let text = format!("scene = \"in-memory.gltf\"\n{toml}");
    let overrides: Vec<String> = method.overrides.iter().map(|s| s.to_string()).collect();
    LoadedConfig::from_text(&text, Path::new("/in-memory/stress.toml"), &overrides)
        .unwrap_or_else(|e| panic!("stress config: {e}"))
}

/// Renders `scene` with the method and settings; fails unless every pixel
/// is finite and no non-finite sample was discarded.
pub fn render(scene: Scene, method: &MethodSpec, toml: &str) -> Result<RenderOutcome, String> {
    let out = sl_render::render_loaded_scene(&config(method, toml), scene)?;
    let nonfinite = out.report.counts.nonfinite_samples;
    if nonfinite != 0 {
        return Err(format!("{nonfinite} non-finite samples"));
    }
    if let Some(i) = out.film.pixels.iter().position(|p| !p.is_finite()) {
        return Err(format!("pixel {i} is not finite"));
    }
    Ok(out)
}

/// `Ok("label value ≤ bound")` when `value ≤ bound`, else the same as an error.
pub fn within(label: &str, value: f64, bound: f64) -> Result<String, String> {
    let text = format!("{label} {value:.3e} ≤ {bound:.0e}");
    if value <= bound {
        Ok(text)
    } else {
        Err(format!("{label} {value:.3e} > {bound:.0e}"))
    }
}

/// Joins the figures of several checks: every one must hold.
pub fn all(checks: &[Result<String, String>]) -> Result<String, String> {
    let text = checks
        .iter()
        .map(|c| match c {
            Ok(s) | Err(s) => s.as_str(),
        })
        .collect::<Vec<_>>()
        .join("; ");
    if checks.iter().all(Result::is_ok) {
        Ok(text)
    } else {
        Err(text)
    }
}

/// `|a/b − 1|`.
pub fn rel(a: f64, b: f64) -> f64 {
    (a / b - 1.0).abs()
}

#[cfg(test)]
mod stress_tests {
    use super::*;

    /// The fast part of the suite: every fast case on every method passes,
    /// and `tests/STABILITY.md` lists each with the same result. With
    /// `SL_STRESS_LONG` set (`cargo xtask stress`) the long cases run too.
    #[test]
    fn stress_cases_pass_on_every_method_and_are_listed() {
        let long = stability::long_run();
        let rows = run(long);
        let failed: Vec<String> = rows
            .iter()
            .filter_map(|r| match &r.outcome {
                Outcome::Fail(why) => Some(format!("{} × {}: {why}", r.case, r.method)),
                _ => None,
            })
            .collect();
        assert!(failed.is_empty(), "stress cases failed:\n{}", failed.join("\n"));
        if std::env::var_os(stability::OUT_ENV).is_none() {
            let md = std::fs::read_to_string(workspace_root().join("tests/STABILITY.md")).unwrap_or_default();
            stability::check_listed(&rows, &md).unwrap();
        }
    }
}
