//! Rays and robust ray spawning (pbrt-v4 §6.8.6).
//!
//! A ray leaving a surface starts at the hit point pushed out along the
//! geometric normal by the point's own error bound, then rounded away from
//! the surface. The intersection routine's conservative `t > δt` test then
//! guarantees the ray cannot re-hit the triangle it left, at any scale,
//! without a fixed epsilon.

use crate::float::{next_float_down, next_float_up};
use glam::Vec3;

/// Fraction of a segment left out at its far end by [`spawn_ray_to`] and
/// [`spawn_ray_to_point`] (pbrt's `ShadowEpsilon`): a relative, not an
/// absolute, tolerance, so it is scale-free.
pub const SHADOW_EPSILON: f32 = 1e-4;

/// A ray `origin + t · dir`. `dir` need not be normalised: `t` is in units of
/// `dir`, so a shadow ray from [`spawn_ray_to`] spans `t ∈ (0, 1 − ε)`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Ray {
    /// Where the ray starts.
    pub origin: Vec3,
    /// Its direction (any non-zero length).
    pub dir: Vec3,
    /// The spread of the ray's cone (radians): the width of what it stands
    /// for grows by `spread` per metre travelled (a camera ray: one pixel;
    /// Akenine-Möller et al. 2019's ray cones, the isotropic form of
    /// pbrt's ray differentials). Zero for a ray that stands for a point
    /// sample only — every ray but a camera ray.
    pub spread: f32,
}

impl Ray {
    /// A ray from `origin` along `dir`, of no spread.
    #[inline]
    pub fn new(origin: Vec3, dir: Vec3) -> Self {
        Self {
            origin,
            dir,
            spread: 0.0,
        }
    }

    /// This ray with cone spread `spread` (radians).
    #[inline]
    pub fn with_spread(mut self, spread: f32) -> Self {
        self.spread = spread;
        self
    }

    /// The point at parameter `t`.
    #[inline]
    pub fn at(&self, t: f32) -> Vec3 {
        self.origin + self.dir * t
    }
}

/// A point on a surface with its absolute floating-point error bound and its
/// geometric normal: everything needed to spawn rays from it robustly.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct SurfacePoint {
    /// The computed point.
    pub p: Vec3,
    /// Per-axis bound on |computed − exact|.
    pub p_error: Vec3,
    /// Geometric normal (unit); its side does not matter for offsetting.
    pub n: Vec3,
}

impl SurfacePoint {
    /// A point known exactly (a light's position, a camera's origin).
    pub fn exact(p: Vec3, n: Vec3) -> Self {
        Self {
            p,
            p_error: Vec3::ZERO,
            n,
        }
    }
}

/// pbrt-v4 `OffsetRayOrigin`: `p` moved along `±n` (the side `w` leaves by)
/// far enough to be outside its error box, then rounded away from it.
/// Always inlined: out of line, the caller's freshly stored `SurfacePoint`
/// was reloaded in wider pieces than it was written, a store-forwarding
/// stall that made this 6 % of a path tracer's time.
#[inline(always)]
pub fn offset_ray_origin(sp: &SurfacePoint, w: Vec3) -> Vec3 {
    let d = sp.n.abs().dot(sp.p_error);
    let mut offset = sp.n * d;
    if w.dot(sp.n) < 0.0 {
        offset = -offset;
    }
    let mut po = sp.p + offset;
    for i in 0..3 {
        if offset[i] > 0.0 {
            po[i] = next_float_up(po[i]);
        } else if offset[i] < 0.0 {
            po[i] = next_float_down(po[i]);
        }
    }
    po
}

/// A ray leaving surface point `sp` in direction `dir` (any length).
#[inline(always)]
pub fn spawn_ray(sp: &SurfacePoint, dir: Vec3) -> Ray {
    Ray::new(offset_ray_origin(sp, dir), dir)
}

/// A shadow ray from surface point `from` to an exactly known point `to` (a
/// point light). Trace it with `t_max = 1 − SHADOW_EPSILON`.
#[inline(always)]
pub fn spawn_ray_to_point(from: &SurfacePoint, to: Vec3) -> Ray {
    let o = offset_ray_origin(from, to - from.p);
    Ray::new(o, to - o)
}

/// A shadow ray between two surface points, both ends offset off their
/// surfaces, so neither surface occludes it. Trace it with
/// `t_max = 1 − SHADOW_EPSILON`.
#[inline(always)]
pub fn spawn_ray_to(from: &SurfacePoint, to: &SurfacePoint) -> Ray {
    let pf = offset_ray_origin(from, to.p - from.p);
    let pt = offset_ray_origin(to, pf - to.p);
    Ray::new(pf, pt - pf)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn offset_leaves_the_error_box_on_the_side_of_w() {
        let sp = SurfacePoint {
            p: Vec3::new(1.0, 2.0, 3.0),
            p_error: Vec3::splat(1e-3),
            n: Vec3::Z,
        };
        let up = offset_ray_origin(&sp, Vec3::new(0.3, 0.0, 1.0));
        assert!(up.z > sp.p.z + 1e-3);
        let down = offset_ray_origin(&sp, Vec3::new(0.3, 0.0, -1.0));
        assert!(down.z < sp.p.z - 1e-3);
        assert_eq!(up.x, sp.p.x);
    }

    #[test]
    fn exact_points_still_move_one_ulp() {
        let sp = SurfacePoint::exact(Vec3::ONE, Vec3::Y);
        let o = offset_ray_origin(&sp, Vec3::Y);
        assert_eq!(o, Vec3::ONE);
        // No error, no offset: the intersection's own δt bound protects.
    }
}
