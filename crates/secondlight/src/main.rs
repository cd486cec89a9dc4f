//! `secondlight`: render TOML-configured glTF scenes — one config, a batch
//! of them, or one tile of a render spread over a farm — compare images,
//! and measure error against run time (`converge`).
//!
//! The binary is glue: it parses the command line (clap), installs the
//! Ctrl-C / SIGTERM handler (ctrlc) and the progress bars (indicatif), and
//! words and prints what the libraries return; it is the only crate that
//! prints. Everything else is in sl-render (rendering) and sl-measure
//! (measuring); no other crate may depend on this one.

use clap::{Parser, Subcommand};
use std::io::IsTerminal;
use std::path::{Path, PathBuf};
use std::process::ExitCode;

#[derive(Parser)]
#[command(
    name = "secondlight",
    version,
    about = "A CPU renderer for scenes lit by strong secondary light sources"
)]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Subcommand)]
enum Command {
    /// Render one config (writes the EXR, PNG and report it names).
    Render {
        /// The TOML config.
        config: PathBuf,
        /// Override a config key, e.g. --set image.width=64 (repeatable).
        #[arg(long = "set", value_name = "KEY=VALUE")]
        set: Vec<String>,
        /// A reference EXR: adds relMSE and RMSE to the report.
        #[arg(long, value_name = "REF.exr")]
        reference: Option<PathBuf>,
        /// Render only tile I of N (0-based bands of 16-pixel tile rows),
        /// written as NAME.tile-I-of-N.exr beside output.exr; merge the
        /// tiles with `secondlight assemble`.
        #[arg(long, value_name = "I/N")]
        tile: Option<String>,
        /// Render progressive passes of image.spp samples per pixel until
        /// this many seconds have passed since the start (as `[image] time`).
        #[arg(long, value_name = "SECONDS")]
        time: Option<f64>,
        /// Render progressive passes until this many in all.
        #[arg(long, value_name = "N")]
        passes: Option<u32>,
        /// Save the accumulated passes here (atomically; also on SIGTERM).
        #[arg(long, value_name = "FILE")]
        checkpoint: Option<PathBuf>,
        /// Continue the progressive render saved in this checkpoint.
        #[arg(long, value_name = "FILE")]
        resume: Option<PathBuf>,
    },
    /// Trace pass 1 of a config (photon maps, split, precomputed
    /// irradiance) and write it to a photon file for `photons.load`.
    Photons {
        /// The TOML config.
        config: PathBuf,
        /// Override a config key (repeatable).
        #[arg(long = "set", value_name = "KEY=VALUE")]
        set: Vec<String>,
        /// The photon file to write.
        #[arg(long, value_name = "FILE")]
        out: PathBuf,
    },
    /// Build the irradiance cache of a `gather.mode = "cache"` config (over
    /// the whole image) and write it to a cache file for
    /// `irradiance_cache.load`: the tiles of a farm then share one cache.
    Cache {
        /// The TOML config.
        config: PathBuf,
        /// Override a config key (repeatable).
        #[arg(long = "set", value_name = "KEY=VALUE")]
        set: Vec<String>,
        /// The cache file to write.
        #[arg(long, value_name = "FILE")]
        out: PathBuf,
    },
    /// Render many configs in one process, loading each scene once and
    /// reusing pass 1 between configs whose pass-1 settings agree.
    Batch {
        /// Config files, or directories of *.toml configs.
        #[arg(required = true, value_name = "CONFIG_OR_DIR")]
        inputs: Vec<PathBuf>,
        /// Override a key in every config (repeatable).
        #[arg(long = "set", value_name = "KEY=VALUE")]
        set: Vec<String>,
    },
    /// Merge the tile EXRs of `render --tile I/N` into the full image,
    /// checking that every tile of one render is there exactly once.
    Assemble {
        /// The tile EXRs (any order).
        #[arg(required = true, value_name = "TILE.exr")]
        tiles: Vec<PathBuf>,
        /// The full image to write.
        #[arg(long, value_name = "FULL.exr")]
        out: PathBuf,
        /// Also write the sRGB PNG preview.
        #[arg(long, value_name = "FULL.png")]
        png: Option<PathBuf>,
        /// The PNG's exposure in stops (the config's output.exposure).
        #[arg(long, default_value_t = 0.0, allow_negative_numbers = true)]
        exposure: f32,
        /// Also write one report merged from the tiles' reports (each
        /// NAME.tile-I-of-N.json beside its EXR): seconds and work summed.
        #[arg(long, value_name = "FULL.json")]
        report: Option<PathBuf>,
    },
    /// Print relMSE, RMSE and SSIM of image A against reference B; optionally
    /// write a false-colour difference image.
    Compare {
        /// The image.
        a: PathBuf,
        /// The reference.
        b: PathBuf,
        /// Where to write the difference PNG (red: A brighter, blue: darker).
        #[arg(long, value_name = "OUT.png")]
        diff: Option<PathBuf>,
    },
    /// Render configs at a series of budgets against one reference: a CSV,
    /// a log–log plot (SVG, PNG) of relMSE against seconds and a summary
    /// with each curve's fitted slope.
    Converge {
        /// The TOML configs (one curve each).
        #[arg(required = true)]
        configs: Vec<PathBuf>,
        /// The reference EXR (same size as the renders).
        #[arg(long, value_name = "REF.exr")]
        reference: PathBuf,
        /// Sweep a key instead of doubling the sample counts, e.g.
        /// --sweep image.spp=4,8,16 (repeatable; sweeps are zipped).
        #[arg(long = "sweep", value_name = "KEY=V1,V2,...")]
        sweeps: Vec<sl_measure::converge::Sweep>,
        /// Points of the default series (image.spp, gather.stratified and
        /// gather.explicit doubled at each).
        #[arg(long, default_value_t = 5)]
        steps: u32,
        /// Override a key of every config (repeatable).
        #[arg(long = "set", value_name = "KEY=VALUE")]
        set: Vec<String>,
        /// Output directory (converge.csv, .svg, .png, .md).
        #[arg(long, value_name = "DIR", default_value = "out/converge")]
        out: PathBuf,
    },
    /// Print a scene's triangles, materials, lights (with power) and bounds.
    Info {
        /// A .gltf or .glb file.
        scene: PathBuf,
    },
}

