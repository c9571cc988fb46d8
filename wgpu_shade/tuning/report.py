"""What a tuning run hands back: the choice (dotted scene paths -> values), every candidate
tried, the check at the full size; as a table, a JSON summary (for a batch manifest) and the
message of a budget nothing meets."""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any

from ..scene import Scene
from .knobs import Knob, apply_settings, apply_to_dict
from .measure import Candidate
from .search import Budget


@dataclass
class TuneResult:
    source: dict  # the scene as given (a dict, base_dir written in)
    budget: Budget
    knobs: list[Knob]  # the varied knobs
    candidates: list[Candidate]
    chosen: Candidate | None
    tune_size: tuple[int, int]
    full_size: tuple[int, int]
    full_check: dict | None = None  # the choice's errors at the full size (when tuned smaller)
    clock: str = "wall"  # which median time ``ms`` is: cpu or wall
    reference_s: float = 0.0
    run_s: float = 0.0
    notes: list[str] = field(default_factory=list)
    truth: str = "the float64 reference at the most faithful settings"  # what errors are against

    @property
    def settings(self) -> dict[str, Any]:
        """The choice: dotted scene path -> value (empty when nothing fits)."""
        return dict(self.chosen.settings) if self.chosen is not None else {}

    def apply(self, scene: Scene | dict | str | None = None) -> Scene:
        """``scene`` (default: the tuned one) with the choice applied."""
        return apply_settings(self.source if scene is None else scene, self.settings)

    def scene_dict(self) -> dict:
        """The tuned scene as JSON-able data (what ``-o tuned.json`` writes)."""
        return apply_to_dict(self.source, self.settings)

    def summary(self) -> dict[str, Any]:
        """A JSON-able record of the run (for a manifest)."""
        c = self.chosen
        return {
            "budget": self.budget.describe(),
            "settings": self.settings,
            "clock": self.clock,
            "chosen": None if c is None else {
                "ms": round(c.ms, 3), "ms_min_median_max": [round(t, 3) for t in c.spread()],
                "wall_ms": round(c.wall_ms, 3), "cpu_ms": round(c.cpu_ms, 3),
                "max_lsb": c.max_lsb, "rmse_lsb": round(c.rmse_lsb, 4), "flip": c.flip},
            "tuned_at": list(self.tune_size), "full_size": list(self.full_size),
            "full_size_check": self.full_check,
            "candidates": len(self.candidates),
            "reference_s": round(self.reference_s, 2), "run_s": round(self.run_s, 2),
            "truth": self.truth, "notes": self.notes,
        }

    def table(self) -> str:
        """Markdown: every candidate, in the order tried; the chosen one in bold."""
        flip = any(c.flip is not None for c in self.candidates)
        other = "wall" if self.clock == "cpu" else "cpu"
        head = ["#", *[k.name for k in self.knobs], f"{self.clock} ms",
                f"{self.clock} ms min–max", f"{other} ms", "max",
                "RMSE", *(["FLIP"] * flip), "budget", "step"]
        right = ("#", "max", "RMSE", "FLIP", f"{self.clock} ms", f"{other} ms")
        out = ["| " + " | ".join(head) + " |",
               "|" + "|".join("---:" if h in right else "---" for h in head) + "|"]
        for i, c in enumerate(self.candidates, 1):
            out.append("| " + " | ".join(_row(i, c, self.knobs, flip, c is self.chosen)) + " |")
        return "\n".join(out)

    def text(self) -> str:
        """The report a person reads: the choice, where it was checked, the table."""
        w, h = self.tune_size
        fw, fh = self.full_size
        lines = [f"budget: {self.budget.describe()}",
                 f"knobs varied: {', '.join(k.name for k in self.knobs)}",
                 f"errors against {self.truth}, measured at {w}x{h}; times at {fw}x{fh} "
                 f"(the median of each candidate's timed frames; the search compares "
                 f"{self.clock} time)"]
        if self.chosen is not None:
            lines.append(f"chosen: {_choice(self.settings)} ({self.chosen.ms:.2f} ms, max "
                         f"{self.chosen.max_lsb}, RMSE {self.chosen.rmse_lsb:.2f}"
                         + ("" if self.chosen.flip is None else f", FLIP {self.chosen.flip:.4f}")
                         + ")")
        if self.full_check is not None:
            fc = self.full_check
            lines.append(f"checked at the full size {fw}x{fh}: max {fc['max_lsb']}, RMSE "
                         f"{fc['rmse_lsb']:.2f}" + ("" if fc.get("flip") is None else
                                                    f", FLIP {fc['flip']:.4f}"))
        lines += self.notes
        lines += [f"{len(self.candidates)} candidates, {self.reference_s:.1f} s of reference, "
                  f"{self.run_s:.1f} s in all", "", self.table()]
        return "\n".join(lines)

    def failure(self) -> str:
        """Why nothing was chosen, with the best reached."""
        ok = [c for c in self.candidates if c.ok]
        if self.budget.time_budget_ms is not None:
            fast = min(ok, key=lambda c: c.ms, default=None)
            if fast is None or fast.ms > self.budget.time_budget_ms:
                return (f"no candidate fits the time budget of {self.budget.time_budget_ms:g} ms"
                        + ("" if fast is None else f": the fastest, {fast.label()}, takes "
                           f"{fast.ms:.2f} ms"))
        best = min(ok, key=self.budget.excess, default=None)
        if best is None:
            return "no candidate could be rendered"
        flip = "" if best.flip is None else f", FLIP {best.flip:.4f}"
        return (f"no candidate meets the budget ({self.budget.describe()}): the best error "
                f"reached is max {best.max_lsb}, RMSE {best.rmse_lsb:.2f} LSB{flip} "
                f"({best.label()}, {best.ms:.2f} ms), over {len(self.candidates)} candidates")


class TuneError(Exception):
    """Nothing tried meets the budget; ``result`` holds every candidate measured."""

    def __init__(self, message: str, result: TuneResult) -> None:
        super().__init__(message)
        self.result = result


def _choice(settings: dict[str, Any]) -> str:
    return ", ".join(f"{k} = {v}" for k, v in settings.items()) or "(the scene as it is)"


def _row(i: int, c: Candidate, knobs: list[Knob], flip: bool, chosen: bool) -> list[str]:
    vals = [str(c.values[k.name]) for k in knobs]
    if not c.ok:
        return [str(i), *vals, "—", "—", "—", "—", "—", *(["—"] * flip),
                f"cannot render: {c.error}", c.stage]
    other = c.wall_ms if c.ms == c.cpu_ms else c.cpu_ms
    lo, _, hi = c.spread()
    cells = [f"{c.ms:.2f}", f"{lo:.2f}–{hi:.2f}", f"{other:.2f}", str(c.max_lsb),
             f"{c.rmse_lsb:.2f}"]
    if flip:
        cells.append("—" if c.flip is None or math.isnan(c.flip) else f"{c.flip:.4f}")
    verdict = "**chosen**" if chosen else ("within" if c.within else "over")
    if chosen:
        vals = [f"**{v}**" for v in vals]
    return [str(i), *vals, *cells, verdict, c.stage]
