//! The TOML render config (DESIGN.md "Contract of the binary"): parsing
//! with unknown keys rejected by name and line, `--set key=value`
//! overrides, validation of values, and paths resolved against the config
//! file's directory.

use crate::error::RenderError;
use serde::Deserialize;
pub use sl_gather::{ExplicitTarget, Length, VoxelSelection};
use std::path::{Path, PathBuf};

/// Which pass-2 integrator renders the image.
#[derive(Clone, Copy, Debug, Deserialize, PartialEq, Eq, serde::Serialize)]
#[serde(rename_all = "lowercase")]
pub enum Method {
    /// Photon mapping with final gathering (traditional, or with the split).
    Photon,
    /// The unbiased reference path tracer.
    Path,
}

/// A whole render config. Every section is optional except `scene`.
#[derive(Clone, Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Config {
    /// The glTF scene (.gltf or .glb), relative to the config file.
    pub scene: PathBuf,
    /// Seed of every random stream.
    #[serde(default = "default_seed")]
    pub seed: u64,
    /// Worker threads; 0 = all cores.
    #[serde(default)]
    pub threads: usize,
    /// Image size and samples.
    #[serde(default)]
    pub image: ImageConfig,
    /// Output files.
    #[serde(default)]
    pub output: OutputConfig,
    /// Integrator choice.
    #[serde(default)]
    pub integrator: IntegratorConfig,
    /// Photon counts (photon method).
    #[serde(default)]
    pub photons: PhotonsConfig,
    /// The low/high split (photon method).
    #[serde(default)]
    pub split: SplitConfig,
    /// Final gathering (photon method).
    #[serde(default)]
    pub gather: GatherConfig,
    /// The irradiance cache (`gather.mode = "cache"`).
    #[serde(default)]
    pub irradiance_cache: IrradianceCacheConfig,
    /// A reference image for error metrics.
    #[serde(default)]
    pub reference: ReferenceConfig,
    /// A constant or HDR-map environment around the scene.
    #[serde(default)]
    pub environment: Option<EnvironmentConfig>,
}

fn default_seed() -> u64 {
    1
}

/// `[image]`
#[derive(Clone, Debug, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct ImageConfig {
    /// Width in pixels.
    pub width: u32,
    /// Height in pixels.
    pub height: u32,
    /// Camera rays per pixel (per pass, in a progressive render).
    pub spp: u32,
    /// A time budget in seconds: render progressive passes of `spp`
    /// samples until it is spent (`render --time`; see `progressive`).
    pub time: Option<f64>,
    /// Where the camera samples draw their numbers: `"independent"`
    /// (default) or `"sobol"` (see `film::Sampler`).
    pub sampler: crate::film::Sampler,
}

impl Default for ImageConfig {
    fn default() -> Self {
        Self {
            width: 320,
            height: 240,
            spp: 4,
            time: None,
            sampler: crate::film::Sampler::default(),
        }
    }
}

/// `[output]`
#[derive(Clone, Debug, Default, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct OutputConfig {
    /// Linear float32 RGB EXR.
    pub exr: Option<PathBuf>,
    /// Tone-mapped sRGB preview.
    pub png: Option<PathBuf>,
    /// JSON report.
    pub report: Option<PathBuf>,
    /// Exposure of the PNG preview in stops (the EXR is never scaled);
    /// absent: from the image (`display::auto_exposure`).
    pub exposure: Option<f32>,
    /// The PNG preview's view transform: `"filmic"` (default) or `"clip"`.
    pub view: crate::display::View,
    /// Auxiliary images written as extra layers of the EXR:
    /// `"albedo"`, `"normal"`, `"depth"` (see `aovs`).
    pub aovs: Vec<crate::aovs::Aov>,
    /// The method's passes written as extra layers of the EXR, adding up
    /// to the beauty image: `"direct"`, `"caustic"`, `"indirect.low"`,
    /// `"indirect.high"` (see `passes`; photon mapping only).
    pub passes: Vec<sl_gather::Pass>,
    /// Store the EXR's channels as 16-bit half floats (big frames).
    pub half: bool,
}

impl OutputConfig {
    /// The PNG preview's settings.
    pub fn preview(&self) -> crate::display::Preview {
        crate::display::Preview {
            view: self.view,
            exposure: self.exposure,
        }
    }
}

/// `[integrator]`
#[derive(Clone, Debug, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct IntegratorConfig {
    /// `"path"` or `"photon"`.
    pub method: Method,
    /// Maximum bounces.
    pub max_depth: u32,
}

impl Default for IntegratorConfig {
    fn default() -> Self {
        Self {
            method: Method::Photon,
            max_depth: 16,
        }
    }
}

/// `[photons]`
#[derive(Clone, Debug, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct PhotonsConfig {
    /// Photons emitted for the global map.
    pub global: u64,
    /// Photons emitted for the caustic map.
    pub caustic: u64,
    /// Photons per density estimate.
    pub k: u32,
    /// Largest radius of a density estimate: `"auto"` (from photon density
    /// and scene size) or metres.
    pub radius: Length,
    /// Precomputed irradiance at every Nth stored global photon
    /// (Christensen); 1 places none: every lookup is the density estimate
    /// at its own point (records need photons that are not records).
    pub precompute_every: u32,
    /// Seed of the photon streams; defaults to the config's `seed`. Fixing
    /// it while varying `seed` re-renders pass 2 over the same photons.
    pub seed: Option<u64>,
    /// Where the global map's photons leave the lights: `"importance"`
    /// (where a pilot found the camera receives them) or `"uniform"` (by
    /// power alone).
    pub emission: EmissionMode,
    /// A photon file (`secondlight photons CONFIG --out FILE`) to read pass 1
    /// from instead of tracing it; its header must match this config's
    /// pass-1 settings and scene.
    pub load: Option<PathBuf>,
}

