"""The tuner: the cheapest settings of a scene whose image stays within an error budget of the
float64 reference at the most faithful settings (``wgpu-shade tune``).  It varies approximations
only (shading, msaa, tessellation, precision, transparency, spectral bins, interpolation; see
knobs.py), measured on the scene itself (measure.py), searched with pruning (search.py).

    import wgpu_shade
    result = wgpu_shade.tune("scene.json", max_rmse=1.0)
    result.settings          # {"render.shading": "gouraud", "render.msaa": 4, ...}
    scene = result.apply()   # or wgpu_shade.tuning.apply_settings(other, result.settings)
"""

from __future__ import annotations

from .knobs import KNOB_NAMES, Knob, apply_settings, apply_to_dict, most_demanding
from .measure import Candidate
from .report import TuneError, TuneResult
from .search import Budget
from .tuner import FRAMES, MAX_CANDIDATES, TUNE_SIZE, tune

BUDGET_KEYS = {"max-rmse": "max_rmse", "max-error": "max_error", "max-flip": "max_flip",
               "time-budget-ms": "time_budget_ms"}


def parse_budget(text: str) -> dict[str, float]:
    """``"max-rmse=1,max-error=8"`` (a batch's ``--tune``) as keywords of :func:`tune`; a
    ValueError names what is wrong."""
    out = {}
    for part in filter(None, (p.strip() for p in text.split(","))):
        key, eq, value = part.partition("=")
        if not eq or key.strip() not in BUDGET_KEYS:
            raise ValueError(f"--tune: expected NAME=VALUE with NAME one of "
                             f"{', '.join(BUDGET_KEYS)} (got {part!r})")
        try:
            out[BUDGET_KEYS[key.strip()]] = float(value)
        except ValueError:
            raise ValueError(f"--tune: {key.strip()} must be a number (got {value!r})") from None
    if not out:
        raise ValueError("--tune: give a budget, e.g. max-rmse=1")
    return out


__all__ = ["FRAMES", "KNOB_NAMES", "MAX_CANDIDATES", "TUNE_SIZE", "Budget", "Candidate", "Knob",
           "TuneError", "TuneResult", "apply_settings", "apply_to_dict", "most_demanding",
           "parse_budget", "tune"]
