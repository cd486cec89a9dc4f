//! The film: a linear RGB float image, and the tile loop that fills it in
//! parallel, deterministically.

use glam::{Vec2, Vec3};
use rayon::prelude::*;
use sl_geometry::sampling::RandomStream;

/// A linear RGB image, row-major from the top-left pixel.
#[derive(Clone, Debug, PartialEq)]
pub struct Film {
    /// Width in pixels.
    pub width: u32,
    /// Height in pixels.
    pub height: u32,
    /// Pixels, `width × height`.
    pub pixels: Vec<Vec3>,
}

impl Film {
    /// A black image.
    pub fn new(width: u32, height: u32) -> Self {
        Self {
            width,
            height,
            pixels: vec![Vec3::ZERO; width as usize * height as usize],
        }
    }

    /// Pixel `(x, y)`.
    pub fn get(&self, x: u32, y: u32) -> Vec3 {
        self.pixels[(y * self.width + x) as usize]
    }
}

/// Edge of the square tiles work is split into.
pub const TILE: u32 = 16;

/// Random-stream purpose of camera samples (see [`RandomStream::keyed`]).
pub const PURPOSE_CAMERA: u64 = 1;

/// Where a pixel's samples draw their numbers (`image.sampler`).
/// Independent is the default. The Sobol sampler lowers the split's relMSE
/// by 17–70 % at equal time on the bias scenes (2 seeds each), and the
/// photon furnace's 10 % excess with it was NEE fireflies beside its
/// emitting walls (gone with emitters sampled by solid angle). But with
/// Sobol the bias table's narrow-spot traditional ×4 row fails, 1.0125 ±
/// 0.0046 at its cap of 64 renders (independent: 0.9957 ± 0.0040). That is
/// noise, not bias: at one photon map, camera seeds 101–124 give the same
/// image mean with either sampler (0.06122 ± 0.00032 against 0.06123 ±
/// 0.00036), where seeds 1–16, the table's, gave 0.06193 against 0.06034;
/// a render there is noisy by ±3.6 %, and every row of a scene takes the
/// same camera seeds. A default that fails a row of the table by its
/// seeds' luck waits for a quieter gather of small bright patches.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, serde::Deserialize, serde::Serialize)]
#[serde(rename_all = "lowercase")]
pub enum Sampler {
    /// Owen-scrambled Sobol points keyed by (seed, pixel, sample,
    /// dimension): stratified over a pixel's samples in every decision
    /// the integrators lay out (`RandomStream::sobol`).
    Sobol,
    /// Independent PCG streams, one per pixel.
    #[default]
    Independent,
}

impl Sampler {
    /// The config's name for it.
    pub fn name(self) -> &'static str {
        match self {
            Sampler::Sobol => "sobol",
            Sampler::Independent => "independent",
        }
    }
}

/// The random streams of a film's pixels: a seed and a sampler.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct PixelStreams {
    /// The render's seed.
    pub seed: u64,
    /// The sampler.
    pub sampler: Sampler,
}

impl PixelStreams {
    /// The stream of pixel `index` (in the whole image) for `purpose`, for
    /// its `samples` samples from `first_sample` (progressive passes go on
    /// where the ones before stopped); an independent stream is keyed by
    /// `stream_index` instead, as it always was.
    pub fn stream(&self, purpose: u64, (index, stream_index): (u64, u64), samples: (u32, u32)) -> RandomStream {
        match self.sampler {
            Sampler::Sobol => RandomStream::sobol(self.seed, purpose, index, samples),
            Sampler::Independent => RandomStream::keyed(self.seed, purpose, stream_index),
        }
    }
}

/// What sampling one pixel returns: the sum of finite samples and the
/// number of non-finite ones discarded.
#[derive(Clone, Copy, Debug, Default)]
pub struct PixelSum {
    /// Sum of finite sample values (f64, per DESIGN: sums accumulate in f64).
    pub sum: glam::DVec3,
    /// Non-finite samples left out of the sum.
    pub nonfinite: u64,
}

/// Renders every pixel with `spp` samples of `sample(film_position, rng,
/// stats)`, tile by tile in parallel. Each pixel has its own random stream
/// keyed by `(seed, PURPOSE_CAMERA, pixel index)` (a Sobol sampler or an
/// independent stream, as `streams` says) and statistics are merged in
/// tile order, so the image and the statistics are bit-identical at any
/// thread count. `on_tile` is called after each tile (for progress).
/// A non-finite sample counts as zero and is reported in the returned count.
/// Once [`crate::interrupt::requested`], remaining tiles are skipped (the
/// caller checks the flag and discards the film).
pub fn render_tiles<S, F>(
    width: u32,
    height: u32,
    spp: u32,
    streams: PixelStreams,
    sample: F,
    on_tile: &(dyn Fn() + Sync),
) -> (Film, S, u64)
where
    S: Default + Send + MergeStats,
    F: Fn(Vec2, &mut RandomStream, &mut S) -> Vec3 + Sync,
{
    let (sums, stats, nonfinite) = render_rows(width, height, 0..height, spp, streams, sample, on_tile);
    (sums.beauty::<Vec3>(spp as f64), stats, nonfinite)
}

