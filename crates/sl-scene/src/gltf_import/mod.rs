//! glTF 2.0 import (.gltf with .bin or embedded base64, and .glb) of the
//! default scene, with DESIGN.md's unit and material conventions.
//!
//! A scene file is untrusted input. Everything the gltf crate would index,
//! unwrap or assert on is checked first — the .glb container, the node
//! hierarchy (a forest, no cycles), URIs, images, and every byte range, type
//! and count of the accessors that are read — so a malformed file gives a
//! [`SceneError`] that names the file, the place in it and a fix, never a
//! panic. A `catch_unwind` around the import stays as the last line of
//! defence.
//!
//! `Scene::materials[i]` is the file's material `i` (all of them are
//! converted, used or not, so their values can be inspected); the glTF
//! default material, when a primitive has none, comes after them. Textures
//! are decoded only for materials that a drawn primitive uses.

use crate::SceneError;
use crate::camera::Camera;
use crate::light::Light;
use crate::material::{Material, MaterialKind};
use crate::scene::{Scene, SceneBuilder};
use crate::spectrum::srgb_to_linear;
use crate::texture::{Texture, Wrap};
use glam::{Mat3, Mat4, Vec2, Vec3};
use gltf::accessor::{DataType, Dimensions};
use sl_geometry::TriangleMesh;
use std::collections::HashMap;
use std::path::{Path, PathBuf};

/// Extensions this importer understands (others in `extensionsRequired`
/// are refused; others merely used are ignored with a note).
const SUPPORTED_EXTENSIONS: [&str; 4] = [
    "KHR_lights_punctual",
    "KHR_materials_emissive_strength",
    "KHR_materials_transmission",
    "KHR_materials_ior",
];

/// Most elements accepted in an accessor without a bufferView (all zeros
/// except its sparse values): more is a broken file, not a scene.
const MAX_VIEWLESS_COUNT: usize = 1 << 26;

/// Most validation errors listed in one message.
const MAX_LISTED_ERRORS: usize = 8;

/// Options of the import.
#[derive(Clone, Copy, Debug)]
pub struct ImportOptions {
    /// Image aspect (width/height), used to frame a default camera.
    pub aspect: f32,
}

impl Default for ImportOptions {
    fn default() -> Self {
        Self { aspect: 4.0 / 3.0 }
    }
}

/// Loads the default scene of a glTF file (the first scene when the file
/// names no default).
pub fn load_gltf(path: &Path, options: &ImportOptions) -> Result<Scene, SceneError> {
    let fail = |message: String| SceneError {
        file: path.to_path_buf(),
        message,
    };
    let bytes = std::fs::read(path).map_err(|e| {
        fail(format!(
            "cannot read the scene file: {e}. Check the path (paths in a config are relative to the config file)."
        ))
    })?;
    // Every known way to make the gltf crate panic is checked before it
    // reads the data; a panic left is a bug here, turned into an error
    // rather than a crash.
    let result = std::panic::catch_unwind(std::panic::AssertUnwindSafe(|| import(path, &bytes, options)));
    match result {
        Ok(r) => r.map_err(fail),
        Err(_) => Err(fail(
            "the glTF importer failed on this file (it is malformed in a way not caught by the checks). \
             Run the Khronos glTF validator on it and fix what it reports."
                .into(),
        )),
    }
}

fn describe_gltf_error(e: &gltf::Error, is_glb: bool) -> String {
    match e {
        gltf::Error::Binary(b) => {
            format!(
                "not a valid binary glTF (.glb): {b}. The file is truncated or corrupt; re-export or re-download it."
            )
        }
        gltf::Error::Deserialize(d) => {
            if is_glb {
                format!("the JSON chunk of the .glb is invalid: {d}. Re-export the file.")
            } else {
                format!(
                    "not valid glTF JSON (line {}, column {}): {d}. Fix the JSON or re-export the file.",
                    d.line(),
                    d.column()
                )
            }
        }
        gltf::Error::Validation(errs) => {
            let mut list: Vec<String> = errs
                .iter()
                .take(MAX_LISTED_ERRORS)
                .map(|(p, err)| format!("{p}: {err}"))
                .collect();
            if errs.len() > MAX_LISTED_ERRORS {
                list.push(format!("and {} more", errs.len() - MAX_LISTED_ERRORS));
            }
            format!(
                "the file breaks the glTF 2.0 schema: {}. Run the Khronos glTF validator on it and fix what it reports.",
                list.join("; ")
            )
        }
        other => format!("cannot load the file: {other}."),
    }
}

/// Checks the .glb container — header, the JSON chunk and the optional BIN
/// chunk — so that a truncated or corrupt file gets a message that says
/// what is wrong (the gltf crate underflows on some corrupt headers).
fn check_glb(bytes: &[u8]) -> Result<(), String> {
    let n = bytes.len();
    if n < 12 {
        return Err(format!(
            "the binary glTF (.glb) is only {n} bytes long, shorter than its 12-byte header: the file is truncated. \
             Re-export or re-download it."
        ));
    }
    let u32_at = |i: usize| u32::from_le_bytes([bytes[i], bytes[i + 1], bytes[i + 2], bytes[i + 3]]) as usize;
    let version = u32_at(4);
    if version != 2 {
        return Err(format!(
            "the .glb header says container version {version}; only glTF 2.0 (version 2) is supported. \
             Re-export the file as glTF 2.0."
        ));
    }
    let length = u32_at(8);
    if length < 20 {
        return Err(format!(
            "the .glb header declares a total length of {length} bytes, too short for the 12-byte header and the \
             8-byte JSON chunk header: the file is corrupt. Re-export it."
        ));
    }
    if length > n {
        return Err(format!(
            "the .glb header declares {length} bytes but the file has only {n}: the file is truncated. \
             Re-export or re-download it."
        ));
    }
    let mut at = 12;
    for (k, (expected, name)) in [(*b"JSON", "JSON"), (*b"BIN\0", "BIN")].iter().enumerate() {
        if at == length && k == 1 {
            break; // the BIN chunk is optional
        }
        if length - at < 8 {
            return Err(format!(
                "the {name} chunk header of the .glb (8 bytes at byte {at}) runs past the declared file length \
                 {length}: the file is truncated or corrupt. Re-export or re-download it."
            ));
        }
        let chunk_len = u32_at(at);
        if bytes[at + 4..at + 8] != *expected {
            return Err(format!(
                "chunk {k} of the .glb (at byte {at}) has type {:?} where the {name} chunk must be: the file is \
                 corrupt or not a glTF 2.0 .glb. Re-export it.",
                String::from_utf8_lossy(&bytes[at + 4..at + 8])
            ));
        }
        let left = length - at - 8;
        if chunk_len > left {
            return Err(format!(
                "the {name} chunk of the .glb declares {chunk_len} bytes but only {left} follow its header: the file \
                 is truncated. Re-export or re-download it."
            ));
        }
        at += 8 + chunk_len;
    }
    Ok(())
}

