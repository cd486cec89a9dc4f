//! Integration tests of the glTF importer (`load_gltf`).
//!
//! 1. DESIGN.md's conventions, on small files written here, each as .gltf
//!    with an embedded base64 buffer, as .gltf with a .bin beside it, and as
//!    .glb — the three must import identically.
//! 2. Real third-party files (`tests/data/gltf-samples/`, with their
//!    licences in SOURCES.md there).
//! 3. Bad input: every case must be an `Err` with a one-paragraph message
//!    that names the file and the problem — never a panic.
//!
//! One small `check_*` helper per concern, so that a case is one line.

#![cfg(feature = "gltf")]

use glam::{Mat4, Quat, Vec3};
use serde_json::{Value, json};
use sl_geometry::Ray;
use sl_scene::{ImportOptions, Light, MaterialKind, Scene, SceneError, load_gltf, srgb_to_linear};
use sl_testkit::gltf_writer::{base64, glb_chunks};
use std::f32::consts::{FRAC_PI_2, FRAC_PI_4};
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicUsize, Ordering};

// ---------------------------------------------------------------------------
// A small glTF writer
// ---------------------------------------------------------------------------

/// A fresh, empty directory under the system temp dir, removed on drop.
struct TempDir(PathBuf);

impl TempDir {
    fn new() -> Self {
        static NEXT: AtomicUsize = AtomicUsize::new(0);
        let dir = std::env::temp_dir().join(format!(
            "sl-scene-gltf-test-{}-{}",
            std::process::id(),
            NEXT.fetch_add(1, Ordering::Relaxed)
        ));
        let _ = std::fs::remove_dir_all(&dir);
        std::fs::create_dir_all(&dir).unwrap();
        Self(dir)
    }

    fn path(&self, name: &str) -> PathBuf {
        self.0.join(name)
    }
}

impl Drop for TempDir {
    fn drop(&mut self) {
        let _ = std::fs::remove_dir_all(&self.0);
    }
}

/// The three ways a glTF file holds its binary data.
#[derive(Clone, Copy, Debug, PartialEq)]
enum Container {
    /// .gltf with the buffer as a base64 `data:` URI.
    Embedded,
    /// .gltf with the buffer in a .bin file beside it.
    Bin,
    /// .glb with the buffer in its BIN chunk.
    Glb,
}

const CONTAINERS: [Container; 3] = [Container::Embedded, Container::Bin, Container::Glb];

/// A glTF document under construction: its JSON, one binary buffer, and
/// files to write beside it (images).
#[derive(Clone)]
struct Doc {
    json: Value,
    bin: Vec<u8>,
    files: Vec<(String, Vec<u8>)>,
}

impl Doc {
    fn new() -> Self {
        Self {
            json: json!({ "asset": { "version": "2.0" } }),
            bin: Vec::new(),
            files: Vec::new(),
        }
    }

    /// Appends `item` to the top-level array `array`; its index.
    fn push(&mut self, array: &str, item: Value) -> usize {
        let a = self.json.as_object_mut().unwrap().entry(array).or_insert(json!([]));
        let a = a.as_array_mut().unwrap();
        a.push(item);
        a.len() - 1
    }

    /// A bufferView over `bytes` appended to the buffer (4-byte aligned).
    fn view(&mut self, bytes: &[u8], stride: Option<usize>) -> usize {
        self.bin.resize(self.bin.len().next_multiple_of(4), 0);
        let offset = self.bin.len();
        self.bin.extend_from_slice(bytes);
        let mut v = json!({ "buffer": 0, "byteOffset": offset, "byteLength": bytes.len() });
        if let Some(s) = stride {
            v["byteStride"] = json!(s);
        }
        self.push("bufferViews", v)
    }

    /// A float accessor of type `ty` (with min and max, which POSITION needs).
    fn floats(&mut self, data: &[f32], ty: &str) -> usize {
        let n = match ty {
            "SCALAR" => 1,
            "VEC2" => 2,
            "VEC3" => 3,
            "VEC4" => 4,
            "MAT4" => 16,
            _ => unreachable!(),
        };
        let bytes: Vec<u8> = data.iter().flat_map(|f| f.to_le_bytes()).collect();
        let view = self.view(&bytes, None);
        let component = |k: usize| data.iter().skip(k).step_by(n).copied();
        let min: Vec<f32> = (0..n).map(|k| component(k).fold(f32::INFINITY, f32::min)).collect();
        let max: Vec<f32> = (0..n).map(|k| component(k).fold(f32::NEG_INFINITY, f32::max)).collect();
        let finite = |v: Vec<f32>| {
            v.into_iter()
                .map(|x| if x.is_finite() { x } else { 0.0 })
                .collect::<Vec<_>>()
        };
        self.push(
            "accessors",
            json!({ "bufferView": view, "componentType": 5126, "count": data.len() / n, "type": ty,
                    "min": finite(min), "max": finite(max) }),
        )
    }

    fn vec3s(&mut self, v: &[[f32; 3]]) -> usize {
        self.floats(&v.concat(), "VEC3")
    }

    fn vec2s(&mut self, v: &[[f32; 2]]) -> usize {
        self.floats(&v.concat(), "VEC2")
    }

    /// A u16 accessor (indices, or normalized colours).
    fn u16s(&mut self, data: &[u16], ty: &str, normalized: bool) -> usize {
        let bytes: Vec<u8> = data.iter().flat_map(|f| f.to_le_bytes()).collect();
        let view = self.view(&bytes, None);
        let n = if ty == "SCALAR" {
            1
        } else {
            ty[3..].parse::<usize>().unwrap()
        };
        let mut a = json!({ "bufferView": view, "componentType": 5123, "count": data.len() / n, "type": ty });
        if normalized {
            a["normalized"] = json!(true);
        }
        self.push("accessors", a)
    }

    fn indices(&mut self, idx: &[u32]) -> usize {
        let bytes: Vec<u8> = idx.iter().flat_map(|f| f.to_le_bytes()).collect();
        let view = self.view(&bytes, None);
        self.push(
            "accessors",
            json!({ "bufferView": view, "componentType": 5125, "count": idx.len(), "type": "SCALAR" }),
        )
    }

    /// A triangle primitive over `positions` (indexed when `indices` is given).
    fn primitive(&mut self, positions: &[[f32; 3]], indices: Option<&[u32]>) -> Value {
        let p = self.vec3s(positions);
        let mut prim = json!({ "attributes": { "POSITION": p } });
        if let Some(idx) = indices {
            prim["indices"] = json!(self.indices(idx));
        }
        prim
    }

    /// A node drawing one mesh of `primitives`, with the node's other
    /// properties from `node`.
    fn mesh_node(&mut self, primitives: Vec<Value>, node: Value) -> usize {
        let mesh = self.push("meshes", json!({ "primitives": primitives }));
        let mut node = node;
        node["mesh"] = json!(mesh);
        self.push("nodes", node)
    }

    fn node(&mut self, node: Value) -> usize {
        self.push("nodes", node)
    }

    /// The default scene, with root nodes `roots`.
    fn scene(&mut self, roots: &[usize]) {
        self.json["scenes"] = json!([{ "nodes": roots }]);
        self.json["scene"] = json!(0);
    }

    fn material(&mut self, m: Value) -> usize {
        self.push("materials", m)
    }

    fn light(&mut self, l: Value) -> usize {
        let root = self.json.as_object_mut().unwrap();
        let ext = root.entry("extensions").or_insert(json!({}));
        let lights = ext
            .as_object_mut()
            .unwrap()
            .entry("KHR_lights_punctual")
            .or_insert(json!({ "lights": [] }));
        let lights = lights["lights"].as_array_mut().unwrap();
        lights.push(l);
        lights.len() - 1
    }

    /// An 8-bit RGB PNG stored in a bufferView; its image index.
    fn png_image(&mut self, width: u32, height: u32, rgb: &[u8]) -> usize {
        let view = self.view(&png(width, height, rgb), None);
        self.push("images", json!({ "bufferView": view, "mimeType": "image/png" }))
    }

    /// Writes `bytes` as `name` beside the glTF file.
    fn file(&mut self, name: &str, bytes: Vec<u8>) {
        self.files.push((name.to_owned(), bytes));
    }

    /// The JSON as written for `container`, with `extensionsUsed` filled in.
    fn json_for(&self, container: Container, bin_name: &str) -> Vec<u8> {
        let mut json = self.json.clone();
        if !self.bin.is_empty() && json.get("buffers").is_none() {
            let buffer = match container {
                Container::Embedded => json!({ "byteLength": self.bin.len(),
                    "uri": format!("data:application/octet-stream;base64,{}", base64(&self.bin)) }),
                Container::Bin => json!({ "byteLength": self.bin.len(), "uri": bin_name }),
                Container::Glb => json!({ "byteLength": self.bin.len() }),
            };
            json["buffers"] = json!([buffer]);
        }
        if json.get("extensionsUsed").is_none() {
            let mut used = Vec::new();
            collect_extensions(&json, &mut used);
            if !used.is_empty() {
                json["extensionsUsed"] = json!(used);
            }
        }
        serde_json::to_vec_pretty(&json).unwrap()
    }

    /// Writes the document into `dir` as `name` in `container`; the path of
    /// the glTF file.
    fn write(&self, dir: &TempDir, name: &str, container: Container) -> PathBuf {
        for (file, bytes) in &self.files {
            std::fs::write(dir.path(file), bytes).unwrap();
        }
        let bin_name = format!("{name}.bin");
        let json = self.json_for(container, &bin_name);
        let path = match container {
            Container::Embedded | Container::Bin => {
                let path = dir.path(&format!("{name}.gltf"));
                std::fs::write(&path, json).unwrap();
                path
            }
            Container::Glb => {
                let path = dir.path(&format!("{name}.glb"));
                std::fs::write(
                    &path,
                    glb_chunks(&json, (!self.bin.is_empty()).then_some(&self.bin[..])),
                )
                .unwrap();
                path
            }
        };
        if container == Container::Bin && !self.bin.is_empty() {
            std::fs::write(dir.path(&bin_name), &self.bin).unwrap();
        }
        path
    }
}

fn collect_extensions(v: &Value, used: &mut Vec<String>) {
    match v {
        Value::Object(map) => {
            for (k, child) in map {
                if k == "extensions" {
                    for name in child.as_object().into_iter().flat_map(|m| m.keys()) {
                        if !used.contains(name) {
                            used.push(name.clone());
                        }
                    }
                }
                collect_extensions(child, used);
            }
        }
        Value::Array(a) => a.iter().for_each(|c| collect_extensions(c, used)),
        _ => {}
    }
}

/// An 8-bit RGB PNG.
fn png(width: u32, height: u32, rgb: &[u8]) -> Vec<u8> {
    let img = image::RgbImage::from_raw(width, height, rgb.to_vec()).unwrap();
    let mut out = std::io::Cursor::new(Vec::new());
    image::DynamicImage::ImageRgb8(img)
        .write_to(&mut out, image::ImageFormat::Png)
        .unwrap();
    out.into_inner()
}

/// What must agree between containers.
fn digest(s: &Scene) -> String {
    let m = s.mesh();
    format!(
        "{:?}",
        (
            &m.positions,
            &m.normals,
            &m.texcoords,
            &m.indices,
            &m.material_ids,
            &s.vertex_colors,
            &s.materials,
            &s.textures,
            &s.lights,
            &s.camera,
            &s.notes
        )
    )
}

/// Imports `doc` from all three containers, checks that they agree, and
/// returns the scene.
fn load(doc: &Doc) -> Scene {
    let dir = TempDir::new();
    let mut scenes = CONTAINERS.iter().map(|&c| {
        let path = doc.write(&dir, "scene", c);
        load_gltf(&path, &ImportOptions::default()).unwrap_or_else(|e| panic!("{c:?}: {e}"))
    });
    let first = scenes.next().unwrap();
    for (s, c) in scenes.zip(&CONTAINERS[1..]) {
        assert_eq!(digest(&s), digest(&first), "{c:?} differs from Embedded");
    }
    first
}

/// Imports `doc` from all three containers; each must fail with an error
/// for which `check_message` holds.
fn load_err(doc: &Doc, keywords: &[&str]) {
    let dir = TempDir::new();
    for c in CONTAINERS {
        let path = doc.write(&dir, "scene", c);
        check_message(&path, load_gltf(&path, &ImportOptions::default()), keywords);
    }
}

/// The result is an error about `path`, in one paragraph, from a real
/// check (not the catch-all behind `catch_unwind`), holding every keyword.
fn check_message(path: &Path, result: Result<Scene, SceneError>, keywords: &[&str]) {
    let err = match result {
        Ok(_) => panic!("{} loaded, but it should fail with {keywords:?}", path.display()),
        Err(e) => e,
    };
    let text = err.to_string();
    assert_eq!(err.file, path);
    assert!(
        text.contains(&*path.file_name().unwrap().to_string_lossy()),
        "message does not name the file: {text}"
    );
    assert!(!text.contains('\n'), "message is not one paragraph: {text}");
    assert!(!text.contains("not caught by the checks"), "a panic was caught: {text}");
    for k in keywords {
        assert!(text.contains(k), "message lacks {k:?}: {text}");
    }
}

fn close(a: Vec3, b: Vec3) -> bool {
    (a - b).abs().max_element() <= 1e-5 * (1.0 + b.abs().max_element())
}

#[track_caller]
fn assert_close(a: Vec3, b: Vec3) {
    assert!(close(a, b), "{a} ≠ {b}");
}

#[track_caller]
fn assert_closef(a: f32, b: f32) {
    assert!((a - b).abs() <= 1e-5 * (1.0 + b.abs()), "{a} ≠ {b}");
}

/// A unit quad in the z = 0 plane facing +Z, as two counter-clockwise triangles.
const QUAD: [[f32; 3]; 4] = [[0.0, 0.0, 0.0], [1.0, 0.0, 0.0], [1.0, 1.0, 0.0], [0.0, 1.0, 0.0]];
const QUAD_INDICES: [u32; 6] = [0, 1, 2, 0, 2, 3];

/// A document with one quad node (`node` gives its transform etc.) whose
/// primitive gets the extra properties `prim_extra` (attributes merged).
fn quad_doc(node: Value, prim_extra: Value) -> Doc {
    let mut doc = Doc::new();
    let mut prim = doc.primitive(&QUAD, Some(&QUAD_INDICES));
    merge(&mut prim, prim_extra);
    let n = doc.mesh_node(vec![prim], node);
    doc.scene(&[n]);
    doc
}

/// Merges `extra` into `v` (objects recursively).
fn merge(v: &mut Value, extra: Value) {
    match (v, extra) {
        (Value::Object(a), Value::Object(b)) => {
            for (k, x) in b {
                merge(a.entry(k).or_insert(Value::Null), x);
            }
        }
        (v, x) => *v = x,
    }
}

/// The first hit of the ray `origin + t·dir`.
fn hit(scene: &Scene, origin: Vec3, dir: Vec3) -> sl_geometry::SurfaceInteraction {
    // `+ 0.0` turns −0.0 components into +0.0: sl-geometry's CWBVH misses
    // rays with a −0.0 direction component (e.g. `-Vec3::Z`), a bug of that
    // crate, not of the importer.
    let dir = dir + Vec3::ZERO;
    scene
        .bvh
        .intersect(&Ray::new(origin, dir), f32::INFINITY)
        .expect("the ray misses the scene")
}

