//! The `secondlight` binary's contract: a good config renders and reports;
//! bad input fails with a clear one-paragraph error naming the file, a
//! non-zero exit, no panic, and no output written or overwritten.

mod common;

use common::{bin, config, temp_dir};
use sl_testkit::gltf_writer::glb;
use std::path::{Path, PathBuf};

fn b64(data: &[u8]) -> String {
    const T: &[u8; 64] = b"ABCDEFGHIJKLMNOPQRSTUVWXYZabcdefghijklmnopqrstuvwxyz0123456789+/";
    let mut s = String::new();
    for c in data.chunks(3) {
        let n = (c[0] as u32) << 16 | (*c.get(1).unwrap_or(&0) as u32) << 8 | *c.get(2).unwrap_or(&0) as u32;
        for i in 0..4 {
            if i <= c.len() {
                s.push(T[(n >> (18 - 6 * i) & 63) as usize] as char);
            } else {
                s.push('=');
            }
        }
    }
    s
}

/// A floor triangle under a point light, as glTF JSON; `positions` and the
/// accessor `count` can be broken on purpose.
fn triangle_gltf(positions: [f32; 9], count: usize, extra_root: &str, buffer_uri: Option<&str>) -> (String, Vec<u8>) {
    let bytes: Vec<u8> = positions.iter().flat_map(|f| f.to_le_bytes()).collect();
    let uri = match buffer_uri {
        Some(u) => u.to_owned(),
        None => format!("data:application/octet-stream;base64,{}", b64(&bytes)),
    };
    let json = format!(
        r#"{{"asset":{{"version":"2.0"}},{extra_root}"extensionsUsed":["KHR_lights_punctual"],
"extensions":{{"KHR_lights_punctual":{{"lights":[{{"type":"point","intensity":10}}]}}}},
"scene":0,"scenes":[{{"nodes":[0,1]}}],
"nodes":[{{"mesh":0}},{{"translation":[0,1,0],"extensions":{{"KHR_lights_punctual":{{"light":0}}}}}}],
"meshes":[{{"primitives":[{{"attributes":{{"POSITION":0}}}}]}}],
"accessors":[{{"bufferView":0,"componentType":5126,"count":{count},"type":"VEC3","min":[-1,0,-1],"max":[1,0,1]}}],
"bufferViews":[{{"buffer":0,"byteLength":36}}],
"buffers":[{{"byteLength":36,"uri":"{uri}"}}]}}"#
    );
    (json, bytes)
}

const FLOOR: [f32; 9] = [-1.0, 0.0, -1.0, 0.0, 0.0, 1.0, 1.0, 0.0, -1.0];

/// A fresh temporary directory holding the floor scene as `t.gltf`.
fn floor_dir(name: &str) -> PathBuf {
    let dir = temp_dir(name);
    let (json, _) = triangle_gltf(FLOOR, 3, "", None);
    std::fs::write(dir.join("t.gltf"), json).unwrap();
    dir
}

/// Runs `render` expecting failure (see [`common::check_fails`]).
fn check_fails(dir: &Path, config: &Path, args: &[&str], expect: &[&str]) {
    common::check_fails(dir, config, args, expect).unwrap();
}

#[test]
fn a_good_config_writes_exr_png_and_report() {
    let dir = floor_dir("good");
    let c = config(&dir, "t.gltf", "");
    let out = bin()
        .arg("render")
        .arg(&c)
        .args(["--set", "image.spp=2"])
        .output()
        .unwrap();
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    let report: String = std::fs::read_to_string(dir.join("out.json")).unwrap();
    for key in [
        "\"seconds\"",
        "\"total\"",
        "\"plan\"",
        "\"counts\"",
        "\"nonfinite_samples\": 0",
        "\"spp\": 2",
    ] {
        assert!(report.contains(key), "report lacks {key}: {report}");
    }
    assert!(std::fs::metadata(dir.join("out.exr")).unwrap().len() > 100);
    assert!(std::fs::metadata(dir.join("out.png")).unwrap().len() > 50);
    // With a reference, the report gains the error block.
    let out = bin()
        .arg("render")
        .arg(&c)
        .arg("--reference")
        .arg(dir.join("out.exr"))
        .output()
        .unwrap();
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    let report: String = std::fs::read_to_string(dir.join("out.json")).unwrap();
    assert!(report.contains("\"relmse\"") && report.contains("\"rmse\""));
}

#[test]
fn info_prints_triangles_lights_and_bounds() {
    let dir = floor_dir("info");
    let out = bin().arg("info").arg(dir.join("t.gltf")).output().unwrap();
    let text = String::from_utf8_lossy(&out.stdout);
    assert!(out.status.success());
    // No material: glTF's default, a rough white metal (the GGX BSDF).
    for k in [
        "triangles: 1",
        "point: 1",
        "power 1.2566",
        "bounds:",
        "metallic-roughness: 1",
    ] {
        assert!(text.contains(k), "{text} lacks {k}");
    }
}

