//! `cargo xtask bench`: one Markdown table (default `out/bench.md`).
//!
//! 1. Error at equal time: for every scene, a path-traced reference
//!    (`sl_measure::reference`) and `converge` curves of the three methods —
//!    the path tracer (`<scene>-path.toml`), traditional photon mapping and
//!    the split (`<scene>.toml` with `split.enabled` false / true) — at a
//!    small size; each curve's relMSE is read off at the same wall-time
//!    budgets by log–log interpolation between its points (values beyond a
//!    curve's ends are extrapolated along its end segment and marked `*`).
//! 2. Micro-benchmarks: the crates' own criterion benches are run (short
//!    measurement) and their results read from criterion's
//!    `estimates.json` — rays/s of `Bvh` against bare obvhs on the same
//!    rays, photons/s of `trace_photons` on 2 threads against 1, kNN/s of
//!    our `KdTree` against kiddo — each as a ratio to its baseline in the
//!    same run. Nothing is re-implemented here.

use crate::{CliError, flag_value, workspace_root};
use sl_measure::converge::{ConvergeCurve, ConvergeRun, ConvergeSettings, converge};
use sl_measure::reference::{render_reference, write_reference};
use std::fmt::Write as _;
use std::path::{Path, PathBuf};
use std::process::Command;

/// Scenes: name, path-traced config, photon config.
const SCENES: [(&str, &str, &str); 3] = [
    ("cornell-box", "cornell-box-path.toml", "cornell-box.toml"),
    ("spotlight-room", "spotlight-room-path.toml", "spotlight-room.toml"),
    ("sun-room", "sun-room-path.toml", "sun-room.toml"),
];

/// Micro-benchmarks: what, crate, bench, criterion filter, ours, baseline.
const MICRO: [(&str, &str, &str, &str, &str, &str); 5] = [
    (
        "rays/s closest hit, room (ours / bare obvhs)",
        "sl-geometry",
        "rays",
        "^room/",
        "room/closest/ours_full",
        "room/closest/bare_obvhs",
    ),
    (
        "rays/s occlusion, room (ours / bare obvhs)",
        "sl-geometry",
        "rays",
        "^room/",
        "room/occluded/ours",
        "room/occluded/bare_obvhs",
    ),
    (
        "photons/s traced, spotlight room (2 threads / 1)",
        "sl-photon",
        "photons",
        "^(knn|trace)/",
        "trace/spotlight_2t",
        "trace/spotlight_1t",
    ),
    (
        "kNN/s k=50, 1M photons, normal test (ours / kiddo, same filter)",
        "sl-photon",
        "photons",
        "^(knn|trace)/",
        "knn/ours_normal_test",
        "knn/kiddo_within_visit_filtered",
    ),
    (
        "kNN/s k=50, 1M photons, accept all (ours / kiddo)",
        "sl-photon",
        "photons",
        "^(knn|trace)/",
        "knn/ours_accept_all",
        "knn/kiddo_nearest_n_within",
    ),
];

/// ln relMSE at `t` along a curve's (seconds, relMSE) points, and whether
/// it was extrapolated.
fn relmse_at(points: &[(f64, f64)], t: f64) -> Option<(f64, bool)> {
    let mut p: Vec<(f64, f64)> = points
        .iter()
        .filter(|(x, y)| *x > 0.0 && *y > 0.0)
        .map(|(x, y)| (x.ln(), y.ln()))
        .collect();
    p.sort_by(|a, b| a.0.total_cmp(&b.0));
    if p.len() < 2 {
        return None;
    }
    let lt = t.ln();
    let i = p.windows(2).position(|w| lt <= w[1].0).unwrap_or(p.len() - 2);
    let (a, b) = (p[i], p[i + 1]);
    let f = if b.0 > a.0 { (lt - a.0) / (b.0 - a.0) } else { 0.0 };
    Some(((a.1 + f * (b.1 - a.1)).exp(), lt < p[0].0 || lt > p[p.len() - 1].0))
}

struct Options {
    width: u32,
    height: u32,
    steps: u32,
    ref_spp: u32,
    micro: bool,
    out: PathBuf,
}