fn rot(axis: Vec3, angle: f32) -> Quat {
    Quat::from_axis_angle(axis, angle)
}

fn trs(t: Vec3, r: Quat, s: Vec3) -> Value {
    json!({ "translation": t.to_array(), "rotation": r.to_array(), "scale": s.to_array() })
}

// ---------------------------------------------------------------------------
// 1. Conventions: lights
// ---------------------------------------------------------------------------

/// Compares lights field by field with a float tolerance.
#[track_caller]
fn assert_light(actual: &Light, expected: &Light) {
    let ok = match (actual, expected) {
        (
            Light::Point { position, intensity },
            Light::Point {
                position: p,
                intensity: i,
            },
        ) => close(*position, *p) && close(*intensity, *i),
        (
            Light::Spot {
                position,
                direction,
                intensity,
                vers_outer,
                falloff_scale,
            },
            Light::Spot {
                position: p,
                direction: d,
                intensity: i,
                vers_outer: c,
                falloff_scale: f,
            },
        ) => {
            close(*position, *p)
                && close(*direction, *d)
                && close(*intensity, *i)
                && (vers_outer - c).abs() <= 1e-5 * c
                && (falloff_scale - f).abs() <= 1e-4 * f
        }
        (
            Light::Directional { direction, irradiance },
            Light::Directional {
                direction: d,
                irradiance: e,
            },
        ) => close(*direction, *d) && close(*irradiance, *e),
        _ => false,
    };
    assert!(ok, "imported {actual:?}, expected {expected:?}");
}

/// One light on one node: the scene holds exactly `expected`.
#[track_caller]
fn check_light(light: Value, node: Value, expected: Light) {
    let mut doc = Doc::new();
    let l = doc.light(light);
    let mut node = node;
    node["extensions"] = json!({ "KHR_lights_punctual": { "light": l } });
    let n = doc.node(node);
    doc.scene(&[n]);
    let scene = load(&doc);
    assert_eq!(scene.lights.len(), 1, "{:?}", scene.lights);
    assert_light(&scene.lights[0], &expected);
    assert!(!scene.notes.iter().any(|n| n.contains("no lights")));
}

/// The glTF spot falloff parameters from half-angles, written out here
/// (in `1 − cos`, as `2 sin²(θ/2)`, in f64).
fn spot(position: Vec3, direction: Vec3, intensity: Vec3, inner: f32, outer: f32) -> Light {
    let vers = |a: f32| 2.0 * (0.5 * a as f64).sin().powi(2);
    Light::Spot {
        position,
        direction,
        intensity,
        vers_outer: vers(outer) as f32,
        falloff_scale: (1.0 / (vers(outer) - vers(inner)).max(0.001)) as f32,
    }
}

#[test]
fn point_light_intensity_is_color_times_intensity_in_w_per_sr() {
    let at = Vec3::new(1.0, 2.0, 3.0);
    let node = json!({ "translation": at.to_array() });
    check_light(
        json!({ "type": "point", "color": [1.0, 0.5, 0.25], "intensity": 100.0 }),
        node.clone(),
        Light::Point {
            position: at,
            intensity: Vec3::new(100.0, 50.0, 25.0),
        },
    );
    // glTF defaults: white, intensity 1. No 683 lm/W anywhere.
    check_light(
        json!({ "type": "point" }),
        node.clone(),
        Light::Point {
            position: at,
            intensity: Vec3::ONE,
        },
    );
    // Rotation and scale do not move a point light.
    check_light(
        json!({ "type": "point", "intensity": 2.0 }),
        trs(at, rot(Vec3::Y, 1.0), Vec3::splat(3.0)),
        Light::Point {
            position: at,
            intensity: Vec3::splat(2.0),
        },
    );
}

#[test]
fn spot_light_cones_falloff_and_direction() {
    let at = Vec3::new(0.0, 2.0, 0.0);
    let down = trs(at, rot(Vec3::X, -FRAC_PI_2), Vec3::ONE); // local −Z → world −Y
    let c = Vec3::new(0.5, 1.0, 1.0);
    let s = |inner: f32, outer: f32| spot(at, -Vec3::Y, c * 40.0, inner, outer);
    let light = |inner: f32, outer: f32| {
        json!({ "type": "spot", "color": c.to_array(), "intensity": 40.0,
                "spot": { "innerConeAngle": inner, "outerConeAngle": outer } })
    };
    check_light(light(0.2, 0.6), down.clone(), s(0.2, 0.6));
    check_light(light(0.0, 1.2), down.clone(), s(0.0, 1.2));
    // inner = outer (a hard edge, written by some exporters): the spec's max(0.001, ·).
    check_light(light(0.5, 0.5), down.clone(), s(0.5, 0.5));
    // glTF defaults: inner 0, outer π/4.
    check_light(
        json!({ "type": "spot", "intensity": 40.0, "spot": {} }),
        down,
        spot(at, -Vec3::Y, Vec3::splat(40.0), 0.0, FRAC_PI_4),
    );
    // No rotation: it shines down the node's local −Z.
    check_light(
        light(0.1, 0.3),
        json!({}),
        spot(Vec3::ZERO, -Vec3::Z, c * 40.0, 0.1, 0.3),
    );
    // Rotated about Y by 90°: −Z turns into −X.
    let turned = trs(Vec3::ZERO, rot(Vec3::Y, FRAC_PI_2), Vec3::ONE);
    check_light(light(0.1, 0.3), turned, spot(Vec3::ZERO, -Vec3::X, c * 40.0, 0.1, 0.3));
    // A non-uniform scale does not change the unit direction's length.
    let scaled = trs(Vec3::ZERO, Quat::IDENTITY, Vec3::new(1.0, 1.0, 5.0));
    check_light(light(0.1, 0.3), scaled, spot(Vec3::ZERO, -Vec3::Z, c * 40.0, 0.1, 0.3));
}

#[test]
fn directional_light_irradiance_and_direction() {
    let light = json!({ "type": "directional", "color": [1.0, 0.9, 0.8], "intensity": 3.0 });
    let e = Vec3::new(3.0, 2.7, 2.4);
    check_light(
        light.clone(),
        json!({}),
        Light::Directional {
            direction: -Vec3::Z,
            irradiance: e,
        },
    );
    let sun = rot(Vec3::X, -FRAC_PI_4);
    let dir = sun * -Vec3::Z; // down and forward
    check_light(
        light.clone(),
        trs(Vec3::new(5.0, 5.0, 5.0), sun, Vec3::ONE),
        Light::Directional {
            direction: dir,
            irradiance: e,
        },
    );
    assert!(dir.y < 0.0 && dir.z < 0.0);
    // Under a parent: the parent's rotation applies first.
    let mut doc = Doc::new();
    let l = doc.light(light);
    let child = doc.node(json!({ "extensions": { "KHR_lights_punctual": { "light": l } } }));
    let parent = doc.node(json!({ "rotation": rot(Vec3::Y, FRAC_PI_2).to_array(), "children": [child] }));
    doc.scene(&[parent]);
    let scene = load(&doc);
    assert_light(
        &scene.lights[0],
        &Light::Directional {
            direction: -Vec3::X,
            irradiance: e,
        },
    );
}

#[test]
fn light_notes_range_and_none() {
    let mut doc = Doc::new();
    let l = doc.light(json!({ "type": "point", "range": 4.0 }));
    let n = doc.node(json!({ "extensions": { "KHR_lights_punctual": { "light": l } } }));
    doc.scene(&[n]);
    let scene = load(&doc);
    assert!(
        scene.notes.iter().any(|n| n.contains("`range` is ignored")),
        "{:?}",
        scene.notes
    );
    // No lights at all: a note says the image will be black.
    let scene = load(&quad_doc(json!({}), json!({})));
    assert!(scene.notes.iter().any(|n| n.contains("no lights")), "{:?}", scene.notes);
}

// ---------------------------------------------------------------------------
// 1. Conventions: emission
// ---------------------------------------------------------------------------

/// A ceiling quad at y = 1 facing down (by winding), with an emissive
/// material `material`, under node properties `node`. The scene has one
/// area light per triangle with radiance `radiance` and front normal
/// `normal`.
#[track_caller]
fn check_emissive(material: Value, node: Value, radiance: Vec3, normal: Vec3) {
    let ceiling = [[0.0, 1.0, 0.0], [1.0, 1.0, 0.0], [1.0, 1.0, 1.0], [0.0, 1.0, 1.0]];
    let mut doc = Doc::new();
    let mut prim = doc.primitive(&ceiling, Some(&QUAD_INDICES));
    prim["material"] = json!(doc.material(material));
    let n = doc.mesh_node(vec![prim], node);
    doc.scene(&[n]);
    let scene = load(&doc);
    let areas: Vec<&Light> = scene
        .lights
        .iter()
        .filter(|l| matches!(l, Light::Area { .. }))
        .collect();
    if radiance == Vec3::ZERO {
        assert!(areas.is_empty(), "{areas:?}");
        assert!(scene.notes.iter().any(|n| n.contains("no lights")));
        return;
    }
    assert_eq!(areas.len(), 2, "one area light per triangle");
    let mut total_area = 0.0;
    for (t, l) in areas.iter().enumerate() {
        let Light::Area {
            triangle,
            normal: n,
            radiance: r,
            area,
            ..
        } = l
        else {
            unreachable!()
        };
        assert_eq!(*triangle as usize, t);
        assert_eq!(
            scene.triangle_light[t] as usize,
            scene.lights.iter().position(|x| x == *l).unwrap()
        );
        assert_close(*r, radiance);
        assert_close(*n, normal);
        total_area += area;
    }
    // Power π·A·L: the whole quad's area, whatever the transform scaled it to.
    let summed: Vec3 = areas.iter().map(|l| l.power(1.0)).sum();
    assert_close(summed, radiance * std::f32::consts::PI * total_area);
    // Emission from the front face only.
    let centre = scene.bounds.center();
    let front = hit(&scene, centre + normal, -normal);
    assert_close(scene.emitted(&front, normal), radiance);
    let back = hit(&scene, centre - normal, normal);
    assert_eq!(scene.emitted(&back, -normal), Vec3::ZERO);
}

#[test]
fn emissive_factor_times_strength_is_radiance_per_triangle() {
    let down = -Vec3::Y;
    let strength = |s: f32| json!({ "KHR_materials_emissive_strength": { "emissiveStrength": s } });
    let emissive = |f: [f32; 3], ext: Value| json!({ "emissiveFactor": f, "extensions": ext });
    check_emissive(
        emissive([1.0, 0.5, 0.25], strength(4.0)),
        json!({}),
        Vec3::new(4.0, 2.0, 1.0),
        down,
    );
    check_emissive(
        emissive([1.0, 0.5, 0.25], json!({})),
        json!({}),
        Vec3::new(1.0, 0.5, 0.25),
        down,
    );
    check_emissive(
        emissive([1.0, 1.0, 1.0], json!({ "KHR_materials_emissive_strength": {} })),
        json!({}),
        Vec3::ONE,
        down,
    );
    check_emissive(emissive([1.0, 1.0, 1.0], strength(0.0)), json!({}), Vec3::ZERO, down);
    check_emissive(
        json!({ "emissiveFactor": [0.0, 0.0, 0.0] }),
        json!({}),
        Vec3::ZERO,
        down,
    );
    // A mirroring node keeps the emitting side; one that flips y turns it up.
    let mirror_x = trs(Vec3::ZERO, Quat::IDENTITY, Vec3::new(-1.0, 1.0, 1.0));
    check_emissive(
        emissive([1.0, 1.0, 1.0], strength(2.0)),
        mirror_x,
        Vec3::splat(2.0),
        down,
    );
    let mirror_y = trs(Vec3::ZERO, Quat::IDENTITY, Vec3::new(1.0, -1.0, 1.0));
    check_emissive(
        emissive([1.0, 1.0, 1.0], strength(2.0)),
        mirror_y,
        Vec3::splat(2.0),
        Vec3::Y,
    );
    // A rotation carries the emitting side with it; scale changes the area.
    let tilted = trs(Vec3::ZERO, rot(Vec3::X, FRAC_PI_2), Vec3::splat(2.0));
    check_emissive(
        emissive([1.0, 1.0, 1.0], strength(2.0)),
        tilted,
        Vec3::splat(2.0),
        -Vec3::Z,
    );
}

// ---------------------------------------------------------------------------
// 1. Conventions: materials
// ---------------------------------------------------------------------------

/// A quad with material `material`: the imported material has `kind` and
/// base colour `base`, and its approximation note (also in the scene's
/// notes) contains `note`, or there is none.
#[track_caller]
fn check_material(material: Value, kind: MaterialKind, base: Vec3, note: Option<&str>) {
    let mut doc = quad_doc(json!({}), json!({ "material": 0 }));
    doc.material(material);
    let scene = load(&doc);
    assert_eq!(scene.materials.len(), 1);
    let m = &scene.materials[0];
    assert_eq!(m.kind, kind, "{m:?}");
    assert_close(m.base_color, base);
    match note {
        None => {
            assert_eq!(m.approximation, None);
            assert!(
                !scene.notes.iter().any(|n| n.starts_with("material")),
                "{:?}",
                scene.notes
            );
        }
        Some(k) => {
            let a = m.approximation.as_deref().unwrap_or_else(|| panic!("no note on {m:?}"));
            assert!(a.contains(k), "note {a:?} lacks {k:?}");
            assert!(
                scene.notes.iter().any(|n| n.starts_with("material") && n.contains(k)),
                "{:?}",
                scene.notes
            );
        }
    }
}

fn pbr(metallic: f32, roughness: f32) -> Value {
    json!({ "pbrMetallicRoughness": { "metallicFactor": metallic, "roughnessFactor": roughness,
            "baseColorFactor": [0.5, 0.25, 0.125, 1.0] } })
}

fn with_ext(mut m: Value, ext: Value) -> Value {
    m["extensions"] = ext;
    m
}

fn transmission(t: f32) -> Value {
    json!({ "KHR_materials_transmission": { "transmissionFactor": t } })
}

#[test]
fn materials_exact_kinds() {
    let base = Vec3::new(0.5, 0.25, 0.125);
    check_material(pbr(0.0, 1.0), MaterialKind::Lambertian, base, None);
    check_material(pbr(1.0, 0.0), MaterialKind::Mirror, base, None);
    let glass = |ior: Value| {
        let mut ext = transmission(1.0);
        if !ior.is_null() {
            ext["KHR_materials_ior"] = ior;
        }
        with_ext(
            json!({ "pbrMetallicRoughness": { "metallicFactor": 0.0, "roughnessFactor": 0.0 } }),
            ext,
        )
    };
    // Without KHR_materials_volume (or with its thicknessFactor 0, the
    // default) transmission is a thin wall; with a volume, the solid.
    let thin = |ior| MaterialKind::ThinDielectric {
        ior,
        roughness: 0.0,
        transmission: 1.0,
    };
    check_material(glass(json!({ "ior": 1.33 })), thin(1.33), Vec3::ONE, None);
    check_material(glass(Value::Null), thin(1.5), Vec3::ONE, None);
    check_material(glass(json!({})), thin(1.5), Vec3::ONE, None);
    let with_volume = |thickness: f32| {
        let mut m = glass(json!({ "ior": 1.33 }));
        m["extensions"]["KHR_materials_volume"] = json!({ "thicknessFactor": thickness });
        m
    };
    check_material(
        with_volume(0.02),
        MaterialKind::Dielectric { ior: 1.33 },
        Vec3::ONE,
        None,
    );
    check_material(with_volume(0.0), thin(1.33), Vec3::ONE, None);
    // A thin wall's tint is its base colour, as the extension defines.
    let tinted = with_ext(pbr(0.0, 0.0), transmission(1.0));
    check_material(tinted, thin(1.5), Vec3::new(0.5, 0.25, 0.125), None);
}

