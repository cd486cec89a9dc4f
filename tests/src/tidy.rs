//! Repository invariants checked as tests (rust-analyzer's `tidy`).

use crate::workspace_root;
use std::path::Path;

fn rust_files(dir: &Path, out: &mut Vec<std::path::PathBuf>) {
    for entry in std::fs::read_dir(dir).unwrap().flatten() {
        let p = entry.path();
        if p.is_dir() {
            rust_files(&p, out);
        } else if p.extension().is_some_and(|e| e == "rs") {
            out.push(p);
        }
    }
}

/// Every source module opens with a `//!` doc comment saying its job.
#[test]
fn every_module_has_a_leading_doc_comment() {
    let root = workspace_root();
    let mut files = Vec::new();
    for dir in ["crates", "xtask/src", "tests/src"] {
        rust_files(&root.join(dir), &mut files);
    }
    let mut missing = Vec::new();
    for f in &files {
        let s = f.to_string_lossy();
        if s.contains("/benches/") || s.contains("/examples/") || s.contains("/tests/") && !s.contains("/tests/src/") {
            continue;
        }
        let text = std::fs::read_to_string(f).unwrap();
        let first = text
            .lines()
            .find(|l| !l.trim().is_empty() && !l.starts_with("#!"))
            .unwrap_or("");
        if !first.starts_with("//!") {
            missing.push(f.strip_prefix(&root).unwrap().display().to_string());
        }
    }
    assert!(missing.is_empty(), "modules without a leading //! doc: {missing:?}");
}

/// Lower crates never depend on higher ones.
#[test]
fn dependencies_flow_one_way() {
    let order = [
        "sl-geometry",
        "sl-scene",
        "sl-photon",
        "sl-split",
        "sl-gather",
        "sl-render",
    ];
    let root = workspace_root();
    for (i, krate) in order.iter().enumerate() {
        let manifest = std::fs::read_to_string(root.join("crates").join(krate).join("Cargo.toml")).unwrap();
        for higher in &order[i + 1..] {
            let dep = format!("\n{higher}");
            assert!(!manifest.contains(&dep), "{krate} depends on {higher}");
        }
    }
}

/// Every committed config (configs/ and its subfolders, such as
/// configs/regress/) parses and names a scene that exists.
#[test]
fn every_committed_config_loads() {
    fn visit(dir: &std::path::Path, n: &mut usize) {
        for entry in std::fs::read_dir(dir).unwrap().flatten() {
            let p = entry.path();
            if p.is_dir() {
                visit(&p, n);
            } else if p.extension().is_some_and(|e| e == "toml") {
                let cfg = sl_render::LoadedConfig::load(&p, &[]).unwrap_or_else(|e| panic!("{e}"));
                assert!(
                    cfg.config.scene.exists(),
                    "{}: scene {} is missing",
                    p.display(),
                    cfg.config.scene.display()
                );
                *n += 1;
            }
        }
    }
    let mut n = 0;
    visit(&workspace_root().join("configs"), &mut n);
    assert!(n >= 8);
}
