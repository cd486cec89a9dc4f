//! A balanced kd-tree over points for k-nearest-neighbour queries within a
//! maximum radius, with a per-point filter (the normal test of density
//! estimation) applied during the search.
//!
//! Layout: an implicit median tree. The points are permuted so that every
//! inner node splits its index range in the middle (`select_nth_unstable`
//! on the axis of largest extent, deterministic), down to leaves of at
//! most `LEAF` points stored contiguously and scanned linearly. The split
//! planes live in a separate compact array in breadth-first order, so the
//! descent touches a few cache lines, not one per level. Built with
//! `rayon::join` on big ranges.
//!
//! Two stores of the points, one build order and one search: [`KdTree`]
//! copies them (16 bytes a point, leaves scanned in one cache-friendly
//! run: the precomputed-irradiance records, looked up by every gather
//! ray), [`IndexedKdTree`] keeps only their indices (4 bytes a point) and
//! reads positions from the caller's array (a photon map: the photons are
//! not copied, issue 15's memory target). Both give the same neighbours
//! in the same order.
//!
//! Queries descend to the leaf on the query's side first and visit a far
//! subtree only while the distance from the query to its cell (a box,
//! tracked per axis as in Arya & Mount's incremental search) is within
//! the current bound: the k-th neighbour's distance once k are found, the
//! maximum radius until then. The k best are kept as a sorted list for
//! small k (branch-friendly, no final sort) and a binary heap for large k.

use glam::Vec3;
use std::sync::atomic::{AtomicU64, Ordering::Relaxed};

/// Ranges below this size are built on the calling thread.
const PARALLEL_BUILD_MIN: usize = 1 << 14;
/// [`IndexedKdTree`] builds subtrees of at most this many points in a
/// local copy of their points (16 bytes a point, 16 MiB per thread).
const LOCAL_BUILD_MAX: usize = 1 << 20;
/// Ranges of at most this many points are leaves: scanned in one pass,
/// cheaper than descending the last levels.
const LEAF: usize = 16;
/// Traversal stack depth: at most one entry per tree level, and a tree
/// over fewer than 2³² points has fewer than 32 levels.
const STACK: usize = 32;
/// Up to this k, the neighbours are kept in a sorted list (insertion is
/// O(k) but predictable); above, in a heap (O(log k)).
const SORTED_MAX_K: usize = 64;

/// A point with its index in the caller's array.
#[derive(Clone, Copy, Debug, Default)]
struct Entry {
    p: Vec3,
    index: u32,
}

/// A split plane.
#[derive(Clone, Copy, Debug, Default)]
struct Node {
    split: f32,
    axis: u32,
}

/// An implicit balanced kd-tree over a permutation of input points.
#[derive(Clone, Debug, Default)]
pub struct KdTree {
    /// Points (with original indices) in tree order.
    entries: Vec<Entry>,
    /// Split planes of the inner nodes in breadth-first order: the root at
    /// 1, the children of node `i` at `2i` (below the plane) and `2i + 1`.
    /// Node `i` of range `lo..hi` splits it at `mid = lo + (hi − lo)/2`
    /// into `lo..mid` and `mid..hi`; ranges of at most `LEAF` are leaves.
    nodes: Vec<Node>,
}

/// A kd-tree like [`KdTree`] over points the caller keeps: only their
/// indices, in tree order; every call takes `point(index)`, the same
/// function of the index the tree was built with.
#[derive(Clone, Debug, Default)]
pub struct IndexedKdTree {
    /// Point indices in tree order.
    order: Vec<u32>,
    /// Split planes, as [`KdTree`]'s.
    nodes: Vec<Node>,
}

/// One neighbour found by a query.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Neighbour {
    /// Squared distance to the query point.
    pub d2: f32,
    /// Index in the caller's original array.
    pub index: u32,
}

