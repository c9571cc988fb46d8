"""The driver: expand the inputs and the sweep, skip what an earlier run finished (manifest row
ok, file still matching its hash, same recipe), validate each scene here (a bad one is an error
row), feed the rest to an executor, and write each result atomically with its manifest row."""

from __future__ import annotations

import hashlib
import json
import sys
import time
from collections.abc import Callable, Iterator, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from ..encode import FORMATS, needs
from ..scene import Scene, SceneError
from .executor import Executor, Limits, Outcome
from .inputs import Source, UsageError, expand
from .manifest import Manifest, remove_temporaries, sha256_file, write_atomic
from .orbit import frame_name, orbit_camera, write_animations
from .sheet import write_index
from .sweep import MAX_ITEMS, Item, items, parse_sets
from .work import Task


@dataclass
class Summary:
    """What a batch did: its items' manifest rows (in order), and counts."""

    out_dir: Path
    rows: list[dict[str, Any]]
    rendered: int = 0  # ok rows written by this run
    skipped: int = 0  # ok rows an earlier run left, file and hash checked
    failed: int = 0
    seconds: float = 0.0
    max_in_flight: int = 0
    max_in_flight_bytes: int = 0  # the most the items in flight held at once (work.task_bytes)
    replaced: int = 0
    index: Path | None = None  # OUT_DIR/index.html, the contact sheet

    @property
    def ok(self) -> int:
        return self.rendered + self.skipped

    @property
    def exit_code(self) -> int:
        return 0 if self.failed == 0 else 1

    @property
    def manifest(self) -> Path:
        return self.out_dir / "manifest.jsonl"


@dataclass
class BatchPlan:
    """A batch before it runs: its items, the settings applied to every scene, its format."""

    items: list[Item]
    fmt: str
    overrides: dict[str, Any] = field(default_factory=dict)
    transform: Callable[[Scene], Scene] | None = None
    tuned: dict[str, Any] | None = None  # batch --tune: the choice, recorded in every row
    swept: list[str] = field(default_factory=list)  # the --set paths of more than one value

    @property
    def suffix(self) -> str:
        return FORMATS[self.fmt].suffix

    def recipe(self, item: Item) -> str:
        """What the output depends on: the scene text, its values, the overrides, the format
        (and a transform's ``key``); a row whose recipe differs is rendered again."""
        spec = json.dumps([item.source.digest, item.values, self.overrides, self.fmt,
                           getattr(self.transform, "key", None), item.azimuth],
                          sort_keys=True, default=str)
        return hashlib.sha256(spec.encode()).hexdigest()[:16]

    def scene(self, item: Item) -> Scene:
        """The item's validated scene (SceneError naming the field otherwise)."""
        src: Source = item.source
        try:
            data = json.loads(src.text)
        except json.JSONDecodeError as e:
            raise SceneError(f"scene is not valid JSON: {e}") from None
        if not isinstance(data, dict):
            raise SceneError("a scene must be a JSON object")
        scene = Scene.parse(data, src.base_dir)
        needed = {f"render.{what}": True for what in needs(self.fmt)}  # e.g. exr: the float colour
        changes = {**needed, **self.overrides, **item.values}
        if changes:
            scene = scene.update(changes)
        scene = self.transform(scene) if self.transform else scene
        return scene if item.azimuth is None else orbit_camera(scene, item.azimuth)


def plan_batch(inputs: Sequence[str | Path], sets: Sequence[str] = (),
               overrides: dict[str, Any] | None = None, fmt: str = "png",
               transform: Callable[[Scene], Scene] | None = None, orbit: int = 0) -> BatchPlan:
    """The batch's items: every input at every sweep point (and, with ``orbit`` N, from N
    camera azimuths, orbit.py)."""
    if fmt not in FORMATS:
        raise UsageError(f"--format {fmt!r}: use one of {', '.join(FORMATS)}")
    parsed = parse_sets(sets)
    single = {p: v[0] for p, v in parsed if len(v) == 1}  # one value: a setting, not a sweep
    sweep = [(p, v) for p, v in parsed if len(v) > 1]
    its = items(expand(inputs), sweep)
    if single:
        its = [Item(i.source, {**i.values, **single}, i.name) for i in its]
    if orbit < 0 or len(its) * orbit > MAX_ITEMS:
        raise UsageError(f"--orbit {orbit}: 0 (none) up to {MAX_ITEMS // max(len(its), 1)} "
                         "frames a scene")
    if orbit:
        its = [Item(i.source, i.values, frame_name(i.name, k), 360.0 * k / orbit)
               for i in its for k in range(orbit)]
    return BatchPlan(its, fmt, dict(overrides or {}), transform, swept=[p for p, _ in sweep])


