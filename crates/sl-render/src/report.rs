//! The render report (`output.report`; README "The report"): what a render
//! built and left out, its counts and its seconds, as types serialised to
//! the JSON the README documents — counts as integers, seconds as numbers,
//! a part absent where the render had none of it (no `split` without a
//! split, no `tile` for a whole frame). A new figure is a field here, so
//! every place that fills the report must decide about it.
//!
//! Every part also reads back (`Deserialize`): pass 1's part
//! ([`Pass1Counts`], [`Pass1Seconds`] and its plan items) travels in photon
//! files, and `assemble` merges the tiles' reports into the frame's as
//! reports ([`Report::merge_tiles`]), not as JSON trees.

use crate::config::Method;
use crate::metrics::ImageError;
use crate::pipeline::PlanItem;
use serde::{Deserialize, Serialize};
use sl_gather::RayCounts;
use std::collections::BTreeMap;
use std::path::PathBuf;

/// One render's report, or a frame's assembled from its tiles' reports.
#[derive(Clone, Debug, Serialize, Deserialize)]
pub struct Report {
    /// The config file.
    pub config: PathBuf,
    /// The scene file.
    pub scene: PathBuf,
    /// The pass-2 integrator.
    pub method: Method,
    /// Image size and samples per pixel.
    pub image: ImageReport,
    /// The render's seed.
    pub seed: u64,
    /// Worker threads (`None`: a frame assembled from tiles, whose
    /// threads are each tile's, in `tiles`).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub threads: Option<usize>,
    /// Wall seconds per stage.
    pub seconds: Seconds,
    /// Each part of the pipeline, built or left out, and why.
    pub plan: Vec<PlanItem>,
    /// Photons, voxels, records, rays.
    pub counts: Counts,
    /// The importer's notes on the scene.
    pub notes: Vec<String>,
    /// Error against the reference, when one was given.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub error: Option<ErrorReport>,
    /// The tile, for `render --tile I/N`.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub tile: Option<TileReport>,
    /// The tiles a frame was assembled from (`secondlight assemble`).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub tiles: Option<TilesReport>,
}

impl Report {
    /// The frame's report from its tiles' (each with its `tile`, one
    /// render's bands — `tiles::assemble_tiles` checks that): the first
    /// tile's, with the seconds summed per stage and the counts of work
    /// summed ([`Counts::add_work`]; the other counts are pass 1's and the
    /// cache's, the same in every tile), a line per tile, and no `tile`
    /// or `threads` of its own. `None` for no tiles.
    pub fn merge_tiles(mut tiles: Vec<Report>) -> Option<Report> {
        tiles.sort_by_key(|r| r.tile.map(|t| t.index));
        let each: Vec<TileLine> = tiles
            .iter()
            .map(|r| TileLine {
                index: r.tile.map_or(0, |t| t.index),
                rows: r.tile.map_or([0, 0], |t| t.rows),
                threads: r.threads,
                seconds: r.seconds.total,
            })
            .collect();
        let mut rest = tiles.into_iter();
        let mut frame = rest.next()?;
        for r in rest {
            frame.seconds.add(&r.seconds);
            frame.counts.add_work(&r.counts);
        }
        if let Some(cache) = &mut frame.counts.irradiance_cache {
            // A per-pixel ratio of one tile is not the frame's; the sums are.
            cache.gather_rays_per_pixel = None;
        }
        (frame.tile, frame.threads) = (None, None);
        frame.tiles = Some(TilesReport {
            count: each.len(),
            seconds_slowest: each.iter().map(|t| t.seconds).fold(0.0, f64::max),
            note: TILES_NOTE.into(),
            each,
        });
        Some(frame)
    }
}

/// What [`TilesReport::note`] says.
const TILES_NOTE: &str = "seconds and the counts of rays, cache lookups, non-finite samples and irradiance records \
                          estimated are summed over the tiles; the other counts are pass 1's and the cache's, the \
                          same in every tile";

