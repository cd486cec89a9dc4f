//! Helpers shared by the binary's integration tests: running `secondlight`,
//! scratch directories, configs, and the check that a failing run names
//! what it must and leaves every output as it was.

#![allow(dead_code, reason = "each test binary uses a subset")]

use std::path::{Path, PathBuf};
use std::process::Command;

/// The `secondlight` binary built for these tests.
pub fn bin() -> Command {
    Command::new(env!("CARGO_BIN_EXE_secondlight"))
}

/// An empty scratch directory for test `name`.
pub fn temp_dir(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("sl-cli-{name}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    d
}

/// Writes `dir/c.toml`: `scene`, a tiny image, `extra` and the three outputs.
pub fn config(dir: &Path, scene: &str, extra: &str) -> PathBuf {
    let p = dir.join("c.toml");
    std::fs::write(
        &p,
        format!(
            "scene = \"{scene}\"\n[image]\nwidth = 8\nheight = 6\nspp = 1\n{extra}\n[output]\nexr = \"out.exr\"\npng = \"out.png\"\nreport = \"out.json\"\n"
        ),
    )
    .unwrap();
    p
}

/// `stderr` without the progress lines a log gets (`secondlight: …`, see
/// the binary's `log` module): what is left are the messages.
pub fn messages(stderr: &[u8]) -> String {
    String::from_utf8_lossy(stderr)
        .lines()
        .filter(|l| !l.starts_with("secondlight: "))
        .map(|l| format!("{l}\n"))
        .collect()
}

/// Temporary files left in `dir` (an interrupted or failed write).
pub fn temporaries(dir: &Path) -> Vec<String> {
    std::fs::read_dir(dir)
        .unwrap()
        .filter_map(|e| e.ok())
        .map(|e| e.file_name().to_string_lossy().into_owned())
        .filter(|n| n.ends_with(".tmp"))
        .collect()
}

/// Runs `render CONFIG ARGS…` expecting failure: a one-line error naming
/// each of `expect`, a non-zero exit, no panic, the pre-existing output
/// untouched and no other output or temporary written.
pub fn check_fails(dir: &Path, config: &Path, args: &[&str], expect: &[&str]) -> Result<String, String> {
    std::fs::write(dir.join("out.exr"), b"old").unwrap();
    let _ = std::fs::remove_file(dir.join("out.png"));
    let _ = std::fs::remove_file(dir.join("out.json"));
    let out = bin().arg("render").arg(config).args(args).output().unwrap();
    let stderr = messages(&out.stderr);
    let fail = |why: &str| Err(format!("{why}: {stderr:?}"));
    if out.status.success() {
        return fail("expected failure, got success");
    }
    if stderr.contains("panicked") {
        return fail("panic");
    }
    if !stderr.starts_with("error: ") || stderr.trim_end().lines().count() != 1 {
        return fail("not one `error:` line");
    }
    if let Some(e) = expect.iter().find(|e| !stderr.contains(*e)) {
        return fail(&format!("lacks {e:?}"));
    }
    if std::fs::read(dir.join("out.exr")).unwrap() != b"old" {
        return fail("output overwritten");
    }
    if dir.join("out.png").exists() || dir.join("out.json").exists() {
        return fail("partial output written");
    }
    if !temporaries(dir).is_empty() {
        return fail("temporary file left");
    }
    Ok(stderr.trim_end().to_owned())
}
