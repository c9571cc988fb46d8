"""Tuned against default settings: what `wgpu-shade tune` saves, gives up and costs.

For the three meshes of ``benchmarks/core.py`` (icosphere of 20,480 triangles, spot, teapot;
4 point lights, Blinn–Phong, 512x512) and two error budgets, the scene at its default settings
(per-fragment Phong, msaa 1, f32, perspective interpolation) against the settings the tuner
chooses: frame time (default and tuned timed in the same process, interleaved frame by frame,
the order reversed every other round), error against the truth at the full size (the float64
reference at the most faithful settings: Phong, 4 exact samples, the icosphere at the tuner's
truth tessellation), and the tuner's own run time (reference images included).

    PYTHONPATH=. python benchmarks/tune.py            # full run, writes docs/benchmarks/tune.md
    PYTHONPATH=. python benchmarks/tune.py --quick    # smoke run (128², one mesh), writes nothing
"""

from __future__ import annotations

import argparse
import csv
import gc
import statistics
import sys
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
if str(ROOT) not in sys.path:
    sys.path.insert(0, str(ROOT))

from benchmarks.common import adapter_name, load_average, run_header  # noqa: E402
from benchmarks.core import mesh_specs, scene_dict  # noqa: E402
from wgpu_shade import Renderer, Scene, render_reference  # noqa: E402
from wgpu_shade.tuning import TuneError, apply_to_dict, tune  # noqa: E402
from wgpu_shade.tuning.knobs import applicable  # noqa: E402
from wgpu_shade.tuning.measure import errors  # noqa: E402

BUDGETS = ({"max_rmse": 1.0}, {"max_rmse": 3.0})


def budget_name(b: dict) -> str:
    return ", ".join(f"{k.replace('_', '-')} {v:g}" for k, v in b.items())


def truth_scene(scene: dict, truth_subdivisions: int) -> dict:
    """The scene at every knob's most faithful value, as the tuner's truth."""
    knobs = applicable(Scene.parse(scene), False, truth_subdivisions)
    return apply_to_dict(scene, {k.path: k.truth for k in knobs})


def interleaved(renderer: Renderer, scenes: list[Scene], frames: int) -> list[dict]:
    """Median wall and CPU ms of each scene, interleaved frame by frame."""
    for s in scenes:
        for _ in range(3):
            renderer.render(s)
    wall: list[list[float]] = [[] for _ in scenes]
    cpu: list[list[float]] = [[] for _ in scenes]
    for k in range(frames):
        order = range(len(scenes)) if k % 2 == 0 else reversed(range(len(scenes)))
        for i in order:
            gc.collect()
            t_cpu, t = time.process_time(), time.perf_counter()
            renderer.render(scenes[i])
            wall[i].append(1e3 * (time.perf_counter() - t))
            cpu[i].append(1e3 * (time.process_time() - t_cpu))
    return [{"wall": statistics.median(w), "cpu": statistics.median(c)}
            for w, c in zip(wall, cpu, strict=True)]


def changed(settings: dict, scene: dict) -> str:
    """The choice as the changes it makes to the scene."""
    base = Scene.parse(scene)
    own = {"render.shading": base.render.shading, "render.msaa": base.render.msaa,
           "render.precision": base.render.precision,
           "render.interpolation": base.render.interpolation,
           "meshes.*.subdivisions": next((m.subdivisions for m in base.meshes
                                          if m.primitive), None)}
    diff = [f"`{k.split('.')[-1]}` {v}" for k, v in settings.items() if own.get(k) != v]
    return ", ".join(diff) or "the defaults"


def run_case(renderer: Renderer, name: str, scene: dict, budget: dict, truth, args,
             log) -> dict:
    t = time.perf_counter()
    try:
        res = tune(scene, **budget, tune_size=args.tune_size,
                   truth_subdivisions=args.truth_subdivisions, renderer=renderer,
                   log=lambda m: None)
    except TuneError as e:
        log(f"{name}, {budget_name(budget)}: {e}")
        return {"mesh": name, "budget": budget_name(budget), "chosen": f"none: {e}"}
    run_s = time.perf_counter() - t
    default, tuned = Scene.parse(scene), res.apply()
    times = interleaved(renderer, [default, tuned], args.frames)
    e_def = errors(renderer.render(default).color, truth, default.output)
    e_tun = errors(renderer.render(tuned).color, truth, tuned.output)
    row = {"mesh": name, "budget": budget_name(budget), "chosen": changed(res.settings, scene),
           "default_cpu_ms": times[0]["cpu"], "tuned_cpu_ms": times[1]["cpu"],
           "default_wall_ms": times[0]["wall"], "tuned_wall_ms": times[1]["wall"],
           "default_rmse": e_def["rmse_lsb"], "tuned_rmse": e_tun["rmse_lsb"],
           "default_max": e_def["max_lsb"], "tuned_max": e_tun["max_lsb"],
           "default_flip": e_def["flip"], "tuned_flip": e_tun["flip"],
           "candidates": len(res.candidates), "tuner_s": run_s,
           "reference_s": res.reference_s, "tuned_at": "x".join(map(str, res.tune_size)),
           "notes": "; ".join(res.notes)}
    log(f"{name}, {budget_name(budget)}: {row['chosen']}: cpu {row['default_cpu_ms']:.1f} -> "
        f"{row['tuned_cpu_ms']:.1f} ms, RMSE {row['default_rmse']:.2f} -> "
        f"{row['tuned_rmse']:.2f}, tuner {run_s:.0f} s")
    return row


