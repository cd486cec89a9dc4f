//! Importance-driven photon emission (after Peter & Pietrek 1998,
//! "Importance driven construction of photon maps", in its learned form):
//! photons leave each light where a pilot found that they reach what the
//! camera receives, instead of in proportion to power alone.
//!
//! The guide works in a light's primary sample space: the two pairs of
//! uniform numbers `(u1, u2)` that [`sl_scene::Light::sample_le`] maps to a
//! photon's origin and direction. `u1` picks the point on the emission disc
//! of a directional or environment light (concentric mapping, which keeps
//! area), `u2` the direction of a point, spot or area light (by power:
//! equal cells are equal shares of its power) and an environment's
//! incoming direction. A guide is a grid of `disc² · dir²` equal cells
//! over the pairs it guides, with a learned probability `P(c)` per cell.
//! A photon picks a cell by `P(c)` (one extra random number) and keeps its
//! uniform sample inside that cell, so its primary sample has density
//!
//! `p(u) = P(c(u)) · cells`  relative to the light's own (uniform) sample,
//!
//! and `∫ p du = Σ P(c) = 1`. It carries `Φ / (N · pmf_light · p(u))`:
//! the expected flux of every region is the light's, for any `P` (the
//! estimate stays unbiased), and `P(c) > 0` everywhere keeps it so.
//!
//! Learning: `photons` pilot photons leave uniformly (their own streams),
//! are traced as the global map's, and each cell scores the luminance flux
//! its photons stored near an importance point (a diffuse point the camera
//! pilot reached, facing the same way: [`ImportancePoints`]). Then
//! `P(c) = (1 − α) · score(c) / Σ score + α / cells` with the defensive
//! floor `α` ([`DEFENSIVE_FLOOR`]), so a cell the pilot missed keeps a
//! share. Cells are merged 2 × 2 until they hold enough received pilot
//! photons to be measured, and a light is guided only when its learned pdf
//! would at least double the share of its photons the camera receives
//! ([`MIN_GAIN`]): photons of unequal flux cost variance, which a small
//! gain does not repay (a lamp whose light reaches the camera only after
//! bounces in another room is such a case), and a light the guide leaves
//! alone emits exactly as without one. Blocks of pilot photons are summed in block order (f64): the
//! guide is the same at any thread count.

use crate::trace::{BLOCK, TraceResult, TraceSettings, emit, trace_path};
use glam::{Vec2, Vec3};
use rayon::prelude::*;
use sl_geometry::sampling::{Distribution1d, RandomStream};
use sl_scene::{Light, Scene, luminance};
use std::collections::HashMap;

/// Share of every guided light's photons emitted uniformly (the
/// defensive floor `α` of the learned pdf).
pub const DEFENSIVE_FLOOR: f64 = 0.2;

/// Pilot photons per cell, expected, below which a guide's grid is made
/// coarser (a learned cell needs a few photons to be measured at all).
const PILOT_PHOTONS_PER_CELL: f64 = 8.0;

/// The fewest cells worth guiding with; a light whose pilot photons cannot
/// fill that many is emitted by power alone.
const MIN_CELLS: u32 = 16;

/// Purpose of the pilot photons' random streams (see `RandomStream::keyed`).
const PURPOSE_EMISSION_PILOT: u64 = 0xe417;

/// Where the camera receives photons: diffuse points (with the normal on
/// the side they were seen from) hashed in cubes of edge `radius`. A
/// photon at `p` with normal `n` is received when a point lies within
/// `radius` of `p` and faces the same way (`n · n' > 0`): the far side of
/// a wall is not.
#[derive(Clone, Debug, Default)]
pub struct ImportancePoints {
    radius: f32,
    cells: HashMap<[i32; 3], Vec<(Vec3, Vec3)>>,
    len: usize,
}

