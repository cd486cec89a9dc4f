//! The reference path tracer (pbrt-v4 `PathIntegrator`).

use crate::dimensions::CAMERA_PATH;
use glam::Vec3;
use sl_geometry::sampling::RandomStream;
use sl_geometry::{Ray, SHADOW_EPSILON, SurfaceInteraction, SurfacePoint, spawn_ray, spawn_ray_to, spawn_ray_to_point};
use sl_scene::{BsdfSample, Light, LightSample, MAX_PASS_THROUGH, Scene, ShadowTarget, TransportMode};

/// Rays traced, by kind; summed over pixels in a fixed order so reports
/// are deterministic.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
pub struct RayCounts {
    /// Primary rays from the camera.
    pub camera: u64,
    /// Continuation rays after a bounce.
    pub bounce: u64,
    /// Shadow rays of next-event estimation.
    pub shadow: u64,
    /// Final-gather rays (and their specular continuations).
    pub gather: u64,
    /// Explicit rays towards high-energy voxels (paper eq. 3–5).
    pub explicit: u64,
    /// Explicit rays whose first hit was not in the chosen voxel (V = 0).
    pub explicit_missed: u64,
    /// Irradiance-cache lookups at camera-ray hits (no rays: serialised
    /// with the cache's figures, not here).
    #[cfg_attr(feature = "serde", serde(skip))]
    pub cache_lookups: u64,
    /// Lookups no record covered, gathered at the pixel instead.
    #[cfg_attr(feature = "serde", serde(skip))]
    pub cache_fallbacks: u64,
}

impl RayCounts {
    /// Adds another set of counts.
    pub fn add(&mut self, o: &RayCounts) {
        self.camera += o.camera;
        self.bounce += o.bounce;
        self.shadow += o.shadow;
        self.gather += o.gather;
        self.explicit += o.explicit;
        self.explicit_missed += o.explicit_missed;
        self.cache_lookups += o.cache_lookups;
        self.cache_fallbacks += o.cache_fallbacks;
    }

    /// All rays.
    pub fn total(&self) -> u64 {
        self.camera + self.bounce + self.shadow + self.gather + self.explicit
    }
}

/// Veach's power heuristic (β = 2) for two strategies of one sample each.
#[inline]
pub fn power_heuristic(pdf_a: f32, pdf_b: f32) -> f32 {
    let (a, b) = (pdf_a * pdf_a, pdf_b * pdf_b);
    if a == 0.0 {
        0.0
    } else if a.is_infinite() {
        1.0
    } else {
        a / (a + b)
    }
}

/// What arrives of the light sample at `from` through the scene: one
/// (nothing blocks it), zero (something does), or the product of the
/// transmittances of the thin walls it passes ([`Bsdf::pass_through_transmittance`]).
/// Without thin walls a single any-hit query answers; with them, a loop of
/// closest-hit segment queries walks from wall to wall — sl-geometry stays
/// unaware of materials.
///
/// [`Bsdf::pass_through_transmittance`]: sl_scene::Bsdf::pass_through_transmittance
#[inline]
pub fn shadow_transmittance(
    scene: &Scene,
    from: &SurfaceInteraction,
    ls: &LightSample,
    counts: &mut RayCounts,
) -> Vec3 {
    counts.shadow += 1;
    let segment = |sp: &SurfacePoint| match ls.target {
        ShadowTarget::Point(p) => (spawn_ray_to_point(sp, p), 1.0 - SHADOW_EPSILON),
        ShadowTarget::Surface(t) => (spawn_ray_to(sp, &t), 1.0 - SHADOW_EPSILON),
        ShadowTarget::Infinite => (spawn_ray(sp, ls.wi), f32::INFINITY),
    };
    let mut sp = from.surface_point();
    if !scene.has_pass_through {
        let (ray, t_max) = segment(&sp);
        return if scene.bvh.occluded(&ray, t_max) {
            Vec3::ZERO
        } else {
            Vec3::ONE
        };
    }
    let mut transmittance = Vec3::ONE;
    for _ in 0..=MAX_PASS_THROUGH {
        let (ray, t_max) = segment(&sp);
        let Some(hit) = scene.intersect(&ray, t_max) else {
            return transmittance;
        };
        transmittance *= scene.bsdf(&hit).pass_through_transmittance(ray.dir, hit.n_shading);
        if transmittance == Vec3::ZERO {
            return Vec3::ZERO;
        }
        sp = hit.surface_point();
    }
    Vec3::ZERO
}

