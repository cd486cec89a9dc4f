//! The stress cases of issue 7, one line each in [`CASES`], with the scenes
//! they render (built in code: tiny, fast, with known answers).

use super::*;
use sl_scene::MaterialKind;

/// Render settings of a case, written as config TOML.
#[derive(Clone, Debug)]
struct Settings {
    max_depth: u32,
    width: u32,
    height: u32,
    spp: u32,
    seed: u64,
    global: u64,
    caustic: u64,
    stratified: u32,
    explicit: u32,
    /// Extra lines of `[photons]`.
    photons: &'static str,
    /// Lines of `[split]` (the method sets `enabled`).
    split: &'static str,
    /// The path tracer's samples per pixel, as a multiple of `spp`.
    path_spp_factor: u32,
}

impl Default for Settings {
    fn default() -> Self {
        Self {
            max_depth: 8,
            width: 24,
            height: 18,
            spp: 4,
            seed: 1,
            global: 20_000,
            caustic: 20_000,
            stratified: 16,
            explicit: 16,
            photons: "",
            split: "",
            path_spp_factor: 16,
        }
    }
}

impl Settings {
    fn toml(&self) -> String {
        format!(
            "seed = {}\n[integrator]\nmax_depth = {}\n[image]\nwidth = {}\nheight = {}\nspp = {}\n\
             [photons]\nglobal = {}\ncaustic = {}\n{}\n[split]\n{}\n[gather]\nstratified = {}\nexplicit = {}\n",
            self.seed,
            self.max_depth,
            self.width,
            self.height,
            self.spp,
            self.global,
            self.caustic,
            self.photons,
            self.split,
            self.stratified,
            self.explicit
        )
    }

    fn seed(&self, seed: u64) -> Self {
        Self { seed, ..self.clone() }
    }

    /// Renders with method `m`. In the rooms the path tracer gets 16× the
    /// samples: it finds the strong secondary light only by chance (the
    /// photon methods' whole point), and its samples cost a small fraction
    /// of theirs, so at equal samples its noise would hide every error the
    /// cases bound.
    fn render(&self, scene: Scene, m: &MethodSpec) -> Result<Film, String> {
        let s = if m.name == "path" {
            Self {
                spp: self.spp * self.path_spp_factor,
                ..self.clone()
            }
        } else {
            self.clone()
        };
        render(scene, m, &s.toml()).map(|o| o.film)
    }
}

// ---------------------------------------------------------------- scenes

/// Room of the scenes below: x ∈ [−2, 2], y ∈ [0, 2.5], z ∈ [−1.5, 1.5].
const ROOM: (Vec3, Vec3) = (Vec3::new(-2.0, 0.0, -1.5), Vec3::new(2.0, 2.5, 1.5));

/// `mesh` with every triangle's winding reversed (front and back swap).
fn inverted(mut mesh: TriangleMesh) -> TriangleMesh {
    for t in &mut mesh.indices {
        t.swap(1, 2);
    }
    mesh
}

/// A box whose faces point outwards (a solid object).
fn box_outward(min: Vec3, max: Vec3, material: u32) -> TriangleMesh {
    inverted(box_inward(min, max, material))
}

fn lambertian(albedo: f32) -> Material {
    Material::lambertian("wall", Vec3::splat(albedo))
}

fn scene(mesh: TriangleMesh, materials: Vec<Material>, lights: Vec<Light>, camera: Camera) -> Scene {
    SceneBuilder {
        mesh,
        materials,
        lights,
        camera: Some(camera),
        ..Default::default()
    }
    .build(4.0 / 3.0)
}

/// The closed room (albedo 0.6) lit only by a spot standing on the floor
/// and aimed at the ceiling (a strong secondary light, as in the paper),
/// every length × `s`, the spot's intensity `power · s²` W/sr (so the
/// image does not depend on `s`); `extra` is added to the room's mesh.
fn spot_room_with(
    s: f32,
    power: f32,
    extra: Option<(TriangleMesh, Material)>,
    room: fn(Vec3, Vec3, u32) -> TriangleMesh,
) -> Scene {
    let mut mesh = room(ROOM.0 * s, ROOM.1 * s, 0);
    let mut materials = vec![lambertian(0.6)];
    if let Some((e, material)) = extra {
        mesh.append(&e);
        materials.push(material);
    }
    scene(
        mesh,
        materials,
        vec![Light::spot(
            Vec3::new(0.5, 0.3, 0.0) * s,
            Vec3::Y,
            Vec3::splat(power * s * s),
            0.2,
            0.3,
        )],
        Camera::look_at(
            Vec3::new(-1.8, 1.2, 1.3) * s,
            Vec3::new(0.5, 1.6, -0.5) * s,
            Vec3::Y,
            1.3,
        ),
    )
}

pub(crate) fn spot_room(s: f32, power: f32) -> Scene {
    spot_room_with(s, power, None, box_inward)
}

