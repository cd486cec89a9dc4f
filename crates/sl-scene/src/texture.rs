//! Image textures, stored decoded: linear RGB colour, or one channel
//! (alpha coverage) as `Texture<f32>`.

use glam::{Vec2, Vec3};
use std::ops::{Add, Mul};

/// How texture coordinates outside [0,1] wrap (glTF sampler modes).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Default)]
pub enum Wrap {
    /// Tile (glTF default).
    #[default]
    Repeat,
    /// Tile, mirroring every other copy.
    MirroredRepeat,
    /// Clamp to the edge texel.
    ClampToEdge,
}

impl Wrap {
    #[inline]
    fn apply(self, i: i64, n: usize) -> usize {
        let n = n as i64;
        (match self {
            Wrap::Repeat => i.rem_euclid(n),
            Wrap::ClampToEdge => i.clamp(0, n - 1),
            Wrap::MirroredRepeat => {
                let m = i.rem_euclid(2 * n);
                if m < n { m } else { 2 * n - 1 - m }
            }
        }) as usize
    }
}

/// What a texel can be: a value bilinear filtering can blend.
pub trait Texel: Copy + Add<Output = Self> + Mul<f32, Output = Self> {}

impl<T: Copy + Add<Output = T> + Mul<f32, Output = T>> Texel for T {}

/// A texture with bilinear filtering, of linear-RGB texels by default.
/// Row 0 is the top of the image, which glTF maps to `v = 0`.
#[derive(Clone, Debug, PartialEq)]
pub struct Texture<T = Vec3> {
    /// Width in texels.
    pub width: usize,
    /// Height in texels.
    pub height: usize,
    /// Texels, row-major from the top.
    pub texels: Vec<T>,
    /// Wrap mode along u.
    pub wrap_u: Wrap,
    /// Wrap mode along v.
    pub wrap_v: Wrap,
}

impl<T: Texel> Texture<T> {
    /// A 1×1 texture of one value.
    pub fn constant(c: T) -> Self {
        Self {
            width: 1,
            height: 1,
            texels: vec![c],
            wrap_u: Wrap::Repeat,
            wrap_v: Wrap::Repeat,
        }
    }

    /// Bilinearly filtered value at `uv`; non-finite coordinates give texel 0.
    pub fn eval(&self, uv: Vec2) -> T {
        if !uv.is_finite() {
            return self.texels[0];
        }
        let x = uv.x * self.width as f32 - 0.5;
        let y = uv.y * self.height as f32 - 0.5;
        let (x0, y0) = (x.floor(), y.floor());
        let (fx, fy) = (x - x0, y - y0);
        let (x0, y0) = (x0 as i64, y0 as i64);
        let at = |i: i64, j: i64| {
            let i = self.wrap_u.apply(i, self.width);
            let j = self.wrap_v.apply(j, self.height);
            self.texels[j * self.width + i]
        };
        let top = at(x0, y0) * (1.0 - fx) + at(x0 + 1, y0) * fx;
        let bottom = at(x0, y0 + 1) * (1.0 - fx) + at(x0 + 1, y0 + 1) * fx;
        top * (1.0 - fy) + bottom * fy
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn bilinear_and_wrap() {
        let t = Texture {
            width: 2,
            height: 1,
            texels: vec![Vec3::ZERO, Vec3::ONE],
            wrap_u: Wrap::ClampToEdge,
            wrap_v: Wrap::Repeat,
        };
        assert_eq!(t.eval(Vec2::new(0.25, 0.5)), Vec3::ZERO);
        assert_eq!(t.eval(Vec2::new(0.75, 0.5)), Vec3::ONE);
        assert!((t.eval(Vec2::new(0.5, 0.5)).x - 0.5).abs() < 1e-6);
        assert_eq!(t.eval(Vec2::new(5.0, 0.5)), Vec3::ONE);
        assert_eq!(Wrap::Repeat.apply(-1, 4), 3);
        assert_eq!(Wrap::MirroredRepeat.apply(4, 4), 3);
        assert_eq!(Wrap::MirroredRepeat.apply(-1, 4), 0);
    }
}
