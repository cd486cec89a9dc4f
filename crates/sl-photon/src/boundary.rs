//! The part of a density estimate's disc that lies on its own surface.
//!
//! The disc estimate `E = Σ Φ_p / (π r²)` assumes the receiving surface
//! fills the disc. Where a wall stands on a floor, a table leg on it, or the
//! floor of the next room lies behind a thin wall, part of the disc holds
//! no photon of the surface — or photons it cannot see — and the estimate
//! reads dark (the glazed sun room's table corner 6–12 %, issue 12's
//! "seam loss"), or bright through the wall. [`DiscRegion`] finds those
//! boundaries with rays in the disc's plane: the estimate then counts the
//! photons in front of them over the area in front of them. For a Poisson
//! density that is unbiased like the whole disc (the k-th neighbour's
//! radius is a stopping time of the whole search; the photons inside it
//! fall in the region in proportion to its share of the expected count).
//!
//! The rays stand for equal sectors of the disc; a hit on a surface that
//! photons of the disc's own cannot lie on (normal more than the gather's
//! ~60° off) is a boundary line for its sector only, so a thin leg clips a
//! wedge, not a half-plane. A surface that ends in the air (a table's or a
//! shelf's edge) is found by rays along `−n` from above the disc's plane:
//! where one meets no surface that would hold the disc's photons within
//! the search sphere's depth (`√(r² − ρ²)` below the plane at distance
//! `ρ`, so a step down whose photons the search finds still counts), the
//! surface has ended, and the edge is found by bisection along the
//! sector's ray — a line across it there, its sector's boundary.

use glam::{Vec2, Vec3};
use sl_geometry::{Bvh, Frame, Ray, intersect_triangle};

/// Directions the disc is probed in, each standing for an equal sector.
const SECTORS: usize = 8;
/// Angles per sector over which its clipped radius is integrated.
const STEPS: usize = 16;
/// The region never counts for less than this share of the disc: an
/// estimate hemmed in on every side (a record in a slot narrower than
/// the disc's lift) keeps a finite area.
const MIN_SHARE: f64 = 0.05;
/// The probe rays run this far above the disc's plane, relative to its
/// radius, so the surface the disc lies on is not hit.
const LIFT: f32 = 1e-3;
/// Bisection steps that place a surface's edge along a sector's ray: to
/// 1/256 of the span searched (seven left a straight edge's share 1.2 %
/// off near the centre).
const EDGE_STEPS: usize = 8;
/// A sector's boundary lines: its wall, its neighbours' walls, its two
/// edge chords and its neighbours' four.
type SectorLines = [Option<Line>; 9];

/// One sector's boundary: the line `q · a = d` of the disc's plane (local
/// coordinates), `a` the unit vector from the centre towards it.
#[derive(Clone, Copy, Debug)]
struct Line {
    a: Vec2,
    d: f32,
}

impl Line {
    /// The line through plane points `p` and `q`, its normal away from the
    /// centre (`None` when they coincide).
    fn through(p: Vec2, q: Vec2) -> Option<Self> {
        let along = (q - p).normalize_or_zero();
        if along == Vec2::ZERO {
            return None;
        }
        let mut a = along.perp();
        if a.dot(p) < 0.0 {
            a = -a;
        }
        Some(Self {
            a,
            d: a.dot(p).max(0.0),
        })
    }

    /// How far along unit direction `w` the line is (infinite when `w`
    /// runs parallel to it or away from it).
    fn distance_along(&self, w: Vec2) -> f32 {
        let c = w.dot(self.a);
        if c > 0.0 { self.d / c } else { f32::INFINITY }
    }
}

/// The region of a disc (centre `x`, normal `n`, radius `r`) in front of
/// the boundaries its probe rays met.
#[derive(Clone, Debug)]
pub struct DiscRegion {
    x: Vec3,
    frame: Frame,
    /// Per sector, its own boundary, its neighbours' that apply to it and
    /// the edges where its surface ends.
    lines: [SectorLines; SECTORS],
    /// Per sector, the arc it ends on where its surface curves away
    /// (infinite elsewhere).
    rims: [f32; SECTORS],
    share: f64,
}

