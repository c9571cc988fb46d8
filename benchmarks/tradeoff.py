"""Speed against accuracy: what every rendering choice costs in time and buys in accuracy.

Four parts, all timed as the wall time of ``Renderer.render`` (scene dict in, numpy image out)
on one Renderer reused across frames, the cases of a group interleaved frame by frame (order
reversed every other round) so that other load on the machine affects all alike:

* **choices** (256x256): on an icosphere of 1 / 3 / 5 subdivisions and the spot and teapot meshes
  (``examples/meshes``), shading flat / gouraud / phong, msaa 1 / 4, specular Blinn (N.H) /
  Phong (R.V), local / infinite viewer and precision f16 / f32 / f64; and on
  ``tests/oit_scenes.layers(16)`` every transparency mode.  Each case is compared with two
  float64 references (``wgpu_shade.reference.render_reference``): the *truth* of its scene (per
  fragment, Blinn, local viewer, exact 4 samples, the finest tessellation: an icosphere of 6
  subdivisions; exact compositing) and the reference of its own settings (what the GPU gets
  wrong).  Pareto fronts of time against error, plotted.
* **specialize**: the same scene through the specialised pipeline and through
  ``render.specialize: false`` (the ubershader), as a ratio.
* **scaling**: frame time against triangles (icosphere 3..8 subdivisions, 1,280 to 1.3 M),
  pixels (128^2 to 2048^2) and point lights (1 to 256), with least-squares slopes on log-log.

    PYTHONPATH=. python benchmarks/tradeoff.py            # full run, writes docs/benchmarks/
    PYTHONPATH=. python benchmarks/tradeoff.py --quick    # smoke run, writes nothing
    wgpu-shade bench [--quick]                            # the same, from a source checkout
"""

from __future__ import annotations

import argparse
import copy
import csv
import gc
import json
import math
import statistics
import sys
import time
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parent.parent
if str(ROOT) not in sys.path:
    sys.path.insert(0, str(ROOT))

from benchmarks.common import adapter_name, median_parts, pct, run_header  # noqa: E402
from benchmarks.core import LIGHTS, MATERIAL, mesh_specs  # noqa: E402
from benchmarks.transparency import errors, flip_evaluator  # noqa: E402
from tests.oit_scenes import layers  # noqa: E402
from wgpu_shade import Renderer  # noqa: E402
from wgpu_shade.reference import render_reference  # noqa: E402

SIZE = 256  # the choices' image size: the reference renders it in seconds
SCALING_SIZE = 512  # triangles, lights and specialize are measured at this size
TRUTH_SUBDIVISIONS = 6  # the icosphere the sphere scenes are judged against (81,920 triangles)
SUBDIVISIONS = (1, 3, 5)
SHADINGS = ("flat", "gouraud", "phong")
OIT_LAYERS = 16
OIT_MODES = ("sorted", "weighted", "peel:4", "peel:8", "peel:16", "exact")
TRIANGLE_SUBDIVISIONS = (3, 4, 5, 6, 7, 8)
PIXEL_SIZES = (128, 256, 512, 1024, 2048)
LIGHT_COUNTS = (1, 2, 4, 8, 16, 32, 64, 128, 256)
ERROR_FLOOR = 1e-3  # log axes: errors below this are drawn at it
PARETO_TIE = 0.005  # on the front only if more accurate than every faster case by this share


# -- scenes ---------------------------------------------------------------------------------
def lit_scene(mesh: dict, size: int = SIZE, lights: list | None = None, fog: dict | None = None,
              local_viewer: bool | None = None, **render) -> dict:
    """core.py's scene (4 point lights, Blinn–Phong material, linear 8-bit output) at ``size``."""
    s = {
        "camera": {"eye": [0, 0, 3], "center": [0, 0, 0], "up": [0, 1, 0], "fovy": 45},
        "render": {"width": size, "height": size, "output": "linear", **render},
        "lights": LIGHTS if lights is None else lights,
        "materials": {"m": MATERIAL},
        "meshes": [{**mesh, "material": "m"}],
    }
    if local_viewer is not None:
        s["light_model"] = {"local_viewer": local_viewer}
    if fog is not None:
        s["fog"] = fog
    return s


def sphere(subdivisions: int) -> dict:
    return {"primitive": "sphere", "subdivisions": subdivisions}


def point_lights(n: int) -> list[dict]:
    """n point lights on a Fibonacci spiral over the front hemisphere (radius 3), dimmed by n
    so the image stays in range."""
    out = []
    for i in range(n):
        z = 1 - (i + 0.5) / n  # front hemisphere: z in (0, 1]
        r, phi = math.sqrt(1 - z * z), i * math.pi * (3 - math.sqrt(5))
        pos = [3 * r * math.cos(phi), 3 * r * math.sin(phi), 3 * z + 0.5, 1]
        out.append({"position": pos, "diffuse": [1.2 / n] * 3, "specular": [0.8 / n] * 3})
    return out


DIRECTIONAL = [{**lt, "position": [*lt["position"][:3], 0]} for lt in LIGHTS]
SPOTS_AND_POINTS = [
    LIGHTS[0], LIGHTS[1],
    {"position": [0, 2.5, 2.5, 1], "spot_direction": [0, -1, -1], "spot_cutoff": 25,
     "spot_exponent": 8, "diffuse": [0.9, 0.8, 0.6], "specular": [0.8, 0.8, 0.8],
     "quadratic_attenuation": 0.05},
    {"position": [-2, -1, 3, 1], "spot_direction": [2, 1, -3], "spot_cutoff": 15,
     "spot_exponent": 2, "diffuse": [0.4, 0.6, 0.9], "specular": [0.5, 0.5, 0.5],
     "linear_attenuation": 0.1, "attenuation": "clamped"},
]
FOG = {"mode": "exp2", "color": [0.3, 0.3, 0.35, 1], "density": 0.25}