impl ImportancePoints {
    /// The points `(position, normal)` with reception radius `radius`.
    pub fn new(points: impl IntoIterator<Item = (Vec3, Vec3)>, radius: f32) -> Self {
        let radius = if radius.is_finite() && radius > 0.0 {
            radius
        } else {
            1.0
        };
        let mut out = Self {
            radius,
            cells: HashMap::new(),
            len: 0,
        };
        for (p, n) in points {
            if p.is_finite() {
                out.cells.entry(out.cell(p)).or_default().push((p, n));
                out.len += 1;
            }
        }
        out
    }

    fn cell(&self, p: Vec3) -> [i32; 3] {
        (p / self.radius).floor().as_ivec3().to_array()
    }

    /// Number of points.
    pub fn len(&self) -> usize {
        self.len
    }

    /// True without points.
    pub fn is_empty(&self) -> bool {
        self.len == 0
    }

    /// The reception radius.
    pub fn radius(&self) -> f32 {
        self.radius
    }

    /// True when a point within the radius of `p` faces along `n`.
    pub fn receives(&self, p: Vec3, n: Vec3) -> bool {
        let [x, y, z] = self.cell(p);
        let r2 = self.radius * self.radius;
        (-1..=1).any(|dx| {
            (-1..=1).any(|dy| {
                (-1..=1).any(|dz| {
                    self.cells
                        .get(&[x + dx, y + dy, z + dz])
                        .is_some_and(|c| c.iter().any(|&(q, m)| (q - p).length_squared() <= r2 && m.dot(n) > 0.0))
                })
            })
        })
    }

    /// The share of `photons` (by count) that these points receive.
    pub fn received_share(&self, photons: &[crate::Photon]) -> f64 {
        if photons.is_empty() {
            return 0.0;
        }
        let received = photons
            .par_iter()
            .filter(|p| self.receives(p.position, p.normal()))
            .count();
        received as f64 / photons.len() as f64
    }
}

/// The learned emission of one light: a grid of `disc²` cells over `u1`
/// times `dir²` over `u2` (1: that pair is not guided), cell `c =
/// disc_cell · dir² + dir_cell`, each cell `(x, y)` of a pair covering
/// `[x/res, (x+1)/res) × [y/res, (y+1)/res)`.
#[derive(Clone, Debug)]
pub struct LightGuide {
    disc: u32,
    dir: u32,
    cells: Distribution1d,
}

impl LightGuide {
    /// The grid resolutions `(disc, dir)`.
    pub fn resolution(&self) -> (u32, u32) {
        (self.disc, self.dir)
    }

    /// Number of cells.
    pub fn cells(&self) -> usize {
        self.cells.len()
    }

    /// Probability of cell `c`.
    pub fn pmf(&self, c: usize) -> f64 {
        self.cells.pmf(c)
    }

    /// The cell of the primary sample `(u1, u2)`.
    pub fn cell_of(&self, u1: Vec2, u2: Vec2) -> usize {
        cell_of(self.disc, self.dir, u1, u2)
    }

    /// Density of the primary sample `(u1, u2)` relative to the light's
    /// uniform one: `p(u) = P(c(u)) · cells` (integrates to 1 over the
    /// unit square(s)).
    pub fn density(&self, u1: Vec2, u2: Vec2) -> f64 {
        self.pmf(self.cell_of(u1, u2)) * self.cells() as f64
    }

    /// Picks a cell by `P` with `u` and moves the uniform `(u1, u2)` into
    /// it (their place inside the cell kept); returns the moved sample's
    /// density [`LightGuide::density`].
    pub fn warp(&self, u: f32, u1: &mut Vec2, u2: &mut Vec2) -> f32 {
        let (c, pmf) = self.cells.sample(u);
        let dir_cells = (self.dir * self.dir) as usize;
        *u1 = into_cell(*u1, c / dir_cells, self.disc);
        *u2 = into_cell(*u2, c % dir_cells, self.dir);
        (pmf * self.cells() as f64) as f32
    }
}

