//! sl-render: the driver library behind the `secondlight` binary — TOML
//! configs, the plan of what to build, the parallel deterministic tile
//! loop, EXR and PNG output written atomically, error metrics, and the JSON
//! report; and scale-out: batches that share stages (scene, pass 1) between
//! configs, photon files, and tiles for a render farm.
//!
//! It is glue: algorithms live in the crates below it (sl-geometry,
//! sl-scene, sl-photon, sl-split, sl-gather), which it alone ties to
//! config files, threads and output files. It must not depend on the
//! crates above it (sl-measure, secondlight) nor on a CLI, terminal or
//! plotting crate, and it never prints: progress and warnings go to an
//! [`progress::Observer`] that the caller installs.
//!
//! ```
//! use sl_render::film::{PixelStreams, Sampler, render_tiles};
//! use sl_gather::RayCounts;
//! use glam::Vec3;
//!
//! // Any per-sample function renders deterministically over tiles.
//! let streams = PixelStreams { seed: 1, sampler: Sampler::Sobol };
//! let (film, _counts, nonfinite) =
//!     render_tiles::<RayCounts, _>(8, 4, 2, streams, |p, _rng, _c| Vec3::splat(p.y.floor()), &|| {});
//! assert_eq!(film.get(3, 2), Vec3::splat(2.0));
//! assert_eq!(nonfinite, 0);
//! ```

pub mod aovs;
pub mod assembly;
pub mod batch;
pub mod cache_file;
pub mod cache_pass;
pub mod config;
pub mod debug_image;
pub mod display;
pub mod error;
pub mod film;
pub mod interrupt;
pub mod keyed_file;
pub mod metrics;
pub mod output;
pub mod passes;
pub mod photon_file;
pub mod pipeline;
pub mod progress;
pub mod progressive;
pub mod report;
pub mod scene_files;
pub mod stages;
pub mod tiles;

pub use config::{CommandLine, Config, LoadedConfig, Method};
pub use error::{Partial, RenderError};
pub use film::Film;
pub use metrics::{ImageError, image_error};
pub use pipeline::{
    Job, RenderOutcome, load_scene, read_reference, render, render_job, render_loaded_scene, render_prepared,
    write_cache_file, write_photon_file,
};
pub use report::Report;
pub use stages::{Pass1Key, Stages};
pub use tiles::{Tile, assemble};