#[test]
fn bad_scenes_fail_clearly() {
    let dir = temp_dir("bad");
    let c = config(&dir, "missing.gltf", "");
    check_fails(&dir, &c, &[], &["missing.gltf", "cannot read"]);

    let (json, bin_data) = triangle_gltf(FLOOR, 3, "", Some("PLACEHOLDER"));
    let json = json.replace(",\"uri\":\"PLACEHOLDER\"", "");
    let full = glb(&json, &bin_data);
    std::fs::write(dir.join("half.glb"), &full[..full.len() / 2]).unwrap();
    let c = config(&dir, "half.glb", "");
    check_fails(&dir, &c, &[], &["half.glb"]);

    let (json, _) = triangle_gltf(FLOOR, 300, "", None);
    std::fs::write(dir.join("short.gltf"), json).unwrap();
    let c = config(&dir, "short.gltf", "");
    check_fails(&dir, &c, &[], &["short.gltf", "accessor 0"]);

    let mut nan = FLOOR;
    nan[4] = f32::NAN;
    let (json, _) = triangle_gltf(nan, 3, "", None);
    std::fs::write(dir.join("nan.gltf"), json).unwrap();
    let c = config(&dir, "nan.gltf", "");
    check_fails(&dir, &c, &[], &["nan.gltf", "non-finite", "vertex 1"]);

    let (json, _) = triangle_gltf(
        FLOOR,
        3,
        r#""extensionsRequired":["KHR_draco_mesh_compression"],"#,
        None,
    );
    std::fs::write(dir.join("ext.gltf"), json).unwrap();
    let c = config(&dir, "ext.gltf", "");
    check_fails(
        &dir,
        &c,
        &[],
        &["ext.gltf", "KHR_draco_mesh_compression", "not support"],
    );

    let (json, _) = triangle_gltf(FLOOR, 3, "", Some("gone.bin"));
    std::fs::write(dir.join("nobin.gltf"), json).unwrap();
    let c = config(&dir, "nobin.gltf", "");
    check_fails(&dir, &c, &[], &["nobin.gltf", "gone.bin"]);
}

#[test]
fn bad_configs_fail_clearly() {
    let dir = floor_dir("badcfg");
    let c = config(&dir, "t.gltf", "[integrator]\nmax_dept = 3\n");
    check_fails(&dir, &c, &[], &["c.toml:7", "max_dept"]);
    let c = config(&dir, "t.gltf", "");
    check_fails(&dir, &c, &["--set", "image.width=0"], &["c.toml", "image.width"]);
    check_fails(&dir, &c, &["--set", "image.height=-4"], &["c.toml", "image.height"]);
    check_fails(&dir, &c, &["--reference", "nope.exr"], &["nope.exr", "does not exist"]);
    let missing = dir.join("none.toml");
    let out = bin().arg("render").arg(&missing).output().unwrap();
    assert!(!out.status.success());
    assert!(String::from_utf8_lossy(&out.stderr).contains("none.toml"));
}

#[test]
fn a_reference_of_another_size_is_refused() {
    let dir = floor_dir("refsize");
    let c = config(&dir, "t.gltf", "");
    let out = bin().arg("render").arg(&c).output().unwrap();
    assert!(out.status.success());
    std::fs::rename(dir.join("out.exr"), dir.join("ref.exr")).unwrap();
    std::fs::remove_file(dir.join("out.png")).unwrap();
    std::fs::remove_file(dir.join("out.json")).unwrap();
    let r = dir.join("ref.exr");
    check_fails(
        &dir,
        &c,
        &["--set", "image.width=9", "--reference", r.to_str().unwrap()],
        &["ref.exr", "8×6", "9×6"],
    );
}

/// Runs the binary expecting failure with a one-paragraph error holding
/// each of `expect`, and no panic.
fn check_cli_fails(args: &[&std::ffi::OsStr], expect: &[&str]) {
    let out = bin().args(args).output().unwrap();
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert!(!out.status.success(), "expected failure, got success: {stderr}");
    assert!(!stderr.contains("panicked"), "panic: {stderr}");
    assert!(stderr.starts_with("error: "), "{stderr}");
    assert_eq!(stderr.trim_end().lines().count(), 1, "one paragraph: {stderr}");
    for e in expect {
        assert!(stderr.contains(e), "{stderr:?} lacks {e:?}");
    }
}

