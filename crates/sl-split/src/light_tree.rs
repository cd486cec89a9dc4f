//! A light tree over the high-energy voxels (Conty Estevez & Kulla 2018,
//! "Importance sampling of many lights with adaptive tree splitting"): a
//! binary BVH whose nodes hold the luminance flux, the photon bounds and a
//! cone around the photon normals of the voxels under them, so a gather
//! point picks one voxel in `O(log n)` by a stochastic walk from the root
//! instead of weighing all `n` voxels.
//!
//! The importance of a cluster (a voxel or a node) seen from a gather
//! point `x` with normal `n` is [`Cluster::importance`]: flux × a bound of
//! `cos θ_x` from the box's highest point above `x`'s tangent plane × the
//! paper's conservative emitter angle `cos(max(θ − θ_cone − θ_box, 0))` /
//! distance², floored so that a cluster that may light `x` never weighs 0.
//! It is zero only where nothing under the cluster can light `x`: every
//! photon in the near sphere, below `x`'s tangent plane, or facing away.
//! At a leaf it is the voxel's contribution weight exactly; at an interior
//! node those three culls are taken with a margin and from bounds that hold
//! every child's (the box, the ball and the cone), so a node is culled only
//! when each voxel under it is — a voxel that can contribute keeps `p > 0`.
//! Nodes and leaves also cull where the box and the cone alone prove that
//! every photon faces away (`Cluster::faces_away`: a half-space test that
//! the ball's angle misses near a big node): such a voxel brings nothing,
//! so culling it keeps the estimator unbiased and saves the walks that
//! ended there.
//!
//! The walk ([`LightTree::sample`]) chooses a child in proportion to its
//! importance, and the voxel's probability is the product of the branch
//! probabilities along its path — exact, so the explicit estimator (eq.
//! 3–5) divides by the probability the voxel was drawn with. A gather point
//! draws many rays from the same tree: [`TreeWalk`] keeps the importances
//! of the pairs of children it has weighed for the gather point in a small
//! direct-mapped memo (a level's two children in one slot, the slots
//! bounded so they stay in the first-level cache at any voxel count), so
//! the top levels, which every walk crosses, are weighed once. What
//! bounds the walk at tens of thousands of voxels is the weighing of the
//! nodes below, where walks part: one pair a level, the reach and the
//! importance computed together (`Cluster::weigh`).
//!
//! Deterministic: the build first parts voxels of different sides
//! ([`crate::VoxelKey::side`]: the dominant axis of their normals) at the
//! side boundary nearest the middle, then splits at the median voxel
//! centre along the longest axis of the centres' box, ties broken by voxel
//! index, so the tree depends on the voxels alone.

use crate::HighVoxel;
use glam::{DVec3, Vec3};
use sl_geometry::Bounds3;
use sl_scene::luminance;

/// The gather point a cluster is seen from, and the rules that cull it.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Receiver {
    /// The gather point `x`.
    pub x: Vec3,
    /// Its shading normal on the viewer's side.
    pub n: Vec3,
    /// Photons nearer than this are gathered there, not sampled explicitly.
    pub near_distance: f32,
    /// The voxel edge `2r` (the distance² floor and the tangent-plane margin).
    pub edge: f32,
}

/// What a voxel or a node of voxels offers to the importance bound.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Cluster {
    /// Bounds of the photons' positions.
    pub bounds: Bounds3,
    /// A ball around `bounds.center()` of this radius holds every photon
    /// (at a node: every child's ball).
    pub radius: f32,
    /// Luminance of the summed flux (W).
    pub flux: f32,
    /// Axis of the cone holding every photon normal (zero: no bound).
    pub normal: Vec3,
    /// Cosine of the cone's half-angle (−1: no bound).
    pub cone_cos: f32,
    /// Its sine.
    pub cone_sin: f32,
}

/// What a cluster's importance reuses of its reach test.
#[derive(Clone, Copy)]
struct Reused {
    /// `centre − x`.
    to: Vec3,
    /// The box's diagonal.
    diagonal: Vec3,
}

/// How much stricter than a voxel's a node's culling tests are: a node's
/// reach and angles are computed in floating point like its voxels', so a
/// test at the boundary must not cull a node whose voxel is not culled.
#[derive(Clone, Copy)]
struct Slack {
    /// Whether the tangent-plane test allows for the rounding of its own
    /// and a voxel's reach (see [`Cluster::reach_with`]).
    reach: bool,
    /// On the facing-away test, in cosine.
    cos: f32,
    /// Whether the box-and-cone facing-away test is also taken (see
    /// [`Cluster::faces_away`]).
    plane: bool,
}

/// The contribution weight's tests.
const EXACT: Slack = Slack {
    reach: false,
    cos: 0.0,
    plane: false,
};
/// A leaf's: the contribution weight's and the box-and-cone test, which
/// culls only voxels whose every photon faces away (they bring nothing).
const LEAF: Slack = Slack { plane: true, ..EXACT };
/// A node's.
const NODE: Slack = Slack {
    reach: true,
    cos: 1e-3,
    plane: true,
};
/// Added to a merged cone's half-angle (radians) and, relatively, to a
/// merged ball's radius: the merge's rounding stays inside.
const MERGE_MARGIN: f64 = 1e-5;

impl Cluster {
    /// The cluster of one voxel.
    pub fn of_voxel(v: &HighVoxel) -> Self {
        Cluster {
            bounds: v.bounds,
            radius: (v.bounds.diagonal() * 0.5).length(),
            flux: luminance(v.flux),
            normal: v.normal,
            cone_cos: v.cone_cos,
            cone_sin: v.cone_sin,
        }
    }