fn run(cli: Cli) -> Result<(), String> {
    match cli.command {
        Command::Render {
            config,
            set,
            reference,
            tile,
            time,
            passes,
            checkpoint,
            resume,
        } => {
            let progressive = sl_render::progressive::Progressive {
                time,
                passes,
                checkpoint,
                resume,
            };
            render(&config, &set, reference.as_deref(), tile.as_deref(), progressive)
        }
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
            report,
        } => {
            let outputs = sl_render::assembly::FrameOutputs {
                exr: out.clone(),
                png: png.map(|p| (p, exposure)),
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
        Command::Info { scene } => {
            let s = sl_render::load_scene(&scene, 4, 3)?;
            print!("{}", s.summary());
            Ok(())
        }
    }
}

/// `secondlight render`: one config (or one tile of it), progressive when
/// a time, pass count or checkpoint asks; a line on stderr.
fn render(
    config: &Path,
    set: &[String],
    reference: Option<&Path>,
    tile: Option<&str>,
    mut progressive: sl_render::progressive::Progressive,
) -> Result<(), String> {
    let tile = tile.map(sl_render::Tile::parse).transpose()?;
    let loaded = sl_render::LoadedConfig::load(config, set)?;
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
    let secs = outcome.report["seconds"]["total"].as_f64().unwrap_or(0.0);
    let mut line = format!("rendered {} in {secs:.2} s", config.display());
    if let Some(t) = tile {
        line = format!(
            "rendered tile {}/{} of {} in {secs:.2} s",
            t.index,
            t.count,
            config.display()
        );
    }
    if let Some(e) = outcome.error {
        line += &format!(", relMSE {:.4e}, RMSE {:.4e}, SSIM {:.4}", e.relmse, e.rmse, e.ssim);
    }
    let n = outcome.report["counts"]["nonfinite_samples"].as_u64().unwrap_or(0);
    if n > 0 {
        line += &format!(" ({n} non-finite samples discarded)");
    }
    eprintln!("{line}");
    Ok(())
}

/// `secondlight batch`: progress on stderr, the summary table on stdout.
fn batch(inputs: &[PathBuf], set: &[String]) -> Result<(), String> {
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
        return Err(format!("{failed} of {} jobs failed (see the table)", summaries.len()));
    }
    Ok(())
}

/// `secondlight converge`: a line per point on stderr, the outputs in
/// `out`, the Markdown summary on stdout.
fn converge(settings: &sl_measure::converge::ConvergeSettings, out: &Path) -> Result<(), String> {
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

/// Progress bars on stderr (only when it is a terminal) and warnings
/// worded there: the observer of every render in this process.
struct Terminal;

impl sl_render::progress::Observer for Terminal {
    fn stage(&self, what: &str, unit: &str, len: u64) -> Box<dyn sl_render::progress::StageProgress> {
        if !std::io::stderr().is_terminal() {
            return Box::new(Bar(indicatif::ProgressBar::hidden()));
        }
        let bar = indicatif::ProgressBar::new(len);
        if let Ok(style) = indicatif::ProgressStyle::with_template(&format!(
            "{{msg}} [{{bar:40}}] {{pos}}/{{len}} {unit}, {{elapsed}} (eta {{eta}})"
        )) {
            bar.set_style(style.progress_chars("=> "));
        }
        bar.set_message(what.to_owned());
        Box::new(Bar(bar))
    }

    fn warning(&self, warning: &sl_render::progress::Warning) {
        use sl_render::progress::Warning;
        match warning {
            Warning::TileHasNoMetrics => {
                eprintln!("warning: --tile: a tile has no error metrics; they need the assembled image")
            }
            Warning::NoLights { scene } => eprintln!(
                "warning: {}: the scene has no lights; the image is black",
                scene.display()
            ),
        }
    }
}

struct Bar(indicatif::ProgressBar);

impl sl_render::progress::StageProgress for Bar {
    fn advance(&self) {
        self.0.inc(1);
    }

    fn finish(&self) {
        self.0.finish_and_clear();
    }
}

fn main() -> ExitCode {
    let cli = Cli::parse();
    if let Err(e) = ctrlc::set_handler(sl_render::interrupt::request) {
        eprintln!("warning: cannot install the Ctrl-C handler: {e}");
    }
    if let Err(e) = sl_render::progress::install(Box::new(Terminal)) {
        eprintln!("warning: {e}");
    }
    match run(cli) {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("error: {e}");
            if sl_render::interrupt::requested() {
                ExitCode::from(130) // the shell's code for "ended by SIGINT"
            } else {
                ExitCode::FAILURE
            }
        }
    }
}