/// The spot room with extra triangles of the walls' material.
pub(crate) fn spot_room_plus(extra: TriangleMesh) -> Scene {
    spot_room_with(1.0, 100.0, Some((extra, lambertian(0.6))), box_inward)
}

/// A room whose strong secondary light is a bright patch on the floor,
/// touching the wall x = 2: a spot of cone `cone` rad 0.4 m above the floor
/// aimed down at (1.85, 0, 0), of 10 W whatever its cone (glTF's falloff
/// makes a narrow spot of the same intensity far dimmer). `camera` looks.
fn patch_room(cone: f32, camera: Camera) -> Scene {
    let spot = |intensity: f32| {
        Light::spot(
            Vec3::new(1.85, 0.4, 0.0),
            Vec3::NEG_Y,
            Vec3::splat(intensity),
            cone * 0.8,
            cone,
        )
    };
    let unit = spot(1.0).power(1.0).x;
    scene(
        box_inward(ROOM.0, ROOM.1, 0),
        vec![lambertian(0.6)],
        vec![spot(10.0 / unit)],
        camera,
    )
}

/// Looking at the ceiling and upper walls of the patch room (lit only by
/// the patch, indirectly).
fn patch_overview() -> Camera {
    Camera::look_at(Vec3::new(-1.5, 1.0, 1.2), Vec3::new(1.0, 2.3, -0.5), Vec3::Y, 1.2)
}

/// `Ok` when `film` is black (exactly 0) everywhere.
fn black(film: &Film) -> Result<String, String> {
    let max = film.pixels.iter().map(|p| p.max_element()).fold(0.0f32, f32::max);
    if max == 0.0 {
        Ok("max pixel 0 (exactly black)".into())
    } else {
        Err(format!("max pixel {max:.3e}: light leaked (expected exactly 0)"))
    }
}

/// Mean within `tol` of `expect` (an analytic value).
fn analytic(film: &Film, expect: f64, tol: f64) -> Result<String, String> {
    let m = mean(film);
    within(&format!("mean {m:.4} vs {expect}: rel. error"), rel(m, expect), tol)
}

/// `test` against `clean` rendered with the same method: relMSE within
/// `factor ×` the noise (relMSE between two seeds of `clean`) + `floor`,
/// and the image means within `mean_tol`.
fn like_clean(
    m: &MethodSpec,
    s: &Settings,
    clean: fn() -> Scene,
    test: Scene,
    factor: f64,
    floor: f64,
    mean_tol: f64,
) -> Result<String, String> {
    like_reference(m, (s, clean), (s, test), factor, floor, mean_tol)
}

/// [`like_clean`] with the reference rendered with its own settings.
fn like_reference(
    m: &MethodSpec,
    (rs, clean): (&Settings, fn() -> Scene),
    (s, test): (&Settings, Scene),
    factor: f64,
    floor: f64,
    mean_tol: f64,
) -> Result<String, String> {
    let reference = rs.render(clean(), m)?;
    let other_seed = rs.seed(rs.seed + 1).render(clean(), m)?;
    let film = s.render(test, m)?;
    let noise = sl_render::image_error(&other_seed, &reference).relmse;
    let mean_noise = rel(mean(&other_seed), mean(&reference));
    let e = sl_render::image_error(&film, &reference).relmse;
    all(&[
        within(
            &format!("relMSE vs clean (noise {noise:.2e})"),
            e,
            factor * noise + floor,
        ),
        within(
            &format!("mean rel. error (noise {mean_noise:.1e})"),
            rel(mean(&film), mean(&reference)),
            factor * mean_noise + mean_tol,
        ),
    ])
}

/// A degenerate variant of the spot room renders like the clean room.
fn degenerate(m: &MethodSpec, test: Scene) -> Result<String, String> {
    like_clean(m, &Settings::default(), || spot_room(1.0, 100.0), test, 3.0, 1e-4, 0.03)
}

/// Photon settings for the furnace at albedo `rho`: photon paths average
/// 1/(1−ρ) stored bounces, so emit fewer (about 1.5 M stored).
fn furnace_settings(rho: f32) -> Settings {
    Settings {
        max_depth: 100_000,
        width: 16,
        height: 16,
        spp: 16,
        global: ((1.5e6 * (1.0 - rho as f64)) as u64).max(1),
        caustic: 0,
        stratified: 256,
        // The irradiance is uniform: sparse records serve as well.
        photons: "precompute_every = 16",
        path_spp_factor: 1,
        ..Settings::default()
    }
}

fn furnace_case(m: &MethodSpec, rho: f32, tol: f64) -> Result<String, String> {
    let film = furnace_settings(rho).render(furnace(rho, 1.0), m)?;
    analytic(&film, 1.0 / (1.0 - rho as f64), tol)
}

// ----------------------------------------------------------------- cases

