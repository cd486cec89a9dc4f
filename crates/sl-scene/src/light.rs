//! Lights (pbrt's `Light`) and choosing among them (`LightSampler`).
//!
//! Units follow DESIGN.md: point and spot lights give radiant intensity
//! (W/sr), directional lights irradiance (W/m²), emissive triangles and the
//! environment radiance (W/sr/m²). Emissive triangles emit from their front
//! face only (by winding), uniformly or as their emissive texture says.

use crate::environment::EnvironmentMap;
use crate::spectrum::luminance;
use crate::texture::Texture;
use glam::{DVec3, Vec2, Vec3};
use sl_geometry::sampling::{
    Distribution1d, SphericalTriangle, UNIFORM_SPHERE_PDF, sample_cosine_hemisphere, sample_uniform_disk_concentric,
    sample_uniform_sphere, sample_uniform_triangle,
};
use sl_geometry::{Bounds3, Frame, SurfacePoint, gamma};
use std::f32::consts::PI;
use std::sync::Arc;

/// One light source.
#[derive(Clone, Debug, PartialEq)]
pub enum Light {
    /// Isotropic point light.
    Point {
        /// Position.
        position: Vec3,
        /// Radiant intensity (W/sr) per channel.
        intensity: Vec3,
    },
    /// Spot light with glTF's smooth angular falloff.
    Spot {
        /// Position.
        position: Vec3,
        /// Unit axis along which it shines.
        direction: Vec3,
        /// Radiant intensity on the axis (W/sr).
        intensity: Vec3,
        /// `1 − cos(outerConeAngle)`, computed as `2 sin²(outer/2)`: the
        /// falloff works in `1 − cos θ` so cones of a few milliradians keep
        /// their precision in f32 (`cos θ` itself rounds to 1 there).
        vers_outer: f32,
        /// Falloff: `1 / max(0.001, cos(inner) − cos(outer))` (glTF spec),
        /// the difference taken as `vers_outer − vers_inner`.
        falloff_scale: f32,
    },
    /// Parallel light from infinitely far away.
    Directional {
        /// Unit direction in which the light travels.
        direction: Vec3,
        /// Irradiance on a surface facing the light (W/m²).
        irradiance: Vec3,
    },
    /// One emissive triangle, emitting from its front face.
    Area {
        /// Index of the triangle in the scene mesh.
        triangle: u32,
        /// The triangle's vertices.
        vertices: [Vec3; 3],
        /// Unit front normal (winding).
        normal: Vec3,
        /// Area (m²).
        area: f32,
        /// Emitted radiance (W/sr/m²); with a texture, its mean over the
        /// triangle (so `power` is `π · area · radiance` either way).
        radiance: Vec3,
        /// The emissive texture, when the radiance varies over the triangle.
        texture: Option<Arc<EmissiveTexture>>,
    },
    /// Radiance arriving from every direction not blocked by geometry:
    /// constant, or an equirectangular map.
    Environment {
        /// Radiance (W/sr/m²) when there is no map.
        radiance: Vec3,
        /// The HDR map (importance-sampled), which replaces `radiance`.
        map: Option<Arc<EnvironmentMap>>,
    },
}

/// The radiance of a textured emissive triangle: `scale × texture(uv)`,
/// with `uv` interpolated from the lookup coordinates at its vertices
/// (the `KHR_texture_transform` is affine, so transforming the vertices'
/// coordinates and interpolating is transforming the interpolated ones);
/// its mean over the triangle (for the power), and points on it sampled
/// by the texture's luminance.
///
/// Both come from one grid of `k²` congruent sub-triangles in barycentric
/// space (`cells`, a row of texels per row of cells, `k` at most 64), each
/// split into `m²` finer ones whose centroids are the midpoint rule's
/// nodes (eight per texel, `k·m` at most 256): the mean is the nodes'
/// average, and a cell's sampling weight is its nodes' luminance — the
/// texture integrated over the cell's footprint, not a point value — plus
/// a defensive share ([`DEFENSIVE_SHARE`]) of uniform-area sampling, so
/// every point where the texture is not black has a positive pdf however
/// the nodes fell. Inside a cell points are uniform in area: the area pdf
/// is `P(cell) · k² / area`, exact for MIS and photon weights.
#[derive(Clone, Debug, PartialEq)]
pub struct EmissiveTexture {
    /// The texture (linear RGB).
    pub texture: Arc<Texture>,
    /// Lookup coordinates at the three vertices.
    pub uv: [Vec2; 3],
    /// emissiveFactor × strength.
    pub scale: Vec3,
    /// The mean radiance over the triangle (midpoint rule, f64 sums).
    mean: Vec3,
    /// Cells along an edge of the sampling grid.
    cells: u32,
    /// The cells' probabilities; `None` samples uniformly in area.
    distribution: Option<Distribution1d>,
}

/// The share of a textured emissive triangle's samples spread uniformly
/// over its area: it bounds the pdf below by a tenth of the uniform one
/// (so no cell the midpoint nodes saw as black is left out) and costs at
/// most 10 % of the samples where the texture is bright.
pub const DEFENSIVE_SHARE: f64 = 0.1;

/// One cell of a triangle's sub-triangle grid with `k` cells per edge, in
/// units of `1/k` of the barycentrics `(b1, b2)`: `(i, j)` its corner, and
/// `upright` for corners `(i, j), (i+1, j), (i, j+1)`, otherwise
/// `(i+1, j), (i+1, j+1), (i, j+1)`. Cells are numbered row by row in
/// `i` (row `i` holds `2(k − i) − 1`, so it starts at `i(2k − i)`), in
/// `j` inside a row, upright before inverted: `i(2k − i) + 2j + inverted`.
#[derive(Clone, Copy, Debug, PartialEq)]
struct Cell {
    i: u32,
    j: u32,
    upright: bool,
}

impl Cell {
    /// The cell holding barycentrics `(b1, b2)` in a grid of `k` per edge.
    fn containing(b1: f32, b2: f32, k: u32) -> Self {
        let kf = k as f32;
        let (x, y) = ((b1 * kf).max(0.0), (b2 * kf).max(0.0));
        let i = (x as u32).min(k - 1);
        let j = (y as u32).min(k - 1 - i);
        let upright = i + j + 1 == k || (x - i as f32) + (y - j as f32) < 1.0;
        Cell { i, j, upright }
    }

    /// Its number (see [`Cell`]).
    fn index(self, k: u32) -> usize {
        (self.i * (2 * k - self.i) + 2 * self.j + u32::from(!self.upright)) as usize
    }

