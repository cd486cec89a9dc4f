//! Photon-map benchmarks, all measured in one run on the same data:
//!
//! 1. kNN (k = 50) on 1 M photons spread over the surfaces of a room with
//!    boxes in it: our `KdTree::knn` (accept-all, and the normal test of
//!    `PhotonMap::gather`) against kiddo's `nearest_n(..).within(..)`, plus
//!    two exact kiddo-based ways of applying the same filter; build time of
//!    both trees with 1 and 2 threads.
//! 2. Photon tracing (`trace_photons`) on the Cornell box and the spotlight
//!    room with 1 and 2 threads.
//! 3. `PrecomputedIrradiance::build` on a Cornell-box map of 500k emitted
//!    photons, with every record estimated (`estimate_all`) and alone
//!    (records are estimated at their first lookup).
//! 4. `PrecomputedIrradiance::lookup`.
//!
//! After criterion's own output, a summary table prints the medians of the
//! very samples criterion measured, with the ours/kiddo ratios.
//!
//! Run: `cargo bench -p sl-photon --bench photons`

use criterion::{BenchmarkGroup, Criterion, SamplingMode, Throughput, measurement::WallTime};
use glam::Vec3;
use kiddo::{ImmutableKdTree, SquaredEuclidean};
use sl_geometry::sampling::RandomStream;
use sl_photon::{
    Estimate, KdTree, MapKind, Neighbour, Photon, PhotonMap, PrecomputedIrradiance, TraceSettings, radius_for_density,
    trace_photons,
};
use sl_scene::Scene;
use std::collections::BTreeMap;
use std::hint::black_box;
use std::num::NonZeroUsize;
use std::path::Path;
use std::sync::Mutex;
use std::time::{Duration, Instant};

/// Samples per benchmark (criterion's minimum).
const SAMPLES: usize = 10;
/// Photons in the synthetic kNN map.
const KNN_PHOTONS: usize = 1_000_000;
/// Queries per kNN iteration.
const KNN_QUERIES: usize = 4096;
/// Photons per estimate.
const K: usize = 50;
/// Photons emitted per tracing iteration.
const TRACE_EMITTED: u64 = 200_000;
/// Photons emitted for the precomputation map (the pipeline's default).
const PRECOMPUTE_EMITTED: u64 = 500_000;
/// Lookups per iteration.
const LOOKUPS: usize = 16_384;
/// Bounces (the pipeline's default `integrator.max_depth`).
const MAX_DEPTH: u32 = 16;

// ---------------------------------------------------------------------------
// Sample recording: every timed call is kept, the last `SAMPLES` of each
// benchmark are criterion's measurement samples (the earlier ones warm-up).

/// (benchmark name → (iterations, elapsed) of each timed call), and the
/// elements each iteration processes.
struct Record {
    calls: Vec<(u64, Duration)>,
    elements: u64,
}

static RECORDS: Mutex<BTreeMap<String, Record>> = Mutex::new(BTreeMap::new());

/// A criterion group that remembers its name for the summary.
struct Group<'c> {
    inner: BenchmarkGroup<'c, WallTime>,
    name: String,
}

fn group<'c>(c: &'c mut Criterion, name: &str, measure: Duration) -> Group<'c> {
    let mut inner = c.benchmark_group(name);
    inner
        .sample_size(SAMPLES)
        .sampling_mode(SamplingMode::Flat)
        .warm_up_time(Duration::from_millis(500))
        .measurement_time(measure);
    Group {
        inner,
        name: name.to_owned(),
    }
}

impl Group<'_> {
    /// Benchmarks `f` (one iteration processes `elements` items) under
    /// `name`, recording the samples for the summary.
    fn bench(&mut self, name: &str, elements: u64, mut f: impl FnMut()) {
        let full = format!("{}/{name}", self.name);
        self.inner.throughput(Throughput::Elements(elements));
        self.inner.bench_function(name, |b| {
            b.iter_custom(|iters| {
                let t = Instant::now();
                for _ in 0..iters {
                    f();
                }
                let d = t.elapsed();
                let mut records = RECORDS.lock().unwrap();
                let r = records.entry(full.clone()).or_insert(Record {
                    calls: Vec::new(),
                    elements,
                });
                r.calls.push((iters, d));
                d
            })
        });
    }

    fn finish(self) {
        self.inner.finish();
    }
}

