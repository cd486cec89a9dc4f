//! Scale-out through the real binary: tiles rendered by separate processes
//! and assembled equal the full render bit for bit; photon files are
//! reused exactly and rejected clearly when they do not fit; a batch
//! shares pass 1, renders what separate runs render, and survives a
//! failing job.

mod common;

use common::{bin, temp_dir};
use std::path::{Path, PathBuf};
use std::process::Output;

const SCENE: &str = concat!(env!("CARGO_MANIFEST_DIR"), "/../../scenes/spotlight-room.gltf");

/// A small split render of the spotlight room (4 rows of 16-px tiles).
fn config(dir: &Path, name: &str, extra: &str) -> PathBuf {
    let p = dir.join(name);
    let text = format!(
        "scene = \"{SCENE}\"\nseed = 3\n[image]\nwidth = 40\nheight = 64\nspp = 2\n[photons]\nglobal = 20000\n\
         [gather]\nstratified = 8\nexplicit = 16\n[output]\nexr = \"out.exr\"\nreport = \"out.json\"\n{extra}"
    );
    std::fs::write(&p, text).unwrap();
    p
}

fn run(args: &[&dyn AsRef<std::ffi::OsStr>]) -> Output {
    let mut c = bin();
    for a in args {
        c.arg(a);
    }
    c.output().unwrap()
}

fn ok(out: Output) -> Output {
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    out
}

/// A failed command: one `error:` line holding each of `expect`, no panic.
fn check_error(out: &Output, expect: &[&str]) {
    let stderr = common::messages(&out.stderr);
    assert!(!out.status.success(), "expected failure: {stderr}");
    assert!(!stderr.contains("panicked"), "{stderr}");
    assert!(
        stderr.starts_with("error: ") && stderr.trim_end().lines().count() == 1,
        "{stderr}"
    );
    for e in expect {
        assert!(stderr.contains(e), "{stderr:?} lacks {e:?}");
    }
}

fn read(p: &Path) -> Vec<u8> {
    std::fs::read(p).unwrap_or_else(|e| panic!("{}: {e}", p.display()))
}

/// The farm recipe with 4 local processes: pass 1 once into a photon file,
/// 4 tiles in parallel reading it, assemble; the result equals a full
/// render that traced its own photons, byte for byte.
#[test]
fn four_tile_processes_assemble_to_the_full_render() {
    let dir = temp_dir("tiles");
    let c = config(&dir, "c.toml", "");
    let photons = dir.join("pass1.slp");
    ok(run(&[&"photons", &c, &"--out", &photons]));
    let load = format!("photons.load={}", photons.display());
    let children: Vec<_> = (0..4)
        .map(|i| {
            bin()
                .arg("render")
                .arg(&c)
                .args(["--tile", &format!("{i}/4"), "--set", &load])
                .spawn()
                .unwrap()
        })
        .collect();
    for child in children {
        assert!(child.wait_with_output().unwrap().status.success());
    }
    let tiles: Vec<PathBuf> = (0..4).map(|i| dir.join(format!("out.tile-{i}-of-4.exr"))).collect();
    let report = String::from_utf8(read(&dir.join("out.tile-2-of-4.json"))).unwrap();
    assert!(
        report.contains("photons.load") && report.contains("\"rows\""),
        "{report}"
    );
    assert!(!dir.join("out.exr").exists(), "a tile must not write the full image");
    let assembled = dir.join("assembled.exr");
    ok(bin()
        .arg("assemble")
        .args(&tiles)
        .arg("--out")
        .arg(&assembled)
        .output()
        .unwrap());

    ok(run(&[&"render", &c]));
    let full = read(&dir.join("out.exr"));
    assert!(read(&assembled) == full, "assembled tiles differ from the full render");
    let report = String::from_utf8(read(&dir.join("out.json"))).unwrap();
    assert!(
        report.contains("high-energy voxels of"),
        "the test must exercise the split: {report}"
    );

    // Incomplete or mixed sets of tiles are refused.
    let out = bin()
        .arg("assemble")
        .args(&tiles[..3])
        .arg("--out")
        .arg(&assembled)
        .output()
        .unwrap();
    check_error(&out, &["tile(s) 3/4 missing"]);
    ok(run(&[
        &"render",
        &c,
        &"--tile",
        &"3/4",
        &"--set",
        &"seed=4",
        &"--set",
        &"output.exr=other.exr",
    ]));
    let mut mixed = tiles[..3].to_vec();
    mixed.push(dir.join("other.tile-3-of-4.exr"));
    let out = bin()
        .arg("assemble")
        .args(&mixed)
        .arg("--out")
        .arg(&assembled)
        .output()
        .unwrap();
    check_error(&out, &["not tiles of the same render", "other.tile-3-of-4.exr"]);
    assert!(read(&assembled) == full, "a refused assembly must keep the old output");
    check_error(&run(&[&"render", &c, &"--tile", &"0/5"]), &["at most 4 tiles"]);
}

