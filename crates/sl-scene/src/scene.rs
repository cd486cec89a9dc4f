//! The scene: plain data that integrators read.

use crate::alpha::AlphaFilter;
use crate::bsdf::Bsdf;
use crate::camera::Camera;
use crate::environment::EnvironmentMap;
use crate::light::{EmissiveTexture, Light, LightSampler, barycentrics};
use crate::material::{Material, MaterialKind};
use crate::normal_map::{NormalTexture, keep_reflection_above, mapped_normal};
use crate::spectrum::luminance;
use crate::texture::{Texture, TextureInfo};
use glam::{Vec2, Vec3};
use sl_geometry::{Bounds3, Bvh, Ray, SurfaceInteraction, TriangleMesh};
use std::fmt;
use std::sync::Arc;

/// Everything the renderer needs, built once: geometry with its BVH,
/// materials, textures, lights with their sampler, the camera.
pub struct Scene {
    /// All triangles in world space with their BVH. Material ids index
    /// [`Scene::materials`].
    pub bvh: Bvh,
    /// Per-vertex linear colours (glTF COLOR_0), parallel to the mesh
    /// positions, or empty.
    pub vertex_colors: Vec<Vec3>,
    /// Materials.
    pub materials: Vec<Material>,
    /// Decoded textures (shared with the textured emissive-triangle lights).
    pub textures: Vec<Arc<Texture>>,
    /// Alpha-coverage textures (shared with the BVH's alpha filter).
    pub alpha_textures: Arc<[Texture<f32>]>,
    /// All lights: punctual ones, one per emissive triangle, the environment.
    pub lights: Vec<Light>,
    /// Chooses lights in proportion to power.
    pub light_sampler: LightSampler,
    /// For each triangle, the index of its area light in `lights`, or `u32::MAX`.
    pub triangle_light: Vec<u32>,
    /// The camera.
    pub camera: Camera,
    /// True when the file had no camera and `camera` frames the bounds for
    /// the aspect the scene was built with (`Camera::framing(&bounds,
    /// aspect)` re-frames it for another image aspect).
    pub camera_framed: bool,
    /// Bounds of the geometry (or of the lights when there is none).
    pub bounds: Bounds3,
    /// True when some triangle's material lets rays pass straight through
    /// ([`Bsdf::has_pass_through`], a thin wall): shadow rays then carry
    /// a transmittance instead of stopping at the first hit.
    pub has_pass_through: bool,
    /// What the import did that a user should know (approximated materials,
    /// a default camera, ignored parts of the file).
    pub notes: Vec<String>,
}

/// Plain inputs for [`Scene`]; [`SceneBuilder::build`] adds the derived
/// parts (BVH, emissive-triangle lights, the light sampler, a default
/// camera).
#[derive(Default)]
pub struct SceneBuilder {
    /// Triangles (material ids index `materials`).
    pub mesh: TriangleMesh,
    /// Per-vertex colours or empty.
    pub vertex_colors: Vec<Vec3>,
    /// Materials.
    pub materials: Vec<Material>,
    /// Textures.
    pub textures: Vec<Texture>,
    /// Alpha-coverage textures, indexed by [`Alpha::texture`](crate::Alpha::texture).
    pub alpha_textures: Vec<Texture<f32>>,
    /// Punctual lights (area lights are derived from emissive materials).
    pub lights: Vec<Light>,
    /// The camera; `None` frames the bounds.
    pub camera: Option<Camera>,
    /// Notes for the user.
    pub notes: Vec<String>,
}

