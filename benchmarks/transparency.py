"""Transparency benchmark: frame time, error against the float64 reference, and memory of every
transparency mode, on stacked-layer scenes of rising depth complexity.

Three scenes at 512x512 (``tests/oit_scenes.py``'s ``layers(n, alpha=0.5)`` for n = 4, 16, 64:
shuffled, tilted, mutually intersecting quads over the opaque backdrop) are rendered with every
mode: ``sorted``, ``weighted`` (eq7 fp16, eq7 fp32, alpha weight fp16), ``peel:4/8/16`` (and
``peel:64`` on the 64-layer scene), ``exact`` and ``none``; the baseline, the *opaque frame*, is
the same scene with every quad made opaque (alpha 1) rendered normally.  Time is the wall time of
``Renderer.render`` (scene dict in, numpy image out) on one Renderer reused across frames; the
modes of a scene are interleaved frame by frame in rounds (the order reversed every other round)
so that other load on the machine affects all alike, and every ratio is to the opaque frame's
median measured in the same rounds.  Errors compare the 8-bit linear output with the reference's
(``wgpu_shade.reference.render_reference``, exact compositing).

The peer table (``--peer``, or ``--peer-only`` for it alone) times ``layers(16)`` at 512x512
with ``weighted`` and ``exact`` against pygfx's ``alpha_mode="weighted_blend"`` on the same quads
(``benchmarks/peer_pygfx.py``: same triangles, camera, light and colours), in one process, in
alternating blocks; it goes to ``transparency_peer.md`` / ``.csv``.

    PYTHONPATH=. python benchmarks/transparency.py            # full run, writes docs/benchmarks/
    PYTHONPATH=. python benchmarks/transparency.py --quick    # smoke run, writes nothing
    PYTHONPATH=. python benchmarks/transparency.py --peer-only --before a914f8e
"""

from __future__ import annotations

import argparse
import csv
import gc
import statistics
import sys
import time
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parent.parent
if str(ROOT) not in sys.path:
    sys.path.insert(0, str(ROOT))

from benchmarks.common import (  # noqa: E402
    adapter_name,
    add_run_args,
    check_run_args,
    load_average,
    median_parts,
    pct,
    run_header,
)
from tests.oit_scenes import layers  # noqa: E402
from wgpu_shade import Renderer  # noqa: E402
from wgpu_shade.image import to_8bit  # noqa: E402
from wgpu_shade.reference import render_reference  # noqa: E402

SIZE = 512
ALPHA = 0.5
LAYERS = (4, 16, 64)
WEIGHTED_TARGET = 1.5  # weighted within this factor of the opaque frame
EXACT_TARGET = 4.0  # exact within this factor of the opaque frame, at 16 layers
EXACT_TARGET_LAYERS = 16
MIB = 1 << 20

try:  # mean FLIP between the sRGB-encoded 8-bit images, where flip-evaluator is installed
    import flip_evaluator
except ImportError:  # pragma: no cover - optional
    flip_evaluator = None


# -- cases ----------------------------------------------------------------------------------
@dataclass(frozen=True)
class Mode:
    name: str  # the table's label
    render: dict  # RenderSettings fields set on top of the scene's ("transparency" None: default)
    opaque: bool = False  # the baseline: every quad alpha 1


def modes(n: int) -> list[Mode]:
    peel = [4, 8, 16] + ([64] if n >= 64 else [])
    return [
        Mode("opaque frame", {"transparency": None}, opaque=True),
        Mode("none", {"transparency": "none"}),
        Mode("sorted", {"transparency": "sorted"}),
        Mode("weighted", {"transparency": "weighted", "oit_weight": "eq7", "oit_precision": "f16"}),
        Mode("weighted f32", {"transparency": "weighted", "oit_weight": "eq7",
                              "oit_precision": "f32"}),
        Mode("weighted alpha", {"transparency": "weighted", "oit_weight": "alpha",
                                "oit_precision": "f16"}),
        *[Mode(f"peel:{k}", {"transparency": f"peel:{k}"}) for k in peel],
        Mode("exact", {"transparency": "exact"}),
    ]