/// The spot room at 1 m, the case whose time bounds the others': its
/// image mean agrees with the path tracer's (a quiet reference rendered
/// once per run, [`baseline_reference`]). At the cases' tiny budgets one
/// render's mean is noisy by a few per cent (20,000 photons: the spot's
/// patch is a few hundred photons, and it lights the whole room), so the
/// method renders [`BASELINE_RENDERS`] times with independent seeds
/// (camera and photons) and their mean is held to the bound, widened by
/// its own noise as by the reference's.
fn baseline(m: &MethodSpec) -> Result<String, String> {
    let (mu, own, _) = mean_of_renders(&Settings::default(), || spot_room(1.0, 100.0), m, BASELINE_RENDERS)?;
    let &(reference, noise) = baseline_reference()?;
    let tol = BASELINE_MEAN_TOL + 2.0 * noise.hypot(own);
    if tol >= 0.05 {
        return Err(format!(
            "too noisy to catch a 5 % bias: bound {:.1} % (own noise {:.1} %, reference's {:.1} %); raise BASELINE_RENDERS",
            100.0 * tol,
            100.0 * own,
            100.0 * noise
        ));
    }
    within(
        &format!(
            "mean of {BASELINE_RENDERS} renders {mu:.4} (noise {:.1} %) vs path-traced {reference:.4} (noise {:.1} %): rel. error",
            100.0 * own,
            100.0 * noise
        ),
        rel(mu, reference),
        tol,
    )
}

/// `scene` rendered `renders` times (even) with independent seeds 1, 2, …
/// (camera and photons): the mean of their image means, its relative noise
/// (from the first and the second half of the renders, pixel by pixel:
/// `sl_testkit::bias::HalvesNoise`), and the renders. A black mean fails.
fn mean_of_renders(
    s: &Settings,
    scene: impl Fn() -> Scene,
    m: &MethodSpec,
    renders: u64,
) -> Result<(f64, f64, Vec<Film>), String> {
    let films = (1..=renders)
        .map(|seed| s.seed(seed).render(scene(), m))
        .collect::<Result<Vec<_>, _>>()?;
    let halves: Vec<Vec<Vec3>> = films
        .chunks(films.len() / 2)
        .map(|c| sl_testkit::bias::mean_image(&c.iter().map(|f| f.pixels.as_slice()).collect::<Vec<_>>()))
        .collect();
    let (w, h) = (films[0].width, films[0].height);
    let own = sl_testkit::bias::HalvesNoise::from_halves(&halves[0], &halves[1], w, h).mean;
    let mu = films.iter().map(mean).sum::<f64>() / films.len() as f64;
    if mu.is_nan() || mu <= 0.0 {
        return Err("black image".into());
    }
    Ok((mu, own, films))
}

/// Independent renders the baseline averages (seeds 1 to this; even, for
/// two halves). 16 brings the photon methods' own noise to about 0.9 %;
/// with 4 it was 1.7 %, and seeds 1–4 alone read traditional final
/// gathering 4.1 % bright where 16 read it 0.04 % off.
const BASELINE_RENDERS: u64 = 16;

/// Every method's image mean in the baseline room agrees with the path
/// tracer's within this (+ 2 × the noise of the comparison, the whole
/// bound kept below 5 %): a 5 % bias fails (issue 12; the photon methods
/// were 7–9 % bright here).
const BASELINE_MEAN_TOL: f64 = 0.025;

/// The baseline room path-traced at 128 × the cases' samples in two
/// halves (seeds 1001, 1002, independent of every case's), once per
/// process: the mean of their image means and its relative noise (from
/// the halves, pixel by pixel: `sl_testkit::bias::HalvesNoise`).
pub(crate) fn baseline_reference() -> Result<&'static (f64, f64), String> {
    static REFERENCE: std::sync::OnceLock<Result<(f64, f64), String>> = std::sync::OnceLock::new();
    REFERENCE
        .get_or_init(|| {
            let path = &stability::METHODS[0];
            let set = Settings {
                path_spp_factor: 128,
                ..Settings::default()
            };
            let a = set.seed(1001).render(spot_room(1.0, 100.0), path)?;
            let b = set.seed(1002).render(spot_room(1.0, 100.0), path)?;
            let noise = sl_testkit::bias::HalvesNoise::from_halves(&a.pixels, &b.pixels, a.width, a.height);
            Ok((0.5 * (mean(&a) + mean(&b)), noise.mean))
        })
        .as_ref()
        .map_err(Clone::clone)
}

/// The room at scale `s` against the room at 1 m, same seeds.
fn at_scale(m: &MethodSpec, s: f32) -> Result<String, String> {
    let set = Settings::default();
    let base = set.render(spot_room(1.0, 100.0), m)?;
    let film = set.render(spot_room(s, 100.0), m)?;
    within("relMSE vs 1 m", sl_render::image_error(&film, &base).relmse, 1e-3)
}

