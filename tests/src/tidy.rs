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

/// docs/farm.md quotes every script and manifest of docs/farm/ verbatim:
/// a fenced block right after a line naming the file (`` `docs/farm/…`: ``)
/// equals the file, and every file there is quoted, so the recipe a reader
/// copies is the one `tests/farm/` runs.
#[test]
fn farm_docs_quote_their_scripts_verbatim() {
    let root = workspace_root();
    let doc = std::fs::read_to_string(root.join("docs/farm.md")).unwrap();
    let mut quoted = std::collections::BTreeMap::new();
    let mut lines = doc.lines().peekable();
    let mut named: Option<String> = None;
    while let Some(line) = lines.next() {
        if line.starts_with("```") {
            let mut block = String::new();
            for l in lines.by_ref() {
                if l.starts_with("```") {
                    break;
                }
                block.push_str(l);
                block.push('\n');
            }
            if let Some(name) = named.take() {
                quoted.insert(name, block);
            }
        } else if !line.trim().is_empty() {
            named = line
                .strip_prefix('`')
                .and_then(|l| l.strip_suffix("`:"))
                .filter(|n| n.starts_with("docs/farm/"))
                .map(str::to_owned);
        }
    }
    let mut files = Vec::new();
    for sub in ["docs/farm/slurm", "docs/farm/k8s"] {
        for entry in std::fs::read_dir(root.join(sub)).unwrap().flatten() {
            files.push(format!("{sub}/{}", entry.file_name().to_string_lossy()));
        }
    }
    files.sort();
    assert!(files.len() >= 8, "{files:?}");
    for f in &files {
        let text = std::fs::read_to_string(root.join(f)).unwrap();
        let q = quoted
            .get(f)
            .unwrap_or_else(|| panic!("docs/farm.md does not quote {f} (a line `{f}`: before a fenced block)"));
        assert!(
            *q == text,
            "docs/farm.md quotes {f} differently from the file; copy the file into the doc"
        );
    }
    for name in quoted.keys() {
        assert!(files.contains(name), "docs/farm.md quotes {name}, which does not exist");
    }
}
