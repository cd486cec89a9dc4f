//! Shared stages: the parts of a render that several jobs can build once
//! and reuse — the scene with its BVH, and pass 1 (photon maps, split,
//! precomputed irradiance) — each stored under a key made of exactly the
//! settings it depends on.
//!
//! Keys:
//! - scene: the scene file and `[environment]` (the environment is a light
//!   of the scene). A framed default camera depends on the image aspect; it
//!   is re-framed per job ([`job_camera`]), so the scene is shared anyway.
//! - pass 1: [`Pass1Key`] — a digest of the scene's bytes and every setting
//!   pass 1 reads. The same key heads a photon file (`photons.load`), so a
//!   loaded file is accepted exactly when tracing would have built the same
//!   maps.
//! - the irradiance cache of `gather.mode = "cache"`: [`CacheKey`] — the
//!   pass-1 key + camera and resolution + seed + the gather and
//!   `[irradiance_cache]` settings. A tile needs the whole image's cache;
//!   the same key heads a cache file (`irradiance_cache.load`), so tiles
//!   of a farm share one cache like pass 1.
//!
//! A batch drops a stage as soon as no later job needs it.

use crate::config::{Config, GatherConfig, IrradianceCacheConfig};
use crate::error::RenderError;
use crate::keyed_file::FileKey;
use crate::pipeline::{PlanItem, load_scene};
use sl_gather::{EavgRule, EmaxRule, EmissionRule, Length, PhotonPass, PhotonSettings, SplitRule};
use sl_scene::{Camera, EnvironmentMap, Scene};
use std::collections::HashMap;
use std::path::{Path, PathBuf};
use std::sync::Arc;
use std::time::Instant;

/// The scene stage's key: the scene file and the environment (radiance,
/// or map file with rotation and intensity).
#[derive(Clone, Debug, PartialEq, Eq, Hash)]
pub struct SceneKey {
    path: PathBuf,
    environment: Option<[u32; 3]>,
    environment_map: Option<(PathBuf, [u32; 2])>,
}

impl SceneKey {
    /// The key of `cfg`'s scene.
    pub fn of(cfg: &Config) -> Self {
        Self {
            path: std::fs::canonicalize(&cfg.scene).unwrap_or_else(|_| cfg.scene.clone()),
            environment: cfg.environment.as_ref().map(|e| e.radiance.map(f32::to_bits)),
            environment_map: cfg.environment.as_ref().and_then(|e| {
                let map = e.map.as_ref()?;
                let path = std::fs::canonicalize(map).unwrap_or_else(|_| map.clone());
                Some((path, [e.rotation.to_bits(), e.intensity.to_bits()]))
            }),
        }
    }
}

/// A loaded scene with the digest of its files.
pub struct LoadedScene {
    /// The scene, with the config's environment applied.
    pub scene: Scene,
    /// [`scene_digest`] of its files.
    pub digest: u64,
    /// Seconds the load took.
    pub load_seconds: f64,
}

/// Applies the parts of a config that change the scene itself: the
/// environment, whose map is read here.
pub fn prepare_scene(scene: &mut Scene, cfg: &Config) -> Result<(), RenderError> {
    if let Some(env) = &cfg.environment {
        match &env.map {
            None => scene.set_environment(glam::Vec3::from(env.radiance)),
            Some(path) => scene.set_environment_map(read_environment_map(path, env.intensity, env.rotation)?),
        }
    }
    Ok(())
}

