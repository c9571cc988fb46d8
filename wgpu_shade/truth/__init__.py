"""The physical reference (issue 29): the same scene rendered by Mitsuba 3, a physically based
renderer, to measure how far the classic model is from light transport.  ``convert`` turns a
prepared scene into a Mitsuba scene, stating every rule it applies to what has no physical
meaning (ambient terms, GL attenuation, fog); ``render`` runs it (``direct``: shadows and the
BRDF; ``path``: global illumination) at a sample budget, with the Monte Carlo noise measured by
a second seed.  Needs the ``truth`` extra (``pip install mitsuba``); its scalar variants run
anywhere.  The front ends reach it through ``api.render_truth``."""

from .convert import Conversion, StrictError, to_mitsuba
from .render import TruthImage, render_truth

__all__ = ["Conversion", "StrictError", "TruthImage", "render_truth", "to_mitsuba"]