def scene_for(n: int, mode: Mode) -> dict:
    s = layers(n, alpha=1.0 if mode.opaque else ALPHA, size=SIZE, mode="exact")
    for k, v in mode.render.items():
        if v is None:
            s["render"].pop(k, None)
        else:
            s["render"][k] = v
    return s


# -- measurement ----------------------------------------------------------------------------
@dataclass
class Result:
    mode: Mode
    wall: list[float] = field(default_factory=list)  # ms per frame
    cpu: list[float] = field(default_factory=list)  # process CPU ms per frame (all threads)
    parts: list[dict] = field(default_factory=list)  # Image.info["ms"] per frame
    image: np.ndarray | None = None  # the last frame's 8-bit colour
    info: dict = field(default_factory=dict)  # the last frame's info
    compiled_after_warmup: int = 0
    errors: dict = field(default_factory=dict)

    @property
    def median(self) -> float:
        return statistics.median(self.wall)


@dataclass
class SceneRun:
    n: int
    results: list[Result]
    reference_ms: float
    opaque_reference_ms: float
    depth_max: int
    depth_mean: float
    depth_mean_covered: float
    covered: float  # share of pixels with at least one transparent fragment
    fragments: int  # transparent fragments in the reference
    adapter: str = ""

    @property
    def baseline(self) -> Result:
        return next(r for r in self.results if r.mode.opaque)

    def ratio(self, r: Result) -> float:
        return r.median / self.baseline.median

    def cpu_ratio(self, r: Result) -> float:
        return statistics.median(r.cpu) / statistics.median(self.baseline.cpu)

    def get(self, name: str) -> Result | None:
        return next((r for r in self.results if r.mode.name == name), None)


def one_frame(renderer: Renderer, scene: dict, res: Result, record: bool) -> None:
    c, t = time.process_time(), time.perf_counter()
    im = renderer.render(scene)  # the dict, as a caller would pass it
    wall, cpu = 1e3 * (time.perf_counter() - t), 1e3 * (time.process_time() - c)
    if record:
        res.wall.append(wall)
        res.cpu.append(cpu)
        res.parts.append(im.info["ms"])
        res.compiled_after_warmup += im.info["pipelines_compiled"]
    res.image, res.info = im.color, im.info


def errors(img: np.ndarray, ref: np.ndarray) -> dict[str, float]:
    """8-bit RGB differences over all pixels, and mean FLIP of the sRGB encodings."""
    d = np.abs(img[..., :3].astype(np.int16) - ref[..., :3].astype(np.int16))
    out = {"max_lsb": int(d.max()), "rmse_lsb": float(np.sqrt(np.mean(d.astype(np.float64) ** 2))),
           "share_over_1lsb": float((d.max(-1) > 1).mean())}
    if flip_evaluator is not None:
        def srgb(a: np.ndarray) -> np.ndarray:
            return (to_8bit(a.astype(np.float64) / 255.0, "srgb")[..., :3] / 255.0).astype(
                np.float32)

        _, mean, _ = flip_evaluator.evaluate(srgb(ref), srgb(img), "LDR", applyMagma=False)
        out["flip"] = float(mean)
    return out


def run_scene(n: int, frames: int, warmup: int) -> SceneRun:
    t = time.perf_counter()
    ref = render_reference(scene_for(n, Mode("exact", {"transparency": "exact"})))
    ref_ms = 1e3 * (time.perf_counter() - t)
    t = time.perf_counter()
    ref_opaque = render_reference(scene_for(n, modes(n)[0]))
    ref_opaque_ms = 1e3 * (time.perf_counter() - t)
    dc = ref.info["depth_complexity"]
    print(f"{n} layers: reference {ref_ms / 1e3:.1f} s, depth complexity max {dc.max()} "
          f"mean {dc.mean():.2f}", file=sys.stderr)

    # a Renderer per scene: the exact mode's node pool only grows, so its memory would
    # otherwise depend on the scenes run before
    renderer = Renderer()
    ms = modes(n)
    scenes = [scene_for(n, m) for m in ms]
    results = [Result(m) for m in ms]
    for k in range(warmup + frames):
        order = list(range(len(ms)))
        if k % 2:
            order.reverse()
        for i in order:
            gc.collect()
            one_frame(renderer, scenes[i], results[i], k >= warmup)
    for r in results:
        r.errors = errors(r.image, ref_opaque.color if r.mode.opaque else ref.color)
        print(f"  {r.mode.name:15} {r.median:8.2f} ms  max {r.errors['max_lsb']:3d} LSB",
              file=sys.stderr)
    adapter = adapter_name(renderer.info)
    run = SceneRun(n, results, ref_ms, ref_opaque_ms, int(dc.max()), float(dc.mean()),
                   float(dc[dc > 0].mean()), float((dc > 0).mean()),
                   int(ref.info["transparent_fragments"]), adapter)
    del renderer
    gc.collect()
    return run