#[test]
fn materials_volume_attenuation() {
    // σ = −ln(attenuationColor) / attenuationDistance, per metre, on the
    // solid dielectric; a thin wall has no inside, and says so.
    let glass = |thickness: f32| {
        json!({ "pbrMetallicRoughness": { "metallicFactor": 0.0, "roughnessFactor": 0.0 },
                "extensions": { "KHR_materials_transmission": { "transmissionFactor": 1.0 },
                                "KHR_materials_volume": { "thicknessFactor": thickness, "attenuationDistance": 2.0,
                                                          "attenuationColor": [0.5, 0.25, 1.0] } } })
    };
    let load_one = |m: Value| {
        let mut doc = quad_doc(json!({}), json!({ "material": 0 }));
        doc.material(m);
        load(&doc).materials.remove(0)
    };
    let solid = load_one(glass(0.1));
    assert_eq!(solid.kind, MaterialKind::Dielectric { ior: 1.5 });
    let ln2 = std::f32::consts::LN_2;
    assert_close(solid.attenuation, Vec3::new(ln2 / 2.0, ln2, 0.0));
    assert_eq!(solid.approximation, None);
    let thin = load_one(glass(0.0));
    assert_eq!(
        thin.kind,
        MaterialKind::ThinDielectric {
            ior: 1.5,
            roughness: 0.0,
            transmission: 1.0,
        }
    );
    assert_eq!(thin.attenuation, Vec3::ZERO);
    assert!(thin.approximation.unwrap().contains("attenuation has no effect"));
    // The default distance is infinite: a clear medium.
    let mut clear = glass(0.1);
    clear["extensions"]["KHR_materials_volume"] = json!({ "thicknessFactor": 0.1 });
    assert_eq!(load_one(clear).attenuation, Vec3::ZERO);
}

/// The metallic-roughness BSDF with these factors and no specular extension.
fn glossy(metallic: f32, roughness: f32) -> MaterialKind {
    MaterialKind::MetallicRoughness {
        metallic,
        roughness,
        ior: 1.5,
        specular: 1.0,
        specular_color: Vec3::ONE,
    }
}

#[test]
fn materials_glossy_kinds() {
    let base = Vec3::new(0.5, 0.25, 0.125);
    // Rough metals and dielectrics are the GGX BSDF, exactly.
    for (m, r) in [
        (1.0, 0.8),
        (1.0, 0.5),
        (1.0, 0.2),
        (0.0, 0.7),
        (0.3, 0.05),
        (0.0, 0.999),
    ] {
        check_material(pbr(m, r), glossy(m, r), base, None);
    }
    // KHR_materials_ior and KHR_materials_specular reach the dielectric layer.
    let ext = json!({ "KHR_materials_ior": { "ior": 1.7 },
                      "KHR_materials_specular": { "specularFactor": 0.5, "specularColorFactor": [1.0, 0.5, 2.0] } });
    let kind = MaterialKind::MetallicRoughness {
        metallic: 0.0,
        roughness: 0.4,
        ior: 1.7,
        specular: 0.5,
        specular_color: Vec3::new(1.0, 0.5, 2.0),
    };
    check_material(with_ext(pbr(0.0, 0.4), ext), kind, base, None);
    // With the specular extension, roughness 1 is no longer plain Lambertian.
    let ext = json!({ "KHR_materials_specular": { "specularFactor": 0.0 } });
    let kind = MaterialKind::MetallicRoughness {
        metallic: 0.0,
        roughness: 1.0,
        ior: 1.5,
        specular: 0.0,
        specular_color: Vec3::ONE,
    };
    check_material(with_ext(pbr(0.0, 1.0), ext), kind, base, None);
    // On a pure metal the dielectric's factors do nothing, and say so.
    let ext = json!({ "KHR_materials_ior": { "ior": 1.7 } });
    let kind = MaterialKind::MetallicRoughness {
        metallic: 1.0,
        roughness: 0.4,
        ior: 1.7,
        specular: 1.0,
        specular_color: Vec3::ONE,
    };
    check_material(
        with_ext(pbr(1.0, 0.4), ext),
        kind,
        base,
        Some("KHR_materials_ior 1.7 has no effect"),
    );
}

#[test]
fn materials_approximated_with_a_note() {
    let base = Vec3::new(0.5, 0.25, 0.125);
    use MaterialKind::{Dielectric, Lambertian, Mirror};
    // Smoother than the GGX lobe resolves: a metal is the mirror, a coat
    // over diffuse keeps the smallest roughness.
    check_material(
        pbr(1.0, 0.02),
        Mirror,
        base,
        Some("metallic 1, roughness 0.02 rendered as a perfect mirror"),
    );
    check_material(
        pbr(0.7, 0.0),
        glossy(0.7, 0.0),
        base,
        Some("rendered with roughness 0.0316"),
    );
    check_material(
        pbr(0.0, 0.0),
        glossy(0.0, 0.0),
        base,
        Some("metallic 0, roughness 0 rendered with roughness"),
    );
    // Transmission with a volume: a smooth, partly transmissive dielectric
    // is still glass, and one smoother than GGX resolves is smooth ...
    let solid = |t: f32, m: f32, r: f32| {
        let mut ext = transmission(t);
        ext["KHR_materials_volume"] = json!({ "thicknessFactor": 0.01 });
        with_ext(pbr(m, r), ext)
    };
    check_material(
        solid(0.8, 0.0, 0.0),
        Dielectric { ior: 1.5 },
        base,
        Some("rendered as a smooth dielectric"),
    );
    check_material(
        solid(1.0, 0.0, 0.02),
        Dielectric { ior: 1.5 },
        base,
        Some("tint of the transmission is ignored"),
    );
    check_material(
        solid(1.0, 0.0, 0.02),
        Dielectric { ior: 1.5 },
        base,
        Some("roughness 0.02, transmission 1 rendered as a smooth dielectric"),
    );
    // ... a rough one is the rough dielectric (Walter et al.) ...
    check_material(
        solid(1.0, 0.0, 0.5),
        MaterialKind::RoughDielectric {
            ior: 1.5,
            roughness: 0.5,
        },
        base,
        Some("tint of the transmission is ignored"),
    );
    // ... and a little transmission with a volume is dropped.
    check_material(
        solid(0.3, 0.0, 0.5),
        glossy(0.0, 0.5),
        base,
        Some("transmission below 0.5 with KHR_materials_volume is ignored"),
    );
    // Without a volume, a thin wall of the file's transmission factor and
    // roughness, exactly (KHR_materials_transmission's model: partial
    // transmission over a diffuse base, rough transmission blurred) ...
    let glass = |t: f32, m: f32, r: f32| with_ext(pbr(m, r), transmission(t));
    let thin = |transmission, roughness| MaterialKind::ThinDielectric {
        ior: 1.5,
        roughness,
        transmission,
    };
    for (t, r) in [(0.8, 0.0), (0.3, 0.5), (0.01, 1.0), (1.0, 0.3), (0.5, 0.05)] {
        check_material(glass(t, 0.0, r), thin(t, r), base, None);
    }
    // ... smoother than GGX resolves is smooth, and a metallic factor is
    // dropped below ½ ...
    check_material(
        glass(1.0, 0.0, 0.02),
        thin(1.0, 0.02),
        base,
        Some("rendered as a smooth thin wall"),
    );
    check_material(
        glass(0.6, 0.4, 0.0),
        thin(0.6, 0.0),
        base,
        Some("metallic 0.4, roughness 0, transmission 0.6 rendered as a dielectric thin wall"),
    );
    // ... and metal masks transmission (KHR_materials_transmission: metals are opaque).
    check_material(glass(1.0, 1.0, 0.0), Mirror, base, Some("masked by metallic 1"));
    check_material(
        glass(1.0, 0.5, 0.4),
        glossy(0.5, 0.4),
        base,
        Some("masked by metallic 0.5"),
    );
    // ior 0 (allowed by KHR_materials_ior): Fresnel 1, nothing is transmitted.
    let ior0 = with_ext(
        pbr(0.0, 0.0),
        json!({ "KHR_materials_transmission": { "transmissionFactor": 1.0 },
                                                "KHR_materials_ior": { "ior": 0.0 } }),
    );
    check_material(ior0, Mirror, Vec3::ONE, Some("Fresnel 1"));
    // KHR_materials_ior on an opaque material has no effect, and says so.
    let opaque_ior = with_ext(pbr(0.0, 1.0), json!({ "KHR_materials_ior": { "ior": 2.0 } }));
    check_material(opaque_ior, Lambertian, base, Some("KHR_materials_ior 2 has no effect"));
    // alphaMode is honoured (issue 17), so it is no approximation.
    let alpha = json!({ "alphaMode": "BLEND", "pbrMetallicRoughness": { "metallicFactor": 0.0 } });
    check_material(alpha, Lambertian, Vec3::ONE, None);
}

#[test]
fn materials_use_gltf_defaults() {
    // metallicFactor and roughnessFactor default to 1: a rough metal.
    check_material(json!({}), glossy(1.0, 1.0), Vec3::ONE, None);
    check_material(
        json!({ "pbrMetallicRoughness": { "roughnessFactor": 0.0 } }),
        MaterialKind::Mirror,
        Vec3::ONE,
        None,
    );
    check_material(
        json!({ "pbrMetallicRoughness": { "metallicFactor": 0.0 } }),
        MaterialKind::Lambertian,
        Vec3::ONE,
        None,
    );
    // A primitive without a material gets glTF's default material.
    let scene = load(&quad_doc(json!({}), json!({})));
    assert_eq!(scene.materials.len(), 1);
    let m = &scene.materials[0];
    assert_eq!(
        (m.kind, m.base_color, m.emission),
        (glossy(1.0, 1.0), Vec3::ONE, Vec3::ZERO)
    );
    assert_eq!(m.approximation, None);
    assert!(
        !scene.notes.iter().any(|n| n.starts_with("material \"default\"")),
        "{:?}",
        scene.notes
    );
    assert!(scene.mesh().material_ids.iter().all(|&id| id == 0));
}

#[test]
fn materials_keep_file_order_and_default_comes_last() {
    // Materials 0 and 1 exist; primitive A uses 1, primitive B none.
    let mut doc = Doc::new();
    let mut a = doc.primitive(&QUAD, Some(&QUAD_INDICES));
    a["material"] = json!(1);
    let b = doc.primitive(&QUAD, Some(&QUAD_INDICES));
    let n = doc.mesh_node(vec![a, b], json!({}));
    doc.scene(&[n]);
    doc.material(json!({ "name": "unused", "pbrMetallicRoughness": { "roughnessFactor": 0.0 } }));
    doc.material(json!({ "name": "used", "pbrMetallicRoughness": { "metallicFactor": 0.0 } }));
    let scene = load(&doc);
    let names: Vec<&str> = scene.materials.iter().map(|m| m.name.as_str()).collect();
    assert_eq!(names, ["unused", "used", "default"]);
    assert_eq!(scene.mesh().material_ids, [1, 1, 2, 2]);
    // Notes only for materials that are drawn.
    assert!(
        !scene.notes.iter().any(|n| n.contains("\"unused\"")),
        "{:?}",
        scene.notes
    );
}

/// A quad with base colour factor `factor`, an optional 1×1 texture of
/// sRGB texel `texel`, and optional COLOR_0 `color` (the same at every
/// vertex, as floats or as normalized u16): the base colour where a ray
/// hits it is `expected`.
#[track_caller]
fn check_base_color(factor: [f32; 4], texel: Option<[u8; 3]>, color: Option<(Vec3, bool)>, expected: Vec3) {
    let mut doc = quad_doc(json!({}), json!({ "material": 0 }));
    let mut pbr = json!({ "metallicFactor": 0.0, "baseColorFactor": factor });
    if let Some(t) = texel {
        let image = doc.png_image(1, 1, &t);
        doc.push("textures", json!({ "source": image }));
        pbr["baseColorTexture"] = json!({ "index": 0 });
        let uv = doc.vec2s(&[[0.0, 0.0], [1.0, 0.0], [1.0, 1.0], [0.0, 1.0]]);
        doc.json["meshes"][0]["primitives"][0]["attributes"]["TEXCOORD_0"] = json!(uv);
    }
    if let Some((c, as_u16)) = color {
        let acc = if as_u16 {
            let q = |x: f32| (x * 65535.0).round() as u16;
            let rgba = [q(c.x), q(c.y), q(c.z), 65535];
            doc.u16s(&rgba.repeat(4), "VEC4", true)
        } else {
            doc.vec3s(&[c.to_array(); 4])
        };
        doc.json["meshes"][0]["primitives"][0]["attributes"]["COLOR_0"] = json!(acc);
    }
    doc.material(json!({ "pbrMetallicRoughness": pbr }));
    let scene = load(&doc);
    let h = hit(&scene, Vec3::new(0.3, 0.6, 1.0), -Vec3::Z);
    assert_close(scene.base_color(&h), expected);
    assert_eq!(scene.textures.len(), texel.is_some() as usize);
    assert_eq!(scene.vertex_colors.is_empty(), color.is_none());
}

#[test]
fn base_color_is_factor_times_srgb_texture_times_color0() {
    let f = [0.5, 1.0, 0.25, 1.0];
    let fv = Vec3::new(0.5, 1.0, 0.25);
    let texel = [128u8, 64, 255];
    let t = Vec3::new(srgb_to_linear(128.0 / 255.0), srgb_to_linear(64.0 / 255.0), 1.0);
    let c = Vec3::new(0.5, 0.75, 1.0);
    check_base_color(f, None, None, fv);
    check_base_color(f, Some(texel), None, fv * t);
    check_base_color(f, None, Some((c, false)), fv * c);
    check_base_color(f, Some(texel), Some((c, false)), fv * t * c);
    check_base_color(f, Some(texel), Some((c, true)), fv * t * c);
    // The texture is not taken as linear: 128/255 decodes to ≈ 0.216.
    assert!((t.x - 0.2158605).abs() < 1e-5);
}