impl DiscRegion {
    /// Probes the disc with [`SECTORS`] rays in its plane; `None` when none
    /// meets a boundary within `r` (the whole disc: the estimate as
    /// before, bit for bit). `normal_cos_min` is the density estimate's
    /// normal test: a surface whose photons would pass it continues the
    /// disc's (a ramp), one whose photons fail it bounds it (a wall).
    pub fn probe(bvh: &Bvh, x: Vec3, n: Vec3, r: f32, normal_cos_min: f32) -> Option<Self> {
        if r.is_nan() || r <= 0.0 {
            return None;
        }
        let frame = Frame::from_z(n);
        // Above the position's own rounding, as the visibility tests lift.
        let eps = 64.0 * f32::EPSILON * x.abs().max_element();
        let origin = x + n * (LIFT * r).max(eps);
        let walls = Walls::probe(bvh, origin, &frame, n, r, normal_cos_min);
        let mut under = Underside {
            bvh,
            origin,
            frame: &frame,
            n,
            r,
            lift: origin.distance(x),
            normal_cos_min,
            home: None,
        };
        under.home = under.surface_under(Vec2::ZERO).map(|tri| bvh.mesh().vertices(tri));
        // Only where the scene holds the disc's own surface under its
        // centre: a BVH without it (a caller's stand-in) cuts no edge.
        let ends: [Option<Vec2>; SECTORS] = if under.home.is_some() {
            // A sector a wall bounds is not searched for an edge (the
            // surface runs on to the wall's foot, or a wall stands on it).
            std::array::from_fn(|k| {
                if walls.found[k].is_some() {
                    return None;
                }
                under.edge(sector_direction(k), walls.open[k] * (1.0 - 1e-3))
            })
        } else {
            [None; SECTORS]
        };
        if walls.found.iter().all(Option::is_none) && ends.iter().all(Option::is_none) {
            return None;
        }
        // How far each sector's ray ran over its own surface, short of
        // walls and edges.
        let held: [f32; SECTORS] =
            std::array::from_fn(|k| ends[k].map_or(walls.reach[k], |q| q.length().min(walls.reach[k])));
        let (edges, rims) = edge_lines(&ends, &under);
        let lines = sector_lines(&walls.found, &edges, &held);
        let mut area = 0.0f64;
        for ((sector, steps), rim) in lines.iter().zip(DIRECTIONS.steps.chunks_exact(STEPS)).zip(rims) {
            for &w in steps {
                let rho = radial_extent(sector, w, r.min(rim)) as f64;
                area += 0.5 * rho * rho;
            }
        }
        let whole = 0.5 * (r as f64) * (r as f64) * (SECTORS * STEPS) as f64;
        Some(Self {
            x,
            frame,
            lines,
            rims,
            share: (area / whole).max(MIN_SHARE),
        })
    }

    /// The region's share of the disc's area (in `(0, 1]`).
    pub fn share(&self) -> f64 {
        self.share
    }

    /// Whether `p` (a photon near the disc) lies in front of its sector's
    /// boundary, seen from the centre along the disc's plane.
    pub fn contains(&self, p: Vec3) -> bool {
        let l = self.frame.to_local(p - self.x);
        let q = Vec2::new(l.x, l.y);
        let len = q.length();
        if len == 0.0 {
            return true;
        }
        let w = q / len;
        let angle = w.y.atan2(w.x) + std::f32::consts::PI / SECTORS as f32;
        let k = (angle.rem_euclid(std::f32::consts::TAU) / std::f32::consts::TAU * SECTORS as f32) as usize;
        let k = k.min(SECTORS - 1);
        len <= radial_extent(&self.lines[k], w, self.rims[k])
    }
}

/// What the probe rays in the disc's plane met, per sector.
struct Walls {
    /// The boundary line of a wall or step the sector's ray hit.
    found: [Option<Line>; SECTORS],
    /// How far the ray ran before a wall (`r` without one).
    reach: [f32; SECTORS],
    /// How far it ran over open space: to its hit, whichever surface it
    /// is (beyond a ramp the surface under the ray is the ramp's, not the
    /// disc's).
    open: [f32; SECTORS],
}

