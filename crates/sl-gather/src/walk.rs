//! The specular walk of photon mapping: from a ray through mirror, glass
//! and glossy surfaces (each BSDF sampled, Russian roulette played) to the
//! first diffuse hit ([`Bsdf::is_diffuse`]). Camera rays of the final
//! gather, gather rays and the irradiance cache's record placement all walk
//! here, so they agree on where a path stops and what it carries there.
//! At a glossy (non-delta) vertex the walker may take a light sample
//! ([`WalkEvent::Glossy`]); emission found after such a bounce comes with
//! the vertex and pdf that MIS weights it by. A thin wall's pass-through
//! ([`BsdfSample::pass_through`]) is no bounce: the walk goes on with the
//! same vertex count and MIS origin, as shadow rays pass the wall.

use crate::dimensions::VertexDimensions;
use crate::path::Roulette;
use glam::Vec3;
use sl_geometry::sampling::RandomStream;
use sl_geometry::{Ray, SurfaceInteraction, spawn_ray};
use sl_scene::{Bsdf, BsdfSample, MAX_PASS_THROUGH, Scene, TransportMode};

/// How far a walk may go. Vertex `d` is the hit after `d` specular bounces.
#[derive(Clone, Copy, Debug)]
pub(crate) enum WalkLimit {
    /// At most `n` bounces: a specular surface at vertex `n` ends the walk
    /// without being sampled (a camera path at `max_depth`).
    Bounces(u32),
    /// Vertices `0..=n` are traced; a specular surface is sampled at each,
    /// the last one included, and the walk ends before tracing vertex
    /// `n + 1` (a gather ray, whose bounce budget is checked before each
    /// segment: the last bounce's draws are part of the random stream).
    Vertices(u32),
}

/// The first diffuse hit of a walk.
#[derive(Clone, Copy, Debug)]
pub(crate) struct DiffuseHit {
    /// The hit.
    pub hit: SurfaceInteraction,
    /// Towards the previous vertex.
    pub wo: Vec3,
    /// Its BSDF (diffuse).
    pub bsdf: Bsdf,
    /// Specular bounces before it.
    pub depth: u32,
    /// Throughput of those bounces.
    pub beta: Vec3,
    /// True when the walk passed a thin wall on the way (an explicit ray,
    /// which stops at the wall, cannot reach this hit).
    pub passed_wall: bool,
    /// Its vertex for the sampler's dimensions (bounces and pass-throughs
    /// before it): its light sample reads that vertex's.
    pub vertex: u32,
}

/// Where a walk ended.
#[derive(Clone, Copy, Debug)]
pub(crate) enum WalkEnd {
    /// At a diffuse surface.
    Diffuse(DiffuseHit),
    /// The ray left the scene (the environment's radiance arrives along it).
    Escaped {
        /// Throughput along it.
        beta: Vec3,
        /// Its direction.
        dir: Vec3,
        /// After a glossy bounce, the vertex and BSDF pdf it left with (for
        /// MIS against the light sample taken there).
        mis_from: Option<(Vec3, f32)>,
    },
    /// At the limit, by Russian roulette, or where the BSDF had no sample.
    Ended,
}

/// A walk: where it ended and how many rays it traced (one per vertex
/// reached and per thin wall passed, the escaping ray included; the
/// continuation rays are `rays − 1`).
#[derive(Clone, Copy, Debug)]
pub(crate) struct Walk {
    /// Where it ended.
    pub end: WalkEnd,
    /// Rays traced.
    pub rays: u32,
}

/// What a walk shows its walker.
pub(crate) enum WalkEvent<'a> {
    /// A hit, before it is classified: its vertex, the hit, the ray that
    /// reached it, the throughput so far, and — after a glossy bounce —
    /// that vertex and the BSDF's pdf of the ray (MIS of emission found
    /// here against the light sample taken there).
    Hit {
        /// Vertex index (bounces before it).
        depth: u32,
        /// The hit.
        hit: &'a SurfaceInteraction,
        /// The ray that reached it.
        ray: &'a Ray,
        /// Throughput so far.
        beta: Vec3,
        /// The previous vertex and the BSDF's pdf, after a glossy bounce.
        mis_from: Option<(Vec3, f32)>,
    },
    /// A glossy surface about to be sampled (not at the walk's last
    /// vertex): the walker may take a light sample here.
    Glossy {
        /// The hit.
        hit: &'a SurfaceInteraction,
        /// Towards the previous vertex.
        wo: Vec3,
        /// Its BSDF (neither diffuse nor all delta).
        bsdf: &'a Bsdf,
        /// Throughput so far.
        beta: Vec3,
        /// The walk's random stream.
        rng: &'a mut RandomStream,
    },
}

