//! `secondlight batch CONFIG_OR_DIR...`: many configs in one process,
//! sharing what they have in common through [`Stages`] — the scene and its
//! BVH once per scene file, pass 1 once per pass-1 key — with progress per
//! job and overall as [`BatchEvent`]s for the caller to show, a summary
//! table, and failures kept to their own job.
//!
//! Jobs run in the order given (a directory contributes its `*.toml` files
//! in name order); a stage is dropped as soon as no later job needs it, so
//! memory holds one pass 1 at a time when jobs sharing one are adjacent.
//! An interrupt (Ctrl-C) is no job's failure: it ends the batch with
//! [`RenderError::Interrupted`].

use crate::config::LoadedConfig;
use crate::error::RenderError;
use crate::pipeline::{Job, RenderOutcome, render_job};
use crate::stages::{Pass1Source, Stages};
use std::collections::VecDeque;
use std::path::{Component, Path, PathBuf};
use std::time::Instant;

/// What one job of a batch did.
pub struct JobSummary {
    /// The config file.
    pub config: PathBuf,
    /// Wall seconds of the job.
    pub seconds: f64,
    /// relMSE against the reference, where one is set.
    pub relmse: Option<f64>,
    /// Where pass 1 came from: "traced", "reused", "loaded" or "-".
    pub pass1: &'static str,
    /// The files written.
    pub outputs: Vec<PathBuf>,
    /// The error, for a failed job.
    pub error: Option<RenderError>,
}

/// What a batch reports while it runs (the binary words and prints them).
pub enum BatchEvent<'a> {
    /// Several jobs write the same `file` (shown as in the table): the
    /// last one's file is kept.
    SharedOutput {
        /// The file.
        file: String,
        /// The configs of the jobs that write it.
        jobs: &'a [String],
    },
    /// Job `label` ended: `summary` says how; `elapsed` seconds of the
    /// batch so far and about `eta` to go.
    JobDone {
        /// `[i/n] config`.
        label: &'a str,
        /// What the job did.
        summary: &'a JobSummary,
        /// Seconds since the batch started.
        elapsed: f64,
        /// Estimated seconds to go.
        eta: f64,
    },
}

/// The configs named by `inputs`: files as given, directories as their
/// `*.toml` files in name order.
pub fn collect_configs(inputs: &[PathBuf]) -> Result<Vec<PathBuf>, RenderError> {
    let mut configs = Vec::new();
    for input in inputs {
        if input.is_dir() {
            let entries =
                std::fs::read_dir(input).map_err(|e| RenderError::io(input, "cannot list the directory", e))?;
            let mut found: Vec<PathBuf> = entries
                .filter_map(|e| e.ok().map(|e| e.path()))
                .filter(|p| p.extension().is_some_and(|x| x == "toml") && p.is_file())
                .collect();
            found.sort();
            if found.is_empty() {
                return Err(RenderError::file(input, "the directory holds no .toml config".into()));
            }
            configs.extend(found);
        } else {
            configs.push(input.clone());
        }
    }
    Ok(configs)
}

fn pass1_source(outcome: &RenderOutcome) -> &'static str {
    match outcome.pass1 {
        Some(Pass1Source::Traced) => "traced",
        Some(Pass1Source::Reused) => "reused",
        Some(Pass1Source::Loaded(_)) => "loaded",
        None => "-",
    }
}

fn outputs(loaded: &LoadedConfig) -> Vec<PathBuf> {
    let o = &loaded.config.output;
    [&o.exr, &o.png, &o.report].into_iter().flatten().cloned().collect()
}

/// Warns once per file that several jobs write: the last one wins.
fn warn_shared_outputs(
    configs: &[PathBuf],
    loaded: &[Result<LoadedConfig, RenderError>],
    on_event: &mut impl FnMut(BatchEvent),
) {
    let mut writers: Vec<(PathBuf, Vec<String>)> = Vec::new();
    for (path, cfg) in configs.iter().zip(loaded) {
        for out in cfg.iter().flat_map(outputs) {
            match writers.iter_mut().find(|(o, _)| *o == out) {
                Some((_, jobs)) => jobs.push(shown(path)),
                None => writers.push((out, vec![shown(path)])),
            }
        }
    }
    for (out, jobs) in writers.iter().filter(|(_, jobs)| jobs.len() > 1) {
        on_event(BatchEvent::SharedOutput { file: shown(out), jobs });
    }
}

