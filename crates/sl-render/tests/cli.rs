//! The `secondlight` binary's contract: a good config renders and reports;
//! bad input fails with a clear one-paragraph error naming the file, a
//! non-zero exit, no panic, and no output written or overwritten.

mod common;

use common::{bin, config, temp_dir};
use xtask::gltf_writer::glb;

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

/// Runs `render` expecting failure (see [`common::check_fails`]).
fn check_fails(dir: &std::path::Path, config: &std::path::Path, args: &[&str], expect: &[&str]) {
    common::check_fails(dir, config, args, expect).unwrap();
}

#[test]
fn a_good_config_writes_exr_png_and_report() {
    let dir = temp_dir("good");
    let (json, _) = triangle_gltf(FLOOR, 3, "", None);
    std::fs::write(dir.join("t.gltf"), json).unwrap();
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
    let dir = temp_dir("info");
    let (json, _) = triangle_gltf(FLOOR, 3, "", None);
    std::fs::write(dir.join("t.gltf"), json).unwrap();
    let out = bin().arg("info").arg(dir.join("t.gltf")).output().unwrap();
    let text = String::from_utf8_lossy(&out.stdout);
    assert!(out.status.success());
    for k in ["triangles: 1", "point: 1", "power 1.2566", "bounds:", "lambertian"] {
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
    let dir = temp_dir("badcfg");
    let (json, _) = triangle_gltf(FLOOR, 3, "", None);
    std::fs::write(dir.join("t.gltf"), json).unwrap();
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
    let dir = temp_dir("refsize");
    let (json, _) = triangle_gltf(FLOOR, 3, "", None);
    std::fs::write(dir.join("t.gltf"), json).unwrap();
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