    /// The cell numbered `n`.
    fn from_index(n: usize, k: u32) -> Self {
        let n = n as u32;
        // Rows start at i(2k − i): invert the quadratic, then step over rounding.
        let mut i = (k as f64 - ((k as f64) * (k as f64) - n as f64).max(0.0).sqrt()) as u32;
        while i > 0 && i * (2 * k - i) > n {
            i -= 1;
        }
        while i + 1 < k && (i + 1) * (2 * k - i - 1) <= n {
            i += 1;
        }
        let r = n - i * (2 * k - i);
        Cell {
            i,
            j: r / 2,
            upright: r.is_multiple_of(2),
        }
    }

    /// Barycentrics `(b1, b2)` of the point at `(s1, s2)` of the unit
    /// triangle (`s1 + s2 ≤ 1`) mapped affinely onto this cell.
    fn point(self, s1: f32, s2: f32, k: u32) -> (f32, f32) {
        let (i, j, kf) = (self.i as f32, self.j as f32, k as f32);
        if self.upright {
            ((i + s1) / kf, (j + s2) / kf)
        } else {
            ((i + 1.0 - s1) / kf, (j + 1.0 - s2) / kf)
        }
    }
}

impl EmissiveTexture {
    /// The emissive texture `texture` at lookup coordinates `uv` of the
    /// three vertices, scaled by `scale`, with its mean and its sampling
    /// distribution built (deterministically: a fixed grid, f64 sums).
    pub fn new(texture: Arc<Texture>, uv: [Vec2; 3], scale: Vec3) -> Self {
        let texels = Vec2::new(texture.width as f32, texture.height as f32);
        let [a, b, c] = uv.map(|uv| uv * texels);
        let longest = (b - a).length().max((c - b).length()).max((a - c).length());
        let longest = if longest.is_finite() { longest } else { 0.0 };
        let cells = longest.ceil().clamp(1.0, 64.0) as u32;
        let fine = cells * (256 / cells).min(8);
        let mut light = EmissiveTexture {
            texture,
            uv,
            scale,
            mean: Vec3::ZERO,
            cells,
            distribution: None,
        };
        let mut sum = DVec3::ZERO;
        let mut weights = vec![0.0f64; (cells * cells) as usize];
        let nodes = fine * fine;
        for n in 0..nodes as usize {
            // The fine cell's centroid: inside one coarse cell, since the
            // fine grid refines the coarse one.
            let (b1, b2) = Cell::from_index(n, fine).point(1.0 / 3.0, 1.0 / 3.0, fine);
            let l = light.radiance([1.0 - b1 - b2, b1, b2]);
            sum += l.as_dvec3();
            weights[Cell::containing(b1, b2, cells).index(cells)] += luminance(l).max(0.0) as f64;
        }
        light.mean = (sum / nodes as f64).as_vec3();
        let total: f64 = weights.iter().sum();
        // Uniform with probability DEFENSIVE_SHARE: each cell gains that
        // share of the total spread evenly, scaled to the rest.
        let floor = total * DEFENSIVE_SHARE / (1.0 - DEFENSIVE_SHARE) / weights.len() as f64;
        light.distribution = Distribution1d::new(weights.iter().map(|w| w + floor));
        light
    }

    /// This texture sampled uniformly in area (the baseline that
    /// luminance sampling is measured against).
    pub fn sampled_uniformly(mut self) -> Self {
        self.distribution = None;
        self
    }

    /// The radiance at barycentrics `b`.
    #[inline]
    pub fn radiance(&self, b: [f32; 3]) -> Vec3 {
        let uv = self.uv[0] * b[0] + self.uv[1] * b[1] + self.uv[2] * b[2];
        self.scale * self.texture.eval(uv)
    }

    /// The mean radiance over the triangle by the midpoint rule on a grid
    /// of sub-triangles about eight per texel along the longest edge (at
    /// most 256 per edge), summed in f64: second-order accurate for
    /// bilinear filtering; under nearest filtering the texel edges cost
    /// first-order accuracy (≈ 1/8 of the contrast per texel crossed).
    pub fn mean_radiance(&self) -> Vec3 {
        self.mean
    }

    /// A point on the triangle for `u`, as barycentrics, with its area
    /// pdf relative to uniform (`pdf_A · area`).
    pub fn sample_point(&self, u: Vec2) -> ([f32; 3], f32) {
        let Some(d) = &self.distribution else {
            return (sample_uniform_triangle(u), 1.0);
        };
        let (n, pmf, rest) = d.sample_remapped(u.x);
        let s = sample_uniform_triangle(Vec2::new(rest, u.y));
        let (b1, b2) = Cell::from_index(n, self.cells).point(s[0], s[1], self.cells);
        ([1.0 - b1 - b2, b1, b2], (pmf * (self.cells * self.cells) as f64) as f32)
    }

    /// The area pdf relative to uniform (`pdf_A · area`) with which
    /// [`EmissiveTexture::sample_point`] gives barycentrics `(b1, b2)`.
    pub fn relative_pdf(&self, b1: f32, b2: f32) -> f32 {
        self.distribution.as_ref().map_or(1.0, |d| {
            let n = Cell::containing(b1, b2, self.cells).index(self.cells);
            (d.pmf(n) * (self.cells * self.cells) as f64) as f32
        })
    }
}

/// What a light sample hits: where the shadow ray must reach.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum ShadowTarget {
    /// An exactly known point (point and spot lights).
    Point(Vec3),
    /// A point on a surface, with its error bound (area lights).
    Surface(SurfacePoint),
    /// Infinitely far along `wi` (directional and environment lights).
    Infinite,
}

/// A sampled incident direction towards a light (pbrt `LightLiSample`).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct LightSample {
    /// Unit direction from the reference point towards the light.
    pub wi: Vec3,
    /// Incident radiance along `wi` for area and environment lights; for
    /// delta lights the incident irradiance-like term (I/d², E) to use with
    /// `pdf = 1`.
    pub li: Vec3,
    /// Solid-angle pdf of `wi` (1 for delta lights).
    pub pdf: f32,
    /// True for point, spot and directional lights (no MIS).
    pub is_delta: bool,
    /// Where the shadow ray has to reach unoccluded.
    pub target: ShadowTarget,
}

/// A ray leaving a light (pbrt `SampleLe`), for photon emission. The
/// direction is distributed exactly as the light's emitted power, so every
/// photon of one light carries the same flux, but for the lights whose
/// [`EmissionSample::weight`] corrects it.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct EmissionSample {
    /// Where the photon starts (with its error bound and, for surfaces, the
    /// normal to offset along; zero error for points and far discs).
    pub origin: SurfacePoint,
    /// Unit direction of travel.
    pub dir: Vec3,
    /// True when `origin` lies on a scene surface (an emissive triangle) and
    /// the first ray must be spawned off it.
    pub on_surface: bool,
    /// Per-channel factor of the photon's flux `power / (pmf · N)`: 1 when
    /// the direction is sampled exactly by power in every channel; an
    /// environment map, sampled by luminance, corrects the colour here, and
    /// a textured emissive triangle, sampled uniformly, its radiance.
    pub weight: Vec3,
}

