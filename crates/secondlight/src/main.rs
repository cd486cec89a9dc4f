//! `secondlight`: render glTF scenes, directly or as TOML configs — one, a batch
//! of them, or one tile of a render spread over a farm — compare images,
//! and measure error against run time (`converge`).
//!
//! The binary is glue: it parses the command line (clap; `cli`, also the
//! source of the shell completions and man pages), installs the Ctrl-C /
//! SIGTERM handler (ctrlc) and the progress observer (`log`: indicatif bars
//! on a terminal, throttled lines in a log), and words and prints what the
//! libraries return; it is the only crate that prints. Everything else is in sl-render (rendering) and sl-measure
//! (measuring); no other crate may depend on this one.

mod cli;
mod log;

use clap::{CommandFactory, Parser};
use cli::{Cli, Command};
use sl_measure::MeasureError;
use sl_render::RenderError;
use std::path::{Path, PathBuf};
use std::process::ExitCode;

/// Why a command failed: a library's error as it is, or a batch's tally.
#[derive(Debug, thiserror::Error)]
enum Failure {
    #[error(transparent)]
    Render(#[from] RenderError),
    #[error(transparent)]
    Measure(#[from] MeasureError),
    #[error("{failed} of {jobs} jobs failed (see the table)")]
    Jobs { failed: usize, jobs: usize },
}

impl Failure {
    /// 130 for Ctrl-C/SIGTERM (the shell's code for "ended by SIGINT"; the
    /// farm recipes re-queue on it), 1 otherwise.
    fn exit_code(&self) -> ExitCode {
        let interrupted = match self {
            Failure::Render(e) => e.is_interrupted(),
            Failure::Measure(e) => e.is_interrupted(),
            Failure::Jobs { .. } => false,
        };
        if interrupted {
            ExitCode::from(130)
        } else {
            ExitCode::FAILURE
        }
    }
}

fn run(cli: Cli) -> Result<(), Failure> {
    match cli.command {
        Command::Render(args) => render(args),
        Command::Photons { config, set, out } => {
            let loaded = sl_render::LoadedConfig::load(&config, &set)?;
            eprintln!("{}", sl_render::write_photon_file(&loaded, &out)?);
            Ok(())
        }
        Command::Cache { config, set, out } => {
            let loaded = sl_render::LoadedConfig::load(&config, &set)?;
            eprintln!("{}", sl_render::write_cache_file(&loaded, &out)?);
            Ok(())
        }
        Command::Batch { inputs, set } => batch(&inputs, &set),
        Command::Assemble {
            tiles,
            out,
            png,
            exposure,
            view,
            report,
        } => {
            let preview = sl_render::display::Preview {
                view: view.into(),
                exposure,
            };
            let outputs = sl_render::assembly::FrameOutputs {
                exr: out.clone(),
                png: png.map(|p| (p, preview)),
                report,
            };
            let film = sl_render::assembly::assemble_frame(&tiles, &outputs)?;
            eprintln!(
                "assembled {} tiles into {} ({}×{})",
                tiles.len(),
                out.display(),
                film.width,
                film.height
            );
            Ok(())
        }
        Command::Compare { a, b, diff } => {
            let e = sl_measure::compare::compare_files(&a, &b, diff.as_deref())?;
            println!("relMSE {:.6e}\nRMSE {:.6e}\nSSIM {:.6}", e.relmse, e.rmse, e.ssim);
            Ok(())
        }
        Command::Converge {
            configs,
            reference,
            sweeps,
            steps,
            set,
            out,
        } => {
            let settings = sl_measure::converge::ConvergeSettings {
                runs: configs
                    .iter()
                    .map(|c| sl_measure::converge::ConvergeRun::new(c, &set))
                    .collect(),
                reference,
                sweeps,
                steps,
            };
            converge(&settings, &out)
        }
        Command::Preview {
            exr,
            out,
            exposure,
            view,
        } => {
            let film = sl_render::output::read_exr(&exr)?;
            let preview = sl_render::display::Preview {
                view: view.into(),
                exposure,
            };
            sl_render::output::write_png(&out, &film, &preview)?;
            eprintln!("wrote {}", out.display());
            Ok(())
        }
        Command::Completions { shell } => {
            clap_complete::generate(shell, &mut Cli::command(), "secondlight", &mut std::io::stdout());
            Ok(())
        }
        Command::Man { out } => {
            for page in cli::write_man_pages(Cli::command(), &out)? {
                eprintln!("wrote {}", page.display());
            }
            Ok(())
        }
        Command::Info { scene } => {
            let s = sl_render::load_scene(&scene, 4, 3)?;
            print!("{}", s.summary());
            Ok(())
        }
    }
}

/// `secondlight render`: one config or scene (or one tile of it),
/// progressive when a time, pass count or checkpoint asks; a line on stderr.
fn render(args: cli::RenderArgs) -> Result<(), Failure> {
    let mut progressive = sl_render::progressive::Progressive {
        time: args.time,
        passes: args.passes,
        checkpoint: args.checkpoint,
        resume: args.resume,
    };
    let command_line = sl_render::CommandLine {
        set: args.set,
        exr: args.output,
        spp: args.spp,
        method: args.method.map(Into::into),
        threads: args.threads,
    };
    let (input, reference) = (args.input.as_path(), args.reference.as_deref());
    let tile = args.tile.as_deref();
    let tile = tile.map(sl_render::Tile::parse).transpose()?;
    let loaded = sl_render::LoadedConfig::load_input(input, &command_line)?;
    progressive.time = progressive.time.or(loaded.config.image.time);
    if progressive.requested() {
        progressive.check()?;
    }
    let job = sl_render::Job {
        loaded: &loaded,
        reference,
        tile,
        label: "render",
        progressive: progressive.requested().then_some(&progressive),
    };
    let outcome = sl_render::render_job(&mut sl_render::Stages::default(), &job)?;
    let secs = outcome.report.seconds.total;
    let mut line = format!("rendered {} in {secs:.2} s", input.display());
    if let Some(t) = tile {
        line = format!(
            "rendered tile {}/{} of {} in {secs:.2} s",
            t.index,
            t.count,
            input.display()
        );
    }
    if let Some(e) = outcome.error {
        line += &format!(", relMSE {:.4e}, RMSE {:.4e}, SSIM {:.4}", e.relmse, e.rmse, e.ssim);
    }
    let n = outcome.report.counts.nonfinite_samples;
    if n > 0 {
        line += &format!(" ({n} non-finite samples discarded)");
    }
    eprintln!("{line}");
    Ok(())
}

/// `secondlight batch`: progress on stderr, the summary table on stdout.
fn batch(inputs: &[PathBuf], set: &[String]) -> Result<(), Failure> {
    use sl_render::batch::BatchEvent;
    let t = std::time::Instant::now();
    let summaries = sl_render::batch::run_batch(inputs, set, |event| match event {
        BatchEvent::SharedOutput { file, jobs } => eprintln!(
            "warning: {} jobs write {file} ({}): the last one's file is kept",
            jobs.len(),
            jobs.join(", ")
        ),
        BatchEvent::JobDone {
            label,
            summary,
            elapsed,
            eta,
        } => {
            let status = match &summary.error {
                None => format!("done in {:.2} s (pass 1 {})", summary.seconds, summary.pass1),
                Some(e) => format!("FAILED: {e}"),
            };
            eprintln!("{label}: {status} — batch {elapsed:.1} s elapsed, ~{eta:.0} s to go");
        }
    })?;
    print!(
        "{}",
        sl_render::batch::summary_table(&summaries, t.elapsed().as_secs_f64())
    );
    let failed = summaries.iter().filter(|s| s.error.is_some()).count();
    if failed > 0 {
        return Err(Failure::Jobs {
            failed,
            jobs: summaries.len(),
        });
    }
    Ok(())
}

/// `secondlight converge`: a line per point on stderr, the outputs in
/// `out`, the Markdown summary on stdout.
fn converge(settings: &sl_measure::converge::ConvergeSettings, out: &Path) -> Result<(), Failure> {
    use sl_measure::converge::{converge, summary_markdown, write_outputs};
    let curves = converge(settings, |run, p| {
        eprintln!(
            "{} [{}] {:.3} s: relMSE {:.4e}, RMSE {:.4e}, SSIM {:.4}",
            run.label,
            p.overrides.join(" "),
            p.seconds["total"],
            p.error.relmse,
            p.error.rmse,
            p.error.ssim
        )
    })?;
    let reference = &settings.reference;
    let title = format!(
        "relMSE against time, reference {}",
        reference.file_name().unwrap_or_default().to_string_lossy()
    );
    write_outputs(&curves, reference, out, &title)?;
    print!("{}", summary_markdown(&curves, reference));
    eprintln!("wrote {}/converge.{{csv,svg,png,md}}", out.display());
    Ok(())
}

fn main() -> ExitCode {
    let cli = Cli::parse();
    if let Err(e) = ctrlc::set_handler(sl_render::interrupt::request) {
        eprintln!("warning: cannot install the Ctrl-C handler: {e}");
    }
    if let Err(e) = sl_render::progress::install(Box::new(log::Console)) {
        eprintln!("warning: {e}");
    }
    match run(cli) {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("error: {e}");
            e.exit_code()
        }
    }
}
