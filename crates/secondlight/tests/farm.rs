//! Farm steps through the real binary: `assemble` writes the PNG and a
//! merged report besides the EXR, and the scene digest that guards photon
//! files and tiles covers every file a scene names (regression: a changed
//! `my%20floor.png` did not invalidate a photon file).

mod common;

use common::{bin, temp_dir};
use std::path::{Path, PathBuf};
use std::process::Output;

const SCENES: &str = concat!(env!("CARGO_MANIFEST_DIR"), "/../../scenes");

fn ok(out: Output) -> Output {
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    out
}

fn failed(out: Output, expect: &[&str]) {
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert!(!out.status.success() && !stderr.contains("panicked"), "{stderr}");
    for e in expect {
        assert!(stderr.contains(e), "{stderr:?} lacks {e:?}");
    }
}

fn read(p: &Path) -> Vec<u8> {
    std::fs::read(p).unwrap_or_else(|e| panic!("{}: {e}", p.display()))
}

fn json(p: &Path) -> serde_json::Value {
    serde_json::from_slice(&read(p)).unwrap()
}

/// A small split render of the spotlight room, 3 rows of 16-px tiles.
fn spotlight(dir: &Path) -> PathBuf {
    let p = dir.join("c.toml");
    let text = format!(
        "scene = \"{SCENES}/spotlight-room.gltf\"\nseed = 3\n[image]\nwidth = 32\nheight = 48\nspp = 1\n\
         [photons]\nglobal = 10000\n[gather]\nstratified = 4\nexplicit = 8\n\
         [output]\nexr = \"out.exr\"\npng = \"out.png\"\nreport = \"out.json\"\n"
    );
    std::fs::write(&p, text).unwrap();
    p
}

#[test]
fn assemble_writes_the_png_and_a_report_of_the_tiles_summed() {
    let dir = temp_dir("farm-assemble");
    let c = spotlight(&dir);
    ok(bin().arg("render").arg(&c).output().unwrap());
    let photons = dir.join("pass1.slp");
    ok(bin()
        .arg("photons")
        .arg(&c)
        .arg("--out")
        .arg(&photons)
        .output()
        .unwrap());
    let load = format!("photons.load={}", photons.display());
    for i in 0..3 {
        let tile = format!("{i}/3");
        ok(bin()
            .arg("render")
            .arg(&c)
            .args(["--tile", &tile, "--set", &load, "--set", "output.exr=frame.exr"])
            .args(["--set", "output.report=frame.json"])
            .output()
            .unwrap());
    }
    let tiles: Vec<PathBuf> = (0..3).map(|i| dir.join(format!("frame.tile-{i}-of-3.exr"))).collect();
    let (exr, png, report) = (dir.join("frame.exr"), dir.join("frame.png"), dir.join("frame.json"));
    ok(bin()
        .arg("assemble")
        .args(&tiles)
        .arg("--out")
        .arg(&exr)
        .arg("--png")
        .arg(&png)
        .arg("--report")
        .arg(&report)
        .output()
        .unwrap());
    assert!(read(&exr) == read(&dir.join("out.exr")), "assembled EXR differs");
    assert!(read(&png) == read(&dir.join("out.png")), "assembled PNG differs");
    let (merged, full) = (json(&report), json(&dir.join("out.json")));
    assert_eq!(merged["tiles"]["count"], 3);
    assert_eq!(merged["tiles"]["each"].as_array().unwrap().len(), 3);
    assert_eq!(merged["counts"]["rays"]["camera"], full["counts"]["rays"]["camera"]);
    assert_eq!(merged["counts"]["photons"], full["counts"]["photons"]);
    let sum: f64 = (0..3)
        .map(|i| {
            json(&dir.join(format!("frame.tile-{i}-of-3.json")))["seconds"]["render"]
                .as_f64()
                .unwrap()
        })
        .sum();
    let got = merged["seconds"]["render"].as_f64().unwrap();
    assert!((got - sum).abs() < 1e-9, "{got} vs {sum}");

    // Without a tile's report, --report is refused before anything is written.
    std::fs::remove_file(dir.join("frame.tile-1-of-3.json")).unwrap();
    std::fs::remove_file(&exr).unwrap();
    let out = bin()
        .arg("assemble")
        .args(&tiles)
        .arg("--out")
        .arg(&exr)
        .arg("--report")
        .arg(&report)
        .output()
        .unwrap();
    failed(out, &["frame.tile-1-of-3.json", "output.report"]);
    assert!(!exr.exists(), "a refused assembly wrote the EXR");
}