/// The MIS weight of emission that a BSDF-sampled ray in direction `dir`
/// found — on `hit`, or from the environment when `None` — against light
/// sampling at the vertex it left: `from` = (that vertex, the BSDF's pdf of
/// `dir`), `None` after a delta bounce or for a camera ray (weight 1: light
/// sampling cannot find such paths).
#[inline]
pub fn emission_mis_weight(
    scene: &Scene,
    from: Option<(Vec3, f32)>,
    hit: Option<&SurfaceInteraction>,
    dir: Vec3,
) -> f32 {
    let Some((prev_p, prev_pdf)) = from else {
        return 1.0;
    };
    let pdf_light = match hit {
        Some(hit) => {
            let li = scene.triangle_light[hit.triangle as usize];
            if li == u32::MAX {
                0.0
            } else {
                scene.light_sampler.pmf(li as usize) * scene.lights[li as usize].pdf_li(prev_p, hit.p, dir)
            }
        }
        None => scene.environment_light().map_or(0.0, |env| {
            scene.light_sampler.pmf(env) * scene.lights[env].pdf_li(prev_p, prev_p, dir)
        }),
    };
    power_heuristic(prev_pdf, pdf_light)
}

/// Unbiased path tracing with next-event estimation and MIS.
#[derive(Clone, Copy, Debug)]
pub struct PathTracer {
    /// Maximum number of bounces: 0 sees emitters only, 1 adds direct light.
    pub max_depth: u32,
}

/// Bounces before Russian roulette may end a path.
const RR_MIN_DEPTH: u32 = 3;

/// Russian roulette along one path (pbrt-v4): after a few bounces a path
/// whose throughput fell below 1 survives with that probability and is
/// reweighted, so its expectation is kept and every path ends — also one
/// that only meets mirrors and glass, which no diffuse hit would end.
/// Refraction's 1/η² ([`BsdfSample::radiance_scale`]) is undone for the
/// decision, for smooth and rough interfaces alike (it is not energy loss).
#[derive(Clone, Copy, Debug)]
pub struct Roulette {
    eta_scale: f32,
}

impl Default for Roulette {
    fn default() -> Self {
        Self { eta_scale: 1.0 }
    }
}

impl Roulette {
    /// After the bounce `bs` (from direction `wo` at geometric normal `ng`)
    /// that brought the path to `depth` bounces and throughput `beta`:
    /// false ends the path; a survivor's `beta` is divided by its chance.
    #[inline]
    pub fn survive(
        &mut self,
        beta: &mut Vec3,
        bs: &BsdfSample,
        wo: Vec3,
        ng: Vec3,
        depth: u32,
        rng: &mut RandomStream,
    ) -> bool {
        if bs.wi.dot(ng) * wo.dot(ng) < 0.0 {
            // Transmission: track η² (a refraction's weight holds 1/η²).
            self.eta_scale /= bs.radiance_scale.max(1e-12);
        }
        let rr_beta = (*beta * self.eta_scale).max_element();
        if rr_beta <= 0.0 {
            return false;
        }
        if depth >= RR_MIN_DEPTH && rr_beta < 1.0 {
            let q = (1.0 - rr_beta).max(0.0);
            if rng.uniform() < q {
                return false;
            }
            *beta /= 1.0 - q;
        }
        true
    }
}

