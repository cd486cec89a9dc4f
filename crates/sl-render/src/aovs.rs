//! Auxiliary images (AOVs) for denoisers and compositing, written as extra
//! channels of the output EXR: `albedo.{R,G,B}`, `normal.{X,Y,Z}` and
//! `depth.Z` beside the beauty image's `R, G, B` (one part, channels named
//! `layer.channel`, the layout Blender, Nuke and OpenImageIO list as
//! layers).
//!
//! They are rendered in a pass of their own — the same camera sampling
//! (`image.spp` box-filtered samples per pixel) from random streams of
//! their own purpose — so asking for them never changes a bit of the
//! beauty image. What a sample sees is sl-gather's [`surface_features`]
//! (Open Image Denoise's conventions: through mirrors and glass, the
//! surface behind; world-space normals facing the camera; 0 where nothing
//! diffuse is seen). Depth is the camera-ray distance to the first surface
//! in metres, averaged over the samples that hit one; `+inf` where none did.

use crate::film::{Film, sample_rows};
use glam::Vec3;
use sl_gather::{RayCounts, surface_features};
use sl_geometry::sampling::RandomStream;
use sl_scene::{Camera, Scene};

/// Random-stream purpose of the AOV samples (see `RandomStream::keyed`).
pub const PURPOSE_AOV: u64 = 5;

/// An auxiliary image.
#[derive(Clone, Copy, Debug, PartialEq, Eq, serde::Deserialize, serde::Serialize)]
#[serde(rename_all = "lowercase")]
pub enum Aov {
    /// Reflectance at the first diffuse hit (through specular chains).
    Albedo,
    /// World-space shading normal at the first diffuse hit.
    Normal,
    /// Distance to the first surface along the camera ray (metres).
    Depth,
}

impl Aov {
    /// The layer name (`[output] aovs` spelling).
    pub fn name(self) -> &'static str {
        match self {
            Aov::Albedo => "albedo",
            Aov::Normal => "normal",
            Aov::Depth => "depth",
        }
    }

    /// The EXR channel names of the layer, one per used component of its
    /// film's pixels (x, y, z).
    pub fn channels(self) -> &'static [&'static str] {
        match self {
            Aov::Albedo => &["albedo.R", "albedo.G", "albedo.B"],
            Aov::Normal => &["normal.X", "normal.Y", "normal.Z"],
            Aov::Depth => &["depth.Z"],
        }
    }
}

/// One rendered auxiliary image (depth in the pixels' `x`).
#[derive(Clone, Debug, PartialEq)]
pub struct AovImage {
    /// Which.
    pub aov: Aov,
    /// Its pixels, the size of the beauty film.
    pub film: Film,
}

/// What the AOV pass needs of the render: the scene and camera, the image
/// size, samples and seed, the rows to render and the specular budget.
pub struct AovPass<'a> {
    /// The scene.
    pub scene: &'a Scene,
    /// The camera (the job's: re-framed when the scene has none).
    pub camera: &'a Camera,
    /// Image width and height.
    pub size: (u32, u32),
    /// The pixel rows (a tile's band, or the whole image).
    pub rows: std::ops::Range<u32>,
    /// Samples per pixel.
    pub spp: u32,
    /// The config's seed.
    pub seed: u64,
    /// `integrator.max_depth`: the longest specular chain followed.
    pub max_depth: u32,
}

/// Renders each of `aovs` over `pass.rows` (on the current rayon pool).
pub fn render_aovs(pass: &AovPass, aovs: &[Aov]) -> Vec<AovImage> {
    let (w, h) = pass.size;
    aovs.iter()
        .map(|&aov| {
            // Every AOV draws the same streams, so all see the same samples.
            let stream = |i: u64| RandomStream::keyed(pass.seed, PURPOSE_AOV, i);
            let sample = |p, rng: &mut RandomStream, _: &mut RayCounts| {
                let ray = pass.camera.generate_ray(p, w, h);
                let f = surface_features(pass.scene, &ray, pass.max_depth, rng);
                match aov {
                    Aov::Albedo => f.albedo,
                    Aov::Normal => f.normal,
                    // Distance and a hit count, so misses do not average in.
                    Aov::Depth => f.depth.map_or(Vec3::ZERO, |d| Vec3::new(d, 1.0, 0.0)),
                }
            };
            let (sums, _, _) =
                sample_rows::<RayCounts, Vec3, _>(w, h, pass.rows.clone(), pass.spp, stream, sample, &|| {});
            let mut film = Film::new(sums.width, sums.height);
            for (p, s) in film.pixels.iter_mut().zip(&sums.pixels) {
                *p = match aov {
                    Aov::Depth if s.y > 0.0 => Vec3::new((s.x / s.y) as f32, 0.0, 0.0),
                    Aov::Depth => Vec3::new(f32::INFINITY, 0.0, 0.0),
                    _ => (*s / pass.spp as f64).as_vec3(),
                };
            }
            AovImage { aov, film }
        })
        .collect()
}