impl Walls {
    /// The sectors' rays from `origin` (the disc's centre, lifted) along
    /// the plane of `frame` (normal `n`) within `r`: a hit whose normal
    /// fails the normal test is a wall.
    fn probe(bvh: &Bvh, origin: Vec3, frame: &Frame, n: Vec3, r: f32, normal_cos_min: f32) -> Self {
        let mut walls = Self {
            found: [None; SECTORS],
            reach: [r; SECTORS],
            open: [r; SECTORS],
        };
        for k in 0..SECTORS {
            let w = sector_direction(k);
            let dir = frame.to_world(Vec3::new(w.x, w.y, 0.0));
            let Some(hit) = bvh.intersect(&Ray::new(origin, dir), r) else {
                continue;
            };
            walls.open[k] = hit.t;
            if hit.n_geom.dot(n).abs() > normal_cos_min {
                continue; // the disc's surface goes on (or one parallel to it)
            }
            let m = frame.to_local(hit.n_geom);
            let mut a = Vec2::new(m.x, m.y).normalize_or_zero();
            if a == Vec2::ZERO {
                continue;
            }
            let q = w * hit.t;
            if a.dot(q) < 0.0 {
                a = -a;
            }
            walls.found[k] = Some(Line {
                a,
                d: a.dot(q).max(0.0),
            });
            walls.reach[k] = hit.t;
        }
        walls
    }
}

/// The edge lines of each sector from the sectors' end points, and the
/// arc a sector ends on where its surface curves away.
///
/// An edge runs through its sector's end point and on to a neighbour's:
/// the chord between them (a straight edge is found exactly, whatever its
/// angle to the rays) — unless the surface goes on beyond the chord's
/// middle, where two ends lie on a curve round the centre (a step down the
/// search reaches only near its rim, a rounded top): the sector then ends
/// on the arc through its end. A sector whose neighbours found no end
/// takes the line across its ray.
fn edge_lines(ends: &[Option<Vec2>; SECTORS], under: &Underside) -> ([[Option<Line>; 2]; SECTORS], [f32; SECTORS]) {
    let chords: [Option<Option<Line>>; SECTORS] = std::array::from_fn(|k| {
        let (p, q) = (ends[k]?, ends[(k + 1) % SECTORS]?);
        let line = Line::through(p, q)?;
        let middle = (p.normalize_or_zero() + q.normalize_or_zero()).normalize_or_zero();
        let beyond = 1.02 * line.distance_along(middle);
        Some((beyond >= under.r || !under.holds_surface(middle * beyond)).then_some(line))
    });
    let mut rims = [f32::INFINITY; SECTORS];
    let edges = std::array::from_fn(|k| {
        let Some(q) = ends[k] else {
            return [None; 2];
        };
        let mine = [chords[(k + SECTORS - 1) % SECTORS], chords[k]];
        if mine.iter().all(Option::is_none) {
            let w = sector_direction(k);
            return [Some(Line { a: w, d: q.dot(w) }), None];
        }
        if !mine.iter().any(|c| matches!(c, Some(Some(_)))) {
            rims[k] = q.length();
        }
        mine.map(Option::flatten)
    });
    (edges, rims)
}

/// Each sector's boundary lines: its own wall and edges, and its
/// neighbours' where they do not contradict its own ray (a neighbour's
/// line that would cut that ray shorter than `held` is another, smaller
/// obstacle, such as a post): a straight wall or edge then bounds the
/// sectors whose rays ran parallel to it or missed it within `r`, a post
/// only its own wedge.
fn sector_lines(
    found: &[Option<Line>; SECTORS],
    edges: &[[Option<Line>; 2]; SECTORS],
    held: &[f32; SECTORS],
) -> [SectorLines; SECTORS] {
    std::array::from_fn(|k| {
        let w = sector_direction(k);
        let agrees = |l: &Line| l.distance_along(w) >= held[k] * (1.0 - 1e-3);
        let (before, after) = ((k + SECTORS - 1) % SECTORS, (k + 1) % SECTORS);
        let beside = [found[before], found[after]].map(|l| l.filter(agrees));
        let [b0, b1] = edges[before];
        let [a0, a1] = edges[after];
        let edges_beside = [b0, b1, a0, a1].map(|l| l.filter(agrees));
        [
            found[k],
            beside[0],
            beside[1],
            edges[k][0],
            edges[k][1],
            edges_beside[0],
            edges_beside[1],
            edges_beside[2],
            edges_beside[3],
        ]
    })
}

/// How far the region reaches along unit direction `w` within a sector
/// bounded by `lines` (at most `r`).
fn radial_extent(lines: &SectorLines, w: Vec2, r: f32) -> f32 {
    lines.iter().flatten().fold(r, |rho, l| rho.min(l.distance_along(w)))
}

