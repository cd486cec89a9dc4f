//! sl-testkit (`publish = false`): what secondlight's tests and `cargo
//! xtask` share — the deterministic glTF writer ([`gltf_writer`], [`mesh`]),
//! the generated scenes ([`scenes`], with the bias table's in
//! [`bias_scenes`] and the glossy BSDFs' Mitsuba comparison in
//! [`glossy_scenes`]), χ² tests of direction samplers ([`chi2`]), the numerical-stability report format ([`stability`]),
//! the bias table's rows, contract and report format ([`bias`]), and what
//! those two reports share ([`report`]: rows as JSON lines, Markdown tables,
//! the typed `ReportError`).
//!
//! It must depend on no secondlight crate (only glam and serde_json), so
//! every crate's tests can dev-depend on it without a cycle: tests build
//! scenes with the same writer that `cargo xtask scenes` uses, and record
//! stability rows that `cargo xtask stress` gathers into `tests/STABILITY.md`.

pub mod bias;
pub mod bias_scenes;
pub mod chi2;
pub mod glossy_scenes;
pub mod gltf_writer;
pub mod mesh;
pub mod report;
pub mod scenes;
pub mod stability;

use std::path::{Path, PathBuf};

/// The workspace root (two levels above this crate's directory).
pub fn workspace_root() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .ancestors()
        .nth(2)
        .expect("sl-testkit lives in crates/ of the workspace")
        .to_path_buf()
}