/// The `environment.map` — an OpenEXR (.exr) or Radiance (.hdr) image,
/// linear — as an importance-sampled map.
fn read_environment_map(path: &Path, intensity: f32, rotation: f32) -> Result<EnvironmentMap, RenderError> {
    let fail = |why: String| RenderError::file(path, format!("`environment.map` {why}"));
    let extension = path.extension().map(|e| e.to_ascii_lowercase());
    let is = |ext: &str| extension.as_deref() == Some(std::ffi::OsStr::new(ext));
    if !is("exr") && !is("hdr") {
        return Err(fail(
            "is neither an OpenEXR (.exr) nor a Radiance (.hdr) file: secondlight reads equirectangular maps in \
             these linear formats. Convert the map."
                .into(),
        ));
    }
    if !path.exists() {
        return Err(fail(
            "does not exist. Check the path (relative to the config file).".into(),
        ));
    }
    let (w, h, texels) = if is("exr") {
        let image = crate::output::read_exr_layer(path).map_err(|e| {
            fail(format!(
                "cannot be read: {e}. It must be an OpenEXR image with R, G, B channels."
            ))
        })?;
        let film = image.layer_data.channel_data.pixels;
        (film.width as usize, film.height as usize, film.pixels)
    } else {
        read_radiance_hdr(path).map_err(|e| fail(format!("cannot be read: {e}. It must be a Radiance RGBE image.")))?
    };
    if let Some(i) = texels.iter().position(|p| !(p.is_finite() && p.min_element() >= 0.0)) {
        return Err(fail(format!(
            "has a negative or non-finite texel at ({}, {}): radiance must be finite and ≥ 0. Fix the map.",
            i % w,
            i / w
        )));
    }
    EnvironmentMap::new(w, h, texels, intensity, rotation)
        .ok_or_else(|| fail("is empty. Give a map of at least 1×1 texels.".into()))
}

/// A Radiance .hdr image: width, height and texels, row 0 at the top.
fn read_radiance_hdr(path: &Path) -> Result<(usize, usize, Vec<glam::Vec3>), image::ImageError> {
    let file = std::fs::File::open(path).map_err(image::ImageError::IoError)?;
    let decoder = image::codecs::hdr::HdrDecoder::new(std::io::BufReader::new(file))?;
    let image = image::DynamicImage::from_decoder(decoder)?.into_rgb32f();
    let (w, h) = (image.width() as usize, image.height() as usize);
    Ok((w, h, image.pixels().map(|p| glam::Vec3::from(p.0)).collect()))
}

/// What identifies the environment map's content in [`Pass1Key`]: its
/// path and a digest of its bytes (unreadable: the load reports why).
fn environment_map_digest(path: &Path) -> String {
    match std::fs::read(path) {
        Ok(b) => format!("{} (xxh3 {:016x})", path.display(), xxhash_rust::xxh3::xxh3_64(&b)),
        Err(_) => format!("{} (unreadable)", path.display()),
    }
}

/// The camera of a job: the file's, or the default one framed for the
/// job's aspect (equal to what loading the scene for this job would give).
pub fn job_camera(scene: &Scene, cfg: &Config) -> Camera {
    scene.camera_for_aspect(cfg.image.width as f32 / cfg.image.height as f32)
}

/// A 64-bit digest (xxh3) of a scene file and every external file its glTF
/// JSON names (`buffers[].uri`, `images[].uri`, percent-decoded and
/// resolved as the importer reads them: `scene_files`), so an edited `.bin`
/// or texture is a different scene too. A named file that cannot be read
/// is an error that names the scene, the URI and the fix.
pub fn scene_digest(path: &Path) -> Result<u64, RenderError> {
    let bytes = std::fs::read(path).map_err(|e| {
        RenderError::scene(
            path,
            format!("cannot read the scene: {e}. Check the config's `scene` path."),
        )
    })?;
    let mut h = xxhash_rust::xxh3::Xxh3::new();
    h.update(&(bytes.len() as u64).to_le_bytes());
    h.update(&bytes);
    for file in crate::scene_files::external_files(path, &bytes)? {
        let b = crate::scene_files::read_external(path, &file)?;
        h.update(file.uri.as_bytes());
        h.update(&(b.len() as u64).to_le_bytes());
        h.update(&b);
    }
    Ok(h.digest())
}

/// Everything pass 1 depends on, as `key = value` lines: the scene digest
/// and the settings pass 1 reads (those it ignores are left out, e.g.
/// `split.*` when the split is off). Equal keys ⇒ bit-identical pass 1.
#[derive(Clone, Debug, PartialEq, Eq, Hash)]
pub struct Pass1Key(Vec<(String, String)>);

/// A length as a key's value (`"auto"` quoted, as a config writes it).
fn length(l: Length) -> String {
    match l {
        Length::Metres(m) => format!("{m:?}"),
        Length::Auto => "\"auto\"".to_owned(),
    }
}