/// What lies under the disc's plane: rays along `−n` from the probes'
/// height.
struct Underside<'a> {
    bvh: &'a Bvh,
    origin: Vec3,
    frame: &'a Frame,
    n: Vec3,
    r: f32,
    lift: f32,
    normal_cos_min: f32,
    /// The vertices of the triangle under the disc's centre, once found.
    home: Option<[Vec3; 3]>,
}

impl Underside<'_> {
    /// The ray along `−n` from above plane point `q` (local coordinates)
    /// and how far it may run: to the search sphere's depth there.
    fn ray_under(&self, q: Vec2) -> (Ray, f32) {
        let depth = (self.r * self.r - q.length_squared()).max(0.0).sqrt() + 2.0 * self.lift;
        let from = self.origin + self.frame.to_world(Vec3::new(q.x, q.y, 0.0));
        (Ray::new(from, -self.n), depth)
    }

    /// The triangle that would hold the disc's photons under plane point
    /// `q` within the search sphere, if any.
    fn surface_under(&self, q: Vec2) -> Option<u32> {
        let (ray, depth) = self.ray_under(q);
        // The hit's triangle alone: its normal, not a full interaction.
        self.bvh
            .intersect_triangle_hit(&ray, depth)
            .map(|(tri, _)| tri)
            .filter(|&tri| self.bvh.mesh().geometric_normal(tri).dot(self.n).abs() > self.normal_cos_min)
    }

    /// Whether a surface that would hold the disc's photons lies under
    /// plane point `q`. The triangle under the centre mostly lies under the
    /// rest of the disc too: one (watertight, as the BVH's) triangle test
    /// before a traversal.
    fn holds_surface(&self, q: Vec2) -> bool {
        let under_home = self.home.is_some_and(|v| {
            let (ray, depth) = self.ray_under(q);
            intersect_triangle(&ray, depth, v).is_some()
        });
        under_home || self.surface_under(q).is_some()
    }

    /// Where the surface ends along unit direction `w` within `span`, if
    /// it does: the point half-way between the last distance it holds and
    /// the first it does not.
    fn edge(&self, w: Vec2, span: f32) -> Option<Vec2> {
        if self.holds_surface(w * span) {
            return None;
        }
        let (mut held, mut gone) = (0.0f32, span);
        for _ in 0..EDGE_STEPS {
            let mid = 0.5 * (held + gone);
            if self.holds_surface(w * mid) {
                held = mid;
            } else {
                gone = mid;
            }
        }
        Some(w * (0.5 * (held + gone)))
    }
}

/// The centre direction of sector `k`, in the disc's plane.
fn sector_direction(k: usize) -> Vec2 {
    DIRECTIONS.sectors[k]
}

/// The probe directions and, sector by sector, the angles the area is
/// integrated over (computed once: sines and cosines per estimate were a
/// tenth of its cost).
struct Directions {
    sectors: [Vec2; SECTORS],
    steps: [Vec2; SECTORS * STEPS],
}

static DIRECTIONS: std::sync::LazyLock<Directions> = std::sync::LazyLock::new(|| {
    let sector = std::f32::consts::TAU / SECTORS as f32;
    let step = sector / STEPS as f32;
    Directions {
        sectors: std::array::from_fn(|k| Vec2::from_angle(k as f32 * sector)),
        steps: std::array::from_fn(|i| Vec2::from_angle((i as f32 + 0.5) * step - 0.5 * sector)),
    }
});

#[cfg(test)]
mod tests {
    use super::*;
    use sl_geometry::TriangleMesh;

    /// A floor (y = 0) with a wall standing on it along x = `wall_x`,
    /// facing −x (the floor at x < `wall_x` is the room).
    fn floor_and_wall(wall_x: f32) -> Bvh {
        let s = 5.0;
        Bvh::build(TriangleMesh::from_triangles(
            vec![
                Vec3::new(-s, 0.0, -s),
                Vec3::new(s, 0.0, -s),
                Vec3::new(s, 0.0, s),
                Vec3::new(-s, 0.0, s),
                Vec3::new(wall_x, 0.0, -s),
                Vec3::new(wall_x, s, -s),
                Vec3::new(wall_x, s, s),
                Vec3::new(wall_x, 0.0, s),
            ],
            vec![[0, 2, 1], [0, 3, 2], [4, 5, 6], [4, 6, 7]],
            vec![0; 4],
        ))
    }