    /// How far the cluster's highest photon (from its box) rises above the
    /// tangent plane of `r.x`; `None` when nothing of it may light `r.x`:
    /// every photon lies in the near sphere, or none rises above the plane
    /// (coplanar voxels — the sun patch seen from the floor it lies on).
    #[inline]
    pub fn reach(&self, r: &Receiver) -> Option<f32> {
        self.reach_with(r, EXACT).map(|(reach, _)| reach)
    }

    /// The reach and what the importance reuses of it: `centre − x` and
    /// the box's diagonal (computed once per weighing: the tree's walk is
    /// bound by this arithmetic at tens of thousands of voxels).
    #[inline]
    fn reach_with(&self, r: &Receiver, slack: Slack) -> Option<(f32, Reused)> {
        let far = (self.bounds.min - r.x).abs().max((self.bounds.max - r.x).abs());
        if far.length_squared() < r.near_distance * r.near_distance {
            return None;
        }
        let (center, diagonal) = (self.bounds.center(), self.bounds.diagonal());
        let (to, half) = (center - r.x, diagonal * 0.5);
        let reach = r.n.dot(to) + r.n.abs().dot(half);
        // The reach of a box inside this one is at most this one's, exactly;
        // computed, each is off by the rounding of the centre (relative to
        // |centre|), of `center − x` and `half` and of the sums (relative to
        // the terms), weighted by |n|, with a voxel's terms bounded by the
        // node's: a node culls only where each voxel under it does, and a
        // floor's nodes still cull at a point on the floor.
        let tolerance = if slack.reach {
            let (e, an) = (f32::EPSILON, r.n.abs());
            6.0 * e * an.dot(to.abs() + 2.0 * half) + 1.5 * e * an.dot(center.abs() + half)
        } else {
            0.0
        };
        (reach + tolerance > 1e-4 * r.edge).then_some((reach, Reused { to, diagonal }))
    }

    /// The importance of the cluster at `r` given its [`Cluster::reach`]:
    /// flux × bounds of both cosines / distance² (module doc); zero when
    /// every photon faces away from `r.x` (the outside of a wall, the roof
    /// above a ceiling).
    #[inline]
    pub fn importance(&self, r: &Receiver, reach: f32) -> f64 {
        let reused = Reused {
            to: self.bounds.center() - r.x,
            diagonal: self.bounds.diagonal(),
        };
        self.importance_with(r, (reach, reused), EXACT)
    }

    /// [`Cluster::reach`] and [`Cluster::importance`] in one (0 where it
    /// culls), with `slack`'s margins.
    #[inline]
    fn weigh(&self, r: &Receiver, slack: Slack) -> f64 {
        self.reach_with(r, slack)
            .map_or(0.0, |reached| self.importance_with(r, reached, slack))
    }

    #[inline]
    fn importance_with(&self, r: &Receiver, (reach, Reused { to, diagonal }): (f32, Reused), slack: Slack) -> f64 {
        // A node's distance² is at least (a quarter of its diagonal)², as
        // pbrt-v4's `LightBounds::Importance` clamps it by the bounds'
        // extent: from a point near a big node its centre's distance says
        // little, and an importance ∝ 1/d² there swings the walk's
        // probabilities far from its voxels' sum (the door gap's door leaf:
        // Σ q²/p, the spread against the table's draws, p99 41 → 17,
        // max 691 → 44). A quarter, not pbrt's half: measured on the door
        // gap (½: p99 32, ⅛: 28). Leaves keep the contribution weight.
        let d2 = to.length_squared();
        let l2 = if slack.reach {
            d2.max(r.edge * r.edge).max(0.0625 * diagonal.length_squared())
        } else {
            d2.max(r.edge * r.edge)
        };
        // `to.length()` is `√d2`: one square root where the clamps leave
        // the distance alone.
        let d = d2.sqrt();
        let l = if l2 == d2 { d } else { l2.sqrt() };
        let cos_x = (reach / l).clamp(0.05, 1.0);
        if slack.plane && self.faces_away(r, to) {
            return 0.0;
        }
        let cos_v = if self.normal == Vec3::ZERO || self.cone_cos <= -1.0 {
            1.0
        } else {
            // θ = angle(normal, cluster → x) − cone angle − the angle the
            // photons' ball subtends, in cos/sin form (no trig): cull when
            // θ ≥ 90°, else weight by cos(max(θ, 0)).
            let d = d.max(1e-30);
            let (cos_n, se) = (-self.normal.dot(to) / d, (self.radius / d).min(1.0));
            let sin_n = (1.0 - cos_n * cos_n).max(0.0).sqrt();
            let ce = (1.0 - se * se).sqrt();
            // α = cone angle + ball angle (at most 270°).
            let (cos_a, sin_a) = (
                self.cone_cos * ce - self.cone_sin * se,
                self.cone_sin * ce + self.cone_cos * se,
            );
            if cos_a <= 0.0 {
                1.0 // α ≥ 90°: no useful bound
            } else if cos_n <= -sin_a - slack.cos {
                return 0.0; // θ_n ≥ 90° + α: every photon faces away
            } else if cos_n >= cos_a {
                1.0 // θ_n ≤ α
            } else {
                // cos(θ_n − α).
                (cos_n * cos_a + sin_n * sin_a).max(0.05)
            }
        };
        self.flux as f64 * (cos_x * cos_v / l2) as f64
    }

