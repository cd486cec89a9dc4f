//! The node hierarchy: checked to be a forest, and each node's camera and
//! KHR_lights_punctual light converted in world space (its mesh goes to
//! [`super::meshes`]).

use super::Importer;
use super::buffers::finite3;
use crate::camera::Camera;
use crate::light::Light;
use glam::{Mat4, Vec3};

/// glTF nodes form disjoint strict trees: one parent at most, no cycles,
/// and a scene lists only roots, each once. Checked on the JSON so that the
/// traversal visits every node at most once (a cycle, or a node shared by
/// two parents, would otherwise loop or explode).
pub(super) fn check_hierarchy(doc: &gltf::Document) -> Result<(), String> {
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

pub(super) fn node_label(node: &gltf::Node) -> String {
    match node.name() {
        Some(n) => format!("node {} (\"{n}\")", node.index()),
        None => format!("node {}", node.index()),
    }
}

impl Importer<'_> {
    pub(super) fn visit_node(&mut self, node: &gltf::Node, world: Mat4) -> Result<(), String> {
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

    pub(super) fn add_light(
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
}
