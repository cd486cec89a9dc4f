//! Image textures, stored decoded: linear RGB colour, or one channel
//! (alpha coverage) as `Texture<f32>`; and how a material reads one
//! ([`TextureInfo`]: which texture-coordinate set, through which
//! `KHR_texture_transform`).

use glam::{Affine2, Mat2, Vec2, Vec3};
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

/// How a texture is filtered between texel centres (glTF sampler
/// `magFilter`; there are no mip-maps, so minification filters the same way).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Default)]
pub enum Filter {
    /// The nearest texel.
    Nearest,
    /// Bilinear between the four nearest texels (glTF's default here).
    #[default]
    Linear,
}

/// What a texel can be: a value bilinear filtering can blend.
pub trait Texel: Copy + Add<Output = Self> + Mul<f32, Output = Self> {}

impl<T: Copy + Add<Output = T> + Mul<f32, Output = T>> Texel for T {}

/// A texture with nearest or bilinear filtering, of linear-RGB texels by default.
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
    /// Filter between texel centres.
    pub filter: Filter,
}

impl<T: Texel> Texture<T> {
    /// A 1×1 texture of one value.
    pub fn constant(c: T) -> Self {
        Self::new(1, 1, vec![c])
    }

    /// A `width × height` texture of `texels` (row-major from the top),
    /// repeating and bilinearly filtered (glTF's defaults).
    pub fn new(width: usize, height: usize, texels: Vec<T>) -> Self {
        assert_eq!(texels.len(), width * height, "one texel per pixel");
        Self {
            width,
            height,
            texels,
            wrap_u: Wrap::Repeat,
            wrap_v: Wrap::Repeat,
            filter: Filter::Linear,
        }
    }

    /// This texture with wrap modes `u` and `v`.
    pub fn with_wrap(mut self, u: Wrap, v: Wrap) -> Self {
        (self.wrap_u, self.wrap_v) = (u, v);
        self
    }

    /// This texture with filter `filter`.
    pub fn with_filter(mut self, filter: Filter) -> Self {
        self.filter = filter;
        self
    }

    /// The texel at integer coordinates `(i, j)`, wrapped.
    #[inline]
    fn texel(&self, i: i64, j: i64) -> T {
        let i = self.wrap_u.apply(i, self.width);
        let j = self.wrap_v.apply(j, self.height);
        self.texels[j * self.width + i]
    }

    /// The filtered value at `uv`; non-finite coordinates give texel 0.
    /// Coordinates beyond the `i64` range saturate (and are wrapped).
    pub fn eval(&self, uv: Vec2) -> T {
        if !uv.is_finite() {
            return self.texels[0];
        }
        let x = uv.x * self.width as f32;
        let y = uv.y * self.height as f32;
        if self.filter == Filter::Nearest {
            return self.texel(x.floor() as i64, y.floor() as i64);
        }
        let (x, y) = (x - 0.5, y - 0.5);
        let (x0, y0) = (x.floor(), y.floor());
        let (fx, fy) = (x - x0, y - y0);
        let (x0, y0) = (x0 as i64, y0 as i64);
        let at = |i: i64, j: i64| self.texel(i, j);
        let top = at(x0, y0) * (1.0 - fx) + at(x0 + 1, y0) * fx;
        let bottom = at(x0, y0 + 1) * (1.0 - fx) + at(x0 + 1, y0 + 1) * fx;
        top * (1.0 - fy) + bottom * fy
    }
}

/// How a material reads a texture (glTF `textureInfo`): which texture, at
/// which texture-coordinate set (`TEXCOORD_n`), through which
/// `KHR_texture_transform`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct TextureInfo {
    /// Index of the texture in its scene list (colour, linear or alpha).
    pub texture: usize,
    /// The texture-coordinate set `n` of `TEXCOORD_n` (the extension's
    /// `texCoord` override applied).
    pub tex_coord: u32,
    /// `uv ↦ transform(uv)` before the lookup (identity without the extension).
    pub transform: Affine2,
}

impl TextureInfo {
    /// Texture `texture` read at `TEXCOORD_0` untransformed.
    pub fn new(texture: usize) -> Self {
        Self {
            texture,
            tex_coord: 0,
            transform: Affine2::IDENTITY,
        }
    }

    /// `KHR_texture_transform`: `translation · rotation · scale` applied to
    /// `uv`. The rotation is the one implementations and the Khronos sample
    /// model agree on (glTF issue 1563: `u' = cos·u + sin·v`, `v' = −sin·u +
    /// cos·v`, counter-clockwise as seen in the v-down UV map).
    pub fn with_transform(mut self, offset: Vec2, rotation: f32, scale: Vec2) -> Self {
        let (s, c) = rotation.sin_cos();
        let rotate = Mat2::from_cols(Vec2::new(c, -s), Vec2::new(s, c));
        self.transform = Affine2::from_mat2_translation(rotate * Mat2::from_diagonal(scale), offset);
        self
    }