#[test]
fn converge_writes_csv_plots_and_summary() {
    let dir = floor_dir("converge");
    let c = config(&dir, "t.gltf", "[integrator]\nmethod = \"path\"\n");
    assert!(bin().arg("render").arg(&c).output().unwrap().status.success());
    std::fs::rename(dir.join("out.exr"), dir.join("ref.exr")).unwrap();
    let out_dir = dir.join("conv");
    let out = bin()
        .arg("converge")
        .arg(&c)
        .arg("--reference")
        .arg(dir.join("ref.exr"))
        .args(["--steps", "3", "--out"])
        .arg(&out_dir)
        .output()
        .unwrap();
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    let csv = std::fs::read_to_string(out_dir.join("converge.csv")).unwrap();
    let lines: Vec<&str> = csv.lines().collect();
    assert_eq!(lines.len(), 4, "{csv}");
    assert!(lines[0].starts_with("config,label,point,overrides,spp,stratified,explicit,seconds_total"));
    assert!(lines[0].ends_with("relmse,rmse,ssim") && lines[0].contains("seconds_render"));
    // The default series doubles the sample counts: 1, 2, 4 spp.
    assert!(
        lines[3].contains("image.spp=4") && lines[3].contains(",4,192,920,"),
        "{csv}"
    );
    assert!(String::from_utf8_lossy(&out.stdout).contains("| c | 3 |"));
    assert!(
        std::fs::read_to_string(out_dir.join("converge.svg"))
            .unwrap()
            .contains("<svg")
    );
    assert!(std::fs::metadata(out_dir.join("converge.png")).unwrap().len() > 1000);
    // The config's own outputs are not written by a sweep.
    assert!(!dir.join("out.exr").exists());
}

#[test]
fn converge_refuses_bad_references() {
    let dir = floor_dir("convref");
    let c = config(&dir, "t.gltf", "[integrator]\nmethod = \"path\"\n");
    let converge = |reference: &Path, expect: &[&str]| {
        let out = dir.join("conv");
        check_cli_fails(
            &[
                "converge".as_ref(),
                c.as_os_str(),
                "--reference".as_ref(),
                reference.as_os_str(),
                "--out".as_ref(),
                out.as_os_str(),
            ],
            expect,
        );
        assert!(!out.exists(), "no output for a bad reference");
    };
    converge(&dir.join("missing.exr"), &["missing.exr", "does not exist"]);
    let mut film = sl_render::Film::new(9, 6);
    sl_render::output::write_exr(&dir.join("wide.exr"), &film).unwrap();
    converge(&dir.join("wide.exr"), &["wide.exr", "9×6", "8×6", "--set image.width"]);
    film = sl_render::Film::new(8, 6);
    film.pixels[7].y = f32::NAN;
    sl_render::output::write_exr(&dir.join("nan.exr"), &film).unwrap();
    converge(&dir.join("nan.exr"), &["nan.exr", "pixel (7, 0)", "not finite"]);
    std::fs::write(dir.join("junk.exr"), b"not an exr").unwrap();
    converge(&dir.join("junk.exr"), &["junk.exr", "cannot read the EXR"]);
    // Sweeps of different lengths cannot be zipped.
    std::fs::write(dir.join("ok.exr"), b"").unwrap();
    sl_render::output::write_exr(&dir.join("ok.exr"), &sl_render::Film::new(8, 6)).unwrap();
    check_cli_fails(
        &[
            "converge".as_ref(),
            c.as_os_str(),
            "--reference".as_ref(),
            dir.join("ok.exr").as_os_str(),
            "--sweep".as_ref(),
            "image.spp=1,2".as_ref(),
            "--sweep".as_ref(),
            "seed=1,2,3".as_ref(),
        ],
        &["--sweep", "one length"],
    );
}

#[test]
fn compare_prints_metrics_and_writes_a_difference_image() {
    let dir = temp_dir("compare");
    let mut a = sl_render::Film::new(4, 3);
    a.pixels.iter_mut().for_each(|p| *p = glam::Vec3::splat(1.1));
    let mut b = a.clone();
    b.pixels.iter_mut().for_each(|p| *p = glam::Vec3::splat(1.0));
    sl_render::output::write_exr(&dir.join("a.exr"), &a).unwrap();
    sl_render::output::write_exr(&dir.join("b.exr"), &b).unwrap();
    let out = bin()
        .arg("compare")
        .arg(dir.join("a.exr"))
        .arg(dir.join("b.exr"))
        .arg("--diff")
        .arg(dir.join("d.png"))
        .output()
        .unwrap();
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    let text = String::from_utf8_lossy(&out.stdout);
    // relMSE = 0.01 / 1.01 for every channel.
    assert!(text.contains("relMSE 9.9009"), "{text}");
    assert!(text.contains("RMSE 1.0000") && text.contains("SSIM"), "{text}");
    assert!(std::fs::metadata(dir.join("d.png")).unwrap().len() > 50);
    let c = sl_render::Film::new(5, 3);
    sl_render::output::write_exr(&dir.join("c.exr"), &c).unwrap();
    check_cli_fails(
        &[
            "compare".as_ref(),
            dir.join("a.exr").as_os_str(),
            dir.join("c.exr").as_os_str(),
        ],
        &["a.exr", "4×3", "5×3"],
    );
}
