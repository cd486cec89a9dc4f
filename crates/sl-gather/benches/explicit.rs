//! Explicit-ray throughput of [`FinalGather::li`]: what explicit sampling of
//! the high-energy voxels (paper eq. 3–5) costs per ray.
//!
//! Pass 1 is built once the way `sl_render`'s `photon_pass` builds it for
//! `scenes/spotlight-room.gltf` (200k emitted global photons, seed 1, max
//! depth 16, k = 50, the automatic estimate radius and voxel edge,
//! `Emax = 10 · Eavg`, pilot 0.1, precomputed irradiance at every 4th photon
//! of the low and of the high map, `near_distance` = 2 × voxel edge). The
//! camera rays of a 64×48 image (pixel centres) are generated once; each
//! iteration runs `li` over all of them on one thread, each ray with its own
//! keyed random stream, so every iteration does the same work:
//!
//! - `gather_only`: 1 gather ray, 0 explicit rays (the baseline);
//! - `explicit64_<selection>_<target>`: 1 gather ray and 64 explicit rays,
//!   for `VoxelSelection::{Contribution, Tree, Count, Fixed}` with
//!   `ExplicitTarget::Photon`, and Contribution with `VoxelPoint`.
//!
//! Throughput of the explicit variants is in explicit rays (as `RayCounts`
//! counts them, missed ones included), but their time includes the
//! baseline. The summary after criterion's output derives, from the medians
//! of the samples criterion measured, explicit rays/s = (explicit rays) /
//! (time(b) − time(a)), which also charges the per-point selection CDF.
//!
//! Then the scaling of the selection with the number of voxels (issue 14,
//! item 3): the map's photons at a third of the automatic voxel edge fall
//! in tens of thousands of cells; `scaling/<selection>_<n>` keeps the
//! photons of `n` ∈ {200, 500, 1,000, 2,000, 20,000} of those cells (chosen by a hash
//! of the cell, the same cells first for every `n`) as the global map,
//! splits them with `Emax = 0` (every one high: exactly `n` voxels) and
//! renders the same camera rays with 1 gather ray and 64 explicit rays per
//! camera ray, for the contribution's `O(n)` table per gather point and
//! the light tree's walk per ray. Its summary gives each time, the growth
//! from 200 to 20,000 voxels per scheme and the tree's time over the
//! table's, from criterion's wall-clock medians and from the thread's CPU
//! time (total over criterion's samples; the figure to read on a shared
//! machine, where the wall clock counts other processes' turns too).
//!
//! Run: `cargo bench -p sl-gather --bench explicit` (`-- scaling`: the
//! scaling group alone).

use criterion::measurement::WallTime;
use criterion::{BenchmarkGroup, Criterion, SamplingMode, Throughput};
use glam::Vec2;
use sl_gather::{
    ExplicitTarget, FinalGather, GatherScratch, HighEnergy, PhotonMaps, RayCounts, SECONDARY_WITHIN, VoxelSelection,
};
use sl_geometry::Ray;
use sl_geometry::sampling::RandomStream;
use sl_photon::{
    Estimate, MapKind, PhotonMap, PrecomputedIrradiance, TraceSettings, has_specular_paths, trace_photons,
};
use sl_scene::{ImportOptions, Scene};
use sl_split::{EmaxRule, LightTree, Split, SplitSettings, VoxelGrid, VoxelKey, split_photons};
use std::collections::BTreeMap;
use std::hint::black_box;
use std::path::Path;
use std::sync::Mutex;
use std::time::{Duration, Instant};

/// Samples per benchmark (criterion's minimum).
const SAMPLES: usize = 10;
/// Global (and, if the scene had specular paths, caustic) photons emitted.
const EMITTED: u64 = 200_000;
/// Photons per estimate.
const K: u32 = 50;
/// Seed of the photons and of the pass-2 random streams.
const SEED: u64 = 1;
/// The pipeline's default `integrator.max_depth`.
const MAX_DEPTH: u32 = 16;
/// The pipeline's default `photons.precompute_every`.
const PRECOMPUTE_EVERY: usize = 4;
/// Image size.
const WIDTH: u32 = 64;
const HEIGHT: u32 = 48;
/// Explicit rays per camera ray in the explicit variants.
const EXPLICIT: u32 = 64;

/// Seconds per iteration of every timed call, per benchmark (the last
/// `SAMPLES` are criterion's measurement samples, the earlier ones warm-up).
static CALLS: Mutex<BTreeMap<String, Vec<f64>>> = Mutex::new(BTreeMap::new());

