//! A balanced kd-tree over points for k-nearest-neighbour queries within a
//! maximum radius, with a per-point filter (the normal test of density
//! estimation) applied during the search.
//!
//! Layout: the points are permuted so that for every index range the
//! median element is the node and its halves are the subtrees (Bentley's
//! implicit median tree); one split axis per node. Built with
//! `select_nth_unstable` (deterministic) and `rayon::join` on big ranges.

use glam::Vec3;

/// Ranges below this size are built on the calling thread.
const PARALLEL_BUILD_MIN: usize = 1 << 14;

/// An implicit balanced kd-tree over a permutation of input points.
#[derive(Clone, Debug, Default)]
pub struct KdTree {
    /// Point positions in tree order.
    points: Vec<Vec3>,
    /// Split axis of the node at each index (0, 1, 2).
    axes: Vec<u8>,
    /// Index of each tree entry in the caller's original array.
    order: Vec<u32>,
}

/// One neighbour found by a query.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Neighbour {
    /// Squared distance to the query point.
    pub d2: f32,
    /// Index in the caller's original array.
    pub index: u32,
}

fn build_range(entries: &mut [(Vec3, u32)], axes: &mut [u8]) {
    let n = entries.len();
    if n <= 1 {
        return;
    }
    let (lo, hi) = entries.iter().fold((Vec3::INFINITY, Vec3::NEG_INFINITY), |(lo, hi), (p, _)| (lo.min(*p), hi.max(*p)));
    let ext = hi - lo;
    let axis = if ext.x >= ext.y && ext.x >= ext.z {
        0
    } else if ext.y >= ext.z {
        1
    } else {
        2
    };
    let mid = n / 2;
    entries.select_nth_unstable_by(mid, |a, b| a.0[axis].total_cmp(&b.0[axis]).then(a.1.cmp(&b.1)));
    axes[mid] = axis as u8;
    let (el, er) = entries.split_at_mut(mid);
    let (al, ar) = axes.split_at_mut(mid);
    let (er, ar) = (&mut er[1..], &mut ar[1..]);
    if n >= PARALLEL_BUILD_MIN {
        rayon::join(|| build_range(el, al), || build_range(er, ar));
    } else {
        build_range(el, al);
        build_range(er, ar);
    }
}

impl KdTree {
    /// Builds the tree over `points` (non-finite points are left out).
    pub fn build(points: &[Vec3]) -> Self {
        let mut entries: Vec<(Vec3, u32)> =
            points.iter().enumerate().filter(|(_, p)| p.is_finite()).map(|(i, p)| (*p, i as u32)).collect();
        let mut axes = vec![0u8; entries.len()];
        build_range(&mut entries, &mut axes);
        let (points, order) = entries.into_iter().unzip();
        Self { points, axes, order }
    }

    /// Number of points.
    pub fn len(&self) -> usize {
        self.points.len()
    }

    /// True when empty.
    pub fn is_empty(&self) -> bool {
        self.points.is_empty()
    }

