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
//!
//! One concern per module: [`container`] (.glb chunks, the gltf crate's
//! errors), [`buffers`] (URIs, buffers, accessor checks), [`nodes`] (the
//! hierarchy, cameras, lights), [`meshes`] (primitives to triangles),
//! [`materials`] and [`textures`]; this module loads the file and walks the
//! default scene.

mod buffers;
pub use buffers::percent_decode;
mod container;
mod materials;
mod meshes;
mod nodes;
mod textures;

use crate::SceneError;
use crate::camera::Camera;
use crate::scene::{Scene, SceneBuilder};
use glam::Mat4;
use std::collections::HashMap;
use std::path::Path;

/// Extensions this importer understands (others in `extensionsRequired`
/// are refused; others merely used are ignored with a note).
const SUPPORTED_EXTENSIONS: [&str; 6] = [
    "KHR_lights_punctual",
    "KHR_materials_emissive_strength",
    "KHR_materials_transmission",
    "KHR_materials_ior",
    "KHR_materials_specular",
    "KHR_texture_transform",
];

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

fn import(path: &Path, bytes: &[u8], options: &ImportOptions) -> Result<Scene, String> {
    let is_glb = bytes.starts_with(b"glTF");
    if is_glb {
        container::check_glb(bytes)?;
    } else if path.extension().is_some_and(|e| e.eq_ignore_ascii_case("glb")) {
        return Err(
            "the file is named .glb but does not start with the binary glTF magic \"glTF\": it is corrupt or not a \
             .glb. Re-export or re-download it."
                .into(),
        );
    }
    let raw =
        gltf::Gltf::from_slice_without_validation(bytes).map_err(|e| container::describe_gltf_error(&e, is_glb))?;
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
    let doc =
        gltf::Document::from_json(raw.document.into_json()).map_err(|e| container::describe_gltf_error(&e, is_glb))?;
    nodes::check_hierarchy(&doc)?;
    let base = path.parent().unwrap_or(Path::new("."));
    let buffers = buffers::load_buffers(&doc, blob, base, is_glb)?;
    Importer {
        doc: &doc,
        buffers: &buffers,
        base,
        builder: SceneBuilder::default(),
        used: Vec::new(),
        default_material: None,
        texture_map: HashMap::new(),
        alpha_map: HashMap::new(),
        vertex_colors_seen: false,
        camera: None,
    }
    .run(options)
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
    /// (glTF texture index, how it is decoded) → ours (`None`: the
    /// texture has no image).
    texture_map: HashMap<(usize, textures::Encoding), Option<usize>>,
    /// glTF texture index → our alpha texture (its alpha channel).
    alpha_map: HashMap<usize, Option<usize>>,
    vertex_colors_seen: bool,
    camera: Option<Camera>,
}

impl Importer<'_> {
    fn run(mut self, options: &ImportOptions) -> Result<Scene, String> {
        // Every material of the file, in file order.
        for m in self.doc.materials() {
            let material = materials::convert_material(&m)?;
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
                            nodes::node_label(&node)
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
}