impl Default for PhotonsConfig {
    fn default() -> Self {
        let d = sl_gather::PhotonSettings::default();
        Self {
            global: d.global,
            caustic: d.caustic,
            k: d.k,
            radius: d.radius,
            precompute_every: d.precompute_every,
            seed: None,
            emission: match d.emission {
                sl_gather::EmissionRule::Uniform => EmissionMode::Uniform,
                sl_gather::EmissionRule::Importance { .. } => EmissionMode::Importance,
            },
            load: None,
        }
    }
}

/// `[split]`
#[derive(Clone, Debug, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct SplitConfig {
    /// Split the global map into low- and high-energy maps (paper §3);
    /// `false` is traditional photon mapping.
    pub enabled: bool,
    /// Fraction of photons that estimate `Eavg` (the `"scene"` rule).
    pub pilot_fraction: f64,
    /// How `Eavg` is measured: `"importance"` (weighted by what the camera
    /// sees) or `"scene"` (the paper's eq. 2, over every surface).
    pub eavg: EavgMode,
    /// `Emax = emax_factor · Eavg`.
    pub emax_factor: f64,
    /// An explicit `Emax` in W/m².
    pub emax: Option<f64>,
    /// Voxel edge: `"auto"` (2r, r holding k photons) or metres.
    pub voxel_size: Length,
    /// Where to write a debug image of the high-energy photons (the
    /// paper's Fig. 1), if anywhere.
    pub debug_image: Option<PathBuf>,
}

impl Default for SplitConfig {
    fn default() -> Self {
        let d = sl_gather::PhotonSettings::default()
            .split
            .expect("the split is on by default");
        let sl_gather::EmaxRule::Factor(emax_factor) = d.emax else {
            unreachable!("the default Emax is a factor of Eavg")
        };
        Self {
            enabled: true,
            pilot_fraction: d.pilot_fraction,
            eavg: EavgMode::Importance,
            emax_factor,
            emax: None,
            voxel_size: d.voxel_size,
            debug_image: None,
        }
    }
}

/// `photons.emission`: where the global map's photons leave the lights
/// (`sl_gather::EmissionRule`).
#[derive(Clone, Copy, Debug, Deserialize, PartialEq, Eq)]
#[serde(rename_all = "lowercase")]
pub enum EmissionMode {
    /// Importance-driven: each light's emission learned from pilot photons
    /// scored where the camera pilot lands.
    Importance,
    /// By power alone (equal flux per photon).
    Uniform,
}

impl EmissionMode {
    /// The rule's name in a config.
    pub fn name(self) -> &'static str {
        match self {
            EmissionMode::Importance => "importance",
            EmissionMode::Uniform => "uniform",
        }
    }
}

/// `split.eavg`: how the split's `Eavg` is measured (`sl_gather::EavgRule`).
#[derive(Clone, Copy, Debug, Deserialize, PartialEq, Eq)]
#[serde(rename_all = "lowercase")]
pub enum EavgMode {
    /// The mean photon irradiance where a pilot of camera rays and their
    /// gather rays land: an interior lit from outside is measured inside.
    Importance,
    /// The paper's eq. 2: the pilot photons' flux over every surface.
    Scene,
}

impl EavgMode {
    /// The rule's name in a config.
    pub fn name(self) -> &'static str {
        match self {
            EavgMode::Importance => "importance",
            EavgMode::Scene => "scene",
        }
    }
}

/// `gather.mode`: where the indirect diffuse light of a pixel comes from.
#[derive(Clone, Copy, Debug, Deserialize, PartialEq, Eq)]
#[serde(rename_all = "lowercase")]
pub enum GatherMode {
    /// Gathered at every pixel.
    Final,
    /// Interpolated from an irradiance cache's records (gathered where none
    /// may be reused).
    Cache,
}

impl GatherMode {
    /// The mode's name in a config.
    pub fn name(self) -> &'static str {
        match self {
            GatherMode::Final => "final",
            GatherMode::Cache => "cache",
        }
    }
}