#[test]
fn texture_from_an_image_file_beside_the_gltf() {
    let mut doc = quad_doc(json!({}), json!({ "material": 0 }));
    doc.file("my texture.png", png(2, 1, &[255, 0, 0, 0, 0, 255]));
    doc.push("images", json!({ "uri": "my%20texture.png" }));
    doc.push("samplers", json!({ "wrapS": 33071, "wrapT": 33648 }));
    doc.push("textures", json!({ "source": 0, "sampler": 0 }));
    let uv = doc.vec2s(&[[0.0, 0.0], [1.0, 0.0], [1.0, 1.0], [0.0, 1.0]]);
    doc.json["meshes"][0]["primitives"][0]["attributes"]["TEXCOORD_0"] = json!(uv);
    doc.material(json!({ "pbrMetallicRoughness": { "metallicFactor": 0.0, "baseColorTexture": { "index": 0 } } }));
    let scene = load(&doc);
    let t = &scene.textures[0];
    assert_eq!((t.width, t.height), (2, 1));
    assert_close(t.texels[0], Vec3::X);
    assert_close(t.texels[1], Vec3::Z);
    assert_eq!(
        (t.wrap_u, t.wrap_v),
        (sl_scene::Wrap::ClampToEdge, sl_scene::Wrap::MirroredRepeat)
    );
    assert_eq!(scene.materials[0].base_color_texture.map(|t| t.texture), Some(0));
}

#[test]
fn textures_are_decoded_only_for_drawn_materials_and_may_lack_a_source() {
    let mut doc = quad_doc(json!({}), json!({ "material": 1 }));
    // Material 0 is unused and its texture's image file does not exist.
    doc.push("images", json!({ "uri": "absent.png" }));
    doc.push("textures", json!({ "source": 0 }));
    doc.push("textures", json!({})); // no source: glTF allows it (an extension may supply one)
    doc.material(json!({ "pbrMetallicRoughness": { "baseColorTexture": { "index": 0 } } }));
    doc.material(json!({ "pbrMetallicRoughness": { "metallicFactor": 0.0, "baseColorTexture": { "index": 1 } } }));
    let scene = load(&doc);
    assert!(scene.textures.is_empty());
    assert_eq!(scene.materials[1].base_color_texture, None);
    assert!(
        scene.materials[1]
            .approximation
            .as_deref()
            .unwrap()
            .contains("no image source")
    );
}

// ---------------------------------------------------------------------------
// 1. Conventions: geometry and transforms
// ---------------------------------------------------------------------------

/// A chain of nodes (each the parent of the next; the last draws a
/// triangle) with properties `chain`: the triangle's world positions are
/// its local ones under `world`.
#[track_caller]
fn check_transform(chain: &[Value], world: Mat4) {
    let tri = [[0.0, 0.0, 0.0], [1.0, 0.0, 0.0], [0.0, 1.0, 0.5]];
    let mut doc = Doc::new();
    let prim = doc.primitive(&tri, None);
    let mut child = doc.mesh_node(vec![prim], chain.last().unwrap().clone());
    for props in chain.iter().rev().skip(1) {
        let mut p = props.clone();
        p["children"] = json!([child]);
        child = doc.node(p);
    }
    doc.scene(&[child]);
    let scene = load(&doc);
    let flip = world.determinant() < 0.0;
    for (k, p) in tri.iter().enumerate() {
        // A mirroring transform swaps vertices 1 and 2 (winding kept).
        let at = if flip && k > 0 { 3 - k } else { k };
        let got = scene.mesh().positions[scene.mesh().indices[0][at] as usize];
        assert_close(got, world.transform_point3(Vec3::from(*p)));
    }
}

fn matrix(m: Mat4) -> Value {
    json!({ "matrix": m.to_cols_array() })
}

#[test]
fn node_transforms_matrix_trs_and_hierarchy_order() {
    let t = Vec3::new(1.0, 2.0, 3.0);
    let r = rot(Vec3::new(1.0, 2.0, 0.5).normalize(), 0.7);
    let s = Vec3::new(2.0, 0.5, 1.5);
    let m_trs = Mat4::from_scale_rotation_translation(s, r, t);
    let turn = Mat4::from_rotation_z(FRAC_PI_2);
    let shift = Mat4::from_translation(Vec3::X);
    check_transform(&[json!({})], Mat4::IDENTITY);
    check_transform(&[trs(t, r, s)], m_trs);
    check_transform(&[json!({ "translation": t.to_array() })], Mat4::from_translation(t));
    check_transform(&[json!({ "rotation": r.to_array() })], Mat4::from_quat(r));
    check_transform(&[json!({ "scale": s.to_array() })], Mat4::from_scale(s));
    check_transform(&[matrix(m_trs)], m_trs);
    // Parent × child: rotate-then-shift is not shift-then-rotate.
    check_transform(&[matrix(turn), matrix(shift)], turn * shift);
    check_transform(&[matrix(shift), matrix(turn)], shift * turn);
    check_transform(
        &[
            trs(Vec3::ZERO, rot(Vec3::Z, FRAC_PI_2), Vec3::ONE),
            json!({ "translation": [1, 0, 0] }),
        ],
        turn * shift,
    );
    check_transform(&[matrix(turn), trs(t, r, s)], turn * m_trs);
    check_transform(
        &[trs(t, r, s), matrix(turn), json!({ "scale": [3, 3, 3] })],
        m_trs * turn * Mat4::from_scale(Vec3::splat(3.0)),
    );
    // A shear matrix (not expressible as TRS).
    let shear = Mat4::from_cols_array(&[
        1.0, 0.0, 0.0, 0.0, 0.5, 1.0, 0.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 0.0, 1.0,
    ]);
    check_transform(&[matrix(shear)], shear);
    // Mirroring transforms (negative determinant).
    check_transform(
        &[json!({ "scale": [-1, 1, 1] })],
        Mat4::from_scale(Vec3::new(-1.0, 1.0, 1.0)),
    );
    check_transform(
        &[matrix(turn), json!({ "scale": [1, -2, 1] })],
        turn * Mat4::from_scale(Vec3::new(1.0, -2.0, 1.0)),
    );
}

#[test]
fn deep_hierarchy_does_not_overflow_the_stack() {
    let depth = 50_000;
    let mut doc = Doc::new();
    let prim = doc.primitive(&QUAD, Some(&QUAD_INDICES));
    let mut child = doc.mesh_node(vec![prim], json!({}));
    for _ in 0..depth {
        child = doc.node(json!({ "children": [child], "translation": [0.0, 0.0, 1.0] }));
    }
    doc.scene(&[child]);
    let scene = load(&doc);
    assert_eq!(scene.mesh().len(), 2);
    assert_eq!(scene.mesh().positions[0].z, depth as f32);
}

/// A triangle whose NORMALs equal its face normal, under node properties
/// `node`: imported, its geometric normal (by winding) is `front`, and the
/// vertex normals — transformed by the inverse transpose — agree with it.
#[track_caller]
fn check_normals(node: Value, front: Vec3) {
    let tri = [[0.0, 0.0, 0.0], [1.0, 0.0, 0.0], [0.0, 1.0, 1.0]];
    let n = Vec3::new(0.0, -1.0, 1.0).normalize(); // (p1 − p0) × (p2 − p0)
    let mut doc = Doc::new();
    let mut prim = doc.primitive(&tri, None);
    prim["attributes"]["NORMAL"] = json!(doc.vec3s(&[n.to_array(); 3]));
    let node_index = doc.mesh_node(vec![prim], node);
    doc.scene(&[node_index]);
    let scene = load(&doc);
    let mesh = scene.mesh();
    assert_close(mesh.geometric_normal(0), front);
    for v in &mesh.normals {
        assert_close(*v, front);
    }
    // And at a hit, shading and geometric normals agree.
    let c = (mesh.positions[0] + mesh.positions[1] + mesh.positions[2]) / 3.0;
    let h = hit(&scene, c + front, -front);
    assert_close(h.n_shading, h.n_geom);
}

#[test]
fn normals_by_inverse_transpose_and_mirrors_keep_the_front_face() {
    let n = Vec3::new(0.0, -1.0, 1.0).normalize();
    let s = Vec3::new(1.0, 4.0, 0.5);
    let m = |s: Vec3| normal_under(Mat4::from_scale(s), n);
    check_normals(json!({}), n);
    check_normals(json!({ "scale": s.to_array() }), m(s));
    let r = rot(Vec3::new(1.0, 1.0, 0.0).normalize(), 0.9);
    check_normals(trs(Vec3::new(3.0, 0.0, 0.0), r, Vec3::ONE), r * n);
    check_normals(trs(Vec3::ZERO, r, s), r * m(s));
    // Mirrors: the winding is flipped back so the file's front face stays
    // the front face, and geometric and shading normals keep agreeing.
    check_normals(json!({ "scale": [-1, 1, 1] }), n);
    check_normals(json!({ "scale": [1, 1, -1] }), Vec3::new(0.0, -1.0, -1.0).normalize());
    check_normals(json!({ "scale": [1, -3, 1] }), m(Vec3::new(1.0, -3.0, 1.0)));
    let shear = Mat4::from_cols_array(&[
        1.0, 0.0, 0.0, 0.0, 0.5, 1.0, 0.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 0.0, 1.0,
    ]);
    check_normals(matrix(shear), normal_under(shear, n));
}

/// The unit normal `n` under the transform `m` (by the inverse transpose).
fn normal_under(m: Mat4, n: Vec3) -> Vec3 {
    (glam::Mat3::from_mat4(m).inverse().transpose() * n).normalize()
}

#[test]
fn non_indexed_meshes_strips_and_fans() {
    // Non-indexed: every three vertices are a triangle.
    let mut doc = Doc::new();
    let six = [QUAD[0], QUAD[1], QUAD[2], QUAD[0], QUAD[2], QUAD[3]];
    let prim = doc.primitive(&six, None);
    let n = doc.mesh_node(vec![prim], json!({}));
    doc.scene(&[n]);
    let scene = load(&doc);
    assert_eq!(scene.mesh().indices, [[0, 1, 2], [3, 4, 5]]);
    // Strip and fan of the same quad: two triangles, both facing +Z.
    for (mode, verts) in [(5, [QUAD[0], QUAD[1], QUAD[3], QUAD[2]]), (6, QUAD)] {
        let mut doc = Doc::new();
        let mut prim = doc.primitive(&verts, None);
        prim["mode"] = json!(mode);
        let n = doc.mesh_node(vec![prim], json!({}));
        doc.scene(&[n]);
        let scene = load(&doc);
        assert_eq!(scene.mesh().len(), 2, "mode {mode}");
        for t in 0..2 {
            assert_close(scene.mesh().geometric_normal(t), Vec3::Z);
        }
    }
    // Points and lines are not rendered, with a note.
    let mut doc = Doc::new();
    let mut prim = doc.primitive(&QUAD, None);
    prim["mode"] = json!(1);
    let n = doc.mesh_node(vec![prim], json!({}));
    doc.scene(&[n]);
    let scene = load(&doc);
    assert_eq!(scene.mesh().len(), 0);
    assert!(
        scene
            .notes
            .iter()
            .any(|n| n.contains("Lines primitives are not rendered")),
        "{:?}",
        scene.notes
    );
}

#[test]
fn flat_normals_where_normal_is_absent() {
    // Primitive 0 has NORMALs (tilted on purpose), primitive 1 has none.
    let mut doc = Doc::new();
    let mut smooth = doc.primitive(&QUAD, Some(&QUAD_INDICES));
    let tilted = Vec3::new(0.3, 0.0, 1.0).normalize();
    smooth["attributes"]["NORMAL"] = json!(doc.vec3s(&[tilted.to_array(); 4]));
    let lifted: Vec<[f32; 3]> = QUAD.iter().map(|p| [p[0] + 2.0, p[1], p[2]]).collect();
    let flat = doc.primitive(&lifted, Some(&QUAD_INDICES));
    let n = doc.mesh_node(vec![smooth, flat], json!({}));
    doc.scene(&[n]);
    let scene = load(&doc);
    let h = hit(&scene, Vec3::new(0.5, 0.5, 1.0), -Vec3::Z);
    assert_close(h.n_shading, tilted);
    let h = hit(&scene, Vec3::new(2.5, 0.5, 1.0), -Vec3::Z);
    assert_close(h.n_shading, Vec3::Z);
    assert_close(h.n_geom, Vec3::Z);
    // Without any NORMAL the mesh has none.
    let scene = load(&quad_doc(json!({}), json!({})));
    assert!(scene.mesh().normals.is_empty());
}

// ---------------------------------------------------------------------------
// 1. Conventions: camera
// ---------------------------------------------------------------------------

/// Camera nodes `cameras` (camera JSON, node properties) as roots beside a
/// quad: the scene's camera is at `position`, looks along `forward` with up
/// `up` and has `yfov`.
#[track_caller]
fn check_camera(cameras: &[(Value, Value)], position: Vec3, forward: Vec3, up: Vec3, yfov: f32) {
    let mut doc = quad_doc(json!({}), json!({}));
    let mut roots = vec![0];
    for (cam, node) in cameras {
        let c = doc.push("cameras", cam.clone());
        let mut node = node.clone();
        node["camera"] = json!(c);
        roots.push(doc.node(node));
    }
    doc.scene(&roots);
    let scene = load(&doc);
    let cam = scene.camera;
    assert_close(cam.position, position);
    assert_close(cam.forward, forward);
    assert_close(cam.up, up);
    assert_close(cam.right, forward.cross(up));
    assert_closef(cam.yfov, yfov);
    assert!(!has_note(&scene, "no perspective camera"), "{:?}", scene.notes);
}

fn perspective(yfov: f32) -> Value {
    json!({ "type": "perspective", "perspective": { "yfov": yfov, "znear": 0.1, "aspectRatio": 1.5 } })
}

#[test]
fn perspective_camera_position_forward_and_yfov() {
    let at = Vec3::new(1.0, 2.0, 3.0);
    let node = json!({ "translation": at.to_array() });
    check_camera(&[(perspective(0.9), node.clone())], at, -Vec3::Z, Vec3::Y, 0.9);
    // Turned 90° about Y: looks down −X.
    let turned = trs(at, rot(Vec3::Y, FRAC_PI_2), Vec3::ONE);
    check_camera(&[(perspective(0.5), turned)], at, -Vec3::X, Vec3::Y, 0.5);
    // Looking down at the floor: up becomes −Z.
    let down = trs(at, rot(Vec3::X, -FRAC_PI_2), Vec3::splat(2.0));
    check_camera(&[(perspective(0.5), down)], at, -Vec3::Y, -Vec3::Z, 0.5);
    // The first perspective camera is used; orthographic ones are skipped.
    let ortho = json!({ "type": "orthographic", "orthographic": { "xmag": 1, "ymag": 1, "znear": 0.1, "zfar": 10 } });
    let other = json!({ "translation": [9, 9, 9] });
    check_camera(
        &[(ortho, other.clone()), (perspective(0.9), node.clone())],
        at,
        -Vec3::Z,
        Vec3::Y,
        0.9,
    );
    check_camera(
        &[(perspective(0.9), node), (perspective(0.3), other)],
        at,
        -Vec3::Z,
        Vec3::Y,
        0.9,
    );
}

#[test]
fn default_camera_frames_the_scene_and_says_so() {
    let scene = load(&quad_doc(json!({}), json!({})));
    assert!(
        scene
            .notes
            .iter()
            .any(|n| n.contains("no perspective camera") && n.contains("default")),
        "{:?}",
        scene.notes
    );
    let cam = scene.camera;
    assert_close(cam.forward, -Vec3::Z);
    // It looks at the centre of the bounds from the front.
    let to_centre = (scene.bounds.center() - cam.position).normalize();
    assert_close(to_centre, cam.forward);
    assert!(cam.position.z > 1.0);
}

