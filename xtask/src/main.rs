//! `cargo xtask`: the project's automation beyond `cargo build/test`.
//!
//! `main` only parses the command line and dispatches to a subcommand:
//! - `scenes [NAME...] [--out DIR]`: (re)write the generated glTF scenes
//!   (`scenes/NAME.gltf` + `.bin`, see `scenes.rs`) reproducibly; all of
//!   them unless some are named.
//! - `reference CONFIG [--spp N]`: a path-traced reference with its noise
//!   level (`regress.rs`, over `sl_measure::reference`).
//! - `regress [--bless]`: the regression renders of `configs/regress/`
//!   (`regress.rs`, over `sl_measure::regress`).
//! - `bench`: error at equal time for every scene and method, and the
//!   micro-benchmarks as ratios to their baselines (`bench.rs`).
//! - `stress [--out FILE]`: the numerical-stability suite with its long
//!   cases; writes `tests/STABILITY.md` (see `sl_testkit::stability`).
//! - `farm [--bin PATH]`: the farm recipes of `docs/farm.md` on a real
//!   one-node Slurm and the Kubernetes manifests run locally (`farm.rs`).
//! - `man [--out DIR]`: the man pages of the `secondlight` binary, which
//!   renders them from its own clap description (`secondlight man`).
//! - `bias [--references [--no-table] [--spp N] [--set K=V]... [SCENE...]] [--out FILE]`:
//!   the bias table against path-traced references; writes `tests/BIAS.md`
//!   (`bias_cmd.rs`, see `sl_testkit::bias`).

mod bench;
mod bias_cmd;
mod farm;
mod regress;

use sl_testkit::{scenes, stability, workspace_root};
use std::path::PathBuf;
use std::process::ExitCode;

const USAGE: &str = "\
usage: cargo xtask <command> [options]