/// `[gather]`
#[derive(Clone, Debug, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct GatherConfig {
    /// `"final"` or `"cache"`.
    pub mode: GatherMode,
    /// Stratified final-gather rays per pixel (shared among its `spp`
    /// camera samples: each gathers `max(1, stratified / spp)`).
    pub stratified: u32,
    /// Explicit rays towards high-energy voxels: `"auto"` (the default:
    /// each camera sample takes the share per gather ray that a pilot of
    /// the view finds least noisy for its cost, `sl_gather::ExplicitShare`)
    /// or so many per pixel (shared by its camera samples like
    /// `stratified`).
    pub explicit: ExplicitRays,
    /// How explicit rays are spread over voxels: `"contribution"` (ours,
    /// the default), `"auto"` (`"contribution"` over at most
    /// `sl_gather::AUTO_TREE_VOXELS` voxels, `"tree"` over more),
    /// `"visibility"` (the light tree's walk with its nodes' importances
    /// times the visibility learned per region of gather points, mixed with
    /// the plain walk; ours), `"tree"` (the contribution's bounds
    /// down a light tree over the voxels, ours), `"count"` or `"fixed"`
    /// (the paper's).
    pub selection: VoxelSelection,
    /// What explicit rays aim at: `"photon"` (a stored high-energy photon)
    /// or `"voxel"` (a random point of the voxel, the paper's).
    pub target: ExplicitTarget,
    /// A gather ray shorter than this many lookup radii (the density
    /// estimate's largest disc) bounces once more instead of reading the
    /// photon map where it lands (0: never; `sl_gather::SECONDARY_WITHIN`).
    pub secondary_within: f32,
}

impl Default for GatherConfig {
    fn default() -> Self {
        Self {
            mode: GatherMode::Final,
            stratified: 48,
            explicit: ExplicitRays::Auto,
            // "auto": the contribution table over few voxels, the light
            // tree over many, where the table's O(n) per gather point made
            // the split slower than the path tracer at equal error (the door
            // gap: 12.6 s against 1.1 s at the same relMSE, issue 12). The
            // tree's explicit estimate is unbiased at the door gap's gather
            // points, with a heavier tail (issue 14); the bias table holds
            // it to the contract. "visibility" stays opt-in: its learning
            // costs more than its fewer misses save, and its tail is
            // heavier than the tree's at the door gap (issue 14's report).
            selection: VoxelSelection::Auto,
            target: ExplicitTarget::Photon,
            secondary_within: sl_gather::SECONDARY_WITHIN,
        }
    }
}

/// `gather.explicit`: how many explicit rays a camera sample takes.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum ExplicitRays {
    /// The share per gather ray that the allocation pilot chooses
    /// (`sl_gather::ExplicitShare`).
    Auto,
    /// So many per pixel, shared by its camera samples (each takes
    /// `max(1, n / spp)`); the paper's Fig. 3 takes 230 with 48 gather rays.
    PerPixel(u32),
}

impl ExplicitRays {
    /// The rays per pixel, when fixed.
    pub fn per_pixel(self) -> Option<u32> {
        match self {
            ExplicitRays::Auto => None,
            ExplicitRays::PerPixel(n) => Some(n),
        }
    }
}

impl std::fmt::Display for ExplicitRays {
    /// As a config writes it: `auto` or the number.
    fn fmt(&self, f: &mut std::fmt::Formatter) -> std::fmt::Result {
        match self {
            ExplicitRays::Auto => f.write_str("auto"),
            ExplicitRays::PerPixel(n) => write!(f, "{n}"),
        }
    }
}

/// A config's `"auto"` or a whole number of rays; anything else is an
/// error that lists both.
impl<'de> Deserialize<'de> for ExplicitRays {
    fn deserialize<D: serde::Deserializer<'de>>(d: D) -> Result<Self, D::Error> {
        struct RaysVisitor;
        impl serde::de::Visitor<'_> for RaysVisitor {
            type Value = ExplicitRays;
            fn expecting(&self, f: &mut std::fmt::Formatter) -> std::fmt::Result {
                f.write_str("\"auto\" or a whole number of rays per pixel")
            }
            fn visit_i64<E: serde::de::Error>(self, n: i64) -> Result<ExplicitRays, E> {
                u32::try_from(n)
                    .map(ExplicitRays::PerPixel)
                    .map_err(|_| E::invalid_value(serde::de::Unexpected::Signed(n), &self))
            }
            fn visit_u64<E: serde::de::Error>(self, n: u64) -> Result<ExplicitRays, E> {
                u32::try_from(n)
                    .map(ExplicitRays::PerPixel)
                    .map_err(|_| E::invalid_value(serde::de::Unexpected::Unsigned(n), &self))
            }
            fn visit_str<E: serde::de::Error>(self, s: &str) -> Result<ExplicitRays, E> {
                match s {
                    "auto" => Ok(ExplicitRays::Auto),
                    _ => Err(E::invalid_value(serde::de::Unexpected::Str(s), &self)),
                }
            }
        }
        d.deserialize_any(RaysVisitor)
    }
}

/// Default stratified rays of a cache record: Radiance's default ambient
/// divisions (`-ad 512`); measured on the door-gap scene of the bias table,
/// 48 rays per record left 8×8 blocks 45 % off, 1024 about 14 %.
const RECORD_STRATIFIED: u32 = 512;
/// Default explicit rays of a cache record (the per-pixel 230 of the paper's
/// Fig. 3 setting, scaled as the stratified count is).
const RECORD_EXPLICIT: u32 = 1024;

/// `[irradiance_cache]`: Ward's cache. Its records gather with their own ray
/// counts, not the per-pixel `[gather]` ones: a record serves many pixels,
/// so its noise is not averaged by their samples but shows as blotches.
#[derive(Clone, Debug, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct IrradianceCacheConfig {
    /// Ward's accuracy `a` (records reused where their error is below it).
    pub accuracy: f32,
    /// Least reach of a record, in pixels.
    pub min_spacing: f32,
    /// Greatest reach of a record, in pixels.
    pub max_spacing: f32,
    /// Rotational and translational gradients on or off.
    pub gradients: bool,
    /// Stratified gather rays per record (the low part).
    pub stratified: u32,
    /// Explicit rays per record towards the high-energy voxels.
    pub explicit: u32,
    /// A cache file (`secondlight cache CONFIG --out FILE`) to read the
    /// records from instead of building them; its header must match this
    /// config's cache settings, pass 1, camera, image and seed.
    pub load: Option<PathBuf>,
}