    /// The lookup coordinates for texture coordinates `uv` of set `tex_coord`.
    #[inline]
    pub fn uv(&self, uv: Vec2) -> Vec2 {
        self.transform.transform_point2(uv)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn bilinear_and_wrap() {
        let t = Texture::new(2, 1, vec![Vec3::ZERO, Vec3::ONE]).with_wrap(Wrap::ClampToEdge, Wrap::Repeat);
        assert_eq!(t.eval(Vec2::new(0.25, 0.5)), Vec3::ZERO);
        assert_eq!(t.eval(Vec2::new(0.75, 0.5)), Vec3::ONE);
        assert!((t.eval(Vec2::new(0.5, 0.5)).x - 0.5).abs() < 1e-6);
        assert_eq!(t.eval(Vec2::new(5.0, 0.5)), Vec3::ONE);
        assert_eq!(Wrap::Repeat.apply(-1, 4), 3);
        assert_eq!(Wrap::MirroredRepeat.apply(4, 4), 3);
        assert_eq!(Wrap::MirroredRepeat.apply(-1, 4), 0);
    }

    /// The three wrap modes a quarter beyond each edge (u = −0.25 and
    /// 1.25) of a 4-texel ramp 0, 1, 2, 3, filtered both ways; the expected
    /// values are those at the coordinate the mode maps u to (repeat:
    /// u − ⌊u⌋, mirror: the reflection into [0, 1], clamp: the edge texel).
    #[test]
    fn wrap_modes_beyond_both_edges() {
        let ramp = |wrap, filter| {
            Texture::new(4, 1, vec![0.0f32, 1.0, 2.0, 3.0])
                .with_wrap(wrap, wrap)
                .with_filter(filter)
        };
        let check = |wrap, filter, u: f32, expect: f32| {
            let got = ramp(wrap, filter).eval(Vec2::new(u, 0.5));
            assert!(
                (got - expect).abs() < 1e-6,
                "{wrap:?} {filter:?} at u = {u}: {got}, expected {expect}"
            );
        };
        use Filter::{Linear, Nearest};
        use Wrap::{ClampToEdge, MirroredRepeat, Repeat};
        // Bilinear: u·4 − ½ falls halfway between two texels.
        check(Repeat, Linear, -0.25, 2.5); // as u = 0.75
        check(Repeat, Linear, 1.25, 0.5); // as u = 0.25
        check(MirroredRepeat, Linear, -0.25, 0.5); // as u = 0.25
        check(MirroredRepeat, Linear, 1.25, 2.5); // as u = 0.75
        check(ClampToEdge, Linear, -0.25, 0.0);
        check(ClampToEdge, Linear, 1.25, 3.0);
        // Nearest, off the texel borders: u = −0.3 and 1.3.
        check(Repeat, Nearest, -0.3, 2.0); // u = 0.7: texel 2
        check(Repeat, Nearest, 1.3, 1.0); // u = 0.3: texel 1
        check(MirroredRepeat, Nearest, -0.3, 1.0); // u = 0.3
        check(MirroredRepeat, Nearest, 1.3, 2.0); // u = 0.7
        check(ClampToEdge, Nearest, -0.3, 0.0);
        check(ClampToEdge, Nearest, 1.3, 3.0);
        // Inside, nearest returns texels unblended.
        check(Repeat, Nearest, 0.49, 1.0);
        check(Repeat, Linear, 0.5, 1.5);
    }

    /// KHR_texture_transform on known points: the spec's example (offset
    /// (0, 1), rotation 90°, scale ½) maps the unit square onto the lower
    /// left quadrant of the image, rotated; identity without the extension.
    #[test]
    fn texture_transform_maps_known_points() {
        let t = TextureInfo::new(0).with_transform(Vec2::new(0.0, 1.0), std::f32::consts::FRAC_PI_2, Vec2::splat(0.5));
        let close = |a: Vec2, b: Vec2| assert!((a - b).abs().max_element() < 1e-6, "{a} ≠ {b}");
        // u' = cos·su + sin·sv + ox = v/2, v' = −sin·su + cos·sv + oy = 1 − u/2.
        close(t.uv(Vec2::ZERO), Vec2::new(0.0, 1.0));
        close(t.uv(Vec2::X), Vec2::new(0.0, 0.5));
        close(t.uv(Vec2::Y), Vec2::new(0.5, 1.0));
        close(t.uv(Vec2::ONE), Vec2::new(0.5, 0.5));
        // Scale then offset, no rotation: the order translation·rotation·scale.
        let t = TextureInfo::new(0).with_transform(Vec2::new(0.25, -1.0), 0.0, Vec2::new(2.0, 3.0));
        close(t.uv(Vec2::new(0.5, 0.5)), Vec2::new(1.25, 0.5));
        assert_eq!(TextureInfo::new(3).uv(Vec2::new(0.3, 0.7)), Vec2::new(0.3, 0.7));
    }
}