    /// The `k` nearest points to `x` with squared distance `< r2_max` that
    /// pass `accept(original_index)`, in `out` sorted by distance (nearest
    /// first). `out` is cleared first; its capacity is reused.
    pub fn knn(&self, x: Vec3, k: usize, r2_max: f32, accept: impl Fn(u32) -> bool, out: &mut Vec<Neighbour>) {
        out.clear();
        if k == 0 || self.points.is_empty() {
            return;
        }
        // `out` is a max-heap on d2 while searching (worst at index 0).
        let mut r2 = r2_max;
        let mut stack: [(u32, u32, f32); 64] = [(0, 0, 0.0); 64];
        let mut sp = 0usize;
        let (mut lo, mut hi) = (0usize, self.points.len());
        loop {
            if lo < hi {
                let mid = (lo + hi) / 2;
                let p = self.points[mid];
                let axis = self.axes[mid] as usize;
                let delta = x[axis] - p[axis];
                let d2 = (x - p).length_squared();
                if d2 < r2 {
                    let index = self.order[mid];
                    if accept(index) {
                        heap_push(out, Neighbour { d2, index }, k);
                        if out.len() == k {
                            r2 = out[0].d2;
                        }
                    }
                }
                // Visit the near side now; the far side later if the
                // splitting plane is closer than the current radius.
                let (near, far) = if delta < 0.0 { ((lo, mid), (mid + 1, hi)) } else { ((mid + 1, hi), (lo, mid)) };
                if far.0 < far.1 && delta * delta < r2 && sp < stack.len() {
                    stack[sp] = (far.0 as u32, far.1 as u32, delta * delta);
                    sp += 1;
                }
                lo = near.0;
                hi = near.1;
            } else {
                // Pop the next far subtree still within the radius.
                loop {
                    if sp == 0 {
                        out.sort_by(|a, b| a.d2.total_cmp(&b.d2).then(a.index.cmp(&b.index)));
                        return;
                    }
                    sp -= 1;
                    let (l, h, plane2) = stack[sp];
                    if plane2 < r2 {
                        lo = l as usize;
                        hi = h as usize;
                        break;
                    }
                }
            }
        }
    }
}

/// Pushes into a bounded max-heap of size `k` keyed on `d2` (ties broken by
/// index so results do not depend on visiting order).
#[inline]
fn heap_push(heap: &mut Vec<Neighbour>, n: Neighbour, k: usize) {
    let worse = |a: &Neighbour, b: &Neighbour| a.d2 > b.d2 || (a.d2 == b.d2 && a.index > b.index);
    if heap.len() < k {
        heap.push(n);
        let mut i = heap.len() - 1;
        while i > 0 {
            let parent = (i - 1) / 2;
            if worse(&heap[i], &heap[parent]) {
                heap.swap(i, parent);
                i = parent;
            } else {
                break;
            }
        }
    } else if worse(&heap[0], &n) {
        heap[0] = n;
        let mut i = 0;
        loop {
            let (l, r) = (2 * i + 1, 2 * i + 2);
            let mut m = i;
            if l < heap.len() && worse(&heap[l], &heap[m]) {
                m = l;
            }
            if r < heap.len() && worse(&heap[r], &heap[m]) {
                m = r;
            }
            if m == i {
                break;
            }
            heap.swap(i, m);
            i = m;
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
    fn knn_agrees_with_brute_force() {
        let mut r = RandomStream::keyed(1, 1, 1);
        let points: Vec<Vec3> = (0..5000).map(|_| Vec3::new(r.uniform(), r.uniform(), r.uniform() * 0.1)).collect();
        let tree = KdTree::build(&points);
        let mut out = Vec::new();
        for q in 0..300 {
            let x = Vec3::new(r.uniform(), r.uniform(), r.uniform() * 0.1);
            let k = 1 + q % 60;
            let r2 = if q % 3 == 0 { f32::INFINITY } else { 0.002 };
            let accept = |i: u32| i % 7 != 0;
            tree.knn(x, k, r2, accept, &mut out);
            assert_eq!(out, brute(&points, x, k, r2, accept));
        }
    }

    #[test]
    fn coincident_points_and_empty_neighbourhoods() {
        let points = vec![Vec3::ONE; 3000];
        let tree = KdTree::build(&points);
        let mut out = Vec::new();
        tree.knn(Vec3::ONE, 50, 1.0, |_| true, &mut out);
        assert_eq!(out.len(), 50);
        assert!(out.iter().all(|n| n.d2 == 0.0));
        tree.knn(Vec3::ZERO, 50, 0.5, |_| true, &mut out);
        assert!(out.is_empty());
        let empty = KdTree::build(&[]);
        empty.knn(Vec3::ZERO, 5, 1.0, |_| true, &mut out);
        assert!(out.is_empty());
        let with_nan = KdTree::build(&[Vec3::NAN, Vec3::ZERO]);
        assert_eq!(with_nan.len(), 1);
    }
}