/// `tiles`: the tiles an assembled frame was made of.
#[derive(Clone, Debug, Serialize, Deserialize)]
pub struct TilesReport {
    /// How many.
    pub count: usize,
    /// Wall seconds of the slowest tile (the frame's time on a farm).
    pub seconds_slowest: f64,
    /// What was summed and what kept.
    pub note: String,
    /// Each tile, by index.
    pub each: Vec<TileLine>,
}

/// `tiles.each`: one tile's render.
#[derive(Clone, Copy, Debug, Serialize, Deserialize)]
pub struct TileLine {
    /// Which tile.
    pub index: u32,
    /// Its pixel rows, `[start, end)`.
    pub rows: [u32; 2],
    /// Its worker threads.
    pub threads: Option<usize>,
    /// Its wall seconds.
    pub seconds: f64,
}

/// `image`: the film rendered.
#[derive(Clone, Copy, Debug, Serialize, Deserialize)]
pub struct ImageReport {
    /// Pixels across.
    pub width: u32,
    /// Pixels down.
    pub height: u32,
    /// Camera rays per pixel.
    pub spp: u32,
}

/// `error`: the image against the reference.
#[derive(Clone, Debug, Serialize, Deserialize)]
pub struct ErrorReport {
    /// Relative mean squared error.
    pub relmse: f64,
    /// Root mean squared error.
    pub rmse: f64,
    /// Structural similarity of the tone-mapped luminance.
    pub ssim: f64,
    /// The reference EXR.
    pub reference: Option<PathBuf>,
}

impl ErrorReport {
    /// The report of `e` against the reference `reference`.
    pub fn of(e: &ImageError, reference: Option<PathBuf>) -> Self {
        let ImageError { relmse, rmse, ssim } = *e;
        Self {
            relmse,
            rmse,
            ssim,
            reference,
        }
    }
}

/// `tile`: which band of the image this render holds.
#[derive(Clone, Copy, Debug, Serialize, Deserialize)]
pub struct TileReport {
    /// Which tile, `0..count`.
    pub index: u32,
    /// How many tiles the image is split into.
    pub count: u32,
    /// Its pixel rows, `[start, end)`.
    pub rows: [u32; 2],
}

/// `seconds`: wall seconds of each stage that ran, and `total`.
#[derive(Clone, Debug, Default, Serialize, Deserialize)]
pub struct Seconds {
    /// Loading the scene (0 when a batch's earlier job loaded it).
    pub load: f64,
    /// Pass 1's stages (photon mapping only; 0 when pass 1 was reused or read).
    #[serde(flatten)]
    pub pass1: Option<Pass1Seconds>,
    /// Reading or reusing pass 1 (`photons.load`, a batch).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub pass1_load: Option<f64>,
    /// Learning the visibility table (`gather.selection = "visibility"`).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub visibility: Option<f64>,
    /// The allocation pilot of `gather.explicit = "auto"`.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub explicit_share: Option<f64>,
    /// Building the irradiance cache (0 when reused or read).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub cache: Option<f64>,
    /// Reading the irradiance cache (`irradiance_cache.load`).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub cache_load: Option<f64>,
    /// Pass 2 over the film.
    pub render: f64,
    /// Writing the outputs (and rendering the AOVs).
    pub output: f64,
    /// The whole render.
    pub total: f64,
}

impl Seconds {
    /// Adds `other`'s seconds stage by stage (a stage either ran has the
    /// sum of both); every field is named, so a new stage must say how it
    /// adds.
    pub fn add(&mut self, other: &Seconds) {
        let Seconds {
            load,
            pass1,
            pass1_load,
            visibility,
            explicit_share,
            cache,
            cache_load,
            render,
            output,
            total,
        } = other;
        for (a, b) in [
            (&mut self.load, load),
            (&mut self.render, render),
            (&mut self.output, output),
            (&mut self.total, total),
        ] {
            *a += b;
        }
        for (a, b) in [
            (&mut self.pass1_load, pass1_load),
            (&mut self.visibility, visibility),
            (&mut self.explicit_share, explicit_share),
            (&mut self.cache, cache),
            (&mut self.cache_load, cache_load),
        ] {
            add_present(a, *b, |a, b| *a += b);
        }
        add_present(&mut self.pass1, *pass1, |a, b| {
            let Pass1Seconds {
                photons,
                split,
                precompute,
            } = b;
            (a.photons, a.split, a.precompute) = (a.photons + photons, a.split + split, a.precompute + precompute);
        });
    }