/// glTF KHR_lights_punctual spot attenuation `saturate(cd·scale + offset)²`,
/// written in versines: `cd·scale + offset = (cos θ − cos O)·scale =
/// (vers_outer − vers θ)·scale`, with `vers θ = 1 − cos θ` (see [`versine`]).
/// With the spec's `max(0.001, …)` a cone narrower than ~2.6° never
/// reaches full intensity; [`Light::power`] and the emission sampler
/// integrate exactly this function, clipped band included.
#[inline]
pub fn spot_falloff(vers_theta: f32, vers_outer: f32, falloff_scale: f32) -> f32 {
    let t = ((vers_outer - vers_theta) * falloff_scale).clamp(0.0, 1.0);
    t * t
}

/// `1 − cos θ` between unit vectors `a` and `b` without cancellation:
/// `sin²θ / (1 + cos θ)` near the axis, `1 − cos θ` beyond 90°.
#[inline]
pub fn versine(a: Vec3, b: Vec3) -> f32 {
    let c = a.dot(b);
    if c > 0.0 {
        a.cross(b).length_squared() / (1.0 + c)
    } else {
        1.0 - c
    }
}

/// `1 − cos θ` of an angle, as `2 sin²(θ/2)` (exact at small angles).
#[inline]
fn versine_of_angle(theta: f32) -> f32 {
    let s = (0.5 * theta).sin();
    2.0 * s * s
}

/// The spot's emission profile in `u = vers_outer − vers θ` (the distance
/// inside the outer cone, in `1 − cos θ`): full intensity for `u ≥ w`, `t²`
/// with `t = u / w` below, `w = 1 / falloff_scale`. Returns the solid-angle
/// integral over 2π of the cap and of the band, `(cap, band)`; the band is
/// clipped at the axis (`u ≤ vers_outer`) for narrow cones.
fn spot_profile(vers_outer: f32, falloff_scale: f32) -> (f64, f64) {
    let (vo, w) = (vers_outer as f64, 1.0 / falloff_scale as f64);
    let cap = (vo - w).max(0.0);
    let u_max = vo.min(w);
    // ∫₀^u_max (u/w)² du = u_max³ / (3 w²).
    let band = u_max * u_max * u_max / (3.0 * w * w);
    (cap, band)
}

impl Light {
    /// A spot light from glTF's half-angles.
    pub fn spot(position: Vec3, direction: Vec3, intensity: Vec3, inner_cone: f32, outer_cone: f32) -> Self {
        let vers_outer = versine_of_angle(outer_cone);
        let vers_inner = versine_of_angle(inner_cone);
        Light::Spot {
            position,
            direction: direction.normalize(),
            intensity,
            vers_outer,
            falloff_scale: 1.0 / (vers_outer - vers_inner).max(0.001),
        }
    }

    /// An emissive triangle light of uniform radiance.
    pub fn area(triangle: u32, vertices: [Vec3; 3], radiance: Vec3) -> Self {
        let c = (vertices[1] - vertices[0]).cross(vertices[2] - vertices[0]);
        let area = 0.5 * c.as_dvec3().length() as f32;
        Light::Area {
            triangle,
            vertices,
            normal: c.normalize_or_zero(),
            area,
            radiance,
            texture: None,
        }
    }

    /// An emissive triangle light whose radiance follows `texture`.
    pub fn textured_area(triangle: u32, vertices: [Vec3; 3], texture: EmissiveTexture) -> Self {
        let mut light = Light::area(triangle, vertices, texture.mean_radiance());
        if let Light::Area { texture: t, .. } = &mut light {
            *t = Some(Arc::new(texture));
        }
        light
    }

    /// True for lights that are points or directions (no area).
    pub fn is_delta(&self) -> bool {
        matches!(
            self,
            Light::Point { .. } | Light::Spot { .. } | Light::Directional { .. }
        )
    }