/// Walks from `ray` to its first diffuse hit within `limit`; `visit` sees
/// every hit before it is classified and every glossy vertex before it is
/// sampled ([`WalkEvent`]) — e.g. to add emission, measure distance or
/// take a light sample. Each vertex's decisions read the sampler's
/// dimensions `dims` gives it (a camera path's or a gather ray's).
pub(crate) fn walk_to_diffuse(
    scene: &Scene,
    (mut ray, dims): (Ray, VertexDimensions),
    limit: WalkLimit,
    rng: &mut RandomStream,
    mut visit: impl FnMut(WalkEvent),
) -> Walk {
    let (last, sample_last) = match limit {
        WalkLimit::Bounces(n) => (n, false),
        WalkLimit::Vertices(n) => (n, true),
    };
    let (mut beta, mut roulette) = (Vec3::ONE, Roulette::default());
    let (mut depth, mut rays, mut passes) = (0, 0, 0);
    let mut mis_from = None;
    loop {
        rays += 1;
        let Some(hit) = scene.intersect(&ray, f32::INFINITY) else {
            return Walk {
                end: WalkEnd::Escaped {
                    beta,
                    dir: ray.dir,
                    mis_from,
                },
                rays,
            };
        };
        beta *= scene.medium_transmittance(&hit, &ray);
        visit(WalkEvent::Hit {
            depth,
            hit: &hit,
            ray: &ray,
            beta,
            mis_from,
        });
        let wo = -ray.dir;
        let bsdf = scene.bsdf(&hit);
        if bsdf.is_diffuse() {
            let end = WalkEnd::Diffuse(DiffuseHit {
                hit,
                wo,
                bsdf,
                depth,
                beta,
                passed_wall: passes > 0,
                vertex: depth + passes,
            });
            return Walk { end, rays };
        }
        let ended = Walk {
            end: WalkEnd::Ended,
            rays,
        };
        // Beyond the last bounce only a thin wall's pass-through goes on.
        let at_limit = depth == last && !sample_last;
        if at_limit && !bsdf.has_pass_through() {
            return ended;
        }
        let glossy = !bsdf.is_specular();
        let vertex = depth + passes;
        if glossy && !at_limit {
            dims.light(rng, vertex);
            visit(WalkEvent::Glossy {
                hit: &hit,
                wo,
                bsdf: &bsdf,
                beta,
                rng,
            });
        }
        dims.scatter(rng, vertex);
        let Some((next, bs)) = specular_step(&hit, &bsdf, wo, (&mut beta, &mut roulette), depth + 1, rng) else {
            return ended;
        };
        if bs.pass_through {
            passes += 1;
            if passes > MAX_PASS_THROUGH {
                return ended;
            }
            ray = next;
            continue;
        }
        if depth == last {
            return ended;
        }
        // A delta lobe's sample (a mirror beside a diffuse base) has no
        // density for MIS to weigh: emission found after it counts fully.
        mis_from = (!bs.specular).then_some((hit.p, bs.pdf));
        ray = next;
        depth += 1;
    }
}

/// Follows a mirror, glass or glossy surface at `hit`, seen from `wo`:
/// samples the BSDF, scales the throughput and plays Russian roulette (the
/// path then has `depth` bounces) — mirror and glass chains end by roulette
/// too, not only at max_depth (a box of mirrors never reaches a diffuse
/// hit). A thin wall's pass-through plays no roulette (it is no bounce).
/// The next ray and the sample, or `None` where the path ends.
fn specular_step(
    hit: &SurfaceInteraction,
    bsdf: &Bsdf,
    wo: Vec3,
    (beta, roulette): (&mut Vec3, &mut Roulette),
    depth: u32,
    rng: &mut RandomStream,
) -> Option<(Ray, BsdfSample)> {
    let bs = bsdf.sample(
        wo,
        hit.n_shading,
        hit.n_geom,
        rng.uniform2(),
        rng.uniform(),
        TransportMode::Radiance,
    )?;
    *beta *= bs.weight;
    let next = spawn_ray(&hit.surface_point(), bs.wi);
    if bs.pass_through {
        return Some((next, bs));
    }
    roulette
        .survive(beta, &bs, wo, hit.n_geom, depth, rng)
        .then_some((next, bs))
}
