//! glTF 2.0 import (.gltf with .bin or embedded base64, and .glb) of the
//! default scene, with DESIGN.md's unit and material conventions.
//!
//! Every byte range is checked before the gltf crate's readers touch it, so
//! a malformed file gives a [`SceneError`] that names the file, the place
//! in it and a fix — never a panic.

use crate::camera::Camera;
use crate::light::Light;
use crate::material::{Material, MaterialKind};
use crate::scene::{Scene, SceneBuilder};
use crate::spectrum::srgb_to_linear;
use crate::texture::{Texture, Wrap};
use crate::SceneError;
use glam::{Mat3, Mat4, Vec2, Vec3};
use sl_geometry::TriangleMesh;
use std::collections::HashMap;
use std::path::Path;

/// Extensions this importer understands (others in `extensionsRequired`
/// are refused; others merely used are ignored with a note).
const SUPPORTED_EXTENSIONS: [&str; 4] = [
    "KHR_lights_punctual",
    "KHR_materials_emissive_strength",
    "KHR_materials_transmission",
    "KHR_materials_ior",
];

/// Deepest node hierarchy accepted (deeper means a cycle or a broken file).
const MAX_NODE_DEPTH: usize = 256;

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

/// Loads the default scene of a glTF file.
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
    // The gltf crate is not known to panic on checked input, but a scene
    // file is untrusted: turn any panic into an error rather than a crash.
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
        gltf::Error::Binary(b) => format!(
            "not a valid binary glTF (.glb): {b}. The file is truncated or corrupt; re-export or re-download it."
        ),
        gltf::Error::Deserialize(d) => {
            if is_glb {
                format!("the JSON chunk of the .glb is invalid: {d}. Re-export the file.")
            } else {
                format!("not valid glTF JSON (line {}, column {}): {d}. Fix the JSON or re-export the file.", d.line(), d.column())
            }
        }
        gltf::Error::Validation(errs) => {
            let list: Vec<String> = errs.iter().map(|(p, err)| format!("{p}: {err}")).collect();
            format!(
                "the file breaks the glTF 2.0 schema: {}. Run the Khronos glTF validator on it and fix what it reports.",
                list.join("; ")
            )
        }
        other => format!("cannot load the file: {other}."),
    }
}

fn import(path: &Path, bytes: &[u8], options: &ImportOptions) -> Result<Scene, String> {
    let is_glb = bytes.starts_with(b"glTF");
    let raw = gltf::Gltf::from_slice_without_validation(bytes).map_err(|e| describe_gltf_error(&e, is_glb))?;
    for ext in raw.document.extensions_required() {
        if !SUPPORTED_EXTENSIONS.contains(&ext) {
            return Err(format!(
                "the file requires the glTF extension `{ext}` (in `extensionsRequired`), which secondlight does not support \
                 (supported: {}). Re-export the file without it, or remove it from `extensionsRequired` if the scene does \
                 not depend on it.",
                SUPPORTED_EXTENSIONS.join(", ")
            ));
        }
    }
    let gltf = gltf::Gltf::from_slice(bytes).map_err(|e| describe_gltf_error(&e, is_glb))?;
    let base = path.parent().unwrap_or(Path::new("."));
    let buffers = load_buffers(&gltf, base)?;
    Importer {
        doc: &gltf.document,
        buffers: &buffers,
        base,
        builder: SceneBuilder::default(),
        material_map: HashMap::new(),
        texture_map: HashMap::new(),
        vertex_colors_seen: false,
        camera: None,
    }
    .run(options)
}

fn buffer_name(buffer: &gltf::Buffer) -> String {
    match buffer.source() {
        gltf::buffer::Source::Bin => format!("buffer {} (the .glb BIN chunk)", buffer.index()),
        gltf::buffer::Source::Uri(u) if u.starts_with("data:") => format!("buffer {} (embedded base64)", buffer.index()),
        gltf::buffer::Source::Uri(u) => format!("buffer {} (\"{u}\")", buffer.index()),
    }
}

