//! Split throughput: photons split per second by [`split_photons`].
//!
//! The global map of `scenes/spotlight-room.gltf` (400k emitted photons,
//! max depth 16, seed 1: ~1 M stored) is traced once; each iteration splits
//! all of it with the pipeline's defaults (`split.voxel_size = "auto"` for
//! k = 50, `EmaxRule::Factor(10.0)`, pilot fraction 0.1), in a rayon pool
//! of one thread and in one of every core (the split is parallel, with the
//! same result at any thread count). Throughput is in stored photons per
//! second; a summary line after criterion's output gives the medians of
//! criterion's samples and their ratio, measured in the same run.
//!
//! Run: `cargo bench -p sl-split --bench split`

use criterion::{Criterion, SamplingMode, Throughput};
use sl_photon::{MapKind, TraceSettings, trace_photons};
use sl_split::{EmaxRule, SplitSettings, auto_voxel_edge, split_photons};
use std::collections::BTreeMap;
use std::hint::black_box;
use std::path::Path;
use std::sync::Mutex;
use std::time::{Duration, Instant};

/// Samples per benchmark (criterion's minimum).
const SAMPLES: usize = 10;
/// Photons emitted for the map.
const EMITTED: u64 = 400_000;
/// Photons per estimate (the pipeline's `photons.k`).
const K: usize = 50;

/// Seconds per iteration of each timed call, per thread count (the last
/// `SAMPLES` are criterion's measurement samples, the earlier ones warm-up).
static CALLS: Mutex<BTreeMap<usize, Vec<f64>>> = Mutex::new(BTreeMap::new());

fn median(mut t: Vec<f64>) -> f64 {
    t.sort_by(f64::total_cmp);
    let n = t.len();
    if n % 2 == 1 {
        t[n / 2]
    } else {
        0.5 * (t[n / 2 - 1] + t[n / 2])
    }
}

/// The config default's pilot fraction of `Eavg`.
const PILOT_FRACTION: f64 = 0.1;

fn main() {
    let path = Path::new(concat!(env!("CARGO_MANIFEST_DIR"), "/../../scenes/spotlight-room.gltf"));
    let scene = sl_scene::load_gltf(path, &Default::default()).unwrap_or_else(|e| panic!("{}: {e}", path.display()));
    let traced = trace_photons(
        &scene,
        &TraceSettings {
            emitted: EMITTED,
            seed: 1,
            max_depth: 16,
            kind: MapKind::Global,
            pilot: sl_split::pilot_photons(EMITTED, PILOT_FRACTION),
        },
    );
    let photons = traced.photons;
    let area = scene.mesh().total_area();
    let settings = SplitSettings {
        voxel_edge: auto_voxel_edge(K, photons.len(), area),
        pilot_fraction: PILOT_FRACTION,
        emax: EmaxRule::Factor(10.0),
        eavg: None,
    };
    let s = split_photons(&photons, traced.pilot_stored, area, &settings);
    eprintln!(
        "split data: spotlight room, {EMITTED} emitted → {} stored on {area:.1} m², voxel edge {:.4} m: \
         {} high-energy voxels hold {} photons (cmax {:.1})",
        photons.len(),
        settings.voxel_edge,
        s.voxels.len(),
        s.high.len(),
        s.cmax
    );

    let mut c = Criterion::default().configure_from_args();
    let mut g = c.benchmark_group("split");
    g.sample_size(SAMPLES)
        .sampling_mode(SamplingMode::Flat)
        .warm_up_time(Duration::from_millis(500))
        .measurement_time(Duration::from_secs(3))
        .throughput(Throughput::Elements(photons.len() as u64));
    let cores = std::thread::available_parallelism().map_or(1, |n| n.get());
    for threads in [1, cores] {
        let pool = rayon::ThreadPoolBuilder::new().num_threads(threads).build().unwrap();
        g.bench_function(format!("spotlight_400k_{threads}_threads"), |b| {
            b.iter_custom(|iters| {
                let t = Instant::now();
                for _ in 0..iters {
                    pool.install(|| {
                        black_box(split_photons(black_box(&photons), traced.pilot_stored, area, &settings))
                    });
                }
                let d = t.elapsed();
                let mut calls = CALLS.lock().unwrap();
                calls.entry(threads).or_default().push(d.as_secs_f64() / iters as f64);
                d
            })
        });
    }
    g.finish();
    c.final_summary();

    let calls = CALLS.lock().unwrap().clone();
    let medians: BTreeMap<usize, f64> = calls
        .iter()
        .filter(|(_, t)| t.len() >= SAMPLES)
        .map(|(&threads, t)| (threads, median(t[t.len() - SAMPLES..].to_vec())))
        .collect();
    for (threads, t) in &medians {
        eprintln!(
            "summary: split of {} photons on {threads} threads: median {:.1} ms → {:.2} M photons split/s",
            photons.len(),
            t * 1e3,
            photons.len() as f64 / t / 1e6
        );
    }
    if let (Some(one), Some(all)) = (medians.get(&1), medians.get(&cores)) {
        eprintln!(
            "summary: {cores} threads split {:.2}× as fast as 1 (same run)",
            one / all
        );
    }
}
