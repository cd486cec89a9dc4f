//! The stability suite's command-line cases (issue 7), on the real
//! `secondlight` binary and every method of [`METHODS`]: bad input of every
//! kind fails with one clear error naming the file, the place and the fix,
//! a non-zero exit, no panic and nothing written over an existing output;
//! Ctrl-C during a long render exits 130 leaving the old output intact and
//! no temporary file. Rows go to `tests/STABILITY.md` (see
//! `sl_testkit::stability`).

mod common;

use common::{bin, check_fails, config, temp_dir, temporaries};
use serde_json::{Value, json};
use sl_testkit::gltf_writer::{Camera, GltfBuilder, Light, Material, Transform, glb};
use sl_testkit::mesh::{Facing, MeshData};
use sl_testkit::stability::{self, METHODS, MethodSpec, Outcome, Part, Row};
use std::path::{Path, PathBuf};
use std::time::{Duration, Instant};

/// A small valid room (walls, a spot, a camera) as glTF JSON and buffer.
fn room() -> (Value, Vec<u8>) {
    let mut b = GltfBuilder::new("room", "stability-suite room");
    let white = b.add_material(Material::lambertian("white", [0.6; 3]));
    b.add_object(
        "walls",
        MeshData::aabb(glam::Vec3::ZERO, glam::Vec3::new(4.0, 2.5, 3.0), Facing::Inward),
        white,
        Transform::IDENTITY,
    );
    b.add_light(
        Light::spot("spot", 100.0, 0.2, 0.3),
        Transform::aim(glam::DVec3::new(2.0, 0.3, 1.5), glam::DVec3::Y),
    );
    b.add_camera(
        Camera::perspective("camera", 1.2, 4.0 / 3.0),
        Transform::look_at(
            glam::DVec3::new(0.3, 1.2, 2.7),
            glam::DVec3::new(2.5, 1.8, 1.0),
            glam::DVec3::Y,
        ),
    );
    let (text, bin) = b.encode("room.bin");
    (serde_json::from_str(&text).unwrap(), bin)
}

/// Writes `dir/NAME.gltf` (buffer `NAME.bin` beside it unless `bin` is None).
fn write_gltf(dir: &Path, name: &str, mut json: Value, bin: Option<&[u8]>) -> String {
    json["buffers"][0]["uri"] = json!(format!("{name}.bin"));
    std::fs::write(dir.join(format!("{name}.gltf")), serde_json::to_string(&json).unwrap()).unwrap();
    if let Some(b) = bin {
        std::fs::write(dir.join(format!("{name}.bin")), b).unwrap();
    }
    format!("{name}.gltf")
}

/// A glTF whose JSON is the room's after `edit`.
fn edited(dir: &Path, name: &str, edit: impl FnOnce(&mut Value)) -> String {
    let (mut json, bin) = room();
    edit(&mut json);
    write_gltf(dir, name, json, Some(&bin))
}

/// What one bad-input case sets up in `dir`: the scene file, extra config
/// TOML, extra command-line arguments, and what the error must name.
struct Setup {
    scene: String,
    toml: String,
    args: Vec<String>,
    expect: Vec<String>,
}

fn setup(scene: String, toml: &str, args: &[&str], expect: &[&str]) -> Setup {
    Setup {
        scene,
        toml: toml.into(),
        args: args.iter().map(|s| s.to_string()).collect(),
        expect: expect.iter().map(|s| s.to_string()).collect(),
    }
}

/// A good scene with a config or command-line problem.
fn good(dir: &Path, toml: &str, args: &[&str], expect: &[&str]) -> Setup {
    let (json, bin) = room();
    setup(write_gltf(dir, "room", json, Some(&bin)), toml, args, expect)
}

fn truncated_glb(dir: &Path) -> Setup {
    let (mut json, bin) = room();
    json["buffers"][0].as_object_mut().unwrap().remove("uri");
    let full = glb(&serde_json::to_string(&json).unwrap(), &bin);
    std::fs::write(dir.join("half.glb"), &full[..full.len() / 2]).unwrap();
    setup("half.glb".into(), "", &[], &["half.glb", "truncated"])
}

fn missing_buffer(dir: &Path) -> Setup {
    let (json, _) = room();
    setup(
        write_gltf(dir, "nobin", json, None),
        "",
        &[],
        &["nobin.gltf", "nobin.bin"],
    )
}

fn missing_texture(dir: &Path) -> Setup {
    let scene = edited(dir, "notex", |j| {
        j["images"] = json!([{ "uri": "gone.png" }]);
        j["textures"] = json!([{ "source": 0 }]);
        j["materials"][0]["pbrMetallicRoughness"]["baseColorTexture"] = json!({ "index": 0 });
    });
    setup(scene, "", &[], &["notex.gltf", "image 0", "gone.png"])
}

fn accessor_out_of_range(dir: &Path) -> Setup {
    let scene = edited(dir, "range", |j| {
        let n = j["accessors"][0]["count"].as_u64().unwrap();
        j["accessors"][0]["count"] = json!(n + 1000);
    });
    setup(scene, "", &[], &["range.gltf", "accessor 0"])
}