    /// Whether every photon of the cluster faces away from `r.x` by the box
    /// and the cone (`to` = centre − x), where the ball's angle says
    /// nothing: a photon at `p` with normal `m` within `θ` of the cone's
    /// axis `N` faces away when `N·(x − p) + sin θ |x − p| ≤ 0`, and over
    /// the box that is at most `s + sin θ · far`, `s = max N·(x − p)` (the
    /// box's support) and `far` the farthest corner's distance. A node
    /// spanning a wall seen from a point before the wall's back face
    /// subtends a wide ball, so the angle test keeps it, and walks into it
    /// ended at culled leaves: at the door gap's gather points a third of
    /// the walk probability. The margin, `2·10⁻³ far`, is the explicit
    /// ray's: its hit may lie `10⁻³ l` from the photon
    /// (`photon_sample`), so only photons facing away from every such hit
    /// are culled.
    #[inline]
    fn faces_away(&self, r: &Receiver, to: Vec3) -> bool {
        if self.cone_cos <= 0.0 {
            return false; // θ ≥ 90°: no half-space holds the normals
        }
        let half = self.bounds.diagonal() * 0.5;
        let support = -self.normal.dot(to) + self.normal.abs().dot(half);
        let far = (self.bounds.min - r.x)
            .abs()
            .max((self.bounds.max - r.x).abs())
            .length();
        support + self.cone_sin * far <= -(2e-3 * far + 1e-4 * r.edge)
    }

    /// The cluster holding both: the union of the boxes, a ball around the
    /// union's centre holding both balls, the cone holding both cones
    /// (pbrt-v4's `DirectionCone` union), the summed flux.
    pub fn union(&self, o: &Cluster) -> Cluster {
        let bounds = self.bounds.union(o.bounds);
        let c = bounds.center();
        let radius = (c.distance(self.bounds.center()) + self.radius).max(c.distance(o.bounds.center()) + o.radius);
        let radius = (radius as f64 * (1.0 + MERGE_MARGIN)) as f32 + f32::MIN_POSITIVE;
        let (normal, theta) = merge_cones(cone_of(self), cone_of(o));
        let (normal, cone_cos, cone_sin) = if theta >= std::f64::consts::PI {
            (Vec3::ZERO, -1.0, 0.0)
        } else {
            (normal.as_vec3(), theta.cos() as f32, theta.sin() as f32)
        };
        Cluster {
            bounds,
            radius,
            flux: self.flux + o.flux,
            normal,
            cone_cos,
            cone_sin,
        }
    }
}

/// A cluster's normal cone as (unit axis, half-angle), the half-angle π
/// when it has no bound.
fn cone_of(c: &Cluster) -> (DVec3, f64) {
    let axis = c.normal.as_dvec3().normalize_or_zero();
    if axis == DVec3::ZERO || c.cone_cos <= -1.0 {
        (DVec3::ZERO, std::f64::consts::PI)
    } else {
        (axis, (c.cone_cos as f64).clamp(-1.0, 1.0).acos())
    }
}

/// The cone holding cones `a` and `b` (half-angle ≥ π: no bound).
fn merge_cones((a, ta): (DVec3, f64), (b, tb): (DVec3, f64)) -> (DVec3, f64) {
    use std::f64::consts::PI;
    if ta >= PI || tb >= PI {
        return (DVec3::ZERO, PI);
    }
    let td = angle_between(a, b);
    if (td + tb).min(PI) <= ta {
        return (a, ta + MERGE_MARGIN);
    }
    if (td + ta).min(PI) <= tb {
        return (b, tb + MERGE_MARGIN);
    }
    let to = 0.5 * (ta + td + tb);
    if to >= PI {
        return (DVec3::ZERO, PI);
    }
    // Rotate a towards b by to − ta in the plane they span.
    let w = (b - a * a.dot(b))
        .try_normalize()
        .unwrap_or_else(|| a.any_orthonormal_vector());
    let tr = to - ta;
    ((a * tr.cos() + w * tr.sin()).normalize(), to + MERGE_MARGIN)
}

/// The angle between unit vectors, well conditioned near 0 and π.
fn angle_between(a: DVec3, b: DVec3) -> f64 {
    a.cross(b).length().atan2(a.dot(b))
}

/// A node of the tree.
#[derive(Clone, Copy, Debug)]
struct Node {
    /// What the voxels under it offer.
    cluster: Cluster,
    /// A leaf's voxel index; an interior node's first child (the second
    /// follows it).
    child: u32,
    /// Whether it is a leaf (one voxel).
    leaf: bool,
}

/// The light tree over a split's high-energy voxels (module doc).
#[derive(Clone, Debug, Default)]
pub struct LightTree {
    /// The root first; an interior node's children are adjacent.
    nodes: Vec<Node>,
    /// Each node's parent (the root's is itself).
    parent: Vec<u32>,
    /// Each voxel's leaf.
    leaf_of: Vec<u32>,
}

impl LightTree {
    /// The tree over `voxels` (deterministic: see the module doc).
    pub fn build(voxels: &[HighVoxel]) -> Self {
        let clusters: Vec<Cluster> = voxels.iter().map(Cluster::of_voxel).collect();
        let mut tree = LightTree {
            nodes: Vec::with_capacity(2 * voxels.len()),
            parent: Vec::with_capacity(2 * voxels.len()),
            leaf_of: vec![0; voxels.len()],
        };
        if voxels.is_empty() {
            return tree;
        }
        let mut order: Vec<u32> = (0..voxels.len() as u32).collect();
        tree.push(0);
        let sides: Vec<u8> = voxels.iter().map(|v| v.key.side).collect();
        tree.build_node(0, &mut order, (&clusters, &sides));
        tree
    }