fn import(path: &Path, bytes: &[u8], options: &ImportOptions) -> Result<Scene, String> {
    let is_glb = bytes.starts_with(b"glTF");
    if is_glb {
        check_glb(bytes)?;
    } else if path.extension().is_some_and(|e| e.eq_ignore_ascii_case("glb")) {
        return Err(
            "the file is named .glb but does not start with the binary glTF magic \"glTF\": it is corrupt or not a \
             .glb. Re-export or re-download it."
                .into(),
        );
    }
    let raw = gltf::Gltf::from_slice_without_validation(bytes).map_err(|e| describe_gltf_error(&e, is_glb))?;
    // Refuse unsupported required extensions before schema validation, which
    // would report them less clearly.
    for ext in raw.document.extensions_required() {
        if !SUPPORTED_EXTENSIONS.contains(&ext) {
            return Err(format!(
                "the file requires the glTF extension `{ext}` (in `extensionsRequired`), which secondlight does not \
                 support (supported: {}). Re-export the file without it, or remove it from `extensionsRequired` if \
                 the scene does not depend on it.",
                SUPPORTED_EXTENSIONS.join(", ")
            ));
        }
    }
    // The gltf crate's schema validation indexes the accessors with each
    // primitive's POSITION before checking that the index exists.
    let json = raw.document.as_json();
    for (m, mesh) in json.meshes.iter().enumerate() {
        for (p, prim) in mesh.primitives.iter().enumerate() {
            let position = prim
                .attributes
                .iter()
                .find(|(k, _)| matches!(k, gltf::json::validation::Checked::Valid(gltf::Semantic::Positions)));
            if let Some((_, index)) = position
                && index.value() >= json.accessors.len()
            {
                return Err(format!(
                    "mesh {m} primitive {p}: its POSITION is accessor {}, but the file has {} accessors. Fix the \
                     attribute or re-export the mesh.",
                    index.value(),
                    json.accessors.len()
                ));
            }
        }
    }
    let blob = raw.blob;
    let doc = gltf::Document::from_json(raw.document.into_json()).map_err(|e| describe_gltf_error(&e, is_glb))?;
    check_hierarchy(&doc)?;
    let base = path.parent().unwrap_or(Path::new("."));
    let buffers = load_buffers(&doc, blob, base, is_glb)?;
    Importer {
        doc: &doc,
        buffers: &buffers,
        base,
        builder: SceneBuilder::default(),
        used: Vec::new(),
        default_material: None,
        texture_map: HashMap::new(),
        vertex_colors_seen: false,
        camera: None,
    }
    .run(options)
}

/// glTF nodes form disjoint strict trees: one parent at most, no cycles,
/// and a scene lists only roots, each once. Checked on the JSON so that the
/// traversal visits every node at most once (a cycle, or a node shared by
/// two parents, would otherwise loop or explode).
fn check_hierarchy(doc: &gltf::Document) -> Result<(), String> {
    let nodes = &doc.as_json().nodes;
    let mut parent: Vec<Option<usize>> = vec![None; nodes.len()];
    for (i, node) in nodes.iter().enumerate() {
        for c in node.children.iter().flatten() {
            let c = c.value();
            if c == i {
                return Err(format!(
                    "node {i} lists itself among its `children`: the node hierarchy has a cycle. Fix the node's \
                     `children`."
                ));
            }
            if parent[c] == Some(i) {
                return Err(format!(
                    "node {i} lists node {c} twice among its `children` (it would be drawn twice). Remove the \
                     duplicate."
                ));
            }
            if let Some(p) = parent[c] {
                return Err(format!(
                    "node {c} is a child of both node {p} and node {i}, but a glTF node has at most one parent (the \
                     hierarchy may have a cycle). Fix the `children` lists."
                ));
            }
            parent[c] = Some(i);
        }
    }
    // With one parent each, a cycle is a loop of parent links: walk up from
    // every node, marking nodes on the current walk (1) and nodes known to
    // reach a root (2), so each node is walked once.
    let mut state = vec![0u8; nodes.len()];
    let mut walk = Vec::new();
    for start in 0..nodes.len() {
        let mut at = start;
        loop {
            match state[at] {
                2 => break,
                1 => {
                    let from = walk.iter().position(|&n| n == at).unwrap_or(0);
                    let cycle: Vec<String> = walk[from..].iter().map(|n: &usize| n.to_string()).collect();
                    return Err(format!(
                        "the node hierarchy has a cycle: node {at} is its own ancestor (each node is the parent \
                         of the one before it in {}). Fix the `children` lists.",
                        cycle.join(" → ")
                    ));
                }
                _ => {
                    state[at] = 1;
                    walk.push(at);
                    match parent[at] {
                        Some(p) => at = p,
                        None => break,
                    }
                }
            }
        }
        for n in walk.drain(..) {
            state[n] = 2;
        }
    }
    for (s, scene) in doc.as_json().scenes.iter().enumerate() {
        let mut listed = vec![false; nodes.len()];
        for n in &scene.nodes {
            let n = n.value();
            if let Some(p) = parent[n] {
                return Err(format!(
                    "scene {s} lists node {n} as a root, but it is a child of node {p}, and a scene lists root \
                     nodes only. Remove it from the scene's `nodes`."
                ));
            }
            if std::mem::replace(&mut listed[n], true) {
                return Err(format!(
                    "scene {s} lists node {n} twice in its `nodes` (it would be drawn twice). Remove the duplicate."
                ));
            }
        }
    }
    Ok(())
}

fn buffer_name(buffer: &gltf::Buffer) -> String {
    match buffer.source() {
        gltf::buffer::Source::Bin => format!("buffer {} (the .glb BIN chunk)", buffer.index()),
        gltf::buffer::Source::Uri(u) if u.starts_with("data:") => {
            format!("buffer {} (embedded base64)", buffer.index())
        }
        gltf::buffer::Source::Uri(u) => format!("buffer {} (\"{u}\")", buffer.index()),
    }
}