    /// Every stage's seconds by its name in the report.
    pub fn by_stage(&self) -> BTreeMap<String, f64> {
        let value = serde_json::to_value(self).unwrap_or_default();
        let stages = value.as_object().into_iter().flatten();
        stages.filter_map(|(k, v)| Some((k.clone(), v.as_f64()?))).collect()
    }
}

/// Pass 1's seconds, as traced.
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct Pass1Seconds {
    /// Tracing photons.
    pub photons: f64,
    /// The low/high-energy split.
    pub split: f64,
    /// Placing the precomputed-irradiance records.
    pub precompute: f64,
}

/// `counts`: what the render traced, stored and built.
#[derive(Clone, Debug, Default, Serialize, Deserialize)]
pub struct Counts {
    /// Triangles in the scene.
    pub triangles: usize,
    /// Lights in the scene.
    pub lights: usize,
    /// Rays traced in pass 2 (and by the cache's records).
    pub rays: RayReport,
    /// Samples dropped because they were not finite.
    pub nonfinite_samples: u64,
    /// A progressive render's passes.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub passes: Option<PassCounts>,
    /// Pass 1's photons and split (photon mapping only).
    #[serde(flatten)]
    pub pass1: Option<Pass1Counts>,
    /// Precomputed-irradiance records this process estimated (at their
    /// first lookup): work, summed over tiles.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub records_estimated: Option<usize>,
    /// The irradiance cache (`gather.mode = "cache"`).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub irradiance_cache: Option<CacheCounts>,
    /// The visibility table (`gather.selection = "visibility"`).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub visibility: Option<VisibilityCounts>,
    /// The explicit rays' share (`gather.explicit = "auto"`).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub explicit_share: Option<ShareCounts>,
}

impl Counts {
    /// Adds the work `other` (another tile of the same render) did: rays,
    /// non-finite samples, irradiance records estimated, cache lookups and
    /// fallbacks. The other counts describe the scene, pass 1 and the cache,
    /// the same in every tile, and stay; every field is named, so a new
    /// count must say which it is.
    pub fn add_work(&mut self, other: &Counts) {
        let Counts {
            triangles: _,
            lights: _,
            rays,
            nonfinite_samples,
            passes: _,
            pass1: _,
            records_estimated,
            irradiance_cache,
            visibility: _,
            explicit_share: _,
        } = other;
        self.rays.by_kind.add(&rays.by_kind);
        self.rays.total += rays.total;
        self.nonfinite_samples += nonfinite_samples;
        if let (Some(a), Some(b)) = (&mut self.records_estimated, records_estimated) {
            *a += b;
        }
        if let (Some(a), Some(b)) = (&mut self.irradiance_cache, irradiance_cache) {
            for (a, b) in [(&mut a.lookups, b.lookups), (&mut a.fallbacks, b.fallbacks)] {
                if let (Some(a), Some(b)) = (a, b) {
                    *a += b;
                }
            }
        }
    }

    /// Pass 1's split figures, when a split was made.
    pub fn split(&self) -> Option<&SplitCounts> {
        self.pass1.as_ref()?.split.as_ref()
    }
}

/// `counts.rays`: rays by kind (camera, bounce, shadow, gather, explicit,
/// explicit_missed) and their `total`.
#[derive(Clone, Copy, Debug, Default, Serialize, Deserialize)]
pub struct RayReport {
    /// Rays by kind.
    #[serde(flatten)]
    pub by_kind: RayCounts,
    /// All of them.
    pub total: u64,
}

