//! How the voxel selection scales with the number of high-energy voxels
//! (issue 14, item 3): pass-2 time of the split at equal rays with 200,
//! 2,000 and 20,000 voxels, for the contribution scheme's `O(n)` table per
//! gather point and the light tree's `O(log n)` walk per ray.
//!
//! The scene is a closed 4 × 2.5 × 4 m box room (albedo 0.5). Its floor
//! and ceiling carry `n` high-energy voxels of edge 2 cm, alternately,
//! spread over the cells by a stride permutation, 4 photons each; the
//! total flux is 100 W whatever `n`, so every variant estimates the same
//! light. 32 × 24 camera rays leave a point by one wall across the room;
//! each iteration runs `FinalGather::li` over all of them on one thread
//! (each ray its own keyed random stream) with 1 gather ray and 64 explicit
//! rays, so every variant traces the same rays.
//!
//! The summary after criterion's output gives, from the medians of
//! criterion's samples in this run, each variant's time, the growth from
//! 200 to 20,000 voxels per scheme, the tree's time over the table's, the
//! miss rate, and the mean explicit radiance (the two schemes estimate the
//! same).
//!
//! Run: `cargo bench -p sl-gather --bench selection`

use criterion::{Criterion, SamplingMode, Throughput};
use glam::{IVec3, Vec3};
use sl_gather::{ExplicitTarget, FinalGather, GatherScratch, HighEnergy, PhotonMaps, RayCounts, VoxelSelection};
use sl_geometry::sampling::RandomStream;
use sl_geometry::{Ray, TriangleMesh};
use sl_photon::{Estimate, Photon, PhotonMap, PrecomputedIrradiance};
use sl_scene::{Material, Scene, SceneBuilder};
use sl_split::{EmaxRule, LightTree, Split, SplitSettings, VoxelGrid, split_photons};
use std::collections::BTreeMap;
use std::hint::black_box;
use std::sync::Mutex;
use std::time::{Duration, Instant};

/// Samples per benchmark (criterion's minimum).
const SAMPLES: usize = 10;
/// The voxel counts compared.
const VOXELS: [usize; 3] = [200, 2_000, 20_000];
/// Voxel edge (m).
const EDGE: f32 = 0.02;
/// Photons per voxel.
const PHOTONS_PER_VOXEL: u32 = 4;
/// Camera rays.
const WIDTH: u32 = 32;
const HEIGHT: u32 = 24;
/// Explicit rays per camera ray.
const EXPLICIT: u32 = 64;
/// The room's size (m).
const ROOM: Vec3 = Vec3::new(4.0, 2.5, 4.0);

/// Seconds per iteration of every timed call, per benchmark.
static CALLS: Mutex<BTreeMap<String, Vec<f64>>> = Mutex::new(BTreeMap::new());

/// The closed box room, every face one quad.
fn room() -> Scene {
    let corner = |i: u32| Vec3::new((i & 1) as f32, ((i >> 1) & 1) as f32, (i >> 2) as f32) * ROOM;
    let positions: Vec<Vec3> = (0..8).map(corner).collect();
    let faces = [
        [0, 1, 5, 4],
        [2, 6, 7, 3],
        [0, 4, 6, 2],
        [1, 3, 7, 5],
        [0, 2, 3, 1],
        [4, 5, 7, 6],
    ];
    let indices: Vec<[u32; 3]> = faces
        .iter()
        .flat_map(|[a, b, c, d]| [[*a, *b, *c], [*a, *c, *d]])
        .collect();
    let ids = vec![0; indices.len()];
    SceneBuilder {
        mesh: TriangleMesh::from_triangles(positions, indices, ids),
        materials: vec![Material::lambertian("white", Vec3::splat(0.5))],
        ..Default::default()
    }
    .build(1.0)
}