    /// Appends a placeholder node under `parent`.
    fn push(&mut self, parent: u32) {
        self.nodes.push(Node {
            cluster: Cluster {
                bounds: Bounds3::EMPTY,
                radius: 0.0,
                flux: 0.0,
                normal: Vec3::ZERO,
                cone_cos: -1.0,
                cone_sin: 0.0,
            },
            child: 0,
            leaf: true,
        });
        self.parent.push(parent);
    }

    /// Fills node `at` with the subtree over `items` and returns its cluster.
    fn build_node(&mut self, at: usize, items: &mut [u32], (clusters, sides): (&[Cluster], &[u8])) -> Cluster {
        if let [voxel] = *items {
            let cluster = clusters[voxel as usize];
            self.nodes[at] = Node {
                cluster,
                child: voxel,
                leaf: true,
            };
            self.leaf_of[voxel as usize] = at as u32;
            return cluster;
        }
        let side = |i: u32| sides[i as usize];
        let mid = if items.iter().any(|&i| side(i) != side(items[0])) {
            // Voxels facing different ways apart first (the top of a roof
            // and the ceiling under it share cells): a node's cone stays
            // narrow, so a subtree facing away culls whole. At the side
            // boundary nearest the middle.
            items.sort_unstable_by_key(|&i| (side(i), i));
            let half = items.len() / 2;
            (1..items.len())
                .filter(|&k| side(items[k]) != side(items[k - 1]))
                .min_by_key(|&k| k.abs_diff(half))
                .expect("two sides have a boundary")
        } else {
            let centre = |i: u32| clusters[i as usize].bounds.center();
            let spread = Bounds3::from_points(items.iter().map(|&i| centre(i))).diagonal();
            let axis = if spread.x >= spread.y && spread.x >= spread.z {
                0
            } else if spread.y >= spread.z {
                1
            } else {
                2
            };
            let mid = items.len() / 2;
            // A total order (ties by index): the same partition whatever
            // the selection algorithm does inside.
            items.select_nth_unstable_by(mid, |&a, &b| {
                centre(a)[axis].total_cmp(&centre(b)[axis]).then(a.cmp(&b))
            });
            mid
        };
        let first = self.nodes.len();
        self.push(at as u32);
        self.push(at as u32);
        let (left, right) = items.split_at_mut(mid);
        let cluster = self.build_node(first, left, (clusters, sides)).union(&self.build_node(
            first + 1,
            right,
            (clusters, sides),
        ));
        self.nodes[at] = Node {
            cluster,
            child: first as u32,
            leaf: false,
        };
        cluster
    }

    /// Number of nodes (`2n − 1` for `n` voxels).
    pub fn len(&self) -> usize {
        self.nodes.len()
    }

    /// True for the tree over no voxels.
    pub fn is_empty(&self) -> bool {
        self.nodes.is_empty()
    }

    /// Depth of the deepest leaf (the root's is 0).
    pub fn depth(&self) -> usize {
        (0..self.leaf_of.len())
            .map(|v| {
                let (mut node, mut d) = (self.leaf_of[v] as usize, 0);
                while node != 0 {
                    node = self.parent[node] as usize;
                    d += 1;
                }
                d
            })
            .max()
            .unwrap_or(0)
    }

    /// Starts the walks of gather point `r` in `walk`; returns the root's
    /// importance (0: no voxel can light `r`, nothing to sample).
    pub fn begin(&self, r: &Receiver, walk: &mut TreeWalk) -> f64 {
        walk.begin(*r, self.nodes.len());
        walk.root = if self.nodes.is_empty() { 0.0 } else { self.weigh(0, r) };
        walk.root
    }

    /// The voxel `u ∈ [0, 1)` draws for the gather point of `walk` (see
    /// [`LightTree::begin`]) and its probability: the product of the
    /// branch probabilities, each child's importance over the pair's.
    /// `None` where the walk reaches two children of importance 0 (an
    /// interior node's margins kept it, the voxels under it all cull): no
    /// ray. No look-ahead guards against that: weighing the grandchildren
    /// on every level cost a third of the walk, and it saved little (0.3 %
    /// → 0.6 % of the walks in the 20,000-voxel room of the tests' timing
    /// end so without it; at the door gap's gather points 27 % → 31 % of
    /// the walk probability, where the nodes' margins keep what their
    /// voxels cull).
    pub fn sample(&self, u: f64, walk: &mut TreeWalk) -> Option<(usize, f64)> {
        self.descend(u, walk, |_| 1.0, |_| {})
    }

    /// [`LightTree::sample`] with every node's importance multiplied by
    /// `factor[node]` (positive: a learned visibility, Vévoda et al. 2018's
    /// per-node estimate folded into the walk), so `p_v` is the product of
    /// `I_c f_c / (I_l f_l + I_r f_r)` along the path; see
    /// [`LightTree::pdfs`].
    pub fn sample_scaled(&self, u: f64, walk: &mut TreeWalk, factor: &[f32]) -> Option<(usize, f64)> {
        self.descend(u, walk, |i| factor[i] as f64, |_| {})
    }

    /// [`LightTree::sample`], pushing every node the walk enters (the root
    /// first) onto `path`: what learning tallies.
    pub fn sample_path(&self, u: f64, walk: &mut TreeWalk, path: &mut Vec<u32>) -> Option<(usize, f64)> {
        path.clear();
        self.descend(u, walk, |_| 1.0, |i| path.push(i as u32))
    }