    /// A short name of the light's kind.
    pub fn kind_name(&self) -> &'static str {
        match self {
            Light::Point { .. } => "point",
            Light::Spot { .. } => "spot",
            Light::Directional { .. } => "directional",
            Light::Area { .. } => "emissive triangle",
            Light::Environment { .. } => "environment",
        }
    }

    /// Emitted power (W) per channel. Directional and environment lights
    /// have no finite power; theirs is what crosses a disc (or sphere) of
    /// the scene's bounding radius `scene_radius`, the part that can
    /// reach the scene.
    pub fn power(&self, scene_radius: f32) -> Vec3 {
        match *self {
            Light::Point { intensity, .. } => intensity * 4.0 * PI,
            Light::Spot {
                intensity,
                vers_outer,
                falloff_scale,
                ..
            } => {
                // ∫ falloff dω = 2π (cap + band) (see `spot_profile`).
                let (cap, band) = spot_profile(vers_outer, falloff_scale);
                intensity * (2.0 * std::f64::consts::PI * (cap + band)) as f32
            }
            Light::Directional { irradiance, .. } => irradiance * PI * scene_radius * scene_radius,
            Light::Area { area, radiance, .. } => radiance * PI * area,
            Light::Environment { radiance, ref map } => {
                let integral = map.as_ref().map_or(radiance * 4.0 * PI, |m| m.integral());
                integral * PI * scene_radius * scene_radius
            }
        }
    }

    /// Samples incident light at point `p` (pbrt `SampleLi`); `None` when
    /// this light cannot reach `p` or the sample carries nothing.
    pub fn sample_li(&self, p: Vec3, u: Vec2) -> Option<LightSample> {
        match *self {
            Light::Point { position, intensity } => {
                let d = position - p;
                let d2 = d.length_squared();
                (d2 > 0.0).then(|| LightSample {
                    wi: d / d2.sqrt(),
                    li: intensity / d2,
                    pdf: 1.0,
                    is_delta: true,
                    target: ShadowTarget::Point(position),
                })
            }
            Light::Spot {
                position,
                direction,
                intensity,
                vers_outer,
                falloff_scale,
            } => {
                let d = position - p;
                let d2 = d.length_squared();
                if d2 <= 0.0 {
                    return None;
                }
                let wi = d / d2.sqrt();
                let f = spot_falloff(versine(-wi, direction), vers_outer, falloff_scale);
                (f > 0.0).then(|| LightSample {
                    wi,
                    li: intensity * (f / d2),
                    pdf: 1.0,
                    is_delta: true,
                    target: ShadowTarget::Point(position),
                })
            }
            Light::Directional { direction, irradiance } => Some(LightSample {
                wi: -direction,
                li: irradiance,
                pdf: 1.0,
                is_delta: true,
                target: ShadowTarget::Infinite,
            }),
            Light::Area {
                vertices,
                normal,
                area,
                radiance,
                ref texture,
                ..
            } => {
                let spherical = texture.is_none().then(|| by_solid_angle(vertices, normal, p)).flatten();
                let (b, relative) = match &spherical {
                    Some(t) => (t.sample(u), None),
                    None => sample_area_point(texture.as_deref(), u),
                };
                let (a, c, e) = (vertices[0] * b[0], vertices[1] * b[1], vertices[2] * b[2]);
                let y = a + c + e;
                let y_err = (a.abs() + c.abs() + e.abs()) * gamma(6);
                let d = y - p;
                let d2 = d.length_squared();
                if d2 <= 0.0 || area <= 0.0 {
                    return None;
                }
                let wi = d / d2.sqrt();
                let cos_l = -wi.dot(normal);
                if cos_l <= 0.0 {
                    return None; // p is behind the emitting face
                }
                let pdf = match (&spherical, relative) {
                    (Some(t), _) => (1.0 / t.area) as f32,
                    (None, None) => d2 / (cos_l * area),
                    (None, Some(r)) => d2 * r / (cos_l * area),
                };
                Some(LightSample {
                    wi,
                    li: texture.as_ref().map_or(radiance, |t| t.radiance(b)),
                    pdf,
                    is_delta: false,
                    target: ShadowTarget::Surface(SurfacePoint {
                        p: y,
                        p_error: y_err,
                        n: normal,
                    }),
                })
            }
            Light::Environment { radiance, ref map } => {
                let (wi, li, pdf) = match map {
                    Some(m) => m.sample(u)?,
                    None => (sample_uniform_sphere(u), radiance, UNIFORM_SPHERE_PDF),
                };
                Some(LightSample {
                    wi,
                    li,
                    pdf,
                    is_delta: false,
                    target: ShadowTarget::Infinite,
                })
            }
        }
    }

    /// Samples a photon's origin and direction in proportion to emitted power
    /// (`u1` position, `u2` direction). Directional and environment light
    /// enters through a disc of the scene's bounding radius, placed outside
    /// `bounds` and facing along the light.
    pub fn sample_le(&self, u1: Vec2, u2: Vec2, bounds: &Bounds3) -> Option<EmissionSample> {
        let at = |p: Vec3, dir: Vec3| EmissionSample {
            origin: SurfacePoint::exact(p, dir),
            dir,
            on_surface: false,
            weight: Vec3::ONE,
        };
        match *self {
            Light::Point { position, .. } => Some(at(position, sample_uniform_sphere(u2))),
            Light::Spot {
                position,
                direction,
                vers_outer,
                falloff_scale,
                ..
            } => {
                // Invert the CDF of the glTF falloff in u = vers_outer − vers θ:
                // a full-intensity cap (u ≥ w) and a band where intensity is
                // (u/w)², clipped at the axis for narrow cones (`spot_profile`).
                let (cap, band) = spot_profile(vers_outer, falloff_scale);
                let (vo, w) = (vers_outer as f64, 1.0 / falloff_scale as f64);
                let x = u2.x as f64 * (cap + band);
                let vers = if x < cap {
                    x // uniform in vers θ over the cap [0, vo − w]
                } else {
                    // pdf of u ∝ u² on [0, u_max] → u = u_max · v^(1/3).
                    let v = ((x - cap) / band).clamp(0.0, 1.0);
                    vo - vo.min(w) * v.cbrt()
                };
                let vers = vers.clamp(0.0, 2.0);
                let cos_theta = (1.0 - vers) as f32;
                // sin θ = √(vers · (2 − vers)): no cancellation near the axis.
                let sin_theta = (vers * (2.0 - vers)).max(0.0).sqrt() as f32;
                let phi = 2.0 * PI * u2.y;
                let local = Vec3::new(phi.cos() * sin_theta, phi.sin() * sin_theta, cos_theta);
                Some(at(position, Frame::from_z(direction).to_world(local)))
            }
            Light::Directional { direction, .. } => Some(disc_origin(direction, u1, bounds)),
            Light::Environment { map: None, .. } => {
                // Incoming direction uniform on the sphere, through a disc.
                let dir = -sample_uniform_sphere(u2);
                Some(disc_origin(dir, u1, bounds))
            }
            Light::Environment { map: Some(ref m), .. } => {
                // Incoming direction by the map's distribution; the flux of
                // a photon from ω is L(ω) · πR² / (pdf(ω) · N), which is the
                // equal share power / N times L(ω) / (pdf(ω) · ∫L dω).
                let (from, l, pdf) = m.sample(u2)?;
                let integral = m.integral();
                let share = |c: f32, i: f32| if i > 0.0 { c / (pdf * i) } else { 0.0 };
                let mut e = disc_origin(-from, u1, bounds);
                e.weight = Vec3::new(share(l.x, integral.x), share(l.y, integral.y), share(l.z, integral.z));
                Some(e)
            }
            Light::Area {
                vertices,
                normal,
                area,
                radiance,
                ref texture,
                ..
            } => {
                if area <= 0.0 {
                    return None;
                }
                let (b, weight) = match texture {
                    None => (sample_uniform_triangle(u1), Vec3::ONE),
                    Some(t) => {
                        // A photon from y carries π L(y) / (pdf_A(y) · N · pmf):
                        // the power share π · area · mean / (N · pmf) times
                        // L(y) / (mean · relative pdf), so the flux leaving is
                        // π ∫ L dA exactly, however the mean was estimated.
                        let (b, relative) = t.sample_point(u1);
                        let l = t.radiance(b);
                        let share = |l: f32, mean: f32| if mean > 0.0 { l / (mean * relative) } else { 0.0 };
                        let weight = Vec3::new(share(l.x, radiance.x), share(l.y, radiance.y), share(l.z, radiance.z));
                        (b, weight)
                    }
                };
                let (a, c, e) = (vertices[0] * b[0], vertices[1] * b[1], vertices[2] * b[2]);
                let dir = Frame::from_z(normal).to_world(sample_cosine_hemisphere(u2));
                Some(EmissionSample {
                    origin: SurfacePoint {
                        p: a + c + e,
                        p_error: (a.abs() + c.abs() + e.abs()) * gamma(6),
                        n: normal,
                    },
                    dir,
                    on_surface: true,
                    weight,
                })
            }
        }
    }

    /// Solid-angle pdf with which [`Light::sample_li`] at `p` would give the
    /// point `y` on this light (area lights) or direction `wi` (environment).
    pub fn pdf_li(&self, p: Vec3, y: Vec3, wi: Vec3) -> f32 {
        match *self {
            Light::Area {
                vertices,
                normal,
                area,
                ref texture,
                ..
            } => {
                let d2 = (y - p).length_squared();
                let cos_l = -wi.dot(normal);
                if cos_l <= 0.0 || area <= 0.0 {
                    return 0.0;
                }
                match texture {
                    None => by_solid_angle(vertices, normal, p).map_or(d2 / (cos_l * area), |t| (1.0 / t.area) as f32),
                    Some(t) => {
                        let [_, b1, b2] = barycentrics(vertices, y);
                        d2 * t.relative_pdf(b1, b2) / (cos_l * area)
                    }
                }
            }
            Light::Environment { map: None, .. } => UNIFORM_SPHERE_PDF,
            Light::Environment { map: Some(ref m), .. } => m.pdf(wi),
            _ => 0.0,
        }
    }
}