impl Pass1Key {
    /// The key of `cfg`'s pass 1 over a scene of digest `scene_digest`.
    pub fn of(cfg: &Config, scene_digest: u64) -> Self {
        let environment = cfg.environment.as_ref().map_or([0.0; 3], |e| e.radiance);
        let mut key = Self::of_settings(&crate::pipeline::photon_settings(cfg), scene_digest, environment);
        // Only with a map, so the keys of existing photon files stay as they were.
        if let Some(e) = &cfg.environment
            && let Some(map) = &e.map
        {
            key.0.extend(
                [
                    ("environment.map", environment_map_digest(map)),
                    ("environment.rotation", format!("{:?}", e.rotation)),
                    ("environment.intensity", format!("{:?}", e.intensity)),
                ]
                .map(|(k, v)| (k.to_owned(), v)),
            );
        }
        key
    }

    /// The key of pass 1 with `settings` over a scene of digest
    /// `scene_digest` under an environment of radiance `environment` (a
    /// light of the scene). Every setting is named (no `..`): a new one does
    /// not compile until the key decides about it. Floats are written
    /// exactly (`{:?}` of an `f64` round-trips).
    pub fn of_settings(settings: &PhotonSettings, scene_digest: u64, environment: [f32; 3]) -> Self {
        let PhotonSettings {
            global,
            caustic,
            k,
            radius,
            precompute_every,
            seed,
            max_depth,
            split,
            emission,
        } = *settings;
        let mut lines = vec![
            ("scene", format!("{scene_digest:016x}")),
            ("photons.global", global.to_string()),
            ("photons.caustic", caustic.to_string()),
            ("photons.k", k.to_string()),
            ("photons.radius", length(radius)),
            ("photons.precompute_every", precompute_every.to_string()),
            ("photons.seed", seed.to_string()),
            ("integrator.max_depth", max_depth.to_string()),
            ("split.enabled", split.is_some().to_string()),
        ];
        if let Some(SplitRule {
            pilot_fraction,
            voxel_size,
            emax,
            eavg,
        }) = split
        {
            lines.extend([
                ("split.pilot_fraction", format!("{pilot_fraction:?}")),
                ("split.voxel_size", length(voxel_size)),
                match emax {
                    EmaxRule::Absolute(e) => ("split.emax", format!("{e:?}")),
                    EmaxRule::Factor(f) => ("split.emax_factor", format!("{f:?}")),
                },
            ]);
            // The importance pilot sees through the camera: a function of
            // the scene and the image's aspect.
            match eavg {
                EavgRule::Scene => lines.push(("split.eavg", "\"scene\"".to_owned())),
                EavgRule::Importance { aspect } => lines.extend([
                    ("split.eavg", "\"importance\"".to_owned()),
                    ("split.eavg_aspect", format!("{aspect:?}")),
                ]),
            }
        }
        // Only when guided, so the keys of existing (uniform) photon files
        // stay as they were. The guide learns from the camera pilot (the
        // aspect, its resolution and gather rays) and from pilot photons
        // (their count, the reception radius, the defensive floor, the
        // least gain for which a light is guided).
        if let EmissionRule::Importance { aspect } = emission {
            lines.extend([
                ("photons.emission", "\"importance\"".to_owned()),
                ("photons.emission_aspect", format!("{aspect:?}")),
                (
                    "photons.emission_pilot",
                    format!(
                        "\"{}-wide camera pilot, {} gather rays, {} photons, reception radius {:?}, floor {:?}, \
                         gain {:?}\"",
                        sl_gather::PILOT_WIDTH,
                        sl_gather::PILOT_GATHER_RAYS,
                        sl_gather::emission_pilot_photons(global),
                        sl_gather::RECEPTION_RADIUS,
                        sl_photon::DEFENSIVE_FLOOR,
                        sl_photon::MIN_GAIN,
                    ),
                ),
            ]);
        }
        lines.push(("environment.radiance", format!("{environment:?}")));
        Self(lines.into_iter().map(|(k, v)| (k.to_owned(), v)).collect())
    }

    /// The key as text, one `key = value` line each (a photon file's header).
    pub fn text(&self) -> String {
        self.0.iter().map(|(k, v)| format!("{k} = {v}\n")).collect()
    }
}