/// Decodes `%XX` escapes as the gltf crate does (malformed escapes stay as
/// they are), but fails instead of panicking when the result is not UTF-8.
fn percent_decode(uri: &str) -> Option<String> {
    let s = uri.as_bytes();
    let mut out = Vec::with_capacity(s.len());
    let mut i = 0;
    while i < s.len() {
        let hex = |c: u8| (c as char).to_digit(16);
        if s[i] == b'%'
            && i + 2 < s.len()
            && let (Some(h), Some(l)) = (hex(s[i + 1]), hex(s[i + 2]))
        {
            out.push((h * 16 + l) as u8);
            i += 3;
            continue;
        }
        out.push(s[i]);
        i += 1;
    }
    String::from_utf8(out).ok()
}

/// Where a URI that is not a `data:` URI points on disk, checked the way the
/// gltf crate will read it: relative to the glTF file (percent-decoded), or
/// a `file:` URI. `what` names the referring object for messages.
fn uri_file(base: &Path, uri: &str, what: &str) -> Result<PathBuf, String> {
    if let Some(rest) = uri.strip_prefix("file://").or_else(|| uri.strip_prefix("file:")) {
        return Ok(PathBuf::from(rest));
    }
    if uri.contains(':') {
        return Err(format!(
            "{what} has the uri \"{uri}\", whose scheme is not supported (only relative paths, file: and data: \
             URIs). Put the data beside the glTF file and use a relative path."
        ));
    }
    match percent_decode(uri) {
        Some(p) => Ok(base.join(p)),
        None => Err(format!(
            "{what} has the uri \"{uri}\", whose percent-escapes do not decode to UTF-8 text. Fix the uri."
        )),
    }
}

fn load_buffers(
    doc: &gltf::Document,
    mut blob: Option<Vec<u8>>,
    base: &Path,
    is_glb: bool,
) -> Result<Vec<gltf::buffer::Data>, String> {
    let mut out = Vec::new();
    for buffer in doc.buffers() {
        let source = buffer.source();
        let data = match source {
            gltf::buffer::Source::Bin if !is_glb => {
                return Err(format!(
                    "buffer {} has no `uri`; only the first buffer of a .glb may leave it out (it is then the BIN \
                     chunk). Give the buffer a uri.",
                    buffer.index()
                ));
            }
            gltf::buffer::Source::Bin if blob.is_none() => {
                return Err(format!(
                    "buffer {} has no `uri`, so it is the .glb's BIN chunk, but the file has no BIN chunk (or an \
                     earlier buffer took it). Re-export the file.",
                    buffer.index()
                ));
            }
            gltf::buffer::Source::Uri(u) if !u.starts_with("data:") => {
                let file = uri_file(base, u, &buffer_name(&buffer))?;
                let mut data = std::fs::read(&file).map_err(|e| {
                    format!(
                        "cannot load {}: {e}. It is looked up at {}; put the file there or fix the uri.",
                        buffer_name(&buffer),
                        file.display()
                    )
                })?;
                data.resize(data.len().next_multiple_of(4), 0);
                gltf::buffer::Data(data)
            }
            _ => gltf::buffer::Data::from_source_and_blob(source, Some(base), &mut blob)
                .map_err(|e| format!("cannot load {}: {e}. Re-export the file.", buffer_name(&buffer)))?,
        };
        if data.len() < buffer.length() {
            return Err(format!(
                "{} holds {} bytes but declares byteLength {}: the buffer is truncated. Re-export the file.",
                buffer_name(&buffer),
                data.len(),
                buffer.length()
            ));
        }
        out.push(data);
    }
    Ok(out)
}

struct Importer<'a> {
    doc: &'a gltf::Document,
    buffers: &'a [gltf::buffer::Data],
    base: &'a Path,
    builder: SceneBuilder,
    /// Whether each of our materials is drawn by a primitive (their
    /// textures are decoded and their notes reported).
    used: Vec<bool>,
    /// Our index of the glTF default material, once a primitive needs it.
    default_material: Option<u32>,
    /// glTF texture index → ours (`None`: the texture has no image).
    texture_map: HashMap<usize, Option<usize>>,
    vertex_colors_seen: bool,
    camera: Option<Camera>,
}

/// Checks that `count` elements of `size` bytes at `offset` with the view's
/// stride fit in the view, and the view in its buffer.
fn check_range(
    buffers: &[gltf::buffer::Data],
    view: &gltf::buffer::View,
    offset: usize,
    count: usize,
    size: usize,
    what: &str,
) -> Result<(), String> {
    let buf_len = buffers[view.buffer().index()].len();
    let view_end = view.offset().checked_add(view.length());
    if view_end.is_none_or(|e| e > buf_len) {
        return Err(format!(
            "bufferView {} (byteOffset {}, byteLength {}) used by {what} runs past the end of {} ({buf_len} bytes). \
             The file is truncated or its bufferViews are wrong; re-export it.",
            view.index(),
            view.offset(),
            view.length(),
            buffer_name(&view.buffer())
        ));
    }
    let stride = view.stride().unwrap_or(size);
    if stride < size {
        return Err(format!(
            "bufferView {} has byteStride {stride}, smaller than the {size}-byte elements of {what}: the elements \
             would overlap. Re-export the file.",
            view.index()
        ));
    }
    if count == 0 {
        return Ok(());
    }
    let need = stride
        .checked_mul(count - 1)
        .and_then(|s| s.checked_add(offset))
        .and_then(|s| s.checked_add(size));
    if need.is_none_or(|n| n > view.length()) {
        return Err(format!(
            "{what} needs {} bytes of bufferView {} but the view has {} bytes: the accessor is out of range \
             (a buffer too short for its accessor). Re-export the file.",
            need.map_or("more than 2^64".to_owned(), |n| n.to_string()),
            view.index(),
            view.length()
        ));
    }
    Ok(())
}

/// The (component type, dimensions) pairs that the gltf crate's reader
/// handles for one attribute (anything else makes it panic or misread).
type Layouts = &'static [(DataType, Dimensions)];