# -- cases ----------------------------------------------------------------------------------
@dataclass
class Case:
    group: str
    label: str  # the table's name
    short: str  # the plot's label
    scene: dict
    kind: str = ""  # what to colour it by in plots (shading, mode, ...)
    x: float = 0.0  # scaling: the quantity on the x axis
    series: str = ""  # scaling: the line it belongs to
    renderer_key: object = 0  # cases with different keys get their own Renderer
    wall: list[float] = field(default_factory=list)
    cpu: list[float] = field(default_factory=list)
    parts: list[dict] = field(default_factory=list)
    image: np.ndarray | None = None
    info: dict = field(default_factory=dict)
    compiled_after_warmup: int = 0
    truth: dict = field(default_factory=dict)  # errors against the scene's truth
    same: dict = field(default_factory=dict)  # errors against the reference of its settings
    front: set = field(default_factory=set)  # on the Pareto front of: "RMSE", "FLIP"

    @property
    def median(self) -> float:
        return statistics.median(self.wall)

    @property
    def cpu_median(self) -> float:
        return statistics.median(self.cpu)


@dataclass
class Group:
    name: str
    title: str
    cases: list[Case]
    truth: dict | None = None  # the scene whose reference image every case is judged against
    baseline: str = ""  # label of the case ratios are taken to
    truth_note: str = ""
    truth_ms: float = 0.0

    def get(self, label: str) -> Case:
        return next(c for c in self.cases if c.label == label)

    def ratio(self, c: Case) -> float:
        return c.median / self.get(self.baseline).median


def choice_groups(size: int, subdivisions: tuple, truth_sub: int) -> list[Group]:
    groups = []
    top = max(subdivisions)

    def variants(name: str, mesh: dict, prefix: str, short: str) -> list[Case]:
        """shading x msaa, then Phong specular, infinite viewer, f16, f64 on per-fragment
        shading; ``prefix`` names the mesh in labels."""
        out = []
        for msaa in (1, 4):
            for sh in SHADINGS:
                ms = "" if msaa == 1 else " ×4"
                out.append(Case(name, f"{prefix}{sh}" + (", msaa 4" if msaa == 4 else ""),
                                f"{short}{sh}{ms}", lit_scene(mesh, size, shading=sh, msaa=msaa),
                                kind=sh))
        out += [
            Case(name, f"{prefix}phong, Phong specular (R·V)", f"{short}phong R·V",
                 lit_scene(mesh, size, specular="phong"), kind="phong"),
            Case(name, f"{prefix}phong, infinite viewer", f"{short}phong inf. viewer",
                 lit_scene(mesh, size, local_viewer=False), kind="phong"),
            Case(name, f"{prefix}phong, f16", f"{short}phong f16",
                 lit_scene(mesh, size, precision="f16"), kind="phong"),
            Case(name, f"{prefix}phong, f64", f"{short}phong f64",
                 lit_scene(mesh, size, precision="f64"), kind="phong"),
        ]
        return out

    cases = [Case("icosphere", f"sub {k}: {sh}", f"s{k} {sh}",
                  lit_scene(sphere(k), size, shading=sh), kind=sh)
             for k in subdivisions if k != top for sh in SHADINGS]
    cases += variants("icosphere", sphere(top), f"sub {top}: ", f"s{top} ")
    subs = ", ".join(map(str, subdivisions))
    groups.append(Group("icosphere", f"icosphere (subdivisions {subs})", cases,
                        lit_scene(sphere(truth_sub), size, msaa=4), f"sub {top}: phong",
                        f"icosphere of {truth_sub} subdivisions, per-fragment Blinn–Phong, local "
                        f"viewer, exact 4 samples"))
    for name, spec in mesh_specs().items():
        if name == "icosphere":
            continue
        groups.append(Group(name, name, variants(name, spec, "", ""),
                            lit_scene(spec, size, msaa=4), "phong",
                            "the same mesh, per-fragment Blinn–Phong, local viewer, exact 4 "
                            "samples"))
    oit = [Case("layers", f"`{m}`", m, layers(OIT_LAYERS, alpha=0.5, size=size, mode=m), kind=m)
           for m in OIT_MODES]
    groups.append(Group("layers", f"transparency: layers({OIT_LAYERS}), α = 0.5", oit,
                        layers(OIT_LAYERS, alpha=0.5, size=size, mode="exact"), "`exact`",
                        "exact compositing (the reference composites exactly in every mode)"))
    return groups


def specialize_groups(size: int) -> list[Group]:
    scenes = {
        "directional": ("4 directional lights, no fog", dict(lights=DIRECTIONAL)),
        "spots_fog": ("2 point + 2 spot lights (gl and clamped attenuation), exp2 fog",
                      dict(lights=SPOTS_AND_POINTS, fog=FOG)),
    }
    out = []
    for name, (title, kw) in scenes.items():
        cases = [Case(f"specialize/{name}", f"{sh}, {'specialised' if spec else 'ubershader'}",
                      "", lit_scene(sphere(5), size, shading=sh, specialize=spec, **kw),
                      kind=sh, series="specialised" if spec else "ubershader")
                 for sh in ("gouraud", "phong") for spec in (True, False)]
        out.append(Group(f"specialize/{name}", title, cases))
    return out