    /// The walk of `u`: each child's importance scaled by `scale(child)`,
    /// every node entered passed to `enter`. A scale of 1 multiplies
    /// exactly, so [`LightTree::sample`]'s draws are the unscaled walk's.
    #[inline]
    fn descend(
        &self,
        mut u: f64,
        walk: &mut TreeWalk,
        scale: impl Fn(usize) -> f64,
        mut enter: impl FnMut(usize),
    ) -> Option<(usize, f64)> {
        if self.nodes.is_empty() || walk.root.partial_cmp(&0.0) != Some(std::cmp::Ordering::Greater) {
            return None;
        }
        let (mut node, mut pdf) = (0usize, 1.0f64);
        loop {
            enter(node);
            let Node { child, leaf, .. } = self.nodes[node];
            if leaf {
                return Some((child as usize, pdf));
            }
            let (il, ir) = self.children(child as usize, walk);
            let (il, ir) = (il * scale(child as usize), ir * scale(child as usize + 1));
            let total = il + ir;
            if total.partial_cmp(&0.0) != Some(std::cmp::Ordering::Greater) {
                return None;
            }
            let (pl, pr) = (il / total, ir / total);
            if u < pl {
                (u, pdf, node) = (u / pl, pdf * pl, child as usize);
            } else {
                (u, pdf, node) = ((u - pl) / pr, pdf * pr, child as usize + 1);
            }
            // Rounding must not push u out of [0, 1).
            u = u.clamp(0.0, 1.0 - f64::EPSILON);
        }
    }

    /// The probabilities that [`LightTree::sample`] and
    /// [`LightTree::sample_scaled`] (with `factor`) draw `voxel` for the
    /// gather point of `walk`, in one climb from its leaf.
    pub fn pdfs(&self, voxel: usize, walk: &mut TreeWalk, factor: &[f32]) -> (f64, f64) {
        if self.nodes.is_empty() || walk.root.partial_cmp(&0.0) != Some(std::cmp::Ordering::Greater) {
            return (0.0, 0.0);
        }
        let mut node = self.leaf_of[voxel] as usize;
        let (mut plain, mut scaled) = (1.0, 1.0);
        while node != 0 {
            let first = self.nodes[self.parent[node] as usize].child as usize;
            let (il, ir) = self.children(first, walk);
            let (sl, sr) = (il * factor[first] as f64, ir * factor[first + 1] as f64);
            if (il + ir).partial_cmp(&0.0) != Some(std::cmp::Ordering::Greater) {
                return (0.0, 0.0);
            }
            let (i, s) = if node == first { (il, sl) } else { (ir, sr) };
            plain *= i / (il + ir);
            scaled *= s / (sl + sr);
            node = self.parent[node] as usize;
        }
        (plain, scaled)
    }

    /// The parent of node `i` (the root's is itself): nodes follow their
    /// parents, so a pass in index order meets every parent first.
    pub fn parent(&self, i: usize) -> usize {
        self.parent[i] as usize
    }

    /// The leaf node of `voxel`.
    pub fn leaf(&self, voxel: usize) -> usize {
        self.leaf_of[voxel] as usize
    }

    /// The probability that [`LightTree::sample`] draws `voxel` for the
    /// gather point of `walk`.
    pub fn pdf(&self, voxel: usize, walk: &mut TreeWalk) -> f64 {
        if self.nodes.is_empty() || walk.root.partial_cmp(&0.0) != Some(std::cmp::Ordering::Greater) {
            return 0.0;
        }
        let mut node = self.leaf_of[voxel] as usize;
        let mut pdf = 1.0;
        while node != 0 {
            let first = self.nodes[self.parent[node] as usize].child as usize;
            let (il, ir) = self.children(first, walk);
            let total = il + ir;
            if total.partial_cmp(&0.0) != Some(std::cmp::Ordering::Greater) {
                return 0.0;
            }
            pdf *= if node == first { il } else { ir } / total;
            node = self.parent[node] as usize;
        }
        pdf
    }

    /// The importances of the pair of children at `first` and `first + 1`
    /// at the walk's gather point. A walk weighs both at every level, so
    /// the memo holds pairs: one look-up a level. A slot shared by two
    /// pairs is overwritten, and the pair weighed again gives the same
    /// bits (a pure function of the nodes and the receiver), so the
    /// probabilities stay exact whatever the memo forgets.
    #[inline]
    fn children(&self, first: usize, walk: &mut TreeWalk) -> (f64, f64) {
        // Children come in pairs at odd indices (the root is 0).
        let pair = (first >> 1) as u32;
        let slot = pair as usize & (walk.memo.len() - 1);
        let memo = walk.memo[slot];
        if memo.stamp == walk.stamp && memo.pair == pair {
            return memo.importance;
        }
        let importance = (self.weigh(first, &walk.receiver), self.weigh(first + 1, &walk.receiver));
        walk.memo[slot] = PairMemo {
            stamp: walk.stamp,
            pair,
            importance,
        };
        importance
    }

    /// Node `i`'s importance at `r`: a leaf's is the voxel's contribution
    /// weight, an interior node's takes its margins.
    #[inline]
    fn weigh(&self, i: usize, r: &Receiver) -> f64 {
        let Node { cluster, leaf, .. } = &self.nodes[i];
        cluster.weigh(r, if *leaf { LEAF } else { NODE })
    }
}