const POSITION_LAYOUTS: Layouts = &[(DataType::F32, Dimensions::Vec3)];
const NORMAL_LAYOUTS: Layouts = &[(DataType::F32, Dimensions::Vec3)];
const TEXCOORD_LAYOUTS: Layouts = &[
    (DataType::F32, Dimensions::Vec2),
    (DataType::U8, Dimensions::Vec2),
    (DataType::U16, Dimensions::Vec2),
];
const COLOR_LAYOUTS: Layouts = &[
    (DataType::F32, Dimensions::Vec3),
    (DataType::U8, Dimensions::Vec3),
    (DataType::U16, Dimensions::Vec3),
    (DataType::F32, Dimensions::Vec4),
    (DataType::U8, Dimensions::Vec4),
    (DataType::U16, Dimensions::Vec4),
];
const INDEX_LAYOUTS: Layouts = &[
    (DataType::U8, Dimensions::Scalar),
    (DataType::U16, Dimensions::Scalar),
    (DataType::U32, Dimensions::Scalar),
];

/// Checks everything the gltf crate's reader assumes of an accessor: its
/// type is one the reader handles (`layouts`), integer attributes are
/// normalized, counts are at least 1, every byte range lies inside its view
/// and buffer, and sparse indices are strictly increasing and in range.
fn check_accessor(
    buffers: &[gltf::buffer::Data],
    acc: &gltf::Accessor,
    what: &str,
    layouts: Layouts,
    normalized_ints: bool,
) -> Result<(), String> {
    let what = format!("accessor {} ({what})", acc.index());
    let (dt, dim) = (acc.data_type(), acc.dimensions());
    if !layouts.contains(&(dt, dim)) {
        let allowed: Vec<String> = layouts.iter().map(|(d, m)| format!("{m:?} of {d:?}")).collect();
        return Err(format!(
            "{what} holds {dim:?} of {dt:?}, but glTF requires one of: {}. Fix or re-export the mesh.",
            allowed.join(", ")
        ));
    }
    if normalized_ints && dt != DataType::F32 && !acc.normalized() {
        return Err(format!(
            "{what} holds integer {dt:?} components that are not `normalized`, which glTF 2.0 does not allow here \
             (without KHR_mesh_quantization). Re-export the mesh with float or normalized data."
        ));
    }
    let count = acc.count();
    if count == 0 {
        return Err(format!(
            "{what} has count 0, but glTF requires count ≥ 1. Remove the empty primitive or re-export the mesh."
        ));
    }
    match acc.view() {
        Some(view) => check_range(buffers, &view, acc.offset(), count, acc.size(), &what)?,
        None if count > MAX_VIEWLESS_COUNT => {
            return Err(format!(
                "{what} has no bufferView and count {count}: more than {MAX_VIEWLESS_COUNT} zero elements is not a \
                 plausible scene. Fix the accessor's count."
            ));
        }
        None => {}
    }
    if let Some(sparse) = acc.sparse() {
        let n = sparse.count();
        if n == 0 || n > count {
            return Err(format!(
                "{what} has sparse.count {n}, but it must be between 1 and the accessor's count {count}. Re-export \
                 the file."
            ));
        }
        let idx = sparse.indices();
        let isize = match idx.index_type() {
            gltf::accessor::sparse::IndexType::U8 => 1,
            gltf::accessor::sparse::IndexType::U16 => 2,
            gltf::accessor::sparse::IndexType::U32 => 4,
        };
        check_range(
            buffers,
            &idx.view(),
            idx.offset(),
            n,
            isize,
            &format!("{what}, sparse indices"),
        )?;
        let val = sparse.values();
        check_range(
            buffers,
            &val.view(),
            val.offset(),
            n,
            acc.size(),
            &format!("{what}, sparse values"),
        )?;
        // Sparse indices must address elements of the accessor, in strictly
        // increasing order (the gltf crate silently drops the others).
        let view = idx.view();
        let stride = view.stride().unwrap_or(isize);
        let data = &buffers[view.buffer().index()][view.offset()..view.offset() + view.length()];
        let mut previous: Option<usize> = None;
        for k in 0..n {
            let at = idx.offset() + k * stride;
            let i = match isize {
                1 => data[at] as usize,
                2 => u16::from_le_bytes([data[at], data[at + 1]]) as usize,
                _ => u32::from_le_bytes([data[at], data[at + 1], data[at + 2], data[at + 3]]) as usize,
            };
            if i >= count {
                return Err(format!(
                    "{what}: sparse index {i} is out of range (the accessor has {count} elements). Re-export the file."
                ));
            }
            if previous.is_some_and(|p| i <= p) {
                return Err(format!(
                    "{what}: sparse indices must increase strictly, but index {i} follows {}. Re-export the file.",
                    previous.unwrap_or_default()
                ));
            }
            previous = Some(i);
        }
    }
    Ok(())
}

fn finite3(v: [f32; 3]) -> bool {
    v.iter().all(|x| x.is_finite())
}

fn node_label(node: &gltf::Node) -> String {
    match node.name() {
        Some(n) => format!("node {} (\"{n}\")", node.index()),
        None => format!("node {}", node.index()),
    }
}

fn material_name(m: &gltf::Material) -> String {
    match (m.index(), m.name()) {
        (None, _) => "default".to_owned(),
        (Some(i), None) => format!("material {i}"),
        (Some(_), Some(n)) => n.to_owned(),
    }
}