impl Default for IrradianceCacheConfig {
    fn default() -> Self {
        let d = sl_gather::CacheSettings::default();
        Self {
            accuracy: d.accuracy,
            min_spacing: d.min_spacing,
            max_spacing: d.max_spacing,
            gradients: d.gradients,
            stratified: RECORD_STRATIFIED,
            explicit: RECORD_EXPLICIT,
            load: None,
        }
    }
}

/// `[reference]`
#[derive(Clone, Debug, Default, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct ReferenceConfig {
    /// Reference EXR of the same size.
    pub exr: Option<PathBuf>,
}

/// `[environment]`: a constant `radiance`, or an equirectangular HDR
/// `map` (OpenEXR) turned by `rotation` and scaled by `intensity`.
#[derive(Clone, Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct EnvironmentConfig {
    /// Constant radiance (W/sr/m²) arriving from everywhere (zero with a map).
    #[serde(default)]
    pub radiance: [f32; 3],
    /// An equirectangular map of radiance (linear .exr or .hdr, row 0 looking up,
    /// the centre looking along +Z), relative to the config file.
    #[serde(default)]
    pub map: Option<PathBuf>,
    /// Rotation of the map about +Y, in degrees.
    #[serde(default)]
    pub rotation: f32,
    /// Scale of the map's radiance.
    #[serde(default = "one")]
    pub intensity: f32,
}

fn one() -> f32 {
    1.0
}

/// A config with the file it came from.
#[derive(Clone, Debug)]
pub struct LoadedConfig {
    /// The config file.
    pub path: PathBuf,
    /// Its values, paths resolved against the file's directory.
    pub config: Config,
}

/// 1-based line and column of a byte offset.
fn line_col(text: &str, offset: usize) -> (usize, usize) {
    let before = &text[..offset.min(text.len())];
    let line = before.matches('\n').count() + 1;
    let col = before.rfind('\n').map_or(before.len(), |i| before.len() - i - 1) + 1;
    (line, col)
}

fn describe_toml_error(file: &Path, text: &str, e: &toml::de::Error) -> RenderError {
    let msg = e.message().trim().replace('\n', " ");
    let key = e.span().and_then(|span| key_of_line(text, span.start));
    let message = match e.span() {
        Some(span) => {
            let (line, col) = line_col(text, span.start);
            let key = text.get(span.clone()).unwrap_or("").trim();
            let key = if key.is_empty() || key.len() > 60 {
                String::new()
            } else {
                format!(" at `{key}`")
            };
            let name = key_of_line(text, span.start).map_or_else(String::new, |k| format!("`{k}`: "));
            format!(
                "{}:{line}:{col}: {name}{msg}{key}. Fix this line of the config.",
                file.display()
            )
        }
        None => format!("{}: {msg}. Fix the config.", file.display()),
    };
    RenderError::Config {
        file: Some(file.to_path_buf()),
        key,
        message,
    }
}

/// The dotted key (`section.key`) assigned on the line holding byte
/// `offset`, when that line is a `key = value` line.
fn key_of_line(text: &str, offset: usize) -> Option<String> {
    let start = text[..offset.min(text.len())].rfind('\n').map_or(0, |i| i + 1);
    let line = text[start..].lines().next()?;
    let (key, _) = line.split_once('=')?;
    let key = key.trim();
    if key.is_empty() || key.starts_with('[') || key.starts_with('#') {
        return None;
    }
    let section = text[..start]
        .lines()
        .rev()
        .map(str::trim)
        .find(|l| l.starts_with('[') && l.ends_with(']'))
        .map(|l| l.trim_matches(|c| c == '[' || c == ']').trim());
    Some(match section {
        Some(s) => format!("{s}.{key}"),
        None => key.to_owned(),
    })
}

/// Sets `key` (dotted path) in `table` to `value` (TOML syntax; a bare word
/// is taken as a string).
fn apply_override(table: &mut toml::Table, key: &str, value: &str) -> Result<(), RenderError> {
    let bad = |message: String| RenderError::Config {
        file: None,
        key: Some(key.to_owned()),
        message,
    };
    let parsed: toml::Value = match toml::from_str::<toml::Table>(&format!("v = {value}")) {
        Ok(mut t) => t.remove("v").unwrap_or(toml::Value::String(value.into())),
        Err(_) => toml::Value::String(value.into()),
    };
    let parts: Vec<&str> = key.split('.').collect();
    if parts.iter().any(|p| p.is_empty()) {
        return Err(bad(format!(
            "--set {key}={value}: `{key}` is not a dotted key like image.width"
        )));
    }
    let mut t = table;
    for p in &parts[..parts.len() - 1] {
        let entry = t
            .entry(p.to_string())
            .or_insert_with(|| toml::Value::Table(toml::Table::new()));
        t = entry
            .as_table_mut()
            .ok_or_else(|| bad(format!("--set {key}={value}: `{p}` is a value, not a section")))?;
    }
    t.insert(parts[parts.len() - 1].to_string(), parsed);
    Ok(())
}

