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
from .measure import Candidate, Measurer, flip_evaluator
from .report import TuneError, TuneResult
from .search import TIE, Budget, Search

# the run's limits, each a keyword of tune() and a --flag of `wgpu-shade tune`
TUNE_SIZE = 128  # errors are measured with the longer side at most this (the reference's cost)
FRAMES = 5  # timed frames per candidate (after one warm-up); their median is its time
MAX_CANDIDATES = 60  # candidates measured at most; the search stops there and says so
FULL_RECHECK = 8  # candidates faster than the choice judged again at the full size
LIMITS = {"tune_size": (16, 16384), "frames": (1, 100), "max_candidates": (1, 10_000),
          "truth_subdivisions": (1, 8), "truth_bins": (4, 405), "truth_spp": (1, 4096)}
TRUTHS = ("reference", "physical")  # the float64 reference, or Mitsuba's path tracer
TRUTH_SPP = 64  # tune --truth physical: samples a pixel of the path-traced truth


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
         truth: str = "reference", truth_spp: int = TRUTH_SPP,
         renderer: Renderer | None = None,
         log: Callable[[str], None] | None = None) -> TuneResult:
    """The cheapest settings of ``scene`` within the error budget (``max_rmse`` / ``max_error``
    in 8-bit LSB, ``max_flip`` mean FLIP) against the float64 reference at the most faithful
    settings; with ``time_budget_ms`` the most accurate within that frame time (``clock``:
    ``cpu``, the process's CPU time a frame, ``wall``, or ``auto``: cpu on a CPU adapter such
    as lavapipe, wall on a GPU).  ``knobs``
    (default: every knob the scene has but tessellation, which changes what the scene shows:
    it is varied, and the truth tessellated finer, only when named) and ``fix`` say which
    vary.  Errors are measured with
    the longer side at ``tune_size`` and the choice is checked again at the full size (tuned
    again there if it fails).  ``truth = "physical"`` judges against Mitsuba 3's path tracer
    (``truth_spp`` samples a pixel) instead, and adds the cheapest steps toward it as knobs:
    shadow maps on every light (``shadows``) and the global ambient fitted to the truth
    (``ambient``).  Raises TuneError (its ``result`` has every candidate) when nothing meets
    the budget: it never returns a choice over it."""
    budget = Budget(max_rmse, max_error, max_flip, time_budget_ms)
    check_arguments(budget, tune_size=tune_size, frames=frames, max_candidates=max_candidates,
                    truth_subdivisions=truth_subdivisions, truth_bins=truth_bins,
                    truth_spp=truth_spp)
    if truth not in TRUTHS:
        raise ValueError(f"truth: one of {', '.join(TRUTHS)} (got {truth!r})")
    log = log or (lambda msg: print(msg, file=sys.stderr, flush=True))
    t0 = time.perf_counter()
    m = Measurer(scene, tune_size, frames, renderer, log, clock,
                 truth_spp if truth == "physical" else None)
    m.all_knobs = knob_defs.applicable(m.scene, m.transparent(), truth_subdivisions, truth_bins)
    if "tessellation" not in (knobs or []):  # the scene's own geometry, in the truth too
        m.all_knobs = [k for k in m.all_knobs if k.name != "tessellation"]
    if truth == "physical":
        _physical_knobs(m)
    m.knobs = knob_defs.select(m.all_knobs, knobs, fix)
    result = _search(m, budget, max_candidates)
    if result.chosen is not None and m.tune_size != m.full:
        result = _check_full(m, budget, max_candidates, result)
    result.truth = m.truth_name
    for size, noise in m.noise_lsb.items():
        result.notes.append(f"the truth's Monte Carlo noise at {size[0]}x{size[1]}: RMSE "
                            f"{noise:.2f} LSB (half the RMSE between its two seeds' images); "
                            f"a budget below it cannot be told from noise")
    result.reference_s, result.run_s = m.reference_s, time.perf_counter() - t0
    if result.chosen is None:
        raise TuneError(result.failure(), result)
    return result


