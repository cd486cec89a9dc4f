//! Pass 1 as the driver builds it: [`PhotonPass::build`] on
//! `scenes/spotlight-room.gltf` with the config defaults (k = 50, automatic
//! radius and voxel edge, the split with `Emax = 10 · Eavg`, records at
//! every 4th photon) and 1 M emitted global photons, on the machine's
//! threads.
//!
//! - `spotlight_1m`: the pass as it is built (records are estimated at
//!   their first lookup, in pass 2);
//! - `spotlight_1m_every_record`: the same pass with every record estimated
//!   at once (`PrecomputedIrradiance::estimate_all`), what pass 1 cost when
//!   it precomputed them all — the ratio of the two, in one run, is what
//!   estimating on demand takes off pass 1.
//!
//! After criterion's output a summary prints the medians of the samples
//! criterion measured and the stage seconds of one build.
//!
//! Run: `cargo bench -p sl-gather --bench pass1`

use criterion::{Criterion, SamplingMode};
use sl_gather::{PhotonPass, PhotonSettings};
use std::collections::BTreeMap;
use std::hint::black_box;
use std::path::Path;
use std::sync::Mutex;
use std::time::{Duration, Instant};

/// Samples per benchmark (criterion's minimum).
const SAMPLES: usize = 10;
/// Photons emitted for the global map.
const EMITTED: u64 = 1_000_000;

/// Seconds per call of each benchmark, in the order criterion ran them
/// (the last `SAMPLES` are its measurement samples).
static CALLS: Mutex<BTreeMap<&str, Vec<f64>>> = Mutex::new(BTreeMap::new());

fn median_of_samples(name: &str) -> Option<f64> {
    let calls = CALLS.lock().unwrap();
    let t = calls.get(name)?;
    let mut last = t[t.len().saturating_sub(SAMPLES)..].to_vec();
    last.sort_by(f64::total_cmp);
    last.get(last.len() / 2).copied()
}

fn main() {
    let path = Path::new(concat!(env!("CARGO_MANIFEST_DIR"), "/../../scenes/spotlight-room.gltf"));
    let scene = sl_scene::load_gltf(path, &Default::default()).unwrap_or_else(|e| panic!("{}: {e}", path.display()));
    let settings = PhotonSettings {
        global: EMITTED,
        ..PhotonSettings::default()
    };
    let (pass, stats) = PhotonPass::build(&scene, &settings);
    let records = pass.irradiance.as_ref().map_or(0, |p| p.len());
    eprintln!(
        "pass 1: spotlight room, {EMITTED} emitted → {} stored, {records} records; stages {:?}",
        stats.global.stored(),
        stats.seconds
    );
    drop(pass);

    let mut c = Criterion::default().configure_from_args();
    let mut g = c.benchmark_group("pass1");
    g.sample_size(SAMPLES)
        .sampling_mode(SamplingMode::Flat)
        .warm_up_time(Duration::from_millis(100))
        .measurement_time(Duration::from_secs(5));
    let variants: [(&str, bool); 2] = [("spotlight_1m", false), ("spotlight_1m_every_record", true)];
    for (name, every_record) in variants {
        g.bench_function(name, |b| {
            b.iter_custom(|iters| {
                let t = Instant::now();
                for _ in 0..iters {
                    let (pass, _) = PhotonPass::build(&scene, &settings);
                    if let (true, Some(pre)) = (every_record, &pass.irradiance) {
                        pre.estimate_all(&scene.bvh);
                    }
                    black_box(pass);
                }
                let d = t.elapsed();
                CALLS
                    .lock()
                    .unwrap()
                    .entry(name)
                    .or_default()
                    .push(d.as_secs_f64() / iters as f64);
                d
            })
        });
    }
    g.finish();
    c.final_summary();

    if let (Some(lazy), Some(eager)) = (
        median_of_samples("spotlight_1m"),
        median_of_samples("spotlight_1m_every_record"),
    ) {
        eprintln!(
            "summary: pass 1 of {EMITTED} photons: {lazy:.2} s; with every record estimated {eager:.2} s \
             (ratio {:.2})",
            eager / lazy
        );
    }
}
