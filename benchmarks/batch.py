"""Batch rendering: images/s of a 48-scene sweep at 256², and what the driver costs an item.

    PYTHONPATH=. .venv/bin/python benchmarks/batch.py [--rounds 3] [--out docs/benchmarks]

The sweep: one scene (a sphere on a floor, 4 lights, 256 x 256) under ``--set
materials.m.shininess=3,10,40,160 --set render.shading=flat,gouraud,phong --set
lights.0.diffuse=...`` (4 colours): 48 PNGs.  Cases, each a whole batch into a fresh folder:

* *loop*: ``Scene.set`` + ``Renderer.render`` + encode + write in this process, one warm
  Renderer (what a user's own loop does; no manifest, no workers);
* *local 0*: ``wgpu_shade.batch(workers=0)``: the driver and one warm Renderer in this process
  (the driver's own cost: validation, hashing, atomic writes, manifest rows);
* *local 1*, *local 2*: spawned workers (their start, a new device each, included);
* *ray 1x1*: one Ray actor, one item in flight (Ray's round trip per item, exposed);
* *ray 2*: two Ray actors, two items in flight each (the Ray cluster is started once, before;
  the actors, a new device each, are started by every batch).

Cases alternate within each round, so the other load on the machine hits all alike.  Per case:
the median wall time of the batch; *steady* images/s from the first to the last image (the
start of workers and devices and the first pipeline compiles left out); the worker's own ms per
image (render + encode, from the manifest); the driver's CPU ms per image (process time of this
process over the batch, Ray's client threads included).  Writes batch.md to --out.
"""

from __future__ import annotations

import argparse
import json
import os
import shutil
import statistics
import sys
import tempfile
import time
from collections.abc import Iterable, Iterator
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))
from common import OUT_DIR, adapter_name, load_average, run_header  # noqa: E402

import wgpu_shade  # noqa: E402
from wgpu_shade import Renderer, Scene  # noqa: E402
from wgpu_shade.batching import Limits, LocalExecutor  # noqa: E402
from wgpu_shade.encode import encode  # noqa: E402

SETS = ["materials.m.shininess=3,10,40,160", "render.shading=flat,gouraud,phong",
        "lights.0.diffuse=[0.3,0.3,0.3,1],[0.6,0.2,0.2,1],[0.2,0.6,0.2,1],[0.2,0.2,0.6,1]"]
SCENE = {"render": {"width": 256, "height": 256},
         "camera": {"eye": [0, 1.5, 4.5], "center": [0, 0, 0]},
         "lights": [{"position": p, "diffuse": [0.3, 0.3, 0.3, 1], "specular": [0.4, 0.4, 0.4, 1]}
                    for p in ([2, 2, 3, 1], [-2, 1, 3, 1], [0, 3, 1, 1], [0, 0, 4, 0])],
         "materials": {"m": {"diffuse": [0.7, 0.5, 0.3, 1], "specular": [1, 1, 1, 1]},
                       "floor": {"diffuse": [0.5, 0.5, 0.5, 1]}},
         "meshes": [{"primitive": "sphere", "subdivisions": 4, "material": "m"},
                    {"primitive": "plane", "subdivisions": 3, "material": "floor",
                     "transform": {"translate": [0, -1, 0], "scale": [4, 1, 4]}}]}


class Timed:
    """An executor that notes when each image comes back (the driver's view)."""

    def __init__(self, inner):
        self.inner, self.times = inner, []

    @property
    def in_flight(self) -> int:
        return self.inner.in_flight

    @property
    def max_seen_in_flight(self) -> int:
        return self.inner.max_seen_in_flight

    def run(self, tasks: Iterable) -> Iterator:
        for o in self.inner.run(tasks):
            self.times.append(time.perf_counter())
            yield o


def loop(base: Path, out: Path, renderer: Renderer) -> tuple[float, float, list[float]]:
    """The user's own loop over the same 48 scenes: (wall s, steady images/s, times)."""
    from itertools import product

    from wgpu_shade.scene.edit import parse_assignment

    sets = [parse_assignment(s) for s in SETS]
    out.mkdir()
    t0, times = time.perf_counter(), []
    src = Scene.parse(base)
    for combo in product(*(v for _, v in sets)):
        s = src
        for (path, _), v in zip(sets, combo, strict=True):
            s = s.set(path, v)
        (out / f"{len(times)}.png").write_bytes(encode(renderer.render(s), "png", s.output))
        times.append(time.perf_counter())
    return times[-1] - t0, times


