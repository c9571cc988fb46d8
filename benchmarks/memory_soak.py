"""A long-lived Renderer's memory: 600 seeded random scenes (wgpu_shade.testing.scenes: shading,
specular model, specialisation and baked values, transparency mode, msaa, precision, spectral
bins, interpolation, cull, profile, fog, sizes) through one Renderer, ``gc.collect()`` between
frames; the process's RSS (``/proc/self/status``) after every ``--every`` frames, with each
cache's bytes and entries (``Renderer.cache_stats``) and the pipelines compiled so far.  Then
the recompile rate: the last 50 distinct scenes drawn again, and the pipelines that took.
``--kinds``: what a pipeline of each kind costs, from the RSS over 30 of them.

    python benchmarks/memory_soak.py                      # writes docs/benchmarks/memory_soak.md
    python benchmarks/memory_soak.py --frames 60 --quick  # a smoke run, writes nothing
"""

from __future__ import annotations

import argparse
import gc
import json
import random
import sys
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))
from common import OUT_DIR, adapter_name, load_average, run_header  # noqa: E402

from wgpu_shade import Renderer, Scene, SceneError  # noqa: E402
from wgpu_shade.testing import scenes  # noqa: E402

MiB = 1 << 20
SEED = 31
REVISIT = 50  # the last this many distinct scenes, drawn again: what recompiles


def rss() -> int:
    for line in Path("/proc/self/status").read_text().splitlines():
        if line.startswith("VmRSS:"):
            return int(line.split()[1]) * 1024
    raise RuntimeError("no VmRSS in /proc/self/status")


def scene_texts(n: int, seed: int = SEED) -> list[str]:
    """``n`` valid random scenes as JSON, seeded."""
    rng, out = random.Random(seed), []
    while len(out) < n:
        d = scenes.random_scene(rng)
        try:
            out.append(Scene.parse(d).model_dump_json(exclude_unset=True))
        except SceneError:
            continue
    return out


def soak(r: Renderer, texts: list[str], every: int) -> list[dict]:
    rows, refused, t0 = [], 0, time.perf_counter()
    for k, text in enumerate(texts, 1):
        try:
            r.render(text)
        except SceneError:  # a device limit (the random scene asked for a feature): skipped
            refused += 1
        gc.collect()
        if k % every == 0 or k == len(texts):
            stats = r.cache_stats()
            rows.append({"frame": k, "rss": rss(), "compiled": r.pipelines_compiled,
                         "refused": refused, "s": time.perf_counter() - t0,
                         "caches": {n: (s["bytes"], s["entries"]) for n, s in stats.items()}})
            print(f"frame {k}: RSS {rows[-1]['rss'] / MiB:.0f} MiB, {r.pipelines_compiled} "
                  f"pipelines compiled", flush=True)
    return rows


def revisit(r: Renderer, texts: list[str]) -> tuple[int, int, int]:
    """The last REVISIT distinct scenes again, the most recent first (so a miss evicts what is
    older than all of them, not the next one to be drawn again): (scenes, scenes that compiled
    a pipeline, pipelines compiled)."""
    last = list(dict.fromkeys(reversed(texts)))[:REVISIT]
    before, missed = r.pipelines_compiled, 0
    for text in last:
        n = r.pipelines_compiled
        try:
            r.render(text)
        except SceneError:
            pass
        missed += r.pipelines_compiled > n
    return len(last), missed, r.pipelines_compiled - before


def kinds() -> list[tuple[str, int, float]]:
    """What a pipeline of each kind costs: the RSS grown over 30 new ones at a time on one
    Renderer without a budget (freed memory settled first: wgpu frees at the next submit, the
    heap trimmed), (kind, pipelines, MiB each)."""
    from wgpu_shade.memory import trim_heap

    def scene(n: int, shininess: float = 30.0, **render) -> dict:
        return {"render": {"width": 64, "height": 64, **render},
                "lights": [{"position": [1, 1, 1 + i, 0], "diffuse": [0.3, 0.3, 0.3]}
                           for i in range(n)],
                "materials": {"m": {"shininess": shininess}},
                "meshes": [{"primitive": "sphere", "subdivisions": 2, "material": "m"}]}

    r = Renderer(memory_bytes=None)

    def settle() -> None:
        gc.collect()
        r.render(scene(1))
        r.render(scene(1))
        gc.collect()
        trim_heap()

    settle()
    out = []
    for label, make in (("phong, 2-31 lights", lambda k: scene(k + 2)),
                        ("value-specialised (with its module)",
                         lambda k: scene(2, 5.0 + k, specialize="values")),
                        ("gouraud", lambda k: scene(k + 40, shading="gouraud")),
                        ("spectral:8", lambda k: scene(k + 2, color="spectral:8"))):
        before, compiled = rss(), r.pipelines_compiled
        for k in range(30):
            r.render(make(k))
        settle()
        n = r.pipelines_compiled - compiled
        out.append((label, n, (rss() - before) / n / MiB))
        print(f"{label}: {n} pipelines, {out[-1][2]:.2f} MiB each", flush=True)
    return out


def markdown(head: dict, rows: list[dict], again: tuple[int, int, int]) -> str:
    lines = ["# A long-lived Renderer's memory: the 600-scene soak", ""]
    lines += [f"- {k}: {v}" for k, v in head.items()] + [""]
    lines += ["| after frame | RSS | pipelines compiled | pipelines kept | meshes (bytes) "
              "| targets (bytes) |", "|---:|---:|---:|---:|---:|---:|"]
    for row in rows:
        c = row["caches"]
        kept = c.get("pipelines", (0, 0))[1]
        meshes, targets = (c.get(k, (0, 0))[0] / MiB for k in ("gpu_meshes", "targets"))
        lines.append(f"| {row['frame']} | {row['rss'] / MiB:.0f} MiB | {row['compiled']} "
                     f"| {kept} | {meshes:.1f} MiB | {targets:.1f} MiB |")
    n, missed, compiled = again
    lines += ["", f"The last {n} distinct scenes drawn again, the most recent first: {missed} "
              f"of them compiled a pipeline ({compiled} pipelines in all)."]
    return "\n".join(lines) + "\n"


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--frames", type=int, default=600)
    ap.add_argument("--every", type=int, default=60)
    ap.add_argument("--seed", type=int, default=SEED)
    ap.add_argument("--quick", action="store_true", help="writes nothing")
    ap.add_argument("--out", type=Path, default=OUT_DIR)
    ap.add_argument("--renderer", default="{}", help="Renderer keywords, JSON")
    ap.add_argument("--kinds", action="store_true",
                    help="only what a pipeline of each kind costs (RSS over 30 of them)")
    args = ap.parse_args()
    if args.kinds:
        kinds()
        return
    texts = scene_texts(args.frames, args.seed)
    load0 = load_average()
    r = Renderer(**json.loads(args.renderer))
    start = rss()
    rows = soak(r, texts, args.every)
    again = revisit(r, texts)
    print(f"revisit: {again[0]} scenes, {again[1]} compiled a pipeline, {again[2]} pipelines")
    if args.quick:
        return
    head = run_header(adapter_name(r.info), load=(load0, load_average()),
                      frames=str(args.frames), seed=str(args.seed),
                      renderer=args.renderer, **{"RSS at the start": f"{start / MiB:.0f} MiB"})
    args.out.mkdir(parents=True, exist_ok=True)
    (args.out / "memory_soak.md").write_text(markdown(head, rows, again))
    (args.out / "memory_soak.json").write_text(json.dumps(rows, indent=1))
    print(f"wrote {args.out / 'memory_soak.md'}")


if __name__ == "__main__":
    main()