/// `n` voxels' photons on the floor and ceiling (module doc), split with
/// `Emax = 0` (every photon high), and the precomputed irradiance.
fn hot_cells(n: usize) -> (Split, PrecomputedIrradiance) {
    let grid = VoxelGrid { edge: EDGE };
    let first = grid.cell(Vec3::ZERO) + IVec3::ONE;
    let across = (ROOM.x / EDGE) as i32 - 2;
    let cells = (across * across) as usize;
    let mut rng = RandomStream::keyed(1, 0x5CA1E, n as u64);
    let flux = Vec3::splat(100.0 / (n as f32 * PHOTONS_PER_VOXEL as f32));
    let mut photons = Vec::with_capacity(n * PHOTONS_PER_VOXEL as usize);
    for i in 0..n {
        let (y, normal) = if i % 2 == 0 { (0.0, Vec3::Y) } else { (ROOM.y, -Vec3::Y) };
        // 7919 is prime and does not divide `cells`: distinct cells.
        let c = (i / 2 * 7919) % cells;
        let cell = first + IVec3::new(c as i32 % across, 0, c as i32 / across);
        let lo = grid.cell_min(cell);
        for _ in 0..PHOTONS_PER_VOXEL {
            let jitter = Vec3::new(0.2 + 0.6 * rng.uniform(), 0.0, 0.2 + 0.6 * rng.uniform()) * EDGE;
            photons.push(Photon {
                position: Vec3::new(lo.x + jitter.x, y, lo.z + jitter.z),
                wi: normal,
                flux,
                normal,
                index: photons.len() as u32,
                depth: 0,
            });
        }
    }
    let emitted = photons.len() as u64;
    let settings = SplitSettings {
        voxel_edge: EDGE,
        pilot_fraction: 1.0,
        emax: EmaxRule::Absolute(0.0),
        eavg: None,
    };
    let split = split_photons(&photons, emitted, 1.0, &settings);
    assert_eq!(split.voxels.len(), n, "one voxel per hot cell");
    let estimate = Estimate {
        k: 10,
        max_radius: 4.0 * EDGE,
    };
    let irradiance =
        PrecomputedIrradiance::build_split(PhotonMap::new(photons, emitted), split.is_high.clone(), 1, &estimate);
    (split, irradiance)
}

/// Runs `li` over every camera ray once; returns the counts and the summed radiance.
fn render(scene: &Scene, maps: &PhotonMaps, rays: &[Ray], scratch: &mut GatherScratch) -> (RayCounts, f64) {
    let fg = FinalGather {
        max_depth: 16,
        gather_rays: 1,
        explicit_rays: EXPLICIT,
    };
    let mut counts = RayCounts::default();
    let mut sum = 0.0;
    for (i, ray) in rays.iter().enumerate() {
        let mut rng = RandomStream::keyed(1, 0, i as u64);
        sum += black_box(fg.li(scene, maps, black_box(ray), &mut rng, &mut counts, scratch)).x as f64;
    }
    (counts, sum)
}

/// Median seconds per iteration over criterion's samples of `name`.
fn median_seconds(name: &str) -> Option<f64> {
    let calls = CALLS.lock().unwrap();
    let c = calls.get(name)?;
    let mut t = c[c.len().saturating_sub(SAMPLES)..].to_vec();
    t.sort_by(f64::total_cmp);
    (!t.is_empty()).then(|| 0.5 * (t[(t.len() - 1) / 2] + t[t.len() / 2]))
}

