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
/// keyed by `(seed, PURPOSE_CAMERA, pixel index)` and statistics are merged in
/// tile order, so the image and the statistics are bit-identical at any
/// thread count. `on_tile` is called after each tile (for progress).
/// A non-finite sample counts as zero and is reported in the returned count.
/// Once [`crate::interrupt::requested`], remaining tiles are skipped (the
/// caller checks the flag and discards the film).
pub fn render_tiles<S, F>(
    width: u32,
    height: u32,
    spp: u32,
    seed: u64,
    sample: F,
    on_tile: &(dyn Fn() + Sync),
) -> (Film, S, u64)
where
    S: Default + Send + MergeStats,
    F: Fn(Vec2, &mut RandomStream, &mut S) -> Vec3 + Sync,
{
    let tiles_x = width.div_ceil(TILE);
    let tiles_y = height.div_ceil(TILE);
    let tiles: Vec<(u32, u32)> = (0..tiles_y)
        .flat_map(|ty| (0..tiles_x).map(move |tx| (tx, ty)))
        .collect();
    let results: Vec<TileResult<S>> = tiles
        .par_iter()
        .map(|&(tx, ty)| {
            let mut stats = S::default();
            let mut nonfinite = 0u64;
            let mut out = Vec::with_capacity((TILE * TILE) as usize);
            let rows = if crate::interrupt::requested() {
                0..0
            } else {
                ty * TILE..((ty + 1) * TILE).min(height)
            };
            for y in rows {
                for x in tx * TILE..((tx + 1) * TILE).min(width) {
                    let index = y * width + x;
                    let mut rng = RandomStream::keyed(seed, PURPOSE_CAMERA, index as u64);
                    let mut sum = glam::DVec3::ZERO;
                    for _ in 0..spp {
                        let film = Vec2::new(x as f32, y as f32) + rng.uniform2();
                        let l = sample(film, &mut rng, &mut stats);
                        if l.is_finite() {
                            sum += l.as_dvec3();
                        } else {
                            nonfinite += 1;
                        }
                    }
                    out.push((index, (sum / spp as f64).as_vec3()));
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
    let mut film = Film::new(width, height);
    let mut stats = S::default();
    let mut nonfinite = 0;
    for r in results {
        for (i, v) in r.pixels {
            film.pixels[i as usize] = v;
        }
        stats.merge(r.stats);
        nonfinite += r.nonfinite;
    }
    (film, stats, nonfinite)
}

/// What one tile produced: its pixels (image index, value), statistics and
/// non-finite sample count.
struct TileResult<S> {
    pixels: Vec<(u32, Vec3)>,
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
mod tests {
    use super::*;

    #[derive(Default)]
    struct Count(u64);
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
            1,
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
}