/// Splits `entries` (node `id`) and its subranges. Nodes are written once
/// each, by whichever thread builds them (atomics keep it safe code).
fn build_range(entries: &mut [Entry], nodes: &[AtomicU64], id: usize) {
    let n = entries.len();
    if n <= LEAF {
        return;
    }
    let (lo, hi) = entries
        .iter()
        .fold((Vec3::INFINITY, Vec3::NEG_INFINITY), |(lo, hi), e| {
            (lo.min(e.p), hi.max(e.p))
        });
    let axis = widest_axis(hi - lo);
    let mid = n / 2;
    // The order of `total_cmp` on the axis, ties by index, as one integer
    // (one compare instead of two chained ones: the build's hot loop),
    // with the axis fixed per call: `p[axis]` inside the key was an
    // index match in every comparison.
    let key = |x: f32, e: &Entry| (ordered_bits(x) << 32) | e.index as u64;
    match axis {
        0 => entries.select_nth_unstable_by_key(mid, |e| key(e.p.x, e)),
        1 => entries.select_nth_unstable_by_key(mid, |e| key(e.p.y, e)),
        _ => entries.select_nth_unstable_by_key(mid, |e| key(e.p.z, e)),
    };
    // Everything before `mid` is ≤ the split, everything from it on ≥.
    let split = entries[mid].p[axis];
    nodes[id].store(((split.to_bits() as u64) << 32) | axis as u64, Relaxed);
    let (el, er) = entries.split_at_mut(mid);
    if n >= PARALLEL_BUILD_MIN {
        rayon::join(|| build_range(el, nodes, 2 * id), || build_range(er, nodes, 2 * id + 1));
    } else {
        build_range(el, nodes, 2 * id);
        build_range(er, nodes, 2 * id + 1);
    }
}

/// [`build_range`] over indices into the caller's points: each level above
/// `LOCAL_BUILD_MAX` points sorts a scratch copy of the range's keys (the
/// key holds the index in its low bits), so selection compares plain
/// integers instead of fetching a point per comparison; smaller subtrees
/// are built in a local copy of their points. The same keys give the same
/// partition as [`KdTree`]'s.
fn build_indexed_range(order: &mut [u32], nodes: &[AtomicU64], id: usize, point: &(impl Fn(u32) -> Vec3 + Sync)) {
    let n = order.len();
    if n <= LEAF {
        return;
    }
    if n <= LOCAL_BUILD_MAX {
        // A small subtree: its points copied once into a local buffer and
        // built there as `KdTree` builds (the same keys, so the same
        // partition), instead of fetching each point again at every level.
        let mut entries: Vec<Entry> = order.iter().map(|&i| Entry { p: point(i), index: i }).collect();
        build_range(&mut entries, nodes, id);
        for (o, e) in order.iter_mut().zip(&entries) {
            *o = e.index;
        }
        return;
    }
    let (lo, hi) = order.iter().fold((Vec3::INFINITY, Vec3::NEG_INFINITY), |(lo, hi), &i| {
        let p = point(i);
        (lo.min(p), hi.max(p))
    });
    let axis = widest_axis(hi - lo);
    let mid = n / 2;
    let mut keys: Vec<u64> = order
        .iter()
        .map(|&i| (ordered_bits(point(i)[axis]) << 32) | i as u64)
        .collect();
    keys.select_nth_unstable(mid);
    for (o, k) in order.iter_mut().zip(&keys) {
        *o = *k as u32;
    }
    drop(keys);
    let split = point(order[mid])[axis];
    nodes[id].store(((split.to_bits() as u64) << 32) | axis as u64, Relaxed);
    let (el, er) = order.split_at_mut(mid);
    if n >= PARALLEL_BUILD_MIN {
        rayon::join(
            || build_indexed_range(el, nodes, 2 * id, point),
            || build_indexed_range(er, nodes, 2 * id + 1, point),
        );
    } else {
        build_indexed_range(el, nodes, 2 * id, point);
        build_indexed_range(er, nodes, 2 * id + 1, point);
    }
}