/// `bench [--width W] [--height H] [--steps N] [--ref-spp N] [--no-micro] [--out FILE]`.
pub fn cmd_bench(args: &[String]) -> Result<(), CliError> {
    let root = workspace_root();
    let mut o = Options {
        width: 64,
        height: 48,
        steps: 4,
        ref_spp: 2048,
        micro: true,
        out: root.join("out/bench.md"),
    };
    let mut it = args.iter();
    let num = |v: String, f: &str| {
        v.parse::<u32>()
            .map_err(|_| CliError::Usage(format!("{f} needs a whole number")))
    };
    while let Some(a) = it.next() {
        match a.as_str() {
            "--width" => o.width = num(flag_value(&mut it, a)?, a)?,
            "--height" => o.height = num(flag_value(&mut it, a)?, a)?,
            "--steps" => o.steps = num(flag_value(&mut it, a)?, a)?,
            "--ref-spp" => o.ref_spp = num(flag_value(&mut it, a)?, a)?,
            "--no-micro" => o.micro = false,
            "--out" => o.out = PathBuf::from(flag_value(&mut it, a)?),
            f => return Err(CliError::Usage(format!("bench: unknown option `{f}`"))),
        }
    }
    let mut md = format!(
        "# secondlight bench\n\nCommand: `cargo xtask bench --width {} --height {} --steps {} --ref-spp {}`. \
         Wall times on this machine in this run (noisy when it is shared); compare ratios within the run.\n\n",
        o.width, o.height, o.steps, o.ref_spp
    );
    md += &equal_time_table(&root, &o)?;
    if o.micro {
        md += &micro_table(&root)?;
    }
    sl_render::output::write_atomically(&o.out, |tmp| {
        std::fs::write(tmp, &md).map_err(|e| sl_render::RenderError::io(&o.out, "cannot write", e))
    })
    .map_err(|e| CliError::Failed(e.into()))?;
    print!("{md}");
    eprintln!("wrote {}", o.out.display());
    Ok(())
}

fn equal_time_table(root: &Path, o: &Options) -> Result<String, CliError> {
    let size = vec![format!("image.width={}", o.width), format!("image.height={}", o.height)];
    let mut md = format!(
        "## Error at equal time ({}×{})\n\nrelMSE against a {}-spp path-traced reference at the same wall-time \
         budgets T1 (the latest first point of the three curves) and T2 (the earliest last point); `*` = \
         extrapolated. Each curve doubles its samples (path: {} points from 4 spp; photon: {} points from 1 spp with 12 \
         stratified + 57 explicit gather rays, the Fig. 3 ratio, 200k photons). Slope: fitted ln relMSE / ln s.\n\n\
         | scene | method | T1 (s) | relMSE @ T1 | T2 (s) | relMSE @ T2 | slope | reference noise |\n\
         |---|---|---|---|---|---|---|---|\n",
        o.width,
        o.height,
        o.ref_spp,
        o.steps + 4,
        o.steps
    );
    let photon = [
        "image.spp=1",
        "gather.stratified=12",
        "gather.explicit=57",
        "photons.global=200000",
    ];
    for (scene, path_cfg, photon_cfg) in SCENES {
        let (path_cfg, photon_cfg) = (
            root.join("configs").join(path_cfg),
            root.join("configs").join(photon_cfg),
        );
        let reference = render_reference(&path_cfg, &size, o.ref_spp).map_err(|e| CliError::Failed(e.into()))?;
        let ref_path = root.join("out/bench").join(format!("{scene}-reference.exr"));
        write_reference(&reference, &ref_path).map_err(|e| CliError::Failed(e.into()))?;
        let with = |extra: &[&str]| -> Vec<String> {
            size.iter()
                .cloned()
                .chain(extra.iter().map(|s| s.to_string()))
                .collect()
        };
        // The path tracer is cheap per point: four more doublings let its
        // curve reach the photon methods' budgets.
        let runs = [
            ("path", &path_cfg, with(&["image.spp=4"]), o.steps + 4),
            (
                "traditional",
                &photon_cfg,
                with(&[&photon[..], &["split.enabled=false"]].concat()),
                o.steps,
            ),
            (
                "split",
                &photon_cfg,
                with(&[&photon[..], &["split.enabled=true"]].concat()),
                o.steps,
            ),
        ];
        let mut curves: Vec<ConvergeCurve> = Vec::new();
        for (label, config, sets, steps) in runs {
            let mut run = ConvergeRun::new(config, &sets);
            run.label = label.into();
            let settings = ConvergeSettings {
                runs: vec![run],
                reference: ref_path.clone(),
                sweeps: Vec::new(),
                steps,
            };
            let mut c = converge(&settings, |run, p| {
                eprintln!(
                    "{scene} {} {:.3} s relMSE {:.4e}",
                    run.label, p.seconds["total"], p.error.relmse
                )
            })
            .map_err(|e| CliError::Failed(e.into()))?;
            curves.append(&mut c);
        }
        let pts: Vec<Vec<(f64, f64)>> = curves.iter().map(|c| c.relmse_against_time()).collect();
        let first = |p: &Vec<(f64, f64)>| p.first().map_or(0.0, |x| x.0);
        let last = |p: &Vec<(f64, f64)>| p.last().map_or(0.0, |x| x.0);
        let t1 = pts.iter().map(first).fold(0.0, f64::max);
        let t2 = pts.iter().map(last).fold(f64::INFINITY, f64::min).max(t1);
        for (c, p) in curves.iter().zip(&pts) {
            let cell = |t: f64| match relmse_at(p, t) {
                Some((e, extra)) => format!("{e:.3e}{}", if extra { "*" } else { "" }),
                None => "–".into(),
            };
            let _ = writeln!(
                md,
                "| {scene} | {} | {t1:.2} | {} | {t2:.2} | {} | {} | {:.1e} |",
                c.run.label,
                cell(t1),
                cell(t2),
                c.slope().map_or("–".into(), |s| format!("{s:.2}")),
                reference.estimated_relmse()
            );
        }
    }
    Ok(md + "\n")
}