/// A photon file's header.
impl FileKey for Pass1Key {
    const WHAT: &'static str = "a pass-1 key";

    /// Parses [`Pass1Key::text`]; `None` when a line is not `key = value`.
    fn parse(text: &str) -> Option<Self> {
        let lines = text.lines().map(|l| {
            let (k, v) = l.split_once(" = ")?;
            Some((k.to_owned(), v.to_owned()))
        });
        lines.collect::<Option<Vec<_>>>().map(Self)
    }

    /// The first setting where `self` (a file's) and `wanted` (a config's)
    /// differ: `(key, self's value, wanted's value)`.
    fn first_difference(&self, wanted: &Pass1Key) -> Option<(String, String, String)> {
        let value = |key: &Pass1Key, k: &str| {
            key.0
                .iter()
                .find(|(kk, _)| kk == k)
                .map_or_else(|| "(not set)".to_owned(), |(_, v)| v.clone())
        };
        let keys = wanted.0.iter().chain(&self.0).map(|(k, _)| k.as_str());
        for k in keys {
            let (a, b) = (value(self, k), value(wanted, k));
            if a != b {
                return Some((k.to_owned(), a, b));
            }
        }
        None
    }
}

/// Pass 1 as built (or read from a file), with its part of the report.
pub struct Pass1 {
    /// The maps and the split.
    pub(crate) pass: PhotonPass,
    /// Its plan items (each part of pass 1, built or left out, and why).
    pub plan: Vec<PlanItem>,
    /// Its counts (`photons`, `split`).
    pub counts: crate::report::Pass1Counts,
    /// Seconds of its stages when it was built (`photons`, `split`, `precompute`).
    pub seconds: crate::report::Pass1Seconds,
}

/// Where a job's irradiance cache came from.
#[derive(Clone, Debug, PartialEq)]
pub enum CacheSource {
    /// Built by this job.
    Built,
    /// Built by an earlier job of the batch with the same cache key.
    Reused,
    /// Read from a cache file.
    Loaded(PathBuf),
}

/// Where a job's pass 1 came from.
#[derive(Clone, Debug, PartialEq)]
pub enum Pass1Source {
    /// Traced by this job.
    Traced,
    /// Built by an earlier job of the batch with the same pass-1 key.
    Reused,
    /// Read from a photon file.
    Loaded(PathBuf),
}

/// What the irradiance cache depends on, as `key = value` lines: pass 1
/// (its key's lines), the camera and image size (records sit at pixel
/// footprints), the seed of its rays, the gather counts and targets, and
/// the `[irradiance_cache]` settings (not `load`). Equal keys ⇒ the same
/// records; the key heads a cache file (`irradiance_cache.load`).
#[derive(Clone, Debug, PartialEq, Eq, Hash)]
pub struct CacheKey(Pass1Key);

impl CacheKey {
    /// The key of `cfg`'s cache over a scene of digest `digest` seen by
    /// `camera`. Every field of the camera, `[gather]` and
    /// `[irradiance_cache]` is named (no `..`): a new one does not compile
    /// until the key decides about it.
    pub fn of(cfg: &Config, digest: u64, camera: &Camera) -> Self {
        let mut key = Pass1Key::of(cfg, digest);
        let Camera {
            position,
            right,
            up,
            forward,
            yfov,
        } = *camera;
        let GatherConfig {
            mode: _, // a cache exists only in mode "cache"
            stratified,
            explicit,
            selection,
            target,
            secondary_within,
        } = cfg.gather;
        let IrradianceCacheConfig {
            accuracy,
            min_spacing,
            max_spacing,
            gradients,
            stratified: record_stratified,
            explicit: record_explicit,
            load: _, // where the records are read from, not what they are
        } = cfg.irradiance_cache;
        let lines = [
            ("camera.position", format!("{:?}", position.to_array())),
            ("camera.right", format!("{:?}", right.to_array())),
            ("camera.up", format!("{:?}", up.to_array())),
            ("camera.forward", format!("{:?}", forward.to_array())),
            ("camera.yfov", format!("{yfov:?}")),
            ("image.width", cfg.image.width.to_string()),
            ("image.height", cfg.image.height.to_string()),
            ("seed", cfg.seed.to_string()),
            ("gather.stratified", stratified.to_string()),
            ("gather.explicit", explicit.to_string()),
            ("gather.selection", selection.name().to_owned()),
            ("gather.target", target.name().to_owned()),
            ("gather.secondary_within", format!("{secondary_within:?}")),
            ("irradiance_cache.accuracy", format!("{accuracy:?}")),
            ("irradiance_cache.min_spacing", format!("{min_spacing:?}")),
            ("irradiance_cache.max_spacing", format!("{max_spacing:?}")),
            ("irradiance_cache.gradients", gradients.to_string()),
            ("irradiance_cache.stratified", record_stratified.to_string()),
            ("irradiance_cache.explicit", record_explicit.to_string()),
        ];
        key.0.extend(lines.into_iter().map(|(k, v)| (k.to_owned(), v)));
        Self(key)
    }

