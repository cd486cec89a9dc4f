//! Helpers shared by the binary's end-to-end tests.

#![allow(dead_code)]

use std::path::PathBuf;
use std::process::Command;

/// The `secondlight` binary under test.
pub fn bin() -> Command {
    Command::new(env!("CARGO_BIN_EXE_secondlight"))
}

/// A fresh, empty temporary directory for test `name`.
pub fn temp_dir(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("sl-cli-{name}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    d
}