fn nan_position(dir: &Path) -> Setup {
    let (json, mut bin) = room();
    // The first accessor is the walls' POSITION, at the buffer's start.
    let view = json["accessors"][0]["bufferView"].as_u64().unwrap() as usize;
    let offset = json["bufferViews"][view]["byteOffset"].as_u64().unwrap_or(0) as usize;
    bin[offset + 4..offset + 8].copy_from_slice(&f32::NAN.to_le_bytes());
    setup(
        write_gltf(dir, "nan", json, Some(&bin)),
        "",
        &[],
        &["nan.gltf", "non-finite", "vertex 0"],
    )
}

fn inf_transform(dir: &Path) -> Setup {
    // JSON has no Inf: 1e39 overflows f32.
    let scene = edited(dir, "inf", |j| j["nodes"][0]["translation"] = json!([1e39, 0, 0]));
    setup(scene, "", &[], &["inf.gltf", "node 0", "non-finite transform"])
}

fn inf_material(dir: &Path) -> Setup {
    let scene = edited(dir, "mat", |j| {
        j["materials"][0]["pbrMetallicRoughness"]["baseColorFactor"] = json!([1e39, 1, 1, 1])
    });
    setup(
        scene,
        "",
        &[],
        &["mat.gltf", "material 0", "non-finite baseColorFactor"],
    )
}

fn required_extension(dir: &Path) -> Setup {
    let scene = edited(dir, "ext", |j| {
        j["extensionsUsed"]
            .as_array_mut()
            .unwrap()
            .push(json!("KHR_draco_mesh_compression"));
        j["extensionsRequired"] = json!(["KHR_draco_mesh_compression"]);
    });
    setup(
        scene,
        "",
        &[],
        &["ext.gltf", "KHR_draco_mesh_compression", "not support"],
    )
}

fn reference_of_another_size(dir: &Path) -> Setup {
    let r = dir.join("ref.exr");
    sl_render::output::write_exr(&r, &sl_render::Film::new(5, 3)).unwrap();
    good(
        dir,
        "",
        &["--reference", r.to_str().unwrap()],
        &["ref.exr", "5×3", "8×6"],
    )
}

/// Writes a bad-input case's files into a directory.
type MakeCase = fn(&Path) -> Setup;

/// Every bad-input case: name and setup.
const BAD_INPUT: &[(&str, MakeCase)] = &[
    ("truncated .glb", truncated_glb),
    ("missing buffer (.bin)", missing_buffer),
    ("missing texture image", missing_texture),
    ("accessor out of range", accessor_out_of_range),
    ("NaN in a vertex position", nan_position),
    ("Inf in a node transform", inf_transform),
    ("Inf in a material factor", inf_material),
    ("unsupported required extension", required_extension),
    ("missing scene file", |_| {
        setup("gone.gltf".into(), "", &[], &["gone.gltf", "cannot read"])
    }),
    ("TOML type error (k = \"many\")", |d| {
        good(
            d,
            "[photons]\nk = \"many\"\n",
            &[],
            &["c.toml:7", "`photons.k`", "invalid type", "Fix this line"],
        )
    }),
    ("unknown key", |d| {
        good(d, "[photons]\nglobl = 5\n", &[], &["c.toml:7", "globl"])
    }),
    ("zero image size", |d| {
        good(
            d,
            "",
            &["--set", "image.width=0"],
            &["c.toml", "image.width", "between 1"],
        )
    }),
    ("zero samples per pixel", |d| {
        good(d, "", &["--set", "image.spp=0"], &["image.spp", "at least 1"])
    }),
    ("zero voxel size", |d| {
        good(d, "", &["--set", "split.voxel_size=0.0"], &["split.voxel_size", "> 0"])
    }),
    ("zero photon radius", |d| {
        good(d, "", &["--set", "photons.radius=0.0"], &["photons.radius", "> 0"])
    }),
    ("k = 0", |d| {
        good(d, "", &["--set", "photons.k=0"], &["photons.k", "at least 1"])
    }),
    ("pilot_fraction = 0", |d| {
        good(
            d,
            "",
            &["--set", "split.pilot_fraction=0.0"],
            &["split.pilot_fraction", "(0, 1]"],
        )
    }),
    ("pilot_fraction = 1.5", |d| {
        good(
            d,
            "",
            &["--set", "split.pilot_fraction=1.5"],
            &["split.pilot_fraction", "(0, 1]"],
        )
    }),
    ("reference EXR of another size", reference_of_another_size),
];

/// The method's overrides as `--set` arguments.
fn method_args(m: &MethodSpec) -> Vec<String> {
    m.overrides
        .iter()
        .flat_map(|o| ["--set".to_string(), o.to_string()])
        .collect()
}