class ProgressLines:
    """Progress for a log (stderr not a terminal): a plain line at every tenth of the batch
    (by count, not time: the same lines on every run), and at the end."""

    def __init__(self, total: int) -> None:
        self.total, self.done, self.t0 = total, 0, time.perf_counter()
        self.every = max(1, total // 10)

    def update(self, n: int = 1) -> None:
        self.done += n
        if self.done % self.every == 0 or self.done == self.total:
            print(f"batch: {self.done}/{self.total} images, "
                  f"{time.perf_counter() - self.t0:.1f} s", file=sys.stderr, flush=True)

    def close(self) -> None:
        pass


def progress_bar(total: int) -> Any:
    """tqdm's bar on a terminal, plain lines elsewhere (a CI log)."""
    if not sys.stderr.isatty():
        return ProgressLines(total)
    from tqdm import tqdm

    return tqdm(total=total, unit="img", file=sys.stderr, desc="batch", dynamic_ncols=True)


def _row(plan: BatchPlan, item: Item, **kw: Any) -> dict[str, Any]:
    return {"name": item.name, "input": item.source.label, "values": item.values,
            "output": item.name + plan.suffix, "format": plan.fmt, "status": "ok", "error": None,
            "sha256": None, "bytes": None, "ms": None, "variant": None, "worker": None,
            "attempts": 0, "recipe": plan.recipe(item),
            **({"tuned": plan.tuned} if plan.tuned else {}), **kw}


def _finished(row: dict | None, plan: BatchPlan, item: Item, out_dir: Path) -> bool:
    return (row is not None and row.get("status") == "ok"
            and row.get("output") == item.name + plan.suffix
            and row.get("recipe") == plan.recipe(item)
            and sha256_file(out_dir / row["output"]) == row.get("sha256"))


class _Driver:
    def __init__(self, plan: BatchPlan, out_dir: Path, limits: Limits, progress: bool):
        self.plan, self.out_dir, self.limits = plan, out_dir, limits
        self.manifest = Manifest(out_dir)
        self.rows: dict[int, dict[str, Any]] = {}
        self.summary = Summary(out_dir, [])
        self.progress = progress
        self.bar: Any = None

    def todo(self) -> list[int]:
        done = self.manifest.load()
        keys = []
        for k, item in enumerate(self.plan.items):
            row = done.get(item.name)
            if _finished(row, self.plan, item, self.out_dir):
                self.rows[k] = row
                self.summary.skipped += 1
            else:
                keys.append(k)
        return keys

    def tasks(self, keys: list[int]) -> Iterator[Task]:
        """The valid scenes' tasks; an invalid scene's error row is written on the way."""
        for k in keys:
            item = self.plan.items[k]
            try:
                scene = self.plan.scene(item)
            except SceneError as e:
                self.record(k, _row(self.plan, item, status="error", error=str(e),
                                    output=None))
                continue
            yield Task(k, scene, self.plan.fmt, self.limits.item_timeout_s)

    def record(self, k: int, row: dict[str, Any]) -> None:
        self.rows[k] = row
        self.manifest.append(row)
        if row["status"] == "ok":
            self.summary.rendered += 1
        else:
            self.summary.failed += 1
        if self.bar is not None:
            self.bar.update(1)

    def finish(self, o: Outcome) -> None:
        item, r = self.plan.items[o.task.key], o.result
        common = {"ms": round(r.ms, 3), "variant": r.variant, "worker": r.worker,
                  "attempts": o.attempts}
        if r.data is None:
            self.record(o.task.key, _row(self.plan, item, status="error", error=r.error,
                                         output=None, **common))
            return
        write_atomic(self.out_dir / (item.name + self.plan.suffix), r.data)
        self.record(o.task.key, _row(self.plan, item, sha256=hashlib.sha256(r.data).hexdigest(),
                                     bytes=len(r.data), **common))

    def run(self, executor: Executor) -> Summary:
        t0 = time.perf_counter()
        self.out_dir.mkdir(parents=True, exist_ok=True)
        remove_temporaries(self.out_dir)
        keys = self.todo()
        if self.progress and keys:
            self.bar = progress_bar(len(keys))
        try:
            if keys:
                for outcome in executor.run(self.tasks(keys)):
                    self.finish(outcome)
        finally:
            if self.bar is not None:
                self.bar.close()
            self.manifest.compact([i.name for i in self.plan.items])
        s = self.summary
        s.rows = [self.rows[k] for k in sorted(self.rows)]
        s.index = write_index(self.out_dir, s.rows, self.plan.swept,
                              write_animations(self.out_dir, s.rows))
        s.seconds = time.perf_counter() - t0
        s.max_in_flight = executor.max_seen_in_flight
        s.max_in_flight_bytes = getattr(executor, "max_seen_in_flight_bytes", 0)
        s.replaced = getattr(executor, "replaced", 0)
        return s
