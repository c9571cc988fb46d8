"""The search: a sweep of each knob alone from the scene's own settings (which measures what
each knob's values cost), then from the cheapest setting of every knob a walk along the knobs,
cheapest knob first, each walked towards its more faithful values and left as soon as the
budget is met; then a pruning pass that lowers the most expensive knobs again while the budget
holds.  The time budget runs the same sweep, then climbs: each step takes the single-knob change
that lowers the error most and still fits the time."""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

from .knobs import Knob, own_value
from .measure import Candidate, Measurer

RUNOFF = 0.5  # within-budget candidates this share slower than the fastest are timed again
RUNOFF_SIZE = 4  # at most this many of them
TIE = 0.05  # times within this share of each other count as equal (then: the scene's own
# value on the floor; the more accurate of two choices)


@dataclass(frozen=True)
class Budget:
    """What a choice must meet: error limits against the truth (RMSE and max in 8-bit LSB,
    mean FLIP) and, for the reverse question, a frame time."""

    max_rmse: float | None = None
    max_error: float | None = None  # max LSB
    max_flip: float | None = None
    time_budget_ms: float | None = None

    def limits(self) -> dict[str, float]:
        return {k: v for k, v in (("rmse", self.max_rmse), ("max", self.max_error),
                                  ("flip", self.max_flip)) if v is not None}

    @property
    def metric(self) -> str:
        """The error the plot shows and the time budget minimises."""
        lim = self.limits()
        return "rmse" if "rmse" in lim or not lim else next(iter(lim))

    def excess(self, c: Candidate) -> float:
        """How far over its error limits ``c`` is (≤ 0: within), relative to each limit."""
        if not c.ok:
            return math.inf
        return max(((c.metric(k) - v) / max(v, 1e-6) for k, v in self.limits().items()),
                   default=-math.inf)

    def fits(self, c: Candidate) -> bool:
        if not c.ok or self.excess(c) > 0:
            return False
        return self.time_budget_ms is None or c.ms <= self.time_budget_ms

    def describe(self) -> str:
        names = {"rmse": "RMSE ≤ {} LSB", "max": "max error ≤ {} LSB", "flip": "mean FLIP ≤ {}"}
        parts = [names[k].format(f"{v:g}") for k, v in self.limits().items()]
        if self.time_budget_ms is not None:
            parts.append(f"frame time ≤ {self.time_budget_ms:g} ms")
        return ", ".join(parts)