# -- output ---------------------------------------------------------------------------------
def summary(run: SceneRun, r: Result) -> dict[str, object]:
    """One CSV row."""
    p = median_parts(r.parts)
    mem = r.info.get("oit_memory_bytes")
    e = r.errors
    return {
        "layers": run.n, "depth_complexity_max": run.depth_max,
        "depth_complexity_mean": f"{run.depth_mean:.3f}", "mode": r.mode.name,
        "transparency": r.info.get("transparency"),
        "median_ms": f"{r.median:.3f}", "p10_ms": f"{pct(r.wall, 10):.3f}",
        "p90_ms": f"{pct(r.wall, 90):.3f}", "ratio": f"{run.ratio(r):.3f}",
        "cpu_median_ms": f"{statistics.median(r.cpu):.3f}", "cpu_ratio": f"{run.cpu_ratio(r):.3f}",
        **{f"{k}_ms": f"{v:.3f}" for k, v in p.items() if k != "total"},
        "max_err_lsb": e["max_lsb"], "rmse_lsb": f"{e['rmse_lsb']:.4f}",
        "share_over_1lsb": f"{e['share_over_1lsb']:.6f}",
        "flip": f"{e['flip']:.5f}" if "flip" in e else "",
        "oit_memory_bytes": "" if mem is None else mem,
        "oit_fragments": r.info.get("oit_fragments", ""),
        "oit_fragments_lost": r.info.get("oit_fragments_lost", ""),
        "pipelines_compiled_after_warmup": r.compiled_after_warmup, "frames": len(r.wall),
    }


def verdict(ok: bool) -> str:
    return "**met**" if ok else "**not met**"


def targets(runs: list[SceneRun]) -> list[str]:
    out = []
    w = [(run.n, run.ratio(run.get("weighted"))) for run in runs]
    out.append(f"- `weighted` (eq7, fp16) within {WEIGHTED_TARGET}× of the opaque frame: "
               + "; ".join(f"{n} layers {verdict(x <= WEIGHTED_TARGET)} ({x:.2f}×)"
                           for n, x in w) + ".")
    ex = [run for run in runs if run.n == EXACT_TARGET_LAYERS]
    if ex:
        x = ex[0].ratio(ex[0].get("exact"))
        out.append(f"- `exact` within {EXACT_TARGET}× of the opaque frame at "
                   f"{EXACT_TARGET_LAYERS} layers: {verdict(x <= EXACT_TARGET)} ({x:.2f}×; "
                   + ", ".join(f"{run.n} layers {run.ratio(run.get('exact')):.2f}×"
                               for run in runs if run.n != EXACT_TARGET_LAYERS) + ").")
    return out