impl Importer<'_> {
    fn run(mut self, options: &ImportOptions) -> Result<Scene, String> {
        // Every material of the file, in file order.
        for m in self.doc.materials() {
            let material = convert_material(&m)?;
            self.builder.materials.push(material);
            self.used.push(false);
        }
        let scene = self.doc.default_scene().or_else(|| self.doc.scenes().next());
        match scene {
            None => self
                .builder
                .notes
                .push("the file has no scene: nothing to render".into()),
            Some(s) => {
                let n_scenes = self.doc.scenes().len();
                if n_scenes > 1 {
                    self.builder.notes.push(format!(
                        "the file has {n_scenes} scenes: rendering scene {}{}",
                        s.index(),
                        if self.doc.default_scene().is_some() {
                            " (its default)"
                        } else {
                            " (it names no default)"
                        }
                    ));
                }
                // Iterative depth-first traversal; check_hierarchy made the
                // nodes a forest, so each is visited once.
                let mut stack: Vec<(gltf::Node, Mat4)> = s.nodes().map(|n| (n, Mat4::IDENTITY)).collect();
                stack.reverse();
                while let Some((node, parent)) = stack.pop() {
                    let local = Mat4::from_cols_array_2d(&node.transform().matrix());
                    let world = parent * local;
                    if !world.is_finite() {
                        return Err(format!(
                            "{} has a non-finite transform (NaN or Inf in its matrix, translation, rotation or \
                             scale, or a product of its ancestors' transforms that overflows). Fix the node's \
                             transform.",
                            node_label(&node)
                        ));
                    }
                    self.visit_node(&node, world)?;
                    let children: Vec<_> = node.children().collect();
                    for c in children.into_iter().rev() {
                        stack.push((c, world));
                    }
                }
            }
        }
        if self.doc.extensions_used().any(|e| !SUPPORTED_EXTENSIONS.contains(&e)) {
            let ignored: Vec<&str> = self
                .doc
                .extensions_used()
                .filter(|e| !SUPPORTED_EXTENSIONS.contains(e))
                .collect();
            self.builder
                .notes
                .push(format!("ignored glTF extensions: {}", ignored.join(", ")));
        }
        if self.doc.animations().next().is_some() {
            self.builder
                .notes
                .push("animations are ignored (the scene is rendered at rest)".into());
        }
        self.builder.camera = self.camera;
        if !self.vertex_colors_seen {
            self.builder.vertex_colors.clear();
        }
        let mut scene = self.builder.build(options.aspect);
        if scene.lights.is_empty() {
            scene.notes.push(
                "the scene has no lights: it renders black unless the config adds an [environment] radiance".into(),
            );
        }
        Ok(scene)
    }

    fn visit_node(&mut self, node: &gltf::Node, world: Mat4) -> Result<(), String> {
        if let Some(cam) = node.camera() {
            match cam.projection() {
                gltf::camera::Projection::Perspective(p) if self.camera.is_none() => {
                    let yfov = p.yfov();
                    if !(yfov.is_finite() && yfov > 0.0 && yfov < std::f32::consts::PI) {
                        return Err(format!(
                            "camera {} has yfov {yfov}: it must be in (0, π) radians. Fix the camera.",
                            cam.index()
                        ));
                    }
                    let camera = Camera::from_matrix(world, yfov);
                    let axes = [camera.position, camera.forward, camera.right, camera.up];
                    if !axes.iter().all(|v| v.is_finite()) || camera.right == Vec3::ZERO {
                        return Err(format!(
                            "camera {} on {} has no orientation: the node's transform collapses its axes (a zero \
                             scale). Fix the node's scale.",
                            cam.index(),
                            node_label(node)
                        ));
                    }
                    self.camera = Some(camera);
                }
                gltf::camera::Projection::Perspective(_) => self.builder.notes.push(format!(
                    "perspective camera {} on {} is ignored (the first perspective camera is used)",
                    cam.index(),
                    node_label(node)
                )),
                gltf::camera::Projection::Orthographic(_) => self.builder.notes.push(format!(
                    "orthographic camera {} is ignored (only perspective cameras are supported)",
                    cam.index()
                )),
            }
        }
        if let Some(light) = node.light() {
            self.add_light(&light, world, node)?;
        }
        if let Some(mesh) = node.mesh() {
            if node.skin().is_some() {
                self.builder.notes.push(format!(
                    "{}: skinning is ignored (the mesh is drawn in its bind pose with the node's transform)",
                    node_label(node)
                ));
            }
            self.add_mesh(&mesh, world, node)?;
        }
        Ok(())
    }

    fn add_light(
        &mut self,
        light: &gltf::khr_lights_punctual::Light,
        world: Mat4,
        node: &gltf::Node,
    ) -> Result<(), String> {
        let color = Vec3::from(light.color());
        let intensity = light.intensity();
        if !finite3(light.color()) || !intensity.is_finite() || intensity < 0.0 || color.min_element() < 0.0 {
            return Err(format!(
                "light {} has a non-finite or negative color or intensity. Fix the KHR_lights_punctual entry.",
                light.index()
            ));
        }
        let position = world.transform_point3(Vec3::ZERO);
        let direction = world.transform_vector3(-Vec3::Z).normalize_or_zero();
        let value = color * intensity;
        if light.range().is_some() {
            self.builder.notes.push(format!(
                "light {}: `range` is ignored (lights fall off physically, 1/d²)",
                light.index()
            ));
        }
        use gltf::khr_lights_punctual::Kind;
        let needs_direction = !matches!(light.kind(), Kind::Point);
        if needs_direction && direction == Vec3::ZERO {
            return Err(format!(
                "light {} on {} has no direction: the node's transform collapses its −Z axis. Fix the node's scale.",
                light.index(),
                node_label(node)
            ));
        }
        self.builder.lights.push(match light.kind() {
            Kind::Point => Light::Point {
                position,
                intensity: value,
            },
            Kind::Directional => Light::Directional {
                direction,
                irradiance: value,
            },
            Kind::Spot {
                inner_cone_angle,
                outer_cone_angle,
            } => {
                if !(inner_cone_angle.is_finite()
                    && outer_cone_angle.is_finite()
                    && inner_cone_angle >= 0.0
                    && outer_cone_angle > 0.0)
                {
                    return Err(format!(
                        "spot light {} has cone angles inner {inner_cone_angle}, outer {outer_cone_angle}: glTF \
                         requires 0 ≤ inner < outer ≤ π/2 (radians, half-angles). Fix them.",
                        light.index()
                    ));
                }
                Light::spot(position, direction, value, inner_cone_angle, outer_cone_angle)
            }
        });
        Ok(())
    }

    fn add_mesh(&mut self, mesh: &gltf::Mesh, world: Mat4, node: &gltf::Node) -> Result<(), String> {
        let normal_matrix = Mat3::from_mat4(world).inverse().transpose();
        let flip = Mat3::from_mat4(world).determinant() < 0.0;
        let mesh_label = match mesh.name() {
            Some(n) => format!("mesh {} (\"{n}\")", mesh.index()),
            None => format!("mesh {}", mesh.index()),
        };
        for prim in mesh.primitives() {
            let label = format!("{mesh_label} primitive {} on {}", prim.index(), node_label(node));
            use gltf::mesh::Mode;
            let mode = prim.mode();
            if !matches!(mode, Mode::Triangles | Mode::TriangleStrip | Mode::TriangleFan) {
                self.builder
                    .notes
                    .push(format!("{label}: {mode:?} primitives are not rendered"));
                continue;
            }
            if prim.morph_targets().next().is_some() {
                self.builder
                    .notes
                    .push(format!("{label}: morph targets are ignored (the base shape is drawn)"));
            }
            let Some(pos_acc) = prim.get(&gltf::Semantic::Positions) else {
                self.builder
                    .notes
                    .push(format!("{label}: no POSITION attribute, skipped"));
                continue;
            };
            let buffers = self.buffers;
            check_accessor(
                buffers,
                &pos_acc,
                &format!("POSITION of {label}"),
                POSITION_LAYOUTS,
                false,
            )?;
            let reader = prim.reader(|b| buffers.get(b.index()).map(|d| &d[..]));
            let positions: Vec<[f32; 3]> = reader
                .read_positions()
                .ok_or_else(|| format!("{label}: cannot read POSITION"))?
                .collect();
            if let Some(bad) = positions.iter().position(|p| !finite3(*p)) {
                return Err(format!(
                    "{label}: POSITION accessor {} holds a non-finite value (NaN or Inf) at vertex {bad}. \
                     Fix or re-export the mesh.",
                    pos_acc.index()
                ));
            }
            let n_vert = positions.len();
            let mut normals: Vec<Vec3> = Vec::new();
            if let Some(acc) = prim.get(&gltf::Semantic::Normals) {
                check_accessor(buffers, &acc, &format!("NORMAL of {label}"), NORMAL_LAYOUTS, false)?;
                let ns: Vec<[f32; 3]> = reader.read_normals().map(|r| r.collect()).unwrap_or_default();
                if ns.len() == n_vert && ns.iter().all(|n| finite3(*n)) {
                    normals = ns
                        .iter()
                        .map(|n| (normal_matrix * Vec3::from(*n)).normalize_or_zero())
                        .collect();
                } else {
                    self.builder.notes.push(format!(
                        "{label}: NORMAL is unusable (wrong count or non-finite), flat normals used"
                    ));
                }
            }
            let mut texcoords: Vec<Vec2> = Vec::new();
            if let Some(acc) = prim.get(&gltf::Semantic::TexCoords(0)) {
                check_accessor(buffers, &acc, &format!("TEXCOORD_0 of {label}"), TEXCOORD_LAYOUTS, true)?;
                let uv: Vec<[f32; 2]> = reader
                    .read_tex_coords(0)
                    .map(|r| r.into_f32().collect())
                    .unwrap_or_default();
                if uv.len() == n_vert {
                    texcoords = uv.into_iter().map(Vec2::from).collect();
                } else {
                    self.builder
                        .notes
                        .push(format!("{label}: TEXCOORD_0 has the wrong count, ignored"));
                }
            }
            let mut colors: Vec<Vec3> = Vec::new();
            if let Some(acc) = prim.get(&gltf::Semantic::Colors(0)) {
                check_accessor(buffers, &acc, &format!("COLOR_0 of {label}"), COLOR_LAYOUTS, true)?;
                let c: Vec<[f32; 3]> = reader
                    .read_colors(0)
                    .map(|r| r.into_rgb_f32().collect())
                    .unwrap_or_default();
                if c.len() == n_vert && c.iter().all(|v| finite3(*v)) {
                    colors = c.into_iter().map(Vec3::from).collect();
                    self.vertex_colors_seen = true;
                } else {
                    self.builder.notes.push(format!(
                        "{label}: COLOR_0 is unusable (wrong count or non-finite), ignored"
                    ));
                }
            }
            let flat: Vec<u32> = match prim.indices() {
                Some(acc) => {
                    check_accessor(buffers, &acc, &format!("indices of {label}"), INDEX_LAYOUTS, false)?;
                    let idx: Vec<u32> = reader
                        .read_indices()
                        .ok_or_else(|| format!("{label}: cannot read indices"))?
                        .into_u32()
                        .collect();
                    if let Some(bad) = idx.iter().find(|&&i| i as usize >= n_vert) {
                        return Err(format!(
                            "{label}: index {bad} in accessor {} is out of range (the primitive has {n_vert} \
                             vertices). Re-export the mesh.",
                            acc.index()
                        ));
                    }
                    idx
                }
                None => (0..n_vert as u32).collect(),
            };
            if mode == Mode::Triangles && !flat.len().is_multiple_of(3) {
                self.builder.notes.push(format!(
                    "{label}: {} vertices (indices) are not a multiple of 3; the last {} are ignored",
                    flat.len(),
                    flat.len() % 3
                ));
            }
            let mut triangles: Vec<[u32; 3]> = match mode {
                Mode::Triangles => flat.chunks_exact(3).map(|c| [c[0], c[1], c[2]]).collect(),
                Mode::TriangleStrip => (2..flat.len())
                    .map(|i| {
                        if i % 2 == 0 {
                            [flat[i - 2], flat[i - 1], flat[i]]
                        } else {
                            [flat[i - 1], flat[i - 2], flat[i]]
                        }
                    })
                    .collect(),
                _ => (2..flat.len()).map(|i| [flat[0], flat[i - 1], flat[i]]).collect(),
            };
            if flip {
                // A mirroring transform turns the winding around; swap it back
                // so the front face (and emitting side) stays the file's.
                for t in &mut triangles {
                    t.swap(1, 2);
                }
            }
            let material = self.material_index(prim.material())?;
            let world_pos: Vec<Vec3> = positions
                .iter()
                .map(|p| world.transform_point3(Vec3::from(*p)))
                .collect();
            if let Some(bad) = world_pos.iter().position(|p| !p.is_finite()) {
                return Err(format!(
                    "{label}: vertex {bad} is not finite after the node transform (the transform overflows f32). \
                     Fix the node's scale."
                ));
            }
            let count = triangles.len();
            let part = TriangleMesh {
                positions: world_pos,
                normals,
                texcoords,
                indices: triangles,
                material_ids: vec![material; count],
            };
            let had_colors = !self.builder.vertex_colors.is_empty() || !colors.is_empty();
            if had_colors {
                let before = self.builder.mesh.positions.len();
                self.builder.vertex_colors.resize(before, Vec3::ONE);
                if colors.is_empty() {
                    colors = vec![Vec3::ONE; n_vert];
                }
                self.builder.vertex_colors.extend(colors);
            }
            self.builder.mesh.append(&part);
        }
        Ok(())
    }

    /// Our index of a primitive's material; the first use decodes its
    /// texture and reports its approximation.
    fn material_index(&mut self, m: gltf::Material) -> Result<u32, String> {
        let i = match m.index() {
            Some(i) => i,
            None => match self.default_material {
                Some(i) => i as usize,
                None => {
                    let i = self.builder.materials.len();
                    self.builder.materials.push(convert_material(&m)?);
                    self.used.push(false);
                    self.default_material = Some(i as u32);
                    i
                }
            },
        };
        if !self.used[i] {
            self.used[i] = true;
            self.resolve_texture(i, &m)?;
            let material = &self.builder.materials[i];
            if let Some(note) = &material.approximation {
                self.builder
                    .notes
                    .push(format!("material \"{}\": {note}", material.name));
            }
        }
        Ok(i as u32)
    }

    /// Decodes the base-colour texture of our material `i` (glTF `m`).
    fn resolve_texture(&mut self, i: usize, m: &gltf::Material) -> Result<(), String> {
        let Some(info) = m.pbr_metallic_roughness().base_color_texture() else {
            return Ok(());
        };
        let mut notes = Vec::new();
        let texture = if matches!(self.builder.materials[i].kind, MaterialKind::Dielectric { .. }) {
            notes.push("baseColorTexture ignored (the dielectric is clear)".to_owned());
            None
        } else {
            if info.tex_coord() != 0 {
                notes.push(format!(
                    "base colour texture uses TEXCOORD_{}; TEXCOORD_0 used",
                    info.tex_coord()
                ));
            }
            let name = self.builder.materials[i].name.clone();
            let t = self.texture_index(&info.texture(), &name)?;
            if t.is_none() {
                notes.push(format!(
                    "base colour texture {} has no image source, ignored",
                    info.texture().index()
                ));
            }
            t
        };
        let material = &mut self.builder.materials[i];
        material.base_color_texture = texture;
        if !notes.is_empty() {
            let mut all: Vec<String> = material.approximation.take().into_iter().collect();
            all.extend(notes);
            material.approximation = Some(all.join("; "));
        }
        Ok(())
    }

    /// Decodes a texture on first use only: textures no drawn material
    /// refers to are never decoded. `None` for a texture without an image.
    fn texture_index(&mut self, tex: &gltf::Texture, material: &str) -> Result<Option<usize>, String> {
        if let Some(&i) = self.texture_map.get(&tex.index()) {
            return Ok(i);
        }
        let Some(image) = tex.source() else {
            self.texture_map.insert(tex.index(), None);
            return Ok(None);
        };
        // What `Image::source` unwraps.
        let json = &self.doc.as_json().images[image.index()];
        match (&json.buffer_view, &json.uri, &json.mime_type) {
            (Some(_), _, None) => {
                return Err(format!(
                    "image {} is stored in a bufferView but has no `mimeType` (glTF requires one there). Add \
                     \"mimeType\": \"image/png\" or \"image/jpeg\".",
                    image.index()
                ));
            }
            (None, None, _) => {
                return Err(format!(
                    "image {} has neither a `uri` nor a `bufferView`. Give it one, or remove the texture from \
                     material \"{material}\".",
                    image.index()
                ));
            }
            _ => {}
        }
        let what = match image.source() {
            gltf::image::Source::Uri { uri, .. } if !uri.starts_with("data:") => {
                let file = uri_file(self.base, uri, &format!("image {}", image.index()))?;
                format!("image {} (\"{uri}\", looked up at {})", image.index(), file.display())
            }
            gltf::image::Source::View { view, .. } => {
                let what = format!("image {} (in bufferView {})", image.index(), view.index());
                check_range(self.buffers, &view, 0, 1, view.length(), &what)?;
                what
            }
            _ => format!("image {} (embedded base64)", image.index()),
        };
        let data = gltf::image::Data::from_source(image.source(), Some(self.base), self.buffers).map_err(|e| {
            format!(
                "cannot load {what}, the base colour texture of material \"{material}\": {e}. \
                 Put the image file there, fix its uri, or remove the texture from the material."
            )
        })?;
        let texture = decode_texture(&data, tex.sampler()).map_err(|e| format!("{what}: {e}"))?;
        let i = self.builder.textures.len();
        self.builder.textures.push(texture);
        self.texture_map.insert(tex.index(), Some(i));
        Ok(Some(i))
    }
}