/// Median seconds per iteration over criterion's samples of `name`.
fn median_seconds(name: &str) -> Option<(f64, u64)> {
    let records = RECORDS.lock().unwrap();
    let r = records.get(name)?;
    let samples = &r.calls[r.calls.len().saturating_sub(SAMPLES)..];
    let mut t: Vec<f64> = samples.iter().map(|(i, d)| d.as_secs_f64() / *i as f64).collect();
    t.sort_by(f64::total_cmp);
    let n = t.len();
    if n == 0 {
        return None;
    }
    let m = if n % 2 == 1 {
        t[n / 2]
    } else {
        0.5 * (t[n / 2 - 1] + t[n / 2])
    };
    Some((m, r.elements))
}

// ---------------------------------------------------------------------------
// The synthetic room.

/// An axis-aligned rectangle `origin + s·u + t·v`, `s, t ∈ [0, 1]`, facing `normal`.
struct Rect {
    origin: Vec3,
    u: Vec3,
    v: Vec3,
    normal: Vec3,
}

impl Rect {
    fn area(&self) -> f32 {
        self.u.cross(self.v).length()
    }
}

/// Boxes standing on the floor: (min corner, size).
const BOXES: [(Vec3, Vec3); 3] = [
    (Vec3::new(0.8, 0.0, 0.7), Vec3::new(1.0, 0.9, 0.8)),
    (Vec3::new(3.0, 0.0, 2.2), Vec3::new(0.7, 1.8, 0.7)),
    (Vec3::new(1.6, 0.0, 2.8), Vec3::new(0.5, 0.45, 0.5)),
];
/// The room: [0, ROOM.x] × [0, ROOM.y] × [0, ROOM.z] (m).
const ROOM: Vec3 = Vec3::new(5.0, 3.0, 4.0);

/// The six inward faces of the room and the five visible outward faces of each box.
fn room_rects() -> Vec<Rect> {
    let r = |origin: Vec3, u: Vec3, v: Vec3, normal: Vec3| Rect { origin, u, v, normal };
    let (x, y, z) = (Vec3::X, Vec3::Y, Vec3::Z);
    let mut rects = vec![
        r(Vec3::ZERO, x * ROOM.x, z * ROOM.z, y),
        r(y * ROOM.y, x * ROOM.x, z * ROOM.z, -y),
        r(Vec3::ZERO, y * ROOM.y, z * ROOM.z, x),
        r(x * ROOM.x, y * ROOM.y, z * ROOM.z, -x),
        r(Vec3::ZERO, x * ROOM.x, y * ROOM.y, z),
        r(z * ROOM.z, x * ROOM.x, y * ROOM.y, -z),
    ];
    for (lo, s) in BOXES {
        let hi = lo + s;
        rects.push(r(Vec3::new(lo.x, hi.y, lo.z), x * s.x, z * s.z, y));
        rects.push(r(lo, y * s.y, z * s.z, -x));
        rects.push(r(Vec3::new(hi.x, lo.y, lo.z), y * s.y, z * s.z, x));
        rects.push(r(lo, x * s.x, y * s.y, -z));
        rects.push(r(Vec3::new(lo.x, lo.y, hi.z), x * s.x, y * s.y, z));
    }
    rects
}

fn total_area(rects: &[Rect]) -> f64 {
    rects.iter().map(|r| r.area() as f64).sum()
}

/// Relative photon density: a bright patch under a ceiling light on a
/// uniform floor of indirect light (between 0.25 and 1).
fn density(p: Vec3) -> f32 {
    let c = Vec3::new(2.5, 0.0, 2.0);
    0.25 + 0.75 * (-(p - c).length_squared() / 2.0).exp()
}

/// `n` surface points (with their facing normals), distributed by area
/// times `density`, none on the floor under a box.
fn surface_points(rects: &[Rect], n: usize, stream: u64) -> Vec<(Vec3, Vec3)> {
    let areas: Vec<f32> = rects.iter().map(Rect::area).collect();
    let total: f32 = areas.iter().sum();
    let mut rng = RandomStream::keyed(7, stream, 0);
    let mut out = Vec::with_capacity(n);
    while out.len() < n {
        let mut a = rng.uniform() * total;
        let mut i = 0;
        while i + 1 < rects.len() && a >= areas[i] {
            a -= areas[i];
            i += 1;
        }
        let r = &rects[i];
        let p = r.origin + rng.uniform() * r.u + rng.uniform() * r.v;
        let under_a_box = r.normal == Vec3::Y
            && p.y == 0.0
            && BOXES
                .iter()
                .any(|(lo, s)| p.x > lo.x && p.x < lo.x + s.x && p.z > lo.z && p.z < lo.z + s.z);
        if under_a_box || rng.uniform() >= density(p) {
            continue;
        }
        out.push((p, r.normal));
    }
    out
}