/// The cell of a pair `u` on a grid of `res²` cells.
fn pair_cell(u: Vec2, res: u32) -> usize {
    let at = |v: f32| ((v * res as f32) as u32).min(res - 1) as usize;
    at(u.y) * res as usize + at(u.x)
}

fn cell_of(disc: u32, dir: u32, u1: Vec2, u2: Vec2) -> usize {
    pair_cell(u1, disc) * (dir * dir) as usize + pair_cell(u2, dir)
}

/// `u ∈ [0,1)²` moved into cell `cell` of a `res²` grid (`res = 1`: `u`
/// itself, bit for bit). `x + u` may round up to the next cell's edge; the
/// result is held below it, so the sample stays in the cell whose
/// probability it carries.
fn into_cell(u: Vec2, cell: usize, res: u32) -> Vec2 {
    let r = res as f32;
    let at = |x: f32, u: f32| {
        let below = f32::from_bits(((x + 1.0) / r).to_bits() - 1);
        ((x + u) / r).min(below)
    };
    let (x, y) = ((cell % res as usize) as f32, (cell / res as usize) as f32);
    Vec2::new(at(x, u.x), at(y, u.y))
}

/// The finest grid `(disc, dir)` a light is guided on: the disc of a
/// directional light, the directions of point, spot and area lights, both
/// (coarser) for the environment.
fn finest_grid(light: &Light) -> (u32, u32) {
    match light {
        Light::Directional { .. } => (64, 1),
        Light::Environment { .. } => (16, 4),
        Light::Point { .. } | Light::Spot { .. } => (1, 32),
        Light::Area { .. } => (1, 16),
    }
}

/// The grid for a light expected to get `pilot` pilot photons: the finest
/// grid, halved (the finer pair first) until each cell expects
/// [`PILOT_PHOTONS_PER_CELL`]; `None` below [`MIN_CELLS`].
fn grid_for(light: &Light, pilot: f64) -> Option<(u32, u32)> {
    let (mut disc, mut dir) = finest_grid(light);
    while ((disc * disc * dir * dir) as f64) * PILOT_PHOTONS_PER_CELL > pilot && disc * dir > 1 {
        if disc >= dir {
            disc /= 2;
        } else {
            dir /= 2;
        }
    }
    (disc * disc * dir * dir >= MIN_CELLS).then_some((disc, dir))
}

/// What a cell of a guide's grid learned from the pilot photons.
#[derive(Clone, Copy, Debug, Default)]
struct Tally {
    /// Luminance flux its photons stored where the camera receives it.
    score: f64,
    /// Its photons with at least one received hit.
    received: f64,
    /// Its photons.
    photons: f64,
}

impl Tally {
    fn add(&mut self, o: &Tally) {
        self.score += o.score;
        self.received += o.received;
        self.photons += o.photons;
    }
}

/// The least factor by which a learned guide must raise the share of a
/// light's photons that reach what the camera receives (predicted from
/// the pilot) for the light to be guided; below it the light emits by
/// power alone (equal flux, bit-identical to uniform emission).
pub const MIN_GAIN: f64 = 2.0;

/// Received pilot photons per cell that received any, on average, below
/// which a guide's grid is made coarser: a cell's score is a count of
/// rare events, and a pdf learned from a handful of them is mostly noise
/// (photons of cells it missed carry up to `1/α` times the flux).
const RECEIVED_PER_CELL: f64 = 16.0;