/// A glTF material in DESIGN.md's conventions. The base-colour texture is
/// resolved later, on first use ([`Importer::resolve_texture`]).
fn convert_material(m: &gltf::Material) -> Result<Material, String> {
    let name = material_name(m);
    let pbr = m.pbr_metallic_roughness();
    let bc = pbr.base_color_factor();
    let metallic = pbr.metallic_factor();
    let roughness = pbr.roughness_factor();
    let emissive_factor = m.emissive_factor();
    let strength = m.emissive_strength().unwrap_or(1.0);
    let transmission = m.transmission().map_or(0.0, |t| t.transmission_factor());
    let ior_ext = m.ior();
    let ior = ior_ext.unwrap_or(1.5);
    let fail = |what: &str| {
        Err(format!(
            "material \"{name}\"{} has {what}. Fix the material.",
            m.index().map(|i| format!(" (material {i})")).unwrap_or_default()
        ))
    };
    let factors = [
        ("baseColorFactor", &bc[..]),
        ("metallicFactor", &[metallic][..]),
        ("roughnessFactor", &[roughness][..]),
        ("emissiveFactor", &emissive_factor[..]),
        ("KHR_materials_emissive_strength", &[strength][..]),
        ("KHR_materials_transmission", &[transmission][..]),
        ("KHR_materials_ior", &[ior][..]),
    ];
    for (field, values) in factors {
        if values.iter().any(|v| !v.is_finite()) {
            return fail(&format!(
                "a non-finite {field} (NaN or Inf, e.g. a number too large for f32)"
            ));
        }
    }
    for (field, values) in &factors[..4] {
        if values.iter().any(|v| !(0.0..=1.0).contains(v)) {
            return fail(&format!("a {field} outside [0, 1] ({values:?})"));
        }
    }
    if !(0.0..=1.0).contains(&transmission) {
        return fail(&format!(
            "a KHR_materials_transmission factor {transmission} outside [0, 1]"
        ));
    }
    if strength < 0.0 {
        return fail(&format!("a negative KHR_materials_emissive_strength {strength}"));
    }
    if !(ior >= 1.0 || ior == 0.0) {
        return fail(&format!("KHR_materials_ior {ior}; it must be ≥ 1 (or exactly 0)"));
    }
    let emission = Vec3::from(emissive_factor) * strength;
    let mut base_color = Vec3::new(bc[0], bc[1], bc[2]);
    let mut notes: Vec<String> = Vec::new();
    // glTF: transmission replaces the diffuse part of the dielectric BRDF
    // only; a metal is opaque (spec of KHR_materials_transmission).
    let dielectric_transmission = transmission * (1.0 - metallic);
    let params = || {
        let mut s = format!("metallic {metallic}, roughness {roughness}");
        if transmission > 0.0 {
            s += &format!(", transmission {transmission}");
        }
        s
    };
    let kind = if roughness >= 0.5 {
        if !(metallic == 0.0 && roughness == 1.0 && transmission == 0.0) {
            notes.push(format!("{} rendered as Lambertian with the base colour", params()));
        }
        MaterialKind::Lambertian
    } else if dielectric_transmission >= 0.5 {
        if ior == 0.0 {
            // ior 0: the Fresnel term is 1 everywhere, so all light is
            // reflected by the (white) specular layer and none transmitted.
            notes.push(format!(
                "{} with KHR_materials_ior 0 (Fresnel 1: all light reflected) rendered as a white perfect mirror",
                params()
            ));
            base_color = Vec3::ONE;
            MaterialKind::Mirror
        } else {
            if !(transmission == 1.0 && metallic == 0.0 && roughness == 0.0) {
                notes.push(format!("{} rendered as a smooth dielectric (ior {ior})", params()));
            }
            if base_color != Vec3::ONE {
                notes.push("the base colour tint of the transmission is ignored (the dielectric is clear)".into());
            }
            MaterialKind::Dielectric { ior }
        }
    } else if metallic >= 0.5 {
        if !(metallic == 1.0 && roughness == 0.0 && transmission == 0.0) {
            notes.push(format!("{} rendered as a perfect mirror", params()));
        }
        MaterialKind::Mirror
    } else {
        notes.push(format!("{} rendered as Lambertian with the base colour", params()));
        MaterialKind::Lambertian
    };
    if transmission > 0.0 && metallic > 0.0 && !matches!(kind, MaterialKind::Dielectric { .. }) {
        notes.push(format!(
            "transmission {transmission} is masked by metallic {metallic} (metals are opaque)"
        ));
    }
    if let Some(x) = ior_ext
        && !matches!(kind, MaterialKind::Dielectric { .. })
        && !(ior == 0.0 && kind == MaterialKind::Mirror)
    {
        notes.push(format!(
            "KHR_materials_ior {x} has no effect on this BSDF (it is not a dielectric)"
        ));
    }
    if let Some(t) = m.transmission().and_then(|t| t.transmission_texture()) {
        notes.push(format!(
            "transmissionTexture (texture {}) ignored (factor only)",
            t.texture().index()
        ));
    }
    if m.emissive_texture().is_some() {
        notes.push("emissiveTexture ignored (emission = emissiveFactor × strength)".into());
    }
    if pbr.metallic_roughness_texture().is_some() {
        notes.push("metallicRoughnessTexture ignored (factors only)".into());
    }
    if m.normal_texture().is_some() {
        notes.push("normalTexture ignored".into());
    }
    if !matches!(m.alpha_mode(), gltf::material::AlphaMode::Opaque) {
        notes.push("alpha ignored: rendered opaque".into());
    }
    Ok(Material {
        name,
        kind,
        base_color,
        base_color_texture: None,
        emission,
        approximation: (!notes.is_empty()).then(|| notes.join("; ")),
    })
}

