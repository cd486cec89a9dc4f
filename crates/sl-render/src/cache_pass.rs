//! Placing the irradiance cache's records over the image: coarse-to-fine
//! passes over pixel grids (stride 32, 16, …, 1), each parallel, records
//! added in pixel order after each pass — so the cache, and the image, do
//! not depend on the thread count. A pixel centre gets a record where no
//! record of the earlier passes may be reused at its gather point.

use glam::Vec2;
use rayon::prelude::*;
use sl_gather::{
    CacheRecord, CacheSettings, FinalGather, GatherScratch, IrradianceCache, PhotonMaps, RayCounts, SampleState,
};
use sl_geometry::sampling::RandomStream;
use sl_scene::{Camera, Scene};

/// Random-stream purpose of the camera path that finds a record's position.
const PURPOSE_CACHE_PATH: u64 = 2;
/// Random-stream purpose of a record's gather and explicit rays.
const PURPOSE_CACHE_RECORD: u64 = 3;

thread_local! {
    static SCRATCH: std::cell::RefCell<GatherScratch> = std::cell::RefCell::new(GatherScratch::default());
}

/// What building the cache did.
#[derive(Clone, Debug, Default)]
pub struct CachePassStats {
    /// Rays traced for the records.
    pub rays: RayCounts,
    /// Records added by each pass, coarsest first.
    pub records_per_pass: Vec<usize>,
    /// The records as computed, before [`IrradianceCache::insert`] clamped
    /// their radii and gradients, in insertion order: inserting them again,
    /// pass by pass, rebuilds the same cache (a cache file stores them).
    pub computed: Vec<CacheRecord>,
}

/// The pixel strides of the passes: powers of two from the largest not
/// above `max_spacing` down to 1.
pub fn pass_strides(max_spacing: f32) -> Vec<u32> {
    let mut s = 1u32;
    while (2 * s) as f32 <= max_spacing.max(1.0) && s < 1 << 12 {
        s *= 2;
    }
    std::iter::successors(Some(s), |&s| (s > 1).then_some(s / 2)).collect()
}

/// What the cache's records are placed for: the scene and the maps they
/// gather from, the rays each record takes, and the image they serve.
#[derive(Clone, Copy)]
pub struct CacheJob<'a> {
    /// The scene.
    pub scene: &'a Scene,
    /// The camera whose pixels the records serve.
    pub camera: &'a Camera,
    /// The photon maps the records gather.
    pub maps: &'a PhotonMaps<'a>,
    /// Rays per record (`irradiance_cache.stratified` and `explicit`).
    pub record_gather: &'a FinalGather,
    /// Ward's settings.
    pub settings: CacheSettings,
    /// The image's width and height in pixels.
    pub size: (u32, u32),
    /// Seed of the records' random streams.
    pub seed: u64,
}

/// Builds the cache for `job`'s image; `on_pass` is called after each of
/// the [`pass_strides`].
pub fn build_cache(job: &CacheJob, on_pass: &(dyn Fn() + Sync)) -> (IrradianceCache, CachePassStats) {
    let CacheJob {
        scene,
        camera,
        maps,
        record_gather,
        settings,
        size: (width, height),
        seed,
    } = *job;
    let mut cache = IrradianceCache::new(settings);
    let mut stats = CachePassStats::default();
    let strides = pass_strides(settings.max_spacing);
    // Metres per pixel per metre of distance.
    let pixel_angle = 2.0 * (camera.yfov * 0.5).tan() / height as f32;
    for (pass, &s) in strides.iter().enumerate() {
        if crate::interrupt::requested() {
            break; // the caller discards the render
        }
        let pixels: Vec<u32> = (0..height)
            .step_by(s as usize)
            .flat_map(|y| (0..width).step_by(s as usize).map(move |x| (x, y)))
            .filter(|&(x, y)| pass == 0 || x % (2 * s) != 0 || y % (2 * s) != 0)
            .map(|(x, y)| y * width + x)
            .collect();
        // Where the pass needs records (gather points no record covers).
        let needed: Vec<_> = pixels
            .par_iter()
            .filter_map(|&i| {
                let centre = Vec2::new((i % width) as f32 + 0.5, (i / width) as f32 + 0.5);
                let ray = camera.generate_ray(centre, width, height);
                let mut rng = RandomStream::keyed(seed, PURPOSE_CACHE_PATH, i as u64);
                let (gp, length) = record_gather.gather_point(scene, &ray, &mut rng)?;
                // Covered over the whole pixel, not only at its centre: the
                // render's samples are jittered (0.75 px: to the corners).
                let footprint = length * pixel_angle;
                (!cache.covers(gp.hit.p, gp.n, 0.75 * footprint)).then_some((i, gp, footprint))
            })
            .collect();
        let records: Vec<(CacheRecord, RayCounts)> = needed
            .par_iter()
            .map(|(i, gp, footprint)| {
                let mut rng = RandomStream::keyed(seed, PURPOSE_CACHE_RECORD, *i as u64);
                let mut counts = RayCounts::default();
                let record = SCRATCH.with_borrow_mut(|scratch| {
                    let mut state = SampleState {
                        rng: &mut rng,
                        counts: &mut counts,
                        scratch,
                    };
                    record_gather.irradiance_record(scene, maps, gp, *footprint, settings.gradients, &mut state)
                });
                (record, counts)
            })
            .collect();
        stats.records_per_pass.push(records.len());
        cache.insert(records.into_iter().map(|(r, c)| {
            stats.rays.add(&c);
            stats.computed.push(r.clone());
            r
        }));
        on_pass();
    }
    (cache, stats)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn strides_halve_down_to_one() {
        assert_eq!(pass_strides(40.0), vec![32, 16, 8, 4, 2, 1]);
        assert_eq!(pass_strides(1.0), vec![1]);
        assert_eq!(pass_strides(0.5), vec![1]);
        assert_eq!(pass_strides(64.0), vec![64, 32, 16, 8, 4, 2, 1]);
    }
}
