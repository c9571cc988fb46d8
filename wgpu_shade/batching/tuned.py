"""``wgpu-shade batch ... --tune max-rmse=1 [--tune-sample K]``: the tuner's choice, made on the
first K valid scenes of the batch (each path at the most faithful value any of them chose), then
applied to every scene.  The choice goes into each manifest row (``tuned``) and its recipe, so a
rerun with another budget renders again, and the tuner's run into ``OUT_DIR/tune.json``."""

from __future__ import annotations

import json
import sys
from pathlib import Path
from typing import Any

from ..api import Renderer
from ..scene import Scene, SceneError
from ..tuning import TuneError, apply_settings, most_demanding, parse_budget, tune
from .inputs import UsageError
from .manifest import write_atomic
from .run import BatchPlan

MAX_TUNE_SAMPLE = 16  # scenes the tuner may measure for one batch (each takes tens of seconds)


class TunedSettings:
    """A batch transform: the tuner's settings applied to a scene; ``key`` enters each row's
    recipe, so resume renders again when the choice changes."""

    def __init__(self, settings: dict[str, Any]):
        self.settings = dict(settings)
        self.key = json.dumps(self.settings, sort_keys=True, default=str)

    def __call__(self, scene: Scene) -> Scene:
        return apply_settings(scene, self.settings)


def tune_plan(plan: BatchPlan, budget: str | dict[str, Any], sample: int, out_dir: Path,
              quiet: bool = False) -> TunedSettings:
    """Tunes on the first ``sample`` scenes of ``plan`` that validate; sets ``plan.transform``
    and ``plan.tuned``; writes ``out_dir/tune.json``.  ``budget``: ``"max-rmse=1"`` (the
    CLI's) or :func:`wgpu_shade.tune`'s keywords.  UsageError for a bad budget or sample,
    TuneError when a sampled scene cannot meet the budget (nothing is rendered)."""
    budget_text = budget if isinstance(budget, str) else json.dumps(budget, sort_keys=True)
    try:
        kwargs = parse_budget(budget) if isinstance(budget, str) else dict(budget)
    except ValueError as e:
        raise UsageError(str(e)) from None
    if not 1 <= sample <= MAX_TUNE_SAMPLE:
        raise UsageError(f"--tune-sample {sample}: allowed range 1..{MAX_TUNE_SAMPLE}")
    scenes = []
    for item in plan.items:
        try:
            scenes.append((item.name, plan.scene(item)))
        except SceneError:
            continue  # it becomes an error row when the batch runs
        if len(scenes) == sample:
            break
    if not scenes:
        raise UsageError("--tune: no valid scene to tune on")
    names = [name for name, _ in scenes]
    earlier = _earlier_choice(out_dir / "tune.json", budget_text, names)
    if earlier is not None:  # a resumed batch keeps its choice (timings would vary it)
        return _use(plan, earlier, budget_text, names)
    log = (lambda msg: None) if quiet else (lambda msg: print(msg, file=sys.stderr, flush=True))
    renderer = Renderer()
    results = [(name, tune(scene, **kwargs, renderer=renderer, log=log)) for name, scene in scenes]
    choice = most_demanding([r.settings for _, r in results])
    out_dir.mkdir(parents=True, exist_ok=True)
    report = {"settings": choice, "budget": budget_text, "sampled": names,
              "scenes": {name: r.summary() for name, r in results}}
    write_atomic(out_dir / "tune.json", json.dumps(report, indent=1, default=str).encode())
    return _use(plan, choice, budget_text, names)


def _use(plan: BatchPlan, choice: dict[str, Any], budget_text: str,
         names: list[str]) -> TunedSettings:
    transform = TunedSettings(choice)
    plan.transform = transform
    plan.tuned = {"settings": choice, "budget": budget_text, "sampled": names}
    return transform


def _earlier_choice(path: Path, budget_text: str, names: list[str]) -> dict[str, Any] | None:
    """The settings an earlier run of this batch chose, if it tuned on the same budget and
    scenes."""
    try:
        report = json.loads(path.read_text())
    except (OSError, ValueError):
        return None
    if report.get("budget") == budget_text and report.get("sampled") == names:
        return report.get("settings")
    return None


__all__ = ["MAX_TUNE_SAMPLE", "TuneError", "TunedSettings", "tune_plan"]
