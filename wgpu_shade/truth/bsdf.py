"""The classic model's lobes as a Mitsuba BSDF (Mitsuba 3 has no Phong BSDF), energy-normalised:

- Lambert: k_d / π;
- Phong (R·V)^n: k_s · (n + 2) / 2π · max(R·V, 0)^n, R the mirror direction of the view
  (the modified Phong BRDF; (n + 2)/2π makes its albedo at normal incidence at most 1);
- Blinn (N·H)^n: k_s · c(n) · max(N·H, 0)^n with the exact factor of the Blinn–Phong lobe,
  c(n) = (n + 2)(n + 4) / (8π (2^(−n/2) + n)), whose albedo at normal incidence is 1 for
  k_s = 1 (the (n + 8)/8π often quoted is its large-n approximation).

It is a Python BSDF: on the scalar variants each evaluation is one Python call, so sample
budgets are kept small (the truth's spp).  Sampling is cosine-weighted (exact, if slow to
converge for a sharp lobe under ``path``); point and directional lights are sampled by the
integrator, which then only evaluates."""

from __future__ import annotations

import math

NAME = "wgpu_shade_classic"


def blinn_factor(n: float) -> float:
    return (n + 2) * (n + 4) / (8 * math.pi * (2 ** (-n / 2) + n))


def phong_factor(n: float) -> float:
    return (n + 2) / (2 * math.pi)


def register() -> None:
    """Registers the BSDF for the variant in use (call after mitsuba.set_variant)."""
    import drjit as dr
    import mitsuba as mi

    class Classic(mi.BSDF):
        def __init__(self, props: mi.Properties) -> None:
            mi.BSDF.__init__(self, props)
            self.kd = mi.Color3f(*[props.get(f"kd_{c}", 0.0) for c in "rgb"])
            self.ks = mi.Color3f(*[props.get(f"ks_{c}", 0.0) for c in "rgb"])
            self.n = float(props.get("n", 0.0))
            self.blinn = bool(props.get("blinn", True))
            self.norm = blinn_factor(self.n) if self.blinn else phong_factor(self.n)
            flags = (mi.BSDFFlags.DiffuseReflection | mi.BSDFFlags.GlossyReflection
                     | mi.BSDFFlags.FrontSide)
            self.m_components = [flags]
            self.m_flags = flags

        def _f(self, wi, wo):
            if self.blinn:
                lobe = dr.maximum(dr.normalize(wi + wo).z, 0.0)
            else:
                lobe = dr.maximum(dr.dot(mi.Vector3f(-wi.x, -wi.y, wi.z), wo), 0.0)
            return self.kd / math.pi + self.ks * self.norm * dr.power(lobe, self.n)

        def eval(self, ctx, si, wo, active=True):
            ok = (mi.Frame3f.cos_theta(si.wi) > 0) & (mi.Frame3f.cos_theta(wo) > 0)
            return dr.select(ok, self._f(si.wi, wo) * mi.Frame3f.cos_theta(wo), 0.0)

        def pdf(self, ctx, si, wo, active=True):
            ok = mi.Frame3f.cos_theta(si.wi) > 0
            return dr.select(ok, mi.warp.square_to_cosine_hemisphere_pdf(wo), 0.0)

        def eval_pdf(self, ctx, si, wo, active=True):
            return self.eval(ctx, si, wo, active), self.pdf(ctx, si, wo, active)

        def sample(self, ctx, si, sample1, sample2, active=True):
            wo = mi.warp.square_to_cosine_hemisphere(sample2)
            bs = mi.BSDFSample3f()
            bs.wo, bs.eta = wo, 1.0
            bs.pdf = mi.warp.square_to_cosine_hemisphere_pdf(wo)
            bs.sampled_type = mi.UInt32(+mi.BSDFFlags.GlossyReflection)
            bs.sampled_component = 0
            ok = (mi.Frame3f.cos_theta(si.wi) > 0) & (bs.pdf > 0)
            value = dr.select(ok, self._f(si.wi, wo) * mi.Frame3f.cos_theta(wo) / bs.pdf, 0.0)
            return bs, value

        def to_string(self) -> str:
            return f"Classic[n={self.n}, blinn={self.blinn}]"

    mi.register_bsdf(NAME, lambda props: Classic(props))