/// Median seconds per iteration and elements per iteration of every
/// criterion benchmark under `dir`, by full id.
fn criterion_results(dir: &Path, out: &mut std::collections::BTreeMap<String, (f64, f64)>) {
    let Ok(entries) = std::fs::read_dir(dir) else { return };
    for e in entries.flatten() {
        let p = e.path();
        if p.is_dir() {
            criterion_results(&p, out);
        } else if p.file_name().is_some_and(|n| n == "benchmark.json") && p.parent().is_some_and(|d| d.ends_with("new"))
        {
            let read = |p: &Path| -> Option<serde_json::Value> {
                serde_json::from_str(&std::fs::read_to_string(p).ok()?).ok()
            };
            let (Some(b), Some(est)) = (read(&p), read(&p.with_file_name("estimates.json"))) else {
                continue;
            };
            let (Some(id), Some(ns)) = (b["full_id"].as_str(), est["median"]["point_estimate"].as_f64()) else {
                continue;
            };
            let elements = b["throughput"]["Elements"].as_f64().unwrap_or(1.0);
            out.insert(id.to_owned(), (ns * 1e-9, elements));
        }
    }
}

fn micro_table(root: &Path) -> Result<String, CliError> {
    let target = std::env::var_os("CARGO_TARGET_DIR").map_or_else(|| root.join("target"), PathBuf::from);
    let criterion_dir = target.join("criterion");
    let _ = std::fs::remove_dir_all(&criterion_dir);
    let mut done = Vec::new();
    for (_, krate, bench, filter, _, _) in MICRO {
        if done.contains(&(krate, bench)) {
            continue;
        }
        done.push((krate, bench));
        eprintln!("running cargo bench -p {krate} --bench {bench} -- {filter}");
        let status = Command::new(std::env::var("CARGO").unwrap_or_else(|_| "cargo".into()))
            .current_dir(root)
            .args(["bench", "-p", krate, "--bench", bench, "--", filter])
            .args(["--warm-up-time", "0.5", "--measurement-time", "1"])
            .status()
            .map_err(|e| CliError::Failed(format!("cannot run cargo bench: {e}")))?;
        if !status.success() {
            return Err(CliError::Failed(format!(
                "cargo bench -p {krate} --bench {bench} failed"
            )));
        }
    }
    let mut results = Default::default();
    criterion_results(&criterion_dir, &mut results);
    let mut md = String::from(
        "## Micro-benchmarks\n\nCriterion medians of the crates' own benches (`cargo bench -p sl-geometry --bench rays`, \
         `cargo bench -p sl-photon --bench photons`), run here with short measurements; ratio = ours / baseline \
         throughput, both measured in this run.\n\n| benchmark | ours (M/s) | baseline (M/s) | ratio |\n|---|---|---|---|\n",
    );
    for (what, _, _, _, ours, base) in MICRO {
        let rate = |id: &str| results.get(id).map(|(s, n)| n / s / 1e6);
        match (rate(ours), rate(base)) {
            (Some(a), Some(b)) => {
                let _ = writeln!(md, "| {what} | {a:.3} | {b:.3} | {:.2} |", a / b);
            }
            _ => {
                let _ = writeln!(
                    md,
                    "| {what} | – | – | missing: `{ours}` or `{base}` not in criterion's output |"
                );
            }
        }
    }
    Ok(md)
}