// ---------------------------------------------------------------------------
// 2. Real files
// ---------------------------------------------------------------------------

fn sample_path(name: &str) -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("tests/data/gltf-samples")
        .join(name)
}

/// The real file `name` loads, with `triangles` triangles, and `facts` hold.
#[track_caller]
fn check_sample(name: &str, triangles: usize, facts: impl FnOnce(&Scene)) {
    let scene = load_gltf(&sample_path(name), &ImportOptions::default()).unwrap_or_else(|e| panic!("{e}"));
    assert_eq!(scene.mesh().len(), triangles, "{name}");
    facts(&scene);
}

fn has_note(scene: &Scene, text: &str) -> bool {
    scene.notes.iter().any(|n| n.contains(text))
}

#[test]
fn every_sample_file_loads() {
    let dir = sample_path("");
    let mut n = 0;
    for entry in std::fs::read_dir(&dir).unwrap() {
        let path = entry.unwrap().path();
        if path.extension().is_some_and(|e| e == "gltf" || e == "glb") {
            load_gltf(&path, &ImportOptions::default()).unwrap_or_else(|e| panic!("{e}"));
            n += 1;
        }
    }
    assert_eq!(n, 13);
    // Their attribution travels with them.
    let sources = std::fs::read_to_string(dir.join("SOURCES.md")).unwrap();
    for entry in std::fs::read_dir(&dir).unwrap() {
        let name = entry.unwrap().file_name().into_string().unwrap();
        if name.ends_with(".gltf") {
            assert!(sources.contains(&format!("| {name} |")), "{name} is not in SOURCES.md");
        }
    }
    assert!(dir.join("README.md").exists());
}

#[test]
fn sample_triangles() {
    check_sample("Triangle.gltf", 1, |s| {
        assert_eq!(s.mesh().positions, [Vec3::ZERO, Vec3::X, Vec3::Y]);
        assert!(has_note(s, "no perspective camera") && has_note(s, "no lights"));
    });
    check_sample("TriangleWithoutIndices.gltf", 1, |s| {
        assert_eq!(s.mesh().indices, [[0, 1, 2]]);
        assert_eq!(s.mesh().positions, [Vec3::ZERO, Vec3::X, Vec3::Y]);
    });
    check_sample("SimpleMeshes.gltf", 2, |s| {
        // One mesh drawn by two nodes, the second moved by +1 in x.
        let m = s.mesh();
        assert_eq!(m.positions.len(), 6);
        for k in 0..3 {
            assert_close(m.positions[k + 3], m.positions[k] + Vec3::X);
        }
        assert_eq!(m.normals.len(), 6);
    });
    check_sample("AnimatedTriangle.gltf", 1, |s| {
        assert!(has_note(s, "animations are ignored"), "{:?}", s.notes)
    });
}

#[test]
fn sample_sparse_accessor_values_are_applied() {
    check_sample("SimpleSparseAccessor.gltf", 12, |s| {
        let p = &s.mesh().positions;
        assert_eq!(p.len(), 14);
        // Base values: a 7 × 2 grid; the sparse values lift vertices 8, 10, 12.
        assert_eq!(p[7], Vec3::new(0.0, 1.0, 0.0));
        assert_eq!(p[8], Vec3::new(1.0, 2.0, 0.0));
        assert_eq!(p[9], Vec3::new(2.0, 1.0, 0.0));
        assert_eq!(p[10], Vec3::new(3.0, 3.0, 0.0));
        assert_eq!(p[12], Vec3::new(5.0, 4.0, 0.0));
        assert_eq!(p[13], Vec3::new(6.0, 1.0, 0.0));
    });
}

#[test]
fn sample_cameras_picks_the_perspective_camera() {
    check_sample("Cameras.gltf", 2, |s| {
        let c = s.camera;
        assert_close(c.position, Vec3::new(0.5, 0.5, 3.0));
        assert_close(c.forward, -Vec3::Z);
        assert_closef(c.yfov, 0.7);
        assert!(has_note(s, "orthographic camera 1 is ignored"), "{:?}", s.notes);
        assert!(!has_note(s, "default one"));
    });
}

#[test]
fn sample_boxes() {
    check_sample("Box.gltf", 12, |s| {
        // Old COLLADA2GLTF export, two accessors in one view without a byteStride.
        assert_eq!(s.materials.len(), 1);
        assert_close(s.materials[0].base_color, Vec3::new(0.8, 0.0, 0.0));
        // No factors: glTF's defaults, a rough metal (the GGX BSDF, exact).
        assert_eq!(s.materials[0].kind, glossy(1.0, 1.0));
        assert!(!has_note(s, "metallic 1, roughness 1"));
        // The parent's matrix turns +Y up into −Z... and the box spans ±0.5.
        assert_close(s.bounds.min, Vec3::splat(-0.5));
        assert_close(s.bounds.max, Vec3::splat(0.5));
        assert_eq!(s.mesh().normals.len(), 24);
        for (t, _) in s.mesh().indices.iter().enumerate() {
            // Outward-facing: the front normal points away from the centre.
            let [a, b, c] = s.mesh().vertices(t as u32);
            assert!(s.mesh().geometric_normal(t as u32).dot((a + b + c) / 3.0) > 0.0);
        }
    });
    check_sample("BoxTextured.gltf", 12, |s| {
        assert_eq!(s.textures.len(), 1);
        assert_eq!(s.materials[0].base_color_texture.map(|t| t.texture), Some(0));
        assert_eq!(s.materials[0].kind, MaterialKind::Lambertian);
        assert_eq!(s.mesh().texcoords.len(), 24);
        let t = &s.textures[0];
        assert!(t.width > 1 && t.height > 1);
        assert!(t.texels.iter().all(|c| c.is_finite() && c.max_element() <= 1.0));
    });
    check_sample("BoxVertexColors.gltf", 12, |s| {
        assert_eq!(s.vertex_colors.len(), s.mesh().positions.len());
        assert!(
            s.vertex_colors.iter().any(|c| *c != s.vertex_colors[0]),
            "all vertex colours equal"
        );
        assert!(
            s.vertex_colors
                .iter()
                .all(|c| c.min_element() >= 0.0 && c.max_element() <= 1.0)
        );
    });
}

#[test]
fn sample_validator_extension_files_import_their_values() {
    check_sample("Validator_KHR_lights_punctual_valid_full.gltf", 0, |s| {
        // No `scene` index: the first scene is used.
        assert_eq!(s.lights.len(), 1);
        let c = Vec3::new(0.75, 0.3, 1.0);
        assert_light(&s.lights[0], &spot(Vec3::ZERO, -Vec3::Z, c * 2.45, 0.2, 1.0));
        assert!(has_note(s, "`range` is ignored"));
    });
    check_sample("Validator_KHR_materials_emissive_strength_valid.gltf", 0, |s| {
        let e: Vec<Vec3> = s.materials.iter().map(|m| m.emission).collect();
        assert_eq!(e, [Vec3::new(2.0, 0.0, 0.0), Vec3::new(0.0, 1.0, 0.0), Vec3::ZERO]);
        assert!(has_note(s, "no scene"));
    });
    check_sample("Validator_KHR_materials_ior_valid.gltf", 0, |s| {
        // Opaque (rough metal by the defaults), so ior cannot matter, and a note says so.
        let notes: Vec<&str> = s
            .materials
            .iter()
            .map(|m| m.approximation.as_deref().unwrap())
            .collect();
        assert_eq!(notes.len(), 3);
        for (note, ior) in notes.iter().zip(["2", "1.5", "0"]) {
            assert!(
                note.contains(&format!("KHR_materials_ior {ior} has no effect")),
                "{note}"
            );
        }
    });
    check_sample("Validator_KHR_materials_transmission_valid.gltf", 0, |s| {
        // transmissionFactor 0.5 under the default metallic 1: a rough metal.
        let m = &s.materials[0];
        assert_eq!(m.kind, glossy(1.0, 1.0));
        let note = m.approximation.as_deref().unwrap();
        assert!(
            note.contains("transmission 0.5") && note.contains("transmissionTexture"),
            "{note}"
        );
    });
}

// ---------------------------------------------------------------------------
// 3. Bad input
// ---------------------------------------------------------------------------

/// A valid one-quad document with a bufferView-backed accessor for each
/// attribute, to break in various ways.
fn good_doc() -> Doc {
    quad_doc(json!({}), json!({}))
}

/// `good_doc` with `edit` applied to its JSON must fail with `keywords` in
/// every container.
#[track_caller]
fn check_bad_json(edit: impl FnOnce(&mut Value), keywords: &[&str]) {
    let mut doc = good_doc();
    edit(&mut doc.json);
    load_err(&doc, keywords);
}

#[test]
fn bad_missing_file() {
    let dir = TempDir::new();
    let path = dir.path("nope.gltf");
    check_message(
        &path,
        load_gltf(&path, &ImportOptions::default()),
        &["cannot read the scene file"],
    );
}

#[test]
fn bad_truncated_glb() {
    let dir = TempDir::new();
    let path = good_doc().write(&dir, "whole", Container::Glb);
    let bytes = std::fs::read(&path).unwrap();
    let cut = |name: &str, len: usize, keywords: &[&str]| {
        let p = dir.path(name);
        std::fs::write(&p, &bytes[..len]).unwrap();
        check_message(&p, load_gltf(&p, &ImportOptions::default()), keywords);
    };
    cut("half.glb", bytes.len() / 2, &["truncated", "declares"]);
    cut("ten.glb", 10, &["only 10 bytes", "12-byte header", "truncated"]);
    cut("header.glb", 12, &["truncated"]);
    cut("json-cut.glb", 40, &["truncated"]);
    // A .glb header that lies about its length, and other corruption.
    let mut lie = bytes.clone();
    lie[8..12].copy_from_slice(&8u32.to_le_bytes());
    let p = dir.path("short-length.glb");
    std::fs::write(&p, &lie).unwrap();
    check_message(
        &p,
        load_gltf(&p, &ImportOptions::default()),
        &["total length of 8 bytes", "too short"],
    );
    let mut v1 = bytes.clone();
    v1[4] = 1;
    let p = dir.path("version1.glb");
    std::fs::write(&p, &v1).unwrap();
    check_message(&p, load_gltf(&p, &ImportOptions::default()), &["version 1"]);
    let mut bad_chunk = bytes.clone();
    bad_chunk[16..20].copy_from_slice(b"JSOX");
    let p = dir.path("chunk.glb");
    std::fs::write(&p, &bad_chunk).unwrap();
    check_message(
        &p,
        load_gltf(&p, &ImportOptions::default()),
        &["\"JSOX\"", "JSON chunk"],
    );
    let p = dir.path("not-binary.glb");
    std::fs::write(&p, b"{\"asset\": {\"version\": \"2.0\"}}").unwrap();
    check_message(&p, load_gltf(&p, &ImportOptions::default()), &["magic"]);
    // A .glb whose buffer has no BIN chunk to take.
    let doc = good_doc();
    let json = doc.json_for(Container::Glb, "");
    let p = dir.path("no-bin.glb");
    std::fs::write(&p, glb_chunks(&json, None)).unwrap();
    check_message(
        &p,
        load_gltf(&p, &ImportOptions::default()),
        &["buffer 0", "no BIN chunk"],
    );
}

#[test]
fn bad_missing_bin_beside_gltf() {
    let dir = TempDir::new();
    let path = good_doc().write(&dir, "lonely", Container::Bin);
    std::fs::remove_file(dir.path("lonely.bin")).unwrap();
    check_message(
        &path,
        load_gltf(&path, &ImportOptions::default()),
        &["buffer 0", "lonely.bin", "looked up at"],
    );
    // A buffer without a uri in a .gltf.
    let mut doc = good_doc();
    doc.json["buffers"] = json!([{ "byteLength": doc.bin.len() }]);
    let path = doc.write(&dir, "no-uri", Container::Embedded);
    check_message(
        &path,
        load_gltf(&path, &ImportOptions::default()),
        &["buffer 0 has no `uri`"],
    );
    // A uri whose percent-escapes are not UTF-8, or of an unknown scheme.
    for (uri, k) in [
        ("%FF%FE.bin", "percent-escapes"),
        ("https://example.com/a.bin", "scheme"),
    ] {
        let mut doc = good_doc();
        doc.json["buffers"] = json!([{ "byteLength": doc.bin.len(), "uri": uri }]);
        let path = doc.write(&dir, "bad-uri", Container::Embedded);
        check_message(&path, load_gltf(&path, &ImportOptions::default()), &["buffer 0", k]);
    }
}

#[test]
fn bad_buffer_too_short_for_its_views_and_accessors() {
    // The bufferView of POSITION (view 0) runs past the end of the buffer.
    check_bad_json(
        |j| j["bufferViews"][0]["byteLength"] = json!(4096),
        &["bufferView 0", "runs past the end"],
    );
    check_bad_json(
        |j| j["bufferViews"][0]["byteOffset"] = json!(4096),
        &["bufferView 0", "runs past the end"],
    );
    // The accessor runs past the end of its view.
    check_bad_json(
        |j| j["accessors"][0]["count"] = json!(5),
        &["accessor 0 (POSITION", "out of range"],
    );
    check_bad_json(
        |j| j["accessors"][0]["byteOffset"] = json!(4),
        &["accessor 0", "out of range"],
    );
    check_bad_json(
        |j| j["accessors"][1]["count"] = json!(1000),
        &["accessor 1 (indices", "out of range"],
    );
    check_bad_json(
        |j| j["accessors"][0]["count"] = json!(u64::MAX / 2),
        &["accessor 0", "more than 2^64", "out of range"],
    );
    // A stride too small for the elements.
    check_bad_json(
        |j| j["bufferViews"][0]["byteStride"] = json!(4),
        &["byteStride 4", "overlap"],
    );
    // The declared buffer is longer than its data.
    let mut doc = good_doc();
    let n = doc.bin.len();
    let short = format!("data:application/octet-stream;base64,{}", base64(&doc.bin[..n - 8]));
    doc.json["buffers"] = json!([{ "byteLength": n, "uri": short }]);
    load_err(&doc, &["buffer 0", "truncated"]);
}

#[test]
fn bad_accessor_types_and_counts() {
    check_bad_json(
        |j| j["accessors"][0]["type"] = json!("VEC2"),
        &["POSITION", "Vec2 of F32"],
    );
    check_bad_json(
        |j| j["accessors"][0]["componentType"] = json!(5123),
        &["POSITION", "Vec3 of U16"],
    );
    check_bad_json(
        |j| j["accessors"][1]["componentType"] = json!(5126),
        &["indices", "Scalar of F32"],
    );
    check_bad_json(|j| j["accessors"][1]["type"] = json!("VEC2"), &["indices", "Vec2"]);
    check_bad_json(|j| j["accessors"][1]["count"] = json!(0), &["accessor 1", "count 0"]);
    check_bad_json(|j| j["accessors"][0]["count"] = json!(0), &["accessor 0", "count 0"]);
    // An integer attribute that must be normalized is not.
    let mut doc = good_doc();
    let c = doc.u16s(&[65535; 12], "VEC3", false);
    doc.json["meshes"][0]["primitives"][0]["attributes"]["COLOR_0"] = json!(c);
    load_err(&doc, &["COLOR_0", "normalized"]);
    // Schema errors (an index into nothing) are listed.
    check_bad_json(
        |j| j["meshes"][0]["primitives"][0]["attributes"]["POSITION"] = json!(9),
        &["POSITION is accessor 9", "2 accessors"],
    );
    check_bad_json(
        |j| j["meshes"][0]["primitives"][0]["indices"] = json!(9),
        &["glTF 2.0 schema", "indices"],
    );
}