/// The scene digest hashed a named file under its raw URI: `my%20floor.png`
/// was looked up as the file `my%20floor.png`, not found, and skipped, so
/// editing `my floor.png` kept the digest and an old photon file was used.
#[test]
fn a_changed_percent_encoded_image_invalidates_a_photon_file() {
    let dir = temp_dir("farm-digest");
    std::fs::copy(format!("{SCENES}/cornell-box.bin"), dir.join("cornell-box.bin")).unwrap();
    let mut scene: serde_json::Value =
        serde_json::from_slice(&read(Path::new(&format!("{SCENES}/cornell-box.gltf")))).unwrap();
    scene["images"] = serde_json::json!([{ "uri": "my%20floor.png" }]);
    std::fs::write(dir.join("room.gltf"), scene.to_string()).unwrap();
    std::fs::write(dir.join("my floor.png"), b"version 1").unwrap();
    let c = dir.join("c.toml");
    std::fs::write(
        &c,
        "scene = \"room.gltf\"\n[image]\nwidth = 8\nheight = 6\nspp = 1\n[photons]\nglobal = 2000\n\
         [gather]\nstratified = 2\nexplicit = 2\n[output]\nexr = \"out.exr\"\n",
    )
    .unwrap();
    let photons = dir.join("pass1.slp");
    ok(bin()
        .arg("photons")
        .arg(&c)
        .arg("--out")
        .arg(&photons)
        .output()
        .unwrap());
    let load = format!("photons.load={}", photons.display());
    let render = || bin().arg("render").arg(&c).args(["--set", &load]).output().unwrap();
    ok(render());

    std::fs::write(dir.join("my floor.png"), b"version 2").unwrap();
    failed(render(), &["pass1.slp", "different scene"]);

    std::fs::remove_file(dir.join("my floor.png")).unwrap();
    failed(
        render(),
        &["room.gltf", "\"my%20floor.png\"", "my floor.png", "fix the uri"],
    );
}

fn exr_of(dir: &Path, name: &str) -> String {
    format!("output.exr={}", dir.join(name).display())
}

/// `render --passes N` in one go equals `--passes M --checkpoint F` then
/// `--resume F --passes N` byte for byte, also when the first run is
/// stopped by SIGTERM (as Slurm does at a time limit) instead.
#[test]
fn a_resumed_render_equals_an_uninterrupted_one() {
    let dir = temp_dir("farm-resume");
    let c = spotlight(&dir);
    let render = |args: &[&str]| bin().arg("render").arg(&c).args(args).output().unwrap();
    let ck = dir.join("frame.slck");
    let ck_arg = ck.to_str().unwrap();
    ok(render(&["--passes", "4", "--set", &exr_of(&dir, "whole.exr")]));
    ok(render(&[
        "--passes",
        "2",
        "--checkpoint",
        ck_arg,
        "--set",
        &exr_of(&dir, "part.exr"),
    ]));
    let out = ok(render(&[
        "--resume",
        ck_arg,
        "--passes",
        "4",
        "--set",
        &exr_of(&dir, "resumed.exr"),
    ]));
    assert!(
        read(&dir.join("resumed.exr")) == read(&dir.join("whole.exr")),
        "resumed render differs: {}",
        String::from_utf8_lossy(&out.stderr)
    );
    let report = json(&dir.join("out.json"));
    assert_eq!(report["counts"]["passes"]["resumed"], 2);
    assert_eq!(report["counts"]["passes"]["total"], 4);
    // A checkpoint of another render is refused.
    failed(
        render(&["--resume", ck_arg, "--passes", "4", "--set", "seed=9"]),
        &["frame.slck", "another render"],
    );

    // SIGTERM mid-render: the finished passes are saved, exit 130.
    let ck2 = dir.join("term.slck");
    let child = bin()
        .arg("render")
        .arg(&c)
        .args(["--passes", "100000", "--checkpoint", ck2.to_str().unwrap()])
        .args(["--set", &exr_of(&dir, "never.exr")])
        .stderr(std::process::Stdio::piped())
        .spawn()
        .unwrap();
    // The first periodic checkpoint (after a few seconds of passes) says
    // the render is in its passes.
    let t = std::time::Instant::now();
    while !ck2.exists() && t.elapsed().as_secs() < 120 {
        std::thread::sleep(std::time::Duration::from_millis(100));
    }
    let kill = std::process::Command::new("kill")
        .args(["-TERM", &child.id().to_string()])
        .status()
        .unwrap();
    assert!(kill.success());
    let out = child.wait_with_output().unwrap();
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(130), "{stderr}");
    assert!(!dir.join("never.exr").exists(), "an interrupted render wrote its image");
    let done: u32 = stderr
        .split("after ")
        .nth(1)
        .and_then(|s| s.split(' ').next())
        .and_then(|n| n.parse().ok())
        .unwrap_or_else(|| panic!("no pass count in {stderr:?}"));
    let n = (done + 2).to_string();
    ok(render(&["--passes", &n, "--set", &exr_of(&dir, "whole2.exr")]));
    ok(render(&[
        "--resume",
        ck2.to_str().unwrap(),
        "--passes",
        &n,
        "--set",
        &exr_of(&dir, "resumed2.exr"),
    ]));
    assert!(
        read(&dir.join("resumed2.exr")) == read(&dir.join("whole2.exr")),
        "render resumed after SIGTERM ({done} passes) differs"
    );
}

/// `--time` renders passes until the budget and writes the image.
#[test]
fn a_time_budget_ends_in_an_image() {
    let dir = temp_dir("farm-time");
    let c = spotlight(&dir);
    let t = std::time::Instant::now();
    ok(bin().arg("render").arg(&c).args(["--time", "1.5"]).output().unwrap());
    assert!(t.elapsed().as_secs_f64() < 30.0);
    let report = json(&dir.join("out.json"));
    assert!(report["counts"]["passes"]["total"].as_u64().unwrap() >= 1, "{report}");
    assert!(dir.join("out.exr").exists());
}