fn load_buffers(gltf: &gltf::Gltf, base: &Path) -> Result<Vec<Vec<u8>>, String> {
    let mut blob = gltf.blob.clone();
    let mut out = Vec::new();
    for buffer in gltf.document.buffers() {
        let data = gltf::buffer::Data::from_source_and_blob(buffer.source(), Some(base), &mut blob).map_err(|e| {
            let hint = match buffer.source() {
                gltf::buffer::Source::Uri(u) if !u.starts_with("data:") => {
                    format!(" It is looked up at {}; put the file there or fix the uri.", base.join(u).display())
                }
                _ => String::new(),
            };
            format!("cannot load {}: {e}.{hint}", buffer_name(&buffer))
        })?;
        if data.len() < buffer.length() {
            return Err(format!(
                "{} holds {} bytes but declares byteLength {}: the buffer is truncated. Re-export the file.",
                buffer_name(&buffer),
                data.len(),
                buffer.length()
            ));
        }
        out.push(data.0);
    }
    Ok(out)
}

struct Importer<'a> {
    doc: &'a gltf::Document,
    buffers: &'a [Vec<u8>],
    base: &'a Path,
    builder: SceneBuilder,
    /// glTF material index (`None` = default material) → ours.
    material_map: HashMap<Option<usize>, u32>,
    /// glTF texture index → ours.
    texture_map: HashMap<usize, usize>,
    vertex_colors_seen: bool,
    camera: Option<Camera>,
}