#[test]
fn bad_sparse_accessors() {
    // POSITION of the quad with sparse values over vertex `indices`.
    let sparse = |indices: &[u16], count: usize| {
        let mut doc = good_doc();
        let ib: Vec<u8> = indices.iter().flat_map(|i| i.to_le_bytes()).collect();
        let iv = doc.view(&ib, None);
        let vv = doc.view(&vec![0u8; 12 * indices.len()], None);
        doc.json["accessors"][0]["sparse"] = json!({ "count": count,
            "indices": { "bufferView": iv, "componentType": 5123 }, "values": { "bufferView": vv } });
        doc
    };
    assert_eq!(load(&sparse(&[1, 3], 2)).mesh().positions[3], Vec3::ZERO);
    load_err(&sparse(&[1, 7], 2), &["sparse index 7 is out of range"]);
    load_err(&sparse(&[3, 1], 2), &["increase strictly"]);
    load_err(&sparse(&[1, 1], 2), &["increase strictly"]);
    load_err(&sparse(&[1, 2], 3), &["sparse indices", "out of range"]);
    load_err(&sparse(&[1], 0), &["sparse.count 0"]);
    // A sparse accessor without a bufferView is zeros plus its values, but not billions of them.
    let mut doc = sparse(&[1, 3], 2);
    doc.json["accessors"][0].as_object_mut().unwrap().remove("bufferView");
    let scene = load(&doc);
    assert_eq!(scene.mesh().positions, [Vec3::ZERO; 4]);
    doc.json["accessors"][0]["count"] = json!(4_000_000_000u64);
    load_err(&doc, &["no bufferView", "count 4000000000"]);
}

#[test]
fn bad_index_out_of_range() {
    let mut doc = Doc::new();
    let prim = doc.primitive(&QUAD, Some(&[0, 1, 2, 0, 2, 4]));
    let n = doc.mesh_node(vec![prim], json!({}));
    doc.scene(&[n]);
    load_err(&doc, &["index 4", "out of range", "4 vertices"]);
}

#[test]
fn bad_non_finite_positions() {
    for bad in [f32::NAN, f32::INFINITY, f32::NEG_INFINITY] {
        let mut doc = Doc::new();
        let mut quad = QUAD;
        quad[2][1] = bad;
        let prim = doc.primitive(&quad, Some(&QUAD_INDICES));
        let n = doc.mesh_node(vec![prim], json!({}));
        doc.scene(&[n]);
        load_err(&doc, &["POSITION", "non-finite", "vertex 2"]);
    }
}

#[test]
fn bad_non_finite_node_transforms() {
    // JSON has no NaN; 1e39 overflows f32 to Inf, and Inf·0 in a product is NaN.
    check_bad_json(
        |j| j["nodes"][0]["translation"] = json!([1e39, 0, 0]),
        &["node 0", "non-finite transform"],
    );
    check_bad_json(
        |j| j["nodes"][0]["scale"] = json!([1, -1e39, 1]),
        &["node 0", "non-finite transform"],
    );
    check_bad_json(
        |j| j["nodes"][0]["rotation"] = json!([0, 0, 1e39, 1]),
        &["node 0", "non-finite transform"],
    );
    let mut m = Mat4::IDENTITY.to_cols_array().map(|x| json!(x));
    m[5] = json!(1e39);
    check_bad_json(
        |j| j["nodes"][0]["matrix"] = json!(m),
        &["node 0", "non-finite transform"],
    );
    // Finite nodes whose product overflows.
    check_bad_json(
        |j| {
            j["nodes"][0]["scale"] = json!([1e30, 1e30, 1e30]);
            j["nodes"]
                .as_array_mut()
                .unwrap()
                .push(json!({ "scale": [1e30, 1e30, 1e30], "children": [0] }));
            j["scenes"][0]["nodes"] = json!([1]);
        },
        &["node 0", "non-finite transform"],
    );
    // A camera on a node of zero scale has no orientation.
    check_bad_json(
        |j| {
            j["cameras"] = json!([perspective(0.8)]);
            j["nodes"]
                .as_array_mut()
                .unwrap()
                .push(json!({ "camera": 0, "scale": [0, 0, 0] }));
            j["scenes"][0]["nodes"] = json!([0, 1]);
        },
        &["camera 0", "no orientation"],
    );
}

#[test]
fn bad_material_factors() {
    let with = |m: Value| {
        move |j: &mut Value| {
            j["materials"] = json!([m]);
            j["meshes"][0]["primitives"][0]["material"] = json!(0);
        }
    };
    let pbr = |k: &str, v: Value| json!({ "pbrMetallicRoughness": { k: v } });
    check_bad_json(
        with(pbr("baseColorFactor", json!([1e39, 1, 1, 1]))),
        &["material 0", "non-finite baseColorFactor"],
    );
    check_bad_json(
        with(pbr("roughnessFactor", json!(1e39))),
        &["non-finite roughnessFactor"],
    );
    check_bad_json(
        with(pbr("metallicFactor", json!(-1e39))),
        &["non-finite metallicFactor"],
    );
    // Inf × strength 0 would be NaN radiance.
    let nan_emission = json!({ "emissiveFactor": [1e39, 0, 0],
        "extensions": { "KHR_materials_emissive_strength": { "emissiveStrength": 0 } } });
    check_bad_json(with(nan_emission), &["non-finite emissiveFactor"]);
    let strength = json!({ "emissiveFactor": [1, 1, 1],
        "extensions": { "KHR_materials_emissive_strength": { "emissiveStrength": 1e39 } } });
    check_bad_json(with(strength), &["non-finite KHR_materials_emissive_strength"]);
    check_bad_json(
        with(pbr("roughnessFactor", json!(2.0))),
        &["roughnessFactor outside [0, 1]"],
    );
    check_bad_json(
        with(pbr("baseColorFactor", json!([1, -0.5, 1, 1]))),
        &["baseColorFactor outside [0, 1]"],
    );
    check_bad_json(
        with(json!({ "emissiveFactor": [2, 0, 0] })),
        &["emissiveFactor outside [0, 1]"],
    );
    let ior = json!({ "extensions": { "KHR_materials_ior": { "ior": 0.5 } } });
    check_bad_json(with(ior), &["KHR_materials_ior 0.5"]);
    let specular = json!({ "extensions": { "KHR_materials_specular": { "specularFactor": 1.5 } } });
    check_bad_json(with(specular), &["material 0", "specularFactor 1.5", "[0, 1]"]);
    let color = json!({ "extensions": { "KHR_materials_specular": { "specularColorFactor": [1, -1, 1] } } });
    check_bad_json(with(color), &["specularColorFactor", "≥ 0"]);
    let volume = json!({ "extensions": { "KHR_materials_volume": { "attenuationDistance": -1.0 } } });
    check_bad_json(with(volume), &["material 0", "attenuationDistance -1", "must be > 0"]);
    let thickness = json!({ "extensions": { "KHR_materials_volume": { "thicknessFactor": -0.5 } } });
    check_bad_json(with(thickness), &["thicknessFactor -0.5"]);
    let attenuation = json!({ "extensions": { "KHR_materials_volume": { "attenuationColor": [1.5, 0.5, 0.5] } } });
    check_bad_json(with(attenuation), &["material 0", "attenuationColor", "[0, 1]"]);
    // An unused broken material is still an error: the file is broken.
    check_bad_json(
        |j| j["materials"] = json!([pbr("roughnessFactor", json!(1e39))]),
        &["non-finite roughnessFactor"],
    );
    // Lights too.
    check_bad_json(
        |j| {
            j["extensions"] = json!({ "KHR_lights_punctual": { "lights": [{ "type": "point", "intensity": 1e39 }] } });
            j["nodes"][0]["extensions"] = json!({ "KHR_lights_punctual": { "light": 0 } });
        },
        &["light 0", "non-finite"],
    );
}

#[test]
fn bad_unsupported_required_extension() {
    for ext in [
        "KHR_draco_mesh_compression",
        "KHR_mesh_quantization",
        "EXT_meshopt_compression",
    ] {
        check_bad_json(
            |j| {
                j["extensionsUsed"] = json!([ext]);
                j["extensionsRequired"] = json!([ext]);
            },
            &[ext, "extensionsRequired", "does not support"],
        );
    }
    // Merely used, it is ignored with a note (a supported one is not).
    let mut doc = good_doc();
    doc.json["extensionsUsed"] = json!(["KHR_materials_clearcoat", "KHR_texture_transform"]);
    let scene = load(&doc);
    assert!(
        has_note(&scene, "ignored glTF extensions: KHR_materials_clearcoat"),
        "{:?}",
        scene.notes
    );
    assert!(!has_note(&scene, "KHR_texture_transform"), "{:?}", scene.notes);
}

#[test]
fn bad_texture_images() {
    let textured = |image: Value| {
        let mut doc = good_doc();
        doc.push("images", image);
        doc.push("textures", json!({ "source": 0 }));
        doc.material(json!({ "pbrMetallicRoughness": { "baseColorTexture": { "index": 0 } } }));
        doc.json["meshes"][0]["primitives"][0]["material"] = json!(0);
        doc
    };
    load_err(
        &textured(json!({ "uri": "missing.png" })),
        &["image 0", "missing.png", "looked up at", "material 0"],
    );
    load_err(
        &textured(json!({ "uri": "%C3%28.png" })),
        &["image 0", "percent-escapes"],
    );
    load_err(
        &textured(json!({ "uri": "data:image/png;base64,AAAA" })),
        &["cannot load image 0"],
    );
    load_err(&textured(json!({ "bufferView": 0 })), &["image 0", "mimeType"]);
    load_err(&textured(json!({})), &["image 0", "neither a `uri` nor a `bufferView`"]);
    // Bytes that are not a PNG, in a bufferView.
    let mut doc = textured(json!({ "mimeType": "image/png" }));
    let v = doc.view(b"definitely not a png", None);
    doc.json["images"][0]["bufferView"] = json!(v);
    load_err(&doc, &["cannot load image 0 (in bufferView"]);
    // A PNG cut in half: an error naming the image and the material.
    let whole = png(4, 4, &[200; 48]);
    let mut doc = textured(json!({ "mimeType": "image/png" }));
    let v = doc.view(&whole[..whole.len() / 2], None);
    doc.json["images"][0]["bufferView"] = json!(v);
    load_err(&doc, &["cannot load image 0 (in bufferView", "material 0"]);
    // A sampler enum glTF does not define: the schema error names it.
    let mut doc = textured(json!({ "mimeType": "image/png" }));
    let v = doc.view(&whole, None);
    doc.json["images"][0]["bufferView"] = json!(v);
    doc.push("samplers", json!({ "magFilter": 1234 }));
    doc.json["textures"][0]["sampler"] = json!(0);
    load_err(&doc, &["samplers[0].magFilter", "glTF 2.0 schema"]);
}

#[test]
fn bad_json() {
    let dir = TempDir::new();
    for (name, text, k) in [
        (
            "cut.gltf",
            &b"{ \"asset\": { \"version\": \"2.0\" }, \"nodes\": ["[..],
            "line 1",
        ),
        ("garbage.gltf", b"\x00\x01 not json", "not valid glTF JSON"),
        ("no-asset.gltf", b"{}", "asset"),
        ("empty.gltf", b"", "not valid glTF JSON"),
    ] {
        let p = dir.path(name);
        std::fs::write(&p, text).unwrap();
        check_message(&p, load_gltf(&p, &ImportOptions::default()), &[k]);
    }
    // A .glb with a broken JSON chunk.
    let p = dir.path("bad-json.glb");
    std::fs::write(&p, glb_chunks(b"{ \"asset\": ", None)).unwrap();
    check_message(
        &p,
        load_gltf(&p, &ImportOptions::default()),
        &["JSON chunk of the .glb is invalid"],
    );
}

#[test]
fn bad_node_hierarchies() {
    let chain = |children: &[(usize, &[usize])], roots: &[usize], keywords: &[&str]| {
        check_bad_json(
            |j| {
                for &(n, c) in children {
                    while j["nodes"].as_array().unwrap().len() <= n {
                        j["nodes"].as_array_mut().unwrap().push(json!({}));
                    }
                    j["nodes"][n]["children"] = json!(c);
                }
                j["scenes"][0]["nodes"] = json!(roots);
            },
            keywords,
        )
    };
    chain(&[(0, &[0])], &[0], &["node 0 lists itself", "cycle"]);
    chain(&[(0, &[1]), (1, &[0])], &[0], &["cycle", "node 0"]);
    chain(&[(1, &[2]), (2, &[3]), (3, &[1])], &[0], &["cycle"]);
    chain(
        &[(1, &[0]), (2, &[0])],
        &[1, 2],
        &["node 0 is a child of both node 1 and node 2"],
    );
    chain(&[(1, &[0, 0])], &[1], &["node 1 lists node 0 twice"]);
    chain(&[(1, &[0])], &[1, 0], &["lists node 0 as a root", "child of node 1"]);
    chain(&[], &[0, 0], &["lists node 0 twice"]);
    // A diamond repeated 40 levels deep (2^40 paths) is refused at once.
    check_bad_json(
        |j| {
            // Nodes 2k and 2k+1 both have children 2k−2 and 2k−1 (node 0 is the quad).
            let nodes = j["nodes"].as_array_mut().unwrap();
            nodes.push(json!({}));
            for k in 1..=40 {
                nodes.push(json!({ "children": [2 * k - 2, 2 * k - 1] }));
                nodes.push(json!({ "children": [2 * k - 2, 2 * k - 1] }));
            }
            j["scenes"][0]["nodes"] = json!([80, 81]);
        },
        &["child of both"],
    );
}

/// An 8-bit RGBA PNG.
fn png_rgba(width: u32, height: u32, rgba: &[u8]) -> Vec<u8> {
    let img = image::RgbaImage::from_raw(width, height, rgba.to_vec()).unwrap();
    let mut out = std::io::Cursor::new(Vec::new());
    image::DynamicImage::ImageRgba8(img)
        .write_to(&mut out, image::ImageFormat::Png)
        .unwrap();
    out.into_inner()
}

