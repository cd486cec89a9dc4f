//! Image textures, stored decoded: linear RGB colour, or one channel
//! (alpha coverage) as `Texture<f32>`, each with its mip-map pyramid
//! (box-filtered, built when the texture is made) for lookups over a
//! footprint wider than a texel; and how a material reads one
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

/// How a texture is filtered between texel centres inside one level
/// (glTF sampler `magFilter`, and the first half of `minFilter`).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Default)]
pub enum Filter {
    /// The nearest texel.
    Nearest,
    /// Bilinear between the four nearest texels (glTF's default here).
    #[default]
    Linear,
}

/// How a minified lookup — a footprint wider than a texel of level 0 —
/// reads the mip-map pyramid (the second half of glTF's `minFilter`).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Default)]
pub enum MipFilter {
    /// No mip-maps: level 0 (glTF minFilter NEAREST or LINEAR), so a
    /// distant texture aliases as the file asks.
    None,
    /// The level nearest the footprint (`*_MIPMAP_NEAREST`).
    Nearest,
    /// Blend the two levels around the footprint (`*_MIPMAP_LINEAR`;
    /// with a bilinear level filter, trilinear — the default here).
    #[default]
    Linear,
}

/// One level of a mip-map pyramid.
#[derive(Clone, Debug, PartialEq)]
struct Level<T> {
    width: usize,
    height: usize,
    texels: Vec<T>,
}

/// The next coarser level of a `width × height` level of `texels`: half
/// the size (rounded up, at least 1), each texel the mean of the 2 × 2 it
/// covers (an odd size's last row or column repeats its edge texel),
/// summed in a fixed order, so the pyramid is the same on every run.
fn downsample<T: Texel>(width: usize, height: usize, texels: &[T]) -> Level<T> {
    let (w, h) = (width.div_ceil(2), height.div_ceil(2));
    let at = |i: usize, j: usize| texels[j.min(height - 1) * width + i.min(width - 1)];
    let texels = (0..h)
        .flat_map(|j| (0..w).map(move |i| (2 * i, 2 * j)))
        .map(|(i, j)| (at(i, j) + at(i + 1, j) + at(i, j + 1) + at(i + 1, j + 1)) * 0.25)
        .collect();
    Level {
        width: w,
        height: h,
        texels,
    }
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
    /// Filter between texel centres, magnified (a footprint within a texel).
    pub filter: Filter,
    /// Filter between texel centres inside a level, minified.
    pub min_filter: Filter,
    /// How minified lookups choose levels.
    pub mip_filter: MipFilter,
    /// Levels 1, 2, … of the mip-map pyramid (level 0 is `texels`), down
    /// to 1 × 1.
    mips: Vec<Level<T>>,
}

impl<T: Texel> Texture<T> {
    /// A 1×1 texture of one value.
    pub fn constant(c: T) -> Self {
        Self::new(1, 1, vec![c])
    }

    /// A `width × height` texture of `texels` (row-major from the top),
    /// repeating and bilinearly filtered (glTF's defaults).
    /// Its mip-map pyramid is built here, trilinear by default.
    pub fn new(width: usize, height: usize, texels: Vec<T>) -> Self {
        assert_eq!(texels.len(), width * height, "one texel per pixel");
        let mut mips: Vec<Level<T>> = Vec::new();
        let (mut w, mut h) = (width, height);
        while w > 1 || h > 1 {
            let next = match mips.last() {
                None => downsample(width, height, &texels),
                Some(l) => downsample(l.width, l.height, &l.texels),
            };
            (w, h) = (next.width, next.height);
            mips.push(next);
        }
        Self {
            width,
            height,
            texels,
            wrap_u: Wrap::Repeat,
            wrap_v: Wrap::Repeat,
            filter: Filter::Linear,
            min_filter: Filter::Linear,
            mip_filter: MipFilter::Linear,
            mips,
        }
    }

    /// This texture with wrap modes `u` and `v`.
    pub fn with_wrap(mut self, u: Wrap, v: Wrap) -> Self {
        (self.wrap_u, self.wrap_v) = (u, v);
        self
    }

    /// This texture with filter `filter`, magnified and minified alike.
    pub fn with_filter(mut self, filter: Filter) -> Self {
        self.filter = filter;
        self.min_filter = filter;
        self
    }

    /// This texture minified with `filter` inside a level and `mip`
    /// between levels (glTF `minFilter`).
    pub fn with_min_filter(mut self, filter: Filter, mip: MipFilter) -> Self {
        (self.min_filter, self.mip_filter) = (filter, mip);
        self
    }

    /// Number of levels in the pyramid (1 for a 1 × 1 texture).
    pub fn levels(&self) -> usize {
        1 + self.mips.len()
    }

    /// Level `l` as (width, height, texels).
    #[inline]
    fn level(&self, l: usize) -> (usize, usize, &[T]) {
        match l {
            0 => (self.width, self.height, &self.texels),
            _ => {
                let m = &self.mips[l - 1];
                (m.width, m.height, &m.texels)
            }
        }
    }

    /// The value at `uv` filtered by the magnification filter at level 0;
    /// non-finite coordinates give texel 0. Coordinates beyond the `i64`
    /// range saturate (and are wrapped).
    pub fn eval(&self, uv: Vec2) -> T {
        self.eval_level(0, uv, self.filter)
    }