def table(rows: list[dict]) -> list[str]:
    out = ["| mesh | budget | chosen (changes from the defaults) | default ms (CPU) | tuned ms "
           "(CPU) | time saved | default RMSE / max | tuned RMSE / max | error given up "
           "(RMSE) | candidates | tuner run time (reference) |",
           "|---|---|---|---:|---:|---:|---:|---:|---:|---:|---:|"]
    for r in rows:
        if "tuned_cpu_ms" not in r:
            out.append(f"| {r['mesh']} | {r['budget']} | {r['chosen']} |" + " — |" * 8)
            continue
        saved = 1 - r["tuned_cpu_ms"] / r["default_cpu_ms"]
        out.append(
            f"| {r['mesh']} | {r['budget']} | {r['chosen']} | {r['default_cpu_ms']:.1f} | "
            f"{r['tuned_cpu_ms']:.1f} | {100 * saved:+.0f} % | {r['default_rmse']:.2f} / "
            f"{r['default_max']} | {r['tuned_rmse']:.2f} / {r['tuned_max']} | "
            f"{r['tuned_rmse'] - r['default_rmse']:+.2f} | {r['candidates']} | "
            f"{r['tuner_s']:.0f} s ({r['reference_s']:.0f} s) |")
    return out


def wall_table(rows: list[dict]) -> list[str]:
    out = ["| mesh | budget | default ms (wall) | tuned ms (wall) | ratio |",
           "|---|---|---:|---:|---:|"]
    for r in rows:
        if "tuned_wall_ms" in r:
            out.append(f"| {r['mesh']} | {r['budget']} | {r['default_wall_ms']:.1f} | "
                       f"{r['tuned_wall_ms']:.1f} | "
                       f"{r['tuned_wall_ms'] / r['default_wall_ms']:.2f}× |")
    return out


def main(argv: list[str] | None = None) -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--frames", type=int, default=20, help="timed frames, default and tuned")
    ap.add_argument("--tune-size", type=int, default=128)
    ap.add_argument("--truth-subdivisions", type=int, default=5)
    ap.add_argument("--quick", action="store_true", help="128², the icosphere only, 3 frames")
    ap.add_argument("--out", type=Path, default=None, help="default docs/benchmarks")
    args = ap.parse_args(argv)
    size, meshes = 512, mesh_specs()
    if args.quick:
        size, args.frames, args.tune_size, args.truth_subdivisions = 128, 3, 64, 4
        meshes = {"icosphere": {"primitive": "sphere", "subdivisions": 4}}
    out_dir = args.out or (None if args.quick else ROOT / "docs" / "benchmarks")
    t0, load0 = time.perf_counter(), load_average()

    def log(msg: str) -> None:
        print(f"[{time.perf_counter() - t0:6.0f} s] {msg}", file=sys.stderr, flush=True)

    renderer, rows = Renderer(), []
    for name, mesh in meshes.items():
        scene = scene_dict(mesh, "phong", 1, "linear")
        scene["render"].update(width=size, height=size)
        t = time.perf_counter()
        truth = render_reference(truth_scene(scene, args.truth_subdivisions)).color
        log(f"{name}: truth at {size}² in {time.perf_counter() - t:.0f} s")
        for budget in BUDGETS:
            rows.append(run_case(renderer, name, scene, budget, truth, args, log))
    meta = run_header(adapter_name(renderer.info), load=(load0, load_average()),
                      frames=f"{args.frames} timed + 3 warm-up, default and tuned interleaved",
                      size=f"{size}², tuned at {args.tune_size} px (longer side), checked at "
                           f"{size}²",
                      **{"run time": f"{time.perf_counter() - t0:.0f} s"})
    md = "\n".join(["# Tuned against default settings", "",
                    *[f"- {k}: {v}" for k, v in meta.items()], "", __doc__.split("\n\n")[1], "",
                    "*time saved*: 1 − tuned / default median CPU time per frame (the process's "
                    "CPU time: lavapipe renders on its threads, and the other load on the "
                    "machine does not enter it; wall times below); *error given up*: tuned RMSE "
                    "− default RMSE against the truth at the full size (negative: the tuned "
                    "image is more accurate); *tuner run time*: the whole `tune` call, its "
                    "float64 reference images in brackets.", "", *table(rows), "",
                    "Wall time (the same frames):", "", *wall_table(rows), ""])
    print(md)
    if out_dir is not None:
        out_dir.mkdir(parents=True, exist_ok=True)
        (out_dir / "tune.md").write_text(md)
        with open(out_dir / "tune.csv", "w", newline="") as fh:
            names = list(dict.fromkeys(k for r in rows for k in r))
            w = csv.DictWriter(fh, fieldnames=names, restval="")
            w.writeheader()
            w.writerows(rows)
        log(f"wrote {out_dir / 'tune.md'} and tune.csv")


if __name__ == "__main__":
    main()