/// A photon file that does not fit the config — other settings, another
/// scene, corrupted, truncated, another format — is an error naming the
/// file and the fix, and nothing is rendered.
#[test]
fn unfit_photon_files_are_rejected_clearly() {
    let dir = temp_dir("photon-file");
    let c = config(&dir, "c.toml", "");
    let good = dir.join("good.slp");
    ok(run(&[&"photons", &c, &"--out", &good]));
    let bytes = read(&good);
    let check = |name: &str, data: Option<Vec<u8>>, sets: &[&str], expect: &[&str]| {
        let file = dir.join(name);
        if let Some(d) = data {
            std::fs::write(&file, d).unwrap();
        }
        let mut cmd = bin();
        cmd.arg("render")
            .arg(&c)
            .args(["--set", &format!("photons.load={}", file.display())]);
        for s in sets {
            cmd.args(["--set", s]);
        }
        let out = cmd.output().unwrap();
        let mut expect = expect.to_vec();
        expect.extend([name, "secondlight photons CONFIG --out FILE"]);
        check_error(&out, &expect);
        assert!(!dir.join("out.exr").exists(), "{name}: rendered anyway");
    };
    check(
        "good.slp",
        None,
        &["photons.global=30000"],
        &["photons.global = 20000, but the config has photons.global = 30000"],
    );
    check("good.slp", None, &["seed=9"], &["photons.seed = 3", "photons.seed = 9"]);
    let cornell = concat!(env!("CARGO_MANIFEST_DIR"), "/../../scenes/cornell-box.gltf");
    check(
        "good.slp",
        None,
        &[&format!("scene=\"{cornell}\"")],
        &["different scene"],
    );
    let mut flipped = bytes.clone();
    let mid = flipped.len() / 2;
    flipped[mid] ^= 0x10;
    check("flipped.slp", Some(flipped), &[], &["corrupt", "checksum"]);
    check(
        "truncated.slp",
        Some(bytes[..bytes.len() - 100].to_vec()),
        &[],
        &["truncated"],
    );
    let mut future = bytes.clone();
    future[8] = 99;
    check("future.slp", Some(future), &[], &["version 99"]);
    check(
        "text.slp",
        Some(b"hello".to_vec()),
        &[],
        &["not a secondlight photon file"],
    );
    check("missing.slp", None, &[], &["cannot read"]);
    // The good file with the right config renders what tracing renders.
    let load = format!("photons.load={}", good.display());
    ok(run(&[
        &"render",
        &c,
        &"--set",
        &load,
        &"--set",
        &"output.exr=loaded.exr",
    ]));
    ok(run(&[&"render", &c]));
    assert!(read(&dir.join("loaded.exr")) == read(&dir.join("out.exr")));
}