def _physical_knobs(m: Measurer) -> None:
    """The steps toward the physical truth, as knobs: shadow maps (where the scene has
    lights), then the global ambient fitted in closed form to the truth with every other knob
    at its most faithful (shadows on)."""
    if m.scene.lights:
        m.all_knobs.append(knob_defs.shadows())
    faithful = {k.path: k.truth for k in m.all_knobs}
    fitted = m.fitted_ambient(faithful)
    own = tuple(float(x) for x in m.scene.light_model.ambient)
    m.log(f"ambient fitted to the truth: {fitted[:3]} (the scene's: {own[:3]})")
    m.all_knobs.append(knob_defs.ambient(own, fitted))


def _search(m: Measurer, budget: Budget, limit: int, prior: list | None = None) -> TuneResult:
    s = Search(m, budget, limit - len(prior or []))
    chosen = s.cheapest() if budget.time_budget_ms is None else s.most_accurate()
    r = TuneResult(m.data, budget, m.knobs, [*(prior or []), *s.tried], chosen, m.tune_size,
                   m.full, clock=m.clock)
    if s.stopped:
        r.notes.append(f"stopped at the candidate limit ({limit}, max_candidates)")
    return r


def _at(c: Candidate, e: dict) -> Candidate:
    """``c`` with the errors ``e`` (measured at another size)."""
    return Candidate(c.values, c.settings, ms=c.ms, max_lsb=e["max_lsb"], rmse_lsb=e["rmse_lsb"],
                     flip=e["flip"])


def _check_full(m: Measurer, budget: Budget, limit: int, r: TuneResult) -> TuneResult:
    """The choice at the full size; if it is over the budget there, tune at the full size.
    If it holds, the faster candidates the reduced size refused are judged at the full size
    too (GPU renders only: the full-size truth is rendered already): an edge's aliasing weighs
    more in a smaller image, so the reduced size refuses some that the full size accepts."""
    r.full_check = m.check_full(r.chosen)
    if budget.excess(_at(r.chosen, r.full_check)) <= 0:
        r.notes.append(f"tuned at {m.tune_size[0]}x{m.tune_size[1]}; the choice holds at the "
                       f"full size {m.full[0]}x{m.full[1]}")
        if budget.time_budget_ms is None:  # the reverse question wants accuracy, not speed
            _relax(m, budget, r)
        return r
    note = (f"the choice made at {m.tune_size[0]}x{m.tune_size[1]} ({r.chosen.label()}) has "
            f"RMSE {r.full_check['rmse_lsb']:.2f}, max {r.full_check['max_lsb']} at the full "
            f"size: over the budget, so tuned again at {m.full[0]}x{m.full[1]}")
    m.log(note)
    for c in r.candidates:
        c.stage = f"{c.stage} @{m.tune_size[0]}"
    m.tune_size, m.cache = m.full, {}
    again = _search(m, budget, limit, prior=r.candidates)
    again.notes.insert(0, note)
    return again


def _relax(m: Measurer, budget: Budget, r: TuneResult) -> None:
    """The fastest of the up to FULL_RECHECK candidates faster than the choice that meet the
    budget at the full size replaces it."""
    faster = sorted((c for c in r.candidates if c.ok and not c.within
                     and c.ms < r.chosen.ms * (1 - TIE)), key=lambda c: c.ms)
    for c in faster[:FULL_RECHECK]:
        e = m.check_full(c)
        if budget.fits(_at(c, e)):
            r.notes.append(f"{c.label()} ({c.ms:.2f} ms) was over the budget at "
                           f"{m.tune_size[0]}x{m.tune_size[1]} but is within at the full size "
                           f"(max {e['max_lsb']}, RMSE {e['rmse_lsb']:.2f}): chosen instead of "
                           f"{r.chosen.label()} ({r.chosen.ms:.2f} ms)")
            c.within, c.stage = True, c.stage + " + within at full size"
            r.chosen, r.full_check = c, e
            return
