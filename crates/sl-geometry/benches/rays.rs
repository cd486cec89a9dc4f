//! Ray-query throughput of [`Bvh`] against bare obvhs, on the same rays.
//!
//! `cargo bench -p sl-geometry` measures, per scene and on one fixed set of
//! incoherent rays (uniform origins in the scene bounds, uniform directions):
//!
//! - `closest/ours_full`: [`Bvh::intersect`] (full `SurfaceInteraction`);
//! - `closest/ours_tri_hit`: [`Bvh::intersect_triangle_hit`];
//! - `closest/bare_obvhs`: `CwBvh::ray_traverse` with obvhs's own
//!   Möller–Trumbore `Triangle::intersect`, on the same hierarchy;
//! - `closest/ours_bvh2`: [`Bvh::intersect`] on a [`BvhKind::Bvh2`] build;
//! - `occluded/*`: the same rays cut to a random length, [`Bvh::occluded`]
//!   against obvhs `ray_traverse_miss`, and on BVH2;
//!
//! and, for the big scene, the build time of [`Bvh::build_with`] (throughput
//! in triangles per second). Throughput of the ray benches is rays/s.
//!
//! Benchmark ids start with the scene, `room/…` (~1k triangles) or
//! `big2m/…` and `build_big2m/…` (~2M triangles), so a filter picks a
//! scene: `cargo bench -p sl-geometry -- room` skips the big scene entirely
//! (it is generated and built only when one of its benches runs).

use criterion::{Criterion, SamplingMode, Throughput, criterion_group, criterion_main};
use obvhs::ray::RayHit;
use obvhs::triangle::Triangle;
use rand_pcg::Pcg32;
use rand_pcg::rand_core::Rng;
use sl_geometry::glam::{Vec2, Vec3, Vec3A};
use sl_geometry::sampling::sample_uniform_sphere;
use sl_geometry::{Bvh, BvhKind, Ray, TriangleMesh};
use std::f32::consts::PI;
use std::hint::black_box;
use std::sync::OnceLock;
use std::time::Duration;

/// Rays per batch; one criterion iteration traces the whole batch.
const N_RAYS: usize = 1 << 16;

fn uf(r: &mut Pcg32) -> f32 {
    (r.next_u32() >> 8) as f32 * (1.0 / (1u32 << 24) as f32)
}

/// An axis-aligned box from `lo` to `hi`, each face an `n × n` grid of quads.
fn tessellated_box(lo: Vec3, hi: Vec3, n: u32, material: u32) -> TriangleMesh {
    let mut pos = Vec::new();
    let mut idx = Vec::new();
    let size = hi - lo;
    // Each face: a corner and two edge vectors (outward winding).
    let faces = [
        (Vec3::ZERO, Vec3::Y, Vec3::X),
        (Vec3::Z, Vec3::X, Vec3::Y),
        (Vec3::ZERO, Vec3::X, Vec3::Z),
        (Vec3::Y, Vec3::Z, Vec3::X),
        (Vec3::ZERO, Vec3::Z, Vec3::Y),
        (Vec3::X, Vec3::Y, Vec3::Z),
    ];
    for (corner, u, v) in faces {
        let base = pos.len() as u32;
        for i in 0..=n {
            for j in 0..=n {
                let (a, b) = (i as f32 / n as f32, j as f32 / n as f32);
                pos.push(lo + (corner + u * a + v * b) * size);
            }
        }
        for i in 0..n {
            for j in 0..n {
                let a = base + i * (n + 1) + j;
                let (b, c, d) = (a + n + 1, a + 1, a + n + 2);
                idx.push([a, b, c]);
                idx.push([c, b, d]);
            }
        }
    }
    let k = idx.len();
    TriangleMesh::from_triangles(pos, idx, vec![material; k])
}