/// [`render_tiles`] for the pixel rows `rows` of a `width × height` image
/// only, and for any kind of sample (the beauty RGB, or the method's
/// passes beside it): returns the band's pixel sums (`width × rows.len()`,
/// its first row is image row `rows.start`). Its pixels equal those of the
/// whole image bit for bit — streams are keyed by the pixel's index in the
/// whole image and the tile grid is the whole image's (clipped to the
/// band) — which is what makes `render --tile` + `assemble` equal a full
/// render.
pub fn render_rows<S, V, F>(
    width: u32,
    height: u32,
    rows: std::ops::Range<u32>,
    spp: u32,
    streams: PixelStreams,
    sample: F,
    on_tile: &(dyn Fn() + Sync),
) -> (SampleSums<V::Sum>, S, u64)
where
    S: Default + Send + MergeStats,
    V: FilmSample,
    F: Fn(Vec2, &mut RandomStream, &mut S) -> V + Sync,
{
    let stream = |index| streams.stream(PURPOSE_CAMERA, (index, index), (0, spp));
    sample_rows(width, height, rows, spp, stream, sample, on_tile)
}

/// What a camera sample gives the film: the beauty RGB alone, or more
/// (the method's passes beside it). A sample joins its pixel's sum when its
/// beauty value is finite; otherwise the whole sample is dropped and
/// counted.
pub trait FilmSample: Copy {
    /// A pixel's sum of samples (f64, per DESIGN: sums accumulate in f64).
    type Sum: Copy + Default + Send;
    /// The beauty value.
    fn beauty(&self) -> Vec3;
    /// Adds the sample to `sum`.
    fn accumulate(&self, sum: &mut Self::Sum);
    /// The beauty value's sum in `sum`.
    fn beauty_sum(sum: &Self::Sum) -> glam::DVec3;
}

impl FilmSample for Vec3 {
    type Sum = glam::DVec3;

    #[inline]
    fn beauty(&self) -> Vec3 {
        *self
    }

    #[inline]
    fn accumulate(&self, sum: &mut glam::DVec3) {
        *sum += self.as_dvec3();
    }

    #[inline]
    fn beauty_sum(sum: &glam::DVec3) -> glam::DVec3 {
        *sum
    }
}

/// Per-pixel sums of samples (f64) over a band of pixel rows, as
/// [`sample_rows`] returns them.
#[derive(Clone, Debug, PartialEq)]
pub struct SampleSums<T = glam::DVec3> {
    /// Width in pixels.
    pub width: u32,
    /// Rows in the band.
    pub height: u32,
    /// Sums of finite samples, `width × height`, row-major.
    pub pixels: Vec<T>,
}

impl<T> SampleSums<T> {
    /// The beauty image of sums of samples of kind `V`: each pixel's sum
    /// over `n` samples, as f32.
    pub fn beauty<V: FilmSample<Sum = T>>(&self, n: f64) -> Film {
        self.film(|s| V::beauty_sum(s) / n)
    }

    /// Adds `other`'s sums pixel by pixel (a later progressive pass over
    /// the same band).
    pub fn add(&mut self, other: &Self)
    where
        T: Copy + std::ops::AddAssign,
    {
        for (a, b) in self.pixels.iter_mut().zip(&other.pixels) {
            *a += *b;
        }
    }

    /// An image of one value per pixel, `value(sum)` as f32.
    pub fn film(&self, value: impl Fn(&T) -> glam::DVec3) -> Film {
        Film {
            width: self.width,
            height: self.height,
            pixels: self.pixels.iter().map(|s| value(s).as_vec3()).collect(),
        }
    }
}

