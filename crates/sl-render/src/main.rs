//! `secondlight`: render TOML-configured glTF scenes.

use clap::{Parser, Subcommand};
use std::path::PathBuf;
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
    },
    /// Print a scene's triangles, materials, lights (with power) and bounds.
    Info {
        /// A .gltf or .glb file.
        scene: PathBuf,
    },
}

fn run(cli: Cli) -> Result<(), String> {
    match cli.command {
        Command::Render { config, set, reference } => {
            let loaded = sl_render::LoadedConfig::load(&config, &set)?;
            let outcome = sl_render::render(&loaded, reference.as_deref())?;
            let secs = outcome.report["seconds"]["total"].as_f64().unwrap_or(0.0);
            let mut line = format!("rendered {} in {secs:.2} s", config.display());
            if let Some(e) = outcome.error {
                line += &format!(", relMSE {:.4e}, RMSE {:.4e}", e.relmse, e.rmse);
            }
            let n = outcome.report["counts"]["nonfinite_samples"].as_u64().unwrap_or(0);
            if n > 0 {
                line += &format!(" ({n} non-finite samples discarded)");
            }
            eprintln!("{line}");
            Ok(())
        }
        Command::Info { scene } => {
            let s = sl_render::load_scene(&scene, 4, 3)?;
            print!("{}", s.summary());
            Ok(())
        }
    }
}

fn main() -> ExitCode {
    let cli = Cli::parse();
    if let Err(e) = sl_render::interrupt::install() {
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