    /// The exact share of a disc of radius `r` on the side of a line at
    /// distance `d` from its centre.
    fn segment_share(d: f32, r: f32) -> f64 {
        let (d, r) = (d as f64, r as f64);
        if d >= r {
            return 1.0;
        }
        let cut = r * r * (d / r).acos() - d * (r * r - d * d).sqrt();
        1.0 - cut / (std::f64::consts::PI * r * r)
    }

    #[test]
    fn open_floor_is_the_whole_disc() {
        let bvh = floor_and_wall(3.0);
        assert!(DiscRegion::probe(&bvh, Vec3::new(0.0, 0.0, 0.0), Vec3::Y, 0.5, 0.5).is_none());
    }

    /// Beside a wall the region is the disc cut by the wall's line, within
    /// 0.5 % of the exact segment area, and photons beyond the wall (the
    /// next room's floor) are not in it.
    #[test]
    fn a_wall_cuts_the_disc_along_its_line() {
        let r = 0.2;
        for d in [0.005f32, 0.02, 0.05, 0.1, 0.15, 0.19] {
            let bvh = floor_and_wall(d);
            let region = DiscRegion::probe(&bvh, Vec3::ZERO, Vec3::Y, r, 0.5).expect("the wall is within r");
            let exact = segment_share(d, r);
            assert!(
                (region.share() - exact).abs() < 0.005,
                "d = {d}: share {} against {exact}",
                region.share()
            );
            assert!(region.contains(Vec3::new(d - 0.01, 0.0, 0.05)));
            assert!(
                !region.contains(Vec3::new(d + 0.01, 0.0, 0.0)),
                "d = {d}: behind the wall"
            );
            assert!(region.contains(Vec3::new(-0.15, 0.0, 0.1)));
        }
    }

    /// In a room's corner (walls along x = a and z = b) the region is the
    /// disc less both cuts, within 1 % of its exact area (counted on a fine
    /// grid), whatever the walls' angle to the probe rays.
    #[test]
    fn a_corner_cuts_the_disc_along_both_walls() {
        let r = 0.2f32;
        for (a, b) in [(0.05f32, 0.05f32), (0.02, 0.12), (0.1, 0.15), (0.0051, 0.19)] {
            let s = 5.0;
            let bvh = Bvh::build(TriangleMesh::from_triangles(
                vec![
                    Vec3::new(a, 0.0, -s),
                    Vec3::new(a, s, -s),
                    Vec3::new(a, s, s),
                    Vec3::new(a, 0.0, s),
                    Vec3::new(-s, 0.0, b),
                    Vec3::new(-s, s, b),
                    Vec3::new(s, s, b),
                    Vec3::new(s, 0.0, b),
                ],
                vec![[0, 1, 2], [0, 2, 3], [4, 5, 6], [4, 6, 7]],
                vec![0; 4],
            ));
            let region = DiscRegion::probe(&bvh, Vec3::ZERO, Vec3::Y, r, 0.5).expect("walls within r");
            let cells = 1000;
            let (mut inside, mut all) = (0u64, 0u64);
            for i in 0..cells {
                for j in 0..cells {
                    let (x, z) = (
                        ((i as f32 + 0.5) / cells as f32 * 2.0 - 1.0) * r,
                        ((j as f32 + 0.5) / cells as f32 * 2.0 - 1.0) * r,
                    );
                    if x * x + z * z <= r * r {
                        all += 1;
                        inside += u64::from(x < a && z < b);
                    }
                }
            }
            let exact = inside as f64 / all as f64;
            assert!(
                (region.share() - exact).abs() < 0.01,
                "walls at x = {a}, z = {b}: share {} against {exact}",
                region.share()
            );
            assert!(!region.contains(Vec3::new(a + 0.01, 0.0, 0.0)) && !region.contains(Vec3::new(0.0, 0.0, b + 0.01)));
            assert!(region.contains(Vec3::new(-0.1, 0.0, -0.1)));
        }
    }