/// A latitude–longitude sphere with `4n²` triangles (the pole rows are
/// degenerate, as in any such mesh, and are left out of the BVH).
fn sphere(center: Vec3, radius: f32, n: u32, material: u32) -> TriangleMesh {
    let mut pos = Vec::with_capacity(((n + 1) * (2 * n + 1)) as usize);
    let mut idx = Vec::with_capacity((4 * n * n) as usize);
    for i in 0..=n {
        let th = PI * i as f32 / n as f32;
        for j in 0..=2 * n {
            let ph = PI * j as f32 / n as f32;
            pos.push(Vec3::new(th.sin() * ph.cos(), th.sin() * ph.sin(), th.cos()) * radius + center);
        }
    }
    let w = 2 * n + 1;
    for i in 0..n {
        for j in 0..2 * n {
            let a = i * w + j;
            idx.push([a, a + w, a + 1]);
            idx.push([a + 1, a + w, a + w + 1]);
        }
    }
    let k = idx.len();
    TriangleMesh::from_triangles(pos, idx, vec![material; k])
}

/// A terrain: an `n × n` quad grid over `[lo.x, hi.x] × [lo.z, hi.z]` at
/// height `y` plus a smooth displacement of amplitude `amp`.
fn displaced_grid(lo: Vec3, hi: Vec3, n: u32, amp: f32, material: u32) -> TriangleMesh {
    let mut pos = Vec::with_capacity(((n + 1) * (n + 1)) as usize);
    let mut idx = Vec::with_capacity((2 * n * n) as usize);
    for i in 0..=n {
        for j in 0..=n {
            let (a, b) = (i as f32 / n as f32, j as f32 / n as f32);
            let h = (a * 23.0).sin() * (b * 17.0).cos() + 0.5 * (a * 61.0 + b * 43.0).sin();
            pos.push(Vec3::new(
                lo.x + (hi.x - lo.x) * a,
                lo.y + amp * h,
                lo.z + (hi.z - lo.z) * b,
            ));
        }
    }
    for i in 0..n {
        for j in 0..n {
            let a = i * (n + 1) + j;
            let (b, c, d) = (a + n + 1, a + 1, a + n + 2);
            idx.push([a, c, b]);
            idx.push([c, d, b]);
        }
    }
    let k = idx.len();
    TriangleMesh::from_triangles(pos, idx, vec![material; k])
}

/// A closed 10 × 4 × 8 room with four boxes and a sphere: 1024 triangles.
fn room() -> TriangleMesh {
    let mut m = tessellated_box(Vec3::ZERO, Vec3::new(10.0, 4.0, 8.0), 5, 0);
    for (lo, hi) in [
        (Vec3::new(1.0, 0.0, 1.0), Vec3::new(2.5, 1.2, 2.0)),
        (Vec3::new(6.0, 0.0, 5.0), Vec3::new(7.0, 2.5, 6.5)),
        (Vec3::new(3.0, 0.0, 6.0), Vec3::new(4.0, 0.8, 7.5)),
        (Vec3::new(8.0, 0.0, 1.0), Vec3::new(9.5, 3.0, 2.0)),
    ] {
        m.append(&tessellated_box(lo, hi, 1, 1));
    }
    m.append(&sphere(Vec3::new(5.0, 1.5, 3.5), 1.2, 13, 2));
    m
}

/// A 100 × 40 × 100 room with a 700 × 700 displaced floor (980k triangles)
/// and 256 floating spheres of 4096 triangles: 2,029,776 triangles.
fn big_scene() -> TriangleMesh {
    let size = Vec3::new(100.0, 40.0, 100.0);
    let mut m = tessellated_box(Vec3::ZERO, size, 10, 0);
    m.append(&displaced_grid(
        Vec3::new(0.0, 3.0, 0.0),
        Vec3::new(100.0, 3.0, 100.0),
        700,
        1.5,
        1,
    ));
    let mut rng = Pcg32::new(77, 5);
    for _ in 0..256 {
        let r = 0.5 + 2.5 * uf(&mut rng);
        let c = Vec3::new(
            r + (size.x - 2.0 * r) * uf(&mut rng),
            5.0 + r + (size.y - 5.0 - 2.0 * r) * uf(&mut rng),
            r + (size.z - 2.0 * r) * uf(&mut rng),
        );
        m.append(&sphere(c, r, 32, 2));
    }
    m
}

/// One batch of incoherent rays: uniform origins in the scene bounds,
/// uniform unit directions, and for occlusion a segment length uniform in
/// `[0, half the bounds' diagonal)`.
struct Rays {
    rays: Vec<Ray>,
    occlusion_t_max: Vec<f32>,
}