impl LoadedConfig {
    /// The same config writing no files (output images, report, debug
    /// image) and reading no `[reference]`: for tools that render a config
    /// many times and keep the images themselves.
    pub fn without_outputs(mut self) -> Self {
        let out = &mut self.config.output;
        (out.exr, out.png, out.report) = (None, None, None);
        self.config.split.debug_image = None;
        self.config.reference.exr = None;
        self
    }

    /// Reads, overrides (`key=value` pairs), validates and resolves a config.
    pub fn load(path: &Path, overrides: &[String]) -> Result<Self, RenderError> {
        let text = std::fs::read_to_string(path).map_err(|e| {
            RenderError::config(
                path,
                format!("{}: cannot read the config: {e}. Check the path.", path.display()),
            )
        })?;
        Self::from_text(&text, path, overrides)
    }

    /// Parses config `text` as if read from `path` (relative paths resolve
    /// against `path`'s directory).
    pub fn from_text(text: &str, path: &Path, overrides: &[String]) -> Result<Self, RenderError> {
        let text = text.to_owned();
        // First pass on the text itself, so errors carry line numbers.
        let mut config: Config = toml::from_str(&text).map_err(|e| describe_toml_error(path, &text, &e))?;
        if !overrides.is_empty() {
            let mut table: toml::Table = toml::from_str(&text).map_err(|e| describe_toml_error(path, &text, &e))?;
            for o in overrides {
                let (k, v) = o.split_once('=').ok_or_else(|| {
                    RenderError::flag(format!("--set {o}: expected key=value, e.g. --set image.width=64"))
                })?;
                apply_override(&mut table, k.trim(), v.trim())?;
            }
            config = Config::deserialize(table).map_err(|e| {
                RenderError::config(
                    path,
                    format!(
                        "{}: after --set {}: {}. Fix the override.",
                        path.display(),
                        overrides.join(" --set "),
                        e.message().trim()
                    ),
                )
            })?;
        }
        config.validate().map_err(|e| e.in_file(path))?;
        let dir = path.parent().unwrap_or(Path::new("."));
        let resolve = |p: &mut PathBuf| {
            if p.is_relative() {
                *p = dir.join(&*p);
            }
        };
        resolve(&mut config.scene);
        for p in [
            &mut config.output.exr,
            &mut config.output.png,
            &mut config.output.report,
            &mut config.reference.exr,
            &mut config.photons.load,
            &mut config.irradiance_cache.load,
        ]
        .into_iter()
        .flatten()
        {
            resolve(p);
        }
        if let Some(map) = config.environment.as_mut().and_then(|e| e.map.as_mut()) {
            resolve(map);
        }
        Ok(Self {
            path: path.to_path_buf(),
            config,
        })
    }
}

/// What `secondlight render` takes besides the input file: `--set`
/// overrides, then the flags that name a key of their own (`-o`, `--spp`,
/// `--method`, `--threads`), which win over both the file and `--set`.
#[derive(Clone, Debug, Default)]
pub struct CommandLine {
    /// `--set key=value` overrides, in order.
    pub set: Vec<String>,
    /// `-o OUT.exr`: `output.exr`, relative to the working directory; the
    /// PNG preview, when there is one, moves beside it as `OUT.png`.
    pub exr: Option<PathBuf>,
    /// `--spp N`: `image.spp`.
    pub spp: Option<u32>,
    /// `--method`: `integrator.method`.
    pub method: Option<Method>,
    /// `--threads N`: `threads`.
    pub threads: Option<usize>,
}

/// Whether `path` names a glTF scene (.gltf or .glb) rather than a config.
pub fn is_scene_file(path: &Path) -> bool {
    path.extension()
        .and_then(|e| e.to_str())
        .is_some_and(|e| e.eq_ignore_ascii_case("gltf") || e.eq_ignore_ascii_case("glb"))
}

impl LoadedConfig {
    /// `secondlight render INPUT`: a TOML config, or a glTF scene rendered
    /// with the config defaults — as if from a config `scene = INPUT` in the
    /// working directory, writing `STEM.exr` and its preview `STEM.png`
    /// there — then `cli` applied.
    pub fn load_input(input: &Path, cli: &CommandLine) -> Result<Self, RenderError> {
        let cwd = std::env::current_dir()
            .map_err(|e| RenderError::invalid(format!("cannot read the working directory: {e}")))?;
        let mut loaded = if is_scene_file(input) {
            if !input.is_file() {
                return Err(RenderError::scene(
                    input,
                    "the scene file does not exist. Check the path.".into(),
                ));
            }
            let stem = input
                .file_stem()
                .map_or("render".into(), |s| s.to_string_lossy().into_owned());
            let quoted = |p: &Path| toml::Value::String(cwd.join(p).to_string_lossy().into_owned()).to_string();
            let text = format!(
                "scene = {}\n[output]\nexr = {}\npng = {}\n",
                quoted(input),
                quoted(Path::new(&format!("{stem}.exr"))),
                quoted(Path::new(&format!("{stem}.png")))
            );
            // The errors name the scene, not the config it stands in for.
            let virtual_config = cwd.join(format!("{stem}.toml"));
            let named = format!("{} (with the config defaults)", input.display());
            Self::from_text(&text, &virtual_config, &cli.set).map_err(|e| match e {
                RenderError::Config { key, message, .. } => RenderError::Config {
                    file: Some(input.to_path_buf()),
                    key,
                    message: message.replacen(&virtual_config.display().to_string(), &named, 1),
                },
                e => e,
            })?
        } else {
            Self::load(input, &cli.set)?
        };
        let c = &mut loaded.config;
        if let Some(exr) = &cli.exr {
            let exr = cwd.join(exr);
            if c.output.png.is_some() {
                c.output.png = Some(exr.with_extension("png"));
            }
            c.output.exr = Some(exr);
        }
        c.image.spp = cli.spp.unwrap_or(c.image.spp);
        c.integrator.method = cli.method.unwrap_or(c.integrator.method);
        c.threads = cli.threads.unwrap_or(c.threads);
        c.validate().map_err(|e| e.in_file(input))?;
        Ok(loaded)
    }
}