/// ×1e6 light power gives ×1e6 image: the largest pixel deviation from
/// linearity relative to the image mean.
fn linear_in_power(m: &MethodSpec, power: f32) -> Result<String, String> {
    let set = Settings::default();
    let low = set.render(spot_room(1.0, power), m)?;
    let high = set.render(spot_room(1.0, power * 1e6), m)?;
    let mu = mean(&high);
    let dev = low
        .pixels
        .iter()
        .zip(&high.pixels)
        .map(|(a, b)| (*a * 1e6 - *b).abs().max_element() as f64)
        .fold(0.0, f64::max);
    // Photon methods store each photon's flux to FLUX_RELATIVE_ERROR of
    // its largest channel (issue 15's 24-byte photon), and ×1e6 rounds each
    // photon differently: the two images may differ by twice that more.
    let photon = m.overrides.contains(&"integrator.method=\"photon\"");
    let encoding = if photon {
        2.0 * sl_photon::FLUX_RELATIVE_ERROR as f64
    } else {
        0.0
    };
    all(&[
        within("max |1e6·I(P) − I(1e6·P)| / mean", dev / mu, 1e-4 + encoding),
        within("mean ratio rel. error", rel(mu, 1e6 * mean(&low)), 1e-5 + encoding),
    ])
}

/// Every wall a mirror of reflectance 0.9 that also emits 1: radiance
/// Σ 0.9ⁿ = 10 everywhere (paths never end at a diffuse surface: only
/// Russian roulette ends them).
fn mirror_box(m: &MethodSpec) -> Result<String, String> {
    let film = mirror_box_settings().render(mirror_box_scene(), m)?;
    analytic(&film, 10.0, 0.03)
}

#[cfg(test)]
pub(crate) fn mirror_box_settings_toml() -> String {
    mirror_box_settings().toml()
}

fn mirror_box_settings() -> Settings {
    Settings {
        caustic: 2_000,
        global: 2_000,
        ..furnace_settings(0.5)
    }
}

pub(crate) fn mirror_box_scene() -> Scene {
    scene(
        box_inward(Vec3::splat(-1.0), Vec3::splat(1.0), 0),
        vec![
            Material::lambertian("mirror", Vec3::splat(0.9))
                .with_kind(MaterialKind::Mirror)
                .with_emission(Vec3::ONE),
        ],
        Vec::new(),
        Camera::look_at(Vec3::new(0.1, 0.05, 0.2), Vec3::new(0.3, -0.2, -1.0), Vec3::Y, 1.5),
    )
}

/// A furnace (ρ = 0.5, Le = 1) holding a glass cube (ior 1.5): a lossless
/// dielectric keeps the uniform radiance 2 seen from outside, and rays
/// inside it meet total internal reflection.
fn glass_in_furnace(m: &MethodSpec) -> Result<String, String> {
    let mut mesh = box_inward(Vec3::splat(-1.0), Vec3::splat(1.0), 0);
    mesh.append(&box_outward(Vec3::new(-0.4, -0.6, -0.9), Vec3::new(0.5, 0.2, -0.3), 1));
    let s = scene(
        mesh,
        vec![
            lambertian(0.5).with_emission(Vec3::ONE),
            Material::lambertian("glass", Vec3::ONE).with_kind(MaterialKind::Dielectric { ior: 1.5 }),
        ],
        Vec::new(),
        furnace(0.5, 1.0).camera,
    );
    let film = Settings {
        global: 100_000,
        caustic: 100_000,
        ..furnace_settings(0.5)
    }
    .render(s, m)?;
    analytic(&film, 2.0, 0.05)
}

/// The glass cube of ior 1 in the spot room: in front of the camera, out
/// of the spot's beam (a path tracer cannot see a point light through
/// glass at all: that is a caustic).
fn ior_one_cube() -> TriangleMesh {
    box_outward(Vec3::new(-1.3, 0.9, 0.3), Vec3::new(-0.7, 1.7, 0.9), 1)
}

fn with_glass(ior: f32) -> Scene {
    let glass = Material::lambertian("glass", Vec3::ONE).with_kind(MaterialKind::Dielectric { ior });
    spot_room_with(1.0, 100.0, Some((ior_one_cube(), glass)), box_inward)
}

/// Glass of ior 1 bends nothing and reflects nothing: the image is the
/// room's without it. One render of each read the photon methods 3.5 ± 2 %
/// darker (issue 12: noise at these budgets, within 0.5 % at 400k
/// photons), so the image means are those of [`IOR_ONE_RENDERS`]
/// independent renders each, held to 2 % + 2σ of their noise (a bound that
/// must stay below 5 %); the relMSE test compares the first renders.
fn glass_ior_one(m: &MethodSpec) -> Result<String, String> {
    let set = Settings {
        global: 40_000,
        caustic: 100_000,
        ..Settings::default()
    };
    let (clean, clean_noise, clean_films) = mean_of_renders(&set, || spot_room(1.0, 100.0), m, IOR_ONE_RENDERS)?;
    let (test, test_noise, test_films) = mean_of_renders(&set, || with_glass(1.0), m, IOR_ONE_RENDERS)?;
    let tol = 0.02 + 2.0 * clean_noise.hypot(test_noise);
    if tol >= 0.05 {
        return Err(format!(
            "too noisy to catch a 5 % bias: bound {:.1} %; raise IOR_ONE_RENDERS",
            100.0 * tol
        ));
    }
    let noise = sl_render::image_error(&clean_films[1], &clean_films[0]).relmse;
    let e = sl_render::image_error(&test_films[0], &clean_films[0]).relmse;
    all(&[
        within(&format!("relMSE vs clean (noise {noise:.2e})"), e, 3.0 * noise + 2e-3),
        within(
            &format!(
                "mean of {IOR_ONE_RENDERS} renders {test:.4} vs clean {clean:.4} (noise {:.1} %, {:.1} %): rel. error",
                100.0 * test_noise,
                100.0 * clean_noise
            ),
            rel(test, clean),
            tol,
        ),
    ])
}