/// A quad whose base-colour texture is transparent on its left half and
/// opaque on its right, with material `alpha` properties merged in.
fn alpha_quad(alpha: Value) -> Doc {
    let mut doc = quad_doc(json!({}), json!({ "material": 0 }));
    let view = doc.view(&png_rgba(2, 1, &[255, 255, 255, 0, 255, 255, 255, 255]), None);
    doc.push("images", json!({ "bufferView": view, "mimeType": "image/png" }));
    doc.push("samplers", json!({ "wrapS": 33071, "wrapT": 33071 }));
    doc.push("textures", json!({ "source": 0, "sampler": 0 }));
    let uv = doc.vec2s(&[[0.0, 0.0], [1.0, 0.0], [1.0, 1.0], [0.0, 1.0]]);
    doc.json["meshes"][0]["primitives"][0]["attributes"]["TEXCOORD_0"] = json!(uv);
    let mut m = json!({ "pbrMetallicRoughness": { "metallicFactor": 0.0, "baseColorTexture": { "index": 0 } } });
    merge(&mut m, alpha);
    doc.material(m);
    doc
}

/// Whether a ray down onto the quad at `x` (u = x) stops there, and
/// whether it counts as occluded.
fn stops_at(scene: &Scene, x: f32) -> (bool, bool) {
    let ray = Ray::new(Vec3::new(x, 0.5, 1.0), Vec3::new(0.0, 0.0, -1.0) + Vec3::ZERO);
    (
        scene.bvh.intersect(&ray, f32::INFINITY).is_some(),
        scene.bvh.occluded(&ray, f32::INFINITY),
    )
}

#[test]
fn alpha_mask_cuts_the_texture_alpha_out_of_every_query() {
    let scene = load(&alpha_quad(json!({ "alphaMode": "MASK", "alphaCutoff": 0.5 })));
    assert_eq!(scene.materials[0].alpha.mode, sl_scene::AlphaMode::Mask { cutoff: 0.5 });
    assert_eq!(scene.alpha_textures.len(), 1);
    assert!(scene.bvh.has_any_hit());
    assert_eq!(stops_at(&scene, 0.1), (false, false), "through the hole");
    assert_eq!(stops_at(&scene, 0.9), (true, true), "on the opaque half");
    // A cutoff above every alpha cuts out the whole quad.
    let scene = load(&alpha_quad(json!({ "alphaMode": "MASK", "alphaCutoff": 1.5 })));
    assert_eq!(stops_at(&scene, 0.9), (false, false));
    // OPAQUE ignores alpha and decodes no coverage texture.
    let scene = load(&alpha_quad(json!({})));
    assert_eq!(stops_at(&scene, 0.1), (true, true));
    assert!(scene.alpha_textures.is_empty() && !scene.bvh.has_any_hit());
}

#[test]
fn alpha_blend_stops_a_share_of_rays_equal_to_alpha() {
    let scene = load(&alpha_quad(json!({
        "alphaMode": "BLEND",
        "pbrMetallicRoughness": { "baseColorFactor": [1.0, 1.0, 1.0, 0.4] }
    })));
    assert_eq!(stops_at(&scene, 0.1), (false, false), "alpha 0 never stops");
    let n = 4000;
    let stopped = (0..n)
        .filter(|&i| stops_at(&scene, 0.8 + 0.15 * i as f32 / n as f32).0)
        .count();
    // alpha 0.4 × texture 1 there; σ = √(0.24/n) ≈ 0.008.
    assert!((stopped as f64 / n as f64 - 0.4).abs() < 0.04, "{stopped} of {n}");
}

#[test]
fn a_negative_alpha_cutoff_is_refused_naming_the_material() {
    let mut doc = alpha_quad(json!({ "alphaMode": "MASK", "alphaCutoff": -0.5 }));
    doc.json["materials"][0]["name"] = json!("leaves");
    load_err(&doc, &["material \"leaves\"", "alphaCutoff"]);
}

// ---------------------------------------------------------------------------
// Textures beyond the base colour: texture-coordinate sets, transforms,
// filters, metallic-roughness and emissive textures
// ---------------------------------------------------------------------------

/// A 4×4 RGB image of distinct texels: texel (i, j) (column, row) is
/// `(60 i, 60 j, 200)`.
fn distinct_texels() -> Vec<u8> {
    (0..16u8).flat_map(|k| [k % 4 * 60, k / 4 * 60, 200]).collect()
}

/// The quad of `quad_doc` with TEXCOORD_0 constant (a texture read there
/// shows one texel) and TEXCOORD_1 = its (x, y); material 0 reads the
/// 4×4 `distinct_texels` with a NEAREST sampler through `texture_info`.
fn two_uv_sets_quad(texture_info: Value) -> Doc {
    let mut doc = quad_doc(json!({}), json!({ "material": 0 }));
    let image = doc.png_image(4, 4, &distinct_texels());
    doc.push("samplers", json!({ "magFilter": 9728, "minFilter": 9728 }));
    doc.push("textures", json!({ "source": image, "sampler": 0 }));
    let uv0 = doc.vec2s(&[[0.9, 0.9]; 4]);
    let uv1 = doc.vec2s(&[[0.0, 0.0], [1.0, 0.0], [1.0, 1.0], [0.0, 1.0]]);
    let attributes = &mut doc.json["meshes"][0]["primitives"][0]["attributes"];
    attributes["TEXCOORD_0"] = json!(uv0);
    attributes["TEXCOORD_1"] = json!(uv1);
    doc.material(json!({ "name": "checker", "pbrMetallicRoughness": { "metallicFactor": 0.0, "baseColorTexture": texture_info } }));
    doc
}

/// One ray per pixel of a 16×16 image of the quad: each sees the texel
/// that `KHR_texture_transform` (`offset`, `rotation`, `scale`; the
/// spec's translation · rotation · scale) of its TEXCOORD_1 = (x, y)
/// falls in under REPEAT, worked out here by hand. Pixels within 10⁻³
/// texel of a texel edge are skipped (either side is right there).
fn check_texel_per_pixel(texture_info: Value, offset: [f32; 2], rotation: f32, scale: [f32; 2]) {
    let scene = load(&two_uv_sets_quad(texture_info));
    assert_eq!(scene.textures[0].filter, sl_scene::Filter::Nearest);
    assert_eq!(scene.mesh().texcoord_sets.len(), 1);
    let texels = distinct_texels();
    let (s, c) = rotation.sin_cos();
    let mut checked = 0;
    for j in 0..16 {
        for i in 0..16 {
            let (x, y) = ((i as f32 + 0.5) / 16.0, (j as f32 + 0.5) / 16.0);
            let (sx, sy) = (scale[0] * x, scale[1] * y);
            let (u, v) = (c * sx + s * sy + offset[0], -s * sx + c * sy + offset[1]);
            let (tu, tv) = (u * 4.0, v * 4.0);
            let near_edge = |t: f32| (t - t.round()).abs() < 1e-3;
            if near_edge(tu) || near_edge(tv) {
                continue;
            }
            let k = (tv.floor().rem_euclid(4.0) * 4.0 + tu.floor().rem_euclid(4.0)) as usize;
            let texel = Vec3::from_slice(&[0, 1, 2].map(|ch| srgb_to_linear(texels[3 * k + ch] as f32 / 255.0)));
            let h = hit(&scene, Vec3::new(x, y, 1.0), -Vec3::Z);
            let got = scene.base_color(&h);
            assert!(
                close(got, texel),
                "pixel ({i}, {j}), uv' ({u}, {v}): {got} ≠ texel {k} {texel}"
            );
            checked += 1;
        }
    }
    assert!(checked > 200, "only {checked} pixels away from texel edges");
}

#[test]
fn texcoord_1_and_texture_transform_give_the_analytic_texel_per_pixel() {
    // TEXCOORD_1 as the reference names it.
    check_texel_per_pixel(json!({ "index": 0, "texCoord": 1 }), [0.0, 0.0], 0.0, [1.0, 1.0]);
    // TEXCOORD_1 by the extension's override, through offset, rotation and
    // scale (coordinates beyond [0, 1] repeat).
    let transform = json!({ "offset": [0.3, -0.2], "rotation": 0.4, "scale": [1.7, 0.8], "texCoord": 1 });
    check_texel_per_pixel(
        json!({ "index": 0, "texCoord": 0, "extensions": { "KHR_texture_transform": transform } }),
        [0.3, -0.2],
        0.4,
        [1.7, 0.8],
    );
    // The spec's example: the lower left quadrant, turned 90°.
    let transform = json!({ "offset": [0.0, 1.0], "rotation": FRAC_PI_2, "scale": [0.5, 0.5], "texCoord": 1 });
    check_texel_per_pixel(
        json!({ "index": 0, "extensions": { "KHR_texture_transform": transform } }),
        [0.0, 1.0],
        FRAC_PI_2,
        [0.5, 0.5],
    );
}

#[test]
fn a_texcoord_index_the_primitive_lacks_is_refused_naming_the_material() {
    load_err(
        &two_uv_sets_quad(json!({ "index": 0, "texCoord": 2 })),
        &["material \"checker\"", "TEXCOORD_2", "TEXCOORD_0, TEXCOORD_1"],
    );
    // 1e39 overflows f32 to infinity.
    let transform = json!({ "rotation": 1e39 });
    let doc = two_uv_sets_quad(json!({ "index": 0, "extensions": { "KHR_texture_transform": transform } }));
    load_err(&doc, &["material \"checker\"", "KHR_texture_transform", "non-finite"]);
}

/// A quad whose material (factors `pbr` merged in) has a NEAREST
/// metallic-roughness texture of three texels across u: (·, 255, 0) rough
/// dielectric, (·, 0, 255) smooth metal, (·, 128, 0) half rough.
fn metallic_roughness_quad(pbr: Value) -> Scene {
    let mut doc = quad_doc(json!({}), json!({ "material": 0 }));
    let image = doc.png_image(3, 1, &[0, 255, 0, 0, 0, 255, 0, 128, 0]);
    doc.push("samplers", json!({ "magFilter": 9728 }));
    doc.push("textures", json!({ "source": image, "sampler": 0 }));
    let uv = doc.vec2s(&[[0.0, 0.0], [1.0, 0.0], [1.0, 1.0], [0.0, 1.0]]);
    doc.json["meshes"][0]["primitives"][0]["attributes"]["TEXCOORD_0"] = json!(uv);
    let mut m = json!({ "baseColorFactor": [0.8, 0.6, 0.4, 1.0], "metallicRoughnessTexture": { "index": 0 } });
    merge(&mut m, pbr);
    doc.material(json!({ "pbrMetallicRoughness": m }));
    load(&doc)
}

#[test]
fn metallic_roughness_texture_sets_the_bsdf_per_hit() {
    use sl_scene::Bsdf;
    let base = Vec3::new(0.8, 0.6, 0.4);
    let at = |scene: &Scene, u: f32| scene.bsdf(&hit(scene, Vec3::new(u, 0.5, 1.0), -Vec3::Z));
    // glTF's default factors (1, 1): the texture alone decides.
    let scene = metallic_roughness_quad(json!({}));
    assert!(matches!(
        scene.materials[0].kind,
        MaterialKind::MetallicRoughness { .. }
    ));
    assert_eq!(
        at(&scene, 0.1),
        Bsdf::Lambertian { albedo: base },
        "metallic 0, roughness 1"
    );
    assert_eq!(
        at(&scene, 0.5),
        Bsdf::Mirror { reflectance: base },
        "metallic 1, roughness 0"
    );
    // Green is linear data, not sRGB: roughness 128/255, α = roughness².
    let Bsdf::MetallicRoughness(mr) = at(&scene, 0.9) else {
        panic!("{:?}", at(&scene, 0.9))
    };
    let r = 128.0 / 255.0;
    assert_closef(mr.distribution.alpha, r * r);
    assert_eq!((mr.metallic, mr.base_color), (0.0, base));
    // The factors scale the texels: metallic 0.5 × 1, roughness 0.5 × 1.
    let scene = metallic_roughness_quad(json!({ "metallicFactor": 0.5, "roughnessFactor": 0.5 }));
    let Bsdf::MetallicRoughness(mr) = at(&scene, 0.5) else {
        panic!()
    };
    assert_closef(mr.metallic, 0.5);
    assert_closef(mr.distribution.alpha, sl_scene::ALPHA_MIN);
    let Bsdf::MetallicRoughness(mr) = at(&scene, 0.1) else {
        panic!()
    };
    assert_closef(mr.metallic, 0.0);
    assert_closef(mr.distribution.alpha, 0.25);
    assert!(
        scene.materials[0].approximation.is_none(),
        "{:?}",
        scene.materials[0].approximation
    );
}

#[test]
fn emissive_texture_scales_the_emission_and_the_light_power() {
    // Emission (0.5, 1, 1) × 2 times a 2×1 sRGB texture: red, then grey 128.
    let mut doc = quad_doc(json!({}), json!({ "material": 0 }));
    let image = doc.png_image(2, 1, &[255, 0, 0, 128, 128, 128]);
    doc.push("samplers", json!({ "magFilter": 9728, "wrapS": 33071 }));
    doc.push("textures", json!({ "source": image, "sampler": 0 }));
    let uv = doc.vec2s(&[[0.0, 0.0], [1.0, 0.0], [1.0, 1.0], [0.0, 1.0]]);
    doc.json["meshes"][0]["primitives"][0]["attributes"]["TEXCOORD_0"] = json!(uv);
    doc.material(json!({
        "emissiveFactor": [0.5, 1.0, 1.0],
        "emissiveTexture": { "index": 0 },
        "extensions": { "KHR_materials_emissive_strength": { "emissiveStrength": 2.0 } }
    }));
    let scene = load(&doc);
    let emission = Vec3::new(1.0, 2.0, 2.0);
    assert_close(scene.materials[0].emission, emission);
    let grey = Vec3::splat(srgb_to_linear(128.0 / 255.0));
    let h = hit(&scene, Vec3::new(0.2, 0.5, 1.0), -Vec3::Z);
    assert_close(scene.emitted(&h, Vec3::Z), emission * Vec3::X);
    let h = hit(&scene, Vec3::new(0.8, 0.5, 1.0), -Vec3::Z);
    assert_close(scene.emitted(&h, Vec3::Z), emission * grey);
    assert_eq!(scene.emitted(&h, -Vec3::Z), Vec3::ZERO, "the back face");
    // Power π · area · mean radiance; the mean of the two halves, to the
    // midpoint rule's accuracy across the hard texel edge (nearest).
    let power: Vec3 = scene.lights.iter().map(|l| l.power(1.0)).sum();
    let expect = std::f32::consts::PI * emission * (Vec3::X + grey) * 0.5;
    assert!(
        (power - expect).abs().max_element() < 0.01 * expect.max_element(),
        "{power} vs {expect}"
    );
    let note = scene.materials[0].approximation.clone().unwrap_or_default();
    assert!(!note.contains("emissiveTexture"), "{note}");
}

#[test]
fn occlusion_texture_is_ignored_with_a_note() {
    let mut doc = quad_doc(json!({}), json!({ "material": 0 }));
    let image = doc.png_image(1, 1, &[128, 128, 128]);
    doc.push("textures", json!({ "source": image }));
    let uv = doc.vec2s(&[[0.0, 0.0], [1.0, 0.0], [1.0, 1.0], [0.0, 1.0]]);
    doc.json["meshes"][0]["primitives"][0]["attributes"]["TEXCOORD_0"] = json!(uv);
    doc.material(json!({ "pbrMetallicRoughness": { "metallicFactor": 0.0 }, "occlusionTexture": { "index": 0 } }));
    let scene = load(&doc);
    assert!(scene.textures.is_empty(), "the occlusion texture is not decoded");
    let note = scene.materials[0].approximation.as_deref().unwrap();
    assert!(note.contains("occlusionTexture ignored"), "{note}");
}