impl PathTracer {
    /// Radiance arriving at the ray's origin along `ray` (direction unit length).
    pub fn li(&self, scene: &Scene, ray: &Ray, rng: &mut RandomStream, counts: &mut RayCounts) -> Vec3 {
        counts.camera += 1;
        let mut radiance = Vec3::ZERO;
        let mut beta = Vec3::ONE;
        let mut ray = *ray;
        let mut depth = 0u32;
        // Whether the last bounce was specular (or there was none): emission
        // found by the BSDF ray then counts fully, not MIS-weighted.
        let mut specular_bounce = true;
        let mut prev_p = ray.origin;
        let mut prev_pdf = 0.0f32;
        let mut roulette = Roulette::default();
        let mut passes = 0u32;
        loop {
            let Some(hit) = scene.intersect(&ray, f32::INFINITY) else {
                if scene.environment_light().is_some() {
                    let from = (!specular_bounce).then_some((prev_p, prev_pdf));
                    radiance +=
                        beta * scene.environment(ray.dir.normalize()) * emission_mis_weight(scene, from, None, ray.dir);
                }
                break;
            };
            beta *= scene.medium_transmittance(&hit, &ray);
            let wo = -ray.dir;
            let le = scene.emitted(&hit, wo);
            if le != Vec3::ZERO {
                let from = (!specular_bounce).then_some((prev_p, prev_pdf));
                radiance += beta * le * emission_mis_weight(scene, from, Some(&hit), ray.dir);
            }
            let bsdf = scene.bsdf(&hit);
            let at_limit = depth == self.max_depth;
            // At the limit only a thin wall's pass-through (no bounce) goes on.
            if at_limit && !bsdf.has_pass_through() {
                break;
            }
            let (n, ng) = (hit.n_shading, hit.n_geom);

            // Every BSDF sample (a pass-through too) is a vertex of its own
            // for the sampler's dimensions.
            let vertex = depth + passes;
            if !bsdf.is_specular() && !at_limit {
                CAMERA_PATH.light(rng, vertex);
                radiance += beta * direct_light(scene, &hit, wo, &bsdf, rng, counts, DirectMis::PowerHeuristic);
            }

            CAMERA_PATH.scatter(rng, vertex);
            let Some(bs) = bsdf.sample(wo, n, ng, rng.uniform2(), rng.uniform(), TransportMode::Radiance) else {
                break;
            };
            if bs.pass_through {
                // No scattering: the last real vertex stays the MIS origin.
                passes += 1;
                if passes > MAX_PASS_THROUGH {
                    break;
                }
                beta *= bs.weight;
                ray = spawn_ray(&hit.surface_point(), bs.wi);
                counts.bounce += 1;
                continue;
            }
            if at_limit {
                break;
            }
            beta *= bs.weight;
            specular_bounce = bs.specular;
            prev_pdf = bs.pdf;
            prev_p = hit.p;
            ray = spawn_ray(&hit.surface_point(), bs.wi);
            counts.bounce += 1;
            depth += 1;
            if !roulette.survive(&mut beta, &bs, wo, ng, depth, rng) {
                break;
            }
        }
        radiance
    }
}

/// Whether direct light is weighted against BSDF sampling.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum DirectMis {
    /// Power heuristic against the BSDF's pdf (the path tracer, whose BSDF
    /// rays also find emitters).
    PowerHeuristic,
    /// Light sampling alone carries direct light (final gathering).
    None,
}