/// Independent renders each of the ior-1 case's two scenes (even).
const IOR_ONE_RENDERS: u64 = 16;

/// A point light inside a closed one-sided box standing in a dark room:
/// nothing gets out.
fn light_in_closed_box(m: &MethodSpec) -> Result<String, String> {
    black(&Settings::default().render(light_in_closed_box_scene(), m)?)
}

pub(crate) fn light_in_closed_box_scene() -> Scene {
    let mut mesh = box_inward(ROOM.0, ROOM.1, 0);
    mesh.append(&box_outward(Vec3::new(-0.5, 0.0, -0.5), Vec3::new(0.5, 1.0, 0.5), 0));
    scene(
        mesh,
        vec![lambertian(0.8)],
        vec![Light::Point {
            position: Vec3::new(0.0, 0.5, 0.0),
            intensity: Vec3::splat(100.0),
        }],
        Camera::look_at(Vec3::new(-1.8, 1.5, 1.3), Vec3::new(0.0, 0.5, 0.0), Vec3::Y, 1.2),
    )
}

/// The default settings of the cases, as config TOML.
#[cfg(test)]
pub(crate) fn default_settings_toml() -> String {
    Settings::default().toml()
}

/// A room split in two by a one-polygon wall at x = 0: the light on one
/// side, the camera on the other. Photons on the far side of the wall
/// must not leak through it.
fn thin_wall(m: &MethodSpec) -> Result<String, String> {
    let mut mesh = box_inward(ROOM.0, ROOM.1, 0);
    let wall = TriangleMesh::from_triangles(
        vec![
            Vec3::new(0.0, 0.0, -1.5),
            Vec3::new(0.0, 2.5, -1.5),
            Vec3::new(0.0, 2.5, 1.5),
            Vec3::new(0.0, 0.0, 1.5),
        ],
        vec![[0, 1, 2], [0, 2, 3]],
        vec![0, 0],
    );
    mesh.append(&wall);
    let s = scene(
        mesh,
        vec![lambertian(0.8)],
        vec![Light::spot(
            Vec3::new(-0.05, 1.0, 0.0),
            Vec3::NEG_X,
            Vec3::splat(200.0),
            0.5,
            0.6,
        )],
        Camera::look_at(Vec3::new(1.8, 1.2, 1.2), Vec3::new(0.0, 1.0, 0.0), Vec3::Y, 1.2),
    );
    let set = Settings {
        // Large estimates: the photons beyond the wall are within reach.
        photons: "radius = 0.5",
        ..Settings::default()
    };
    black(&set.render(s, m)?)
}

/// The split's image with `split` settings against traditional photon
/// mapping over the same photons (photons.seed fixed, pass-2 seed varied
/// for the noise level).
/// `m` is the split method under test; its reference is the same method
/// with the split off (traditional final gathering, or traditional
/// photon mapping with the irradiance cache).
fn split_vs_traditional(
    m: &MethodSpec,
    split: &'static str,
    make: fn() -> Scene,
    exact: bool,
) -> Result<String, String> {
    let set = Settings {
        global: 40_000,
        stratified: 64,
        explicit: 64,
        photons: "seed = 5",
        split,
        ..Settings::default()
    };
    let traditional = unsplit(m);
    let reference = set.render(make(), traditional)?;
    let film = set.render(make(), m)?;
    if exact {
        return if film == reference {
            Ok("bit-identical to traditional".into())
        } else {
            Err(format!(
                "differs from traditional (relMSE {:.2e})",
                sl_render::image_error(&film, &reference).relmse
            ))
        };
    }
    let other = set.seed(2).render(make(), traditional)?;
    let noise = sl_render::image_error(&other, &reference).relmse;
    let mean_noise = rel(mean(&other), mean(&reference));
    let e = sl_render::image_error(&film, &reference).relmse;
    all(&[
        within(
            &format!("relMSE vs traditional (noise {noise:.2e})"),
            e,
            4.0 * noise + 1e-3,
        ),
        within(
            &format!("mean rel. error (noise {mean_noise:.1e})"),
            rel(mean(&film), mean(&reference)),
            4.0 * mean_noise + 0.03,
        ),
    ])
}