/// A unit direction in the hemisphere around `n` (cosine-distributed).
fn hemisphere(n: Vec3, rng: &mut RandomStream) -> Vec3 {
    let (u1, u2) = (rng.uniform(), rng.uniform());
    let (r, phi) = (u1.sqrt(), std::f32::consts::TAU * u2);
    let (t, b) = n.any_orthonormal_pair();
    (r * phi.cos() * t + r * phi.sin() * b + (1.0 - u1).max(0.0).sqrt() * n).normalize()
}

/// The photons of the synthetic room.
fn room_photons(rects: &[Rect], n: usize) -> Vec<Photon> {
    let mut rng = RandomStream::keyed(7, 2, 0);
    surface_points(rects, n, 1)
        .into_iter()
        .map(|(position, normal)| {
            Photon::new(
                position,
                hemisphere(normal, &mut rng),
                Vec3::splat(1.0 / n as f32),
                normal,
                0,
            )
        })
        .collect()
}

/// Morton code of `p` in the room (10 bits per axis).
fn morton(p: Vec3) -> u64 {
    let q = (p / ROOM.max_element() * 1023.0)
        .clamp(Vec3::ZERO, Vec3::splat(1023.0))
        .as_uvec3();
    (0..10).fold(0u64, |m, b| {
        m | (((q.x >> b) & 1) as u64) << (3 * b)
            | (((q.y >> b) & 1) as u64) << (3 * b + 1)
            | (((q.z >> b) & 1) as u64) << (3 * b + 2)
    })
}

// ---------------------------------------------------------------------------
// kiddo equivalents.

type Kiddo = ImmutableKdTree<f32, 3>;

fn kiddo_build(points: &[[f32; 3]]) -> Kiddo {
    Kiddo::new_from_slice(points).expect("kiddo build")
}

/// kiddo's k nearest within `r2` (strictly), nearest first.
fn kiddo_knn(tree: &Kiddo, x: Vec3, k: NonZeroUsize, r2: f32) -> Vec<kiddo::QueryResultItem<(), u32, f32>> {
    tree.query(&x.to_array())
        .nearest_n::<SquaredEuclidean<f32>>(k)
        .within::<SquaredEuclidean<f32>>(r2)
        .exclusive_boundaries()
        .execute()
}

/// The normal test of `PhotonMap::gather` (its constants: disc thickness
/// 0.25·r, normals within 60°, photon arriving from `n`'s side).
fn gather_accept(photons: &[Photon], x: Vec3, n: Vec3, r: f32) -> impl Fn(u32) -> bool + '_ {
    let thickness = 0.25 * r;
    move |i| {
        let p = &photons[i as usize];
        p.normal().dot(n) > 0.5 && p.wi().dot(n) > 0.0 && (p.position - x).dot(n).abs() <= thickness
    }
}

fn sort_neighbours(out: &mut [Neighbour]) {
    out.sort_unstable_by(|a, b| a.d2.total_cmp(&b.d2).then(a.index.cmp(&b.index)));
}

/// Filtered kNN on kiddo, way 1: visit every point within the maximum
/// radius (kiddo cannot shrink the radius or filter during the search),
/// keep the accepted ones, select the k nearest.
fn kiddo_filtered_visit(
    tree: &Kiddo,
    x: Vec3,
    k: usize,
    r2: f32,
    accept: impl Fn(u32) -> bool,
    out: &mut Vec<Neighbour>,
) {
    out.clear();
    tree.query(&x.to_array())
        .within::<SquaredEuclidean<f32>>(r2)
        .exclusive_boundaries()
        .unsorted()
        .visit(|r| {
            if accept(r.item) {
                out.push(Neighbour {
                    d2: r.distance,
                    index: r.item,
                });
            }
        });
    if out.len() > k {
        out.select_nth_unstable_by(k - 1, |a, b| a.d2.total_cmp(&b.d2).then(a.index.cmp(&b.index)));
        out.truncate(k);
    }
    sort_neighbours(out);
}

