//! sl-render: the driver behind the `secondlight` binary — TOML configs,
//! the plan of what to build, the parallel deterministic tile loop, EXR and
//! PNG output written atomically, error metrics, and the JSON report.
//!
//! It is glue: algorithms live in the crates below it (sl-geometry,
//! sl-scene, sl-gather); config parsing, files, threads and progress live
//! only here.
//!
//! ```
//! use sl_render::film::render_tiles;
//! use sl_gather::RayCounts;
//! use glam::Vec3;
//!
//! // Any per-sample function renders deterministically over tiles.
//! let (film, _counts, nonfinite) =
//!     render_tiles::<RayCounts, _>(8, 4, 2, 1, |p, _rng, _c| Vec3::splat(p.y.floor()), &|| {});
//! assert_eq!(film.get(3, 2), Vec3::splat(2.0));
//! assert_eq!(nonfinite, 0);
//! ```

pub mod config;
pub mod debug_image;
pub mod film;
pub mod interrupt;
pub mod metrics;
pub mod output;
pub mod pipeline;

pub use config::{Config, LoadedConfig, Method};
pub use film::Film;
pub use metrics::{ImageError, image_error};
pub use pipeline::{RenderOutcome, load_scene, render, render_loaded_scene};