/// Method `m` with the split off: traditional photon mapping, gathering as
/// `m` does (at every pixel, or through the irradiance cache).
fn unsplit(m: &MethodSpec) -> &'static MethodSpec {
    static TRADITIONAL_CACHE: MethodSpec = MethodSpec {
        name: "photon traditional + cache",
        overrides: &[
            "integrator.method=\"photon\"",
            "split.enabled=false",
            "gather.mode=\"cache\"",
        ],
        split: false,
    };
    if m.overrides.iter().any(|o| o.starts_with("gather.mode=\"cache")) {
        &TRADITIONAL_CACHE
    } else {
        &sl_testkit::stability::METHODS[1]
    }
}

/// Every first-hit photon in one voxel (a 10 mrad spot): the split's image
/// mean against traditional photon mapping of the 0.3 rad spot of the same
/// power (traditional gathering of the 4 mm spot itself is all variance).
fn one_voxel_spot(m: &MethodSpec) -> Result<String, String> {
    let set = Settings {
        global: 40_000,
        stratified: 64,
        explicit: 64,
        ..Settings::default()
    };
    let out = render(laser_room(), m, &set.toml())?;
    let voxels = out.report.counts.split().map_or(0, |s| s.high_voxels);
    let wide = mean(&set.render(patch_room_overview(), unsplit(m))?);
    let spot = mean(&out.film);
    within(
        &format!("{voxels} high voxels; mean {spot:.4} vs traditional, wide spot {wide:.4}: rel. error"),
        rel(spot, wide),
        0.1,
    )
}

fn patch_room_overview() -> Scene {
    patch_room(0.3, patch_overview())
}

/// Gather points inside the high voxels: looking down at the lit patch.
fn patch_room_close() -> Scene {
    patch_room(
        0.3,
        Camera::look_at(Vec3::new(1.3, 0.5, 0.3), Vec3::new(1.85, 0.0, 0.0), Vec3::Y, 1.0),
    )
}

/// The wall touching the patch, seen along it: the high voxels at grazing angles.
fn patch_room_grazing() -> Scene {
    patch_room(
        0.3,
        Camera::look_at(Vec3::new(0.5, 0.05, 1.4), Vec3::new(2.0, 0.3, -0.3), Vec3::Y, 1.0),
    )
}

/// A laser-like spot (10 mrad): every first-hit photon lands within 4 mm
/// of one point, far inside one estimate radius.
fn laser_room() -> Scene {
    patch_room(0.01, patch_overview())
}

/// Zero-area triangles (three equal vertices; three collinear ones).
fn zero_area() -> TriangleMesh {
    let mut positions = Vec::new();
    let mut indices = Vec::new();
    for i in 0..50 {
        let p = Vec3::new(-1.5 + 0.06 * i as f32, 0.2 + 0.04 * i as f32, -1.0 + 0.04 * i as f32);
        let b = positions.len() as u32;
        positions.extend([p, p, p, p, p + Vec3::X * 0.3, p + Vec3::X * 0.6]);
        indices.extend([[b, b + 1, b + 2], [b + 3, b + 4, b + 5]]);
    }
    let n = indices.len();
    TriangleMesh::from_triangles(positions, indices, vec![0; n])
}

/// Slivers: 2 m long, a micrometre wide, across the room.
fn slivers() -> TriangleMesh {
    let mut positions = Vec::new();
    let mut indices = Vec::new();
    for i in 0..40 {
        let p = Vec3::new(-1.0, 0.3 + 0.05 * i as f32, -1.0 + 0.05 * i as f32);
        let b = positions.len() as u32;
        positions.extend([p, p + Vec3::new(2.0, 0.1, 0.0), p + Vec3::new(2.0, 0.1, 1e-6)]);
        indices.push([b, b + 1, b + 2]);
    }
    let n = indices.len();
    TriangleMesh::from_triangles(positions, indices, vec![0; n])
}

/// The room's walls with every vertex duplicated (no shared vertices).
fn unshared_room(min: Vec3, max: Vec3, material: u32) -> TriangleMesh {
    let shared = box_inward(min, max, material);
    let positions: Vec<Vec3> = shared
        .indices
        .iter()
        .flat_map(|t| t.map(|i| shared.positions[i as usize]))
        .collect();
    let indices = (0..shared.indices.len() as u32)
        .map(|t| [3 * t, 3 * t + 1, 3 * t + 2])
        .collect();
    TriangleMesh::from_triangles(positions, indices, shared.material_ids)
}

/// A second floor overlapping half the first in its plane, and a copy of
/// the back wall on top of it.
fn coplanar() -> TriangleMesh {
    let mut m = TriangleMesh::from_triangles(
        vec![
            Vec3::new(-1.0, 0.0, -1.5),
            Vec3::new(2.0, 0.0, -1.5),
            Vec3::new(2.0, 0.0, 1.5),
            Vec3::new(-1.0, 0.0, 1.5),
        ],
        vec![[0, 2, 1], [0, 3, 2]],
        vec![0, 0],
    );
    let back = box_inward(ROOM.0, ROOM.1, 0);
    m.append(&TriangleMesh::from_triangles(
        back.positions.clone(),
        back.indices[4..6].to_vec(),
        vec![0, 0],
    ));
    m
}