/// Filtered kNN on kiddo, way 2: ask for the nearest m ≥ k (m = 2k, then
/// doubling) and filter afterwards, until k pass or the radius is exhausted.
fn kiddo_filtered_retry(
    tree: &Kiddo,
    x: Vec3,
    k: usize,
    r2: f32,
    accept: impl Fn(u32) -> bool,
    out: &mut Vec<Neighbour>,
) {
    let mut m = 2 * k;
    loop {
        let found = kiddo_knn(tree, x, NonZeroUsize::new(m).unwrap(), r2);
        out.clear();
        out.extend(found.iter().filter(|r| accept(r.item)).map(|r| Neighbour {
            d2: r.distance,
            index: r.item,
        }));
        if out.len() >= k || found.len() < m {
            // Ties at the m-th distance may cut differently than ours; for
            // a benchmark this is exact enough (continuous positions).
            sort_neighbours(out);
            out.truncate(k);
            return;
        }
        m *= 2;
    }
}

// ---------------------------------------------------------------------------
// Benchmarks.

fn pools() -> [(usize, rayon::ThreadPool); 2] {
    [1, 2].map(|n| {
        (
            n,
            rayon::ThreadPoolBuilder::new()
                .num_threads(n)
                .build()
                .expect("thread pool"),
        )
    })
}

fn knn_benches(c: &mut Criterion) {
    let rects = room_rects();
    let area = total_area(&rects);
    let photons = room_photons(&rects, KNN_PHOTONS);
    // The pipeline's automatic radius: twice the radius holding k photons
    // at the average density.
    let r = 2.0 * radius_for_density(K, photons.len(), area);
    let r2 = r * r;
    let est = Estimate { k: K, max_radius: r };
    let positions: Vec<Vec3> = photons.iter().map(|p| p.position).collect();
    let arrays: Vec<[f32; 3]> = positions.iter().map(|p| p.to_array()).collect();
    let queries = surface_points(&rects, KNN_QUERIES, 3);
    let pools = pools();

    let map = PhotonMap::new(photons.clone(), photons.len() as u64);
    // The same photons stored in Morton order instead of (spatially random)
    // photon order: what the normal test costs in cache misses.
    let mut sorted = photons.clone();
    sorted.sort_by_key(|p| morton(p.position));
    let morton_map = PhotonMap::new(sorted, photons.len() as u64);
    let ours = KdTree::build(&positions);
    let theirs = kiddo_build(&arrays);

    // Sanity: same answers (as distance lists), and how full the neighbourhoods are.
    let (mut a, mut b) = (Vec::new(), Vec::new());
    let (mut full_all, mut full_normal, mut mismatches) = (0, 0, 0);
    let k = NonZeroUsize::new(K).unwrap();
    for &(x, n) in &queries {
        ours.knn(x, K, r2, |_| true, &mut a);
        full_all += usize::from(a.len() == K);
        let kd: Vec<f32> = kiddo_knn(&theirs, x, k, r2).iter().map(|r| r.distance).collect();
        let od: Vec<f32> = a.iter().map(|n| n.d2).collect();
        mismatches += usize::from(kd != od);
        map.gather(x, n, &est, &mut a);
        full_normal += usize::from(a.len() == K);
        kiddo_filtered_visit(&theirs, x, K, r2, gather_accept(&photons, x, n, r), &mut b);
        mismatches += usize::from(a != b);
        kiddo_filtered_retry(&theirs, x, K, r2, gather_accept(&photons, x, n, r), &mut b);
        mismatches += usize::from(a != b);
    }
    eprintln!(
        "knn data: {} photons on {area:.1} m², max radius {r:.4} m, {} queries: {:.1} % find {K} (accept all), \
         {:.1} % with the normal test; ours/kiddo disagreements: {mismatches}",
        photons.len(),
        queries.len(),
        100.0 * full_all as f64 / queries.len() as f64,
        100.0 * full_normal as f64 / queries.len() as f64,
    );

    let mut g = group(c, "knn", Duration::from_secs(2));
    let q = queries.len() as u64;
    let mut out = Vec::with_capacity(K);
    g.bench("ours_accept_all", q, || {
        for &(x, _) in &queries {
            ours.knn(black_box(x), K, r2, |_| true, &mut out);
            black_box(&out);
        }
    });
    g.bench("ours_normal_test", q, || {
        for &(x, n) in &queries {
            map.gather(black_box(x), n, &est, &mut out);
            black_box(&out);
        }
    });
    g.bench("ours_normal_test_morton_photons", q, || {
        for &(x, n) in &queries {
            morton_map.gather(black_box(x), n, &est, &mut out);
            black_box(&out);
        }
    });
    g.bench("kiddo_nearest_n_within", q, || {
        for &(x, _) in &queries {
            black_box(kiddo_knn(&theirs, black_box(x), k, r2));
        }
    });
    g.bench("kiddo_within_visit_filtered", q, || {
        for &(x, n) in &queries {
            kiddo_filtered_visit(&theirs, black_box(x), K, r2, gather_accept(&photons, x, n, r), &mut out);
            black_box(&out);
        }
    });
    g.bench("kiddo_nearest_2k_filtered", q, || {
        for &(x, n) in &queries {
            kiddo_filtered_retry(&theirs, black_box(x), K, r2, gather_accept(&photons, x, n, r), &mut out);
            black_box(&out);
        }
    });
    g.finish();

    let mut g = group(c, "build_1M", Duration::from_secs(3));
    for (threads, pool) in &pools {
        g.bench(&format!("ours_{threads}t"), positions.len() as u64, || {
            black_box(pool.install(|| KdTree::build(black_box(&positions))));
        });
        g.bench(&format!("kiddo_{threads}t"), positions.len() as u64, || {
            black_box(pool.install(|| kiddo_build(black_box(&arrays))));
        });
    }
    g.finish();
}