/// Solid angles (sr) within which an untextured emissive triangle is
/// sampled uniformly in the solid angle it subtends (pbrt-v4's bounds): a
/// light sample's weight `Le cos θ_x / pdf` is then at most `Le · Ω`,
/// where area sampling's `Le cos θ_x cos θ_y A / d²` grows without bound
/// for a point beside the triangle (a wall beside an emitting one: its
/// variance is infinite, and the photon furnace's direct light drew
/// 15× fireflies at its edges). Below the range the arcs are lost to
/// rounding, above it (close to a hemisphere) the sampling is unstable;
/// area sampling takes both.
const SOLID_ANGLE_SAMPLING: std::ops::RangeInclusive<f64> = 3e-4..=6.22;

/// Triangle `v` (emitting towards `normal`) seen from `p`, when it is
/// sampled by solid angle there. A point behind the face is never lit
/// (its light sample is dropped), so its spherical triangle is not built.
fn by_solid_angle(v: [Vec3; 3], normal: Vec3, p: Vec3) -> Option<SphericalTriangle> {
    if normal.dot(p - v[0]) <= 0.0 {
        return None;
    }
    SphericalTriangle::new(v, p).filter(|t| SOLID_ANGLE_SAMPLING.contains(&t.area))
}

/// A point on an emissive triangle for `u` — uniform in area, or by its
/// texture's luminance — as barycentrics, with its area pdf relative to
/// the uniform one where it has a texture.
fn sample_area_point(texture: Option<&EmissiveTexture>, u: Vec2) -> ([f32; 3], Option<f32>) {
    match texture {
        None => (sample_uniform_triangle(u), None),
        Some(t) => {
            let (b, relative) = t.sample_point(u);
            (b, Some(relative))
        }
    }
}

/// Barycentrics of the point `y` in the plane of triangle `v` (a third
/// each for a degenerate triangle).
pub(crate) fn barycentrics(v: [Vec3; 3], y: Vec3) -> [f32; 3] {
    let n = (v[1] - v[0]).cross(v[2] - v[0]);
    let d = n.length_squared();
    if d <= 0.0 {
        return [1.0 / 3.0; 3];
    }
    let b1 = (y - v[0]).cross(v[2] - v[0]).dot(n) / d;
    let b2 = (v[1] - v[0]).cross(y - v[0]).dot(n) / d;
    [1.0 - b1 - b2, b1, b2]
}

/// A photon origin on the disc of the bounding sphere facing `dir`, one
/// radius behind the centre, travelling along `dir`.
fn disc_origin(dir: Vec3, u: Vec2, bounds: &Bounds3) -> EmissionSample {
    let r = bounds.bounding_radius().max(1e-30);
    let frame = Frame::from_z(dir);
    let d = sample_uniform_disk_concentric(u) * r;
    // Start a little beyond the sphere so no geometry lies behind the disc.
    let p = bounds.center() - dir * (r * 1.01) + frame.x * d.x + frame.y * d.y;
    EmissionSample {
        origin: SurfacePoint::exact(p, dir),
        dir,
        on_surface: false,
        weight: Vec3::ONE,
    }
}

/// Chooses a light in proportion to its power (luminance), as pbrt's
/// `PowerLightSampler`: bright emitters get the shadow rays.
#[derive(Clone, Debug, Default)]
pub struct LightSampler {
    distribution: Option<Distribution1d>,
}

impl LightSampler {
    /// A sampler over `lights` for a scene of bounding radius `scene_radius`.
    pub fn new(lights: &[Light], scene_radius: f32) -> Self {
        Self {
            distribution: Distribution1d::new(lights.iter().map(|l| luminance(l.power(scene_radius)).max(0.0) as f64)),
        }
    }

    /// A light index and its probability; `None` without lights of power.
    #[inline]
    pub fn sample(&self, u: f32) -> Option<(usize, f32)> {
        self.distribution.as_ref().map(|d| {
            let (i, p) = d.sample(u);
            (i, p as f32)
        })
    }

