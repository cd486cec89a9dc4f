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

/// Every value of a JSON report as `path: kind`, arrays by their first
/// element (`plan[].part: string`): the report's shape, values aside.
fn shape(v: &serde_json::Value, path: &str, out: &mut std::collections::BTreeSet<String>) {
    use serde_json::Value;
    let kind = match v {
        Value::Object(m) => {
            m.iter().for_each(|(k, x)| shape(x, &format!("{path}.{k}"), out));
            return;
        }
        Value::Array(a) => {
            a.iter().take(1).for_each(|x| shape(x, &format!("{path}[]"), out));
            "array"
        }
        Value::Number(n) if n.is_u64() => "integer",
        Value::Number(_) => "number",
        Value::String(_) => "string",
        Value::Bool(_) => "bool",
        Value::Null => "null",
    };
    out.insert(format!("{path}: {kind}"));
}

/// Regression: the report was JSON built by hand, so a count could be
/// written as a float, a key misspelt or dropped without a compile error.
/// A real render of the spotlight room with the split and the irradiance
/// cache writes the keys README documents, counts as integers and seconds
/// as numbers — nothing more, nothing less.
#[test]
fn a_cache_render_reports_the_documented_keys_counts_as_integers_seconds_as_numbers() {
    let dir = temp_dir("report-shape");
    let config = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../configs/regress/spotlight-cache.toml");
    let report = dir.join("r.json");
    let out = bin()
        .arg("render")
        .arg(&config)
        .args(
            "image.width=32 image.height=24 photons.global=20000 irradiance_cache.stratified=16 \
             irradiance_cache.explicit=8"
                .split_whitespace()
                .flat_map(|s| ["--set", s]),
        )
        .arg("--set")
        .arg(format!("output.report={}", report.display()))
        .arg("-o")
        .arg(dir.join("r.exr"))
        .output()
        .unwrap();
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    let value: serde_json::Value = serde_json::from_str(&std::fs::read_to_string(&report).unwrap()).unwrap();
    let mut found = std::collections::BTreeSet::new();
    shape(&value, "", &mut found);
    let integers = [
        "image.width image.height image.spp seed threads",
        "counts.triangles counts.lights counts.nonfinite_samples counts.records_estimated",
        "counts.rays.camera counts.rays.bounce counts.rays.shadow counts.rays.gather counts.rays.explicit",
        "counts.rays.explicit_missed counts.rays.total",
        "counts.photons.global.emitted counts.photons.global.stored counts.photons.caustic.emitted",
        "counts.photons.caustic.stored counts.photons.k counts.photons.precomputed_records",
        "counts.split.high_voxels counts.split.high_photons counts.split.low_photons",
        "counts.irradiance_cache.records counts.irradiance_cache.records_per_pass[]",
        "counts.irradiance_cache.record_rays counts.irradiance_cache.lookups counts.irradiance_cache.fallbacks",
    ];
    let numbers = [
        "seconds.load seconds.photons seconds.split seconds.precompute seconds.cache seconds.render",
        "seconds.output seconds.total counts.photons.max_radius counts.split.voxel_size counts.split.eavg",
        "counts.split.eavg_scene counts.split.eavg_importance counts.split.emax counts.split.threshold_flux",
        "counts.split.cmax counts.irradiance_cache.gather_rays_per_pixel",
    ];
    let words = ["config scene method plan[].part plan[].reason counts.split.eavg_rule"];
    let mut expected = std::collections::BTreeSet::new();
    for (lines, kind) in [
        (&integers[..], "integer"),
        (&numbers[..], "number"),
        (&words[..], "string"),
    ] {
        for key in lines.iter().flat_map(|l| l.split_whitespace()) {
            expected.insert(format!(".{key}: {kind}"));
        }
    }
    for extra in [
        ".plan[].built: bool",
        ".plan: array",
        ".notes: array",
        ".counts.irradiance_cache.records_per_pass: array",
    ] {
        expected.insert(extra.to_owned());
    }
    let missing: Vec<_> = expected.difference(&found).collect();
    let unexpected: Vec<_> = found.difference(&expected).collect();
    assert!(
        missing.is_empty() && unexpected.is_empty(),
        "missing {missing:?}, unexpected {unexpected:?}"
    );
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
    let stderr = common::messages(&out.stderr);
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
    // The default series doubles the sample counts: 1, 2, 4 spp; the
    // explicit rays are "auto" (no override) and a path tracer takes none.
    assert!(
        lines[3].contains("image.spp=4") && lines[3].contains(",4,192,0,") && !lines[3].contains("gather.explicit"),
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

/// A committed scene of `scenes/`.
fn scene(name: &str) -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../../scenes").join(name)
}

/// A small, quick render of any scene: a 16×12 image, few photons and rays.
const SMALL: &[&str] = &[
    "--set",
    "image.width=16",
    "--set",
    "image.height=12",
    "--set",
    "photons.global=4000",
    "--set",
    "photons.caustic=2000",
    "--set",
    "gather.stratified=4",
    "--set",
    "gather.explicit=4",
];

/// Runs `secondlight ARGS` in `dir`, expecting success; returns stderr.
fn run_in(dir: &Path, args: &[&std::ffi::OsStr]) -> String {
    let out = bin().current_dir(dir).args(args).output().unwrap();
    let stderr = String::from_utf8_lossy(&out.stderr).into_owned();
    assert!(out.status.success(), "{stderr}");
    stderr
}

fn os<'a>(args: &'a [&'a str]) -> Vec<&'a std::ffi::OsStr> {
    args.iter().map(|a| a.as_ref()).collect()
}

#[test]
fn a_gltf_renders_without_a_config_like_the_config_it_stands_for() {
    let dir = temp_dir("gltf");
    let cornell = scene("cornell-box.gltf");
    let mut args = vec!["render".as_ref(), cornell.as_os_str()];
    args.extend(os(SMALL));
    args.extend(os(&["--spp", "2", "--method", "path", "--threads", "2"]));
    run_in(&dir, &args);
    // STEM.exr and its preview land in the working directory.
    let exr = sl_render::output::read_exr(&dir.join("cornell-box.exr")).unwrap();
    assert_eq!((exr.width, exr.height), (16, 12));
    let mean: f32 = exr.pixels.iter().map(|p| p.element_sum()).sum::<f32>() / exr.pixels.len() as f32;
    assert!(mean > 0.01, "the Cornell box rendered black: {mean}");
    assert!(dir.join("cornell-box.png").exists());
    // The same image as the config that writes it down: the flags mean
    // image.spp, integrator.method and threads (1 thread: determinism).
    let c = dir.join("same.toml");
    std::fs::write(
        &c,
        format!(
            "scene = {:?}\n[image]\nwidth = 16\nheight = 12\nspp = 2\n[integrator]\nmethod = \"path\"\n\
             [output]\nexr = \"config.exr\"\n",
            cornell.to_str().unwrap()
        ),
    )
    .unwrap();
    run_in(&dir, &os(&["render", c.to_str().unwrap(), "--threads", "1"]));
    let bytes = |n: &str| std::fs::read(dir.join(n)).unwrap();
    assert!(
        bytes("config.exr") == bytes("cornell-box.exr"),
        "flags and config differ"
    );
    // -o moves the EXR (relative to the working directory) and its PNG.
    let mut args = vec![
        "render".as_ref(),
        cornell.as_os_str(),
        "-o".as_ref(),
        "out/x.exr".as_ref(),
    ];
    args.extend(os(SMALL));
    args.extend(os(&["--spp", "1", "--method", "photon"]));
    run_in(&dir, &args);
    assert!(dir.join("out/x.exr").exists() && dir.join("out/x.png").exists());
    // A config's output is moved by -o too.
    run_in(&dir, &os(&["render", c.to_str().unwrap(), "-o", "moved.exr"]));
    assert!(bytes("moved.exr") == bytes("config.exr"));
}

#[test]
fn a_missing_scene_or_a_bad_flag_fails_clearly() {
    let dir = temp_dir("gltf-bad");
    let missing = dir.join("nowhere.glb");
    check_cli_fails(
        &["render".as_ref(), missing.as_os_str()],
        &["nowhere.glb", "does not exist"],
    );
    let cornell = scene("cornell-box.gltf");
    check_cli_fails(
        &[
            "render".as_ref(),
            cornell.as_os_str(),
            "--set".as_ref(),
            "image.widht=3".as_ref(),
        ],
        &["cornell-box.gltf", "with the config defaults", "widht"],
    );
    let out = bin().arg("render").arg(&cornell).args(["--spp", "0"]).output().unwrap();
    assert!(!out.status.success() && String::from_utf8_lossy(&out.stderr).contains("--spp"));
}

#[test]
fn completions_and_man_pages_come_from_the_command_line_itself() {
    let out = bin().args(["completions", "bash"]).output().unwrap();
    let script = String::from_utf8_lossy(&out.stdout);
    assert!(out.status.success());
    for word in ["secondlight", "render", "--spp", "--method", "completions", "assemble"] {
        assert!(script.contains(word), "bash completions lack {word}");
    }
    let out = bin().args(["completions", "zsh"]).output().unwrap();
    assert!(out.status.success() && String::from_utf8_lossy(&out.stdout).contains("#compdef secondlight"));
    let dir = temp_dir("man");
    let out = bin().arg("man").arg("--out").arg(&dir).output().unwrap();
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    let page = |n: &str| std::fs::read_to_string(dir.join(n)).unwrap_or_default();
    assert!(page("secondlight.1").starts_with(".ie") || page("secondlight.1").contains(".TH secondlight"));
    let render = page("secondlight-render.1");
    for word in [".TH secondlight-render", "\\-\\-spp", "\\-\\-method", "photon"] {
        assert!(render.contains(word), "secondlight-render.1 lacks {word}: {render}");
    }
    assert!(
        !dir.join("secondlight-man.1").exists(),
        "the hidden man command has no page"
    );
}

#[test]
fn a_log_gets_a_line_per_stage_when_stderr_is_not_a_terminal() {
    let dir = temp_dir("log");
    let cornell = scene("cornell-box.gltf");
    let mut args = vec!["render".as_ref(), cornell.as_os_str()];
    args.extend(os(SMALL));
    let stderr = run_in(&dir, &args);
    let lines: Vec<&str> = stderr.lines().filter(|l| l.starts_with("secondlight: ")).collect();
    for (stage, unit) in [("scene", "1 step"), ("pass 1", "1 step"), ("render", "1 tiles")] {
        let started = format!("secondlight: {stage}: started ({unit})");
        assert!(lines.contains(&started.as_str()), "no {started:?} in {stderr}");
        let done = format!("secondlight: {stage}: done in ");
        assert!(lines.iter().any(|l| l.starts_with(&done)), "no {done:?} in {stderr}");
    }
    // A 1-tile render is over before a progress line is due (one per 5 s).
    assert!(!lines.iter().any(|l| l.contains("ETA")), "{stderr}");
    assert!(stderr.lines().last().unwrap().starts_with("rendered "), "{stderr}");
}

/// Every channel of an EXR as the exr crate reads it: name → values.
fn exr_channels(path: &Path) -> Vec<(String, exr::prelude::FlatSamples)> {
    use exr::prelude::*;
    let image = read()
        .no_deep_data()
        .largest_resolution_level()
        .all_channels()
        .all_layers()
        .all_attributes()
        .from_file(path)
        .unwrap();
    assert_eq!(image.layer_data.len(), 1, "one part");
    let layer = image.layer_data.into_iter().next().unwrap();
    layer
        .channel_data
        .list
        .into_iter()
        .map(|c| (c.name.to_string(), c.sample_data))
        .collect()
}

#[test]
fn aovs_are_extra_exr_layers_and_leave_the_beauty_image_bit_identical() {
    let dir = temp_dir("aovs");
    let cornell = scene("cornell-box.gltf");
    let render = |out: &str, extra: &[&str]| {
        let mut args = vec!["render".as_ref(), cornell.as_os_str(), "-o".as_ref(), out.as_ref()];
        args.extend(os(SMALL));
        args.extend(os(extra));
        run_in(&dir, &args);
    };
    // 32×24, so the walls' pixels below are whole pixels of one wall.
    let size = ["--set", "image.width=32", "--set", "image.height=24"];
    let aovs = ["--set", "output.aovs=[\"albedo\", \"normal\", \"depth\"]"];
    render("plain.exr", &size);
    render("aovs.exr", &[&size[..], &aovs[..]].concat());
    let channels = exr_channels(&dir.join("aovs.exr"));
    let names: Vec<&str> = channels.iter().map(|(n, _)| n.as_str()).collect();
    assert_eq!(
        names,
        [
            "B", "G", "R", "albedo.B", "albedo.G", "albedo.R", "depth.Z", "normal.X", "normal.Y", "normal.Z"
        ]
    );
    let values = |name: &str| -> Vec<f32> {
        let (_, s) = channels.iter().find(|(n, _)| n == name).unwrap();
        match s {
            exr::prelude::FlatSamples::F32(v) => v.clone(),
            other => panic!("{name} is not float32: {other:?}"),
        }
    };
    // The beauty channels are the plain render's, bit for bit.
    let plain = sl_render::output::read_exr(&dir.join("plain.exr")).unwrap();
    for (c, name) in ["R", "G", "B"].iter().enumerate() {
        let want: Vec<f32> = plain.pixels.iter().map(|p| p[c]).collect();
        assert!(
            values(name).iter().zip(&want).all(|(a, b)| a.to_bits() == b.to_bits()),
            "{name} differs"
        );
    }
    // Everywhere: an albedo in [0, 1], a normal no longer than 1 (a mean
    // of unit vectors), a depth in the scene or +inf where no sample hit —
    // and there nothing is seen: albedo and normal 0.
    let (ar, ag, ab) = (values("albedo.R"), values("albedo.G"), values("albedo.B"));
    let (nx, ny, nz) = (values("normal.X"), values("normal.Y"), values("normal.Z"));
    let depth = values("depth.Z");
    let at = |x: usize, y: usize| y * 32 + x;
    for i in 0..depth.len() {
        let a = [ar[i], ag[i], ab[i]];
        assert!(a.iter().all(|c| (0.0..=1.0).contains(c)), "pixel {i}: albedo {a:?}");
        let n = [nx[i], ny[i], nz[i]];
        assert!(
            n.iter().map(|c| c * c).sum::<f32>() <= 1.0 + 1e-5,
            "pixel {i}: normal {n:?}"
        );
        if depth[i].is_infinite() {
            assert_eq!((a, n), ([0.0; 3], [0.0; 3]), "pixel {i}: nothing seen");
        } else {
            assert!(depth[i] > 0.5 && depth[i] < 10.0, "pixel {i}: depth {}", depth[i]);
        }
    }
    // The Cornell box seen from its open front: the red left wall faces +x,
    // the green right wall −x, the floor up and the ceiling down.
    let (left, right, floor, ceiling) = (at(6, 12), at(26, 12), at(16, 22), at(16, 1));
    assert!((nx[left] - 1.0).abs() < 1e-4 && ar[left] > 5.0 * ag[left], "left wall");
    assert!(
        (nx[right] + 1.0).abs() < 1e-4 && ag[right] > 2.0 * ar[right],
        "right wall"
    );
    assert!(
        (ny[floor] - 1.0).abs() < 1e-4 && (ny[ceiling] + 1.0).abs() < 1e-4,
        "floor, ceiling"
    );
    assert!(
        depth[floor].is_finite() && (ar[floor] - ag[floor]).abs() < 0.05,
        "the floor is white"
    );
    // The same render twice: the AOVs are deterministic too.
    render("again.exr", &[&size[..], &aovs[..]].concat());
    assert!(std::fs::read(dir.join("again.exr")).unwrap() == std::fs::read(dir.join("aovs.exr")).unwrap());
    // Half floats on request: every channel, the beauty within f16 rounding.
    render(
        "half.exr",
        &[
            &size[..],
            &["--set", "output.aovs=[\"depth\"]", "--set", "output.half=true"],
        ]
        .concat(),
    );
    let half = exr_channels(&dir.join("half.exr"));
    let names: Vec<&str> = half.iter().map(|(n, _)| n.as_str()).collect();
    assert_eq!(names, ["B", "G", "R", "depth.Z"]);
    for (name, s) in &half {
        let exr::prelude::FlatSamples::F16(v) = s else {
            panic!("{name} is not half");
        };
        if name == "R" {
            let want = plain.pixels.iter().map(|p| p.x);
            assert!(
                v.iter()
                    .zip(want)
                    .all(|(h, w)| (h.to_f32() - w).abs() <= 1e-3 * w.abs() + 1e-7)
            );
        }
    }
    // Twice the same layer, or --tile with AOVs, is refused clearly.
    check_cli_fails(
        &[
            "render".as_ref(),
            cornell.as_os_str(),
            "--set".as_ref(),
            "output.aovs=[\"depth\", \"depth\"]".as_ref(),
        ],
        &["output.aovs", "\"depth\" twice"],
    );
    check_cli_fails(
        &[
            "render".as_ref(),
            cornell.as_os_str(),
            "--set".as_ref(),
            "output.aovs=[\"depth\"]".as_ref(),
            "--tile".as_ref(),
            "0/2".as_ref(),
        ],
        &["--tile 0/2", "output.aovs"],
    );
}

/// The float32 values of channel `name` among `channels`.
fn channel(channels: &[(String, exr::prelude::FlatSamples)], name: &str) -> Vec<f32> {
    match channels.iter().find(|(n, _)| n == name) {
        Some((_, exr::prelude::FlatSamples::F32(v))) => v.clone(),
        other => panic!("{name}: no float32 channel ({other:?})"),
    }
}

#[test]
fn the_methods_passes_add_up_to_the_beauty_image() {
    let dir = temp_dir("passes");
    // A glass ball under a spot: caustics, and a bright patch.
    let glass = scene("glass-ball.gltf");
    let all = "output.passes=[\"direct\", \"caustic\", \"indirect.low\", \"indirect.high\"]";
    let render = |out: &str, extra: &[&str]| {
        let mut args = vec!["render".as_ref(), glass.as_os_str(), "-o".as_ref(), out.as_ref()];
        let size = [
            "--set",
            "image.width=32",
            "--set",
            "image.height=24",
            "--set",
            "photons.global=20000",
            "--set",
            "photons.caustic=20000",
            "--set",
            "gather.stratified=8",
            "--set",
            "gather.explicit=8",
        ];
        args.extend(os(&size));
        args.extend(os(extra));
        run_in(&dir, &args);
    };
    // A low split threshold, so that 20 000 photons make high-energy voxels.
    let split = ["--set", "split.enabled=true", "--set", "split.emax_factor=1.5"];
    let cache = [&split[..], &["--set", "gather.mode=\"cache\""]].concat();
    let methods: [(&str, &[&str]); 3] = [
        ("traditional", &["--set", "split.enabled=false"]),
        ("split", &split),
        ("split-cache", &cache),
    ];
    for (name, method) in methods {
        let (plain, layered) = (format!("{name}.exr"), format!("{name}-passes.exr"));
        render(&plain, method);
        render(&layered, &[method, &["--set", all]].concat());
        let channels = exr_channels(&dir.join(&layered));
        let names: Vec<&str> = channels.iter().map(|(n, _)| n.as_str()).collect();
        assert_eq!(names.len(), 15, "{name}: {names:?}");
        // Asking for passes changes no bit of the beauty image.
        let beauty = sl_render::output::read_exr(&dir.join(&plain)).unwrap();
        let mut means = std::collections::BTreeMap::new();
        for (c, rgb) in ["R", "G", "B"].iter().enumerate() {
            let b = channel(&channels, rgb);
            assert!(
                b.iter().zip(&beauty.pixels).all(|(x, p)| x.to_bits() == p[c].to_bits()),
                "{name}: {rgb} differs from the render without passes"
            );
            let passes: Vec<Vec<f32>> = ["direct", "caustic", "indirect.low", "indirect.high"]
                .iter()
                .map(|p| channel(&channels, &format!("{p}.{rgb}")))
                .collect();
            for (i, &want) in b.iter().enumerate() {
                // sl_render::passes: every term ≥ 0, so the sum is off by
                // float rounding only, at most 6·2⁻²⁴ of the beauty value.
                let sum: f64 = passes.iter().map(|p| p[i] as f64).sum();
                let bound = 6.0 * f64::from(f32::EPSILON) / 2.0 * want as f64 + 4.0 * f32::MIN_POSITIVE as f64;
                assert!(
                    passes.iter().all(|p| p[i] >= 0.0) && (sum - want as f64).abs() <= bound,
                    "{name}: pixel {i} {rgb}: passes sum to {sum}, beauty {want}"
                );
            }
            for (p, v) in ["direct", "caustic", "indirect.low", "indirect.high"]
                .iter()
                .zip(&passes)
            {
                *means.entry(*p).or_insert(0.0) += v.iter().map(|&x| x as f64).sum::<f64>();
            }
        }
        for p in ["direct", "caustic", "indirect.low"] {
            assert!(means[p] > 0.0, "{name}: the {p} pass is black: {means:?}");
        }
        // Without the split nothing is sampled explicitly.
        assert_eq!(means["indirect.high"] > 0.0, name != "traditional", "{name}: {means:?}");
    }
    // A pass twice, or passes of the path tracer, are refused clearly.
    let fails = |set: &str, expect: &[&str]| {
        check_cli_fails(
            &[
                "render".as_ref(),
                glass.as_os_str(),
                "--set".as_ref(),
                set.as_ref(),
                "--set".as_ref(),
                "integrator.method=\"path\"".as_ref(),
            ],
            expect,
        )
    };
    fails(
        "output.passes=[\"caustic\", \"caustic\"]",
        &["output.passes", "\"caustic\" twice"],
    );
    fails(all, &["output.passes", "path tracer"]);
}

#[test]
fn preview_re_tone_maps_an_exr_filmic_or_clipped() {
    let dir = temp_dir("preview");
    let mut f = sl_render::Film::new(3, 1);
    f.pixels = vec![glam::Vec3::splat(0.5), glam::Vec3::splat(4.0), glam::Vec3::splat(8.0)];
    sl_render::output::write_exr(&dir.join("hdr.exr"), &f).unwrap();
    let png = |view: &str| {
        let out = dir.join(format!("{view}.png"));
        let args = [
            "preview",
            "hdr.exr",
            "-o",
            out.to_str().unwrap(),
            "--exposure",
            "0",
            "--view",
            view,
        ];
        run_in(&dir, &os(&args));
        let bytes = std::fs::read(&out).unwrap();
        let img = image_pixels(&bytes);
        assert_eq!(img.len(), 3, "{view}: 3 pixels");
        img
    };
    let clip = png("clip");
    assert_eq!((clip[1], clip[2]), (255, 255), "clip: 4 and 8 are both white");
    assert!(clip[0] > 180 && clip[0] < 195, "clip: 0.5 is sRGB 188: {}", clip[0]);
    let filmic = png("filmic");
    assert!(
        filmic[1] < filmic[2] && filmic[2] < 255,
        "filmic keeps 4 and 8 apart: {filmic:?}"
    );
    check_cli_fails(
        &[
            "preview".as_ref(),
            dir.join("none.exr").as_os_str(),
            "-o".as_ref(),
            "x.png".as_ref(),
        ],
        &["none.exr", "does not exist"],
    );
}

/// The red channel of each pixel of an 8-bit RGB PNG, as the image crate
/// decodes it (through sl-render's own reader would test nothing).
fn image_pixels(png: &[u8]) -> Vec<u8> {
    let img = image::load_from_memory_with_format(png, image::ImageFormat::Png)
        .unwrap()
        .to_rgb8();
    img.pixels().map(|p| p[0]).collect()
}