fn incoherent_rays(mesh: &TriangleMesh, seed: u64) -> Rays {
    let b = mesh.bounds();
    let ext = b.max - b.min;
    let half_diag = 0.5 * ext.length();
    let mut rng = Pcg32::new(seed, 11);
    let mut rays = Vec::with_capacity(N_RAYS);
    let mut occlusion_t_max = Vec::with_capacity(N_RAYS);
    for _ in 0..N_RAYS {
        let o = b.min + Vec3::new(uf(&mut rng), uf(&mut rng), uf(&mut rng)) * ext;
        let d = sample_uniform_sphere(Vec2::new(uf(&mut rng), uf(&mut rng)));
        rays.push(Ray::new(o, d));
        occlusion_t_max.push(half_diag * uf(&mut rng));
    }
    Rays { rays, occlusion_t_max }
}

/// Everything a scene's benches need, built once.
struct Scene {
    triangles: usize,
    cwbvh: Bvh,
    bvh2: Bvh,
    /// The CWBVH's leaf-ordered triangles in obvhs's own form.
    obvhs_tris: Vec<Triangle>,
    rays: Rays,
}

impl Scene {
    fn new(name: &str, mesh: TriangleMesh) -> Self {
        let triangles = mesh.len();
        let rays = incoherent_rays(&mesh, 1234);
        let bvh2 = Bvh::build_with(mesh.clone(), BvhKind::Bvh2);
        let cwbvh = Bvh::build_with(mesh, BvhKind::Cwbvh);
        let (_, leaf) = cwbvh.raw_cwbvh().expect("a CWBVH");
        let obvhs_tris = leaf.iter().map(|&[v0, v1, v2]| Triangle { v0, v1, v2 }).collect();
        let s = Self {
            triangles,
            cwbvh,
            bvh2,
            obvhs_tris,
            rays,
        };
        s.report_agreement(name);
        s
    }

    fn bare_closest(&self, ray: &Ray) -> Option<RayHit> {
        let (cw, _) = self.cwbvh.raw_cwbvh().expect("a CWBVH");
        let oray = obvhs::ray::Ray::new_inf(Vec3A::from(ray.origin), Vec3A::from(ray.dir));
        let mut hit = RayHit::none();
        cw.ray_traverse(oray, &mut hit, |r, id| self.obvhs_tris[id].intersect(r))
            .then_some(hit)
    }

    fn bare_occluded(&self, ray: &Ray, t_max: f32) -> bool {
        let (cw, _) = self.cwbvh.raw_cwbvh().expect("a CWBVH");
        let oray = obvhs::ray::Ray::new(Vec3A::from(ray.origin), Vec3A::from(ray.dir), 0.0, t_max);
        !cw.ray_traverse_miss(oray, |r, id| self.obvhs_tris[id].intersect(r))
    }

    /// A sanity line (not timed): all variants see the same scene.
    fn report_agreement(&self, name: &str) {
        let rays = &self.rays.rays;
        let tm = &self.rays.occlusion_t_max;
        let ours = rays
            .iter()
            .filter(|r| self.cwbvh.intersect(r, f32::INFINITY).is_some())
            .count();
        let bvh2 = rays
            .iter()
            .filter(|r| self.bvh2.intersect(r, f32::INFINITY).is_some())
            .count();
        let bare = rays.iter().filter(|r| self.bare_closest(r).is_some()).count();
        let t_differs = rays
            .iter()
            .filter(|r| {
                let a = self.cwbvh.intersect(r, f32::INFINITY).map(|h| h.t);
                let b = self.bare_closest(r).map(|h| h.t);
                match (a, b) {
                    (Some(a), Some(b)) => (a - b).abs() > 1e-4 * a.max(1.0),
                    (a, b) => a.is_some() != b.is_some(),
                }
            })
            .count();
        let occ = rays.iter().zip(tm).filter(|(r, t)| self.cwbvh.occluded(r, **t)).count();
        let occ_bare = rays.iter().zip(tm).filter(|(r, t)| self.bare_occluded(r, **t)).count();
        eprintln!(
            "{name}: {} triangles, {} rays; closest hits ours {ours} / bvh2 {bvh2} / bare obvhs {bare} \
             (t differs on {t_differs}); occluded ours {occ} / bare obvhs {occ_bare}",
            self.triangles,
            rays.len()
        );
    }
}