commands:
  scenes [NAME...] [--out DIR]
                       write the generated glTF scenes (all, or those named)
                       into DIR (default: <workspace>/scenes)
  reference CONFIG [--spp N] [--set KEY=VALUE]... [--out REF.exr]
                       path-trace a reference (default 1024 spp, two halves
                       with their relMSE in REF.json; default out/references/)
  regress [--bless] [--spp N] [--out DIR] [NAME...]
                       render configs/regress/*.toml, compare with
                       tests/references/regress/, report in out/regress/;
                       --bless rewrites references (N spp, default 4096)
  bench [--width W] [--height H] [--steps N] [--ref-spp N] [--no-micro] [--out FILE]
                       error at equal time per scene and method, plus the
                       criterion micro-benchmarks as ratios (out/bench.md)
  stress [--out FILE]  run the numerical-stability suite, fast and long cases,
                       and write its report (default: <workspace>/tests/STABILITY.md)
  farm [--bin PATH]    the farm recipes of docs/farm.md end to end: Kubernetes
                       manifests run locally, Slurm scripts on a real one-node
                       Slurm (installed with apt-get when missing); builds the
                       release binary unless --bin gives one
  man [--out DIR]      write the man pages of secondlight (secondlight.1 and one
                       per subcommand) into DIR (default: <workspace>/target/man)
  bias [--references [--no-table] [--spp N] [--set K=V]... [SCENE...]] [--out FILE]
                       every bias scene x photon method x photon budget
                       against its path-traced reference (tests/references/bias/;
                       --references re-renders them first; --no-table stops
                       after them) -> tests/BIAS.md
  help                 print this message
";

fn main() -> ExitCode {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let (command, rest) = match args.split_first() {
        Some((command, rest)) => (command.as_str(), rest),
        None => return usage_error("no command given"),
    };
    let result = match command {
        "scenes" => cmd_scenes(rest),
        "reference" => regress::cmd_reference(rest),
        "regress" => regress::cmd_regress(rest),
        "bench" => bench::cmd_bench(rest),
        "stress" => cmd_stress(rest),
        "farm" => farm::cmd_farm(rest),
        "bias" => bias_cmd::cmd_bias(rest),
        "man" => cmd_man(rest),
        "help" | "--help" | "-h" => {
            print!("{USAGE}");
            Ok(())
        }
        other => return usage_error(&format!("unknown command `{other}`")),
    };
    match result {
        Ok(()) => ExitCode::SUCCESS,
        Err(CliError::Usage(message)) => usage_error(&message),
        Err(CliError::Failed(message)) => {
            eprintln!("xtask: error: {message}");
            ExitCode::FAILURE
        }
    }
}

/// Why a subcommand failed.
enum CliError {
    /// Bad command line: print the usage and exit with status 2.
    Usage(String),
    /// The command ran and failed: exit with status 1.
    Failed(String),
}

fn usage_error(message: &str) -> ExitCode {
    eprintln!("xtask: {message}\n\n{USAGE}");
    ExitCode::from(2)
}

/// The value after `flag`.
fn flag_value<'a>(args: &mut impl Iterator<Item = &'a String>, flag: &str) -> Result<String, CliError> {
    args.next()
        .cloned()
        .ok_or_else(|| CliError::Usage(format!("{flag} needs a value")))
}

/// Builds the release `secondlight` binary and returns its path.
fn release_binary() -> Result<PathBuf, CliError> {
    let root = workspace_root();
    let cargo = std::env::var_os("CARGO").unwrap_or_else(|| "cargo".into());
    println!("xtask: cargo build --release --bin secondlight");
    let status = std::process::Command::new(cargo)
        .current_dir(&root)
        .args(["build", "--release", "--bin", "secondlight"])
        .status()
        .map_err(|e| CliError::Failed(format!("cannot run cargo: {e}")))?;
    if !status.success() {
        return Err(CliError::Failed(
            "cargo build --release --bin secondlight failed".into(),
        ));
    }
    let target = std::env::var_os("CARGO_TARGET_DIR").map_or_else(|| root.join("target"), PathBuf::from);
    Ok(target.join("release/secondlight"))
}

/// `man [--out DIR]`: the binary writes its man pages (clap_mangen, from
/// the clap description it parses with, so they match what it accepts).
fn cmd_man(args: &[String]) -> Result<(), CliError> {
    let mut out = workspace_root().join("target/man");
    let mut args = args.iter();
    while let Some(arg) = args.next() {
        match arg.as_str() {
            "--out" => out = PathBuf::from(flag_value(&mut args, "--out")?),
            other => return Err(CliError::Usage(format!("man: unknown argument `{other}`"))),
        }
    }
    let status = std::process::Command::new(release_binary()?)
        .arg("man")
        .arg("--out")
        .arg(&out)
        .status()
        .map_err(|e| CliError::Failed(format!("cannot run secondlight man: {e}")))?;
    if !status.success() {
        return Err(CliError::Failed("secondlight man failed (see above)".into()));
    }
    println!("man: read them with `man -l {}/secondlight.1`", out.display());
    Ok(())
}

/// `scenes [NAME...] [--out DIR]`: writes the named scenes of
/// [`scenes::ALL`], or all of them.
fn cmd_scenes(args: &[String]) -> Result<(), CliError> {
    let mut out = workspace_root().join("scenes");
    let mut selected = Vec::new();
    let mut args = args.iter();
    while let Some(arg) = args.next() {
        match arg.as_str() {
            "--out" => {
                out = PathBuf::from(flag_value(&mut args, "--out")?);
            }
            flag if flag.starts_with('-') => {
                return Err(CliError::Usage(format!("scenes: unknown option `{flag}`")));
            }
            name => match scenes::ALL.iter().find(|s| s.name == name) {
                Some(spec) => selected.push(spec),
                None => {
                    let known: Vec<_> = scenes::ALL.iter().map(|s| s.name).collect();
                    return Err(CliError::Usage(format!(
                        "scenes: unknown scene `{name}` (known: {})",
                        known.join(", ")
                    )));
                }
            },
        }
    }
    if selected.is_empty() {
        selected.extend(scenes::ALL);
    }
    for spec in selected {
        let scene = (spec.build)();
        let written = scene
            .write(&out)
            .map_err(|e| CliError::Failed(format!("writing {} into {}: {e}", scene.name(), out.display())))?;
        println!(
            "wrote {} (+ {}): {} triangles",
            written.gltf.display(),
            written
                .bin
                .file_name()
                .map_or_else(String::new, |n| n.to_string_lossy().into_owned()),
            scene.triangle_count()
        );
    }
    Ok(())
}

/// `stress [--out FILE]`: runs both halves of the stability suite (the
/// render cases of `tests/src/stress`, the command-line cases of
/// `crates/secondlight/tests/stability_cli.rs`) with the long cases, one test
/// thread at a time so peak memory is per case, and writes the report.
fn cmd_stress(args: &[String]) -> Result<(), CliError> {
    let root = workspace_root();
    let mut out = root.join("tests/STABILITY.md");
    let mut args = args.iter();
    while let Some(arg) = args.next() {
        match arg.as_str() {
            "--out" => {
                out = PathBuf::from(
                    args.next()
                        .ok_or_else(|| CliError::Usage("--out needs a file".into()))?,
                );
            }
            other => return Err(CliError::Usage(format!("stress: unknown argument `{other}`"))),
        }
    }
    let rows_dir = std::env::temp_dir().join(format!("sl-stress-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&rows_dir);
    let cargo = std::env::var_os("CARGO").unwrap_or_else(|| "cargo".into());
    let mut ok = true;
    // `--workspace` with a target and a test filter each, not `-p`: one
    // package alone resolves other features and rebuilds the dependencies.
    for (target, filter) in [
        ("--lib", "stress_cases_pass_on_every_method"),
        ("--test=stability_cli", "fail_cleanly"),
    ] {
        println!("stress: cargo test --workspace {target} {filter} (long cases included)");
        let status = std::process::Command::new(&cargo)
            .current_dir(&root)
            .args([
                "test",
                "--workspace",
                target,
                "--",
                "--test-threads=1",
                "--nocapture",
                filter,
            ])
            .env(stability::OUT_ENV, &rows_dir)
            .env(stability::LONG_ENV, "1")
            .status()
            .map_err(|e| CliError::Failed(format!("cannot run cargo: {e}")))?;
        ok &= status.success();
    }
    let mut rows = stability::read_rows(&rows_dir).map_err(|e| CliError::Failed(e.to_string()))?;
    // Group by case (in the order cases first ran), methods in table order.
    let case_order: Vec<String> = rows.iter().fold(Vec::new(), |mut v, r| {
        if !v.contains(&r.case) {
            v.push(r.case.clone());
        }
        v
    });
    let key = |r: &stability::Row| {
        (
            case_order.iter().position(|c| *c == r.case),
            stability::METHODS.iter().position(|m| m.name == r.method),
        )
    };
    rows.sort_by_key(key);
    let cores = std::thread::available_parallelism().map_or(1, |n| n.get());
    let machine = format!(
        "Times are wall seconds on a {cores}-core machine shared with other builds (under load: \
         compare rows of one run, not runs)."
    );
    std::fs::write(&out, stability::markdown(&rows, &machine))
        .map_err(|e| CliError::Failed(format!("{}: {e}", out.display())))?;
    let _ = std::fs::remove_dir_all(&rows_dir);
    println!("wrote {} ({} rows)", out.display(), rows.len());
    if ok {
        Ok(())
    } else {
        Err(CliError::Failed("some stress cases failed: see the FAIL rows".into()))
    }
}