fn load(name: &str) -> Scene {
    let path = format!("{}/../../scenes/{name}", env!("CARGO_MANIFEST_DIR"));
    sl_scene::load_gltf(Path::new(&path), &Default::default()).unwrap_or_else(|e| panic!("{path}: {e}"))
}

fn settings(emitted: u64, seed: u64) -> TraceSettings {
    TraceSettings {
        emitted,
        seed,
        max_depth: MAX_DEPTH,
        kind: MapKind::Global,
        pilot: 0,
    }
}

/// The pipeline's automatic estimate radius (`sl_render::pipeline::auto_radius`).
fn auto_radius(k: usize, stored: usize, scene: &Scene) -> f32 {
    let r = 2.0 * radius_for_density(k, stored.max(1), scene.mesh().total_area());
    let cap = 0.1 * scene.radius();
    if r > 0.0 { r.min(cap) } else { cap }
}

fn trace_benches(c: &mut Criterion) {
    let scenes = [
        ("cornell", load("cornell-area.gltf")),
        ("spotlight", load("spotlight-room.gltf")),
    ];
    let pools = pools();
    let mut g = group(c, "trace", Duration::from_secs(2));
    for (name, scene) in &scenes {
        let stored = trace_photons(scene, &settings(TRACE_EMITTED, 1)).photons.len();
        eprintln!(
            "trace {name}: {TRACE_EMITTED} emitted → {stored} stored ({:.3} per emitted photon)",
            stored as f64 / TRACE_EMITTED as f64
        );
        STORED_PER_EMITTED
            .lock()
            .unwrap()
            .insert(name.to_string(), stored as f64 / TRACE_EMITTED as f64);
        for (threads, pool) in &pools {
            g.bench(&format!("{name}_{threads}t"), TRACE_EMITTED, || {
                black_box(pool.install(|| trace_photons(scene, &settings(TRACE_EMITTED, 1))));
            });
        }
    }
    g.finish();
}

static STORED_PER_EMITTED: Mutex<BTreeMap<String, f64>> = Mutex::new(BTreeMap::new());