def observations(runs: list[SceneRun]) -> list[str]:
    """Sentences derived from the measured numbers (so a rerun keeps them true)."""
    out = []
    for run in runs:
        base = run.baseline.median
        exact = run.get("exact")
        ok = [r for r in run.results if not r.mode.opaque and r.errors["max_lsb"] <= 1]
        exact_like = [r for r in run.results if not r.mode.opaque
                      and r.errors["share_over_1lsb"] <= 1e-4]
        fastest_exact = min(exact_like, key=lambda r: r.median) if exact_like else None
        p4, p16 = run.get("peel:4"), run.get("peel:16")
        per_pass = (p16.median - p4.median) / 12
        ep = median_parts(exact.parts)
        wt = run.get("weighted")
        s = (f"- **{run.n} layers** (max depth complexity {run.depth_max}, mean "
             f"{run.depth_mean_covered:.1f} where covered): the opaque frame takes {base:.1f} ms "
             f"(of which {median_parts(run.baseline.parts)['prepare']:.1f} ms is Python "
             f"preparation, parse and plan of {run.n + 1} meshes, common to every mode). "
             f"`weighted` costs {wt.median - base:+.1f} ms over it ({run.ratio(wt):.2f}×) but is "
             f"off by up to {wt.errors['max_lsb']} LSB (FLIP "
             f"{wt.errors.get('flip', float('nan')):.3f}); each further peeling pass costs "
             f"≈{per_pass:.1f} ms (slope of peel:4 → peel:16), so peel:N is about "
             f"{p4.median:.0f} + {per_pass:.1f}·(N − 4) ms whether or not the layers exist; "
             f"`exact` takes {exact.median:.1f} ms ({run.ratio(exact):.2f}×; "
             f"{ep['encode'] + ep['gpu_and_readback']:.1f} ms enc + gpu+read) for "
             f"{exact.info.get('oit_fragments', 0):,} fragments in "
             f"{exact.info.get('oit_memory_bytes', 0) / MIB:.0f} MiB: "
             f"{exact.median - wt.median:.1f} ms more than `weighted`, which shades the same "
             f"fragments once too, so that much is the list build and the sorting resolve.")
        if fastest_exact is not None:
            s += (f" Fastest mode matching the reference (≤ 0.01 % of pixels off by more than "
                  f"1 LSB): `{fastest_exact.mode.name}` ({fastest_exact.median:.1f} ms).")
        elif ok:
            s += f" Modes within 1 LSB: {', '.join(r.mode.name for r in ok)}."
        out.append(s)
    return out


NOTE = (
    "ms per frame at 512×512: median wall time of `Renderer.render` (scene dict in, 8-bit "
    "numpy image out), p10–p90 beside it. *ratio*: median / the opaque frame's median (same "
    "scene, every quad alpha 1, rendered normally); *cpu*: the same ratio for process CPU time "
    "(all threads, lavapipe's included). *prep / enc / gpu+read*: medians of "
    "`Image.info[\"ms\"]` (on lavapipe `queue.submit` may already run part of the frame, "
    "and `exact` waits for its fragment counter inside *enc*: read enc + gpu+read as the "
    "frame's GPU time). Errors against the float64 reference (exact compositing; the opaque "
    "frame against its own reference), over all pixels of the 8-bit linear RGB output: *max* "
    "and *RMSE* in LSB (1/255), *>1 LSB* the share of pixels off by more than 1/255 in any "
    "channel, *FLIP* the mean FLIP (flip-evaluator, LDR, default 67 ppd) between the two 8-bit "
    "images sRGB-encoded. *memory*: `Image.info[\"oit_memory_bytes\"]` (the mode's own targets "
    "and buffers, beyond the colour and depth targets every mode has); *fragments*: the exact "
    "mode's `oit_fragments`."
)
COLUMNS = [  # markdown header, cell
    ("mode", lambda run, r, s: f"`{r.mode.name}`" if not r.mode.opaque else "opaque frame"),
    ("median", lambda run, r, s: f"{r.median:.2f}"),
    ("p10–p90", lambda run, r, s: f"{pct(r.wall, 10):.1f}–{pct(r.wall, 90):.1f}"),
    ("ratio", lambda run, r, s: f"**{run.ratio(r):.2f}×**"),
    ("cpu", lambda run, r, s: f"{run.cpu_ratio(r):.2f}×"),
    ("prep", lambda run, r, s: s["prepare_ms"]),
    ("enc", lambda run, r, s: s["encode_ms"]),
    ("gpu+read", lambda run, r, s: s["gpu_and_readback_ms"]),
    ("max", lambda run, r, s: s["max_err_lsb"]),
    ("RMSE", lambda run, r, s: f"{r.errors['rmse_lsb']:.2f}"),
    (">1 LSB", lambda run, r, s: f"{100 * r.errors['share_over_1lsb']:.3f} %"),
    ("FLIP", lambda run, r, s: f"{r.errors['flip']:.4f}" if "flip" in r.errors else "–"),
    ("memory MiB", lambda run, r, s: "–" if s["oit_memory_bytes"] == ""
     else f"{s['oit_memory_bytes'] / MIB:.1f}"),
    ("fragments", lambda run, r, s: "–" if s["oit_fragments"] == ""
     else f"{s['oit_fragments']:,}"),
]