impl From<&RayCounts> for RayReport {
    fn from(r: &RayCounts) -> Self {
        Self {
            by_kind: *r,
            total: r.total(),
        }
    }
}

/// `counts.passes`: a progressive render's passes.
#[derive(Clone, Copy, Debug, Serialize, Deserialize)]
pub struct PassCounts {
    /// Passes in the image.
    pub total: u32,
    /// Of those, passes read from the checkpoint.
    pub resumed: u32,
    /// Samples per pixel in all.
    pub spp_total: u64,
}

/// Pass 1's counts: `counts.photons` and `counts.split`.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Pass1Counts {
    /// The photon maps.
    pub photons: PhotonCounts,
    /// The learned emission (`photons.emission = "importance"`).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub emission: Option<EmissionCounts>,
    /// The split, when one was made.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub split: Option<SplitCounts>,
}

/// `counts.photons`.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct PhotonCounts {
    /// The global map.
    pub global: MapCounts,
    /// The caustic map.
    pub caustic: MapCounts,
    /// Photons per density estimate.
    pub k: usize,
    /// The estimate's largest radius (m).
    pub max_radius: f64,
    /// Precomputed-irradiance records placed.
    pub precomputed_records: usize,
}

/// `counts.emission`: what importance-driven emission learned.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct EmissionCounts {
    /// `photons.emission`.
    pub rule: String,
    /// The camera pilot's landings (importance points).
    pub importance_points: usize,
    /// Their reception radius (m).
    pub reception_radius: f64,
    /// Pilot photons emitted to learn from.
    pub pilot_photons: u64,
    /// Lights with a learned emission (the others emit by power).
    pub guided_lights: usize,
    /// Share of uniformly emitted pilot photons the camera receives.
    pub received_share_uniform: f64,
    /// Share of the global map's stored photons the camera receives.
    pub received_share: f64,
}

/// One photon map's photons.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct MapCounts {
    /// Photons emitted.
    pub emitted: u64,
    /// Photons stored.
    pub stored: usize,
}

/// `counts.split`: the paper's figures of the low/high-energy split.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct SplitCounts {
    /// Voxel edge (m).
    pub voxel_size: f64,
    /// The `Eavg` used (W/m²).
    pub eavg: f64,
    /// `split.eavg`: "importance" or "scene".
    pub eavg_rule: String,
    /// Eq. 2's `Eavg` over all surfaces.
    pub eavg_scene: f64,
    /// The camera-importance `Eavg` (`null`: not measured).
    pub eavg_importance: Option<f64>,
    /// `Emax` (W/m²).
    pub emax: f64,
    /// A voxel's flux threshold, `Emax · A`.
    pub threshold_flux: f64,
    /// Eq. 1's `cmax` from the mean photon flux; `"inf"` when infinite.
    #[serde(with = "number_or_inf")]
    pub cmax: f64,
    /// High-energy voxels.
    pub high_voxels: usize,
    /// Photons in the high-energy map.
    pub high_photons: usize,
    /// Photons in the low-energy map.
    pub low_photons: usize,
}

/// Adds `b` into `a` with `add` where both are present; `a` takes `b` where
/// only `b` is (a stage one tile ran and another did not).
fn add_present<T>(a: &mut Option<T>, b: Option<T>, add: impl FnOnce(&mut T, T)) {
    match (a.as_mut(), b) {
        (Some(a), Some(b)) => add(a, b),
        (None, Some(b)) => *a = Some(b),
        (_, None) => {}
    }
}

/// A number that JSON cannot hold when infinite: `"inf"` then.
mod number_or_inf {
    use serde::{Deserialize, Deserializer, Serializer};

    pub fn serialize<S: Serializer>(v: &f64, s: S) -> Result<S::Ok, S::Error> {
        if v.is_finite() {
            s.serialize_f64(*v)
        } else {
            s.serialize_str("inf")
        }
    }

    #[derive(Deserialize)]
    #[serde(untagged)]
    enum NumberOrWord {
        Number(f64),
        Word(String),
    }