/// A floor 100 km wide under the room (outside it, never lit) and tiny
/// triangles (0.1 mm) inside it.
pub(crate) fn huge_and_tiny() -> TriangleMesh {
    let mut m = floor(1e5, 0);
    for p in &mut m.positions {
        p.y = -0.5;
    }
    let mut positions = Vec::new();
    let mut indices = Vec::new();
    for i in 0..200 {
        let p = Vec3::new(-1.5 + 0.015 * i as f32, 0.5 + 0.008 * i as f32, -1.0 + 0.01 * i as f32);
        let b = positions.len() as u32;
        positions.extend([p, p + Vec3::X * 1e-4, p + Vec3::Y * 1e-4]);
        indices.push([b, b + 1, b + 2]);
    }
    let n = indices.len();
    m.append(&TriangleMesh::from_triangles(positions, indices, vec![0; n]));
    m
}

/// The camera inside a closed opaque box standing in the lit room.
fn camera_inside(m: &MethodSpec) -> Result<String, String> {
    let mut s = spot_room_plus(box_outward(Vec3::new(-1.9, 1.0, 1.0), Vec3::new(-1.6, 1.4, 1.4), 0));
    s.camera = Camera::look_at(Vec3::new(-1.8, 1.2, 1.3), Vec3::new(0.5, 1.6, -0.5), Vec3::Y, 1.3);
    black(&Settings::default().render(s, m)?)
}

/// Estimates with a radius of 10 nm: nearly every lookup finds no photon.
/// No blow-up of 1/r²: the image is finite and lies between direct light
/// alone (max_depth = 1) and the image with the automatic radius (the
/// split's explicit photon targets need no estimate, so it keeps more).
fn empty_neighbourhoods(m: &MethodSpec) -> Result<String, String> {
    let set = Settings {
        photons: "radius = 1e-8",
        ..Settings::default()
    };
    let film = set.render(spot_room(1.0, 100.0), m)?;
    let direct = Settings {
        max_depth: 1,
        ..set.clone()
    }
    .render(spot_room(1.0, 100.0), m)?;
    let full = Settings::default().render(spot_room(1.0, 100.0), m)?;
    let (lo, mu, hi) = (mean(&direct), mean(&film), mean(&full));
    all(&[
        within(
            &format!("mean {mu:.4} below direct only {lo:.4} by"),
            (lo - mu) / lo,
            0.03,
        ),
        within(
            &format!("mean {mu:.4} above the full image {hi:.4} by"),
            (mu - hi) / hi,
            0.03,
        ),
    ])
}

/// Coincident photons (a 10 mrad spot: the first hits within 4 mm)
/// against a 0.3 rad spot of the same power: seen from the ceiling, the
/// indirect light is nearly the same. The split samples the spot's voxel
/// explicitly and must agree within 10 %; traditional gathering finds a
/// 4 mm spot only by chance, so its mean may fall short (variance, the
/// paper's point) but must not blow up above the wide spot's.
fn coincident_photons(m: &MethodSpec) -> Result<String, String> {
    let set = Settings {
        global: 40_000,
        stratified: 64,
        explicit: 64,
        ..Settings::default()
    };
    let (laser, wide) = (
        mean(&set.render(laser_room(), m)?),
        mean(&set.render(patch_room_overview(), m)?),
    );
    let label = format!("mean {laser:.4} vs wide spot {wide:.4}: rel. error");
    if m.split {
        within(&label, rel(laser, wide), 0.1)
    } else {
        within(
            &format!("mean {laser:.4} above the wide spot's {wide:.4} by"),
            laser / wide - 1.0,
            0.1,
        )
    }
}

/// 10 million photons (memory measured): the image mean agrees with 200 000.
fn ten_million(m: &MethodSpec) -> Result<String, String> {
    let set = Settings {
        width: 16,
        height: 12,
        spp: 2,
        caustic: 0,
        ..Settings::default()
    };
    let big = Settings {
        global: 10_000_000,
        ..set.clone()
    }
    .render(spot_room(1.0, 100.0), m)?;
    let small = Settings { global: 200_000, ..set }.render(spot_room(1.0, 100.0), m)?;
    within(
        "mean rel. error vs 200 000 photons",
        rel(mean(&big), mean(&small)),
        0.05,
    )
}

macro_rules! case {
    ($group:expr, $name:expr, $part:ident, $work:expr, $applies:ident, $run:expr) => {
        Case {
            group: $group,
            name: $name,
            part: Part::$part,
            work: $work,
            applies: Applies::$applies,
            run: $run,
        }
    };
}