/// The grid `(disc, dir)` and its cells' tallies,
/// merged 2 × 2 (the finer pair first) until the cells that received any
/// average [`RECEIVED_PER_CELL`] received photons; `None` when none did
/// or the grid falls below [`MIN_CELLS`].
fn measurable_grid(mut disc: u32, mut dir: u32, mut cells: Vec<Tally>) -> Option<(u32, u32, Vec<Tally>)> {
    loop {
        let received: f64 = cells.iter().map(|c| c.received).sum();
        let reached = cells.iter().filter(|c| c.received > 0.0).count();
        if reached == 0 || disc * disc * dir * dir < MIN_CELLS {
            return None;
        }
        if received >= RECEIVED_PER_CELL * reached as f64 {
            return Some((disc, dir, cells));
        }
        let (new_disc, new_dir) = if disc >= dir { (disc / 2, dir) } else { (disc, dir / 2) };
        let mut merged = vec![Tally::default(); (new_disc * new_disc * new_dir * new_dir) as usize];
        let (dir_cells, new_dir_cells) = ((dir * dir) as usize, (new_dir * new_dir) as usize);
        // A cell (x, y) of a pair at `res` lies in (x, y) · new / res of the coarser one.
        let coarser = |cell: usize, res: u32, new: u32| {
            let (x, y) = (cell % res as usize, cell / res as usize);
            let k = (res / new) as usize;
            (y / k) * new as usize + x / k
        };
        for (c, v) in cells.iter().enumerate() {
            let d = coarser(c / dir_cells, disc, new_disc);
            let w = coarser(c % dir_cells, dir, new_dir);
            merged[d * new_dir_cells + w].add(v);
        }
        (disc, dir, cells) = (new_disc, new_dir, merged);
    }
}

/// The learned emission of one light from its cells' tallies on the grid
/// `(disc, dir)`: measurable cells, `P(c) = (1 − α) score / Σ score + α /
/// cells`, and `None` where nothing was received or guiding would not pay
/// ([`MIN_GAIN`]).
fn light_guide(disc: u32, dir: u32, tallies: Vec<Tally>) -> Option<LightGuide> {
    let (disc, dir, tallies) = measurable_grid(disc, dir, tallies)?;
    let total: f64 = tallies.iter().map(|t| t.score).sum();
    if total <= 0.0 {
        return None;
    }
    // P(c) = (1 − α) score / Σ score + α / cells.
    let floor = DEFENSIVE_FLOOR / tallies.len() as f64;
    let pmf: Vec<f64> = tallies
        .iter()
        .map(|t| (1.0 - DEFENSIVE_FLOOR) * t.score / total + floor)
        .collect();
    // Guiding pays only where it raises the share of photons the
    // camera receives well beyond uniform emission's (photons of
    // unequal flux cost variance): the pilot's received rate per
    // cell, weighed by P against uniform.
    let rate = |t: &Tally| if t.photons > 0.0 { t.received / t.photons } else { 0.0 };
    let uniform: f64 =
        tallies.iter().map(|t| t.received).sum::<f64>() / tallies.iter().map(|t| t.photons).sum::<f64>().max(1.0);
    let guided: f64 = tallies.iter().zip(&pmf).map(|(t, p)| p * rate(t)).sum();
    if guided < MIN_GAIN * uniform {
        return None;
    }
    Some(LightGuide {
        disc,
        dir,
        cells: Distribution1d::new(pmf)?,
    })
}

/// How the guide is learned.
#[derive(Clone, Copy, Debug)]
pub struct GuideSettings {
    /// Pilot photons emitted (uniformly, by power).
    pub photons: u64,
    /// Seed of their streams.
    pub seed: u64,
    /// Bounces they are traced to (the global map's).
    pub max_depth: u32,
}

/// What learning found.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct GuideStats {
    /// Pilot photons emitted.
    pub pilot_photons: u64,
    /// Lights with a learned emission (the others emit by power alone).
    pub guided_lights: usize,
    /// Share of the pilot's stored photons the importance points receive:
    /// the share of a uniformly emitted map that lands where the camera
    /// can receive it.
    pub received_share_uniform: f64,
}

/// The learned emission of every light of a scene (`None`: by power).
#[derive(Clone, Debug, Default)]
pub struct EmissionGuide {
    lights: Vec<Option<LightGuide>>,
}

impl EmissionGuide {
    /// The guide of light `i`, if it has one.
    pub fn light(&self, i: usize) -> Option<&LightGuide> {
        self.lights.get(i).and_then(Option::as_ref)
    }