def markdown(runs: list[SceneRun], meta: dict[str, str]) -> str:
    out = ["# Transparency benchmark: time, error and memory per mode", ""]
    out += [f"- {k}: {v}" for k, v in meta.items()]
    out += ["", "Scenes: `tests/oit_scenes.py` `layers(n, alpha=0.5, size=512)`: n quads, "
            "tilted, offset and intersecting, drawn in a shuffled order over the opaque "
            "backdrop. Depth complexity from the reference's `info[\"depth_complexity\"]` "
            "(transparent fragments per pixel):", "",
            "| layers | max | mean (all pixels) | mean (covered) | covered | fragments | "
            "reference s |", "|---:|---:|---:|---:|---:|---:|---:|"]
    for run in runs:
        out.append(f"| {run.n} | {run.depth_max} | {run.depth_mean:.2f} | "
                   f"{run.depth_mean_covered:.2f} | {100 * run.covered:.1f} % | "
                   f"{run.fragments:,} | {run.reference_ms / 1e3:.1f} |")
    out += ["", NOTE]
    for run in runs:
        out += ["", f"## {run.n} layers (depth complexity max {run.depth_max}, mean "
                f"{run.depth_mean:.2f})", ""]
        out.append("| " + " | ".join(h for h, _ in COLUMNS) + " |")
        out.append("|---|" + "|".join("---:" for _ in COLUMNS[1:]) + "|")
        for r in run.results:
            s = summary(run, r)
            out.append("| " + " | ".join(str(cell(run, r, s)) for _, cell in COLUMNS) + " |")
    if flip_evaluator is None:
        out += ["", "FLIP: flip-evaluator is not installed (`pip install flip-evaluator`); the "
                "column is left out."]
    out += ["", "## Targets", "", *targets(runs), "", "## Observations", ""]
    out += [*observations(runs)]
    out += ["", "`sorted` sorts whole meshes by their centre's eye depth, which cannot order "
            "these intersecting quads, hence its large error; `none` draws the quads opaque "
            "(its error is the transparency it ignores). `weighted` approximates the order-"
            "dependent product with a depth-weighted average: its error grows with depth "
            "complexity whatever the weight or precision. `peel:N` is exact up to N layers per "
            "pixel and pays for 2N geometry passes (a depth-only pass finding each layer, a "
            "colour pass with depth test equal shading just that layer), even where fewer "
            "layers exist; `exact` "
            "shades each fragment once and pays in the per-pixel list sort of the resolve pass "
            "and in node memory (24 bytes a fragment with an 8-bit target, 32 with a float "
            "one; the pool doubling on overflow)."]
    return "\n".join(out) + "\n"


# -- the peer: pygfx's weighted_blend on layers(16) -----------------------------------------
PEER_LAYERS = 16
PEER_TARGETS = {"weighted": 1 / 3, "exact": 0.7}  # at most this fraction of pygfx's time