/// How many pairs of node importances a [`TreeWalk`] keeps: 24 bytes each,
/// so the memo stays in the first-level cache (48 KiB) however many voxels
/// the tree holds — a memo over every node (40,000 at 20,000 voxels) left
/// the walk waiting on memory.
const MEMO_SLOTS: usize = 2048;

/// A memo slot: the importances of one pair of children at one gather point.
#[derive(Clone, Copy, Debug, Default)]
struct PairMemo {
    /// The gather point's stamp.
    stamp: u32,
    /// The pair (its first child's index / 2).
    pair: u32,
    /// Both children's importances.
    importance: (f64, f64),
}

/// One worker's memory of the node importances at the current gather
/// point (stamped, so a new gather point costs no clearing).
#[derive(Clone, Debug)]
pub struct TreeWalk {
    receiver: Receiver,
    stamp: u32,
    /// The root's importance.
    root: f64,
    /// Pairs of children's importances, direct-mapped by pair index.
    memo: Vec<PairMemo>,
}

impl Default for TreeWalk {
    fn default() -> Self {
        TreeWalk {
            receiver: Receiver {
                x: Vec3::ZERO,
                n: Vec3::Z,
                near_distance: 0.0,
                edge: 0.0,
            },
            stamp: 0,
            root: 0.0,
            memo: Vec::new(),
        }
    }
}