/// Runs every config of `inputs` with the overrides `sets`, sharing stages.
/// `on_event` sees the warnings and each job as it ends (and each job's
/// tiles go to the installed [`crate::progress::Observer`]); returns one
/// summary per config, failed ones included; an interrupt ends it with
/// that error.
pub fn run_batch(
    inputs: &[PathBuf],
    sets: &[String],
    mut on_event: impl FnMut(BatchEvent),
) -> Result<Vec<JobSummary>, RenderError> {
    let configs = collect_configs(inputs)?;
    // Jobs still to run, front first.
    let mut pending: VecDeque<Result<LoadedConfig, RenderError>> =
        configs.iter().map(|c| LoadedConfig::load(c, sets)).collect();
    warn_shared_outputs(&configs, pending.make_contiguous(), &mut on_event);
    let n = configs.len();
    let t_batch = Instant::now();
    let mut stages = Stages::default();
    let mut summaries = Vec::with_capacity(n);
    for (i, path) in configs.iter().enumerate() {
        let Some(cfg) = pending.pop_front() else { break };
        let label = format!("[{}/{n}] {}", i + 1, path.display());
        let t = Instant::now();
        let result: Result<(RenderOutcome, Vec<PathBuf>), RenderError> = cfg.and_then(|cfg| {
            let job = Job {
                loaded: &cfg,
                reference: None,
                tile: None,
                label: &label,
                progressive: None,
            };
            let run = std::panic::catch_unwind(std::panic::AssertUnwindSafe(|| render_job(&mut stages, &job)));
            let outcome =
                run.unwrap_or_else(|_| Err(RenderError::bug("the render panicked (a bug: please report it)")))?;
            Ok((outcome, outputs(&cfg)))
        });
        stages.retain_for(pending.iter().flatten().map(|l| &l.config));
        let seconds = t.elapsed().as_secs_f64();
        let summary = match result {
            Ok((outcome, outputs)) => JobSummary {
                config: path.clone(),
                seconds,
                relmse: outcome.error.as_ref().map(|e| e.relmse),
                pass1: pass1_source(&outcome),
                outputs,
                error: None,
            },
            Err(e) if e.is_interrupted() => return Err(e),
            Err(e) => JobSummary {
                config: path.clone(),
                seconds,
                relmse: None,
                pass1: "-",
                outputs: Vec::new(),
                error: Some(e),
            },
        };
        let elapsed = t_batch.elapsed().as_secs_f64();
        let eta = elapsed / (i + 1) as f64 * (n - i - 1) as f64;
        on_event(BatchEvent::JobDone {
            label: &label,
            summary: &summary,
            elapsed,
            eta,
        });
        summaries.push(summary);
    }
    Ok(summaries)
}

/// `p` for the table, with `dir/..` folded lexically (`configs/x/../../out`
/// → `out`).
fn shown(p: &Path) -> String {
    let mut parts: Vec<Component> = Vec::new();
    for c in p.components() {
        match c {
            Component::ParentDir if matches!(parts.last(), Some(Component::Normal(_))) => {
                parts.pop();
            }
            Component::CurDir => {}
            c => parts.push(c),
        }
    }
    parts.iter().collect::<PathBuf>().display().to_string()
}

/// The summary table: job, seconds, relMSE, pass 1, outputs (or the error).
pub fn summary_table(summaries: &[JobSummary], total_seconds: f64) -> String {
    let width = summaries
        .iter()
        .map(|s| shown(&s.config).len())
        .max()
        .unwrap_or(3)
        .max(3);
    let mut t = format!(
        "{:<width$}  {:>8}  {:>10}  {:<7}  outputs\n",
        "job", "seconds", "relMSE", "pass 1"
    );
    for s in summaries {
        let relmse = s.relmse.map_or("-".to_owned(), |e| format!("{e:.4e}"));
        let last = match &s.error {
            Some(e) => format!("FAILED: {e}"),
            None => s.outputs.iter().map(|p| shown(p)).collect::<Vec<_>>().join(", "),
        };
        t += &format!(
            "{:<width$}  {:>8.2}  {:>10}  {:<7}  {last}\n",
            shown(&s.config),
            s.seconds,
            relmse,
            s.pass1
        );
    }
    let failed = summaries.iter().filter(|s| s.error.is_some()).count();
    t += &format!(
        "{} jobs: {} done, {failed} failed, {total_seconds:.2} s\n",
        summaries.len(),
        summaries.len() - failed
    );
    t
}