    /// The key as text, one `key = value` line each (a cache file's header).
    pub fn text(&self) -> String {
        self.0.text()
    }
}

/// A cache file's header: pass 1's key lines, then the cache's.
impl FileKey for CacheKey {
    const WHAT: &'static str = "a cache key";

    fn parse(text: &str) -> Option<Self> {
        Pass1Key::parse(text).map(Self)
    }

    fn first_difference(&self, wanted: &CacheKey) -> Option<(String, String, String)> {
        self.0.first_difference(&wanted.0)
    }
}

/// An irradiance cache, built or read from a cache file, and what
/// building it cost.
pub struct SharedCache {
    /// The records.
    pub cache: sl_gather::IrradianceCache,
    /// Rays and records per pass.
    pub stats: crate::cache_pass::CachePassStats,
}

/// The shared stages of a process: scenes, pass-1 results and irradiance
/// caches by key.
#[derive(Default)]
pub struct Stages {
    scenes: HashMap<SceneKey, Arc<LoadedScene>>,
    pass1: HashMap<Pass1Key, Arc<Pass1>>,
    caches: HashMap<CacheKey, Arc<SharedCache>>,
}

impl Stages {
    /// The scene of `cfg` (loaded on `pool`, or the one already loaded) and
    /// whether this call loaded it.
    pub fn scene(&mut self, cfg: &Config, pool: &rayon::ThreadPool) -> Result<(Arc<LoadedScene>, bool), RenderError> {
        let key = SceneKey::of(cfg);
        if let Some(s) = self.scenes.get(&key) {
            return Ok((s.clone(), false));
        }
        let t = Instant::now();
        let digest = scene_digest(&cfg.scene)?;
        let mut scene = pool.install(|| load_scene(&cfg.scene, cfg.image.width, cfg.image.height))?;
        prepare_scene(&mut scene, cfg)?;
        let loaded = Arc::new(LoadedScene {
            scene,
            digest,
            load_seconds: t.elapsed().as_secs_f64(),
        });
        self.scenes.insert(key, loaded.clone());
        Ok((loaded, true))
    }

    /// Pass 1 of `cfg` over `scene` (digest `digest`; `None` for a scene
    /// built in code, which is never shared): reused when a stage with the
    /// same key exists, else read from `photons.load`, else built by `build`.
    pub fn pass1(
        &mut self,
        cfg: &Config,
        digest: Option<u64>,
        build: impl FnOnce() -> Result<Pass1, RenderError>,
    ) -> Result<(Arc<Pass1>, Pass1Source), RenderError> {
        let Some(digest) = digest else {
            if let Some(file) = &cfg.photons.load {
                return Err(RenderError::invalid(format!(
                    "{}: photons.load needs a scene read from a file (its header names the scene's digest)",
                    file.display()
                )));
            }
            return Ok((Arc::new(build()?), Pass1Source::Traced));
        };
        let key = Pass1Key::of(cfg, digest);
        if let Some(p) = self.pass1.get(&key) {
            return Ok((p.clone(), Pass1Source::Reused));
        }
        let (pass1, source) = match &cfg.photons.load {
            Some(file) => (crate::photon_file::read(file, &key)?, Pass1Source::Loaded(file.clone())),
            None => (build()?, Pass1Source::Traced),
        };
        let pass1 = Arc::new(pass1);
        self.pass1.insert(key, pass1.clone());
        Ok((pass1, source))
    }