impl SceneBuilder {
    /// Builds the scene. `aspect` is the image aspect used only to frame a
    /// default camera.
    pub fn build(mut self, aspect: f32) -> Scene {
        let mut lights = std::mem::take(&mut self.lights);
        let textures: Vec<Arc<Texture>> = self.textures.into_iter().map(Arc::new).collect();
        let mut triangle_light = vec![u32::MAX; self.mesh.len()];
        for (t, &m) in self.mesh.material_ids.iter().enumerate() {
            let mat = &self.materials[m as usize];
            if mat.is_emissive() && self.mesh.area(t as u32) > 0.0 {
                let v = self.mesh.vertices(t as u32);
                if v.iter().all(|p| p.is_finite()) {
                    let light = match mat.emissive_texture {
                        None => Light::area(t as u32, v, mat.emission),
                        Some(info) => {
                            let corner = |b| info.uv(self.mesh.texcoord_in(info.tex_coord, t as u32, b));
                            let uv = [
                                corner([1.0, 0.0, 0.0]),
                                corner([0.0, 1.0, 0.0]),
                                corner([0.0, 0.0, 1.0]),
                            ];
                            let texture = EmissiveTexture::new(textures[info.texture].clone(), uv, mat.emission);
                            Light::textured_area(t as u32, v, texture)
                        }
                    };
                    // A triangle whose texture is black there emits nothing.
                    if luminance(light.power(1.0)) > 0.0 {
                        triangle_light[t] = lights.len() as u32;
                        lights.push(light);
                    }
                }
            }
        }
        let mut bounds = self.mesh.bounds();
        if bounds.is_empty() {
            for l in &lights {
                if let Light::Point { position, .. } | Light::Spot { position, .. } = l {
                    bounds = bounds.include(*position);
                }
            }
        }
        if bounds.is_empty() {
            bounds = Bounds3::from_points([Vec3::splat(-1.0), Vec3::ONE]);
        }
        let camera_framed = self.camera.is_none();
        let camera = match self.camera {
            Some(c) => c,
            None => {
                self.notes.push(
                    "the file has no perspective camera: using a default one that frames the scene's bounds".into(),
                );
                Camera::framing(&bounds, aspect)
            }
        };
        let passes: Vec<bool> = self
            .materials
            .iter()
            .map(|m| m.bsdf(Vec3::ONE).has_pass_through())
            .collect();
        let has_pass_through = self.mesh.material_ids.iter().any(|&m| passes[m as usize]);
        let radius = bounds.bounding_radius();
        let light_sampler = LightSampler::new(&lights, radius);
        let mut bvh = Bvh::build(self.mesh);
        let alpha_textures: Arc<[Texture<f32>]> = self.alpha_textures.into();
        if let Some(filter) = AlphaFilter::new(&self.materials, alpha_textures.clone()) {
            bvh.set_any_hit(Box::new(filter));
        }
        Scene {
            bvh,
            vertex_colors: self.vertex_colors,
            materials: self.materials,
            textures,
            alpha_textures,
            lights,
            light_sampler,
            triangle_light,
            camera,
            camera_framed,
            bounds,
            has_pass_through,
            notes: self.notes,
        }
    }
}

impl Scene {
    /// The scene mesh.
    pub fn mesh(&self) -> &TriangleMesh {
        self.bvh.mesh()
    }

    /// Radius of the sphere around the bounds.
    pub fn radius(&self) -> f32 {
        self.bounds.bounding_radius()
    }

    /// The camera of an image of `aspect` (width / height): the file's, or
    /// the default one re-framed for that aspect (what loading the scene
    /// for such an image would give).
    pub fn camera_for_aspect(&self, aspect: f32) -> Camera {
        if self.camera_framed {
            Camera::framing(&self.bounds, aspect)
        } else {
            self.camera
        }
    }

    /// Adds a constant environment of radiance `radiance` (the config's
    /// `[environment]`), replacing any earlier one.
    pub fn set_environment(&mut self, radiance: Vec3) {
        let light = Light::Environment { radiance, map: None };
        self.replace_environment((radiance.max_element() > 0.0).then_some(light));
    }

    /// Adds an HDR environment map (the config's `[environment] map`),
    /// replacing any earlier environment.
    pub fn set_environment_map(&mut self, map: EnvironmentMap) {
        let emits = map.integral().max_element() > 0.0;
        let light = Light::Environment {
            radiance: Vec3::ZERO,
            map: Some(Arc::new(map)),
        };
        self.replace_environment(emits.then_some(light));
    }

    fn replace_environment(&mut self, environment: Option<Light>) {
        self.lights.retain(|l| !matches!(l, Light::Environment { .. }));
        self.lights.extend(environment);
        // Indices of area lights are unchanged: the environment is last.
        self.light_sampler = LightSampler::new(&self.lights, self.radius());
    }

    /// The environment radiance arriving from direction `dir` (unit,
    /// pointing away from the scene; zero without an environment).
    pub fn environment(&self, dir: Vec3) -> Vec3 {
        self.lights
            .iter()
            .find_map(|l| match l {
                Light::Environment { radiance, map } => Some(map.as_ref().map_or(*radiance, |m| m.eval(dir))),
                _ => None,
            })
            .unwrap_or(Vec3::ZERO)
    }

    /// Index of the environment light, if any.
    pub fn environment_light(&self) -> Option<usize> {
        self.lights.iter().position(|l| matches!(l, Light::Environment { .. }))
    }

