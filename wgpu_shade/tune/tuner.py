"""``tune(scene, max_rmse=1.0)``: the cheapest settings whose image stays within an error
budget of the truth (or, with ``time_budget_ms``, the most accurate within a frame time)."""

from __future__ import annotations

import math
import sys
import time
from collections.abc import Callable
from pathlib import Path

from ..api import Renderer
from ..scene import Scene
from . import knobs as knob_defs
from .measure import Measurer, flip_evaluator
from .report import TuneError, TuneResult
from .search import Budget, Search

# the run's limits, each a keyword of tune() and a --flag of `wgpu-shade tune`
TUNE_SIZE = 128  # errors are measured with the longer side at most this (the reference's cost)
FRAMES = 5  # timed frames per candidate (after one warm-up); their median is its time
MAX_CANDIDATES = 60  # candidates measured at most; the search stops there and says so
LIMITS = {"tune_size": (16, 16384), "frames": (1, 100), "max_candidates": (1, 10_000),
          "truth_subdivisions": (1, 8), "truth_bins": (4, 405)}


def check_arguments(budget: Budget, **limits: int) -> None:
    """A ValueError naming the argument and its allowed range."""
    for name, v in {"max_rmse": budget.max_rmse, "max_error": budget.max_error,
                    "max_flip": budget.max_flip, "time_budget_ms": budget.time_budget_ms}.items():
        if v is not None and not (isinstance(v, (int, float)) and math.isfinite(v) and v >= 0):
            raise ValueError(f"{name}: must be a number >= 0 (got {v!r})")
    if not budget.limits() and budget.time_budget_ms is None:
        raise ValueError("give a budget: max_rmse, max_error, max_flip or time_budget_ms")
    if budget.max_flip is not None and flip_evaluator is None:
        raise ValueError("max_flip needs flip-evaluator: pip install 'wgpu-shade[bench]'")
    for name, v in limits.items():
        lo, hi = LIMITS[name]
        if not isinstance(v, int) or not lo <= v <= hi:
            raise ValueError(f"{name}: must be an integer in {lo}..{hi} (got {v!r})")


def tune(scene: Scene | dict | str | Path, *, max_rmse: float | None = None,
         max_error: float | None = None, max_flip: float | None = None,
         time_budget_ms: float | None = None, knobs: list[str] | None = None,
         fix: list[str] | None = None, tune_size: int = TUNE_SIZE, frames: int = FRAMES,
         max_candidates: int = MAX_CANDIDATES,
         truth_subdivisions: int = knob_defs.TRUTH_SUBDIVISIONS,
         truth_bins: int = knob_defs.TRUTH_BINS, clock: str = "auto",
         renderer: Renderer | None = None,
         log: Callable[[str], None] | None = None) -> TuneResult:
    """The cheapest settings of ``scene`` within the error budget (``max_rmse`` / ``max_error``
    in 8-bit LSB, ``max_flip`` mean FLIP) against the float64 reference at the most faithful
    settings; with ``time_budget_ms`` the most accurate within that frame time (``clock``:
    ``cpu``, the process's CPU time a frame, ``wall``, or ``auto``: cpu on a CPU adapter such
    as lavapipe, wall on a GPU).  ``knobs``
    (default: every knob the scene has) and ``fix`` say which vary.  Errors are measured with
    the longer side at ``tune_size`` and the choice is checked again at the full size (tuned
    again there if it fails).  Raises TuneError (its ``result`` has every candidate) when
    nothing meets the budget: it never returns a choice over it."""
    budget = Budget(max_rmse, max_error, max_flip, time_budget_ms)
    check_arguments(budget, tune_size=tune_size, frames=frames, max_candidates=max_candidates,
                    truth_subdivisions=truth_subdivisions, truth_bins=truth_bins)
    log = log or (lambda msg: print(msg, file=sys.stderr, flush=True))
    t0 = time.perf_counter()
    m = Measurer(scene, tune_size, frames, renderer, log, clock)
    m.all_knobs = knob_defs.applicable(m.scene, m.transparent(), truth_subdivisions, truth_bins)
    m.knobs = knob_defs.select(m.all_knobs, knobs, fix)
    result = _search(m, budget, max_candidates)
    if result.chosen is not None and m.tune_size != m.full:
        result = _check_full(m, budget, max_candidates, result)
    result.reference_s, result.run_s = m.reference_s, time.perf_counter() - t0
    if result.chosen is None:
        raise TuneError(result.failure(), result)
    return result


def _search(m: Measurer, budget: Budget, limit: int, prior: list | None = None) -> TuneResult:
    s = Search(m, budget, limit - len(prior or []))
    chosen = s.cheapest() if budget.time_budget_ms is None else s.most_accurate()
    r = TuneResult(m.data, budget, m.knobs, [*(prior or []), *s.tried], chosen, m.tune_size,
                   m.full, clock=m.clock)
    if s.stopped:
        r.notes.append(f"stopped at the candidate limit ({limit}, max_candidates)")
    return r


def _check_full(m: Measurer, budget: Budget, limit: int, r: TuneResult) -> TuneResult:
    """The choice at the full size; if it is over the budget there, tune at the full size."""
    r.full_check = m.check_full(r.chosen)
    checked = type(r.chosen)(r.chosen.values, r.chosen.settings, ms=r.chosen.ms,
                             max_lsb=r.full_check["max_lsb"], rmse_lsb=r.full_check["rmse_lsb"],
                             flip=r.full_check["flip"])
    if budget.excess(checked) <= 0:
        r.notes.append(f"tuned at {m.tune_size[0]}x{m.tune_size[1]}; the choice holds at the "
                       f"full size {m.full[0]}x{m.full[1]}")
        return r
    note = (f"the choice made at {m.tune_size[0]}x{m.tune_size[1]} ({r.chosen.label()}) has "
            f"RMSE {checked.rmse_lsb:.2f}, max {checked.max_lsb} at the full size: over the "
            f"budget, so tuned again at {m.full[0]}x{m.full[1]}")
    m.log(note)
    for c in r.candidates:
        c.stage = f"{c.stage} @{m.tune_size[0]}"
    m.tune_size, m.cache = m.full, {}
    again = _search(m, budget, limit, prior=r.candidates)
    again.notes.insert(0, note)
    return again
