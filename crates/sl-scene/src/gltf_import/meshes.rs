//! Mesh primitives: attributes read (after their accessors are checked),
//! triangles from lists, strips and fans, tangents for normal maps (the
//! file's TANGENT, else MikkTSpace), and world-space geometry appended to
//! the scene's one triangle mesh.

use super::Importer;
use super::buffers::{
    COLOR_LAYOUTS, INDEX_LAYOUTS, NORMAL_LAYOUTS, POSITION_LAYOUTS, TANGENT_LAYOUTS, TEXCOORD_LAYOUTS, check_accessor,
    finite3,
};
use super::nodes::node_label;
use glam::{Mat3, Mat4, Vec2, Vec3, Vec4};
use sl_geometry::{TriangleMesh, generate_tangents};

/// Per-vertex shading attributes: normals, texture-coordinate sets
/// (`[n]` is TEXCOORD_n), colours (each empty when the primitive has none
/// usable).
type Shading = (Vec<Vec3>, Vec<Vec<Vec2>>, Vec<Vec3>);

impl Importer<'_> {
    pub(super) fn add_mesh(&mut self, mesh: &gltf::Mesh, world: Mat4, node: &gltf::Node) -> Result<(), String> {
        let mesh_label = match mesh.name() {
            Some(n) => format!("mesh {} (\"{n}\")", mesh.index()),
            None => format!("mesh {}", mesh.index()),
        };
        for prim in mesh.primitives() {
            let label = format!("{mesh_label} primitive {} on {}", prim.index(), node_label(node));
            self.add_primitive(&prim, world, &label)?;
        }
        Ok(())
    }

    /// One primitive of a mesh drawn with the transform `world`, appended to
    /// the scene's mesh (or skipped with a note when it draws no triangles).
    fn add_primitive(&mut self, prim: &gltf::Primitive, world: Mat4, label: &str) -> Result<(), String> {
        let normal_matrix = Mat3::from_mat4(world).inverse().transpose();
        let flip = Mat3::from_mat4(world).determinant() < 0.0;
        use gltf::mesh::Mode;
        let mode = prim.mode();
        if !matches!(mode, Mode::Triangles | Mode::TriangleStrip | Mode::TriangleFan) {
            self.builder
                .notes
                .push(format!("{label}: {mode:?} primitives are not rendered"));
            return Ok(());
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
            return Ok(());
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
        let (normals, mut texcoords, mut colors) = self.read_shading(prim, n_vert, normal_matrix, label)?;
        let triangles = self.read_triangles(prim, mode, n_vert, flip, label)?;
        let material = self.material_index(prim.material())?;
        self.check_texcoord_sets(material, &texcoords, label)?;
        // TEXCOORD_0 goes with the hits; the further sets beside it.
        let texcoord_sets = if texcoords.len() > 1 {
            texcoords.split_off(1)
        } else {
            Vec::new()
        };
        let texcoord_0 = texcoords.pop().unwrap_or_default();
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
        let mut part = TriangleMesh {
            positions: world_pos,
            normals,
            texcoords: texcoord_0,
            texcoord_sets,
            tangents: Vec::new(),
            indices: triangles,
            material_ids: vec![material; count],
        };
        if let Some(normal) = self.builder.materials[material as usize].normal_texture {
            part.tangents = self.tangents(prim, &part, normal.info.tex_coord, world, label)?;
        }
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
        Ok(())
    }

    /// NORMAL (transformed by `normal_matrix`), TEXCOORD_0 and COLOR_0 of a
    /// primitive of `n_vert` vertices; an unusable one is left empty with a
    /// note.
    fn read_shading(
        &mut self,
        prim: &gltf::Primitive,
        n_vert: usize,
        normal_matrix: Mat3,
        label: &str,
    ) -> Result<Shading, String> {
        let buffers = self.buffers;
        let reader = prim.reader(|b| buffers.get(b.index()).map(|d| &d[..]));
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
        let sets = prim
            .attributes()
            .filter_map(|(semantic, _)| match semantic {
                gltf::Semantic::TexCoords(n) => Some(n as usize + 1),
                _ => None,
            })
            .max()
            .unwrap_or(0);
        let mut texcoords: Vec<Vec<Vec2>> = vec![Vec::new(); sets];
        for (n, set) in texcoords.iter_mut().enumerate() {
            let Some(acc) = prim.get(&gltf::Semantic::TexCoords(n as u32)) else {
                continue;
            };
            check_accessor(
                buffers,
                &acc,
                &format!("TEXCOORD_{n} of {label}"),
                TEXCOORD_LAYOUTS,
                true,
            )?;
            let uv: Vec<[f32; 2]> = reader
                .read_tex_coords(n as u32)
                .map(|r| r.into_f32().collect())
                .unwrap_or_default();
            if uv.len() == n_vert {
                *set = uv.into_iter().map(Vec2::from).collect();
            } else {
                self.builder
                    .notes
                    .push(format!("{label}: TEXCOORD_{n} has the wrong count, ignored"));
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
        Ok((normals, texcoords, colors))
    }

    /// Every texture of our material `material` reads a texture-coordinate
    /// set this primitive has (`texcoords[n]`, TEXCOORD_n).
    fn check_texcoord_sets(&self, material: u32, texcoords: &[Vec<Vec2>], label: &str) -> Result<(), String> {
        let m = &self.builder.materials[material as usize];
        let textures = [
            ("baseColorTexture", m.base_color_texture),
            ("metallicRoughnessTexture", m.metallic_roughness_texture),
            ("emissiveTexture", m.emissive_texture),
            ("normalTexture", m.normal_texture.map(|n| n.info)),
            ("baseColorTexture (alpha)", m.alpha.texture),
        ];
        for (role, info) in textures {
            let Some(info) = info else { continue };
            let n = info.tex_coord as usize;
            if texcoords.get(n).is_none_or(|set| set.is_empty()) {
                return Err(format!(
                    "material \"{}\" reads its {role} at TEXCOORD_{n} (texCoord {n}), but {label}, which \
                     uses the material, has no usable TEXCOORD_{n} attribute (it has {}). Add the attribute or \
                     fix the texCoord index.",
                    m.name,
                    present_sets(texcoords)
                ));
            }
        }
        Ok(())
    }

    /// World-space tangents of a primitive drawn with `world` whose
    /// material has a normal map read at TEXCOORD_`set`: the file's
    /// TANGENT (its xyz transformed as a direction in the surface, its `w`
    /// re-signed where a mirroring transform turns the bitangent), else
    /// MikkTSpace's from the world-space `part`; empty, with a note, when
    /// neither gives any (the normal map is then not applied there).
    fn tangents(
        &mut self,
        prim: &gltf::Primitive,
        part: &TriangleMesh,
        set: u32,
        world: Mat4,
        label: &str,
    ) -> Result<Vec<Vec4>, String> {
        let n_vert = part.positions.len();
        if let Some(acc) = prim.get(&gltf::Semantic::Tangents) {
            let buffers = self.buffers;
            check_accessor(buffers, &acc, &format!("TANGENT of {label}"), TANGENT_LAYOUTS, false)?;
            let reader = prim.reader(|b| buffers.get(b.index()).map(|d| &d[..]));
            let file: Vec<[f32; 4]> = reader.read_tangents().map(|r| r.collect()).unwrap_or_default();
            if file.len() == n_vert && file.iter().all(|t| t.iter().all(|x| x.is_finite())) {
                let model = Mat3::from_mat4(world);
                // det(M) < 0 turns n × t against M's image of the bitangent.
                let flip = if model.determinant() < 0.0 { -1.0 } else { 1.0 };
                return Ok(file
                    .iter()
                    .map(|t| {
                        let sign = if t[3] < 0.0 { -flip } else { flip };
                        (model * Vec3::new(t[0], t[1], t[2])).normalize_or_zero().extend(sign)
                    })
                    .collect());
            }
            self.builder.notes.push(format!(
                "{label}: TANGENT is unusable (wrong count or non-finite), MikkTSpace tangents generated"
            ));
        }
        let texcoords = if set == 0 {
            &part.texcoords
        } else {
            &part.texcoord_sets[set as usize - 1]
        };
        match generate_tangents(&part.positions, &part.normals, texcoords, &part.indices) {
            Some(t) => Ok(t),
            None => {
                self.builder.notes.push(format!(
                    "{label}: no tangents could be generated (its TEXCOORD_{set} spans no area), so its normal \
                     map is not applied"
                ));
                Ok(Vec::new())
            }
        }
    }

    /// The triangles of a primitive of `n_vert` vertices (lists, strips and
    /// fans; indexed or not), wound back when `flip` (a mirroring transform).
    fn read_triangles(
        &mut self,
        prim: &gltf::Primitive,
        mode: gltf::mesh::Mode,
        n_vert: usize,
        flip: bool,
        label: &str,
    ) -> Result<Vec<[u32; 3]>, String> {
        use gltf::mesh::Mode;
        let buffers = self.buffers;
        let reader = prim.reader(|b| buffers.get(b.index()).map(|d| &d[..]));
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
        Ok(triangles)
    }
}

/// "TEXCOORD_0, TEXCOORD_2" for the usable sets of `texcoords`, or "none".
fn present_sets(texcoords: &[Vec<Vec2>]) -> String {
    let sets: Vec<String> = (0..texcoords.len())
        .filter(|&n| !texcoords[n].is_empty())
        .map(|n| format!("TEXCOORD_{n}"))
        .collect();
    if sets.is_empty() {
        "none".to_owned()
    } else {
        sets.join(", ")
    }
}