/// The axis of a box's largest extent (x before y before z on ties).
fn widest_axis(ext: Vec3) -> usize {
    if ext.x >= ext.y && ext.x >= ext.z {
        0
    } else if ext.y >= ext.z {
        1
    } else {
        2
    }
}

/// Split planes for `n` points: the inner nodes' slots, zeroed, for
/// `build_range` to fill. Ranges at depth d hold at most ⌈n / 2^d⌉
/// points: inner nodes are at depths below the first where that is at
/// most `LEAF`.
fn node_slots(n: usize) -> Vec<AtomicU64> {
    let mut levels = 0;
    while n.div_ceil(1 << levels) > LEAF {
        levels += 1;
    }
    (0..1usize << levels).map(|_| AtomicU64::new(0)).collect()
}

/// The split planes `build_range` wrote.
fn into_nodes(slots: Vec<AtomicU64>) -> Vec<Node> {
    slots
        .into_iter()
        .map(|a| {
            let v = a.into_inner();
            Node {
                split: f32::from_bits((v >> 32) as u32),
                axis: (v & 3) as u32,
            }
        })
        .collect()
}

/// `x`'s bits as an unsigned integer in the order of `f32::total_cmp`:
/// negative numbers have their bits flipped (larger magnitude, smaller),
/// the others the sign bit set (above every negative one).
#[inline(always)]
fn ordered_bits(x: f32) -> u64 {
    let b = x.to_bits();
    // A negative float's bits all flipped, a positive one's sign bit set:
    // as one mask, so the comparator has no branch on the sign.
    let flip = ((b as i32 >> 31) as u32) | 1 << 31;
    u64::from(b ^ flip)
}

/// True when `a` ranks before `b`: nearer, or as near with a smaller index
/// (so results do not depend on visiting order).
#[inline(always)]
fn ranks_before(a: &Neighbour, b: &Neighbour) -> bool {
    a.d2 < b.d2 || (a.d2 == b.d2 && a.index < b.index)
}

/// The search bound once `worst` is the k-th neighbour: only points at
/// most as far can still enter (equal distances compete by index), i.e.
/// `d2 <= worst`, i.e. `d2 < next_up(worst)`. `worst` is finite, not
/// negative and below the maximum radius, so the bound never grows.
#[inline(always)]
fn bound_after(worst: f32) -> f32 {
    f32::from_bits(worst.to_bits() + 1)
}

/// The k best neighbours found so far and the search bound: a point is a
/// candidate when `d2 < bound`. Up to `SORTED_MAX_K`, `list` is sorted
/// (nearest first); above, it is a max-heap (worst at index 0), sorted at
/// the end.
struct Best<'a, const HEAP: bool> {
    list: &'a mut Vec<Neighbour>,
    k: usize,
    bound: f32,
}

impl<const HEAP: bool> Best<'_, HEAP> {
    /// Offers a candidate with `d2 < self.bound`.
    #[inline(always)]
    fn offer(&mut self, n: Neighbour) {
        if HEAP { self.offer_heap(n) } else { self.offer_sorted(n) }
    }

    #[inline(always)]
    fn offer_sorted(&mut self, n: Neighbour) {
        let list = &mut *self.list;
        if list.len() == self.k {
            // The last one goes, if `n` ranks before it.
            if !ranks_before(&n, &list[self.k - 1]) {
                return;
            }
            list.pop();
        }
        list.push(n);
        // Shift the farther ones up by one (on a slice: no reloads of the
        // length, no bounds checks).
        let s = &mut list[..];
        let mut i = s.len() - 1;
        while i > 0 && ranks_before(&n, &s[i - 1]) {
            s[i] = s[i - 1];
            i -= 1;
        }
        s[i] = n;
        if s.len() == self.k {
            self.bound = bound_after(s[s.len() - 1].d2);
        }
    }

    #[inline(always)]
    fn offer_heap(&mut self, n: Neighbour) {
        if let Some(worst) = heap_offer(self.list, self.k, n) {
            self.bound = bound_after(worst);
        }
    }
}