    /// The value at `uv` filtered over a footprint `width` wide in
    /// texture coordinates (the larger axis: isotropic, never aliasing,
    /// blurrier than anisotropic filtering at grazing angles). A
    /// footprint within a texel of level 0 is magnification — exactly
    /// [`Texture::eval`] —; a wider one reads the pyramid at level
    /// `log2(width in texels)` (pbrt-v4's `MIPMap::Filter`), blending
    /// the two levels around it or taking the nearest, as `mip_filter`
    /// says, with `min_filter` inside each.
    pub fn eval_filtered(&self, uv: Vec2, width: f32) -> T {
        let texels = width * self.width.max(self.height) as f32;
        if texels.is_nan() || texels <= 1.0 || !uv.is_finite() {
            return self.eval(uv);
        }
        let top = (self.levels() - 1) as f32;
        let lod = texels.log2().min(top);
        match self.mip_filter {
            MipFilter::None => self.eval_level(0, uv, self.min_filter),
            MipFilter::Nearest => self.eval_level(lod.round() as usize, uv, self.min_filter),
            MipFilter::Linear => {
                let l0 = lod.floor();
                let f = lod - l0;
                let fine = self.eval_level(l0 as usize, uv, self.min_filter);
                if f == 0.0 {
                    return fine;
                }
                fine * (1.0 - f) + self.eval_level(l0 as usize + 1, uv, self.min_filter) * f
            }
        }
    }

    /// The value at `uv` of level `l`, filtered by `filter`.
    fn eval_level(&self, l: usize, uv: Vec2, filter: Filter) -> T {
        let (width, height, texels) = self.level(l);
        if !uv.is_finite() {
            return texels[0];
        }
        let texel = |i: i64, j: i64| {
            let i = self.wrap_u.apply(i, width);
            let j = self.wrap_v.apply(j, height);
            texels[j * width + i]
        };
        let x = uv.x * width as f32;
        let y = uv.y * height as f32;
        if filter == Filter::Nearest {
            return texel(x.floor() as i64, y.floor() as i64);
        }
        let (x, y) = (x - 0.5, y - 0.5);
        let (x0, y0) = (x.floor(), y.floor());
        let (fx, fy) = (x - x0, y - y0);
        let (x0, y0) = (x0 as i64, y0 as i64);
        let top = texel(x0, y0) * (1.0 - fx) + texel(x0 + 1, y0) * fx;
        let bottom = texel(x0, y0 + 1) * (1.0 - fx) + texel(x0 + 1, y0 + 1) * fx;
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

    /// The pyramid of a 4 × 2 ramp and of a 3 × 3 one: each level half
    /// the size (rounded up) down to 1 × 1, each texel the mean of the
    /// 2 × 2 it covers, an odd edge repeated.
    #[test]
    fn mip_pyramid_is_box_filtered_down_to_one_texel() {
        let t = Texture::new(4, 2, vec![0.0f32, 1.0, 2.0, 3.0, 4.0, 5.0, 6.0, 7.0]);
        assert_eq!(t.levels(), 3);
        assert_eq!(t.level(1), (2, 1, &[2.5f32, 4.5][..]));
        assert_eq!(t.level(2), (1, 1, &[3.5f32][..]));
        let t = Texture::new(3, 3, (0..9).map(|i| i as f32).collect());
        assert_eq!(t.levels(), 3);
        // (0+1+3+4)/4, (2+2+5+5)/4, (6+7+6+7)/4, (8+8+8+8)/4.
        assert_eq!(t.level(1), (2, 2, &[2.0f32, 3.5, 6.5, 8.0][..]));
        assert_eq!(t.level(2), (1, 1, &[5.0f32][..]));
        assert_eq!(Texture::constant(2.0f32).levels(), 1);
    }

    /// A checker of single texels (64 × 64, 0 and 1): a footprint within
    /// a texel is magnification — bit for bit `eval` —; one of 4 texels
    /// reads level 2, whose texels are all ½; one as wide as the texture
    /// the 1 × 1 top; between two levels the trilinear blend lies between
    /// them; without mip-maps (minFilter LINEAR) the lookup is level 0's.
    #[test]
    fn minified_lookups_read_the_pyramid() {
        let checker: Vec<f32> = (0..64 * 64).map(|i| ((i % 64 + i / 64) % 2) as f32).collect();
        let t = Texture::new(64, 64, checker);
        let uv = Vec2::new(0.3, 0.61);
        for width in [0.0, 0.5 / 64.0, 1.0 / 64.0] {
            assert_eq!(t.eval_filtered(uv, width).to_bits(), t.eval(uv).to_bits());
        }
        for width in [4.0 / 64.0, 1.0, 100.0] {
            assert!((t.eval_filtered(uv, width) - 0.5).abs() < 1e-6, "width {width}");
        }
        let nearest = t.clone().with_min_filter(Filter::Nearest, MipFilter::Nearest);
        assert!((nearest.eval_filtered(uv, 3.0 / 64.0) - 0.5).abs() < 1e-6);
        // Level 0 at lod 0.5 blended with level 1: halfway between them.
        let ramp = Texture::new(2, 1, vec![0.0f32, 1.0]).with_wrap(Wrap::ClampToEdge, Wrap::ClampToEdge);
        let at = Vec2::new(0.25, 0.5);
        let lod_half = ramp.eval_filtered(at, 2f32.sqrt() / 2.0);
        assert!((lod_half - 0.5 * (ramp.eval(at) + 0.5)).abs() < 1e-6, "{lod_half}");
        let single = t.with_min_filter(Filter::Linear, MipFilter::None);
        let texel = Vec2::new(0.5 / 64.0, 0.5 / 64.0);
        assert_eq!(single.eval_filtered(texel, 1.0), 0.0);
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