    /// Probability of choosing light `i`.
    #[inline]
    pub fn pmf(&self, i: usize) -> f32 {
        self.distribution.as_ref().map_or(0.0, |d| d.pmf(i) as f32)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// `(inner, outer)` half-angles the spot tests cover: an ordinary cone,
    /// and the narrow ones of the bias issue — (8, 10) mrad, where the
    /// spec's `max(0.001, …)` clips the band so the falloff never reaches 1,
    /// a hair-thin band at 0.12 rad, and a hard-edged cap-free band (0, π/4).
    const SPOT_CONES: [(f32, f32); 4] = [
        (0.2, 0.5),
        (0.008, 0.010),
        (0.11988, 0.12),
        (0.0, std::f32::consts::FRAC_PI_4),
    ];

    /// The intensity direct light sees (`sample_li` at unit distance)
    /// integrated over the sphere, in f64, by the midpoint rule in θ.
    fn integrated_intensity(l: &Light, outer: f32) -> f64 {
        let n = 400_000;
        let theta_max = (outer as f64 * 1.02).min(std::f64::consts::PI);
        let dt = theta_max / n as f64;
        let mut acc = 0.0f64;
        for i in 0..n {
            let t = (i as f64 + 0.5) * dt;
            let p = Vec3::new(t.sin() as f32, t.cos() as f32, 0.0);
            let li = l.sample_li(p, Vec2::ZERO).map_or(0.0, |s| s.li.x as f64);
            acc += li * t.sin() * dt;
        }
        2.0 * std::f64::consts::PI * acc
    }

    /// issue 12 (narrow spot power): the power photons carry and the light
    /// sampler weighs by equals the intensity that direct light integrates,
    /// within 0.1 %, for narrow cones too.
    #[test]
    fn narrow_spot_power_matches_integrated_falloff() {
        for (inner, outer) in SPOT_CONES {
            let l = Light::spot(Vec3::ZERO, Vec3::Y, Vec3::ONE, inner, outer);
            let numeric = integrated_intensity(&l, outer);
            let power = l.power(1.0).x as f64;
            assert!(
                (power - numeric).abs() < 1e-3 * numeric,
                "({inner}, {outer}): power {power} vs integrated {numeric}"
            );
        }
    }

    /// Spot photons follow the falloff: the histogram of `1 − cos θ` matches
    /// the intensity profile (χ² bound on 20 bins), narrow cones included.
    #[test]
    fn spot_emission_follows_the_falloff() {
        for (inner, outer) in [(0.15, 0.4)].into_iter().chain(SPOT_CONES) {
            let l = Light::spot(Vec3::ZERO, Vec3::Y, Vec3::ONE, inner, outer);
            let Light::Spot {
                vers_outer,
                falloff_scale,
                ..
            } = l
            else {
                unreachable!()
            };
            let b = Bounds3::from_points([Vec3::splat(-1.0), Vec3::ONE]);
            let (bins, n) = (20usize, 100_000usize);
            let mut hist = vec![0.0f64; bins];
            let mut r = sl_geometry::sampling::RandomStream::keyed(1, 2, 3);
            for _ in 0..n {
                let e = l.sample_le(r.uniform2(), r.uniform2(), &b).unwrap();
                let v = versine(e.dir, Vec3::Y);
                assert!(v <= vers_outer * (1.0 + 1e-4), "({inner}, {outer}): {v} > {vers_outer}");
                let k = ((v / vers_outer) * bins as f32).clamp(0.0, bins as f32 - 1.0) as usize;
                hist[k] += 1.0;
            }
            let mut expect = vec![0.0f64; bins];
            let sub = 200;
            for (k, e) in expect.iter_mut().enumerate() {
                for j in 0..sub {
                    let v = vers_outer * (k as f32 + (j as f32 + 0.5) / sub as f32) / bins as f32;
                    *e += spot_falloff(v, vers_outer, falloff_scale) as f64;
                }
            }
            let total: f64 = expect.iter().sum();
            let mut chi2 = 0.0;
            for k in 0..bins {
                let e = expect[k] / total * n as f64;
                if e > 5.0 {
                    chi2 += (hist[k] - e).powi(2) / e;
                }
            }
            assert!(chi2 < 50.0, "({inner}, {outer}): χ² = {chi2}");
        }
    }

    #[test]
    fn spot_falloff_follows_gltf() {
        let l = Light::spot(Vec3::ZERO, Vec3::Y, Vec3::splat(10.0), 0.1, 0.3);
        let at = |angle: f32| {
            let p = Vec3::new(angle.sin(), angle.cos(), 0.0) * 2.0;
            l.sample_li(p, Vec2::ZERO).map_or(0.0, |s| s.li.x * 4.0)
        };
        assert!((at(0.0) - 10.0).abs() < 1e-4);
        assert!((at(0.099) - 10.0).abs() < 1e-4);
        assert_eq!(at(0.31), 0.0);
        let mid = at(0.2);
        let t = (0.2f32.cos() - 0.3f32.cos()) / (0.1f32.cos() - 0.3f32.cos());
        assert!((mid - 10.0 * t * t).abs() < 1e-3);
    }

    #[test]
    fn area_light_only_lights_its_front() {
        let l = Light::area(0, [Vec3::ZERO, Vec3::X, Vec3::Y], Vec3::ONE);
        assert!(l.sample_li(Vec3::new(0.2, 0.2, 1.0), Vec2::splat(0.3)).is_some());
        assert!(l.sample_li(Vec3::new(0.2, 0.2, -1.0), Vec2::splat(0.3)).is_none());
        assert!((l.power(1.0).x - 0.5 * PI).abs() < 1e-6);
        // pdf_li agrees with sample_li.
        let p = Vec3::new(0.1, 0.3, 0.7);
        let s = l.sample_li(p, Vec2::new(0.4, 0.1)).unwrap();
        let ShadowTarget::Surface(y) = s.target else { panic!() };
        assert!((l.pdf_li(p, y.p, s.wi) - s.pdf).abs() < 1e-4 * s.pdf);
    }

    /// Lambert's irradiance from a uniform emitter `v` of radiance 1 at `p`
    /// for a receiver facing `n`, wholly above its plane: `n · Φ`, the
    /// vector irradiance `Φ = ½ Σ θᵢ ĝᵢ` over the edges (θᵢ the angle the
    /// edge subtends, ĝᵢ the unit normal of its plane through `p`).
    fn lambert_irradiance(v: [Vec3; 3], p: Vec3, n: Vec3) -> f64 {
        let u = v.map(|x| (x - p).as_dvec3().normalize());
        let phi: DVec3 = (0..3)
            .map(|i| {
                let (a, b) = (u[i], u[(i + 1) % 3]);
                a.cross(b).normalize() * a.cross(b).length().atan2(a.dot(b))
            })
            .sum::<DVec3>()
            * 0.5;
        n.as_dvec3().dot(phi).abs()
    }

    /// An untextured emitter is sampled by the solid angle it subtends
    /// where that is in range: the sample's pdf is `pdf_li`'s, the
    /// estimate of the irradiance matches Lambert's formula at points
    /// above, beside and far from the triangle (the far one sampled by
    /// area), directions are uniform in solid angle (the four midpoint
    /// sub-triangles draw their share of the angle), and beside an edge a
    /// sample's weight stays below `Le · Ω` where area sampling's runs
    /// thousands of times the irradiance.
    #[test]
    fn solid_angle_sampling_is_unbiased_uniform_and_bounded() {
        let v = [Vec3::ZERO, Vec3::X, Vec3::Y];
        let l = Light::area(0, v, Vec3::ONE);
        let Light::Area { normal: l_normal, .. } = l else {
            unreachable!("an area light")
        };
        let area_only = |p: Vec3, u: Vec2| {
            let [b0, b1, b2] = sample_uniform_triangle(u);
            let y = v[0] * b0 + v[1] * b1 + v[2] * b2;
            let d = y - p;
            (d.normalize(), d.length_squared() / (d.normalize().z.abs() * 0.5))
        };
        let cases = [
            (Vec3::new(0.2, 0.2, 1.0), true),
            (Vec3::new(1.1, 0.4, 0.02), true), // beside the hypotenuse, just above the plane
            (Vec3::new(0.3, 0.3, 0.05), true), // close above
            (Vec3::new(30.0, 20.0, 40.0), false), // far: ~2e-4 sr, by area
        ];
        for (p, spherical) in cases {
            let t = SphericalTriangle::new(v, p).unwrap();
            assert_eq!(by_solid_angle(v, l_normal, p).is_some(), spherical, "{p}");
            let n = Vec3::NEG_Z; // the receiver faces the triangle, wholly above its plane
            let exact = lambert_irradiance(v, p, n);
            let mut r = sl_geometry::sampling::RandomStream::keyed(5, 1, 2);
            let (count, mut sum, mut max, mut area_max) = (200_000, 0.0f64, 0.0f64, 0.0f64);
            let mut quarters = [0u32; 4];
            for _ in 0..count {
                let u = r.uniform2();
                let s = l.sample_li(p, u).expect("p is in front");
                let ShadowTarget::Surface(y) = s.target else { panic!() };
                assert!((l.pdf_li(p, y.p, s.wi) - s.pdf).abs() <= 1e-4 * s.pdf, "{p}");
                let e = (n.dot(s.wi).max(0.0) / s.pdf) as f64;
                (sum, max) = (sum + e, max.max(e));
                let (w, pdf) = area_only(p, u);
                area_max = area_max.max((n.dot(w).max(0.0) / pdf) as f64);
                // Which midpoint sub-triangle the point lies in.
                let [_, b1, b2] = barycentrics(v, y.p);
                let q = if b1 > 0.5 {
                    1
                } else if b2 > 0.5 {
                    2
                } else if b1 + b2 < 0.5 {
                    0
                } else {
                    3
                };
                quarters[q] += 1;
            }
            let mean = sum / count as f64;
            assert!((mean - exact).abs() < 0.01 * exact, "{p}: {mean} vs Lambert {exact}");
            if spherical {
                let [a, b, c] = v;
                let (ab, bc, ca) = ((a + b) * 0.5, (b + c) * 0.5, (c + a) * 0.5);
                let subs = [[a, ab, ca], [ab, b, bc], [ca, bc, c], [ab, bc, ca]];
                for (k, sub) in subs.iter().enumerate() {
                    let share = SphericalTriangle::new(*sub, p).unwrap().area / t.area;
                    let drawn = quarters[k] as f64 / count as f64;
                    let sigma = (share * (1.0 - share) / count as f64).sqrt();
                    assert!(
                        (drawn - share).abs() < 5.0 * sigma,
                        "{p}: sub-triangle {k} {drawn} vs {share}"
                    );
                }
                assert!(max <= t.area * (1.0 + 1e-5), "{p}: weight {max} above Ω = {}", t.area);
            }
            eprintln!(
                "{p}: Ω {:.3e}, mean {mean:.5} vs {exact:.5}, largest weight {max:.3} (by area {area_max:.3})",
                t.area
            );
        }
        // Close to the triangle, area sampling's weights grow as 1/d²:
        // 200 where the irradiance is 3.08 (solid angle: at most Ω = 5.42).
        let p = Vec3::new(0.3, 0.3, 0.05);
        let n = Vec3::NEG_Z;
        let exact = lambert_irradiance(v, p, n);
        let mut r = sl_geometry::sampling::RandomStream::keyed(5, 1, 2);
        let area_max = (0..200_000)
            .map(|_| {
                let (w, pdf) = area_only(p, r.uniform2());
                (n.dot(w).max(0.0) / pdf) as f64
            })
            .fold(0.0, f64::max);
        assert!(area_max > 30.0 * exact, "{area_max} vs {exact}");
    }

    /// A textured emissive triangle: its mean radiance (hence power) by the
    /// 2D midpoint rule matches a fine 1D integral of the texture's
    /// bilinear ramp along u, light samples carry the texture's radiance at
    /// their point, and photon weights L(y)/mean average to 1 in every
    /// channel (so photons carry π ∫ L dA in all).
    #[test]
    fn textured_area_light_follows_its_texture() {
        let texels = vec![Vec3::new(2.0, 0.0, 1.0), Vec3::new(0.0, 1.0, 1.0)];
        let texture = Arc::new(Texture::new(2, 1, texels));
        let scale = Vec3::new(3.0, 2.0, 1.0);
        let emissive = EmissiveTexture::new(texture.clone(), [Vec2::ZERO, Vec2::X, Vec2::Y], scale);
        // Over the triangle u has density 2(1 − u) and the texture depends
        // on u only.
        let n = 200_000;
        let mut exact = glam::DVec3::ZERO;
        for i in 0..n {
            let u = (i as f64 + 0.5) / n as f64;
            exact += texture.eval(Vec2::new(u as f32, 0.5)).as_dvec3() * (2.0 * (1.0 - u) / n as f64);
        }
        let exact = exact.as_vec3() * scale;
        let l = Light::textured_area(0, [Vec3::ZERO, Vec3::X, Vec3::Y], emissive);
        let power = l.power(1.0);
        let expect = exact * 0.5 * PI;
        assert!(
            (power - expect).abs().max_element() < 1e-3 * expect.max_element(),
            "{power} vs {expect}"
        );
        let p = Vec3::new(0.2, 0.3, 1.0);
        let mut r = sl_geometry::sampling::RandomStream::keyed(5, 6, 7);
        for _ in 0..100 {
            let s = l.sample_li(p, r.uniform2()).unwrap();
            let ShadowTarget::Surface(y) = s.target else { panic!() };
            let at = scale * texture.eval(Vec2::new(y.p.x, y.p.y));
            assert!((s.li - at).abs().max_element() < 1e-5, "{} vs {at}", s.li);
        }
        let b = Bounds3::from_points([Vec3::splat(-1.0), Vec3::ONE]);
        let (m, mut sum, mut sum2) = (100_000, glam::DVec3::ZERO, glam::DVec3::ZERO);
        for _ in 0..m {
            let w = l.sample_le(r.uniform2(), r.uniform2(), &b).unwrap().weight.as_dvec3();
            sum += w;
            sum2 += w * w;
        }
        let mean = sum / m as f64;
        let sigma = ((sum2 / m as f64 - mean * mean) / m as f64).powf(0.5);
        for c in 0..3 {
            assert!(
                (mean[c] - 1.0).abs() < 4.0 * sigma[c] + 1e-3,
                "channel {c}: mean weight {mean} ± {sigma}"
            );
        }
    }

    /// Every number in `0..k²` of grids of 1, 2, 5 and 64 per edge names
    /// a cell of the grid whose number it is (so the `k²` cells are
    /// numbered once each), found again from its centroid and from
    /// points near its corners.
    #[test]
    fn cells_are_numbered_once_and_found_from_their_points() {
        for k in [1u32, 2, 5, 64] {
            for n in 0..(k * k) as usize {
                // A number maps to a cell of the grid that maps back to it:
                // no two numbers share a cell.
                let cell = Cell::from_index(n, k);
                assert!(
                    cell.i + cell.j < k && (cell.upright || cell.i + cell.j + 1 < k),
                    "k = {k}, {cell:?}"
                );
                assert_eq!(cell.index(k), n, "k = {k}");
                for (s1, s2) in [(1.0 / 3.0, 1.0 / 3.0), (0.01, 0.01), (0.98, 0.01), (0.01, 0.98)] {
                    let (b1, b2) = cell.point(s1, s2, k);
                    assert_eq!(Cell::containing(b1, b2, k), cell, "k = {k}, n = {n}, ({s1}, {s2})");
                }
            }
        }
    }

    /// A hot spot: an 8 × 8 nearest-filtered texture, dim (0.1) but for one
    /// texel of 100, on the triangle (0, 0), (1, 0), (0, 1) of uv.
    fn hot_spot() -> EmissiveTexture {
        let mut texels = vec![Vec3::splat(0.1); 64];
        texels[2 * 8 + 2] = Vec3::new(100.0, 80.0, 60.0);
        let texture = Texture::new(8, 8, texels).with_filter(crate::texture::Filter::Nearest);
        EmissiveTexture::new(Arc::new(texture), [Vec2::ZERO, Vec2::X, Vec2::Y], Vec3::ONE)
    }

    /// χ² of the luminance sampler against its pdf: bins are the cells of
    /// a grid twice as fine as the sampler's (so its pdf is constant on
    /// each and the expected count exact), 200 000 samples; the pdf
    /// integrates to 1; the hot texel gets most samples; the defensive
    /// share keeps every cell's pdf at least a tenth of uniform.
    #[test]
    fn luminance_sampling_matches_its_pdf() {
        let t = hot_spot();
        let k = 2 * t.cells;
        let bins = (k * k) as usize;
        let bin_pdf: Vec<f64> = (0..bins)
            .map(|n| {
                let (b1, b2) = Cell::from_index(n, k).point(1.0 / 3.0, 1.0 / 3.0, k);
                t.relative_pdf(b1, b2) as f64
            })
            .collect();
        let integral = bin_pdf.iter().sum::<f64>() / bins as f64;
        assert!((integral - 1.0).abs() < 1e-5, "∫ pdf = {integral}");
        let least = bin_pdf.iter().cloned().fold(f64::INFINITY, f64::min);
        assert!(least >= DEFENSIVE_SHARE * (1.0 - 1e-5), "least pdf {least}");
        let n = 200_000;
        let mut observed = vec![0.0f64; bins];
        let mut r = sl_geometry::sampling::RandomStream::keyed(8, 9, 10);
        let mut hot = 0usize;
        for _ in 0..n {
            let (b, relative) = t.sample_point(r.uniform2());
            assert!(b.iter().all(|&x| (-1e-6..=1.0 + 1e-6).contains(&x)), "{b:?}");
            assert_eq!(relative, t.relative_pdf(b[1], b[2]), "{b:?}");
            observed[Cell::containing(b[1], b[2], k).index(k)] += 1.0;
            // The hot texel covers u, v ∈ [2/8, 3/8).
            hot += usize::from((0.25..0.375).contains(&b[1]) && (0.25..0.375).contains(&b[2]));
        }
        let expected: Vec<f64> = bin_pdf.iter().map(|p| p * n as f64 / bins as f64).collect();
        let chi2 = sl_testkit::chi2::chi2_test(&observed, &expected);
        assert!(chi2.is_ok(), "{chi2:?}");
        // 1/32 of the area and ≈ 96 % of the luminance: under uniform
        // sampling 3 % of the samples; here the sampler's cells (12 per
        // edge) cut through the texel's edges, so some land beside it.
        assert!(hot as f64 > 0.5 * n as f64, "{hot} of {n} samples on the hot texel");
    }

    /// With the hot spot on a triangle facing down, light samples' pdf is
    /// what `pdf_li` says for their point (MIS reads the latter; points
    /// within rounding of a cell's edge may find the neighbour, at most
    /// 1 in 10 000), and the irradiance estimate at a point under it has
    /// the same mean as with uniform sampling (within 4σ) at a variance at
    /// least 20× lower.
    #[test]
    fn luminance_sampling_lowers_the_variance_of_direct_light() {
        let v = [
            Vec3::new(0.0, 1.0, 0.0),
            Vec3::new(1.0, 1.0, 0.0),
            Vec3::new(0.0, 1.0, 1.0),
        ];
        let luminance_sampled = Light::textured_area(0, v, hot_spot());
        let Light::Area { texture: Some(t), .. } = &luminance_sampled else {
            unreachable!()
        };
        let mut uniform = luminance_sampled.clone();
        if let Light::Area { texture, .. } = &mut uniform {
            *texture = Some(Arc::new(t.as_ref().clone().sampled_uniformly()));
        }
        assert_eq!(luminance_sampled.power(1.0), uniform.power(1.0));
        let p = Vec3::new(0.4, 0.2, 0.3);
        let estimate = |l: &Light, seed: u64| {
            let (n, mut sum, mut sum2, mut mismatches) = (100_000, 0.0f64, 0.0f64, 0);
            let mut r = sl_geometry::sampling::RandomStream::keyed(seed, 1, 2);
            for _ in 0..n {
                let s = l.sample_li(p, r.uniform2()).expect("p is under the light");
                let ShadowTarget::Surface(y) = s.target else { panic!() };
                let pdf = l.pdf_li(p, y.p, s.wi);
                mismatches += usize::from((pdf - s.pdf).abs() > 1e-3 * s.pdf);
                let e = (luminance(s.li) * s.wi.y.abs() / s.pdf) as f64;
                sum += e;
                sum2 += e * e;
            }
            assert!(mismatches <= n / 10_000, "{mismatches} samples whose pdf_li differs");
            let mean = sum / n as f64;
            (mean, (sum2 / n as f64 - mean * mean).max(0.0), n as f64)
        };
        let (m_l, var_l, n) = estimate(&luminance_sampled, 3);
        let (m_u, var_u, _) = estimate(&uniform, 4);
        let sigma = ((var_l + var_u) / n).sqrt();
        assert!((m_l - m_u).abs() < 4.0 * sigma, "means {m_l} vs {m_u} ± {sigma}");
        eprintln!(
            "hot spot: irradiance {m_l:.4} vs {m_u:.4} ± {sigma:.4}, variance ratio {:.1}",
            var_u / var_l
        );
        assert!(var_u > 20.0 * var_l, "variance: uniform {var_u}, by luminance {var_l}");
    }

    #[test]
    fn sampler_picks_by_power() {
        let lights = [
            Light::Point {
                position: Vec3::ZERO,
                intensity: Vec3::ONE,
            },
            Light::Point {
                position: Vec3::ZERO,
                intensity: Vec3::splat(3.0),
            },
        ];
        let s = LightSampler::new(&lights, 1.0);
        assert!((s.pmf(0) - 0.25).abs() < 1e-6);
        assert_eq!(s.sample(0.9).unwrap().0, 1);
        assert!(LightSampler::new(&[], 1.0).sample(0.5).is_none());
    }
}
