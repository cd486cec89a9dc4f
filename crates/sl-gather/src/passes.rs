//! The method's passes: the radiance of one camera sample of
//! [`FinalGather`](crate::FinalGather) taken apart by the estimator that
//! computed it, so a compositor can look at or rebalance each.
//!
//! - `direct`: light sampled at the first diffuse hit (`L x`), plus what the
//!   camera path meets before it — emission seen directly or through
//!   specular and glossy surfaces, the environment where it escapes, and
//!   the light samples taken at glossy vertices;
//! - `caustic`: the caustic map's estimate at the first diffuse hit
//!   (`L S+ x`);
//! - `indirect.low`: what the gather rays bring (`L … D S* x`): the
//!   low-energy map, and the high-energy photons gathered rather than
//!   sampled (near the gather point, or behind a specular bounce); in
//!   traditional photon mapping the whole global map;
//! - `indirect.high`: what the explicit rays bring from the high-energy
//!   voxels (paper eq. 3–5); 0 without the split.
//!
//! With the irradiance cache, a record holds the indirect irradiance low +
//! high and, beside it, its explicit rays' part; a lookup interpolates both
//! with the same weights and gives `indirect.high` the total's share that
//! the explicit part has, `indirect.low` the rest.
//!
//! The terms add up to the beauty value: [`RadiancePasses::total`] is the
//! sum the integrator has always formed, term by term in the order above
//! (f32), and each pass the sum of its own terms in the same order, so the
//! passes differ from the total only by float rounding (every term is ≥ 0:
//! at most `3·2⁻²⁴` of the total per sample, `2⁻²⁴` more for a cache
//! lookup's subtraction).

use glam::Vec3;

/// One of the method's passes (`[output] passes` spelling in a config).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
#[cfg_attr(feature = "serde", derive(serde::Deserialize))]
pub enum Pass {
    /// Light sampled at the first diffuse hit, emission and the environment
    /// seen along the camera path, and glossy vertices' light samples.
    #[cfg_attr(feature = "serde", serde(rename = "direct"))]
    Direct,
    /// The caustic map at the first diffuse hit.
    #[cfg_attr(feature = "serde", serde(rename = "caustic"))]
    Caustic,
    /// The gather rays' estimate: the low-energy map and the gathered
    /// high-energy photons (all of the global map without the split).
    #[cfg_attr(feature = "serde", serde(rename = "indirect.low"))]
    IndirectLow,
    /// The explicit rays' estimate from the high-energy voxels.
    #[cfg_attr(feature = "serde", serde(rename = "indirect.high"))]
    IndirectHigh,
}

impl Pass {
    /// Every pass, in the order the integrator adds them.
    pub const ALL: [Pass; 4] = [Pass::Direct, Pass::Caustic, Pass::IndirectLow, Pass::IndirectHigh];

    /// The pass's name (its config spelling and EXR layer name).
    pub fn name(self) -> &'static str {
        match self {
            Pass::Direct => "direct",
            Pass::Caustic => "caustic",
            Pass::IndirectLow => "indirect.low",
            Pass::IndirectHigh => "indirect.high",
        }
    }
}

/// The radiance of one camera sample, whole and by pass.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct RadiancePasses {
    /// The beauty value: every term added in the order the integrator met
    /// it.
    pub total: Vec3,
    /// Each pass's terms, indexed by [`Pass`] as in [`Pass::ALL`].
    pub passes: [Vec3; 4],
}

impl RadiancePasses {
    /// Adds `term` to the total and to `pass`.
    #[inline]
    pub(crate) fn add(&mut self, pass: Pass, term: Vec3) {
        self.total += term;
        self.passes[pass as usize] += term;
    }

    /// Adds the indirect term `term` of a cache lookup to the total, and
    /// its part `high ≤ term` (per channel) to `indirect.high`, the rest to
    /// `indirect.low`.
    #[inline]
    pub(crate) fn add_indirect(&mut self, term: Vec3, high: Vec3) {
        self.total += term;
        self.passes[Pass::IndirectLow as usize] += term - high;
        self.passes[Pass::IndirectHigh as usize] += high;
    }

    /// Pass `pass` of the sample.
    pub fn get(&self, pass: Pass) -> Vec3 {
        self.passes[pass as usize]
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_total_adds_every_term_in_order_and_each_pass_its_own() {
        let mut r = RadiancePasses::default();
        let terms = [
            (Pass::Direct, Vec3::new(0.1, 0.2, 0.3)),
            (Pass::Direct, Vec3::splat(1e-3)),
            (Pass::Caustic, Vec3::splat(2.0)),
            (Pass::IndirectLow, Vec3::splat(0.7)),
            (Pass::IndirectHigh, Vec3::splat(5.5)),
        ];
        let mut want = Vec3::ZERO;
        for (p, t) in terms {
            r.add(p, t);
            want += t;
        }
        assert_eq!(r.total, want, "the same f32 sum, bit for bit");
        assert_eq!(r.get(Pass::Direct), Vec3::new(0.1, 0.2, 0.3) + Vec3::splat(1e-3));
        assert_eq!(r.get(Pass::IndirectHigh), Vec3::splat(5.5));
        let mut c = RadiancePasses::default();
        c.add_indirect(Vec3::new(1.0, 2.0, 3.0), Vec3::new(0.25, 0.0, 3.0));
        assert_eq!(c.get(Pass::IndirectLow), Vec3::new(0.75, 2.0, 0.0));
        assert_eq!(c.get(Pass::IndirectHigh) + c.get(Pass::IndirectLow), c.total);
    }
}