/// The thread's CPU seconds and iterations of every timed call, per
/// benchmark (as `CALLS`): on a shared machine the wall time also counts
/// the other processes' turns on this core, the thread's CPU time does not.
static CPU: Mutex<BTreeMap<String, Vec<(f64, u64)>>> = Mutex::new(BTreeMap::new());

/// The calling thread's user + system CPU seconds, from
/// `/proc/thread-self/stat` (clock ticks of 1/100 s, Linux's `USER_HZ`;
/// summed over a benchmark's samples, seconds of them, the tick is fine
/// enough). 0 where there is no such file.
fn thread_cpu_seconds() -> f64 {
    let Ok(stat) = std::fs::read_to_string("/proc/thread-self/stat") else {
        return 0.0;
    };
    // Fields after the command's closing parenthesis start at field 3;
    // utime and stime are fields 14 and 15.
    let rest = stat.rsplit_once(')').map_or("", |(_, r)| r);
    let ticks: u64 = rest
        .split_whitespace()
        .skip(11)
        .take(2)
        .filter_map(|t| t.parse::<u64>().ok())
        .sum();
    ticks as f64 / 100.0
}

/// CPU seconds per iteration of `name` over criterion's samples (total
/// CPU over total iterations), `None` without them or without a clock.
fn cpu_seconds(name: &str) -> Option<f64> {
    let cpu = CPU.lock().unwrap();
    let c = cpu.get(name)?;
    let samples = &c[c.len().saturating_sub(SAMPLES)..];
    let (seconds, iters) = samples.iter().fold((0.0, 0), |(s, i), &(a, b)| (s + a, i + b));
    (seconds > 0.0 && iters > 0).then(|| seconds / iters as f64)
}

/// Median seconds per iteration over criterion's samples of `name`.
fn median_seconds(name: &str) -> Option<f64> {
    let calls = CALLS.lock().unwrap();
    let c = calls.get(name)?;
    let mut t = c[c.len().saturating_sub(SAMPLES)..].to_vec();
    t.sort_by(f64::total_cmp);
    let n = t.len();
    match n {
        0 => None,
        _ if n % 2 == 1 => Some(t[n / 2]),
        _ => Some(0.5 * (t[n / 2 - 1] + t[n / 2])),
    }
}

/// `sl_render::pipeline::auto_radius`: a few times the radius holding `k`
/// photons at the average density, capped at a tenth of the scene's size.
fn auto_radius(k: u32, stored: usize, scene: &Scene) -> f32 {
    let r = 2.0 * sl_photon::radius_for_density(k as usize, stored.max(1), scene.mesh().total_area());
    let cap = 0.1 * scene.radius();
    if r > 0.0 { r.min(cap) } else { cap }
}

/// A map of `kind` and how many of its photons the split's pilot (the
/// first tenth of the emitted ones) stored.
fn trace(scene: &Scene, kind: MapKind) -> (PhotonMap, usize) {
    let settings = TraceSettings {
        emitted: EMITTED,
        seed: SEED,
        max_depth: MAX_DEPTH,
        kind,
        pilot: sl_split::pilot_photons(EMITTED, 0.1),
    };
    let traced = trace_photons(scene, &settings);
    (PhotonMap::new(traced.photons, traced.emitted), traced.pilot_stored)
}

/// Benchmarks `run` as `group/name` in `g`, keeping each sample's seconds
/// per iteration for the summaries.
fn bench_timed(g: &mut BenchmarkGroup<WallTime>, group: &str, name: &str, mut run: impl FnMut()) {
    g.sample_size(SAMPLES)
        .sampling_mode(SamplingMode::Flat)
        .warm_up_time(Duration::from_millis(500))
        .measurement_time(Duration::from_secs(2));
    g.bench_function(name, |b| {
        b.iter_custom(|iters| {
            let (t, cpu) = (Instant::now(), thread_cpu_seconds());
            for _ in 0..iters {
                run();
            }
            let d = t.elapsed();
            CPU.lock()
                .unwrap()
                .entry(format!("{group}/{name}"))
                .or_default()
                .push((thread_cpu_seconds() - cpu, iters));
            let mut calls = CALLS.lock().unwrap();
            calls
                .entry(format!("{group}/{name}"))
                .or_default()
                .push(d.as_secs_f64() / iters as f64);
            d
        })
    });
}