fn precompute_benches(c: &mut Criterion) {
    let scene = load("cornell-area.gltf");
    let [_, (_, pool2)] = pools();
    let traced = pool2.install(|| trace_photons(&scene, &settings(PRECOMPUTE_EMITTED, 1)));
    let map = pool2.install(|| PhotonMap::new(traced.photons, traced.emitted));
    let est = Estimate {
        k: K,
        max_radius: auto_radius(K, map.len(), &scene),
    };
    let pre = pool2.install(|| PrecomputedIrradiance::build(map.clone(), 4, &est));
    let mut scratch = Vec::new();
    let sites: Vec<&Photon> = map.photons.iter().step_by(4).collect();
    let full = sites
        .iter()
        .filter(|p| {
            map.gather(p.position, p.normal(), &est, &mut scratch);
            scratch.len() == K
        })
        .count();
    eprintln!(
        "precompute: {:.1} % of the estimates find {K} photons",
        100.0 * full as f64 / sites.len() as f64
    );
    eprintln!(
        "precompute: cornell map of {PRECOMPUTE_EMITTED} emitted, {} stored, max radius {:.4} m → {} records",
        map.len(),
        est.max_radius,
        pre.len()
    );
    let mut g = group(c, "precompute", Duration::from_secs(4));
    // Every record estimated (what pass 1 did before records were
    // estimated on demand), and the build alone (what it does now).
    g.bench("cornell_500k_every4_2t", pre.len() as u64, || {
        let pre = pool2.install(|| PrecomputedIrradiance::build(map.clone(), 4, &est));
        pool2.install(|| pre.estimate_all(&scene.bvh));
        black_box(pre);
    });
    g.bench("cornell_500k_every4_build_only_2t", pre.len() as u64, || {
        black_box(pool2.install(|| PrecomputedIrradiance::build(map.clone(), 4, &est)));
    });
    g.finish();

    // Lookups at the hits of another photon set (other seed), as gather rays would.
    let other = trace_photons(&scene, &settings(100_000, 2)).photons;
    let queries: Vec<(Vec3, Vec3)> = other.iter().take(LOOKUPS).map(|p| (p.position, p.normal())).collect();
    let found = queries
        .iter()
        .filter(|(x, n)| pre.lookup(*x, *n, &scene.bvh, &mut scratch) != Vec3::ZERO)
        .count();
    eprintln!("lookup: {} queries, {found} find a record", queries.len());
    let mut g = group(c, "lookup", Duration::from_secs(2));
    g.bench("cornell_1t", queries.len() as u64, || {
        for &(x, n) in &queries {
            black_box(pre.lookup(black_box(x), n, &scene.bvh, &mut scratch));
        }
    });
    g.finish();
}

fn summary() {
    let rate = |name: &str| median_seconds(name).map(|(s, e)| (s, e as f64 / s));
    println!("\n=== summary (median of criterion's {SAMPLES} samples, this run) ===");
    println!("{:<42} {:>12} {:>18}", "benchmark", "time/iter", "rate (elements/s)");
    let records: Vec<String> = RECORDS.lock().unwrap().keys().cloned().collect();
    for name in &records {
        if let Some((s, r)) = rate(name) {
            println!("{name:<42} {:>9.2} ms {:>15.0} /s", s * 1e3, r);
        }
    }
    println!();
    let ratio = |a: &str, b: &str| {
        if let (Some((ta, _)), Some((tb, _))) = (rate(a), rate(b)) {
            println!("time {a} / {b} = {:.3}", ta / tb);
        }
    };
    ratio("knn/ours_accept_all", "knn/kiddo_nearest_n_within");
    ratio("knn/ours_normal_test", "knn/kiddo_within_visit_filtered");
    ratio("knn/ours_normal_test", "knn/kiddo_nearest_2k_filtered");
    ratio("knn/ours_normal_test", "knn/kiddo_nearest_n_within");
    ratio("knn/ours_normal_test_morton_photons", "knn/ours_normal_test");
    ratio("build_1M/ours_1t", "build_1M/kiddo_1t");
    ratio("build_1M/ours_2t", "build_1M/kiddo_2t");
    for (scene, spe) in STORED_PER_EMITTED.lock().unwrap().iter() {
        for t in [1, 2] {
            if let Some((_, r)) = rate(&format!("trace/{scene}_{t}t")) {
                println!(
                    "trace {scene} {t} thread(s): {:.3} M emitted/s, {:.3} M stored/s",
                    r / 1e6,
                    r * spe / 1e6
                );
            }
        }
    }
}

fn main() {
    let mut c = Criterion::default().configure_from_args();
    knn_benches(&mut c);
    trace_benches(&mut c);
    precompute_benches(&mut c);
    c.final_summary();
    summary();
}
