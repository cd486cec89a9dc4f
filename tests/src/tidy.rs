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
        "sl-measure",
        "secondlight",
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

/// The `.rs` files of every crate's `src/` (library and binary code; tests,
/// benches and examples live beside `src/`), as paths relative to the root.
fn crate_sources() -> Vec<String> {
    let root = workspace_root();
    let mut files = Vec::new();
    for entry in std::fs::read_dir(root.join("crates")).unwrap().flatten() {
        let src = entry.path().join("src");
        if src.is_dir() {
            rust_files(&src, &mut files);
        }
    }
    let mut names: Vec<String> = files
        .iter()
        .map(|f| f.strip_prefix(&root).unwrap().to_string_lossy().replace('\\', "/"))
        .collect();
    names.sort();
    names
}

/// `text` with comments, string and character literals blanked out (newlines
/// kept), so braces and keywords in them do not count.
fn code_only(text: &str) -> String {
    let b = text.as_bytes();
    let mut out = Vec::with_capacity(b.len());
    let blank = |out: &mut Vec<u8>, s: &[u8]| out.extend(s.iter().map(|&c| if c == b'\n' { b'\n' } else { b' ' }));
    let mut i = 0;
    while i < b.len() {
        let rest = &b[i..];
        let ident_before = i > 0 && (b[i - 1].is_ascii_alphanumeric() || b[i - 1] == b'_');
        let end = if rest.starts_with(b"//") {
            rest.iter().position(|&c| c == b'\n').unwrap_or(rest.len())
        } else if rest.starts_with(b"/*") {
            rest.windows(2).position(|w| w == b"*/").map_or(rest.len(), |p| p + 2)
        } else if !ident_before && (rest.starts_with(b"r#") || rest.starts_with(b"r\"")) {
            let hashes = rest[1..].iter().take_while(|&&c| c == b'#').count();
            if rest.get(1 + hashes) == Some(&b'"') {
                let close: Vec<u8> = std::iter::once(b'"').chain(std::iter::repeat_n(b'#', hashes)).collect();
                let body = 2 + hashes;
                rest[body..]
                    .windows(close.len())
                    .position(|w| w == close)
                    .map_or(rest.len(), |p| body + p + close.len())
            } else {
                0
            }
        } else if rest[0] == b'"' {
            let mut j = 1;
            while j < rest.len() && rest[j] != b'"' {
                j += if rest[j] == b'\\' { 2 } else { 1 };
            }
            (j + 1).min(rest.len())
        } else if rest[0] == b'\'' {
            // A char literal ('x', '\n', '\u{..}'), not a lifetime ('a).
            match rest.get(1) {
                Some(b'\\') => rest[2..].iter().position(|&c| c == b'\'').map_or(0, |p| p + 3),
                Some(_) => {
                    let len = std::str::from_utf8(&rest[1..rest.len().min(5)])
                        .map_or(1, |s| s.chars().next().map_or(1, char::len_utf8));
                    if rest.get(1 + len) == Some(&b'\'') { len + 2 } else { 0 }
                }
                None => 0,
            }
        } else {
            0
        };
        if end > 0 {
            blank(&mut out, &rest[..end]);
            i += end;
        } else {
            out.push(b[i]);
            i += 1;
        }
    }
    String::from_utf8_lossy(&out).into_owned()
}

/// Every function with a body outside `#[cfg(test)]` modules: (name, line
/// of its `fn`, lines strictly between its braces).
fn function_lengths(text: &str) -> Vec<(String, usize, usize)> {
    let code = code_only(text);
    let mut out = Vec::new();
    // Open braces: (depth, Some((fn name, fn line, brace line)) for a fn body).
    let mut open: Vec<Option<(String, usize, usize)>> = Vec::new();
    let mut pending_fn: Option<(String, usize)> = None;
    let mut cfg_test = false;
    let mut test_depth: Option<usize> = None;
    let mut line = 1;
    let bytes = code.as_bytes();
    let mut i = 0;
    while i < bytes.len() {
        let c = bytes[i];
        let word_start = i == 0 || !(bytes[i - 1].is_ascii_alphanumeric() || bytes[i - 1] == b'_');
        if c == b'\n' {
            line += 1;
        } else if code[i..].starts_with("#[cfg(test)]") {
            cfg_test = true;
        } else if word_start && code[i..].starts_with("fn ") {
            let name: String = code[i + 3..]
                .trim_start()
                .chars()
                .take_while(|c| c.is_alphanumeric() || *c == '_')
                .collect();
            pending_fn = Some((name, line));
        } else if c == b'{' {
            if cfg_test && pending_fn.is_none() && test_depth.is_none() {
                test_depth = Some(open.len());
            }
            cfg_test = false;
            open.push(pending_fn.take().map(|(n, l)| (n, l, line)));
        } else if c == b'}' {
            if let Some(Some((name, fn_line, brace_line))) = open.pop()
                && test_depth.is_none()
            {
                out.push((name, fn_line, line.saturating_sub(brace_line + 1)));
            }
            if test_depth == Some(open.len()) {
                test_depth = None;
            }
        } else if c == b';' {
            pending_fn = None;
            cfg_test = false;
        }
        i += 1;
    }
    out
}