    /// The first hit of `ray` with `0 < t < t_max`, as every tracer sees
    /// it: the BVH's hit with the material's normal map applied to its
    /// shading normal (for `−ray.dir` as the direction it is seen from,
    /// [`keep_reflection_above`]). Tracers ask this, not the BVH, so a
    /// normal map shades camera paths, gather rays and photons alike; a
    /// material without one gets the BVH's hit unchanged. A ray with a
    /// cone (a camera ray) gives the hit its footprint, which the
    /// texture lookups at it filter over; the normal map is read
    /// unfiltered (averaged normals would flatten the bumps' shading).
    #[inline]
    pub fn intersect(&self, ray: &Ray, t_max: f32) -> Option<SurfaceInteraction> {
        let mut hit = self.bvh.intersect(ray, t_max)?;
        if let Some(normal) = self.material(&hit).normal_texture {
            hit.n_shading = self.mapped_shading_normal(&hit, normal, -ray.dir.normalize());
        }
        if ray.spread > 0.0 {
            let length = ray.dir.length();
            // The cone's cross-section stretched over the surface; at
            // grazing angles capped (1/|cos| ≤ 1000) so it stays finite.
            let cos = (ray.dir.dot(hit.n_geom) / length).abs().max(1e-3);
            hit.footprint = ray.spread * hit.t * length / cos;
        }
        Some(hit)
    }

    /// The normal map's shading normal at a hit seen from `wo`: the texel
    /// in the mesh's tangent frame around the interpolated normal (that
    /// normal where the mesh has no tangents there).
    fn mapped_shading_normal(&self, hit: &SurfaceInteraction, normal: NormalTexture, wo: Vec3) -> Vec3 {
        debug_assert_eq!(hit.footprint, 0.0, "normal maps are read unfiltered");
        let n = hit.n_shading;
        let Some((tangent, bitangent)) = self.mesh().tangent_frame(hit.triangle, self.barycentrics(hit), n) else {
            return n;
        };
        let mapped = mapped_normal(self.texture(hit, normal.info), normal.scale, [tangent, bitangent, n]);
        keep_reflection_above(mapped, hit.n_geom, wo)
    }

    /// The material at a hit.
    #[inline]
    pub fn material(&self, hit: &SurfaceInteraction) -> &Material {
        &self.materials[hit.material_id as usize]
    }

    /// The texture coordinates of set `set` (TEXCOORD_`set`) at a hit.
    #[inline]
    pub fn texcoord(&self, hit: &SurfaceInteraction, set: u32) -> Vec2 {
        if set == 0 {
            hit.uv
        } else {
            self.mesh().texcoord_in(set, hit.triangle, self.barycentrics(hit))
        }
    }

    /// The value a material's texture `info` gives at a hit, filtered
    /// over the hit's footprint (a point — level 0 — without one).
    #[inline]
    pub fn texture(&self, hit: &SurfaceInteraction, info: TextureInfo) -> Vec3 {
        let texture = &self.textures[info.texture];
        let uv = info.uv(self.texcoord(hit, info.tex_coord));
        if hit.footprint > 0.0 {
            texture.eval_filtered(uv, hit.footprint * self.uv_per_metre(hit.triangle, info))
        } else {
            texture.eval(uv)
        }
    }

    /// How many units of texture `info`'s lookup coordinates a metre of
    /// triangle `t` spans: the square root of the ratio of its areas in
    /// lookup coordinates and in space (ray cones' per-triangle texel
    /// density, Akenine-Möller et al. 2019); zero for a degenerate one.
    fn uv_per_metre(&self, t: u32, info: TextureInfo) -> f32 {
        let corner = |b| info.uv(self.mesh().texcoord_in(info.tex_coord, t, b));
        let (a, b, c) = (
            corner([1.0, 0.0, 0.0]),
            corner([0.0, 1.0, 0.0]),
            corner([0.0, 0.0, 1.0]),
        );
        let uv_area = 0.5 * (b - a).perp_dot(c - a).abs();
        let area = self.mesh().area(t) as f32;
        if area > 0.0 && uv_area.is_finite() {
            (uv_area / area).sqrt()
        } else {
            0.0
        }
    }

    /// The base colour at a hit: factor × texture × vertex colour.
    #[inline]
    pub fn base_color(&self, hit: &SurfaceInteraction) -> Vec3 {
        let m = self.material(hit);
        let mut c = m.base_color;
        if let Some(t) = m.base_color_texture {
            c *= self.texture(hit, t);
        }
        if !self.vertex_colors.is_empty() {
            let [a, b, d] = self.mesh().indices[hit.triangle as usize];
            let bary = self.barycentrics(hit);
            c *= self.vertex_colors[a as usize] * bary[0]
                + self.vertex_colors[b as usize] * bary[1]
                + self.vertex_colors[d as usize] * bary[2];
        }
        c
    }

    fn barycentrics(&self, hit: &SurfaceInteraction) -> [f32; 3] {
        // Recover barycentrics from the point (vertex colours are rare; the
        // hit record stays small without them).
        barycentrics(self.mesh().vertices(hit.triangle), hit.p)
    }