def peer_table(frames: int, warmup: int, before_rev: str | None = None) -> str:
    """ours weighted / exact (and the --before commit's) against pygfx weighted_blend."""
    import tempfile

    from benchmarks import peer_pygfx
    from benchmarks.core import interleaved

    renderer = Renderer()
    scenes = {m: layers(PEER_LAYERS, ALPHA, SIZE, m) for m in ("weighted", "exact")}
    fns = {f"ours {m}": (lambda s=s: renderer.render(s)) for m, s in scenes.items()}
    for m, s in scenes.items():  # the same scenes with render.specialize = values
        v = {**s, "render": {**s["render"], "specialize": "values"}}
        fns[f"ours values {m}"] = lambda v=v: renderer.render(v)
    with tempfile.TemporaryDirectory() as tmp:
        if before_rev:
            from benchmarks.before_after import import_commit
            old = import_commit(before_rev, Path(tmp)).Renderer()
            fns.update({f"before {m}": (lambda s=s: old.render(s)) for m, s in scenes.items()})
        fns["pygfx weighted_blend"] = peer_pygfx.frame_for(scenes["weighted"], "weighted_blend")
        load0 = load_average()
        wall, cpu = interleaved(fns, frames, warmup, 5)
        load1 = load_average()
    med = {k: statistics.median(v) for k, v in wall.items()}
    cmed = {k: statistics.median(v) for k, v in cpu.items()}
    peer, cpeer = med["pygfx weighted_blend"], cmed["pygfx weighted_blend"]
    meta = run_header(adapter_name(renderer.info), load=(load0, load1),
                      frames=f"{frames} timed + {warmup} warm-up each, alternating blocks of 5",
                      **({"before": before_rev} if before_rev else {}))
    out = [f"# Transparency against pygfx: layers({PEER_LAYERS}) at {SIZE}×{SIZE}", ""]
    out += [f"- {k}: {v}" for k, v in meta.items()]
    out += ["", f"pygfx: {peer_pygfx.settings()}; every material alpha_mode=\"weighted_blend\". "
            "Ours: `Renderer.render` (scene dict in, numpy image out); *ours values*: the same "
            "scenes with `render.specialize: values`. Medians; *CPU*: process "
            "CPU time (all threads), less sensitive to the other processes on the machine.", "",
            "| contender | ms | CPU ms | / pygfx | / pygfx (CPU) | target |",
            "|---|---:|---:|---:|---:|---|"]
    for k in fns:
        goal = PEER_TARGETS.get(k.split()[-1])  # ours weighted / exact; none for the others
        target = (f"≤ {goal:.2f}×: wall {'met' if med[k] / peer <= goal else 'not met'}, "
                  f"CPU {'met' if cmed[k] / cpeer <= goal else 'not met'}"
                  if k.startswith("ours") and goal is not None else "")
        out.append(f"| {k} | {med[k]:.2f} | {cmed[k]:.2f} | {med[k] / peer:.2f}× | "
                   f"{cmed[k] / cpeer:.2f}× | {target} |")
    return "\n".join(out) + "\n"


def main(argv: list[str] | None = None) -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    add_run_args(ap, frames=20, what="mode")
    ap.add_argument("--layers", type=int, nargs="+", default=list(LAYERS),
                    help="scenes to run (quads per scene)")
    ap.add_argument("--peer", action="store_true", help="also the pygfx table")
    ap.add_argument("--peer-only", action="store_true", help="only the pygfx table")
    ap.add_argument("--before", default=None, help="the peer table: also this commit's package")
    args = ap.parse_args(argv)
    out_dir = check_run_args(ap, args, quick_frames=3)
    if args.peer or args.peer_only:
        md = peer_table(max(args.frames, 5), args.warmup, args.before)
        print(md)
        if out_dir is not None:
            out_dir.mkdir(parents=True, exist_ok=True)
            (out_dir / "transparency_peer.md").write_text(md)
        if args.peer_only:
            return

    t0 = time.perf_counter()
    load_start = load_average()
    runs = [run_scene(n, args.frames, args.warmup) for n in args.layers]
    load_end = load_average()
    meta = run_header(
        runs[0].adapter, load=(load_start, load_end),
        frames=f"{args.frames} timed + {args.warmup} warm-up per mode, the modes of a scene "
               f"interleaved frame by frame (order reversed every other round)",
        **{"run time": f"{time.perf_counter() - t0:.0f} s"})
    md = markdown(runs, meta)
    print(md)
    if out_dir is not None:
        out_dir.mkdir(parents=True, exist_ok=True)
        (out_dir / "transparency.md").write_text(md)
        table = [summary(run, r) for run in runs for r in run.results]
        with open(out_dir / "transparency.csv", "w", newline="") as fh:
            w = csv.DictWriter(fh, fieldnames=list(table[0]))
            w.writeheader()
            w.writerows(table)
        print(f"wrote {out_dir / 'transparency.md'} and {out_dir / 'transparency.csv'}",
              file=sys.stderr)


if __name__ == "__main__":
    main()