/// Longest body a library function may have.
const MAX_FUNCTION_LINES: usize = 100;

/// Today's functions over [`MAX_FUNCTION_LINES`] that are being reworked
/// on other branches (issue 13, after issue 12): this list may only shrink.
const LONG_FUNCTIONS: [(&str, &str); 2] = [
    ("crates/sl-render/src/pipeline.rs", "render_scene"),
    ("crates/sl-render/src/config.rs", "validate"),
];

/// No library function is over 100 lines (long argument lists and long
/// bodies hide a missing type or step), except the listed ones, each of
/// which must still be long (split one: take it off the list).
#[test]
fn no_function_over_100_lines() {
    let root = workspace_root();
    let mut long = Vec::new();
    for file in crate_sources() {
        let text = std::fs::read_to_string(root.join(&file)).unwrap();
        for (name, line, n) in function_lengths(&text) {
            if n > MAX_FUNCTION_LINES && !LONG_FUNCTIONS.contains(&(file.as_str(), name.as_str())) {
                long.push(format!("{file}:{line} `{name}` ({n} lines)"));
            }
        }
    }
    assert!(
        long.is_empty(),
        "functions over {MAX_FUNCTION_LINES} lines: {long:?}; split them"
    );
    for (file, name) in LONG_FUNCTIONS {
        let text = std::fs::read_to_string(root.join(file)).unwrap();
        let n = function_lengths(&text)
            .into_iter()
            .filter(|f| f.0 == name)
            .map(|f| f.2)
            .max();
        assert!(
            n.is_some_and(|n| n > MAX_FUNCTION_LINES),
            "{file} `{name}` is no longer over {MAX_FUNCTION_LINES} lines: remove it from LONG_FUNCTIONS"
        );
    }
}

#[test]
fn function_lengths_skip_strings_comments_and_tests() {
    let text = "fn a() {\n    let s = \"}{\";\n    // }\n    let c = '}';\n}\n\
                #[cfg(test)]\nmod tests {\n    fn t() {\n        x();\n    }\n}\nfn b<'a>(x: &'a str) {\n}\n";
    let found = function_lengths(text);
    assert_eq!(found, vec![("a".into(), 1, 3), ("b".into(), 12, 0)]);
}

/// Allowing clippy's too-many-arguments lint marks a missing context struct:
/// no file may (pass a struct that is a concept, as `SampleState` is).
const TOO_MANY_ARGUMENTS: [(&str, usize); 0] = [];

#[test]
fn no_new_too_many_arguments_allowances() {
    let root = workspace_root();
    let mut files = Vec::new();
    for dir in ["crates", "xtask", "tests/src"] {
        rust_files(&root.join(dir), &mut files);
    }
    let needle = ["clippy::", "too_many_arguments"].concat();
    let mut wrong = Vec::new();
    for f in &files {
        let name = f.strip_prefix(&root).unwrap().to_string_lossy().replace('\\', "/");
        let n = std::fs::read_to_string(f).unwrap().matches(&needle).count();
        let allowed = TOO_MANY_ARGUMENTS.iter().find(|(p, _)| *p == name).map_or(0, |a| a.1);
        if n != allowed {
            wrong.push(format!("{name}: {n} (allowed: {allowed})"));
        }
    }
    assert!(
        wrong.is_empty(),
        "allow({needle}) counts differ from TOO_MANY_ARGUMENTS: {wrong:?}. Pass a context struct instead of \
         adding one; lower the count where one was removed"
    );
}

/// ARCHITECTURE.md names every module (`name` in backticks, alone or as
/// `name::…`) and every crate (`crates/NAME`), so the code map stays whole.
#[test]
fn architecture_names_every_module() {
    let root = workspace_root();
    let map = std::fs::read_to_string(root.join("ARCHITECTURE.md")).unwrap();
    let mut missing = Vec::new();
    for file in crate_sources() {
        let path = std::path::Path::new(&file);
        let stem = path.file_stem().unwrap().to_string_lossy().into_owned();
        let krate = file.split('/').nth(1).unwrap();
        let name = match stem.as_str() {
            "lib" | "main" => {
                if !map.contains(&format!("crates/{krate}")) {
                    missing.push(format!("crates/{krate}"));
                }
                continue;
            }
            "mod" => path
                .parent()
                .unwrap()
                .file_name()
                .unwrap()
                .to_string_lossy()
                .into_owned(),
            _ => stem,
        };
        if !map.contains(&format!("`{name}`")) && !map.contains(&format!("`{name}::")) {
            missing.push(format!("{file} (`{name}`)"));
        }
    }
    assert!(missing.is_empty(), "ARCHITECTURE.md does not name: {missing:?}");
}