    /// A table top (y = 0.7, ending at x = `edge`) over a floor: the
    /// region is the disc cut along the edge, within 0.5 % of the exact
    /// segment; a step down the search still reaches is no edge.
    #[test]
    fn a_table_edge_cuts_the_disc_and_a_low_step_does_not() {
        let slab = |edge: f32, below: f32| {
            let (s, h) = (5.0, 0.7);
            Bvh::build(TriangleMesh::from_triangles(
                vec![
                    Vec3::new(-s, h, -s),
                    Vec3::new(edge, h, -s),
                    Vec3::new(edge, h, s),
                    Vec3::new(-s, h, s),
                    Vec3::new(-s, h - below, -s),
                    Vec3::new(s, h - below, -s),
                    Vec3::new(s, h - below, s),
                    Vec3::new(-s, h - below, s),
                ],
                vec![[0, 2, 1], [0, 3, 2], [4, 6, 5], [4, 7, 6]],
                vec![0; 4],
            ))
        };
        let (r, x) = (0.2f32, Vec3::new(0.0, 0.7, 0.0));
        for d in [0.0f32, 0.02, 0.05, 0.1, 0.15, 0.19] {
            let region = DiscRegion::probe(&slab(d, 0.7), x, Vec3::Y, r, 0.5).expect("the edge is within r");
            let exact = segment_share(d, r);
            assert!(
                (region.share() - exact).abs() < 0.005,
                "edge at {d}: share {} against {exact}",
                region.share()
            );
        }
        assert!(DiscRegion::probe(&slab(0.05, 0.7), x, Vec3::Y, r, 0.5).is_some());
        // A 2 cm step down: the search finds its photons but at the rim
        // (where the step lies more than r away).
        let step = DiscRegion::probe(&slab(0.05, 0.02), x, Vec3::Y, r, 0.5).map_or(1.0, |g| g.share());
        assert!(step > 0.99, "a 2 cm step: share {step}");
        assert!(
            DiscRegion::probe(&slab(0.3, 0.7), x, Vec3::Y, r, 0.5).is_none(),
            "an edge beyond r"
        );
    }

    /// A ramp whose photons pass the normal test continues the disc; a
    /// steeper one bounds it.
    #[test]
    fn a_shallow_ramp_is_surface_and_a_steep_one_a_boundary() {
        let ramp = |deg: f32| {
            let (c, s) = (deg.to_radians().cos(), deg.to_radians().sin());
            Bvh::build(TriangleMesh::from_triangles(
                vec![
                    Vec3::new(0.1, 0.0, -1.0),
                    Vec3::new(0.1 + c, s, -1.0),
                    Vec3::new(0.1 + c, s, 1.0),
                    Vec3::new(0.1, 0.0, 1.0),
                ],
                vec![[0, 2, 1], [0, 3, 2]],
                vec![0; 2],
            ))
        };
        assert!(DiscRegion::probe(&ramp(30.0), Vec3::ZERO, Vec3::Y, 0.3, 0.5).is_none());
        let steep = DiscRegion::probe(&ramp(80.0), Vec3::ZERO, Vec3::Y, 0.3, 0.5).expect("a boundary");
        assert!(steep.share() < 0.9, "{}", steep.share());
    }

    /// A thin post (a table leg) clips the wedge behind it, not the half
    /// of the disc beyond it.
    #[test]
    fn a_thin_post_clips_a_wedge() {
        // The post stands on sector 0's ray, 0.1 from the centre.
        let frame = Frame::from_z(Vec3::Y);
        let along = |angle: f32, len: f32| {
            let w = Vec2::from_angle(angle) * len;
            frame.to_world(Vec3::new(w.x, w.y, 0.0))
        };
        let (c, w) = (along(0.0, 0.1), 0.01);
        let (u, v) = (frame.x * w, frame.y * w);
        let mut positions = Vec::new();
        for p in [c - u - v, c + u - v, c + u + v, c - u + v] {
            positions.push(p);
            positions.push(p + Vec3::Y);
        }
        // Four faces of a square post (no floor: the probe only sees the post).
        let faces = [
            [0, 2, 3],
            [0, 3, 1],
            [2, 4, 5],
            [2, 5, 3],
            [4, 6, 7],
            [4, 7, 5],
            [6, 0, 1],
            [6, 1, 7],
        ];
        let bvh = Bvh::build(TriangleMesh::from_triangles(positions, faces.to_vec(), vec![0; 8]));
        let region = DiscRegion::probe(&bvh, Vec3::ZERO, Vec3::Y, 0.2, 0.5).expect("the post is hit");
        assert!(region.share() > 0.9 && region.share() < 0.99, "{}", region.share());
        assert!(!region.contains(along(0.0, 0.15)), "behind the post");
        assert!(region.contains(along(0.7, 0.15)), "beside it");
        assert!(region.contains(along(0.0, 0.08)), "before it");
    }
}