/// A batch of configs differing in image, gather and output settings
/// traces pass 1 once, renders each job as a separate run would, and a
/// failing job fails only itself (and the exit code).
#[test]
fn a_batch_shares_pass1_and_survives_a_failing_job() {
    let dir = temp_dir("batch");
    let jobs = dir.join("jobs");
    std::fs::create_dir_all(&jobs).unwrap();
    let a = config(&jobs, "a.toml", "");
    // b: another size and gather, its own outputs.
    let text = std::fs::read_to_string(&a)
        .unwrap()
        // Another size at the same aspect: the default importance Eavg
        // looks through the camera, whose frame depends on the aspect.
        .replace("width = 40\nheight = 64", "width = 20\nheight = 32")
        .replace("explicit = 16", "explicit = 4\nselection = \"count\"")
        .replace("out.", "b.");
    let b = jobs.join("b.toml");
    std::fs::write(&b, text).unwrap();
    std::fs::write(jobs.join("c.toml"), "scene = \"missing.gltf\"\n").unwrap();
    let out = run(&[&"batch", &jobs]);
    let table = String::from_utf8_lossy(&out.stdout);
    assert!(!out.status.success(), "a failed job must fail the batch: {table}");
    check_error_tail(&out, "1 of 3 jobs failed");
    for want in [
        "a.toml",
        "b.toml",
        "c.toml",
        "traced",
        "reused",
        "FAILED",
        "missing.gltf",
        "b.exr",
    ] {
        assert!(table.contains(want), "table lacks {want}: {table}");
    }
    let batch_b = read(&jobs.join("b.exr"));
    ok(run(&[&"render", &b, &"--set", &"output.exr=alone.exr"]));
    assert!(
        batch_b == read(&jobs.join("alone.exr")),
        "a batch job differs from its separate render"
    );
}

/// Cache-mode jobs that differ only in their outputs share the irradiance
/// cache (its plan item says so) and give the image a separate render
/// gives; tiles of a cached render assemble to the full render.
#[test]
fn a_batch_shares_the_irradiance_cache_and_cached_tiles_assemble() {
    let dir = temp_dir("batch-cache");
    let cache = "[irradiance_cache]\nmin_spacing = 2.0\n";
    let a = config(&dir, "a.toml", cache);
    let text = std::fs::read_to_string(&a).unwrap();
    let text = text.replace("explicit = 16", "explicit = 16\nmode = \"cache\"");
    std::fs::write(&a, &text).unwrap();
    let b = dir.join("b.toml");
    std::fs::write(&b, text.replace("out.", "b.")).unwrap();
    ok(run(&[&"batch", &a, &b]));
    let report: serde_json::Value = serde_json::from_slice(&read(&dir.join("b.json"))).unwrap();
    let plan = report["plan"].as_array().unwrap();
    let item = plan.iter().find(|p| p["part"] == "irradiance cache").unwrap();
    assert_eq!(item["built"], true);
    assert!(item["reason"].as_str().unwrap().starts_with("reused"), "{item}");
    assert!(
        read(&dir.join("out.exr")) == read(&dir.join("b.exr")),
        "the shared cache changed the image"
    );
    for i in 0..2 {
        ok(run(&[&"render", &a, &"--tile", &format!("{i}/2")]));
    }
    let tiles: Vec<PathBuf> = (0..2).map(|i| dir.join(format!("out.tile-{i}-of-2.exr"))).collect();
    ok(run(&[
        &"assemble",
        &tiles[0],
        &tiles[1],
        &"--out",
        &dir.join("assembled.exr"),
    ]));
    assert!(
        read(&dir.join("assembled.exr")) == read(&dir.join("out.exr")),
        "cached tiles differ from the full render"
    );
}