/// Runs `li` over every camera ray once.
fn render(scene: &Scene, maps: &PhotonMaps, fg: &FinalGather, rays: &[Ray], scratch: &mut GatherScratch) -> RayCounts {
    let mut counts = RayCounts::default();
    for (i, ray) in rays.iter().enumerate() {
        let mut rng = RandomStream::keyed(SEED, 0, i as u64);
        black_box(fg.li(scene, maps, black_box(ray), &mut rng, &mut counts, scratch));
    }
    counts
}

fn main() {
    let path = Path::new(concat!(env!("CARGO_MANIFEST_DIR"), "/../../scenes/spotlight-room.gltf"));
    let options = ImportOptions {
        aspect: WIDTH as f32 / HEIGHT as f32,
    };
    let scene = sl_scene::load_gltf(path, &options).unwrap_or_else(|e| panic!("{}: {e}", path.display()));

    // Pass 1, as `photon_pass` builds it.
    let t = Instant::now();
    let (global, pilot) = trace(&scene, MapKind::Global);
    let estimate = Estimate {
        k: K as usize,
        max_radius: auto_radius(K, global.len(), &scene),
    };
    let caustic = has_specular_paths(&scene).then(|| trace(&scene, MapKind::Caustic).0);
    let area = scene.mesh().total_area();
    let settings = SplitSettings {
        voxel_edge: sl_split::auto_voxel_edge(K as usize, global.len(), area).max(1e-6 * scene.radius()),
        pilot_fraction: 0.1,
        emax: EmaxRule::Factor(10.0),
        eavg: None,
    };
    let split = split_photons(&global.photons, pilot, area, &settings);
    assert!(
        !split.voxels.is_empty(),
        "the spotlight room must have high-energy voxels"
    );
    let irradiance =
        PrecomputedIrradiance::build_split(global.clone(), split.is_high.clone(), PRECOMPUTE_EVERY, &estimate);
    eprintln!(
        "pass 1 ({:.1} s): spotlight room, {EMITTED} emitted → {} stored, radius {:.4} m, voxel edge {:.4} m: \
         {} high-energy voxels hold {} photons; {} irradiance records; caustic map: {}",
        t.elapsed().as_secs_f64(),
        global.len(),
        estimate.max_radius,
        settings.voxel_edge,
        split.voxels.len(),
        split.high.len(),
        irradiance.len(),
        caustic
            .as_ref()
            .map_or("none (no specular paths)".to_owned(), |c| format!(
                "{} photons",
                c.len()
            )),
    );

    let tree = LightTree::build(&split.voxels);
    let rays: Vec<Ray> = (0..HEIGHT)
        .flat_map(|y| (0..WIDTH).map(move |x| (x, y)))
        .map(|(x, y)| {
            scene
                .camera
                .generate_ray(Vec2::new(x as f32 + 0.5, y as f32 + 0.5), WIDTH, HEIGHT)
        })
        .collect();
    let maps_with = |selection, target| PhotonMaps {
        global: Some(&irradiance),
        caustic: caustic.as_ref().map(|m| (m, estimate)),
        high: Some(HighEnergy {
            split: &split,
            irradiance: &irradiance,
            selection,
            target,
            near_distance: 2.0 * settings.voxel_edge,
            visibility: None,
            tree: Some(&tree),
        }),
    };
    let fg = |explicit_rays| FinalGather {
        max_depth: MAX_DEPTH,
        gather_rays: 1,
        explicit_rays,
        secondary_within: SECONDARY_WITHIN,
    };
    // (name, integrator, maps); the baseline keeps the high part so that
    // gather rays landing in near voxels do the same lookups.
    let variants = [
        (
            "gather_only",
            fg(0),
            maps_with(VoxelSelection::Contribution, ExplicitTarget::Photon),
        ),
        (
            "explicit64_contribution_photon",
            fg(EXPLICIT),
            maps_with(VoxelSelection::Contribution, ExplicitTarget::Photon),
        ),
        (
            "explicit64_tree_photon",
            fg(EXPLICIT),
            maps_with(VoxelSelection::Tree, ExplicitTarget::Photon),
        ),
        (
            "explicit64_count_photon",
            fg(EXPLICIT),
            maps_with(VoxelSelection::Count, ExplicitTarget::Photon),
        ),
        (
            "explicit64_fixed_photon",
            fg(EXPLICIT),
            maps_with(VoxelSelection::Fixed, ExplicitTarget::Photon),
        ),
        (
            "explicit64_contribution_voxelpoint",
            fg(EXPLICIT),
            maps_with(VoxelSelection::Contribution, ExplicitTarget::VoxelPoint),
        ),
    ];

    let mut scratch = GatherScratch::default();
    let counts: Vec<RayCounts> = variants
        .iter()
        .map(|(_, f, m)| render(&scene, m, f, &rays, &mut scratch))
        .collect();

    let mut c = Criterion::default().configure_from_args();
    let mut g = c.benchmark_group("explicit");
    for ((name, f, maps), n) in variants.iter().zip(&counts) {
        let elements = if f.explicit_rays == 0 { n.camera } else { n.explicit };
        g.throughput(Throughput::Elements(elements));
        bench_timed(&mut g, "explicit", name, || {
            black_box(render(&scene, maps, f, &rays, &mut scratch));
        });
    }
    g.finish();
    let scaled = scaling_passes(&global, &estimate, settings.voxel_edge / 3.0);
    scaling(&mut c, (&scene, &rays), &scaled, &mut scratch);
    c.final_summary();
    explicit_summary(&variants, &counts);
    scaling_summary();
}