/// Offers `n` to the max-heap `heap` of at most `k` (worst at index 0);
/// returns the worst one's distance when the heap is full afterwards.
/// Out of line: keeps the common small-k search loop compact.
#[inline(never)]
fn heap_offer(heap: &mut Vec<Neighbour>, k: usize, n: Neighbour) -> Option<f32> {
    if heap.len() < k {
        // Sift up.
        heap.push(n);
        let mut i = heap.len() - 1;
        while i > 0 {
            let parent = (i - 1) / 2;
            if !ranks_before(&heap[parent], &n) {
                break;
            }
            heap[i] = heap[parent];
            i = parent;
        }
        heap[i] = n;
        if heap.len() < k {
            return None;
        }
    } else if ranks_before(&n, &heap[0]) {
        // Replace the worst and sift down.
        let len = heap.len();
        let mut i = 0;
        loop {
            let l = 2 * i + 1;
            if l >= len {
                break;
            }
            let c = if l + 1 < len && ranks_before(&heap[l], &heap[l + 1]) {
                l + 1
            } else {
                l
            };
            if !ranks_before(&n, &heap[c]) {
                break;
            }
            heap[i] = heap[c];
            i = c;
        }
        heap[i] = n;
    } else {
        return None;
    }
    Some(heap[0].d2)
}

impl KdTree {
    /// Builds the tree over `points` (non-finite points are left out).
    pub fn build(points: &[Vec3]) -> Self {
        Self::from_points(points.iter().copied())
    }

    /// [`build`](Self::build) over points as they come (the `i`-th has
    /// index `i`), without collecting them first.
    pub fn from_points(points: impl Iterator<Item = Vec3>) -> Self {
        let mut entries: Vec<Entry> = points
            .enumerate()
            .filter(|(_, p)| p.is_finite())
            .map(|(i, p)| Entry { p, index: i as u32 })
            .collect();
        let nodes = node_slots(entries.len());
        build_range(&mut entries, &nodes, 1);
        Self {
            entries,
            nodes: into_nodes(nodes),
        }
    }

    /// Number of points.
    pub fn len(&self) -> usize {
        self.entries.len()
    }

    /// True when empty.
    pub fn is_empty(&self) -> bool {
        self.entries.is_empty()
    }

    /// The `k` nearest points to `x` with squared distance `< r2_max` that
    /// pass `accept(original_index)`, in `out` sorted by distance (nearest
    /// first, equal distances by index: the same as sorting all accepted
    /// points in range and keeping the first `k`). `out` is cleared first;
    /// its capacity is reused.
    pub fn knn(&self, x: Vec3, k: usize, r2_max: f32, accept: impl Fn(u32) -> bool, out: &mut Vec<Neighbour>) {
        let entries = &self.entries[..];
        let q = Query {
            nodes: &self.nodes,
            len: entries.len(),
            x,
            k,
            r2_max,
        };
        knn(&q, |s| (entries[s].p, entries[s].index), accept, out);
    }
}

impl IndexedKdTree {
    /// Builds the tree over the points `point(0), …, point(n − 1)`
    /// (non-finite ones are left out).
    pub fn build(n: usize, point: impl Fn(u32) -> Vec3 + Sync) -> Self {
        let mut order: Vec<u32> = (0..n as u32).filter(|&i| point(i).is_finite()).collect();
        let nodes = node_slots(order.len());
        build_indexed_range(&mut order, &nodes, 1, &point);
        Self {
            order,
            nodes: into_nodes(nodes),
        }
    }

    /// Number of points.
    pub fn len(&self) -> usize {
        self.order.len()
    }

    /// True when empty.
    pub fn is_empty(&self) -> bool {
        self.order.is_empty()
    }