def one(case: str, base: Path, out: Path, renderer: Renderer) -> dict:
    cpu0, t0 = time.process_time(), time.perf_counter()
    if case == "loop":
        wall, times = loop(base, out, renderer)
        worker_ms = None
    else:
        kind, _, n = case.partition(" ")
        if kind == "local":
            inner = LocalExecutor(int(n))
        else:
            from wgpu_shade.batching.ray_executor import RayExecutor

            actors, _, per = n.partition("x")
            inner = RayExecutor(int(actors), Limits(in_flight_per_worker=int(per or 2)))
        ex = Timed(inner)
        s = wgpu_shade.batch(base, out, sets=SETS, executor=ex)
        assert s.exit_code == 0 and s.rendered == 48, [r["error"] for r in s.rows][:3]
        wall, times = time.perf_counter() - t0, ex.times
        worker_ms = statistics.median(r["ms"] for r in s.rows)
    cpu = time.process_time() - cpu0
    k = min(4, len(times) - 2)  # steady: after each worker's first images
    steady = (len(times) - 1 - k) / (times[-1] - times[k])
    return {"wall": wall, "ips": 48 / wall, "steady": steady, "worker_ms": worker_ms,
            "driver_ms": 1e3 * cpu / 48}


CASES = ("loop", "local 0", "local 1", "local 2", "ray 1x1", "ray 2")


def table(res: dict[str, list[dict]]) -> list[str]:
    med = lambda case, key: statistics.median(r[key] for r in res[case])  # noqa: E731
    lines = ["| case | wall s (median) | images/s, whole batch | images/s, steady | "
             "worker ms / image | driver CPU ms / image |", "|---|---|---|---|---|---|"]
    for case in res:
        wm = ("-" if res[case][0]["worker_ms"] is None else f"{med(case, 'worker_ms'):.1f}")
        lines.append(f"| {case} | {med(case, 'wall'):.2f} | {med(case, 'ips'):.2f} | "
                     f"{med(case, 'steady'):.2f} | {wm} | {med(case, 'driver_ms'):.2f} |")
    return lines


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--rounds", type=int, default=3)
    ap.add_argument("--cases", default=",".join(CASES))
    ap.add_argument("--out", type=Path, default=OUT_DIR)
    args = ap.parse_args()
    cases = args.cases.split(",")
    renderer = Renderer()
    load0 = load_average()
    tmp = Path(tempfile.mkdtemp(prefix="wgpu-shade-batch-bench-"))
    base = tmp / "base.json"
    base.write_text(json.dumps(SCENE))
    if any(c.startswith("ray") for c in cases):
        from wgpu_shade.batching.ray_executor import connect

        # the cluster, once, outside the timings; as many logical CPUs as the most actors
        # asked for (each asks one), so 3 or 4 actors run on 2 cores: oversubscribed, measured
        most = max(int(c.split()[1].partition("x")[0]) for c in cases if c.startswith("ray"))
        connect(None, max(os.cpu_count() or 1, most))
    res: dict[str, list[dict]] = {c: [] for c in cases}
    try:
        one("loop", base, tmp / "warm", renderer)  # this process's pipelines compiled
        for r in range(args.rounds):
            for case in cases:
                out = tmp / f"{case.replace(' ', '_')}-{r}"
                res[case].append(one(case, base, out, renderer))
                print(case, {k: round(v, 2) if v else v for k, v in res[case][-1].items()},
                      file=sys.stderr, flush=True)
    finally:
        shutil.rmtree(tmp, ignore_errors=True)
    header = run_header(adapter_name(renderer.info), load=(load0, load_average()),
                        rounds=str(args.rounds))
    text = "\n".join(["# Batch rendering: a 48-scene sweep at 256 x 256", "",
                      *(f"- {k}: {v}" for k, v in header.items()), "", *table(res), ""])
    print(text)
    if args.out:
        args.out.mkdir(parents=True, exist_ok=True)
        (args.out / "batch.md").write_text(text)


if __name__ == "__main__":
    main()
