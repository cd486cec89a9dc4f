//! The command line: clap's description of every subcommand and flag, from
//! which `completions` and `man` generate the shell completions and man
//! pages (so they cannot drift from what the binary accepts).

use clap::{Parser, Subcommand, ValueEnum};
use sl_render::RenderError;
use std::path::PathBuf;

#[derive(Parser)]
#[command(
    name = "secondlight",
    version,
    about = "A CPU renderer for scenes lit by strong secondary light sources"
)]
pub struct Cli {
    #[command(subcommand)]
    /// The subcommand.
    pub command: Command,
}

#[derive(Subcommand)]
pub enum Command {
    /// Render a config (writes the EXR, PNG and report it names), or a glTF
    /// scene with the config defaults (writes STEM.exr and STEM.png here).
    Render(RenderArgs),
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
        /// The PNG's exposure in stops (the config's output.exposure);
        /// default: from the image.
        #[arg(long, allow_negative_numbers = true)]
        exposure: Option<f32>,
        /// The PNG's view transform (the config's output.view).
        #[arg(long, value_enum, default_value_t = ViewArg::Filmic)]
        view: ViewArg,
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
    /// Write the PNG preview of a rendered EXR again, with another exposure
    /// or view (the EXR's R, G, B; no re-render).
    Preview {
        /// The linear EXR.
        exr: PathBuf,
        /// The PNG to write.
        #[arg(short = 'o', long = "output", value_name = "OUT.png")]
        out: PathBuf,
        /// Exposure in stops; default: from the image.
        #[arg(long, allow_negative_numbers = true)]
        exposure: Option<f32>,
        /// The view transform.
        #[arg(long, value_enum, default_value_t = ViewArg::Filmic)]
        view: ViewArg,
    },
    /// Print a shell completion script (e.g. `secondlight completions bash
    /// > /etc/bash_completion.d/secondlight`).
    Completions {
        /// The shell.
        #[arg(value_enum)]
        shell: clap_complete::Shell,
    },
    /// Write the man pages (secondlight.1 and one per subcommand) into a
    /// directory: what `cargo xtask man` runs.
    #[command(hide = true)]
    Man {
        /// The directory.
        #[arg(long, value_name = "DIR")]
        out: PathBuf,
    },
    /// Print a scene's triangles, materials, lights (with power) and bounds.
    Info {
        /// A .gltf or .glb file.
        scene: PathBuf,
    },
}

/// `secondlight render`'s input and flags.
#[derive(clap::Args)]
pub struct RenderArgs {
    /// A TOML config, or a .gltf/.glb scene.
    #[arg(value_name = "CONFIG.toml|SCENE.gltf")]
    pub input: PathBuf,
    /// The EXR to write (output.exr); the PNG preview goes beside it.
    #[arg(short = 'o', long = "output", value_name = "OUT.exr")]
    pub output: Option<PathBuf>,
    /// Camera rays per pixel (image.spp).
    #[arg(long, value_name = "N", value_parser = clap::value_parser!(u32).range(1..))]
    pub spp: Option<u32>,
    /// The integrator (integrator.method).
    #[arg(long, value_enum)]
    pub method: Option<MethodArg>,
    /// Worker threads, 0 for all cores (threads).
    #[arg(long, value_name = "N")]
    pub threads: Option<usize>,
    /// Override a config key, e.g. --set image.width=64 (repeatable).
    #[arg(long = "set", value_name = "KEY=VALUE")]
    pub set: Vec<String>,
    /// A reference EXR: adds relMSE and RMSE to the report.
    #[arg(long, value_name = "REF.exr")]
    pub reference: Option<PathBuf>,
    /// Render only tile I of N (0-based bands of 16-pixel tile rows),
    /// written as NAME.tile-I-of-N.exr beside output.exr; merge the
    /// tiles with `secondlight assemble`.
    #[arg(long, value_name = "I/N")]
    pub tile: Option<String>,
    /// Render progressive passes of image.spp samples per pixel until
    /// this many seconds have passed since the start (as `[image] time`).
    #[arg(long, value_name = "SECONDS")]
    pub time: Option<f64>,
    /// Render progressive passes until this many in all.
    #[arg(long, value_name = "N")]
    pub passes: Option<u32>,
    /// Save the accumulated passes here (atomically; also on SIGTERM).
    #[arg(long, value_name = "FILE")]
    pub checkpoint: Option<PathBuf>,
    /// Continue the progressive render saved in this checkpoint.
    #[arg(long, value_name = "FILE")]
    pub resume: Option<PathBuf>,
}

/// `--method`.
#[derive(Clone, Copy, Debug, ValueEnum)]
pub enum MethodArg {
    /// Photon mapping with final gathering (the split when it pays).
    Photon,
    /// The reference path tracer.
    Path,
}

impl From<MethodArg> for sl_render::Method {
    fn from(m: MethodArg) -> Self {
        match m {
            MethodArg::Photon => sl_render::Method::Photon,
            MethodArg::Path => sl_render::Method::Path,
        }
    }
}

/// `--view`.
#[derive(Clone, Copy, Debug, ValueEnum)]
pub enum ViewArg {
    /// ACES fit: highlights roll off to white.
    Filmic,
    /// Exposure then clamp.
    Clip,
}

impl From<ViewArg> for sl_render::display::View {
    fn from(v: ViewArg) -> Self {
        match v {
            ViewArg::Filmic => sl_render::display::View::Filmic,
            ViewArg::Clip => sl_render::display::View::Clip,
        }
    }
}

/// Writes the man pages of `cmd` and its visible subcommands into `dir`.
pub fn write_man_pages(cmd: clap::Command, dir: &std::path::Path) -> Result<Vec<PathBuf>, RenderError> {
    std::fs::create_dir_all(dir).map_err(|e| RenderError::io(dir, "cannot create the directory", e))?;
    let mut cmd = cmd;
    cmd.build(); // display names: `secondlight-render` and so on
    let mut pages = vec![cmd.clone()];
    pages.extend(cmd.get_subcommands().filter(|s| !s.is_hide_set()).cloned());
    let mut written = Vec::new();
    for page in pages {
        let man = clap_mangen::Man::new(page);
        let path = dir.join(man.get_filename());
        let mut roff = Vec::new();
        man.render(&mut roff)
            .map_err(|e| RenderError::io(&path, "cannot render", e))?;
        sl_render::output::write_atomically(&path, |tmp| {
            std::fs::write(tmp, &roff).map_err(|e| RenderError::io(&path, "cannot write", e))
        })?;
        written.push(path);
    }
    Ok(written)
}