fn main() {
    let scene = room();
    let origin = Vec3::new(0.5 * ROOM.x, 0.5 * ROOM.y, ROOM.z - 0.05);
    let rays: Vec<Ray> = (0..HEIGHT)
        .flat_map(|y| (0..WIDTH).map(move |x| (x, y)))
        .map(|(x, y)| {
            let s = Vec3::new(
                (x as f32 + 0.5) / WIDTH as f32 * 2.0 - 1.0,
                ((y as f32 + 0.5) / HEIGHT as f32 * 2.0 - 1.0) * 0.75,
                -1.0,
            );
            Ray::new(origin, s.normalize())
        })
        .collect();
    let passes: Vec<(usize, Split, PrecomputedIrradiance, LightTree)> = VOXELS
        .iter()
        .map(|&n| {
            let (split, irradiance) = hot_cells(n);
            let tree = LightTree::build(&split.voxels);
            (n, split, irradiance, tree)
        })
        .collect();
    let maps = |(_, split, irradiance, tree): &(usize, Split, PrecomputedIrradiance, LightTree),
                selection|
     -> PhotonMaps<'_> {
        PhotonMaps {
            global: Some(irradiance),
            caustic: None,
            high: Some(HighEnergy {
                split,
                irradiance,
                selection,
                target: ExplicitTarget::Photon,
                near_distance: 2.0 * EDGE,
                visibility: None,
                tree: Some(tree),
            }),
        }
    };
    let schemes = [VoxelSelection::Contribution, VoxelSelection::Tree];
    let variants: Vec<(String, PhotonMaps)> = passes
        .iter()
        .flat_map(|p| schemes.map(|s| (format!("{}_{}", s.name(), p.0), maps(p, s))))
        .collect();

    let mut scratch = GatherScratch::default();
    let results: Vec<(RayCounts, f64)> = variants
        .iter()
        .map(|(_, m)| render(&scene, m, &rays, &mut scratch))
        .collect();

    let mut c = Criterion::default().configure_from_args();
    let mut g = c.benchmark_group("selection");
    g.sample_size(SAMPLES)
        .sampling_mode(SamplingMode::Flat)
        .warm_up_time(Duration::from_millis(500))
        .measurement_time(Duration::from_secs(2));
    for ((name, maps), (n, _)) in variants.iter().zip(&results) {
        g.throughput(Throughput::Elements(n.explicit));
        g.bench_function(name, |b| {
            b.iter_custom(|iters| {
                let t = Instant::now();
                for _ in 0..iters {
                    black_box(render(&scene, maps, &rays, &mut scratch));
                }
                let d = t.elapsed();
                let mut calls = CALLS.lock().unwrap();
                calls
                    .entry(format!("selection/{name}"))
                    .or_default()
                    .push(d.as_secs_f64() / iters as f64);
                d
            })
        });
    }
    g.finish();
    c.final_summary();

    eprintln!(
        "\n=== summary: {WIDTH}×{HEIGHT} camera rays × (1 gather + {EXPLICIT} explicit), 1 thread, \
         median of criterion's {SAMPLES} samples ===\n{:<22} {:>10} {:>9} {:>9} {:>12}",
        "variant", "time", "missed", "explicit", "mean L"
    );
    for ((name, _), (n, sum)) in variants.iter().zip(&results) {
        let Some(t) = median_seconds(&format!("selection/{name}")) else {
            continue;
        };
        eprintln!(
            "{name:<22} {:>7.2} ms {:>8.1}% {:>9} {:>12.5}",
            t * 1e3,
            100.0 * n.explicit_missed as f64 / n.explicit.max(1) as f64,
            n.explicit,
            sum / rays.len() as f64
        );
    }
    let time = |s: VoxelSelection, n: usize| median_seconds(&format!("selection/{}_{n}", s.name()));
    let (lo, hi) = (VOXELS[0], VOXELS[VOXELS.len() - 1]);
    for s in schemes {
        if let (Some(a), Some(b)) = (time(s, lo), time(s, hi)) {
            eprintln!("{:<12} growth {lo} → {hi} voxels: {:.2}×", s.name(), b / a);
        }
    }
    for n in VOXELS {
        if let (Some(t), Some(c)) = (time(VoxelSelection::Tree, n), time(VoxelSelection::Contribution, n)) {
            eprintln!("tree / contribution at {n:>6} voxels: {:.3}", t / c);
        }
    }
}
