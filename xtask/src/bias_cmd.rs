//! `cargo xtask bias`: the bias table against path-traced references
//! (issue 12; the rows, contract and Markdown are `sl_testkit::bias`).
//!
//! `--references [--spp N] [--set KEY=VALUE]... [SCENE...]` first
//! path-traces the references of the named scenes (all without names) with
//! `sl_measure::reference` — two independent halves, their seeds from the
//! config's `seed` (`--set seed=N` for others, e.g. to check a reference
//! against an independent one) — and writes `tests/references/bias/<scene>.exr` with
//! its provenance and per-block noise in the `.json` beside it (and stops
//! there with `--no-table`, for a new scene's reference). Then, as
//! `cargo xtask stress` does, it runs the test `bias_rows_meet_the_contract`
//! of `secondlight-tests` with every row (`SL_BIAS_FULL`), one test thread,
//! collects the recorded rows and writes `tests/BIAS.md`.

use crate::{CliError, flag_value, workspace_root};
use sl_measure::reference::{render_reference, write_reference};
use sl_testkit::bias::{self, BiasScene, HalvesNoise, ReferenceLine};
use std::path::{Path, PathBuf};

/// `bias [--references [--no-table]] [--spp N] [--set KEY=VALUE]... [--out FILE] [SCENE...]`.
pub fn cmd_bias(args: &[String]) -> Result<(), CliError> {
    let root = workspace_root();
    let (mut references, mut table, mut spp, mut out, mut names, mut sets) =
        (false, true, None, root.join("tests/BIAS.md"), Vec::new(), Vec::new());
    let mut it = args.iter();
    while let Some(a) = it.next() {
        match a.as_str() {
            "--references" => references = true,
            "--no-table" => table = false,
            "--spp" => {
                spp = Some(
                    flag_value(&mut it, "--spp")?
                        .parse::<u32>()
                        .map_err(|_| CliError::Usage("--spp needs a whole number of samples per pixel".into()))?,
                )
            }
            "--out" => out = PathBuf::from(flag_value(&mut it, "--out")?),
            "--set" => sets.push(flag_value(&mut it, "--set")?),
            f if f.starts_with('-') => return Err(CliError::Usage(format!("bias: unknown option `{f}`"))),
            n => names.push(scene(n)?),
        }
    }
    if !references && (spp.is_some() || !names.is_empty() || !table || !sets.is_empty()) {
        return Err(CliError::Usage(
            "bias: --spp, --set, --no-table and scene names only go with --references".into(),
        ));
    }
    if references {
        let chosen: Vec<&BiasScene> = if names.is_empty() {
            bias::SCENES.iter().collect()
        } else {
            names
        };
        for s in chosen {
            write_bias_reference(&root, s, spp.unwrap_or(s.reference_spp), &sets)?;
        }
    }
    if table { run_table(&root, &out) } else { Ok(()) }
}

fn scene(name: &str) -> Result<&'static BiasScene, CliError> {
    bias::SCENES.iter().find(|s| s.name == name).ok_or_else(|| {
        let known: Vec<_> = bias::SCENES.iter().map(|s| s.name).collect();
        CliError::Usage(format!("bias: unknown scene `{name}` (known: {})", known.join(", ")))
    })
}

/// Path-traces one scene's reference and writes it with its noise.
fn write_bias_reference(root: &Path, s: &BiasScene, spp: u32, sets: &[String]) -> Result<(), CliError> {
    println!("bias: path-tracing the reference of {} at {spp} spp", s.name);
    // Run from the workspace root so the sidecar names relative paths.
    std::env::set_current_dir(root).map_err(|e| CliError::Failed(format!("{}: {e}", root.display())))?;
    let mut r = render_reference(Path::new(&s.config()), sets, spp).map_err(|e| CliError::Failed(e.into()))?;
    let [a, b] = &r.halves;
    let noise = HalvesNoise::from_halves(&a.pixels, &b.pixels, a.width, a.height);
    if let (Some(p), serde_json::Value::Object(extra)) = (r.provenance.as_object_mut(), noise.to_json()) {
        p.extend(extra);
    }
    let exr = root.join(s.reference());
    write_reference(&r, &exr).map_err(|e| CliError::Failed(e.into()))?;
    println!(
        "wrote {} (image-mean noise {:.3} %, largest block noise {:.2} %, {:.0} s)",
        exr.display(),
        100.0 * noise.mean,
        100.0 * noise.blocks.iter().copied().fold(0.0, f64::max),
        r.provenance["seconds"].as_f64().unwrap_or(0.0)
    );
    Ok(())
}

/// The committed references as the table's second part lists them.
fn reference_lines(root: &Path) -> Result<Vec<ReferenceLine>, String> {
    bias::SCENES
        .iter()
        .map(|s| {
            let json = root.join(s.reference()).with_extension("json");
            let fix = format!("run `cargo xtask bias --references {}`", s.name);
            let text = std::fs::read_to_string(&json).map_err(|e| format!("{}: {e} ({fix})", json.display()))?;
            let v: serde_json::Value =
                serde_json::from_str(&text).map_err(|e| format!("{}: {e} ({fix})", json.display()))?;
            let noise =
                HalvesNoise::from_json(&v).ok_or_else(|| format!("{}: no block noise ({fix})", json.display()))?;
            Ok(ReferenceLine {
                scene: s.name.into(),
                spp: v["spp"].as_u64().unwrap_or(0),
                noise,
                seconds: v["seconds"].as_f64().unwrap_or(0.0),
            })
        })
        .collect()
}

/// Runs every row through the test suite and writes the table.
fn run_table(root: &Path, out: &Path) -> Result<(), CliError> {
    let references = reference_lines(root).map_err(CliError::Failed)?;
    let rows_dir = std::env::temp_dir().join(format!("sl-bias-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&rows_dir);
    let cargo = std::env::var_os("CARGO").unwrap_or_else(|| "cargo".into());
    // `--workspace` with a test filter, not `-p secondlight-tests`: one
    // package alone resolves other features and rebuilds the dependencies;
    // the workspace's test build is what `cargo test --workspace` left.
    println!("bias: cargo test --workspace --lib bias_rows_meet_the_contract (every row)");
    let t = std::time::Instant::now();
    let status = std::process::Command::new(&cargo)
        .current_dir(root)
        .args(["test", "--workspace", "--lib", "--", "--test-threads=1", "--nocapture"])
        .arg("bias_rows_meet_the_contract")
        .env(bias::OUT_ENV, &rows_dir)
        .env(bias::FULL_ENV, "1")
        .status()
        .map_err(|e| CliError::Failed(format!("cannot run cargo: {e}")))?;
    let rows = bias::read_rows(&rows_dir).map_err(|e| CliError::Failed(e.to_string()))?;
    let _ = std::fs::remove_dir_all(&rows_dir);
    let cores = std::thread::available_parallelism().map_or(1, |n| n.get());
    let machine = format!(
        "Seconds are wall time of each render on a {cores}-core machine shared with other builds; the \
         whole table took {:.0} s.",
        t.elapsed().as_secs_f64()
    );
    std::fs::write(out, bias::markdown(&rows, &references, &machine))
        .map_err(|e| CliError::Failed(format!("{}: {e}", out.display())))?;
    let failed = rows.iter().filter(|r| r.result() != "pass").count();
    println!(
        "wrote {} ({} rows, {failed} failing the contract)",
        out.display(),
        rows.len()
    );
    if status.success() {
        Ok(())
    } else {
        Err(CliError::Failed(format!(
            "{failed} of {} bias rows break the contract: see {}",
            rows.len(),
            out.display()
        )))
    }
}