    /// [`KdTree::knn`] over the points `point` gives (the function the tree
    /// was built with).
    pub fn knn(
        &self,
        point: impl Fn(u32) -> Vec3,
        x: Vec3,
        k: usize,
        r2_max: f32,
        accept: impl Fn(u32) -> bool,
        out: &mut Vec<Neighbour>,
    ) {
        let order = &self.order[..];
        let at = |s: usize| {
            let i = order[s];
            (point(i), i)
        };
        let q = Query {
            nodes: &self.nodes,
            len: order.len(),
            x,
            k,
            r2_max,
        };
        knn(&q, at, accept, out);
    }
}

/// The query of both trees: slot `s` (in tree order) at `at(s)`
/// (position and index).
fn knn(q: &Query, at: impl Fn(usize) -> (Vec3, u32), accept: impl Fn(u32) -> bool, out: &mut Vec<Neighbour>) {
    out.clear();
    if q.k == 0 || q.len == 0 || q.r2_max.is_nan() || q.r2_max <= 0.0 {
        return;
    }
    if q.k <= SORTED_MAX_K {
        search::<false>(q, at, accept, out);
    } else {
        search::<true>(q, at, accept, out);
        out.sort_unstable_by(|a, b| a.d2.total_cmp(&b.d2).then(a.index.cmp(&b.index)));
    }
}

/// A query against a tree of `len` points with split planes `nodes`: the
/// `k` nearest to `x` within squared distance `r2_max`.
struct Query<'a> {
    nodes: &'a [Node],
    len: usize,
    x: Vec3,
    k: usize,
    r2_max: f32,
}