fn ray_benches(c: &mut Criterion, group_name: &str, scene: fn() -> &'static Scene, measure: Duration) {
    let mut g = c.benchmark_group(group_name);
    g.throughput(Throughput::Elements(N_RAYS as u64));
    g.sample_size(10);
    g.sampling_mode(SamplingMode::Flat);
    g.warm_up_time(Duration::from_millis(500));
    g.measurement_time(measure);

    g.bench_function("closest/ours_full", |b| {
        let s = scene();
        b.iter(|| {
            for r in &s.rays.rays {
                black_box(s.cwbvh.intersect(r, f32::INFINITY));
            }
        })
    });
    g.bench_function("closest/ours_tri_hit", |b| {
        let s = scene();
        b.iter(|| {
            for r in &s.rays.rays {
                black_box(s.cwbvh.intersect_triangle_hit(r, f32::INFINITY));
            }
        })
    });
    g.bench_function("closest/bare_obvhs", |b| {
        let s = scene();
        b.iter(|| {
            for r in &s.rays.rays {
                black_box(s.bare_closest(r));
            }
        })
    });
    g.bench_function("closest/ours_bvh2", |b| {
        let s = scene();
        b.iter(|| {
            for r in &s.rays.rays {
                black_box(s.bvh2.intersect(r, f32::INFINITY));
            }
        })
    });
    g.bench_function("occluded/ours", |b| {
        let s = scene();
        b.iter(|| {
            for (r, &t) in s.rays.rays.iter().zip(&s.rays.occlusion_t_max) {
                black_box(s.cwbvh.occluded(r, t));
            }
        })
    });
    g.bench_function("occluded/bare_obvhs", |b| {
        let s = scene();
        b.iter(|| {
            for (r, &t) in s.rays.rays.iter().zip(&s.rays.occlusion_t_max) {
                black_box(s.bare_occluded(r, t));
            }
        })
    });
    g.bench_function("occluded/ours_bvh2", |b| {
        let s = scene();
        b.iter(|| {
            for (r, &t) in s.rays.rays.iter().zip(&s.rays.occlusion_t_max) {
                black_box(s.bvh2.occluded(r, t));
            }
        })
    });
    g.finish();
}

fn room_scene() -> &'static Scene {
    static S: OnceLock<Scene> = OnceLock::new();
    S.get_or_init(|| Scene::new("room", room()))
}

fn big_mesh() -> &'static TriangleMesh {
    static M: OnceLock<TriangleMesh> = OnceLock::new();
    M.get_or_init(big_scene)
}

fn big_scene_built() -> &'static Scene {
    static S: OnceLock<Scene> = OnceLock::new();
    S.get_or_init(|| Scene::new("big2m", big_mesh().clone()))
}

fn room_benches(c: &mut Criterion) {
    ray_benches(c, "room", room_scene, Duration::from_secs(2));
}

fn big_benches(c: &mut Criterion) {
    ray_benches(c, "big2m", big_scene_built, Duration::from_secs(3));
}

fn build_benches(c: &mut Criterion) {
    let mut g = c.benchmark_group("build_big2m");
    // Elements are triangles: 1e6 / throughput is seconds per million.
    g.throughput(Throughput::Elements(big_scene_triangle_count()));
    g.sample_size(10);
    g.sampling_mode(SamplingMode::Flat);
    g.warm_up_time(Duration::from_millis(100));
    g.measurement_time(Duration::from_secs(18));
    for (name, kind) in [("cwbvh", BvhKind::Cwbvh), ("bvh2", BvhKind::Bvh2)] {
        g.bench_function(name, |b| {
            let mesh = big_mesh();
            assert_eq!(mesh.len() as u64, big_scene_triangle_count());
            // The clone is outside the timed part; the build owns its mesh.
            b.iter_batched(
                || mesh.clone(),
                |m| Bvh::build_with(m, kind),
                criterion::BatchSize::PerIteration,
            )
        });
    }
    g.finish();
}

/// The big scene's triangle count without generating it (its generator is
/// fixed: 6·2·10² walls, 2·700² terrain, 256 spheres of 4·32²).
fn big_scene_triangle_count() -> u64 {
    6 * 2 * 10 * 10 + 2 * 700 * 700 + 256 * 4 * 32 * 32
}

criterion_group!(benches, room_benches, big_benches, build_benches);
criterion_main!(benches);