def scaling_groups(subs: tuple, sizes: tuple, counts: tuple) -> list[Group]:
    tri = [Case("scaling/triangles", f"sub {k}: {sh}", "",
                lit_scene(sphere(k), SCALING_SIZE, shading=sh), kind=sh, series=sh)
           for k in subs for sh in SHADINGS]
    # a Renderer per image size: its target cache holds a few sizes only, and interleaving
    # more would re-create the targets every frame
    px = [Case("scaling/pixels", f"{n}²" + (", msaa 4" if msaa == 4 else ""), "",
               lit_scene(sphere(5), n, shading="phong", msaa=msaa), kind="phong",
               series=f"phong, msaa {msaa}", x=n * n, renderer_key=n)
          for n in sizes for msaa in (1, 4)]
    lt = [Case("scaling/lights", f"{n} lights: {sh}", "",
               lit_scene(sphere(5), SCALING_SIZE, lights=point_lights(n), shading=sh),
               kind=sh, series=sh, x=n)
          for n in counts for sh in ("gouraud", "phong")]
    return [Group("scaling/triangles", f"triangles (icosphere, {SCALING_SIZE}², 4 point lights)",
                  tri),
            Group("scaling/pixels", "pixels (icosphere of 20,480 triangles, 4 point lights)", px),
            Group("scaling/lights", f"point lights (icosphere of 20,480 triangles, "
                  f"{SCALING_SIZE}²)", lt)]


# -- measurement ----------------------------------------------------------------------------
def one_frame(renderer: Renderer, c: Case, record: bool) -> None:
    t_cpu, t = time.process_time(), time.perf_counter()
    im = renderer.render(c.scene)  # the dict, as a caller would pass it
    wall, cpu = 1e3 * (time.perf_counter() - t), 1e3 * (time.process_time() - t_cpu)
    if record:
        c.wall.append(wall)
        c.cpu.append(cpu)
        c.parts.append(im.info["ms"])
        c.compiled_after_warmup += im.info["pipelines_compiled"]
    c.image, c.info = np.array(im.color), im.info  # a copy: color may alias the readback


def measure(g: Group, frames: int, warmup: int, log: Callable[[str], None]) -> None:
    """Every case of ``g``, interleaved frame by frame, the order reversed every other round."""
    renderers: dict = {}
    for c in g.cases:
        if c.renderer_key not in renderers:
            renderers[c.renderer_key] = Renderer()
    t = time.perf_counter()
    for k in range(warmup + frames):
        order = g.cases if k % 2 == 0 else g.cases[::-1]
        for c in order:
            gc.collect()
            one_frame(renderers[c.renderer_key], c, k >= warmup)
    for c in g.cases:
        if not c.x:
            c.x = float(c.info["triangles"])
    log(f"{g.name}: {len(g.cases)} cases x {warmup}+{frames} frames in "
        f"{time.perf_counter() - t:.0f} s")
    renderers.clear()
    gc.collect()


def reference_key(scene: dict) -> str:
    """Scenes the reference renders alike: it ignores precision and specialize, and
    composites every transparency mode but ``none`` exactly."""
    s = copy.deepcopy(scene)
    r = s["render"]
    r.pop("precision", None)
    r.pop("specialize", None)
    if r.get("transparency") not in (None, "none"):
        r["transparency"] = "exact"
    return json.dumps(s, sort_keys=True, default=lambda o: np.asarray(o).tolist())


class References:
    """float64 reference images, each rendered once."""

    def __init__(self, log: Callable[[str], None]):
        self.images: dict[str, np.ndarray] = {}
        self.ms: dict[str, float] = {}
        self.log = log

    def get(self, scene: dict) -> tuple[np.ndarray, float]:
        key = reference_key(scene)
        if key not in self.images:
            t = time.perf_counter()
            self.images[key] = render_reference(scene).color
            self.ms[key] = 1e3 * (time.perf_counter() - t)
        return self.images[key], self.ms[key]

    @property
    def total_s(self) -> float:
        return sum(self.ms.values()) / 1e3


def judge(g: Group, refs: References) -> None:
    truth, g.truth_ms = refs.get(g.truth)
    for c in g.cases:
        c.truth = with_psnr(errors(c.image, truth))
        c.same = with_psnr(errors(c.image, refs.get(c.scene)[0]))
    for metric, key in (("RMSE", "rmse_lsb"), ("FLIP", "flip")):
        if all(key in c.truth for c in g.cases):
            for c in pareto(g.cases, key):
                c.front.add(metric)


def with_psnr(e: dict) -> dict:
    """PSNR of the 8-bit image in dB (inf for identical images)."""
    e["psnr_db"] = math.inf if e["rmse_lsb"] == 0 else 20 * math.log10(255 / e["rmse_lsb"])
    return e


def pareto(cases: list[Case], key: str) -> list[Case]:
    """The cases no other case beats in both median time and error ``key`` (a slower case
    must be more accurate by more than ``PARETO_TIE``: f64 is not 'better' by 1e-4 LSB)."""
    front, best = [], math.inf
    for c in sorted(cases, key=lambda c: (c.median, c.truth[key])):
        if c.truth[key] < best * (1 - PARETO_TIE):
            front.append(c)
            best = c.truth[key]
    return front


def slope(xs, ys) -> float:
    """Least-squares slope of log y against log x."""
    return float(np.polyfit(np.log(xs), np.log(ys), 1)[0])