/// The search of `knn`, the neighbours kept in a sorted list or, with
/// `HEAP`, in a heap. Out of line, one per strategy (and filter).
#[inline(never)]
fn search<const HEAP: bool>(
    q: &Query,
    at: impl Fn(usize) -> (Vec3, u32),
    accept: impl Fn(u32) -> bool,
    out: &mut Vec<Neighbour>,
) {
    let (nodes, x) = (q.nodes, q.x);
    let mut best = Best::<HEAP> {
        list: out,
        k: q.k,
        bound: q.r2_max,
    };
    // Far subtrees still to visit: node, range, and per-axis gaps from
    // the query to the subtree's cell (zero on axes where it holds x).
    let mut stack = [(0u32, 0u32, 0u32, Vec3::ZERO); STACK];
    let mut sp = 0usize;
    let (mut id, mut lo, mut hi) = (1usize, 0usize, q.len);
    let mut gap = Vec3::ZERO;
    loop {
        // Descend to the leaf on the query's side.
        while hi - lo > LEAF {
            let mid = lo + (hi - lo) / 2;
            let node = nodes[id];
            let axis = node.axis as usize;
            let delta = x[axis] - node.split;
            let (near, far) = if delta < 0.0 {
                ((2 * id, lo, mid), (2 * id + 1, mid, hi))
            } else {
                ((2 * id + 1, mid, hi), (2 * id, lo, mid))
            };
            // No point of the far cell is nearer: each of its per-axis
            // gaps is at least the cell's, and the rounded sums of
            // squares (in the same order) are monotonic.
            let mut far_gap = gap;
            far_gap[axis] = delta;
            if far_gap.length_squared() < best.bound && sp < STACK {
                stack[sp] = (far.0 as u32, far.1 as u32, far.2 as u32, far_gap);
                sp += 1;
            }
            (id, lo, hi) = near;
        }
        for s in lo..hi {
            let (p, index) = at(s);
            let d2 = (x - p).length_squared();
            if d2 < best.bound && accept(index) {
                best.offer(Neighbour { d2, index });
            }
        }
        // Pop the next far subtree still within the bound.
        loop {
            if sp == 0 {
                return;
            }
            sp -= 1;
            let (i, l, h, g) = stack[sp];
            if g.length_squared() < best.bound {
                (id, lo, hi, gap) = (i as usize, l as usize, h as usize, g);
                break;
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use sl_geometry::sampling::RandomStream;

    fn brute(points: &[Vec3], x: Vec3, k: usize, r2: f32, accept: impl Fn(u32) -> bool) -> Vec<Neighbour> {
        let mut all: Vec<Neighbour> = points
            .iter()
            .enumerate()
            .map(|(i, p)| Neighbour {
                d2: (*p - x).length_squared(),
                index: i as u32,
            })
            .filter(|n| n.d2 < r2 && accept(n.index))
            .collect();
        all.sort_by(|a, b| a.d2.total_cmp(&b.d2).then(a.index.cmp(&b.index)));
        all.truncate(k);
        all
    }

    #[test]
    fn ordered_bits_sort_as_total_cmp() {
        let mut xs = vec![
            f32::NEG_INFINITY,
            -3.5,
            -1e-40,
            -0.0,
            0.0,
            1e-40,
            1.0,
            2.5e30,
            f32::INFINITY,
            f32::NAN,
            -f32::NAN,
        ];
        let mut by_bits = xs.clone();
        xs.sort_by(f32::total_cmp);
        by_bits.sort_by_key(|&x| ordered_bits(x));
        let bits = |v: &[f32]| v.iter().map(|x| x.to_bits()).collect::<Vec<_>>();
        assert_eq!(bits(&xs), bits(&by_bits));
    }

    #[test]
    fn knn_agrees_with_brute_force() {
        let mut r = RandomStream::keyed(1, 1, 1);
        let points: Vec<Vec3> = (0..5000)
            .map(|_| Vec3::new(r.uniform(), r.uniform(), r.uniform() * 0.1))
            .collect();
        let tree = KdTree::build(&points);
        let mut out = Vec::new();
        for q in 0..300 {
            let x = Vec3::new(r.uniform(), r.uniform(), r.uniform() * 0.1);
            let k = 1 + q % 60;
            let r2 = if q % 3 == 0 { f32::INFINITY } else { 0.002 };
            let accept = |i: u32| !i.is_multiple_of(7);
            tree.knn(x, k, r2, accept, &mut out);
            assert_eq!(out, brute(&points, x, k, r2, accept));
        }
    }

    /// Points on planes and on a coarse grid (many equal distances, many
    /// points on splitting planes), queried on and off the points, with k
    /// on both sides of the sorted-list/heap switch.
    #[test]
    fn knn_agrees_with_brute_force_on_planes_and_grids() {
        let mut r = RandomStream::keyed(2, 2, 2);
        let mut points: Vec<Vec3> = Vec::new();
        for i in 0..6000 {
            let (u, v) = (r.uniform(), r.uniform());
            points.push(match i % 3 {
                0 => Vec3::new(u, 0.0, v),
                1 => Vec3::new(0.0, u, v),
                _ => Vec3::new((u * 8.0).floor() / 8.0, 0.5, (v * 8.0).floor() / 8.0),
            });
        }
        let tree = KdTree::build(&points);
        let indexed = IndexedKdTree::build(points.len(), |i| points[i as usize]);
        let mut out = Vec::new();
        for q in 0..400 {
            let x = if q % 2 == 0 {
                points[q * 13]
            } else {
                Vec3::new(r.uniform(), r.uniform() * 0.6, r.uniform())
            };
            let k = [1, 8, 50, 64, 65, 200][q % 6];
            let r2 = [f32::INFINITY, 0.01, 0.0004][q % 3];
            let accept = |i: u32| !i.is_multiple_of(5);
            tree.knn(x, k, r2, accept, &mut out);
            assert_eq!(out, brute(&points, x, k, r2, accept), "query {q}");
            indexed.knn(|i| points[i as usize], x, k, r2, accept, &mut out);
            assert_eq!(out, brute(&points, x, k, r2, accept), "indexed, query {q}");
            tree.knn(x, k, r2, |_| true, &mut out);
            assert_eq!(out, brute(&points, x, k, r2, |_| true), "query {q}");
        }
    }

    /// Above `LOCAL_BUILD_MAX` points the indexed build partitions by
    /// sorted keys, below it in local copies: its answers are the copying
    /// tree's, on points with many ties (a coarse grid on a plane).
    #[test]
    fn a_large_indexed_tree_answers_as_the_copying_tree() {
        let mut r = RandomStream::keyed(3, 3, 3);
        let points: Vec<Vec3> = (0..3 * LOCAL_BUILD_MAX)
            .map(|i| {
                let (u, v) = (r.uniform(), r.uniform());
                if i % 2 == 0 {
                    Vec3::new((u * 64.0).floor() / 64.0, 0.0, (v * 64.0).floor() / 64.0)
                } else {
                    Vec3::new(u, v * 0.1, r.uniform())
                }
            })
            .collect();
        let tree = KdTree::build(&points);
        let indexed = IndexedKdTree::build(points.len(), |i| points[i as usize]);
        let (mut a, mut b) = (Vec::new(), Vec::new());
        for q in 0..300 {
            let x = Vec3::new(r.uniform(), r.uniform() * 0.1, r.uniform());
            let k = [1, 20, 50, 100][q % 4];
            tree.knn(x, k, 0.01, |i| i % 3 != 0, &mut a);
            indexed.knn(|i| points[i as usize], x, k, 0.01, |i| i % 3 != 0, &mut b);
            assert_eq!(a, b, "query {q}");
            assert_eq!(a.len(), k);
        }
    }

    #[test]
    fn coincident_points_and_empty_neighbourhoods() {
        let points = vec![Vec3::ONE; 3000];
        let tree = KdTree::build(&points);
        let mut out = Vec::new();
        for k in [50, 500] {
            tree.knn(Vec3::ONE, k, 1.0, |_| true, &mut out);
            assert_eq!(out.len(), k);
            assert!(out.iter().all(|n| n.d2 == 0.0));
            // Equal distances: the lowest indices, in order.
            assert_eq!(out, brute(&points, Vec3::ONE, k, 1.0, |_| true));
            tree.knn(Vec3::ONE, k, 1.0, |i| i % 3 == 1, &mut out);
            assert_eq!(out, brute(&points, Vec3::ONE, k, 1.0, |i| i % 3 == 1));
        }
        tree.knn(Vec3::ZERO, 50, 0.5, |_| true, &mut out);
        assert!(out.is_empty());
        tree.knn(Vec3::ONE, 50, 0.0, |_| true, &mut out);
        assert!(out.is_empty());
        let empty = KdTree::build(&[]);
        empty.knn(Vec3::ZERO, 5, 1.0, |_| true, &mut out);
        assert!(out.is_empty());
        let with_nan = KdTree::build(&[Vec3::NAN, Vec3::ZERO]);
        assert_eq!(with_nan.len(), 1);
        with_nan.knn(Vec3::ONE, 5, f32::INFINITY, |_| true, &mut out);
        assert_eq!(out, vec![Neighbour { d2: 3.0, index: 1 }]);
        let nan_points = [Vec3::NAN, Vec3::ZERO];
        let indexed = IndexedKdTree::build(2, |i| nan_points[i as usize]);
        assert_eq!(indexed.len(), 1);
        indexed.knn(
            |i| nan_points[i as usize],
            Vec3::ONE,
            5,
            f32::INFINITY,
            |_| true,
            &mut out,
        );
        assert_eq!(out, vec![Neighbour { d2: 3.0, index: 1 }]);
        let coincident = IndexedKdTree::build(points.len(), |i| points[i as usize]);
        coincident.knn(|i| points[i as usize], Vec3::ONE, 500, 1.0, |i| i % 3 == 1, &mut out);
        assert_eq!(out, brute(&points, Vec3::ONE, 500, 1.0, |i| i % 3 == 1));
    }
}