impl TreeWalk {
    /// Forgets the last gather point's importances: walks from `receiver`
    /// in a tree of `nodes` nodes follow.
    fn begin(&mut self, receiver: Receiver, nodes: usize) {
        let slots = (nodes / 2).next_power_of_two().clamp(1, MEMO_SLOTS);
        if self.memo.len() != slots {
            self.memo = vec![PairMemo::default(); slots];
            self.stamp = 0;
        }
        self.stamp = self.stamp.wrapping_add(1);
        if self.stamp == 0 {
            self.memo.fill(PairMemo::default());
            self.stamp = 1;
        }
        self.receiver = receiver;
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::VoxelKey;
    use sl_geometry::sampling::{RandomStream, sample_uniform_sphere};
    use sl_testkit::chi2::chi2_test;

    /// `n` voxels of edge 0.1 scattered over a 4 m room's six faces (each
    /// facing inwards, its photons' normals within a cone around the
    /// face's), every 17th without a normal bound; fluxes over two decades.
    pub(crate) fn room_voxels(n: usize, seed: u64) -> Vec<HighVoxel> {
        let mut rng = RandomStream::keyed(seed, 1, 0);
        let edge = 0.1;
        (0..n)
            .map(|i| {
                let face = i % 6;
                let (axis, sign) = (face / 2, if face % 2 == 0 { 1.0 } else { -1.0 });
                let mut p = Vec3::new(rng.uniform(), rng.uniform(), rng.uniform()) * 4.0;
                p[axis] = if sign > 0.0 { 0.0 } else { 4.0 };
                let mut normal = Vec3::ZERO;
                normal[axis] = sign;
                let tilt = (sample_uniform_sphere(rng.uniform2()) * 0.3).reject_from(normal);
                let normal = (normal + tilt).normalize();
                let cone_cos = 0.6 + 0.4 * rng.uniform();
                let size = Vec3::new(rng.uniform(), rng.uniform(), rng.uniform()) * edge;
                let mut lo = p - size * 0.5;
                lo[axis] = p[axis] - 0.01 * size[axis];
                let hi = lo + size;
                let no_bound = i % 17 == 3;
                HighVoxel {
                    key: VoxelKey {
                        cell: [i as i32, 0, 0],
                        side: face as u8,
                    },
                    first: 0,
                    count: 1 + rng.below(50),
                    flux: Vec3::new(1.0, 0.8, 0.5) * 10f32.powf(2.0 * rng.uniform() - 3.0),
                    normal: if no_bound { Vec3::ZERO } else { normal },
                    bounds: Bounds3::from_points([lo, hi]),
                    cone_cos: if no_bound { -1.0 } else { cone_cos },
                    cone_sin: if no_bound {
                        0.0
                    } else {
                        (1.0 - cone_cos * cone_cos).sqrt()
                    },
                }
            })
            .collect()
    }

    fn receiver(x: Vec3, n: Vec3) -> Receiver {
        Receiver {
            x,
            n,
            near_distance: 0.2,
            edge: 0.1,
        }
    }

    /// The exact contribution weight of voxel `v` at `r` (what a leaf weighs).
    fn weight(v: &HighVoxel, r: &Receiver) -> f64 {
        let c = Cluster::of_voxel(v);
        c.reach(r).map_or(0.0, |reach| c.importance(r, reach))
    }

    /// The build is a binary tree over every voxel once: each node's box,
    /// ball and flux hold its children's; the same voxels give the same
    /// tree; the depth is logarithmic (median splits); no node below the
    /// parting of the sides mixes two.
    #[test]
    fn the_tree_holds_every_voxel_once() {
        let voxels = room_voxels(1000, 1);
        let tree = LightTree::build(&voxels);
        assert_eq!(tree.len(), 2 * voxels.len() - 1);
        // ⌈log₂ 1000⌉ = 10, and at most 3 more to part the 6 sides.
        assert!((10..=13).contains(&tree.depth()), "depth {}", tree.depth());
        let mut seen = vec![0; voxels.len()];
        for (i, node) in tree.nodes.iter().enumerate() {
            if node.leaf {
                seen[node.child as usize] += 1;
                assert_eq!(tree.leaf_of[node.child as usize] as usize, i);
                continue;
            }
            let c = &node.cluster;
            let mut flux = 0.0;
            for k in [node.child, node.child + 1] {
                assert_eq!(tree.parent[k as usize] as usize, i);
                let d = &tree.nodes[k as usize].cluster;
                assert_eq!(c.bounds.union(d.bounds), c.bounds);
                assert!(c.bounds.center().distance(d.bounds.center()) + d.radius <= c.radius);
                flux += d.flux;
            }
            assert!((c.flux - flux).abs() <= 1e-5 * flux);
        }
        assert!(seen.iter().all(|&s| s == 1));
        // The six sides part in the top three levels: a node three below
        // the root holds voxels of one side.
        let under = |node: usize| -> Vec<u8> {
            (0..voxels.len())
                .filter(|&v| {
                    let mut k = tree.leaf_of[v] as usize;
                    while k != node && k != 0 {
                        k = tree.parent[k] as usize;
                    }
                    k == node
                })
                .map(|v| voxels[v].key.side)
                .collect()
        };
        let mut level = vec![0usize];
        for _ in 0..3 {
            level = level
                .iter()
                .flat_map(|&k| {
                    let n = tree.nodes[k];
                    if n.leaf {
                        vec![k]
                    } else {
                        vec![n.child as usize, n.child as usize + 1]
                    }
                })
                .collect();
        }
        for k in level {
            let mut s = under(k);
            s.sort_unstable();
            s.dedup();
            assert_eq!(s.len(), 1, "node {k} holds sides {s:?}");
        }
        let again = LightTree::build(&voxels);
        assert!(
            tree.nodes
                .iter()
                .zip(&again.nodes)
                .all(|(a, b)| a.cluster == b.cluster && a.child == b.child)
        );
        assert_eq!(LightTree::build(&[]).len(), 0);
        assert_eq!(LightTree::build(&voxels[..1]).len(), 1);
    }

    /// A merged cone holds every direction of both cones.
    #[test]
    fn merged_cones_hold_both() {
        let mut rng = RandomStream::keyed(3, 3, 3);
        for _ in 0..2000 {
            let cone = |rng: &mut RandomStream| {
                let axis = sample_uniform_sphere(rng.uniform2()).as_dvec3().normalize();
                (axis, rng.uniform() as f64 * 1.6)
            };
            let (a, b) = (cone(&mut rng), cone(&mut rng));
            let (m, tm) = merge_cones(a, b);
            if tm >= std::f64::consts::PI {
                continue;
            }
            for (axis, t) in [a, b] {
                // The farthest direction of a cone from m's axis.
                let angle = angle_between(m, axis) + t;
                assert!(angle <= tm, "{a:?} ∪ {b:?} = {m:?}, {tm}: {angle}");
            }
        }
    }

    /// issue 14 (3): the walk draws each voxel with the probability it
    /// returns, and that is `LightTree::pdf` (χ² over 400,000 draws from
    /// three gather points); a pdf off by one branch's factor fails.
    #[test]
    fn walk_frequencies_match_the_returned_pdf() {
        let voxels = room_voxels(300, 2);
        let tree = LightTree::build(&voxels);
        let mut walk = TreeWalk::default();
        let mut rng = RandomStream::keyed(5, 5, 5);
        for (x, n) in [
            (Vec3::new(2.0, 0.0, 2.0), Vec3::Y),
            (Vec3::new(0.0, 1.0, 3.0), Vec3::X),
            (Vec3::new(1.3, 4.0, 0.4), -Vec3::Y),
        ] {
            let r = receiver(x, n);
            assert!(tree.begin(&r, &mut walk) > 0.0);
            let pdf: Vec<f64> = (0..voxels.len()).map(|v| tree.pdf(v, &mut walk)).collect();
            let total: f64 = pdf.iter().sum();
            assert!(total > 0.9 && total <= 1.0 + 1e-9, "{total}");
            let draws = 400_000;
            let (mut observed, mut none) = (vec![0.0; voxels.len()], 0.0);
            for _ in 0..draws {
                let u = rng.uniform() as f64 + rng.uniform() as f64 / (1u64 << 24) as f64;
                match tree.sample(u, &mut walk) {
                    Some((v, p)) => {
                        assert!((p - pdf[v]).abs() <= 1e-9 * pdf[v], "voxel {v}: {p} vs {}", pdf[v]);
                        observed[v] += 1.0;
                    }
                    None => none += 1.0,
                }
            }
            let mut expected: Vec<f64> = pdf.iter().map(|p| p * draws as f64).collect();
            observed.push(none);
            expected.push((1.0 - total).max(0.0) * draws as f64);
            chi2_test(&observed, &expected).unwrap();
            // The same draws judged against a pdf with one wrong branch
            // factor (the root's left subtree doubled) must fail.
            let left = tree.nodes[0].child as usize;
            let mut wrong = expected.clone();
            for (v, e) in wrong.iter_mut().enumerate().take(voxels.len()) {
                let mut node = tree.leaf_of[v] as usize;
                while tree.parent[node] != 0 {
                    node = tree.parent[node] as usize;
                }
                if node == left {
                    *e *= 1.2;
                }
            }
            assert!(chi2_test(&observed, &wrong).is_err(), "the test can fail");
        }
    }

    /// issue 14 (1): the walk with learned per-node factors draws each
    /// voxel with the probability [`LightTree::pdfs`] returns for it (χ²
    /// over 400,000 draws), which is not the unscaled walk's (the same
    /// draws fail against it); the unscaled probability `pdfs` returns is
    /// `pdf`'s bit for bit, and the unscaled walk draws what `sample_path`
    /// draws, along the path it records.
    #[test]
    fn scaled_walk_frequencies_match_the_returned_pdf() {
        let voxels = room_voxels(300, 7);
        let tree = LightTree::build(&voxels);
        let mut rng = RandomStream::keyed(8, 8, 8);
        // Factors over two decades, as a learned visibility.
        let factor: Vec<f32> = (0..tree.len()).map(|_| 10f32.powf(-2.0 * rng.uniform())).collect();
        let mut walk = TreeWalk::default();
        let r = receiver(Vec3::new(2.0, 1.0, 2.0), Vec3::Y);
        assert!(tree.begin(&r, &mut walk) > 0.0);
        let pdfs: Vec<(f64, f64)> = (0..voxels.len()).map(|v| tree.pdfs(v, &mut walk, &factor)).collect();
        for (v, (plain, _)) in pdfs.iter().enumerate() {
            assert_eq!(plain.to_bits(), tree.pdf(v, &mut walk).to_bits(), "voxel {v}");
        }
        let total: f64 = pdfs.iter().map(|p| p.1).sum();
        assert!(total > 0.5 && total <= 1.0 + 1e-9, "{total}");
        let draws = 400_000;
        let (mut observed, mut none) = (vec![0.0; voxels.len()], 0.0);
        let mut path = Vec::new();
        for _ in 0..draws {
            let u = rng.uniform() as f64 + rng.uniform() as f64 / (1u64 << 24) as f64;
            match tree.sample_scaled(u, &mut walk, &factor) {
                Some((v, p)) => {
                    assert!((p - pdfs[v].1).abs() <= 1e-9 * p, "voxel {v}: {p} vs {:?}", pdfs[v]);
                    observed[v] += 1.0;
                }
                None => none += 1.0,
            }
            let plain = tree.sample(u, &mut walk);
            assert_eq!(plain, tree.sample_path(u, &mut walk, &mut path));
            if let Some((v, _)) = plain {
                assert_eq!(*path.last().unwrap() as usize, tree.leaf(v));
                assert!(path.windows(2).all(|w| tree.parent(w[1] as usize) == w[0] as usize));
            }
        }
        let mut expected: Vec<f64> = pdfs.iter().map(|p| p.1 * draws as f64).collect();
        observed.push(none);
        expected.push((1.0 - total).max(0.0) * draws as f64);
        chi2_test(&observed, &expected).unwrap();
        let plain_total: f64 = pdfs.iter().map(|p| p.0).sum();
        let mut unscaled: Vec<f64> = pdfs.iter().map(|p| p.0 * draws as f64).collect();
        unscaled.push((1.0 - plain_total).max(0.0) * draws as f64);
        assert!(chi2_test(&observed, &unscaled).is_err(), "the test can fail");
    }

    /// Whether every photon a voxel's box and cone allow faces away from
    /// `x`: `N·(x − p) + sin θ |x − p| < 0` at each of the box's corners (a
    /// convex function of `p`: its maximum over the box is at a corner).
    fn faces_away_at_every_corner(v: &HighVoxel, x: Vec3) -> bool {
        (0..8).all(|k| {
            let (lo, hi) = (v.bounds.min, v.bounds.max);
            let c = Vec3::new(
                if k & 1 == 0 { lo.x } else { hi.x },
                if k & 2 == 0 { lo.y } else { hi.y },
                if k & 4 == 0 { lo.z } else { hi.z },
            );
            v.cone_cos > 0.0 && v.normal.dot(x - c) + v.cone_sin * (x - c).length() < 0.0
        })
    }

    /// issue 14 (3): no voxel that can contribute gets probability 0 — at
    /// gather points all over the room, on every face and in the air, with
    /// any normal — and none that cannot is drawn: a leaf weighs the
    /// contribution weight, or 0 where its box and cone say every photon
    /// faces away (checked at the box's corners), which the weight's ball
    /// angle does not see.
    #[test]
    fn every_voxel_that_can_contribute_keeps_a_positive_pdf() {
        let voxels = room_voxels(500, 4);
        let tree = LightTree::build(&voxels);
        let mut walk = TreeWalk::default();
        let mut rng = RandomStream::keyed(6, 6, 6);
        let (mut culled, mut kept, mut faced_away) = (0, 0, 0);
        for _ in 0..400 {
            let x = Vec3::new(rng.uniform(), rng.uniform(), rng.uniform()) * 4.4 - 0.2;
            let n = sample_uniform_sphere(rng.uniform2());
            let r = receiver(x, n);
            tree.begin(&r, &mut walk);
            for (i, v) in voxels.iter().enumerate() {
                let (w, p) = (weight(v, &r), tree.pdf(i, &mut walk));
                assert!(p == 0.0 || w > 0.0, "voxel {i} at {x} (n {n}): weight {w}, pdf {p}");
                if w > 0.0 && p == 0.0 {
                    assert!(faces_away_at_every_corner(v, x), "voxel {i} at {x} (n {n}) is lost");
                    faced_away += 1;
                } else if w > 0.0 {
                    kept += 1;
                } else {
                    culled += 1;
                }
            }
        }
        // All cases occur (a third to two thirds of the voxels cull).
        assert!(culled > 30_000 && kept > 30_000, "{culled} culled, {kept} kept");
        // Rare here (a voxel's own ball is small; the door gap's test in
        // sl-gather has the walls where it matters), but it occurs.
        assert!(faced_away > 0, "{faced_away} culled by the box and cone alone");
    }
}
