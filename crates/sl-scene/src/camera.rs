//! The perspective camera (glTF conventions: it looks down its local −Z,
//! +Y up, vertical field of view `yfov`).

use glam::{Mat4, Vec2, Vec3};
use sl_geometry::{Bounds3, Ray};

/// A pinhole perspective camera.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Camera {
    /// Eye position.
    pub position: Vec3,
    /// Unit right vector (local +X).
    pub right: Vec3,
    /// Unit up vector (local +Y).
    pub up: Vec3,
    /// Unit viewing direction (local −Z).
    pub forward: Vec3,
    /// Vertical field of view (radians).
    pub yfov: f32,
}

impl Camera {
    /// A camera from a node's world matrix (scale is removed).
    pub fn from_matrix(world: Mat4, yfov: f32) -> Self {
        let position = world.transform_point3(Vec3::ZERO);
        let forward = world.transform_vector3(-Vec3::Z).normalize();
        let up0 = world.transform_vector3(Vec3::Y);
        let right = forward.cross(up0).normalize();
        let up = right.cross(forward);
        Self {
            position,
            right,
            up,
            forward,
            yfov,
        }
    }

    /// A camera at `eye` looking at `target` with world up `up`.
    pub fn look_at(eye: Vec3, target: Vec3, up: Vec3, yfov: f32) -> Self {
        let forward = (target - eye).normalize();
        let right = forward.cross(up).normalize();
        Self {
            position: eye,
            right,
            up: right.cross(forward),
            forward,
            yfov,
        }
    }

    /// The default camera for a file without one: on the +Z side of the
    /// bounds, looking at their centre along −Z, far enough back that the
    /// bounding sphere fits the field of view at aspect `aspect`.
    pub fn framing(bounds: &Bounds3, aspect: f32) -> Self {
        let yfov = 0.8f32;
        let center = bounds.center();
        let radius = bounds.bounding_radius().max(1e-6);
        let half = (yfov * 0.5).tan().min((yfov * 0.5).tan() * aspect).atan();
        let dist = radius / half.sin();
        Self::look_at(center + Vec3::Z * dist, center, Vec3::Y, yfov)
    }

    /// The primary ray through film position `film` (in pixels, origin at the
    /// top-left corner, y down) of a `width × height` image, of unit
    /// direction, its cone spread one pixel's angle at the image centre
    /// (`2 tan(yfov/2) / height`: texture filtering's footprint). For many
    /// rays of one image, [`Camera::primary_rays`] computes the per-image
    /// part once.
    #[inline]
    pub fn generate_ray(&self, film: Vec2, width: u32, height: u32) -> Ray {
        self.primary_rays(width, height).generate(film)
    }

    /// [`Camera::generate_ray`] for a `width × height` image with the
    /// tangent of the half field of view and the image's aspect computed
    /// once (a `tan` per ray was about 1 % of a path tracer's time).
    #[inline]
    pub fn primary_rays(&self, width: u32, height: u32) -> PrimaryRays {
        let tan_half = (self.yfov * 0.5).tan();
        PrimaryRays {
            camera: *self,
            width: width as f32,
            height: height as f32,
            aspect: width as f32 / height as f32,
            tan_half,
            spread: 2.0 * tan_half / height as f32,
        }
    }
}

/// A camera's primary rays for one image size ([`Camera::primary_rays`]).
#[derive(Clone, Copy, Debug)]
pub struct PrimaryRays {
    camera: Camera,
    width: f32,
    height: f32,
    aspect: f32,
    tan_half: f32,
    spread: f32,
}

impl PrimaryRays {
    /// The primary ray through film position `film`, exactly
    /// [`Camera::generate_ray`]'s (the same operations in the same order).
    #[inline]
    pub fn generate(&self, film: Vec2) -> Ray {
        let c = &self.camera;
        let ndc_x = 2.0 * film.x / self.width - 1.0;
        let ndc_y = 1.0 - 2.0 * film.y / self.height;
        let dir = c.forward + c.right * (ndc_x * self.tan_half * self.aspect) + c.up * (ndc_y * self.tan_half);
        Ray::new(c.position, dir.normalize()).with_spread(self.spread)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn centre_and_corner_rays() {
        let cam = Camera::from_matrix(Mat4::from_translation(Vec3::new(0.0, 1.0, 5.0)), 1.0);
        let c = cam.generate_ray(Vec2::new(50.0, 25.0), 100, 50);
        assert!((c.dir - -Vec3::Z).length() < 1e-6);
        let top = cam.generate_ray(Vec2::new(50.0, 0.0), 100, 50);
        // The top edge is yfov/2 above the axis.
        assert!((top.dir.y.atan2(-top.dir.z) - 0.5).abs() < 1e-5);
        let right = cam.generate_ray(Vec2::new(100.0, 25.0), 100, 50);
        assert!((right.dir.x / -right.dir.z - 2.0 * 0.5f32.tan()).abs() < 1e-5);
    }

    #[test]
    fn framing_sees_the_whole_bounds() {
        let b = Bounds3::from_points([Vec3::splat(-2.0), Vec3::new(4.0, 1.0, 0.5)]);
        let cam = Camera::framing(&b, 1.5);
        for i in 0..8 {
            let corner = Vec3::new(
                if i & 1 == 0 { b.min.x } else { b.max.x },
                if i & 2 == 0 { b.min.y } else { b.max.y },
                if i & 4 == 0 { b.min.z } else { b.max.z },
            );
            let d = corner - cam.position;
            let z = d.dot(cam.forward);
            assert!(z > 0.0);
            let t = (cam.yfov * 0.5).tan();
            assert!((d.dot(cam.up) / z).abs() <= t && (d.dot(cam.right) / z).abs() <= t * 1.5);
        }
    }
}