fn bad_input_row(name: &str, make: MakeCase, m: &MethodSpec, index: usize) -> Row {
    let dir = temp_dir(&format!("stab{index}"));
    let t = Instant::now();
    let s = make(&dir);
    let cfg = config(&dir, &s.scene, &s.toml);
    let mut args = method_args(m);
    args.extend(s.args);
    let args: Vec<&str> = args.iter().map(String::as_str).collect();
    let expect: Vec<&str> = s.expect.iter().map(String::as_str).collect();
    let result = check_fails(&dir, &cfg, &args, &expect);
    let _ = std::fs::remove_dir_all(&dir);
    row(
        "bad input",
        name,
        m,
        t,
        result.map(|e| format!("exit 1, old output kept: {e}")),
    )
}

fn row(group: &str, case: &str, m: &MethodSpec, t: Instant, result: Result<String, String>) -> Row {
    let (outcome, figure) = match result {
        Ok(f) => (Outcome::Pass, f),
        Err(e) => (Outcome::Fail(e.clone()), e),
    };
    Row {
        part: Part::Fast,
        group: group.into(),
        case: case.into(),
        method: m.name.into(),
        outcome,
        figure,
        seconds: t.elapsed().as_secs_f64(),
        peak_rss: None,
    }
}

/// Starts a long render of the committed spotlight room, sends SIGINT once
/// it is rendering, and checks what is left.
fn interrupt_row(m: &MethodSpec, index: usize) -> Row {
    let dir = temp_dir(&format!("int{index}"));
    let t = Instant::now();
    let scene = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../../scenes/spotlight-room.gltf");
    let cfg = config(&dir, &scene.display().to_string().replace('\\', "/"), "");
    std::fs::write(dir.join("out.exr"), b"old").unwrap();
    let mut args = method_args(m);
    args.extend(
        [
            "image.width=320",
            "image.height=240",
            "image.spp=256",
            "photons.global=100000",
        ]
        .iter()
        .flat_map(|s| ["--set".to_string(), s.to_string()]),
    );
    let result = (|| {
        let mut child = bin()
            .arg("render")
            .arg(&cfg)
            .args(&args)
            .stderr(std::process::Stdio::piped())
            .spawn()
            .map_err(|e| e.to_string())?;
        std::thread::sleep(Duration::from_millis(1500));
        if child.try_wait().map_err(|e| e.to_string())?.is_some() {
            return Err("the render ended before the signal: make it longer".into());
        }
        let kill = std::process::Command::new("kill")
            .args(["-INT", &child.id().to_string()])
            .status()
            .map_err(|e| e.to_string())?;
        if !kill.success() {
            return Err("kill -INT failed".into());
        }
        let signalled = Instant::now();
        let status = loop {
            if let Some(s) = child.try_wait().map_err(|e| e.to_string())? {
                break s;
            }
            if signalled.elapsed() > Duration::from_secs(60) {
                let _ = child.kill();
                return Err("still running 60 s after SIGINT".into());
            }
            std::thread::sleep(Duration::from_millis(20));
        };
        let stopped = signalled.elapsed().as_secs_f64();
        let mut stderr = String::new();
        std::io::Read::read_to_string(&mut child.stderr.take().unwrap(), &mut stderr).unwrap();
        if status.code() != Some(130) || !stderr.contains("interrupted") || stderr.contains("panicked") {
            return Err(format!("exit {status}, stderr {stderr:?}"));
        }
        if std::fs::read(dir.join("out.exr")).unwrap() != b"old" {
            return Err("the old output was replaced".into());
        }
        if dir.join("out.png").exists() || dir.join("out.json").exists() {
            return Err("an output was written".into());
        }
        if !temporaries(&dir).is_empty() {
            return Err(format!("temporary files left: {:?}", temporaries(&dir)));
        }
        Ok(format!(
            "exit 130 {stopped:.2} s after SIGINT, old output kept, no temporary"
        ))
    })();
    let _ = std::fs::remove_dir_all(&dir);
    row("interrupt", "Ctrl-C (SIGINT) during a long render", m, t, result)
}

#[test]
fn bad_input_and_interrupt_fail_cleanly_on_every_method() {
    let mut rows = Vec::new();
    for m in METHODS {
        for (i, (name, make)) in BAD_INPUT.iter().enumerate() {
            rows.push(bad_input_row(name, *make, m, i));
        }
        rows.push(interrupt_row(m, rows.len()));
    }
    for r in &rows {
        eprintln!("stress: {} × {}: {} — {}", r.case, r.method, r.result(), r.figure);
        let _ = stability::record(r);
    }
    let failed: Vec<String> = rows
        .iter()
        .filter(|r| matches!(r.outcome, Outcome::Fail(_)))
        .map(|r| format!("{} × {}: {}", r.case, r.method, r.figure))
        .collect();
    assert!(failed.is_empty(), "cases failed:\n{}", failed.join("\n"));
    if std::env::var_os(stability::OUT_ENV).is_none() {
        let root = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../..");
        let md = std::fs::read_to_string(root.join("tests/STABILITY.md")).unwrap_or_default();
        stability::check_listed(&rows, &md).unwrap();
    }
}