/// The tile loop of [`render_rows`], returning each pixel's *sum* of `spp`
/// samples, with pixel `index` (in the whole image) drawing from the stream
/// `stream(index)`: progressive passes (`progressive`) key their streams
/// by pass as well. Each sample starts with
/// [`RandomStream::start_pixel_sample`] and its film position.
pub fn sample_rows<S, V, F>(
    width: u32,
    height: u32,
    rows: std::ops::Range<u32>,
    spp: u32,
    stream: impl Fn(u64) -> RandomStream + Sync,
    sample: F,
    on_tile: &(dyn Fn() + Sync),
) -> (SampleSums<V::Sum>, S, u64)
where
    S: Default + Send + MergeStats,
    V: FilmSample,
    F: Fn(Vec2, &mut RandomStream, &mut S) -> V + Sync,
{
    let rows = rows.start.min(height)..rows.end.min(height);
    let tiles_x = width.div_ceil(TILE);
    let tiles: Vec<(u32, u32)> = (rows.start / TILE..rows.end.div_ceil(TILE))
        .flat_map(|ty| (0..tiles_x).map(move |tx| (tx, ty)))
        .collect();
    let results: Vec<TileResult<S, V::Sum>> = tiles
        .par_iter()
        .map(|&(tx, ty)| {
            let mut stats = S::default();
            let mut nonfinite = 0u64;
            let mut out = Vec::with_capacity((TILE * TILE) as usize);
            let band = if crate::interrupt::requested() {
                0..0
            } else {
                (ty * TILE).max(rows.start)..((ty + 1) * TILE).min(rows.end)
            };
            for y in band {
                for x in tx * TILE..((tx + 1) * TILE).min(width) {
                    let index = y * width + x;
                    let mut rng = stream(index as u64);
                    let mut sum = V::Sum::default();
                    for s in 0..spp {
                        rng.start_pixel_sample(s);
                        let film = Vec2::new(x as f32, y as f32) + rng.uniform2();
                        let l = sample(film, &mut rng, &mut stats);
                        if l.beauty().is_finite() {
                            l.accumulate(&mut sum);
                        } else {
                            nonfinite += 1;
                        }
                    }
                    out.push(((y - rows.start) * width + x, sum));
                }
            }
            on_tile();
            TileResult {
                pixels: out,
                stats,
                nonfinite,
            }
        })
        .collect();
    let mut sums = SampleSums {
        width,
        height: rows.end - rows.start,
        pixels: vec![V::Sum::default(); width as usize * (rows.end - rows.start) as usize],
    };
    let mut stats = S::default();
    let mut nonfinite = 0;
    for r in results {
        for (i, v) in r.pixels {
            sums.pixels[i as usize] = v;
        }
        stats.merge(r.stats);
        nonfinite += r.nonfinite;
    }
    (sums, stats, nonfinite)
}

/// What one tile produced: its pixels (index in the band, value), statistics and
/// non-finite sample count.
struct TileResult<S, T> {
    pixels: Vec<(u32, T)>,
    stats: S,
    nonfinite: u64,
}

/// Per-tile statistics that merge in a fixed order.
pub trait MergeStats {
    /// Adds `other` into `self`.
    fn merge(&mut self, other: Self);
}

impl MergeStats for sl_gather::RayCounts {
    fn merge(&mut self, other: Self) {
        self.add(&other);
    }
}

#[cfg(test)]
pub(crate) mod tests {
    use super::*;

    /// Statistics of a test render: the samples drawn.
    #[derive(Default)]
    pub(crate) struct Count(pub u64);
    impl MergeStats for Count {
        fn merge(&mut self, o: Self) {
            self.0 += o.0;
        }
    }

    #[test]
    fn every_pixel_once_and_nonfinite_counted() {
        let (film, count, nonfinite) = render_tiles::<Count, _>(
            37,
            19,
            3,
            PixelStreams {
                seed: 1,
                sampler: Sampler::Sobol,
            },
            |p, _rng, c| {
                c.0 += 1;
                if p.x < 1.0 && p.y < 1.0 {
                    Vec3::NAN
                } else {
                    Vec3::new(p.x.floor(), p.y.floor(), 1.0)
                }
            },
            &|| {},
        );
        assert_eq!(count.0, 37 * 19 * 3);
        assert_eq!(nonfinite, 3);
        assert_eq!(film.get(0, 0), Vec3::ZERO);
        assert_eq!(film.get(36, 18), Vec3::new(36.0, 18.0, 1.0));
    }

    #[test]
    fn a_band_of_rows_equals_those_rows_of_the_whole_image() {
        let sample = |p: Vec2, rng: &mut RandomStream, _: &mut Count| Vec3::new(p.x, p.y, rng.uniform());
        for sampler in [Sampler::Sobol, Sampler::Independent] {
            let streams = PixelStreams { seed: 9, sampler };
            let (whole, _, _) = render_tiles::<Count, _>(37, 40, 2, streams, sample, &|| {});
            for rows in [0..16, 16..40, 5..23, 39..40] {
                let (band, _, _) = render_rows::<Count, Vec3, _>(37, 40, rows.clone(), 2, streams, sample, &|| {});
                let band = band.beauty::<Vec3>(2.0);
                assert_eq!(band.height, rows.end - rows.start);
                let start = (rows.start * 37) as usize;
                assert_eq!(band.pixels[..], whole.pixels[start..start + band.pixels.len()]);
            }
        }
    }

    #[test]
    fn the_same_image_at_any_thread_count() {
        // Each sample's numbers depend on its pixel and index alone, not on
        // which worker drew it or in what order.
        let sample = |p: Vec2, rng: &mut RandomStream, _: &mut Count| {
            rng.use_dimensions(sl_geometry::sampling::Dimensions { start: 2, len: 3 });
            Vec3::new(p.x + rng.uniform(), p.y, rng.uniform() + rng.uniform() + rng.uniform())
        };
        for sampler in [Sampler::Sobol, Sampler::Independent] {
            let streams = PixelStreams { seed: 4, sampler };
            let films: Vec<Film> = [1, 2, 3]
                .map(|threads| {
                    let pool = rayon::ThreadPoolBuilder::new().num_threads(threads).build().unwrap();
                    pool.install(|| render_tiles::<Count, _>(41, 35, 5, streams, sample, &|| {}).0)
                })
                .into();
            assert!(films.iter().all(|f| f.pixels == films[0].pixels), "{sampler:?}");
        }
    }
}