/// The explicit group's summary from the medians of criterion's samples,
/// this run.
fn explicit_summary(variants: &[(&str, FinalGather, PhotonMaps)], counts: &[RayCounts]) {
    let Some(base) = median_seconds("explicit/gather_only") else {
        return; // filtered out: nothing to derive
    };
    eprintln!(
        "\n=== summary: {WIDTH}×{HEIGHT} camera rays, 1 thread, median of criterion's {SAMPLES} samples ===\n\
         {:<36} {:>10} {:>9} {:>10} {:>8} {:>8} {:>14}",
        "variant", "time", "/base", "explicit", "missed", "shadow", "explicit/s"
    );
    let reference = median_seconds("explicit/explicit64_contribution_photon");
    for ((name, _, _), n) in variants.iter().zip(counts) {
        let Some(t) = median_seconds(&format!("explicit/{name}")) else {
            continue;
        };
        let rate = if n.explicit > 0 && t > base {
            format!("{:.3} M/s", n.explicit as f64 / (t - base) / 1e6)
        } else {
            "-".to_owned()
        };
        eprintln!(
            "{name:<36} {:>7.2} ms {:>8.2}× {:>10} {:>7.1}% {:>8} {:>14}",
            t * 1e3,
            t / base,
            n.explicit,
            if n.explicit > 0 {
                100.0 * n.explicit_missed as f64 / n.explicit as f64
            } else {
                0.0
            },
            n.shadow,
            rate
        );
    }
    if let Some(r) = reference {
        eprintln!("explicit time over the baseline, relative to contribution/photon:");
        for (name, _, _) in &variants[1..] {
            if let Some(t) = median_seconds(&format!("explicit/{name}")) {
                eprintln!("  {name:<36} {:.3}", (t - base) / (r - base));
            }
        }
    }
}

/// The voxel counts of the scaling group: 200 → 20,000 for the tree's
/// growth, 500 and 1,000 around `AUTO_TREE_VOXELS`, where the table and
/// the tree cost the same.
const SCALING_VOXELS: [usize; 5] = [200, 500, 1_000, 2_000, 20_000];

/// One voxel count's pass 1: its split, the precomputed irradiance of its
/// photons, the light tree.
struct ScaledPass {
    voxels: usize,
    split: Split,
    irradiance: PrecomputedIrradiance,
    tree: LightTree,
}