/// A setting out of its range ([`Config::validate`]).
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
#[error("`{key}` {problem}")]
pub struct InvalidSetting {
    /// The dotted key (`image.width`).
    pub key: String,
    /// What is wrong with its value, and the fix.
    pub problem: String,
}

impl InvalidSetting {
    /// The error of loading `file` (a config, or the scene it stands in
    /// for): the message names the file.
    pub fn in_file(self, file: &Path) -> RenderError {
        RenderError::Config {
            file: Some(file.to_path_buf()),
            message: format!("{}: {self}", file.display()),
            key: Some(self.key),
        }
    }
}

impl Config {
    /// Checks value ranges; the error names the key and the fix.
    pub fn validate(&self) -> Result<(), InvalidSetting> {
        let img = &self.image;
        let bad = |key: &str, why: &str| {
            Err(InvalidSetting {
                key: key.to_owned(),
                problem: why.to_owned(),
            })
        };
        if img.width == 0 || img.width > 1 << 16 {
            return bad(
                "image.width",
                &format!("is {}: it must be between 1 and 65536 pixels", img.width),
            );
        }
        if img.height == 0 || img.height > 1 << 16 {
            return bad(
                "image.height",
                &format!("is {}: it must be between 1 and 65536 pixels", img.height),
            );
        }
        if img.spp == 0 {
            return bad("image.spp", "is 0: it must be at least 1 sample per pixel");
        }
        if let Some(t) = img.time
            && !(t.is_finite() && t > 0.0)
        {
            return bad("image.time", &format!("is {t}: give a time budget in seconds > 0"));
        }
        if self.threads > 1024 {
            return bad(
                "threads",
                &format!("is {}: use 0 for all cores or a count up to 1024", self.threads),
            );
        }
        if self.integrator.max_depth > 100_000 {
            return bad(
                "integrator.max_depth",
                "is above 100000 bounces: Russian roulette ends paths; use e.g. 16..1000",
            );
        }
        if self.photons.k == 0 {
            return bad("photons.k", "is 0: a density estimate needs at least 1 photon");
        }
        let pf = self.split.pilot_fraction;
        if !(pf > 0.0 && pf <= 1.0) {
            return bad("split.pilot_fraction", &format!("is {pf}: it must be in (0, 1]"));
        }
        if !(self.split.emax_factor.is_finite() && self.split.emax_factor >= 0.0) {
            return bad("split.emax_factor", "must be a finite number ≥ 0");
        }
        if let Some(e) = self.split.emax
            && (e.is_nan() || e < 0.0)
        {
            return bad("split.emax", &format!("is {e}: it must be ≥ 0 W/m² (inf allowed)"));
        }
        for (key, v) in [
            ("split.voxel_size", self.split.voxel_size),
            ("photons.radius", self.photons.radius),
        ] {
            if let Length::Metres(m) = v
                && !(m.is_finite() && m > 0.0)
            {
                return bad(key, &format!("is {m}: give \"auto\" or a length > 0 in metres"));
            }
        }
        let sw = self.gather.secondary_within;
        if !(sw.is_finite() && sw >= 0.0) {
            return bad(
                "gather.secondary_within",
                &format!("is {sw}: give a number of lookup radii ≥ 0 (0: never bounce short gather rays; default 1)"),
            );
        }
        if self.photons.precompute_every == 0 {
            return bad(
                "photons.precompute_every",
                "is 0: precompute irradiance at every Nth photon, N ≥ 1",
            );
        }
        let ic = &self.irradiance_cache;
        if ic.load.is_some() && (self.gather.mode != GatherMode::Cache || self.integrator.method != Method::Photon) {
            return bad(
                "irradiance_cache.load",
                "needs gather.mode = \"cache\" and integrator.method = \"photon\" (only they use the cache)",
            );
        }
        if !(ic.accuracy > 0.0 && ic.accuracy <= 2.0) {
            return bad(
                "irradiance_cache.accuracy",
                &format!("is {}: it must be in (0, 2]; 0.1–0.3 is usual", ic.accuracy),
            );
        }
        if !(ic.min_spacing.is_finite() && ic.min_spacing >= 0.0) {
            return bad(
                "irradiance_cache.min_spacing",
                &format!("is {}: it must be ≥ 0 pixels", ic.min_spacing),
            );
        }
        if !(ic.max_spacing.is_finite() && ic.max_spacing >= ic.min_spacing && ic.max_spacing > 0.0) {
            return bad(
                "irradiance_cache.max_spacing",
                &format!(
                    "is {}: it must be > 0 pixels and at least irradiance_cache.min_spacing ({})",
                    ic.max_spacing, ic.min_spacing
                ),
            );
        }
        if let Some(e) = self.output.exposure
            && !e.is_finite()
        {
            return bad("output.exposure", "must be a finite number of stops");
        }
        if let Some(a) = first_repeat(&self.output.aovs) {
            return bad(
                "output.aovs",
                &format!("names \"{}\" twice: list each auxiliary image once", a.name()),
            );
        }
        if let Some(p) = first_repeat(&self.output.passes) {
            return bad(
                "output.passes",
                &format!("names \"{}\" twice: list each pass once", p.name()),
            );
        }
        if !self.output.passes.is_empty() && self.integrator.method == Method::Path {
            return bad(
                "output.passes",
                "are photon mapping's passes (direct, caustic, indirect.low, indirect.high); the path tracer \
                 (integrator.method = \"path\") estimates whole paths and has none: remove output.passes or set \
                 integrator.method = \"photon\"",
            );
        }
        if let Some(env) = &self.environment
            && env.radiance.iter().any(|v| !(v.is_finite() && *v >= 0.0))
        {
            return bad("environment.radiance", "must be three finite numbers ≥ 0 (W/sr/m²)");
        }
        if let Some(env) = &self.environment {
            if env.map.is_some() && env.radiance.iter().any(|&v| v != 0.0) {
                return bad(
                    "environment.radiance",
                    "is given with `environment.map`: give one or the other (scale a map with `environment.intensity`)",
                );
            }
            if !(env.intensity.is_finite() && env.intensity >= 0.0) {
                return bad("environment.intensity", "must be a finite number ≥ 0");
            }
            if !env.rotation.is_finite() {
                return bad("environment.rotation", "must be a finite number of degrees");
            }
        }
        Ok(())
    }
}