    pub fn deserialize<'de, D: Deserializer<'de>>(d: D) -> Result<f64, D::Error> {
        match NumberOrWord::deserialize(d)? {
            NumberOrWord::Number(v) => Ok(v),
            NumberOrWord::Word(w) if w == "inf" => Ok(f64::INFINITY),
            NumberOrWord::Word(w) => Err(serde::de::Error::custom(format!("`{w}` is not a number or \"inf\""))),
        }
    }
}

/// `counts.irradiance_cache`.
#[derive(Clone, Debug, Default, Serialize, Deserialize)]
pub struct CacheCounts {
    /// Records in the cache.
    pub records: usize,
    /// Records placed by each coarse-to-fine pass.
    pub records_per_pass: Vec<usize>,
    /// Rays the records traced.
    pub record_rays: u64,
    /// Lookups by camera samples (after the render).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub lookups: Option<u64>,
    /// Lookups no record could serve (gathered at the pixel).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub fallbacks: Option<u64>,
    /// Gather and explicit rays per pixel, records' and fallbacks' together.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub gather_rays_per_pixel: Option<f64>,
}

/// `counts.explicit_share`: what the allocation pilot measured and chose
/// (`sl_gather::ExplicitShare`).
#[derive(Clone, Copy, Debug, Serialize, Deserialize)]
pub struct ShareCounts {
    /// Pilot gather points that gathered.
    pub points: usize,
    /// One gather ray's standard deviation (luminance).
    pub low_sigma: f64,
    /// One explicit ray's.
    pub high_sigma: f64,
    /// The optimal explicit rays per gather ray, unrounded (none: the low
    /// part had no variance, so no share is too large).
    pub optimum: Option<f64>,
    /// Explicit rays per gather ray, as taken.
    pub per_gather_ray: u32,
}

/// `counts.visibility`: the visibility table.
#[derive(Clone, Copy, Debug, Serialize, Deserialize)]
pub struct VisibilityCounts {
    /// Regions of gather points.
    pub regions: usize,
    /// Learning draws (walks that ended at culled children and photons
    /// rejected before tracing included).
    pub rays: u64,
    /// Of those, rays that reached their photon.
    pub hits: u64,
    /// Draws per region.
    pub rays_per_region: u32,
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn an_infinite_cmax_reads_back_from_its_word() {
        let split = SplitCounts {
            voxel_size: 0.5,
            eavg: 1.0,
            eavg_rule: "scene".into(),
            eavg_scene: 1.0,
            eavg_importance: None,
            emax: f64::INFINITY,
            threshold_flux: 2.0,
            cmax: f64::INFINITY,
            high_voxels: 0,
            high_photons: 0,
            low_photons: 9,
        };
        let text = serde_json::to_string(&split).unwrap();
        assert!(
            text.contains("\"cmax\":\"inf\"") && text.contains("\"eavg_importance\":null"),
            "{text}"
        );
        // Pass 1's part of a photon file reads back as written.
        let counts = Pass1Counts {
            photons: PhotonCounts {
                global: MapCounts { emitted: 10, stored: 9 },
                caustic: MapCounts { emitted: 0, stored: 0 },
                k: 50,
                max_radius: 0.25,
                precomputed_records: 3,
            },
            emission: None,
            split: Some(SplitCounts { emax: 3.0, ..split }),
        };
        let back: Pass1Counts = serde_json::from_str(&serde_json::to_string(&counts).unwrap()).unwrap();
        assert_eq!(back, counts);
    }