// ---------------------------------------------------------------------------
// Normal maps
// ---------------------------------------------------------------------------

/// The two texels of `normal_map_quad`'s map, 8-bit: red high (tilted
/// about 30° towards the tangent, +u) and green high (towards the
/// bitangent, the image's up) — less than 45°, so a head-on view's
/// mirror direction stays above the surface and no bend applies.
const NORMAL_TEXELS: [u8; 6] = [200, 128, 255, 128, 200, 255];

/// The quad of `quad_doc` (node `node`) facing +Z with NORMAL +Z and
/// glTF's usual texture coordinates (u = x, v = 1 − y: the image upright
/// on the quad), its material "bumpy" reading a NEAREST 2×1 normal map
/// through `normal_texture` (merged into `{ "index": 0 }`); TANGENT
/// (1, 0, 0, 1), the upright image's frame, when `tangent`.
fn normal_map_quad(node: Value, normal_texture: Value, tangent: bool) -> Doc {
    let mut doc = quad_doc(node, json!({ "material": 0 }));
    let image = doc.png_image(2, 1, &NORMAL_TEXELS);
    doc.push("samplers", json!({ "magFilter": 9728, "minFilter": 9728 }));
    doc.push("textures", json!({ "source": image, "sampler": 0 }));
    let uv = doc.vec2s(&QUAD.map(|p| [p[0], 1.0 - p[1]]));
    let normal = doc.vec3s(&[[0.0, 0.0, 1.0]; 4]);
    let attributes = &mut doc.json["meshes"][0]["primitives"][0]["attributes"];
    attributes["TEXCOORD_0"] = json!(uv);
    attributes["NORMAL"] = json!(normal);
    if tangent {
        let t = doc.floats(&[1.0, 0.0, 0.0, 1.0].repeat(4), "VEC4");
        doc.json["meshes"][0]["primitives"][0]["attributes"]["TANGENT"] = json!(t);
    }
    let mut info = json!({ "index": 0 });
    merge(&mut info, normal_texture);
    doc.material(json!({ "name": "bumpy", "pbrMetallicRoughness": { "metallicFactor": 0.0 }, "normalTexture": info }));
    doc
}

/// The shading normal a ray straight down onto the quad sees at `(x, y)`
/// (through `Scene::intersect`, which applies normal maps).
fn mapped_normal_at(scene: &Scene, x: f32, y: f32) -> Vec3 {
    let ray = Ray::new(Vec3::new(x, y, 1.0), Vec3::new(0.0, 0.0, -1.0) + Vec3::ZERO);
    scene
        .intersect(&ray, f32::INFINITY)
        .expect("the ray misses the quad")
        .n_shading
}

/// The world normal of 8-bit texel `rgb` at `scale` in the frame
/// (tangent, bitangent, normal), as glTF defines it.
fn texel_normal(rgb: &[u8], scale: f32, [t, b, n]: [Vec3; 3]) -> Vec3 {
    let c = |i: usize| rgb[i] as f32 / 255.0 * 2.0 - 1.0;
    (t * c(0) * scale + b * c(1) * scale + n * c(2)).normalize()
}

/// Tilts where the frame of TANGENT and MikkTSpace's agree: left of the
/// quad the red texel tilts the normal towards +x (the tangent, +u),
/// right of it the green one towards +y (the bitangent: the image's up,
/// where glTF's v decreases); `scale` scales the tilt; a mirroring node
/// transform mirrors the tangent and keeps the bitangent (the sign
/// follows the determinant).
#[test]
fn normal_texture_tilts_the_shading_normal_in_the_file_or_generated_tangent_frame() {
    let upright = [Vec3::X, Vec3::Y, Vec3::Z];
    let mirrored = [-Vec3::X, Vec3::Y, Vec3::Z];
    let mirror = json!({ "scale": [-1.0, 1.0, 1.0] });
    for tangent in [true, false] {
        for (node, frame, x) in [(json!({}), upright, 1.0), (mirror.clone(), mirrored, -1.0)] {
            for scale in [1.0f32, 0.5] {
                let doc = normal_map_quad(node.clone(), json!({ "scale": scale }), tangent);
                let scene = load(&doc);
                assert_eq!(scene.mesh().tangents.len(), 4);
                let what = format!("TANGENT {tangent}, node {node}, scale {scale}");
                let left = mapped_normal_at(&scene, x * 0.25, 0.5);
                let right = mapped_normal_at(&scene, x * 0.75, 0.5);
                assert!(
                    close(left, texel_normal(&NORMAL_TEXELS[..3], scale, frame)),
                    "{what}: {left}"
                );
                assert!(
                    close(right, texel_normal(&NORMAL_TEXELS[3..], scale, frame)),
                    "{what}: {right}"
                );
                assert!(
                    left.x * x > 0.3 * scale && right.y > 0.3 * scale,
                    "{what}: {left} {right}"
                );
                let note = scene.materials[0].approximation.clone().unwrap_or_default();
                assert!(!note.contains("normalTexture"), "{note}");
            }
        }
    }
    // KHR_texture_transform on the normal texture: half a repeat along u
    // swaps the texels.
    let transform = json!({ "extensions": { "KHR_texture_transform": { "offset": [0.5, 0.0] } } });
    let scene = load(&normal_map_quad(json!({}), transform, false));
    assert!(close(
        mapped_normal_at(&scene, 0.25, 0.5),
        texel_normal(&NORMAL_TEXELS[3..], 1.0, upright)
    ));
    // Without a normal map the BVH's normal comes through unchanged.
    let mut doc = normal_map_quad(json!({}), json!({}), false);
    doc.json["materials"][0]
        .as_object_mut()
        .unwrap()
        .remove("normalTexture");
    let scene = load(&doc);
    assert!(scene.mesh().tangents.is_empty(), "tangents only for normal maps");
    assert_eq!(mapped_normal_at(&scene, 0.25, 0.5), Vec3::Z);
}

/// A quarter cylinder (radius 1 about +y, 8 segments × 2 rows) facing
/// outwards, u along the arc and v down its height, with its analytic
/// TANGENT (the arc's direction, `w = 1`) when `tangent`.
fn normal_mapped_arc(tangent: bool) -> Doc {
    let mut doc = normal_map_quad(json!({}), json!({}), false);
    let (mut p, mut n, mut uv, mut t) = (Vec::new(), Vec::new(), Vec::new(), Vec::new());
    for row in 0..3 {
        for k in 0..=8 {
            let a = FRAC_PI_2 * k as f32 / 8.0;
            let y = row as f32 * 0.5;
            p.push([a.sin(), y, a.cos()]);
            n.push([a.sin(), 0.0, a.cos()]);
            uv.push([k as f32 / 8.0, 1.0 - y]);
            t.extend([a.cos(), 0.0, -a.sin(), 1.0]);
        }
    }
    let mut idx = Vec::new();
    for row in 0..2u32 {
        for k in 0..8u32 {
            let (a, b) = (row * 9 + k, row * 9 + k + 1);
            idx.extend([a, b, b + 9, a, b + 9, a + 9]);
        }
    }
    let mut prim = doc.primitive(&p, Some(&idx));
    prim["attributes"]["NORMAL"] = json!(doc.vec3s(&n));
    prim["attributes"]["TEXCOORD_0"] = json!(doc.vec2s(&uv));
    if tangent {
        prim["attributes"]["TANGENT"] = json!(doc.floats(&t, "VEC4"));
    }
    prim["material"] = json!(0);
    doc.json["meshes"][0]["primitives"] = json!([prim]);
    doc
}

/// MikkTSpace's tangents on a curved mesh agree with the analytic ones a
/// file carries (the Khronos samples here carry no TANGENT, so the file
/// is made here): the same frame at every vertex, with the same sign.
#[test]
fn generated_tangents_agree_with_the_files_tangent_on_a_curved_mesh() {
    let file = load(&normal_mapped_arc(true));
    let generated = load(&normal_mapped_arc(false));
    let (a, b) = (&file.mesh().tangents, &generated.mesh().tangents);
    assert_eq!(a.len(), 27);
    assert_eq!(a.len(), b.len());
    for (i, (f, g)) in a.iter().zip(b).enumerate() {
        assert_eq!(f.w, g.w, "vertex {i}: sign");
        let angle = f.truncate().angle_between(g.truncate()).to_degrees();
        assert!(angle < 0.5, "vertex {i}: file {f}, MikkTSpace {g}: {angle}°");
    }
    // And the shading normals they give agree.
    for (x, y) in [(0.3f32, 0.2f32), (0.7, 0.8), (0.1, 0.9)] {
        let ray = Ray::new(Vec3::new(x, y, 3.0), Vec3::new(0.0, 0.0, -1.0) + Vec3::ZERO);
        let (hf, hg) = (
            file.intersect(&ray, f32::INFINITY),
            generated.intersect(&ray, f32::INFINITY),
        );
        let (nf, ng) = (hf.unwrap().n_shading, hg.unwrap().n_shading);
        assert!(nf.angle_between(ng) < 0.5f32.to_radians(), "{nf} vs {ng}");
    }
}

#[test]
fn bad_normal_textures_are_refused_naming_the_material() {
    // A texture coordinate set the primitive lacks.
    let doc = normal_map_quad(json!({}), json!({ "texCoord": 1 }), true);
    load_err(&doc, &["material \"bumpy\"", "normalTexture", "TEXCOORD_1"]);
    // An image file that is not there.
    let mut doc = normal_map_quad(json!({}), json!({}), false);
    doc.json["images"][0] = json!({ "uri": "missing-normals.png" });
    load_err(&doc, &["normal texture of material \"bumpy\"", "missing-normals.png"]);
    // A non-finite scale (1e39 overflows f32) or transform.
    let doc = normal_map_quad(json!({}), json!({ "scale": 1e39 }), false);
    load_err(&doc, &["normal texture of material \"bumpy\"", "scale"]);
    let transform = json!({ "extensions": { "KHR_texture_transform": { "rotation": 1e39 } } });
    let doc = normal_map_quad(json!({}), transform, false);
    load_err(&doc, &["normal texture of material \"bumpy\"", "KHR_texture_transform"]);
    // A TANGENT of the wrong type.
    let mut doc = normal_map_quad(json!({}), json!({}), false);
    let t = doc.vec3s(&[[1.0, 0.0, 0.0]; 4]);
    doc.json["meshes"][0]["primitives"][0]["attributes"]["TANGENT"] = json!(t);
    load_err(&doc, &["TANGENT", "Vec4"]);
}

/// Issue 17: a file from sl-testkit's glTF writer with every texture kind
/// — base colour at TEXCOORD_1 through a KHR_texture_transform, alpha
/// MASK at 0.3, metallic-roughness, a normal map of scale 0.7, and an
/// emissive texture — imports with each where the writer put it, its
/// sampler's filters (magFilter NEAREST, minFilter LINEAR: no mip-maps)
/// and its texels (an opaque red texel reads as red). With
/// `SL_TEXTURED_GLTF_DIR` set, the file is also written there, for the
/// Khronos validator (`node /work/shared/tools/validate-gltf.mjs`).
#[test]
fn textured_file_from_the_testkit_writer_imports_every_texture() {
    use glam::Vec2;
    use sl_scene::{AlphaMode, Filter, MipFilter};
    use sl_testkit::gltf_writer::{
        Alpha, AlphaMode as WrittenAlpha, GltfBuilder, Image, Material, Sampler, TextureRef, TextureTransform,
        Transform, sampler,
    };
    use sl_testkit::mesh::MeshData;
    let mut b = GltfBuilder::new("textured", "every texture kind");
    let pixels = vec![[255, 0, 0, 255], [0, 255, 0, 0], [0, 0, 255, 255], [128, 128, 255, 255]];
    let image = b.add_image(Image::rgba("checker", 2, 2, pixels));
    let nearest = b.add_sampler(Sampler {
        mag_filter: Some(sampler::NEAREST),
        min_filter: Some(sampler::LINEAR),
        ..Sampler::default()
    });
    let texture = b.add_texture(image, nearest);
    let mut surface = Material::glossy("surface", [1.0; 3], 1.0, 1.0);
    surface.alpha = Alpha {
        mode: WrittenAlpha::Mask { cutoff: 0.3 },
        factor: 1.0,
    };
    surface.textures.base_color = Some(TextureRef {
        tex_coord: 1,
        transform: Some(TextureTransform {
            offset: [0.25, 0.0],
            rotation: 0.0,
            scale: [0.5, 0.5],
            tex_coord: None,
        }),
        ..TextureRef::new(texture)
    });
    surface.textures.metallic_roughness = Some(TextureRef::new(texture));
    surface.textures.normal = Some((TextureRef::new(texture), 0.7));
    let surface = b.add_material(surface);
    let mut lamp = Material::emitter("lamp", [2.0; 3]);
    lamp.textures.emissive = Some(TextureRef::new(texture));
    let lamp = b.add_material(lamp);
    let uv0 = vec![Vec2::ZERO, Vec2::X, Vec2::ONE, Vec2::Y];
    let uv1 = vec![Vec2::ZERO, Vec2::splat(0.5), Vec2::ONE, Vec2::Y];
    let quad = |z: f32| MeshData::rect(Vec3::new(0.0, 0.0, z), Vec3::X, Vec3::Y);
    b.add_textured_object(
        "surface",
        (quad(0.0), vec![uv0.clone(), uv1]),
        surface,
        Transform::IDENTITY,
    );
    b.add_textured_object("lamp", (quad(1.0), vec![uv0]), lamp, Transform::IDENTITY);
    if let Some(keep) = std::env::var_os("SL_TEXTURED_GLTF_DIR") {
        b.write(Path::new(&keep)).unwrap();
    }
    let dir = TempDir::new();
    let written = b.write(&dir.0).unwrap();
    let scene = load_gltf(&written.gltf, &ImportOptions::default()).unwrap_or_else(|e| panic!("{e}"));
    let m = &scene.materials[0];
    let base = m.base_color_texture.expect("base colour texture");
    assert_eq!(base.tex_coord, 1);
    assert_eq!(base.uv(Vec2::ONE), Vec2::new(0.75, 0.5), "offset + scale");
    assert!(m.metallic_roughness_texture.is_some());
    assert_eq!(m.normal_texture.map(|n| n.scale), Some(0.7));
    assert_eq!(m.alpha.mode, AlphaMode::Mask { cutoff: 0.3 });
    assert!(m.alpha.texture.is_some(), "the base colour's alpha is the coverage");
    let emissive = scene.materials[1].emissive_texture.expect("emissive texture");
    assert_eq!(scene.lights.len(), 2, "the lamp's two triangles are lights");
    let colour = &scene.textures[base.texture];
    assert_eq!(
        (colour.filter, colour.min_filter, colour.mip_filter),
        (Filter::Nearest, Filter::Linear, MipFilter::None)
    );
    assert_eq!(
        colour.eval(Vec2::new(0.25, 0.25)),
        Vec3::X,
        "the red texel, sRGB-decoded"
    );
    assert_eq!(
        scene.textures[emissive.texture], *colour,
        "emissive and base colour decode alike"
    );
}