def series(g: Group) -> dict[str, list[Case]]:
    out: dict[str, list[Case]] = {}
    for c in g.cases:
        out.setdefault(c.series, []).append(c)
    return {k: sorted(v, key=lambda c: c.x) for k, v in out.items()}


def slopes(g: Group) -> dict[str, tuple[float, float]]:
    """Per series: the slope over every point and over the upper half of x (at least 3
    points), where fixed costs weigh least."""
    out = {}
    for name, cs in series(g).items():
        xs, ys = [c.x for c in cs], [c.median for c in cs]
        k = max(3, (len(cs) + 1) // 2)
        out[name] = (slope(xs, ys), slope(xs[-k:], ys[-k:]))
    return out


# -- plots ----------------------------------------------------------------------------------
COLORS = {"flat": "tab:orange", "gouraud": "tab:green", "phong": "tab:blue",
          "sorted": "tab:red", "weighted": "tab:purple", "peel:4": "tab:olive",
          "peel:8": "tab:cyan", "peel:16": "tab:brown", "exact": "tab:blue"}


def _overlaps(bb, boxes) -> bool:
    return any(bb.overlaps(o) for o in boxes)


def place_labels(ax, cases: list[Case], ys: list[float], fontsize: float = 7) -> None:
    """Label each point where its text overlaps no other label, point or the axes edge
    (greedy over candidate offsets, with a leader line once it has to move far)."""
    fig = ax.figure
    fig.canvas.draw()
    rend = fig.canvas.get_renderer()
    pts = ax.transData.transform(np.c_[[c.median for c in cases], ys])
    boxes = []
    from matplotlib.transforms import Bbox

    for px, py in pts:
        boxes.append(Bbox.from_extents(px - 4, py - 4, px + 4, py + 4))
    frame = ax.get_window_extent(rend)
    if ax.get_legend() is not None:
        boxes.append(ax.get_legend().get_window_extent(rend))
    offsets = [(r * dx, r * dy) for r in (5, 13, 24, 36, 50)
               for dx, dy in ((1, 0.3), (1, -1.2), (-1, 0.3), (-1, -1.2), (0, 1), (0, -1.8),
                              (1, 1), (-1, 1), (1, -2), (-1, -2))]
    order = np.argsort([c.median for c in cases])
    for i in order:
        c, y = cases[i], ys[i]
        placed = None
        for dx, dy in offsets:
            far = math.hypot(dx, dy) > 16
            t = ax.annotate(c.short, (c.median, y), xytext=(dx, dy), textcoords="offset points",
                            fontsize=fontsize, ha="left" if dx > 0 else "right" if dx < 0
                            else "center", va="center",
                            arrowprops={"arrowstyle": "-", "lw": 0.5, "color": "0.5"}
                            if far else None)
            bb = t.get_window_extent(rend).expanded(1.04, 1.15)
            inside = (frame.x0 <= bb.x0 and bb.x1 <= frame.x1 and frame.y0 <= bb.y0
                      and bb.y1 <= frame.y1)
            if inside and not _overlaps(bb, boxes):
                placed = bb
                break
            t.remove()
        if placed is None:  # nowhere free: the first choice, overlapping
            t = ax.annotate(c.short, (c.median, y), xytext=(5, 2), textcoords="offset points",
                            fontsize=fontsize, va="center")
            placed = t.get_window_extent(rend)
        boxes.append(placed)


def plain_log_ticks(axis) -> None:
    """Log-axis tick labels as plain numbers (2, 5, 10, 20, ...), not powers of ten."""
    from matplotlib.ticker import FuncFormatter

    def minor(v: float, _pos) -> str:
        m = round(v / 10 ** math.floor(math.log10(v) + 1e-9))
        return f"{v:g}" if m in (2, 5) else ""

    axis.set_major_formatter(FuncFormatter(lambda v, _pos: f"{v:g}"))
    axis.set_minor_formatter(FuncFormatter(minor))


def log_limits(vals, pad: float = 0.25) -> tuple[float, float]:
    lo, hi = math.log10(min(vals)), math.log10(max(vals))
    span = max(hi - lo, 0.3)
    return 10 ** (lo - pad * span), 10 ** (hi + pad * span)


def pareto_plot(groups: list[Group], path: Path, key: str = "rmse_lsb") -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    n = len(groups)
    cols = 2
    rows = -(-n // cols)
    fig, axes = plt.subplots(rows, cols, figsize=(13, 5.6 * rows), squeeze=False)
    name = {"rmse_lsb": "RMSE against the truth (8-bit LSB)", "flip": "mean FLIP"}[key]
    for ax in axes.ravel()[n:]:
        ax.remove()
    todo = []
    for ax, g in zip(axes.ravel(), groups, strict=False):
        ys = [max(c.truth[key], ERROR_FLOOR) for c in g.cases]
        xs = [c.median for c in g.cases]
        ax.set_xscale("log")
        ax.set_yscale("log")
        ax.set_xlim(*log_limits(xs, 0.35))
        ax.set_ylim(*log_limits(ys, 0.3))
        plain_log_ticks(ax.xaxis)
        plain_log_ticks(ax.yaxis)
        front = sorted([c for c in g.cases if ("RMSE" if key == "rmse_lsb" else "FLIP")
                        in c.front], key=lambda c: c.median)
        fy = [max(c.truth[key], ERROR_FLOOR) for c in front]
        ax.step([c.median for c in front], fy, where="post", color="0.3", lw=1.2, zorder=1,
                label="Pareto front")
        for c, y in zip(g.cases, ys, strict=True):
            on = c in front
            ax.scatter(c.median, y, s=60 if on else 28, color=COLORS.get(c.kind, "0.4"),
                       edgecolors="black" if on else "none", linewidths=1.2, zorder=3)
        for kind in dict.fromkeys(c.kind for c in g.cases):
            ax.scatter([], [], s=28, color=COLORS.get(kind, "0.4"), label=kind)
        ax.scatter([], [], s=60, facecolors="none", edgecolors="black", label="on the front")
        ax.set_title(g.title, fontsize=10)
        ax.set_xlabel("median ms per frame (log)")
        ax.set_ylabel(f"{name} (log)")
        ax.grid(True, which="both", alpha=0.25)
        ax.legend(fontsize=7, loc="upper right", framealpha=0.85)
        todo.append((ax, g.cases, ys))
    fig.suptitle(f"Speed against accuracy: {name} against frame time; lower left is better",
                 fontsize=12)
    fig.tight_layout()
    for ax, cases, ys in todo:  # after the layout, so label boxes are where they will be
        legend = ax.get_legend()
        place_labels(ax, cases, ys)
        legend.set_zorder(5)
    fig.savefig(path, dpi=110)
    plt.close(fig)


def scaling_plot(g: Group, path: Path, xlabel: str, xfmt: Callable[[Case], str]) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    from matplotlib.ticker import NullLocator

    fig, ax = plt.subplots(figsize=(8, 5))
    sl = slopes(g)
    for name, cs in series(g).items():
        xs = np.array([c.x for c in cs])
        ys = np.array([c.median for c in cs])
        color = COLORS.get(cs[0].kind, None) if "msaa 4" not in name else "tab:red"
        a, b = np.polyfit(np.log(xs), np.log(ys), 1)
        ax.plot(xs, ys, "o-", color=color, label=f"{name}: slope {sl[name][0]:.2f} "
                f"(upper half {sl[name][1]:.2f})")
        ax.plot(xs, np.exp(b) * xs ** a, "--", color=color, lw=0.8, alpha=0.7)
    ax.set_xscale("log")
    ax.set_yscale("log")
    first = next(iter(series(g).values()))  # ticks at the measured x, labelled as in the table
    ax.set_xticks([c.x for c in first], [xfmt(c) for c in first], fontsize=8)
    ax.xaxis.set_minor_locator(NullLocator())
    plain_log_ticks(ax.yaxis)
    ax.set_xlabel(f"{xlabel} (log)")
    ax.set_ylabel("median ms per frame (log)")
    ax.set_title(f"Frame time against {g.title}\n(dashed: least-squares fit on log-log)",
                 fontsize=10)
    ax.grid(True, which="both", alpha=0.25)
    ax.legend(fontsize=8)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


# -- output ---------------------------------------------------------------------------------
def summary(g: Group, c: Case) -> dict[str, object]:
    """One CSV row (errors blank where not measured)."""
    row: dict[str, object] = {
        "group": g.name, "case": c.label.strip("`"), "series": c.series,
        "x": f"{c.x:g}", "triangles": c.info.get("triangles", ""),
        "width": c.scene["render"]["width"], "height": c.scene["render"]["height"],
        "median_ms": f"{c.median:.3f}", "p10_ms": f"{pct(c.wall, 10):.3f}",
        "p90_ms": f"{pct(c.wall, 90):.3f}",
        "ratio": f"{g.ratio(c):.3f}" if g.baseline else "",
        "cpu_median_ms": f"{c.cpu_median:.3f}",
        **{f"{k}_ms": f"{v:.3f}" for k, v in median_parts(c.parts).items() if k != "total"},
    }
    for prefix, e in (("truth", c.truth), ("same", c.same)):
        row[f"{prefix}_max_lsb"] = e.get("max_lsb", "")
        row[f"{prefix}_rmse_lsb"] = f"{e['rmse_lsb']:.4f}" if e else ""
        row[f"{prefix}_psnr_db"] = f"{e['psnr_db']:.2f}" if e else ""
        row[f"{prefix}_share_over_1lsb"] = f"{e['share_over_1lsb']:.6f}" if e else ""
        row[f"{prefix}_flip"] = f"{e['flip']:.5f}" if "flip" in e else ""
    row["pareto"] = "+".join(sorted(c.front))
    row["variant"] = c.info.get("variant", "")
    row["pipelines_compiled_after_warmup"] = c.compiled_after_warmup
    row["frames"] = len(c.wall)
    return row


def fmt_flip(e: dict) -> str:
    return f"{e['flip']:.4f}" if "flip" in e else "–"


def fmt_psnr(e: dict) -> str:
    return "∞" if math.isinf(e["psnr_db"]) else f"{e['psnr_db']:.1f}"


def choice_table(g: Group) -> list[str]:
    out = [f"### {g.title}", "",
           f"Truth: {g.truth_note} (reference {g.truth_ms / 1e3:.1f} s). Ratio to "
           f"{g.baseline.strip('`')}, the default settings.", "",
           "| case | tris | median ms | p10–p90 | ratio | max | RMSE | PSNR dB | FLIP | "
           "front | own ref: max | RMSE | >1 LSB |",
           "|---|---:|---:|---:|---:|---:|---:|---:|---:|---|---:|---:|---:|"]
    for c in g.cases:
        t, s = c.truth, c.same
        front = ", ".join(sorted(c.front)) or ""
        name = f"**{c.label}**" if c.front else c.label
        out.append(f"| {name} | {c.info['triangles']:,} | {c.median:.2f} | "
                   f"{pct(c.wall, 10):.1f}–{pct(c.wall, 90):.1f} | {g.ratio(c):.2f}× | "
                   f"{t['max_lsb']} | {t['rmse_lsb']:.2f} | {fmt_psnr(t)} | {fmt_flip(t)} | "
                   f"{front} | {s['max_lsb']} | {s['rmse_lsb']:.2f} | "
                   f"{100 * s['share_over_1lsb']:.2f} % |")
    return out


def specialize_table(groups: list[Group]) -> list[str]:
    out = ["| scene | shading | specialised ms | ubershader ms | ratio (wall) | ratio (CPU) | "
           "max Δ (LSB) |", "|---|---|---:|---:|---:|---:|---:|"]
    for g in groups:
        for sh in ("gouraud", "phong"):
            s, u = g.get(f"{sh}, specialised"), g.get(f"{sh}, ubershader")
            d = int(np.abs(s.image.astype(np.int16) - u.image).max())
            out.append(f"| {g.title} | {sh} | {s.median:.2f} | {u.median:.2f} | "
                       f"**{u.median / s.median:.2f}×** | {u.cpu_median / s.cpu_median:.2f}× | "
                       f"{d} |")
    return out


def scaling_table(g: Group, xname: str, xfmt: Callable[[Case], str]) -> list[str]:
    ss = series(g)
    names = list(ss)
    out = [f"| {xname} | " + " | ".join(f"{n} ms" for n in names) + " |",
           "|---:|" + "---:|" * len(names)]
    for i in range(len(ss[names[0]])):
        out.append(f"| {xfmt(ss[names[0]][i])} | "
                   + " | ".join(f"{ss[n][i].median:.2f}" for n in names) + " |")
    sl = slopes(g)
    out.append("| **slope** (all / upper half) | "
               + " | ".join(f"**{sl[n][0]:.2f}** / {sl[n][1]:.2f}" for n in names) + " |")
    return out


def front_sentence(g: Group) -> str:
    rm = sorted((c for c in g.cases if "RMSE" in c.front), key=lambda c: c.median)
    fl = sorted((c for c in g.cases if "FLIP" in c.front), key=lambda c: c.median)
    s = (f"- **{g.title}**: RMSE front, fastest to most accurate: "
         + " → ".join(f"{c.label} ({c.median:.1f} ms, {c.truth['rmse_lsb']:.2f})" for c in rm))
    if fl:
        s += "; FLIP front: " + " → ".join(f"{c.label}" for c in fl)
    return s + "."


def observations(choices: list[Group], spec: list[Group], scaling: list[Group]) -> list[str]:
    """Sentences derived from the measured numbers, so that a rerun keeps them true."""
    out = []
    sph = next((g for g in choices if g.name == "icosphere"), None)
    for g in choices:
        if g.name == "layers":
            continue
        base = g.get(g.baseline)
        pfx = g.baseline.removesuffix("phong")
        x4 = g.get(f"{pfx}phong, msaa 4")
        f16, f64 = g.get(f"{pfx}phong, f16"), g.get(f"{pfx}phong, f64")
        flat, gour = g.get(f"{pfx}flat"), g.get(f"{pfx}gouraud")
        out.append(
            f"- **{g.title}**, from the default ({base.label}: {base.median:.1f} ms, RMSE "
            f"{base.truth['rmse_lsb']:.2f} against the truth, {base.same['rmse_lsb']:.2f} "
            f"against its own reference): msaa 4 costs {x4.median / base.median:.2f}× and takes "
            f"the RMSE to {x4.truth['rmse_lsb']:.2f}; flat costs {g.ratio(flat):.2f}× "
            f"(RMSE {flat.truth['rmse_lsb']:.2f}), Gouraud {g.ratio(gour):.2f}× "
            f"(RMSE {gour.truth['rmse_lsb']:.2f}); f16 costs {g.ratio(f16):.2f}× and is off by "
            f"up to {f16.same['max_lsb']} LSB from its own reference, f64 costs "
            f"{g.ratio(f64):.2f}× for a max of {f64.same['max_lsb']} LSB (f32: "
            f"{base.same['max_lsb']}).")
    if sph is not None:
        subs = sorted({int(c.label.split(":")[0].split()[1]) for c in sph.cases})
        parts = []
        for sh in SHADINGS:
            parts.append(f"{sh} " + " / ".join(
                f"{sph.get(f'sub {k}: {sh}').truth['rmse_lsb']:.2f}" for k in subs))
        out.append(f"- Tessellation (icosphere subdivisions {' / '.join(map(str, subs))}, RMSE "
                   f"against the truth, msaa 1): " + "; ".join(parts) + ". At msaa 1 the "
                   "silhouette's aliasing against the 4-sample truth sets a floor that no "
                   "shading choice removes; the msaa 4 rows show the shading error alone.")
    oit = next((g for g in choices if g.name == "layers"), None)
    if oit is not None:
        exact = oit.get("`exact`")
        good = [c for c in oit.cases if c.truth["share_over_1lsb"] <= 1e-4]
        fastest = min(good, key=lambda c: c.median) if good else None
        s = ("- **Transparency** (16 layers): " + ", ".join(
            f"{c.label} {c.median:.1f} ms / RMSE {c.truth['rmse_lsb']:.2f}" for c in oit.cases))
        if fastest is not None:
            s += (". Modes that match the exact reference (≤ 0.01 % of pixels off by more than "
                  "1 LSB): " + ", ".join(f"{c.label} ({c.median / exact.median:.2f}× `exact`)"
                                        for c in sorted(good, key=lambda c: c.median))
                  + f"; the fastest of them is {fastest.label}")
        out.append(s + ".")
    for g in spec:
        r = [g.get(f"{sh}, ubershader").median / g.get(f"{sh}, specialised").median
             for sh in ("gouraud", "phong")]
        out.append(f"- Specialisation, {g.title}: the ubershader takes {r[0]:.2f}× (Gouraud) "
                   f"and {r[1]:.2f}× (Phong) the specialised pipeline's time.")
    for g in scaling:
        sl = slopes(g)
        steep = []
        for n, cs in series(g).items():  # the steepest step between neighbouring points
            i = max(range(1, len(cs)), key=lambda i: math.log(cs[i].median / cs[i - 1].median)
                    / math.log(cs[i].x / cs[i - 1].x))
            xf = SCALING_X[g.name][1]
            steep.append(f"{n} {xf(cs[i - 1])} → {xf(cs[i])} (×{cs[i].x / cs[i - 1].x:g} "
                         f"costs ×{cs[i].median / cs[i - 1].median:.2f})")
        out.append(f"- Scaling with {g.title}: slopes " + ", ".join(
            f"{n} {a:.2f} (upper half {b:.2f})" for n, (a, b) in sl.items())
            + "; steepest step: " + ", ".join(steep) + ".")
    return out


NOTE = (
    "*median ms*: median wall time of `Renderer.render` (scene dict in, 8-bit numpy image out), "
    "p10–p90 beside it; *ratio*: to the group's default case, measured in the same interleaved "
    "rounds. Errors over all pixels of the 8-bit linear RGB output, in LSB (1/255): *max*, "
    "*RMSE*, *PSNR* = 20·log10(255 / RMSE), *FLIP* the mean FLIP (flip-evaluator, LDR, default "
    "67 ppd) of the two images sRGB-encoded. The first error block is against the group's "
    "**truth**, a float64 reference image of the most faithful settings (per-fragment "
    "Blinn–Phong, local viewer, exact 4 samples, the finest tessellation), so it counts what a "
    "choice gives up (tessellation, interpolation, aliasing, a different specular or viewer "
    "model, precision); *own ref* is against the reference rendered with the case's own "
    "settings (msaa 4 cases against its exact 4-sample rasteriser), so it counts only what "
    "the GPU gets wrong. The reference ignores `precision`, so f16 / f64 differ from f32 only "
    "on the GPU side. *front*: on the Pareto front of time against RMSE (or FLIP) against the "
    "truth: no other case of the group is both faster and more accurate; **bold** cases are "
    "on a front."
)


SCALING_X = {  # axis name, how an x value is written
    "scaling/triangles": ("triangles", lambda c: f"{int(c.x):,}"),
    "scaling/pixels": ("pixels", lambda c: f"{math.isqrt(int(c.x))}² ({int(c.x):,})"),
    "scaling/lights": ("point lights", lambda c: f"{int(c.x)}"),
}


def markdown(choices: list[Group], spec: list[Group], scaling: list[Group], meta: dict,
             pngs: dict[str, str]) -> str:
    out = ["# Speed against accuracy: the measured trade", ""]
    out += [f"- {k}: {v}" for k, v in meta.items()]
    out += ["", "`wgpu-shade bench` runs the same (`--quick` for a smoke run, `--sections` for "
            "a part). Every choice a scene can make, timed and compared with the float64 reference "
            "renderer; what specialised pipelines save; how frame time grows with triangles, "
            "pixels and lights. Lighting: `benchmarks/core.py`'s 4 point lights and Blinn–Phong "
            "material, camera at distance 3, the mesh fitted into the unit sphere."]
    if choices:
        out += ["", "## Choices: time against error", "", NOTE, ""]
        if "pareto" in pngs:
            out += [f"![Pareto fronts]({pngs['pareto']})", "",
                    f"[Pareto plot: RMSE against the truth]({pngs['pareto']})"
                    + (f" · [the same with FLIP]({pngs['pareto_flip']})"
                       if "pareto_flip" in pngs else ""), ""]
        for g in choices:
            out += [*choice_table(g), ""]
        if flip_evaluator is None:
            out += ["FLIP: flip-evaluator is not installed (`pip install flip-evaluator`); the "
                    "column is left out.", ""]
        out += ["### Where the Pareto front lies", "", *[front_sentence(g) for g in choices]]
    if spec:
        out += ["", "## Only what a scene requires: specialised pipeline against the ubershader",
                "", f"The same scene (icosphere of 20,480 triangles, {SCALING_SIZE}²) through "
                "the pipeline specialised to it and through `render.specialize: false` "
                "(`HAS_POSITIONAL`, `HAS_DIRECTIONAL`, `HAS_SPOT`, every attenuation form and "
                "`USE_SPECULAR` switched on; the per-light data then decides; fog mode, "
                "two-sided lighting, viewer, specular model and clamping stay specialised, see "
                "`wgpu_shade/plan.py`). *ratio*: "
                "ubershader / specialised medians, interleaved; *max Δ*: the largest difference "
                "between the two images (they should agree).", "", *specialize_table(spec)]
    if scaling:
        out += ["", "## How cost grows", "",
                "Median ms per frame; *slope*: least squares of log(ms) on log(x) over every "
                "point, and over the upper half of x (at least 3 points), where the fixed cost "
                "per frame (≈1 ms of Python, the readback) weighs least. A slope of 1 is linear "
                "growth."]
        for g in scaling:
            xname, xfmt = SCALING_X[g.name]
            out += ["", f"### {g.title}", ""]
            key = g.name.split("/")[1]
            if key in pngs:
                out += [f"![{xname}]({pngs[key]})", ""]
            out += scaling_table(g, xname, xfmt)
    out += ["", "## Observations", "", *observations(choices, spec, scaling)]
    return "\n".join(out) + "\n"


def write_csv(path: Path, groups: list[Group]) -> None:
    table = [summary(g, c) for g in groups for c in g.cases]
    names = list(dict.fromkeys(k for row in table for k in row))
    with open(path, "w", newline="") as fh:
        w = csv.DictWriter(fh, fieldnames=names, restval="")
        w.writeheader()
        w.writerows(table)


SECTIONS = ("choices", "specialize", "scaling")


def main(argv: list[str] | None = None, prog: str | None = None) -> None:
    ap = argparse.ArgumentParser(prog=prog, description=__doc__.splitlines()[0])
    ap.add_argument("--frames", type=int, default=20, help="timed frames per case (>= 15)")
    ap.add_argument("--warmup", type=int, default=3, help="untimed frames per case (>= 3)")
    ap.add_argument("--size", type=int, default=SIZE, help="image size of the choices")
    ap.add_argument("--sections", nargs="+", choices=SECTIONS, default=list(SECTIONS))
    ap.add_argument("--quick", action="store_true",
                    help="smoke run: 128², 3 frames, 1 warm-up, small ranges, truth of 5 "
                         "subdivisions; writes nothing unless --out is given")
    ap.add_argument("--out", type=Path, default=None,
                    help="where tradeoff.md / .csv / *.png go (default docs/benchmarks)")
    args = ap.parse_args(argv)
    truth_sub, subs, tri_subs = TRUTH_SUBDIVISIONS, SUBDIVISIONS, TRIANGLE_SUBDIVISIONS
    sizes, counts = PIXEL_SIZES, LIGHT_COUNTS
    if args.quick:
        args.frames, args.warmup, args.size = 3, 1, 128
        truth_sub, subs, tri_subs = 5, (1, 3), (3, 4, 5)
        sizes, counts = (128, 256, 512), (1, 4, 16)
    elif args.frames < 15 or args.warmup < 3:
        ap.error("a full run needs --frames >= 15 and --warmup >= 3 (or use --quick)")
    out_dir = args.out or (None if args.quick else ROOT / "docs" / "benchmarks")

    t0 = time.perf_counter()

    def log(msg: str) -> None:
        print(f"[{time.perf_counter() - t0:6.0f} s] {msg}", file=sys.stderr, flush=True)

    choices = choice_groups(args.size, subs, truth_sub) if "choices" in args.sections else []
    spec = specialize_groups(SCALING_SIZE if not args.quick else 256) \
        if "specialize" in args.sections else []
    scaling = scaling_groups(tri_subs, sizes, counts) if "scaling" in args.sections else []
    refs = References(log)
    for g in choices:  # references first, so they do not disturb the timing
        refs.get(g.truth)
        for c in g.cases:
            refs.get(c.scene)
        log(f"{g.name}: references done ({refs.total_s:.0f} s so far)")
    for g in [*choices, *spec, *scaling]:
        measure(g, args.frames, args.warmup, log)
    for g in choices:
        judge(g, refs)
    meta = run_header(
        adapter_name(Renderer().info),
        command=prog.split() + (argv if argv is not None else sys.argv[1:]) if prog else None,
        frames=f"{args.frames} timed + {args.warmup} warm-up per case, the cases of a group "
               f"interleaved frame by frame (order reversed every other round)",
        sizes=f"choices {args.size}², specialize / triangles / lights {SCALING_SIZE}²",
        **{"reference time": f"{refs.total_s:.0f} s for {len(refs.ms)} reference images",
           "run time": f"{time.perf_counter() - t0:.0f} s"})
    pngs: dict[str, str] = {}
    if out_dir is not None:
        out_dir.mkdir(parents=True, exist_ok=True)
        if choices:
            pareto_plot(choices, out_dir / "tradeoff_pareto.png")
            pngs["pareto"] = "tradeoff_pareto.png"
            if flip_evaluator is not None:
                pareto_plot(choices, out_dir / "tradeoff_pareto_flip.png", key="flip")
                pngs["pareto_flip"] = "tradeoff_pareto_flip.png"
        for g in scaling:
            key = g.name.split("/")[1]
            xname, xfmt = SCALING_X[g.name]
            if g.name == "scaling/pixels":
                xfmt = lambda c: f"{math.isqrt(int(c.x))}²"
            scaling_plot(g, out_dir / f"tradeoff_{key}.png", xname, xfmt)
            pngs[key] = f"tradeoff_{key}.png"
        meta["run time"] = f"{time.perf_counter() - t0:.0f} s"
    md = markdown(choices, spec, scaling, meta, pngs)
    print(md)
    if out_dir is not None:
        (out_dir / "tradeoff.md").write_text(md)
        write_csv(out_dir / "tradeoff.csv", [*choices, *spec, *scaling])
        log(f"wrote {out_dir / 'tradeoff.md'}, tradeoff.csv and {len(pngs)} PNGs")


if __name__ == "__main__":
    main()