/// The farm recipe with a shared cache: pass 1 into a photon file, the
/// irradiance cache into a cache file (`secondlight cache`), 4 tile
/// processes loading both, assemble; equal to the one-process render byte
/// for byte. A cache file that does not fit is an error naming the file,
/// what differs and the fix.
#[test]
fn tiles_loading_a_cache_file_assemble_to_the_full_render() {
    let dir = temp_dir("cache-file");
    let extra = "[irradiance_cache]\nmin_spacing = 2.0\n";
    let c = config(&dir, "c.toml", extra);
    let text = std::fs::read_to_string(&c).unwrap();
    std::fs::write(&c, text.replace("explicit = 16", "explicit = 16\nmode = \"cache\"")).unwrap();
    let photons = dir.join("pass1.slp");
    ok(run(&[&"photons", &c, &"--out", &photons]));
    let photons_load = format!("photons.load={}", photons.display());
    let cache = dir.join("cache.slc");
    let out = ok(run(&[&"cache", &c, &"--set", &photons_load, &"--out", &cache]));
    assert!(String::from_utf8_lossy(&out.stderr).contains("records"));
    let cache_load = format!("irradiance_cache.load={}", cache.display());
    let children: Vec<_> = (0..4)
        .map(|i| {
            bin()
                .arg("render")
                .arg(&c)
                .args([
                    "--tile",
                    &format!("{i}/4"),
                    "--set",
                    &photons_load,
                    "--set",
                    &cache_load,
                ])
                .spawn()
                .unwrap()
        })
        .collect();
    for child in children {
        assert!(child.wait_with_output().unwrap().status.success());
    }
    let report = String::from_utf8(read(&dir.join("out.tile-1-of-4.json"))).unwrap();
    assert!(report.contains("(irradiance_cache.load)"), "{report}");
    let tiles: Vec<PathBuf> = (0..4).map(|i| dir.join(format!("out.tile-{i}-of-4.exr"))).collect();
    let assembled = dir.join("assembled.exr");
    ok(bin()
        .arg("assemble")
        .args(&tiles)
        .arg("--out")
        .arg(&assembled)
        .output()
        .unwrap());
    ok(run(&[&"render", &c]));
    assert!(
        read(&assembled) == read(&dir.join("out.exr")),
        "tiles that loaded the cache file differ from the full render"
    );

    let bytes = read(&cache);
    let check = |name: &str, data: Option<Vec<u8>>, sets: &[&str], expect: &[&str]| {
        let file = dir.join(name);
        if let Some(d) = data {
            std::fs::write(&file, d).unwrap();
        }
        let mut cmd = bin();
        cmd.arg("render")
            .arg(&c)
            .args(["--set", &format!("irradiance_cache.load={}", file.display())])
            .args(["--set", "output.exr=unfit.exr"]);
        for s in sets {
            cmd.args(["--set", s]);
        }
        let mut expect = expect.to_vec();
        expect.extend([name, "secondlight cache CONFIG --out FILE"]);
        check_error(&cmd.output().unwrap(), &expect);
        assert!(!dir.join("unfit.exr").exists(), "{name}: rendered anyway");
    };
    check(
        "cache.slc",
        None,
        &["irradiance_cache.accuracy=0.3"],
        &["irradiance_cache.accuracy = 0.25, but the config has irradiance_cache.accuracy = 0.3"],
    );
    check(
        "cache.slc",
        None,
        // The aspect kept: it is part of pass 1 (split.eavg = "importance").
        &["image.width=50", "image.height=80"],
        &["image.width = 40", "image.width = 50"],
    );
    check(
        "cache.slc",
        None,
        &["photons.global=30000"],
        &["photons.global = 20000"],
    );
    let mut flipped = bytes.clone();
    let mid = flipped.len() / 2;
    flipped[mid] ^= 0x10;
    check("flipped.slc", Some(flipped), &[], &["corrupt", "checksum"]);
    check(
        "truncated.slc",
        Some(bytes[..bytes.len() - 100].to_vec()),
        &[],
        &["truncated"],
    );
    let mut future = bytes.clone();
    future[8] = 99;
    check("future.slc", Some(future), &[], &["version 99"]);
    check("pass1.slp", None, &[], &["not a secondlight irradiance cache file"]);
    // The command refuses a config without the cache.
    let out = run(&[&"cache", &c, &"--set", &"gather.mode=final", &"--out", &cache]);
    check_error(&out, &["gather.mode = \"final\"", "--set gather.mode=cache"]);
}

/// The last stderr line of a failed batch.
fn check_error_tail(out: &Output, expect: &str) {
    let stderr = String::from_utf8_lossy(&out.stderr);
    let last = stderr.trim_end().lines().last().unwrap_or("");
    assert!(last.starts_with("error: ") && last.contains(expect), "{stderr}");
}