    /// Tile `index` of 2: `rows` rays of each kind, its own seconds, a
    /// cache with `lookups`, and `records` irradiance records estimated.
    fn tile(index: u32, rays: u64, lookups: u64, records: usize) -> Report {
        let by_kind = RayCounts {
            camera: rays,
            shadow: 2 * rays,
            ..Default::default()
        };
        Report {
            config: "c.toml".into(),
            scene: "s.gltf".into(),
            method: Method::Photon,
            image: ImageReport {
                width: 4,
                height: 32,
                spp: 1,
            },
            seed: 1,
            threads: Some(2 + index as usize),
            seconds: Seconds {
                load: 0.5,
                pass1_load: Some(0.25),
                cache: (index == 1).then_some(1.0),
                render: 1.0 + index as f64,
                total: 2.0 + index as f64,
                ..Default::default()
            },
            plan: Vec::new(),
            counts: Counts {
                triangles: 12,
                lights: 1,
                rays: RayReport::from(&by_kind),
                nonfinite_samples: index as u64,
                records_estimated: Some(records),
                irradiance_cache: Some(CacheCounts {
                    records: 40,
                    lookups: Some(lookups),
                    fallbacks: Some(1),
                    gather_rays_per_pixel: Some(3.5),
                    ..Default::default()
                }),
                ..Default::default()
            },
            notes: Vec::new(),
            error: None,
            tile: Some(TileReport {
                index,
                count: 2,
                rows: [16 * index, 16 * index + 16],
            }),
            tiles: None,
        }
    }

    #[test]
    fn tiles_merge_into_a_frame_with_work_summed_and_the_rest_kept() {
        let frame = Report::merge_tiles(vec![tile(1, 30, 7, 5), tile(0, 10, 3, 4)]).unwrap();
        let c = &frame.counts;
        assert_eq!(
            (c.rays.by_kind.camera, c.rays.by_kind.shadow, c.rays.total),
            (40, 80, 120)
        );
        assert_eq!((c.nonfinite_samples, c.records_estimated), (1, Some(9)));
        let cache = c.irradiance_cache.as_ref().unwrap();
        assert_eq!((cache.records, cache.lookups, cache.fallbacks), (40, Some(10), Some(2)));
        assert_eq!(
            cache.gather_rays_per_pixel, None,
            "a tile's per-pixel ratio is not the frame's"
        );
        assert_eq!(c.triangles, 12);
        let s = &frame.seconds;
        assert_eq!((s.load, s.render, s.total, s.pass1_load), (1.0, 3.0, 5.0, Some(0.5)));
        assert_eq!(s.cache, Some(1.0), "a stage one tile ran is in the frame's");
        let tiles = frame.tiles.as_ref().unwrap();
        assert_eq!((tiles.count, tiles.seconds_slowest), (2, 3.0));
        let order: Vec<_> = tiles.each.iter().map(|t| (t.index, t.rows, t.threads)).collect();
        assert_eq!(order, [(0, [0, 16], Some(2)), (1, [16, 32], Some(3))]);
        // As JSON: no tile or threads of its own, and it reads back.
        let v = serde_json::to_value(&frame).unwrap();
        assert!(v.get("tile").is_none() && v.get("threads").is_none(), "{v}");
        assert_eq!(v["counts"]["rays"]["total"], 120);
        let back: Report = serde_json::from_value(v).unwrap();
        assert_eq!(back.tiles.unwrap().each.len(), 2);
        assert!(Report::merge_tiles(Vec::new()).is_none());
    }

    #[test]
    fn absent_parts_are_left_out_and_stages_listed_by_name() {
        let seconds = Seconds {
            load: 1.0,
            render: 2.0,
            output: 0.5,
            total: 3.5,
            ..Default::default()
        };
        let v = serde_json::to_value(&seconds).unwrap();
        let keys: Vec<&str> = v.as_object().unwrap().keys().map(String::as_str).collect();
        assert_eq!(keys, ["load", "output", "render", "total"]);
        assert_eq!(seconds.by_stage()["total"], 3.5);
        let with_pass1 = Seconds {
            pass1: Some(Pass1Seconds {
                photons: 0.25,
                split: 0.0,
                precompute: 0.125,
            }),
            ..seconds
        };
        assert_eq!(with_pass1.by_stage()["photons"], 0.25);
        let v = serde_json::to_value(Counts::default()).unwrap();
        let keys: Vec<&str> = v.as_object().unwrap().keys().map(String::as_str).collect();
        assert_eq!(keys, ["lights", "nonfinite_samples", "rays", "triangles"]);
    }
}