    /// The BSDF at a hit.
    #[inline]
    pub fn bsdf(&self, hit: &SurfaceInteraction) -> Bsdf {
        let m = self.material(hit);
        match (m.kind, m.metallic_roughness_texture) {
            (MaterialKind::Dielectric { ior }, _) => Bsdf::Dielectric { ior },
            (_, None) => m.bsdf(self.base_color(hit)),
            (_, Some(t)) => m.bsdf_textured(self.base_color(hit), self.texture(hit, t)),
        }
    }

    /// Beer–Lambert transmittance `exp(−σ d)` of the medium that `ray`
    /// crossed to reach `hit`: where it leaves a solid dielectric with an
    /// attenuating medium ([`Material::attenuation`]) through its back face
    /// (the dielectric's normal points outside), `d` being the length
    /// inside since its last vertex; one otherwise. Every tracer applies
    /// it at every hit, so a path is attenuated along each segment it
    /// spends inside — internal reflections included.
    #[inline]
    pub fn medium_transmittance(&self, hit: &SurfaceInteraction, ray: &Ray) -> Vec3 {
        let sigma = self.material(hit).attenuation;
        if sigma == Vec3::ZERO || ray.dir.dot(hit.n_geom) <= 0.0 {
            return Vec3::ONE;
        }
        let d = ray.origin.distance(hit.p);
        // σ = ∞ (a black attenuationColor) at d > 0 gives 0, not NaN.
        Vec3::new((-sigma.x * d).exp(), (-sigma.y * d).exp(), (-sigma.z * d).exp())
    }

    /// Radiance emitted at a hit towards `wo` (front face only): the
    /// emission times the emissive texture there.
    #[inline]
    pub fn emitted(&self, hit: &SurfaceInteraction, wo: Vec3) -> Vec3 {
        let m = self.material(hit);
        if !(m.is_emissive() && wo.dot(hit.n_geom) > 0.0) {
            return Vec3::ZERO;
        }
        match m.emissive_texture {
            None => m.emission,
            Some(t) => m.emission * self.texture(hit, t),
        }
    }

    /// Counts for `secondlight info` and reports.
    pub fn summary(&self) -> SceneSummary {
        let mut materials = Vec::<(String, usize)>::new();
        let bump = |v: &mut Vec<(String, usize)>, k: &str| match v.iter_mut().find(|(n, _)| n == k) {
            Some((_, c)) => *c += 1,
            None => v.push((k.to_owned(), 1)),
        };
        for m in &self.materials {
            bump(&mut materials, m.kind.name());
            if m.is_emissive() {
                bump(&mut materials, "emissive");
            }
        }
        let mut lights = Vec::<(String, usize, Vec3)>::new();
        for l in &self.lights {
            let p = l.power(self.radius());
            match lights.iter_mut().find(|(n, _, _)| n == l.kind_name()) {
                Some((_, c, w)) => {
                    *c += 1;
                    *w += p;
                }
                None => lights.push((l.kind_name().to_owned(), 1, p)),
            }
        }
        SceneSummary {
            triangles: self.mesh().len(),
            materials,
            lights,
            bounds: self.bounds,
            notes: self.notes.clone(),
        }
    }
}

/// What `secondlight info` prints.
#[derive(Clone, Debug)]
pub struct SceneSummary {
    /// Triangle count.
    pub triangles: usize,
    /// Materials by kind (an emissive material also counts under "emissive").
    pub materials: Vec<(String, usize)>,
    /// Lights by kind: count and summed power (W, RGB).
    pub lights: Vec<(String, usize, Vec3)>,
    /// Scene bounds.
    pub bounds: Bounds3,
    /// Import notes.
    pub notes: Vec<String>,
}

impl fmt::Display for SceneSummary {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        writeln!(f, "triangles: {}", self.triangles)?;
        writeln!(f, "materials:")?;
        for (k, n) in &self.materials {
            writeln!(f, "  {k}: {n}")?;
        }
        writeln!(f, "lights:")?;
        if self.lights.is_empty() {
            writeln!(
                f,
                "  none (the image will be black unless the config adds an [environment])"
            )?;
        }
        for (k, n, p) in &self.lights {
            writeln!(
                f,
                "  {k}: {n}, power {:.6e} W (rgb {:.4e} {:.4e} {:.4e})",
                luminance(*p),
                p.x,
                p.y,
                p.z
            )?;
        }
        let (a, b) = (self.bounds.min, self.bounds.max);
        writeln!(
            f,
            "bounds: [{:.4}, {:.4}, {:.4}] .. [{:.4}, {:.4}, {:.4}] m",
            a.x, a.y, a.z, b.x, b.y, b.z
        )?;
        for n in &self.notes {
            writeln!(f, "note: {n}")?;
        }
        Ok(())
    }
}
