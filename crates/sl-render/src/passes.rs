//! The method's passes (`[output] passes`) as extra layers of the output
//! EXR: `direct.{R,G,B}`, `caustic.{R,G,B}`, `indirect.low.{R,G,B}`,
//! `indirect.high.{R,G,B}` — what each holds is sl-gather's `passes`.
//!
//! Unlike the AOVs they come from the beauty image's own samples: pass 2
//! returns each camera sample taken apart ([`RadiancePasses`]) and the film
//! sums every pass per pixel beside the beauty value, so the passes add up
//! to the beauty image. Exactly up to float rounding: every term is ≥ 0, a
//! sample's total is the f32 sum of its passes (≤ 3 roundings, a cache
//! lookup's split 1 more), and the beauty and each pass are rounded to f32
//! once more at the end — per pixel and channel, `|Σ passes − beauty| ≤
//! 6·2⁻²⁴·beauty` (plus 4 ulps of the smallest normal f32 for denormals),
//! which the CLI test checks. Asking for passes leaves the beauty image
//! bit-identical (the total is summed as it always was). Photon mapping
//! only: the path tracer estimates whole paths and has no such terms.

use crate::film::{Film, FilmSample, SampleSums};
use glam::{DVec3, Vec3};
use sl_gather::{Pass, RadiancePasses};

/// One rendered pass, the size of the beauty film.
#[derive(Clone, Debug, PartialEq)]
pub struct PassImage {
    /// Which.
    pub pass: Pass,
    /// Its pixels: the mean of the pass over the pixel's samples.
    pub film: Film,
}

/// The EXR channel names of `pass`'s layer.
pub fn channels(pass: Pass) -> &'static [&'static str] {
    match pass {
        Pass::Direct => &["direct.R", "direct.G", "direct.B"],
        Pass::Caustic => &["caustic.R", "caustic.G", "caustic.B"],
        Pass::IndirectLow => &["indirect.low.R", "indirect.low.G", "indirect.low.B"],
        Pass::IndirectHigh => &["indirect.high.R", "indirect.high.G", "indirect.high.B"],
    }
}

impl FilmSample for RadiancePasses {
    /// The total's sum, then each pass's in [`Pass::ALL`] order.
    type Sum = [DVec3; 5];

    #[inline]
    fn beauty(&self) -> Vec3 {
        self.total
    }

    #[inline]
    fn accumulate(&self, sum: &mut [DVec3; 5]) {
        sum[0] += self.total.as_dvec3();
        for (s, p) in sum[1..].iter_mut().zip(&self.passes) {
            *s += p.as_dvec3();
        }
    }

    #[inline]
    fn beauty_sum(sum: &[DVec3; 5]) -> DVec3 {
        sum[0]
    }
}

/// A kind of camera sample that may carry the method's passes.
pub trait PassSample: FilmSample {
    /// The images of `passes` from pixel sums of `n` samples each (none
    /// when the samples carry no passes).
    fn pass_images(sums: &SampleSums<Self::Sum>, n: f64, passes: &[Pass]) -> Vec<PassImage>;
}

impl PassSample for Vec3 {
    fn pass_images(_: &SampleSums<DVec3>, _: f64, _: &[Pass]) -> Vec<PassImage> {
        Vec::new()
    }
}

impl PassSample for RadiancePasses {
    fn pass_images(sums: &SampleSums<[DVec3; 5]>, n: f64, passes: &[Pass]) -> Vec<PassImage> {
        passes
            .iter()
            .map(|&pass| PassImage {
                pass,
                film: sums.film(|s| s[1 + pass as usize] / n),
            })
            .collect()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn pass_images_are_the_mean_of_each_pass_and_the_beauty_of_the_total() {
        let mut sample = RadiancePasses {
            total: Vec3::splat(10.0),
            passes: [Vec3::splat(1.0), Vec3::splat(2.0), Vec3::splat(3.0), Vec3::splat(4.0)],
        };
        let mut sum = <RadiancePasses as FilmSample>::Sum::default();
        sample.accumulate(&mut sum);
        sample.total = Vec3::splat(20.0);
        sample.passes[Pass::Caustic as usize] = Vec3::splat(12.0);
        sample.accumulate(&mut sum);
        let sums = SampleSums {
            width: 1,
            height: 1,
            pixels: vec![sum],
        };
        assert_eq!(sums.beauty::<RadiancePasses>(2.0).pixels, [Vec3::splat(15.0)]);
        let images = RadiancePasses::pass_images(&sums, 2.0, &[Pass::IndirectHigh, Pass::Caustic]);
        assert_eq!(images.len(), 2);
        assert_eq!(
            (images[0].pass, images[0].film.pixels[0]),
            (Pass::IndirectHigh, Vec3::splat(4.0))
        );
        assert_eq!(
            (images[1].pass, images[1].film.pixels[0]),
            (Pass::Caustic, Vec3::splat(7.0))
        );
        for p in Pass::ALL {
            assert!(channels(p).iter().all(|c| c.starts_with(p.name())), "{p:?}");
        }
    }
}