/// Checks that `count` elements of `size` bytes at `offset` with `stride`
/// fit in the view, and the view in its buffer.
fn check_range(
    buffers: &[Vec<u8>],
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
    if count == 0 {
        return Ok(());
    }
    let stride = view.stride().unwrap_or(size);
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

fn check_accessor(buffers: &[Vec<u8>], acc: &gltf::Accessor, what: &str) -> Result<(), String> {
    let what = format!("accessor {} ({what})", acc.index());
    if let Some(view) = acc.view() {
        check_range(buffers, &view, acc.offset(), acc.count(), acc.size(), &what)?;
    }
    if let Some(sparse) = acc.sparse() {
        let idx = sparse.indices();
        let isize = match idx.index_type() {
            gltf::accessor::sparse::IndexType::U8 => 1,
            gltf::accessor::sparse::IndexType::U16 => 2,
            gltf::accessor::sparse::IndexType::U32 => 4,
        };
        check_range(buffers, &idx.view(), idx.offset(), sparse.count(), isize, &format!("{what}, sparse indices"))?;
        let val = sparse.values();
        check_range(buffers, &val.view(), val.offset(), sparse.count(), acc.size(), &format!("{what}, sparse values"))?;
        // Sparse indices must address elements of the accessor.
        let view = idx.view();
        let data = &buffers[view.buffer().index()][view.offset()..view.offset() + view.length()];
        for k in 0..sparse.count() {
            let at = idx.offset() + k * isize;
            let i = match isize {
                1 => data[at] as usize,
                2 => u16::from_le_bytes([data[at], data[at + 1]]) as usize,
                _ => u32::from_le_bytes([data[at], data[at + 1], data[at + 2], data[at + 3]]) as usize,
            };
            if i >= acc.count() {
                return Err(format!(
                    "{what}: sparse index {i} is out of range (the accessor has {} elements). Re-export the file.",
                    acc.count()
                ));
            }
        }
    }
    Ok(())
}

fn finite3(v: [f32; 3]) -> bool {
    v.iter().all(|x| x.is_finite())
}

impl Importer<'_> {
    fn run(mut self, options: &ImportOptions) -> Result<Scene, String> {
        let scene = self.doc.default_scene().or_else(|| self.doc.scenes().next());
        match scene {
            None => self
                .builder
                .notes
                .push("the file has no scene: nothing to render".into()),
            Some(s) => {
                let mut stack: Vec<(gltf::Node, Mat4, usize)> = s.nodes().map(|n| (n, Mat4::IDENTITY, 0)).collect();
                stack.reverse();
                while let Some((node, parent, depth)) = stack.pop() {
                    if depth > MAX_NODE_DEPTH {
                        return Err(format!(
                            "node {} is nested more than {MAX_NODE_DEPTH} levels deep: the node hierarchy has a cycle. \
                             Fix the `children` lists.",
                            node.index()
                        ));
                    }
                    let local = Mat4::from_cols_array_2d(&node.transform().matrix());
                    let world = parent * local;
                    if !world.is_finite() {
                        return Err(format!(
                            "node {}{} has a non-finite transform (NaN or Inf in its matrix, translation, rotation or scale). \
                             Fix the node's transform.",
                            node.index(),
                            node.name().map(|n| format!(" (\"{n}\")")).unwrap_or_default()
                        ));
                    }
                    self.visit_node(&node, world)?;
                    let children: Vec<_> = node.children().collect();
                    for c in children.into_iter().rev() {
                        stack.push((c, world, depth + 1));
                    }
                }
            }
        }
        if self.doc.extensions_used().any(|e| !SUPPORTED_EXTENSIONS.contains(&e)) {
            let ignored: Vec<&str> = self.doc.extensions_used().filter(|e| !SUPPORTED_EXTENSIONS.contains(e)).collect();
            self.builder.notes.push(format!("ignored glTF extensions: {}", ignored.join(", ")));
        }
        if self.doc.animations().next().is_some() {
            self.builder.notes.push("animations are ignored (the scene is rendered at rest)".into());
        }
        if self.builder.lights.is_empty() && !self.builder.materials.iter().any(|m| m.is_emissive()) {
            self.builder.notes.push(
                "the scene has no lights: it renders black unless the config adds an [environment] radiance".into(),
            );
        }
        self.builder.camera = self.camera;
        if !self.vertex_colors_seen {
            self.builder.vertex_colors.clear();
        }
        Ok(self.builder.build(options.aspect))
    }

    fn node_label(node: &gltf::Node) -> String {
        match node.name() {
            Some(n) => format!("node {} (\"{n}\")", node.index()),
            None => format!("node {}", node.index()),
        }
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
                    self.camera = Some(Camera::from_matrix(world, yfov));
                }
                gltf::camera::Projection::Perspective(_) => {}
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
            self.add_mesh(&mesh, world, node)?;
        }
        Ok(())
    }

    fn add_light(&mut self, light: &gltf::khr_lights_punctual::Light, world: Mat4, node: &gltf::Node) -> Result<(), String> {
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
                Self::node_label(node)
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
                if !(inner_cone_angle.is_finite() && outer_cone_angle.is_finite() && outer_cone_angle > 0.0) {
                    return Err(format!("spot light {} has invalid cone angles. Fix them.", light.index()));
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
            let label = format!("{mesh_label} primitive {} on {}", prim.index(), Self::node_label(node));
            use gltf::mesh::Mode;
            let mode = prim.mode();
            if !matches!(mode, Mode::Triangles | Mode::TriangleStrip | Mode::TriangleFan) {
                self.builder.notes.push(format!("{label}: {mode:?} primitives are not rendered"));
                continue;
            }
            let Some(pos_acc) = prim.get(&gltf::Semantic::Positions) else {
                self.builder.notes.push(format!("{label}: no POSITION attribute, skipped"));
                continue;
            };
            check_accessor(self.buffers, &pos_acc, &format!("POSITION of {label}"))?;
            let reader = prim.reader(|b| self.buffers.get(b.index()).map(|d| d.as_slice()));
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
                check_accessor(self.buffers, &acc, &format!("NORMAL of {label}"))?;
                let ns: Vec<[f32; 3]> = reader.read_normals().map(|r| r.collect()).unwrap_or_default();
                if ns.len() == n_vert && ns.iter().all(|n| finite3(*n)) {
                    normals = ns.iter().map(|n| (normal_matrix * Vec3::from(*n)).normalize_or_zero()).collect();
                } else {
                    self.builder.notes.push(format!("{label}: NORMAL is unusable (wrong count or non-finite), flat normals used"));
                }
            }
            let mut texcoords: Vec<Vec2> = Vec::new();
            if let Some(acc) = prim.get(&gltf::Semantic::TexCoords(0)) {
                check_accessor(self.buffers, &acc, &format!("TEXCOORD_0 of {label}"))?;
                let uv: Vec<[f32; 2]> = reader.read_tex_coords(0).map(|r| r.into_f32().collect()).unwrap_or_default();
                if uv.len() == n_vert {
                    texcoords = uv.into_iter().map(Vec2::from).collect();
                }
            }
            let mut colors: Vec<Vec3> = Vec::new();
            if let Some(acc) = prim.get(&gltf::Semantic::Colors(0)) {
                check_accessor(self.buffers, &acc, &format!("COLOR_0 of {label}"))?;
                let c: Vec<[f32; 3]> = reader.read_colors(0).map(|r| r.into_rgb_f32().collect()).unwrap_or_default();
                if c.len() == n_vert && c.iter().all(|v| finite3(*v)) {
                    colors = c.into_iter().map(Vec3::from).collect();
                    self.vertex_colors_seen = true;
                }
            }
            let flat: Vec<u32> = match prim.indices() {
                Some(acc) => {
                    check_accessor(self.buffers, &acc, &format!("indices of {label}"))?;
                    let idx: Vec<u32> = reader
                        .read_indices()
                        .ok_or_else(|| format!("{label}: cannot read indices"))?
                        .into_u32()
                        .collect();
                    if let Some(bad) = idx.iter().find(|&&i| i as usize >= n_vert) {
                        return Err(format!(
                            "{label}: index {bad} in accessor {} is out of range (the primitive has {n_vert} vertices). \
                             Re-export the mesh.",
                            acc.index()
                        ));
                    }
                    idx
                }
                None => (0..n_vert as u32).collect(),
            };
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
                for t in &mut triangles {
                    t.swap(1, 2);
                }
            }
            let material = self.material_index(prim.material())?;
            let world_pos: Vec<Vec3> = positions.iter().map(|p| world.transform_point3(Vec3::from(*p))).collect();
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

    fn material_index(&mut self, m: gltf::Material) -> Result<u32, String> {
        if let Some(&i) = self.material_map.get(&m.index()) {
            return Ok(i);
        }
        let material = self.convert_material(&m)?;
        let i = self.builder.materials.len() as u32;
        if let Some(note) = &material.approximation {
            self.builder.notes.push(format!("material \"{}\": {note}", material.name));
        }
        self.builder.materials.push(material);
        self.material_map.insert(m.index(), i);
        Ok(i)
    }

    fn convert_material(&mut self, m: &gltf::Material) -> Result<Material, String> {
        let name = match (m.index(), m.name()) {
            (None, _) => "default".to_owned(),
            (Some(i), None) => format!("material {i}"),
            (Some(_), Some(n)) => n.to_owned(),
        };
        let pbr = m.pbr_metallic_roughness();
        let bc = pbr.base_color_factor();
        let metallic = pbr.metallic_factor();
        let roughness = pbr.roughness_factor();
        let emissive = Vec3::from(m.emissive_factor()) * m.emissive_strength().unwrap_or(1.0);
        let transmission = m.transmission().map_or(0.0, |t| t.transmission_factor());
        let ior = m.ior().unwrap_or(1.5);
        let scalars = [bc[0], bc[1], bc[2], metallic, roughness, transmission, ior, emissive.x, emissive.y, emissive.z];
        if scalars.iter().any(|v| !v.is_finite()) {
            return Err(format!(
                "material \"{name}\" has a non-finite factor (NaN or Inf in baseColorFactor, metallicFactor, \
                 roughnessFactor, emissiveFactor, emissive strength, transmission or ior). Fix the material."
            ));
        }
        if emissive.min_element() < 0.0 {
            return Err(format!("material \"{name}\" has a negative emission. Fix the material."));
        }
        if !(ior >= 1.0 || ior == 0.0) {
            return Err(format!("material \"{name}\" has KHR_materials_ior {ior} < 1. Fix the material."));
        }
        let mut notes: Vec<String> = Vec::new();
        let kind = if transmission >= 0.5 {
            if roughness > 0.0 || transmission < 1.0 {
                notes.push(format!(
                    "transmission {transmission} with roughness {roughness} rendered as a smooth dielectric"
                ));
            }
            // glTF: ior 0 is a legacy "not set"; use the default.
            MaterialKind::Dielectric {
                ior: if ior == 0.0 { 1.5 } else { ior },
            }
        } else if metallic >= 0.5 && roughness < 0.5 {
            if metallic < 1.0 || roughness > 0.0 {
                notes.push(format!("metallic {metallic}, roughness {roughness} rendered as a perfect mirror"));
            }
            MaterialKind::Mirror
        } else {
            if !(metallic == 0.0 && roughness == 1.0) || transmission > 0.0 {
                notes.push(format!(
                    "metallic {metallic}, roughness {roughness}{} rendered as Lambertian with the base colour",
                    if transmission > 0.0 { format!(", transmission {transmission}") } else { String::new() }
                ));
            }
            MaterialKind::Lambertian
        };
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
        let base_color_texture = match pbr.base_color_texture() {
            Some(info) if !matches!(kind, MaterialKind::Dielectric { .. }) => {
                if info.tex_coord() != 0 {
                    notes.push(format!("base colour texture uses TEXCOORD_{}; TEXCOORD_0 used", info.tex_coord()));
                }
                Some(self.texture_index(&info.texture(), &name)?)
            }
            _ => None,
        };
        Ok(Material {
            name,
            kind,
            base_color: Vec3::new(bc[0], bc[1], bc[2]),
            base_color_texture,
            emission: emissive,
            approximation: (!notes.is_empty()).then(|| notes.join("; ")),
        })
    }

    /// Decodes a texture on first use only: textures no drawn material
    /// refers to are never decoded.
    fn texture_index(&mut self, tex: &gltf::Texture, material: &str) -> Result<usize, String> {
        if let Some(&i) = self.texture_map.get(&tex.index()) {
            return Ok(i);
        }
        let image = tex.source();
        let what = match image.source() {
            gltf::image::Source::Uri { uri, .. } if !uri.starts_with("data:") => {
                format!("image {} (\"{uri}\", looked up at {})", image.index(), self.base.join(uri).display())
            }
            _ => format!("image {}", image.index()),
        };
        if let gltf::image::Source::View { view, .. } = image.source() {
            check_range(self.buffers, &view, 0, 1, view.length(), &what)?;
        }
        let buffers: Vec<gltf::buffer::Data> = self.buffers.iter().map(|b| gltf::buffer::Data(b.clone())).collect();
        let data = gltf::image::Data::from_source(image.source(), Some(self.base), &buffers).map_err(|e| {
            format!(
                "cannot load {what}, the base colour texture of material \"{material}\": {e}. \
                 Put the image file there, fix its uri, or remove the texture from the material."
            )
        })?;
        let texture = decode_texture(&data, tex.sampler()).map_err(|e| format!("{what}: {e}"))?;
        let i = self.builder.textures.len();
        self.builder.textures.push(texture);
        self.texture_map.insert(tex.index(), i);
        Ok(i)
    }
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
    let value = |i: usize| -> f32 {
        match bytes_per {
            1 => srgb_to_linear(px[i] as f32 / 255.0),
            2 => srgb_to_linear(u16::from_le_bytes([px[2 * i], px[2 * i + 1]]) as f32 / 65535.0),
            _ => {
                let v = f32::from_le_bytes([px[4 * i], px[4 * i + 1], px[4 * i + 2], px[4 * i + 3]]);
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