/// The first item of `list` that an earlier one equals.
fn first_repeat<T: PartialEq>(list: &[T]) -> Option<&T> {
    list.iter()
        .enumerate()
        .find_map(|(i, a)| list[..i].contains(a).then_some(a))
}

#[cfg(test)]
mod tests {
    use super::*;

    fn write(name: &str, text: &str) -> PathBuf {
        let dir = std::env::temp_dir().join(format!("sl-config-test-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let p = dir.join(name);
        std::fs::write(&p, text).unwrap();
        p
    }

    fn check_err(text: &str, overrides: &[&str], expect: &[&str]) {
        // Named by content: tests run in parallel, and two must not share a file.
        let id = xxhash_rust::xxh3::xxh3_64(format!("{text}{overrides:?}").as_bytes());
        let p = write(&format!("c{id:016x}.toml"), text);
        let o: Vec<String> = overrides.iter().map(|s| s.to_string()).collect();
        let e = LoadedConfig::load(&p, &o).unwrap_err().to_string();
        for x in expect {
            assert!(e.contains(x), "error {e:?} lacks {x:?}");
        }
    }

    #[test]
    fn defaults_and_relative_paths() {
        let p = write("ok.toml", "scene = \"s.gltf\"\n[output]\nexr = \"out/a.exr\"\n");
        let c = LoadedConfig::load(&p, &[]).unwrap().config;
        assert_eq!(c.image.width, 320);
        assert_eq!(c.scene, p.parent().unwrap().join("s.gltf"));
        assert_eq!(c.output.exr.unwrap(), p.parent().unwrap().join("out/a.exr"));
        assert_eq!(c.integrator.method, Method::Photon);
    }

    #[test]
    fn overrides_apply_dotted_keys() {
        let p = write("ov.toml", "scene = \"s.gltf\"\n[image]\nwidth = 10\n");
        let o = vec![
            "image.width=64".to_string(),
            "integrator.method=path".into(),
            "seed=7".into(),
        ];
        let c = LoadedConfig::load(&p, &o).unwrap().config;
        assert_eq!(c.image.width, 64);
        assert_eq!(c.seed, 7);
    }

    #[test]
    fn secondary_within_is_checked() {
        for set in ["gather.secondary_within=-1", "gather.secondary_within=nan"] {
            check_err(
                "scene = \"s.gltf\"\n",
                &[set],
                &["gather.secondary_within", "lookup radii"],
            );
        }
        let p = write("sw.toml", "scene = \"s.gltf\"\n[gather]\nsecondary_within = 0\n");
        assert_eq!(LoadedConfig::load(&p, &[]).unwrap().config.gather.secondary_within, 0.0);
    }

    #[test]
    fn irradiance_cache_ranges_are_checked() {
        for (set, key) in [
            ("irradiance_cache.accuracy=0", "irradiance_cache.accuracy"),
            ("irradiance_cache.min_spacing=-1", "irradiance_cache.min_spacing"),
            ("irradiance_cache.max_spacing=0.5", "irradiance_cache.max_spacing"),
        ] {
            check_err(
                "scene = \"s.gltf\"\n[irradiance_cache]\nmin_spacing = 1.0\n",
                &[set],
                &[key],
            );
        }
        let p = write("cache.toml", "scene = \"s.gltf\"\n[gather]\nmode = \"cache\"\n");
        let c = LoadedConfig::load(&p, &[]).unwrap().config;
        assert_eq!(c.gather.mode, GatherMode::Cache);
        assert!(c.irradiance_cache.gradients);
    }

    #[test]
    fn errors_name_key_line_and_value() {
        check_err(
            "scene = \"s.gltf\"\n[image]\nwidht = 3\n",
            &[],
            &["3:1", "widht", "unknown field"],
        );
        check_err(
            "scene = \"s.gltf\"\n[image]\nwidth = 0\n",
            &[],
            &["image.width", "is 0"],
        );
        check_err("scene = \"s.gltf\"\n[image]\nheight = -5\n", &[], &["3:"]);
        check_err(
            "scene = \"s.gltf\"\n[split]\npilot_fraction = 1.5\n",
            &[],
            &["split.pilot_fraction"],
        );
        check_err("scene = \"s.gltf\"\n[photons]\nk = 0\n", &[], &["photons.k"]);
        check_err("scene = \"s.gltf\"\n", &["image.spp=0"], &["image.spp"]);
        check_err("scene = \"s.gltf\"\n", &["imagewidth"], &["key=value"]);
        check_err("scene = \"s.gltf\"\n", &["image.bogus=1"], &["bogus"]);
        check_err("[image]\nwidth = 3\n", &[], &["scene"]);
        check_err(
            "scene = \"s.gltf\"\n[integrator]\nmethod = \"pathh\"\n",
            &[],
            &["3:", "pathh"],
        );
    }

    /// The choices are deserialised into their enums: an unknown name is an
    /// error naming the key, its line and every allowed value.
    #[test]
    fn choices_name_the_key_and_the_allowed_values() {
        let cases = [
            ("[gather]\nmode = \"cached\"\n", "`gather.mode`", "`final` or `cache`"),
            (
                "[gather]\nselection = \"best\"\n",
                "`gather.selection`",
                "`count`, `fixed`, `contribution`",
            ),
            (
                "[gather]\ntarget = \"point\"\n",
                "`gather.target`",
                "`photon` or `voxel`",
            ),
            (
                "[split]\nvoxel_size = \"big\"\n",
                "`split.voxel_size`",
                "\"auto\" or a length in metres",
            ),
            (
                "[photons]\nradius = true\n",
                "`photons.radius`",
                "\"auto\" or a length in metres",
            ),
            (
                "[gather]\nexplicit = \"many\"\n",
                "`gather.explicit`",
                "\"auto\" or a whole number of rays per pixel",
            ),
            (
                "[gather]\nexplicit = -3\n",
                "`gather.explicit`",
                "\"auto\" or a whole number of rays per pixel",
            ),
        ];
        for (text, key, allowed) in cases {
            check_err(
                &format!("scene = \"s.gltf\"\n{text}"),
                &[],
                &["3:", key, allowed, "Fix this line"],
            );
        }
        check_err(
            "scene = \"s.gltf\"\n",
            &["gather.target=voxels"],
            &[
                "--set gather.target=voxels",
                "unknown variant `voxels`",
                "`photon` or `voxel`",
            ],
        );
        let p = write(
            "choices.toml",
            "scene = \"s.gltf\"\n[split]\nvoxel_size = 2\n[gather]\ntarget = \"voxel\"\n",
        );
        let c = LoadedConfig::load(&p, &["gather.selection=count".into()])
            .unwrap()
            .config;
        assert_eq!(c.split.voxel_size, Length::Metres(2.0));
        assert_eq!(c.photons.radius, Length::Auto);
        assert_eq!(
            (c.gather.selection, c.gather.target),
            (VoxelSelection::Count, ExplicitTarget::VoxelPoint)
        );
        let c = LoadedConfig::load(&p, &["gather.selection=\"tree\"".into()])
            .unwrap()
            .config;
        assert_eq!(c.gather.selection, VoxelSelection::Tree);
        let c = LoadedConfig::load(&p, &["gather.selection=\"auto\"".into()])
            .unwrap()
            .config;
        assert_eq!(c.gather.selection, VoxelSelection::Auto);
        // gather.explicit: "auto" by default, a bare or quoted word, or a count.
        assert_eq!(c.gather.explicit, ExplicitRays::Auto);
        for (set, rays) in [
            ("gather.explicit=auto", ExplicitRays::Auto),
            ("gather.explicit=\"auto\"", ExplicitRays::Auto),
            ("gather.explicit=230", ExplicitRays::PerPixel(230)),
        ] {
            let c = LoadedConfig::load(&p, &[set.into()]).unwrap().config;
            assert_eq!(c.gather.explicit, rays, "{set}");
            assert_eq!(
                c.gather.explicit.to_string(),
                set.split('=').nth(1).unwrap().trim_matches('"')
            );
        }
    }

    /// A value of the wrong type was reported by line and value only
    /// ("invalid type: string \"many\", expected u32"), not by the key.
    #[test]
    fn toml_type_errors_name_the_key() {
        check_err(
            "scene = \"s.gltf\"\n[photons]\nk = \"many\"\n",
            &[],
            &["3:5", "`photons.k`", "invalid type", "Fix this line"],
        );
        check_err("seed = \"one\"\nscene = \"s.gltf\"\n", &[], &["1:8", "`seed`"]);
    }
}