fn wrap(mode: gltf::texture::WrappingMode) -> Wrap {
    match mode {
        gltf::texture::WrappingMode::ClampToEdge => Wrap::ClampToEdge,
        gltf::texture::WrappingMode::MirroredRepeat => Wrap::MirroredRepeat,
        gltf::texture::WrappingMode::Repeat => Wrap::Repeat,
    }
}

/// Pixels → linear RGB. 8- and 16-bit base-colour images are sRGB-encoded
/// (glTF spec); float images are taken as linear.
fn decode_texture(data: &gltf::image::Data, sampler: gltf::texture::Sampler) -> Result<Texture, String> {
    use gltf::image::Format;
    let (w, h) = (data.width as usize, data.height as usize);
    let (channels, bytes_per) = match data.format {
        Format::R8 => (1, 1),
        Format::R8G8 => (2, 1),
        Format::R8G8B8 => (3, 1),
        Format::R8G8B8A8 => (4, 1),
        Format::R16 => (1, 2),
        Format::R16G16 => (2, 2),
        Format::R16G16B16 => (3, 2),
        Format::R16G16B16A16 => (4, 2),
        Format::R32G32B32FLOAT => (3, 4),
        Format::R32G32B32A32FLOAT => (4, 4),
    };
    if w == 0 || h == 0 || data.pixels.len() < w * h * channels * bytes_per {
        return Err("the decoded image is empty or shorter than its size says. Re-export the image.".into());
    }
    let px = &data.pixels;
    // The image crate stores 16- and 32-bit samples in native byte order.
    let value = |i: usize| -> f32 {
        match bytes_per {
            1 => srgb_to_linear(px[i] as f32 / 255.0),
            2 => srgb_to_linear(u16::from_ne_bytes([px[2 * i], px[2 * i + 1]]) as f32 / 65535.0),
            _ => {
                let v = f32::from_ne_bytes([px[4 * i], px[4 * i + 1], px[4 * i + 2], px[4 * i + 3]]);
                if v.is_finite() { v.max(0.0) } else { 0.0 }
            }
        }
    };
    let texels = (0..w * h)
        .map(|p| {
            let b = p * channels;
            match channels {
                1 | 2 => Vec3::splat(value(b)),
                _ => Vec3::new(value(b), value(b + 1), value(b + 2)),
            }
        })
        .collect();
    Ok(Texture {
        width: w,
        height: h,
        texels,
        wrap_u: wrap(sampler.wrap_s()),
        wrap_v: wrap(sampler.wrap_t()),
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn percent_decoding_never_panics() {
        assert_eq!(percent_decode("a%20b.bin").as_deref(), Some("a b.bin"));
        assert_eq!(percent_decode("100%").as_deref(), Some("100%"));
        assert_eq!(percent_decode("%4").as_deref(), Some("%4"));
        assert_eq!(percent_decode("%zz").as_deref(), Some("%zz"));
        assert_eq!(percent_decode("%FF.bin"), None);
    }
}