    /// Learns a guide for `scene`'s lights from pilot photons scored by
    /// where `importance` receives them (see the module doc). A light none
    /// of whose pilot photons is received emits by power alone.
    pub fn learn(scene: &Scene, importance: &ImportancePoints, s: &GuideSettings) -> (EmissionGuide, GuideStats) {
        let n = s.photons;
        let grids: Vec<Option<(u32, u32)>> = (0..scene.lights.len())
            .map(|i| grid_for(&scene.lights[i], scene.light_sampler.pmf(i) as f64 * n as f64))
            .collect();
        // Each guided light's cells at `offset[i]..` in one score vector.
        let mut offset = Vec::with_capacity(grids.len());
        let mut total_cells = 0usize;
        for g in &grids {
            offset.push(total_cells);
            total_cells += g.map_or(0, |(a, b)| (a * a * b * b) as usize);
        }
        if n == 0 || total_cells == 0 || importance.is_empty() || scene.light_sampler.sample(0.5).is_none() {
            return (EmissionGuide::default(), GuideStats::default());
        }
        let trace = TraceSettings {
            emitted: n,
            seed: s.seed,
            max_depth: s.max_depth,
            kind: crate::MapKind::Global,
            pilot: 0,
        };
        // Per block: per cell its score, its received photons (pilot
        // photons with a received hit) and its pilot photons; stored
        // photons, received hits.
        let blocks: Vec<(Vec<Tally>, u64, u64)> = (0..n.div_ceil(BLOCK))
            .into_par_iter()
            .map(|b| {
                let mut scores = vec![Tally::default(); total_cells];
                let (mut stored, mut received) = (0u64, 0u64);
                let mut path = TraceResult::default();
                for i in b * BLOCK..((b + 1) * BLOCK).min(n) {
                    let mut rng = RandomStream::keyed(s.seed, PURPOSE_EMISSION_PILOT, i);
                    let Some(e) = emit(scene, n, None, &mut rng) else {
                        continue;
                    };
                    let cell = grids[e.light].map(|(disc, dir)| offset[e.light] + cell_of(disc, dir, e.u1, e.u2));
                    path.photons.clear();
                    trace_path(scene, &trace, e, &mut rng, &mut path);
                    let mut score = 0.0f64;
                    for p in &path.photons {
                        if importance.receives(p.position, p.normal()) {
                            score += luminance(p.flux()).max(0.0) as f64;
                            received += 1;
                        }
                    }
                    stored += path.photons.len() as u64;
                    if let Some(c) = cell {
                        scores[c].add(&Tally {
                            score,
                            received: if score > 0.0 { 1.0 } else { 0.0 },
                            photons: 1.0,
                        });
                    }
                }
                (scores, stored, received)
            })
            .collect();
        let mut scores = vec![Tally::default(); total_cells];
        let (mut stored, mut received) = (0u64, 0u64);
        for (block, s, r) in blocks {
            scores.iter_mut().zip(&block).for_each(|(a, b)| a.add(b));
            stored += s;
            received += r;
        }
        let lights: Vec<Option<LightGuide>> = grids
            .iter()
            .zip(&offset)
            .map(|(g, &at)| {
                let (disc, dir) = (*g)?;
                light_guide(disc, dir, scores[at..at + (disc * disc * dir * dir) as usize].to_vec())
            })
            .collect();
        let stats = GuideStats {
            pilot_photons: n,
            guided_lights: lights.iter().flatten().count(),
            received_share_uniform: if stored > 0 {
                received as f64 / stored as f64
            } else {
                0.0
            },
        };
        (EmissionGuide { lights }, stats)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::trace::{emit, photon_depth_budget};
    use crate::{Estimate, MapKind, PhotonMap, trace_photons, trace_photons_guided};
    use sl_geometry::TriangleMesh;
    use sl_scene::{Material, SceneBuilder};

    /// Half-width of the test floor (m) and of its received patch.
    const FLOOR: f32 = 4.0;
    const PATCH: f32 = 1.0;
    /// The sun's irradiance (W/m²) and direction (40° from the vertical).
    const SUN: f32 = 3.0;

    fn sun_direction() -> Vec3 {
        Vec3::new(0.64278764, -0.76604444, 0.0)
    }

    /// An 8 × 8 m floor of albedo 0.5 under a sun, or under a point light.
    fn floor_scene(light: Light) -> Scene {
        let corners = [(-1.0, -1.0), (1.0, -1.0), (1.0, 1.0), (-1.0, 1.0)].map(|(x, z)| Vec3::new(x, 0.0, z) * FLOOR);
        let mesh = TriangleMesh::from_triangles(corners.to_vec(), vec![[0, 2, 1], [0, 3, 2]], vec![0, 0]);
        SceneBuilder {
            mesh,
            materials: vec![Material::lambertian("floor", Vec3::splat(0.5))],
            lights: vec![light],
            ..Default::default()
        }
        .build(1.0)
    }

    fn sun() -> Light {
        Light::Directional {
            direction: sun_direction(),
            irradiance: Vec3::splat(SUN),
        }
    }

    fn in_patch(p: Vec3) -> bool {
        p.x.abs() < PATCH && p.z.abs() < PATCH
    }

    /// Importance points on a grid over the patch, facing up (their
    /// reception radius reaches just past the patch).
    fn patch_points() -> ImportancePoints {
        let k = 40;
        let points = (0..k * k).map(|i| {
            let at = |j: usize| -PATCH + 2.0 * PATCH * (j as f32 + 0.5) / k as f32;
            (Vec3::new(at(i % k), 0.0, at(i / k)), Vec3::Y)
        });
        ImportancePoints::new(points, 0.05)
    }

    fn learn(scene: &Scene) -> EmissionGuide {
        let settings = GuideSettings {
            photons: 1 << 17,
            seed: 7,
            max_depth: photon_depth_budget(MapKind::Global, 4).unwrap(),
        };
        let (guide, stats) = EmissionGuide::learn(scene, &patch_points(), &settings);
        assert_eq!(stats.guided_lights, 1);
        guide
    }

    fn settings(emitted: u64) -> TraceSettings {
        TraceSettings {
            emitted,
            seed: 3,
            max_depth: 0,
            kind: MapKind::Global,
            pilot: 0,
        }
    }

    /// The learned pdf is a pdf: its cells' probabilities sum to 1, each
    /// at least the defensive floor's share, and the density of the
    /// primary sample integrates to 1 over the unit square (midpoint rule
    /// on a grid finer than the cells: exact for a piecewise-constant
    /// density). Warped samples land in cells as `P` says (χ²).
    #[test]
    fn learned_pdf_integrates_to_one() {
        for light in [
            sun(),
            Light::Point {
                position: Vec3::new(0.0, 2.0, 0.0),
                intensity: Vec3::splat(5.0),
            },
        ] {
            let scene = floor_scene(light);
            let guide = learn(&scene);
            let g = guide.light(0).unwrap();
            let cells = g.cells();
            let sum: f64 = (0..cells).map(|c| g.pmf(c)).sum();
            assert!((sum - 1.0).abs() < 1e-9, "Σ P = {sum}");
            let floor = DEFENSIVE_FLOOR / cells as f64;
            assert!((0..cells).all(|c| g.pmf(c) >= floor * (1.0 - 1e-9)));
            let (disc, dir) = g.resolution();
            let m = 4 * disc.max(dir) as usize;
            let at = |i: usize| (i as f32 + 0.5) / m as f32;
            let pair = |i: usize| Vec2::new(at(i % m), at(i / m));
            let integral: f64 = if dir == 1 {
                (0..m * m).map(|i| g.density(pair(i), Vec2::splat(0.5))).sum::<f64>() / (m * m) as f64
            } else {
                (0..m * m).map(|i| g.density(Vec2::splat(0.5), pair(i))).sum::<f64>() / (m * m) as f64
            };
            assert!((integral - 1.0).abs() < 1e-9, "∫ p du = {integral}");
            // Warped samples: χ² over the cells the guide favours most and
            // the rest pooled.
            let n = 400_000usize;
            let mut hist = vec![0.0f64; cells];
            let mut rng = RandomStream::keyed(1, 2, 3);
            for _ in 0..n {
                let (mut u1, mut u2) = (rng.uniform2(), rng.uniform2());
                let d = g.warp(rng.uniform(), &mut u1, &mut u2) as f64;
                let c = g.cell_of(u1, u2);
                assert!((d - g.density(u1, u2)).abs() < 1e-4 * d, "warp's density");
                hist[c] += 1.0;
            }
            let (mut chi2, mut rest_o, mut rest_e, mut bins) = (0.0, 0.0, 0.0, 0);
            for (c, &o) in hist.iter().enumerate() {
                let e = g.pmf(c) * n as f64;
                if e > 20.0 {
                    chi2 += (o - e).powi(2) / e;
                    bins += 1;
                } else {
                    rest_o += o;
                    rest_e += e;
                }
            }
            if rest_e > 0.0 {
                chi2 += (rest_o - rest_e).powi(2) / rest_e;
                bins += 1;
            }
            // Mean of χ² is bins − 1, its sd √(2 bins): 5 sd.
            let bound = bins as f64 + 5.0 * (2.0 * bins as f64).sqrt();
            assert!(chi2 < bound, "χ² = {chi2} over {bins} bins (bound {bound})");
        }
    }

    /// Guided photons carry the light's flux in expectation region by
    /// region: the first-hit flux on the received patch is the sun's
    /// `E cos θ · A_patch`, and over the whole floor `E cos θ · A_floor`,
    /// within 4 σ — while the guide sends most photons to the patch. A pdf
    /// that is wrong (not corrected, or the wrong cell's) breaks the
    /// patch's or the floor's share.
    #[test]
    fn guided_photon_power_matches_the_light_region_by_region() {
        let scene = floor_scene(sun());
        let guide = learn(&scene);
        let n = 200_000u64;
        let cos = -sun_direction().y as f64;
        let expect_patch = SUN as f64 * cos * (2.0 * PATCH as f64).powi(2);
        let expect_floor = SUN as f64 * cos * (2.0 * FLOOR as f64).powi(2);
        let traced = trace_photons_guided(&scene, &settings(n), &guide);
        let (mut patch, mut patch2, mut floor, mut floor2, mut in_patch_count) = (0.0, 0.0, 0.0, 0.0, 0usize);
        for p in traced.photons.iter().filter(|p| p.depth() == 0) {
            let f = p.flux().x as f64;
            floor += f;
            floor2 += f * f;
            if in_patch(p.position) {
                patch += f;
                patch2 += f * f;
                in_patch_count += 1;
            }
        }
        // σ of a sum of n draws of X (X zero off the region): √(n·E[X²] − (ΣX)²/n).
        let sigma = |s: f64, s2: f64| (s2 - s * s / n as f64).max(0.0).sqrt();
        for (what, got, s2, expect) in [
            ("patch", patch, patch2, expect_patch),
            ("floor", floor, floor2, expect_floor),
        ] {
            let sd = sigma(got, s2);
            assert!(
                (got - expect).abs() < 4.0 * sd + 1e-6 * expect,
                "{what}: flux {got} W vs {expect} W (σ {sd})"
            );
        }
        let share = in_patch_count as f64 / traced.photons.iter().filter(|p| p.depth() == 0).count() as f64;
        assert!(share > 0.5, "only {share} of the first hits in the received patch");
        // Emitted flux in total: the sun's power through its disc, within 4 σ.
        let mut rng_sum = (0.0f64, 0.0f64);
        for i in 0..n {
            let mut rng = RandomStream::keyed(9, 9, i);
            let f = emit(&scene, n, Some(&guide), &mut rng).unwrap().flux.x as f64;
            rng_sum.0 += f;
            rng_sum.1 += f * f;
        }
        let power = scene.lights[0].power(scene.radius()).x as f64;
        let sd = sigma(rng_sum.0, rng_sum.1);
        assert!(
            (rng_sum.0 - power).abs() < 4.0 * sd,
            "emitted {} W vs power {power} W (σ {sd})",
            rng_sum.0
        );
    }

    /// Analytic irradiance with importance-driven emission: a photon map of
    /// guided sun photons (first hits) reads the sun's `E cos θ` in the
    /// patch within 6 % (about 3.5 σ of a 4,000-photon estimate), and
    /// holds over 10 times as many photons there as the uniform map.
    #[test]
    fn guided_map_reads_the_analytic_irradiance() {
        let scene = floor_scene(sun());
        let guide = learn(&scene);
        let n = 200_000u64;
        let expect = SUN * -sun_direction().y;
        let guided = trace_photons_guided(&scene, &settings(n), &guide);
        let uniform = trace_photons(&scene, &settings(n));
        let count = |t: &TraceResult| t.photons.iter().filter(|p| in_patch(p.position)).count();
        let counts = [count(&guided), count(&uniform)];
        assert!(counts[0] > 10 * counts[1], "photons in the patch: {counts:?}");
        let map = PhotonMap::new(guided.photons, guided.emitted);
        let est = Estimate {
            k: 4000,
            max_radius: 0.3,
        };
        for at in [Vec3::ZERO, Vec3::new(0.6, 0.0, -0.6)] {
            let e = map.irradiance(at, Vec3::Y, &est, &mut Vec::new()).x;
            assert!((e - expect).abs() < 0.06 * expect, "E at {at} = {e} vs {expect}");
        }
    }

    /// A light whose learned pdf would not double the share of its photons
    /// the camera receives is left alone (emits by power): a point light
    /// 10 cm over a floor the camera sees everywhere — nearly half its
    /// photons land on it already, so guiding cannot double that.
    #[test]
    fn a_guide_that_would_not_pay_is_left_out() {
        let scene = floor_scene(Light::Point {
            position: Vec3::new(0.0, 0.1, 0.0),
            intensity: Vec3::splat(5.0),
        });
        let k = 80;
        let at = |j: usize| -FLOOR + 2.0 * FLOOR * (j as f32 + 0.5) / k as f32;
        let everywhere =
            ImportancePoints::new((0..k * k).map(|i| (Vec3::new(at(i % k), 0.0, at(i / k)), Vec3::Y)), 0.1);
        let settings = GuideSettings {
            photons: 1 << 16,
            seed: 7,
            max_depth: 0,
        };
        let (guide, stats) = EmissionGuide::learn(&scene, &everywhere, &settings);
        assert!(guide.light(0).is_none() && stats.guided_lights == 0, "{stats:?}");
        assert!(stats.received_share_uniform > 0.95, "{stats:?}");
        // The sun over the same floor seen only in the patch pays.
        let (guide, _) = EmissionGuide::learn(&floor_scene(sun()), &patch_points(), &settings);
        assert!(guide.light(0).is_some());
    }

    /// The guide and the guided map are the same at any thread count.
    #[test]
    fn guided_emission_is_deterministic_across_threads() {
        let scene = floor_scene(sun());
        let run = |threads: usize| {
            let pool = rayon::ThreadPoolBuilder::new().num_threads(threads).build().unwrap();
            pool.install(|| {
                let guide = learn(&scene);
                let traced = trace_photons_guided(&scene, &settings(20_000), &guide);
                traced
                    .photons
                    .iter()
                    .map(|p| (p.position.to_array().map(f32::to_bits), p.flux().x.to_bits()))
                    .collect::<Vec<_>>()
            })
        };
        assert_eq!(run(1), run(3));
    }
}
