#!/usr/bin/env python3
"""A Mitsuba 3 BSDF plugin, `height_correlated`: one of Mitsuba's own GGX
microfacet BSDFs (`roughconductor`, `roughdielectric`) with its masking term
swapped for the one glTF's Appendix B (and our renderer) uses.

Mitsuba's microfacet BSDFs use Smith's *separable* masking-shadowing,
G = G1(wi, m) · G1(wo, m) (`MicrofacetDistribution::G`); glTF asks for the
*height-correlated* form, G2 = 1 / (1 + Λ(wi) + Λ(wo)) (Heitz 2014, eq. 99).
With G1 = 1 / (1 + Λ),

    G2 / (G1(wi) G1(wo)) = 1 / (G1(wi) + G1(wo) − G1(wi) G1(wo)),

so this plugin evaluates and samples the nested BSDF exactly as Mitsuba does
(its D, its Fresnel, its visible-normal sampling, its refraction and 1/η²
radiance scaling) and multiplies the value and the sample weight by that
ratio, with G1 from Mitsuba's `smith_g1`; the pdf is the nested BSDF's. Only
the masking line is ours: everything else stays independent of our code.

The ratio needs the half vector the nested BSDF uses: normalize(wi + wo) for
reflection, normalize(wi + η′ wo) for refraction (η′ = `eta` entering from
the front, 1/`eta` from the back; `eta` = int_ior / ext_ior), turned to the
front side.

Usage (XML): <bsdf type="height_correlated"> <float name="alpha" .../>
<float name="eta" .../> (dielectrics only) <bsdf type="roughconductor" or
"roughdielectric" name="nested" ... distribution="ggx" alpha="same"/> </bsdf>.
Call `register()` after `mitsuba.set_variant`.
"""

import mitsuba as mi
import drjit as dr


class HeightCorrelated(mi.BSDF):
    """A GGX microfacet BSDF of Mitsuba with height-correlated masking."""

    def __init__(self, props):
        mi.BSDF.__init__(self, props)
        self.nested = props["nested"]
        self.alpha = props["alpha"]
        self.eta = props.get("eta", 1.0)
        self.distribution = mi.MicrofacetDistribution(mi.MicrofacetType.GGX, self.alpha, True)
        self.m_components = [self.nested.flags(i) for i in range(self.nested.component_count())]
        self.m_flags = self.nested.flags()

    def masking_ratio(self, wi, wo):
        """G2 / (G1(wi) G1(wo)) at the half vector of (wi, wo)."""
        cos_i, cos_o = mi.Frame3f.cos_theta(wi), mi.Frame3f.cos_theta(wo)
        reflect = cos_i * cos_o > 0
        eta_side = dr.select(cos_i > 0, self.eta, 1.0 / self.eta)
        m = dr.normalize(wi + wo * dr.select(reflect, 1.0, eta_side))
        m = dr.mulsign(m, mi.Frame3f.cos_theta(m))
        g1i = self.distribution.smith_g1(wi, m)
        g1o = self.distribution.smith_g1(wo, m)
        denom = g1i + g1o - g1i * g1o
        return dr.select(denom > 0, dr.rcp(denom), 0.0)

    def sample(self, ctx, si, sample1, sample2, active=True):
        bs, weight = self.nested.sample(ctx, si, sample1, sample2, active)
        return bs, weight * self.masking_ratio(si.wi, bs.wo)

    def eval(self, ctx, si, wo, active=True):
        return self.nested.eval(ctx, si, wo, active) * self.masking_ratio(si.wi, wo)

    def pdf(self, ctx, si, wo, active=True):
        return self.nested.pdf(ctx, si, wo, active)

    def eval_pdf(self, ctx, si, wo, active=True):
        value, pdf = self.nested.eval_pdf(ctx, si, wo, active)
        return value * self.masking_ratio(si.wi, wo), pdf

    def traverse(self, callback):
        self.nested.traverse(callback)

    def to_string(self):
        return f"HeightCorrelated[alpha={self.alpha}, eta={self.eta}, nested={self.nested}]"


def register():
    mi.register_bsdf("height_correlated", lambda props: HeightCorrelated(props))