/// Direct light at `hit` from one light sample: a light chosen by power, a
/// point or direction on it, a shadow ray. Delta lights are never
/// MIS-weighted.
pub fn direct_light(
    scene: &Scene,
    hit: &SurfaceInteraction,
    wo: Vec3,
    bsdf: &sl_scene::Bsdf,
    rng: &mut RandomStream,
    counts: &mut RayCounts,
    mis: DirectMis,
) -> Vec3 {
    let ul = rng.uniform();
    let u = rng.uniform2();
    let Some((li, pmf)) = scene.light_sampler.sample(ul) else {
        return Vec3::ZERO;
    };
    let light: &Light = &scene.lights[li];
    let Some(ls) = light.sample_li(hit.p, u) else {
        return Vec3::ZERO;
    };
    let (n, ng) = (hit.n_shading, hit.n_geom);
    let f = bsdf.eval(wo, ls.wi, n, ng) * ls.wi.dot(n).abs();
    if f == Vec3::ZERO || ls.li == Vec3::ZERO {
        return Vec3::ZERO;
    }
    let transmittance = shadow_transmittance(scene, hit, &ls, counts);
    if transmittance == Vec3::ZERO {
        return Vec3::ZERO;
    }
    let f = f * transmittance;
    let pdf_light = pmf * ls.pdf;
    if ls.is_delta || mis == DirectMis::None {
        f * ls.li / pdf_light
    } else {
        let pdf_bsdf = bsdf.pdf(wo, ls.wi, n, ng);
        f * ls.li * (power_heuristic(pdf_light, pdf_bsdf) / pdf_light)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn power_heuristic_limits() {
        assert_eq!(power_heuristic(0.0, 1.0), 0.0);
        assert_eq!(power_heuristic(f32::INFINITY, 1.0), 1.0);
        assert!((power_heuristic(1.0, 1.0) - 0.5).abs() < 1e-7);
        assert!((power_heuristic(2.0, 1.0) + power_heuristic(1.0, 2.0) - 1.0).abs() < 1e-6);
    }

    /// Roulette took a rough refraction's 1/η² for loss (issue 16): a path
    /// entering rough glass of ior 1.5 was killed about half the time
    /// though it carries all the light that refracts. Like a smooth one,
    /// entering (then leaving) must leave its survival chance unchanged.
    #[test]
    fn roulette_undoes_the_radiance_scale_of_rough_and_smooth_refraction() {
        use sl_scene::{Bsdf, RoughDielectric, TrowbridgeReitz};
        let rough = Bsdf::RoughDielectric(RoughDielectric {
            ior: 1.5,
            distribution: TrowbridgeReitz { alpha: 0.01 },
        });
        let smooth = Bsdf::Dielectric { ior: 1.5 };
        let n = Vec3::Z;
        for (name, bsdf) in [("rough", rough), ("smooth", smooth)] {
            let mut rng = RandomStream::keyed(4, 5, 6);
            let (mut refractions, mut killed) = (0, 0);
            for _ in 0..4000 {
                let wo = Vec3::new(0.3, 0.1, 1.0).normalize();
                let Some(enter) = bsdf.sample(wo, n, n, rng.uniform2(), 0.999, TransportMode::Radiance) else {
                    continue;
                };
                assert!(enter.wi.z < 0.0, "{name}: uc 0.999 refracts");
                let expect = 1.0 / (1.5f32 * 1.5);
                assert!(
                    (enter.radiance_scale - expect).abs() < 1e-6,
                    "{name}: {}",
                    enter.radiance_scale
                );
                // A path past the roulette depth with all its throughput but
                // the interface's change of units never loses to roulette.
                let (mut roulette, mut beta) = (Roulette::default(), Vec3::splat(enter.radiance_scale));
                refractions += 1;
                killed += !roulette.survive(&mut beta, &enter, wo, n, RR_MIN_DEPTH + 2, &mut rng) as u32;
                // Leaving again (from inside, back out) restores the units.
                let wo_inside = -enter.wi;
                if let Some(leave) = bsdf.sample(wo_inside, n, n, rng.uniform2(), 0.999, TransportMode::Radiance)
                    && leave.wi.z > 0.0
                {
                    assert!(
                        (leave.radiance_scale - 1.5 * 1.5).abs() < 1e-4,
                        "{name}: {}",
                        leave.radiance_scale
                    );
                    beta = Vec3::ONE;
                    killed += !roulette.survive(&mut beta, &leave, wo_inside, n, RR_MIN_DEPTH + 3, &mut rng) as u32;
                }
            }
            assert!(refractions > 3000, "{name}: {refractions} refractions");
            assert_eq!(killed, 0, "{name}: roulette ended {killed} refracted paths");
        }
    }
}

/// The mean radiance the path tracer brings back along `ray` over `n`
/// samples (streams keyed by `seed` and the sample index) and its
/// standard error, per channel.
#[cfg(test)]
fn path_mean(scene: &Scene, tracer: &PathTracer, ray: &Ray, n: u64, seed: u64) -> (glam::DVec3, glam::DVec3) {
    let (mut sum, mut sum2) = (glam::DVec3::ZERO, glam::DVec3::ZERO);
    let mut counts = RayCounts::default();
    for i in 0..n {
        let mut rng = RandomStream::keyed(seed, 0, i);
        let l = tracer.li(scene, ray, &mut rng, &mut counts).as_dvec3();
        sum += l;
        sum2 += l * l;
    }
    let mean = sum / n as f64;
    let sigma = ((sum2 / n as f64 - mean * mean).max(glam::DVec3::ZERO) / n as f64).sqrt();
    (mean, sigma)
}

#[cfg(test)]
mod glossy_tests {
    //! The path tracer on glossy surfaces: next-event estimation and BSDF
    //! sampling combined by MIS must give the radiance that a quadrature
    //! over the light's area gives.
    use super::*;
    use glam::Vec3;
    use sl_geometry::TriangleMesh;
    use sl_scene::{Material, MaterialKind, SceneBuilder};

    const LIGHT_CENTRE: Vec3 = Vec3::new(1.0, 1.2, 0.0);
    const LIGHT_HALF: f32 = 0.25;

    /// A floor quad of material `floor` at y = 0 and a square emitter of
    /// radiance 1 facing down above it, offset along +x.
    fn scene(floor: Material) -> Scene {
        let (c, h) = (LIGHT_CENTRE, LIGHT_HALF);
        let vertices = vec![
            Vec3::new(-4.0, 0.0, -4.0),
            Vec3::new(4.0, 0.0, -4.0),
            Vec3::new(4.0, 0.0, 4.0),
            Vec3::new(-4.0, 0.0, 4.0),
            c + Vec3::new(-h, 0.0, -h),
            c + Vec3::new(h, 0.0, -h),
            c + Vec3::new(h, 0.0, h),
            c + Vec3::new(-h, 0.0, h),
        ];
        let mesh = TriangleMesh::from_triangles(
            vertices,
            vec![[0, 2, 1], [0, 3, 2], [4, 5, 6], [4, 6, 7]],
            vec![0, 0, 1, 1],
        );
        SceneBuilder {
            mesh,
            materials: vec![
                floor,
                Material::lambertian("light", Vec3::ZERO).with_emission(Vec3::ONE),
            ],
            ..Default::default()
        }
        .build(1.0)
    }

    fn glossy(base: Vec3, metallic: f32, roughness: f32) -> Material {
        Material::lambertian("floor", base).with_kind(MaterialKind::MetallicRoughness {
            metallic,
            roughness,
            ior: 1.5,
            specular: 1.0,
            specular_color: Vec3::ONE,
        })
    }

    /// `Lo(0, wo) = ∫_light f(wo, wi) Le cosθx cosθy / d² dA` on a grid.
    fn quadrature(scene: &Scene, wo: Vec3) -> Vec3 {
        let hit = scene.bvh.intersect(&Ray::new(wo, -wo), f32::INFINITY).unwrap();
        let bsdf = scene.bsdf(&hit);
        let n = 600;
        let cell = (2.0 * LIGHT_HALF / n as f32).powi(2) as f64;
        let mut sum = glam::DVec3::ZERO;
        for i in 0..n {
            for j in 0..n {
                let d = Vec3::new(
                    -LIGHT_HALF + (i as f32 + 0.5) * 2.0 * LIGHT_HALF / n as f32,
                    0.0,
                    -LIGHT_HALF + (j as f32 + 0.5) * 2.0 * LIGHT_HALF / n as f32,
                );
                let to = LIGHT_CENTRE + d - hit.p;
                let wi = to.normalize();
                let g = wi.y * wi.y / to.length_squared();
                sum += (bsdf.eval(wo, wi, Vec3::Y, Vec3::Y) * g).as_dvec3() * cell;
            }
        }
        sum.as_vec3()
    }

    #[test]
    fn glossy_floor_under_an_area_light_matches_quadrature() {
        // Viewed from the side opposite the light, near its mirror image.
        let wo = Vec3::new(-1.0, 1.1, 0.1).normalize();
        let cases = [
            ("white metal 0.2", glossy(Vec3::ONE, 1.0, 0.2)),
            ("white metal 0.5", glossy(Vec3::ONE, 1.0, 0.5)),
            ("plastic 0.3", glossy(Vec3::new(0.8, 0.4, 0.2), 0.0, 0.3)),
        ];
        for (name, m) in cases {
            let s = scene(m);
            let expect = quadrature(&s, wo);
            let pt = PathTracer { max_depth: 1 };
            let (mean, sigma) = path_mean(&s, &pt, &Ray::new(wo * 2.0, -wo), 200_000, 3);
            for c in 0..3 {
                let (e, m, s) = (expect[c] as f64, mean[c], sigma[c]);
                assert!(e > 1e-3, "{name}: the light must be seen ({e})");
                assert!(
                    (m - e).abs() < 4.0 * s + 2e-3 * e,
                    "{name} channel {c}: path {m} ± {s}, quadrature {e}"
                );
            }
        }
    }
}

#[cfg(test)]
mod thin_wall_tests {
    //! Shadow rays through thin walls: a pane of transmittance `T` between
    //! a point light and a floor passes exactly `T ×` the direct light,
    //! two panes the product, an opaque sheet nothing; camera paths pass
    //! it too, without a bounce.
    use super::*;
    use sl_geometry::TriangleMesh;
    use sl_scene::{Material, MaterialKind, SceneBuilder, fresnel_dielectric};

    const LIGHT: Vec3 = Vec3::new(0.0, 2.0, 0.0);
    const TINT: Vec3 = Vec3::new(0.9, 0.6, 0.3);

    /// The square `[-4, 4]²` of the plane y = `y` with material `m`.
    fn sheet(y: f32, m: u32) -> TriangleMesh {
        let s = 4.0;
        TriangleMesh::from_triangles(
            vec![
                Vec3::new(-s, y, -s),
                Vec3::new(s, y, -s),
                Vec3::new(s, y, s),
                Vec3::new(-s, y, s),
            ],
            vec![[0, 2, 1], [0, 3, 2]],
            vec![m; 2],
        )
    }

    /// A floor (albedo ½) at y = 0 under a 10 W/sr point light at y = 2,
    /// with sheets of material 1 (a thin pane of ior 1.5 tinted `TINT`, or
    /// an opaque white sheet when `opaque`) at each height of `panes`.
    fn scene(panes: &[f32], opaque: bool) -> Scene {
        let mut mesh = sheet(0.0, 0);
        for &y in panes {
            mesh.append(&sheet(y, 1));
        }
        let pane = if opaque {
            Material::lambertian("sheet", Vec3::ONE)
        } else {
            Material::lambertian("pane", TINT).with_kind(MaterialKind::ThinDielectric {
                ior: 1.5,
                roughness: 0.0,
                transmission: 1.0,
            })
        };
        SceneBuilder {
            mesh,
            materials: vec![Material::lambertian("floor", Vec3::splat(0.5)), pane],
            lights: vec![Light::Point {
                position: LIGHT,
                intensity: Vec3::splat(10.0),
            }],
            ..Default::default()
        }
        .build(1.0)
    }

    /// Direct light at the floor point `p` seen from straight above.
    fn direct_at(scene: &Scene, p: Vec3) -> Vec3 {
        let hit = scene
            .bvh
            .intersect(&Ray::new(p + Vec3::Y * 0.5, -Vec3::Y), 0.6)
            .unwrap();
        assert_eq!(hit.material_id, 0);
        let bsdf = scene.bsdf(&hit);
        let mut counts = RayCounts::default();
        let mut rng = RandomStream::keyed(1, 2, 3);
        direct_light(
            scene,
            &hit,
            Vec3::Y,
            &bsdf,
            &mut rng,
            &mut counts,
            DirectMis::PowerHeuristic,
        )
    }

    /// The pane's transmittance towards the light from floor point `p`.
    fn pane_transmittance(p: Vec3) -> Vec3 {
        let cos = (LIGHT - p).normalize().y;
        TINT * (1.0 - fresnel_dielectric(cos, 1.5))
    }

    #[test]
    fn shadow_rays_carry_the_panes_transmittance() {
        let clear = scene(&[], false);
        let one = scene(&[1.0], false);
        let two = scene(&[0.7, 1.3], false);
        assert!(one.has_pass_through && !clear.has_pass_through);
        for p in [
            Vec3::new(0.0, 0.0, 0.0),
            Vec3::new(1.5, 0.0, -0.7),
            Vec3::new(-2.5, 0.0, 2.0),
        ] {
            let unoccluded = direct_at(&clear, p);
            // Analytic: ρ/π · I · cosθ / d².
            let d = LIGHT - p;
            let expect = 0.5 / std::f32::consts::PI * 10.0 * d.normalize().y / d.length_squared();
            assert!((unoccluded - Vec3::splat(expect)).abs().max_element() < 1e-5 * expect);
            let t = pane_transmittance(p);
            let through = direct_at(&one, p);
            assert!(
                (through - unoccluded * t).abs().max_element() < 1e-5 * expect,
                "{p}: {through} vs {unoccluded} × {t}"
            );
            let through2 = direct_at(&two, p);
            assert!((through2 - unoccluded * t * t).abs().max_element() < 1e-5 * expect);
        }
        assert_eq!(direct_at(&scene(&[1.0], true), Vec3::ZERO), Vec3::ZERO);
    }

    #[test]
    fn the_camera_path_passes_the_pane_without_a_bounce() {
        // Seen from above the pane with max_depth 0 the floor is black;
        // with max_depth 1 it shows its direct light through the pane
        // twice (camera side, light side): the pass-through is no bounce.
        let s = scene(&[1.0], false);
        let p = Vec3::new(0.4, 0.0, 0.3);
        let eye = Vec3::new(0.4, 1.6, 0.3);
        let ray = Ray::new(eye, (p - eye).normalize());
        let expect =
            direct_at(&scene(&[], false), p) * pane_transmittance(p) * TINT * (1.0 - fresnel_dielectric(1.0, 1.5));
        let (mean, sigma) = path_mean(&s, &PathTracer { max_depth: 1 }, &ray, 40_000, 9);
        for c in 0..3 {
            let (e, m, s) = (expect[c] as f64, mean[c], sigma[c]);
            assert!(
                (m - e).abs() < 4.0 * s + 1e-4 * e,
                "channel {c}: path {m} ± {s}, analytic {e}"
            );
        }
        let (mut rng, mut counts) = (RandomStream::keyed(9, 1, 0), RayCounts::default());
        assert_eq!(
            PathTracer { max_depth: 0 }.li(&s, &ray, &mut rng, &mut counts),
            Vec3::ZERO
        );
    }
}