/// Every render case. The first is the baseline whose time bounds the others'.
pub static CASES: &[Case] = &[
    case!(
        "scale",
        "baseline: spot room at 1 m",
        Fast,
        BASELINE_RENDERS as f64,
        All,
        baseline
    ),
    case!("scale", "room at 1e-4 m", Fast, 2.0, All, |m| at_scale(m, 1e-4)),
    case!("scale", "room at 1e5 m", Fast, 2.0, All, |m| at_scale(m, 1e5)),
    case!("scale", "light 1e-6 W/sr → ×1e6 is linear", Fast, 2.0, All, |m| {
        linear_in_power(m, 1e-6)
    }),
    case!("scale", "light 1e3 W/sr → 1e9 W/sr is linear", Fast, 2.0, All, |m| {
        linear_in_power(m, 1e3)
    }),
    case!(
        "stiff transport",
        "furnace ρ = 0.99 (Le/(1−ρ) = 100, tol 5 %)",
        Fast,
        4.0,
        All,
        |m| furnace_case(m, 0.99, 0.05)
    ),
    case!(
        "stiff transport",
        "furnace ρ = 0.999 (Le/(1−ρ) = 1000, tol 6 %)",
        Fast,
        8.0,
        All,
        |m| furnace_case(m, 0.999, 0.06)
    ),
    case!(
        "stiff transport",
        "box of emissive mirrors ρ = 0.9 (= 10)",
        Fast,
        4.0,
        All,
        mirror_box
    ),
    case!(
        "stiff transport",
        "glass cube (TIR) in a furnace (= 2)",
        Fast,
        4.0,
        All,
        glass_in_furnace
    ),
    case!(
        "stiff transport",
        "glass of ior 1 vanishes",
        Fast,
        4.0 * IOR_ONE_RENDERS as f64,
        All,
        glass_ior_one
    ),
    case!(
        "stiff transport",
        "light inside a closed opaque box",
        Fast,
        1.0,
        All,
        light_in_closed_box
    ),
    case!(
        "extreme splits",
        "emax = 0 (every photon high)",
        Fast,
        4.0,
        Split,
        |m| split_vs_traditional(m, "emax = 0.0", patch_room_overview, false)
    ),
    case!("extreme splits", "emax = inf (nothing high)", Fast, 4.0, Split, |m| {
        split_vs_traditional(m, "emax = inf", patch_room_overview, true)
    }),
    case!("extreme splits", "one voxel (edge 1 km)", Fast, 4.0, Split, |m| {
        split_vs_traditional(m, "voxel_size = 1000.0\nemax_factor = 0.5", patch_room_overview, false)
    }),
    case!(
        "extreme splits",
        "voxels (0.1 mm) smaller than the photon radius",
        Fast,
        4.0,
        Split,
        |m| split_vs_traditional(m, "voxel_size = 1e-4\nemax = 0.0", patch_room_overview, false)
    ),
    case!(
        "extreme splits",
        "all first-hit photons in one voxel (10 mrad spot)",
        Fast,
        4.0,
        Split,
        one_voxel_spot
    ),
    case!("extreme splits", "high voxel at distance ~0", Fast, 4.0, Split, |m| {
        split_vs_traditional(m, "", patch_room_close, false)
    }),
    case!(
        "extreme splits",
        "high voxel at grazing angles",
        Fast,
        4.0,
        Split,
        |m| split_vs_traditional(m, "", patch_room_grazing, false)
    ),
    case!("extreme splits", "10 million photons", Long, 400.0, Photon, ten_million),
    case!("degenerate geometry", "zero-area triangles", Fast, 3.0, All, |m| {
        degenerate(m, spot_room_plus(zero_area()))
    }),
    case!(
        "degenerate geometry",
        "sliver triangles (1 µm wide)",
        Fast,
        3.0,
        All,
        |m| degenerate(m, spot_room_plus(slivers()))
    ),
    case!("degenerate geometry", "duplicate vertices", Fast, 3.0, All, |m| {
        degenerate(m, spot_room_with(1.0, 100.0, None, unshared_room))
    }),
    case!(
        "degenerate geometry",
        "coplanar overlapping faces",
        Fast,
        3.0,
        All,
        |m| degenerate(m, spot_room_plus(coplanar()))
    ),
    case!(
        "degenerate geometry",
        "huge (100 km) and tiny (0.1 mm) triangles",
        Fast,
        3.0,
        All,
        |m| degenerate(m, spot_room_plus(huge_and_tiny()))
    ),
    case!(
        "degenerate geometry",
        "inverted normals (every wall wound outward)",
        Fast,
        3.0,
        All,
        |m| degenerate(m, spot_room_with(1.0, 100.0, None, box_outward))
    ),
    case!(
        "degenerate geometry",
        "camera inside geometry",
        Fast,
        1.0,
        All,
        camera_inside
    ),
    case!(
        "density estimation",
        "coincident photons (10 mrad spot)",
        Fast,
        3.0,
        Photon,
        coincident_photons
    ),
    case!(
        "density estimation",
        "empty neighbourhoods (radius 10 nm)",
        Fast,
        2.0,
        Photon,
        empty_neighbourhoods
    ),
    case!(
        "density estimation",
        "photons on the far side of a thin wall",
        Fast,
        1.0,
        All,
        thin_wall
    ),
];