    /// The irradiance cache of `cfg` under `key` (`None`: a scene built in
    /// code, never shared): reused when an earlier job made it, else read
    /// from `irradiance_cache.load`, else built by `build`.
    pub fn cache(
        &mut self,
        cfg: &Config,
        key: Option<CacheKey>,
        build: impl FnOnce() -> SharedCache,
    ) -> Result<(Arc<SharedCache>, CacheSource), RenderError> {
        let load = cfg.irradiance_cache.load.as_ref();
        if let Some(c) = key.as_ref().and_then(|k| self.caches.get(k)) {
            return Ok((c.clone(), CacheSource::Reused));
        }
        let (cache, source) = match (load, &key) {
            (Some(file), None) => {
                return Err(RenderError::invalid(format!(
                    "{}: irradiance_cache.load needs a scene read from a file (its header names the scene's digest)",
                    file.display()
                )));
            }
            (Some(file), Some(key)) => (
                crate::cache_file::read(file, key, crate::pipeline::cache_settings(cfg))?,
                CacheSource::Loaded(file.clone()),
            ),
            (None, _) => (build(), CacheSource::Built),
        };
        let cache = Arc::new(cache);
        if let Some(k) = key {
            self.caches.insert(k, cache.clone());
        }
        Ok((cache, source))
    }

    /// Drops every stage that none of `later` (configs of the jobs still to
    /// run) needs.
    pub fn retain_for<'a>(&mut self, later: impl IntoIterator<Item = &'a Config>) {
        let mut scenes = Vec::new();
        let mut keys = Vec::new();
        let mut caches = Vec::new();
        for cfg in later {
            let key = SceneKey::of(cfg);
            if let Some(s) = self.scenes.get(&key) {
                keys.push(Pass1Key::of(cfg, s.digest));
                caches.push(CacheKey::of(cfg, s.digest, &job_camera(&s.scene, cfg)));
            }
            scenes.push(key);
        }
        self.scenes.retain(|k, _| scenes.contains(k));
        self.pass1.retain(|k, _| keys.contains(k));
        self.caches.retain(|k, _| caches.contains(k));
    }
}

#[cfg(test)]
pub(crate) mod tests {
    use super::*;
    use crate::LoadedConfig;

    /// The pass-1 key of a config of defaults with `--set` overrides `sets`.
    pub(crate) fn key(sets: &[&str]) -> Pass1Key {
        let sets: Vec<String> = sets.iter().map(|s| s.to_string()).collect();
        let c = LoadedConfig::from_text("scene = \"s.gltf\"\n", Path::new("c.toml"), &sets).unwrap();
        Pass1Key::of(&c.config, 7)
    }

    #[test]
    fn pass1_key_holds_exactly_what_pass1_reads() {
        let base = key(&[]);
        // Image, gather, output, pass-2 seed with a fixed photon seed: same pass 1.
        for same in [
            &[
                "image.width=640",
                "image.height=480",
                "gather.explicit=8",
                "output.exr=x.exr",
            ][..],
            &["photons.seed=1", "seed=5"][..],
            &["split.emax_factor=10.0"][..],
        ] {
            assert_eq!(key(same), base, "{same:?}");
        }
        assert_eq!(
            key(&["split.enabled=false", "split.pilot_fraction=0.5"]),
            key(&["split.enabled=false"])
        );
        for (differs, name) in [
            ("photons.global=7", "photons.global"),
            ("seed=5", "photons.seed"),
            ("integrator.max_depth=3", "integrator.max_depth"),
            ("split.emax=2.0", "split.emax"),
            ("split.eavg=\"scene\"", "split.eavg"),
            // The importance pilot's camera frames this aspect.
            ("image.width=64", "split.eavg_aspect"),
            ("environment.radiance=[1.0, 0.0, 0.0]", "environment.radiance"),
        ] {
            let other = key(&[differs]);
            let (key, _, _) = other.first_difference(&base).unwrap();
            assert!(key.starts_with(name), "{differs}: {key}");
        }
        assert_eq!(Pass1Key::parse(&base.text()), Some(base));
    }
}