/// A fixed shuffle of the cells: a SplitMix64-style hash of the key.
fn cell_order(k: &VoxelKey) -> u64 {
    let [x, y, z] = k.cell.map(|c| c as u32 as u64);
    let mut h = x ^ (y << 21) ^ (z << 42) ^ ((k.side as u64) << 61);
    h = (h ^ (h >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
    h = (h ^ (h >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
    h ^ (h >> 31)
}

/// The passes of the scaling group (module doc), at voxel edge `edge`.
fn scaling_passes(global: &PhotonMap, estimate: &Estimate, edge: f32) -> Vec<ScaledPass> {
    let grid = VoxelGrid { edge };
    let keys: Vec<VoxelKey> = global
        .photons
        .iter()
        .map(|p| grid.key(p.position, p.normal()))
        .collect();
    let mut cells = keys.clone();
    cells.sort_unstable();
    cells.dedup();
    cells.sort_by_key(|k| (cell_order(k), *k));
    let most = SCALING_VOXELS[SCALING_VOXELS.len() - 1];
    assert!(
        cells.len() >= most,
        "{} cells at edge {edge}: fewer than {most}",
        cells.len()
    );
    SCALING_VOXELS
        .iter()
        .map(|&n| {
            let chosen: std::collections::HashSet<VoxelKey> = cells[..n].iter().copied().collect();
            let photons: Vec<_> = global
                .photons
                .iter()
                .zip(&keys)
                .filter(|(_, k)| chosen.contains(k))
                .map(|(p, _)| *p)
                .collect();
            let settings = SplitSettings {
                voxel_edge: edge,
                pilot_fraction: 1.0,
                emax: EmaxRule::Absolute(0.0),
                eavg: None,
            };
            let split = split_photons(&photons, photons.len(), 1.0, &settings);
            assert_eq!(split.voxels.len(), n);
            let map = PhotonMap::new(photons, global.emitted);
            let irradiance = PrecomputedIrradiance::build_split(map, split.is_high.clone(), PRECOMPUTE_EVERY, estimate);
            let tree = LightTree::build(&split.voxels);
            ScaledPass {
                voxels: n,
                split,
                irradiance,
                tree,
            }
        })
        .collect()
}

/// The scaling group: every pass under both schemes.
fn scaling(c: &mut Criterion, (scene, rays): (&Scene, &[Ray]), passes: &[ScaledPass], scratch: &mut GatherScratch) {
    let fg = FinalGather {
        max_depth: MAX_DEPTH,
        gather_rays: 1,
        explicit_rays: EXPLICIT,
        secondary_within: SECONDARY_WITHIN,
    };
    let mut g = c.benchmark_group("scaling");
    for p in passes {
        for selection in [VoxelSelection::Contribution, VoxelSelection::Tree] {
            let maps = PhotonMaps {
                global: Some(&p.irradiance),
                caustic: None,
                high: Some(HighEnergy {
                    split: &p.split,
                    irradiance: &p.irradiance,
                    selection,
                    target: ExplicitTarget::Photon,
                    near_distance: 2.0 * p.split.grid.map_or(0.0, |g| g.edge),
                    visibility: None,
                    tree: Some(&p.tree),
                }),
            };
            let n = render(scene, &maps, &fg, rays, scratch);
            eprintln!(
                "scaling/{}_{}: {} explicit rays, {:.1} % missed",
                selection.name(),
                p.voxels,
                n.explicit,
                100.0 * n.explicit_missed as f64 / n.explicit.max(1) as f64
            );
            g.throughput(Throughput::Elements(n.explicit));
            bench_timed(&mut g, "scaling", &format!("{}_{}", selection.name(), p.voxels), || {
                black_box(render(scene, &maps, &fg, rays, scratch));
            });
        }
    }
    g.finish();
}

/// The scaling group's summary from the medians of criterion's samples.
fn scaling_summary() {
    let time = |s: VoxelSelection, n: usize| median_seconds(&format!("scaling/{}_{n}", s.name()));
    eprintln!("\n=== scaling: {WIDTH}×{HEIGHT} camera rays × (1 gather + {EXPLICIT} explicit), 1 thread ===");
    for n in SCALING_VOXELS {
        if let (Some(c), Some(t)) = (time(VoxelSelection::Contribution, n), time(VoxelSelection::Tree, n)) {
            eprintln!(
                "{n:>6} voxels: contribution {:>9.2} ms, tree {:>9.2} ms, tree / contribution {:.3}",
                c * 1e3,
                t * 1e3,
                t / c
            );
        }
    }
    let (lo, hi) = (SCALING_VOXELS[0], SCALING_VOXELS[SCALING_VOXELS.len() - 1]);
    for s in [VoxelSelection::Contribution, VoxelSelection::Tree] {
        if let (Some(a), Some(b)) = (time(s, lo), time(s, hi)) {
            eprintln!("{:<12} growth {lo} → {hi} voxels: {:.2}×", s.name(), b / a);
        }
    }
    // The same from the thread's CPU time (the shared machine's view).
    let cpu = |s: VoxelSelection, n: usize| cpu_seconds(&format!("scaling/{}_{n}", s.name()));
    for n in SCALING_VOXELS {
        if let (Some(c), Some(t)) = (cpu(VoxelSelection::Contribution, n), cpu(VoxelSelection::Tree, n)) {
            eprintln!(
                "{n:>6} voxels, thread CPU: contribution {:>9.2} ms, tree {:>9.2} ms",
                c * 1e3,
                t * 1e3
            );
        }
    }
    for s in [VoxelSelection::Contribution, VoxelSelection::Tree] {
        if let (Some(a), Some(b)) = (cpu(s, lo), cpu(s, hi)) {
            eprintln!("{:<12} growth {lo} → {hi} voxels, thread CPU: {:.2}×", s.name(), b / a);
        }
    }
}