class Search:
    """One search over ``m.knobs``; every candidate it measures is in ``tried``."""

    def __init__(self, m: Measurer, budget: Budget, limit: int) -> None:
        self.m, self.budget, self.limit = m, budget, limit
        self.tried: list[Candidate] = []
        self.stopped = False  # the candidate limit was reached
        self.sweep: dict[str, dict[Any, float]] = {}  # knob -> value -> ms, the others own
        self.usable: dict[str, list] = {}  # knob -> the values that render, least faithful first

    def attempt(self, values: dict[str, Any], stage: str, timed: bool = True
                ) -> Candidate | None:
        """Measure ``values`` (once); None once the candidate limit is reached."""
        key = tuple(values[k.name] for k in self.m.knobs)
        if key in self.m.cache:
            return self.m.cache[key]
        if len(self.tried) >= self.limit:
            self.stopped = True
            return None
        c = self.m.measure(values, stage, timed)
        self.tried.append(c)
        if timed:
            self.judge(c)
        return c

    def judge(self, c: Candidate) -> None:
        c.within = self.budget.fits(c)
        if c.ok:
            flip = "" if c.flip is None else f", FLIP {c.flip:.4f}"
            self.m.log(f"  [{c.stage}] {c.label()}: {c.ms:.2f} ms, max {c.max_lsb}, RMSE "
                       f"{c.rmse_lsb:.2f}{flip} -> {'within' if c.within else 'over'}")

    # -- the sweep: each knob alone ----------------------------------------------------------
    def run_sweep(self) -> dict[str, Any]:
        """Every value of every knob with the others at the scene's own, timed together
        (interleaved); returns the cheapest value of each knob (the floor)."""
        own = {k.name: own_value(self.m.scene, k) for k in self.m.knobs}
        cells = {(None, None): self.attempt(own, "scene's own", timed=False)}
        for k in self.m.knobs:
            for v in k.values:
                cells[k.name, v] = self.attempt({**own, k.name: v}, f"sweep {k.name}",
                                                timed=False)
        done = list({id(c): c for c in cells.values() if c is not None}.values())
        self.m.retime(done, self.m.frames)
        for c in done:
            self.judge(c)
        floor = {}
        for k in self.m.knobs:
            row = {v: cells[k.name, v].ms for v in k.values
                   if cells.get((k.name, v)) is not None and cells[k.name, v].ok}
            self.sweep[k.name] = row
            self.usable[k.name] = [v for v in k.values if v in row] or [own[k.name]]
            floor[k.name] = _cheapest(row, own[k.name])
        return floor

    def cost(self, k: Knob) -> float:
        """What turning the knob costs: the spread of its values' frame times in the sweep."""
        row = self.sweep.get(k.name, {})
        return max(row.values()) - min(row.values()) if len(row) > 1 else 0.0

    def more_faithful(self, k: Knob, current: Any) -> list:
        return [v for v in self.usable[k.name] if k.rank(v) > k.rank(current)]

    # -- within an error budget: the cheapest ------------------------------------------------
    def cheapest(self) -> Candidate | None:
        cur = self.run_sweep()
        c = self.attempt(cur, "floor")
        if c is None:
            return self.best_within()
        found = c.within
        for k in sorted(self.m.knobs, key=self.cost):  # cheapest knob first
            if found or self.stopped:
                break
            cur, c, found = self.walk(k, cur, c)
        if not found and not self.stopped:
            top = {k.name: self.usable[k.name][-1] for k in self.m.knobs}
            t = self.attempt(top, "most faithful")
            if t is not None and t.within:
                cur, c, found = top, t, True
        if found:  # the walk's choice, pruned, then put back where changing did not pay
            c = self.revert(self.prune(cur, c))
        else:  # no walk reached the budget; a sweep candidate may have
            c = self.best_within()
            if c is None:
                return None
        self.runoff(c)
        return self.best_within(prefer=c)

    def walk(self, k: Knob, cur: dict, c: Candidate) -> tuple[dict, Candidate, bool]:
        """Along knob ``k`` towards its more faithful values: stop at the first within the
        budget; otherwise keep the value that came closest."""
        best = c
        for v in self.more_faithful(k, cur[k.name]):
            t = self.attempt({**cur, k.name: v}, f"walk {k.name}")
            if t is None:
                break
            if t.within:
                return t.values, t, True
            if self.budget.excess(t) < self.budget.excess(best):
                best = t
        return best.values, best, False

    def prune(self, cur: dict, c: Candidate) -> Candidate:
        """Lower the most expensive knobs first to less faithful values or ones the sweep
        measured cheaper, keeping each change that stays within the budget and is faster."""
        changed = True
        while changed and not self.stopped:
            changed = False
            for k in sorted(self.m.knobs, key=self.cost, reverse=True):
                row = self.sweep[k.name]
                here = row.get(cur[k.name], math.inf)
                lower = [v for v in row if row[v] < here or k.rank(v) < k.rank(cur[k.name])]
                for v in sorted(lower, key=row.get):
                    t = self.attempt({**cur, k.name: v}, f"prune {k.name}")
                    if t is not None and t.within and t.ms < c.ms * (1 - TIE):
                        cur, c, changed = t.values, t, True
                        break
        return c

    def revert(self, c: Candidate) -> Candidate:
        """Put knobs back to the scene's own values where that stays within the budget and
        costs no more (within TIE): a choice changes only what pays."""
        own = {k.name: own_value(self.m.scene, k) for k in self.m.knobs}
        for k in self.m.knobs:
            if self.stopped or c.values[k.name] == own[k.name]:
                continue
            t = self.attempt({**c.values, k.name: own[k.name]}, f"revert {k.name}")
            if t is not None and t.within and t.ms <= c.ms * (1 + TIE):
                c = t
        return c

    def runoff(self, pick: Candidate) -> None:
        """Time ``pick`` and the fastest few within the budget again, interleaved, before
        choosing: their first frames were measured apart, under whatever else the machine
        ran."""
        ok = sorted((c for c in self.tried if c.within and c is not pick), key=lambda c: c.ms)
        close = [pick, *[c for c in ok if c.ms <= pick.ms * (1 + RUNOFF)][:RUNOFF_SIZE - 1]]
        if len(close) > 1:
            self.m.retime(close, 2 * self.m.frames)
            self.m.log("  [runoff] " + "; ".join(f"{c.label()}: {c.ms:.2f} ms" for c in close))
            for c in close:
                c.stage += " + runoff"
        for c in close:
            c.within = self.budget.fits(c)

    def best_within(self, prefer: Candidate | None = None) -> Candidate | None:
        """The fastest within the budget.  Times within TIE of each other count as equal:
        then ``prefer`` (the search's own pick), else the one changing fewest of the scene's
        own values, then the least faithful (cheaper by design), then the most accurate."""
        ok = [c for c in self.tried if c.within]
        if not ok:
            return None
        fastest = min(c.ms for c in ok)
        if prefer is not None and prefer.within and prefer.ms <= fastest * (1 + TIE):
            return prefer
        own = {k.name: own_value(self.m.scene, k) for k in self.m.knobs}
        return min((c for c in ok if c.ms <= fastest * (1 + TIE)),
                   key=lambda c: (sum(c.values[k] != v for k, v in own.items()),
                                  sum(k.rank(c.values[k.name]) for k in self.m.knobs),
                                  self.budget.excess(c)))

    # -- within a time budget: the most accurate ---------------------------------------------
    def most_accurate(self) -> Candidate | None:
        floor = self.run_sweep()
        c = self.attempt(floor, "floor")
        fast = [t for t in self.tried if t.within]
        if c is None or not c.within:
            if not fast:
                return None
            c = min(fast, key=lambda t: t.metric(self.budget.metric))
        while not self.stopped:
            better = self.climb(c)
            if better is None:
                break
            c = better
        ok = [t for t in self.tried if t.within]
        return min(ok, key=lambda t: (t.metric(self.budget.metric), t.ms)) if ok else None

    def climb(self, c: Candidate) -> Candidate | None:
        """The single-knob change from ``c`` that lowers the error most and fits; along each
        knob, values are tried until one is over the time."""
        options = []
        for k in self.m.knobs:
            for v in self.more_faithful(k, c.values[k.name]):
                t = self.attempt({**c.values, k.name: v}, f"climb {k.name}")
                if t is None or (t.ok and t.ms > self.budget.time_budget_ms):
                    break
                if t.within:
                    options.append(t)
        err = self.budget.metric
        best = min(options, key=lambda t: (t.metric(err), t.ms), default=None)
        return best if best is not None and best.metric(err) < c.metric(err) else None


def _cheapest(row: dict[Any, float], own: Any) -> Any:
    """The value of least time; the scene's own unless another is faster by more than TIE."""
    if not row:
        return own
    best = min(row, key=row.get)
    return own if own in row and row[own] <= row[best] * (1 + TIE) else best
