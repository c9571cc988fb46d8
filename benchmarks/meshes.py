"""Cost per mesh: N unit cubes as N separate meshes against the same cubes merged into one inline
mesh (the same triangles, the same pixels), in one process.

The scene: a 10 x 10 x 10 grid (or N cubes of it) of unit cubes, 512 x 512, 4 point lights,
Phong shading.  "separate" is N ``{"primitive": "cube"}`` meshes, each with its own translate
(drawn as instances of one draw); "one draw each" the same scene with ``Renderer.instancing``
off (a draw call a mesh); "merged" is one inline mesh holding every cube's 24 vertices and 12
triangles, translated.
Timed: ``Renderer.render`` of a parsed Scene (``prepare`` / ``encode`` / ``gpu_and_readback``
from ``Image.info["ms"]``), and apart from it the pydantic parse of the scene's dict
(``Scene.parse``), in blocks of frames that alternate between the two forms; medians.

    PYTHONPATH=. python benchmarks/meshes.py            # writes docs/benchmarks/meshes.{md,png}
    PYTHONPATH=. python benchmarks/meshes.py --quick    # smoke run, writes nothing
"""

from __future__ import annotations

import argparse
import json
import os
import statistics
import subprocess
import sys
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parent.parent
# WGPU_SHADE_BENCH_TREE: time another checkout's package (--before runs it so)
TREE = Path(os.environ.get("WGPU_SHADE_BENCH_TREE", str(ROOT)))
if str(TREE) not in sys.path:
    sys.path.insert(0, str(TREE))

from wgpu_shade import Renderer, Scene  # noqa: E402

COUNTS = (10, 100, 1000, 3000)
TARGET = 1.5  # issue 14: 1000 separate cubes at most this times the merged mesh
SIZE = 512


def _offsets(n: int) -> np.ndarray:
    """Cube centres on a grid 2 apart (the cubes are 1 wide), 10 a row, 100 a layer, centred on
    the origin."""
    k = np.arange(n)
    grid = np.stack([k % 10, (k // 10) % 10, k // 100], 1).astype(np.float64)
    return 2.0 * (grid - grid.max(0) / 2)


def _base(n: int) -> dict:
    depth = 2.0 * (max(n - 1, 0) // 100)
    return {
        "camera": {"eye": [16.0, 14.0, 34.0 + depth], "center": [0, 0, 0], "fovy": 45,
                   "near": 1.0, "far": 200.0},
        "render": {"width": SIZE, "height": SIZE, "shading": "phong"},
        "lights": [{"position": [12 * np.cos(a), 14.0, 12 * np.sin(a) + 20, 1.0],
                    "diffuse": [0.5, 0.5, 0.5], "specular": [0.4, 0.4, 0.4]}
                   for a in (0.0, 1.6, 3.2, 4.8)],
        "materials": {"m": {"diffuse": [0.8, 0.5, 0.3], "specular": [0.5, 0.5, 0.5],
                            "shininess": 30}},
    }


def separate(n: int) -> dict:
    """N cube primitives, one mesh each."""
    d = _base(n)
    d["meshes"] = [{"primitive": "cube", "size": 1.0, "material": "m",
                    "transform": {"translate": [float(x) for x in o]}} for o in _offsets(n)]
    return d


def colours(n: int) -> np.ndarray:
    """A colour a cube, seeded: (n, 3)."""
    return np.random.default_rng(3).uniform(0.05, 1.0, (n, 3)).round(4)


def distinct(n: int) -> dict:
    """N cube primitives, each its own inline material (ambient = diffuse = its colour)."""
    d = separate(n)
    spec = {"specular": [0.5, 0.5, 0.5], "shininess": 30}
    for mesh, c in zip(d["meshes"], colours(n).tolist(), strict=True):
        mesh["material"] = {"ambient": c, "diffuse": c, **spec}
    return d


def merged_coloured(n: int) -> dict:
    """The merged mesh with each cube's colour on its vertices (GL's colour material: ambient
    and diffuse): the pixels of ``distinct`` within 1 LSB."""
    d = merged(n)
    k = len(unit_cube()[0])
    d["meshes"][0]["colors"] = np.repeat(np.c_[colours(n), np.ones(n)], k, axis=0).tolist()
    return d


def unit_cube() -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The cube primitive's own vertices, normals and faces (assets.geometry)."""
    from wgpu_shade.assets.geometry import build
    from wgpu_shade.scene import Mesh

    md = build(Mesh(primitive="cube", size=1.0))
    return md.positions, md.normals, md.faces


def merged(n: int) -> dict:
    """The same cubes as one inline mesh (each cube's vertices moved to its centre)."""
    pos, nrm, faces = unit_cube()
    offs = _offsets(n)
    d = _base(n)
    d["meshes"] = [{
        "vertices": (pos[None] + offs[:, None]).reshape(-1, 3).tolist(),
        "normals": np.tile(nrm, (n, 1)).tolist(),
        "faces": (faces[None] + len(pos) * np.arange(n)[:, None, None]).reshape(-1, 3).tolist(),
        "material": "m",
    }]
    return d


def _frames(r: Renderer, scene: Scene, k: int) -> list[dict[str, float]]:
    out = []
    for _ in range(k):
        t, main, cpu = time.perf_counter(), time.thread_time(), time.process_time()
        img = r.render(scene)
        ms = dict(img.info["ms"])
        ms["wall"] = 1e3 * (time.perf_counter() - t)
        # CPU time: this thread's (Python, wgpu-py) and the process's (with lavapipe's
        # threads): less swayed by other processes than wall time on a busy machine
        ms["cpu_main"] = 1e3 * (time.thread_time() - main)
        ms["cpu_all"] = 1e3 * (time.process_time() - cpu)
        if "draw_calls" in img.info:  # (trees before instancing do not count them)
            ms["draws"] = float(img.info["draw_calls"])
        out.append(ms)
    return out


# the forms: (scene builder, Renderer.instancing); "one draw each" is the separate scene with
# instancing off (a draw call a mesh, as before instancing), when the tree has the switch
FORMS = {"separate": (separate, True), "one draw each": (separate, False),
         "merged": (merged, True), "distinct materials": (distinct, True),
         "merged, vertex colours": (merged_coloured, True)}
BASE = {"distinct materials": "merged, vertex colours"}  # what a form's ratio divides by


def measure(r: Renderer, n: int, blocks: int, per_block: int) -> dict[str, dict[str, float]]:
    """{form: {part: median ms}} for n cubes, the forms' blocks alternating."""
    # (a tree before instancing has no such switch)
    switch = hasattr(type(r), "instancing") or "instancing" in vars(r)
    forms = {k: v for k, v in FORMS.items() if v[1] or switch}
    dicts = {k: build(n) for k, (build, _) in forms.items()}
    scenes = {k: Scene.parse(v) for k, v in dicts.items()}

    def frames(k: str, count: int) -> list[dict[str, float]]:
        if not switch:
            return _frames(r, scenes[k], count)
        r.instancing = forms[k][1]
        try:
            return _frames(r, scenes[k], count)
        finally:
            r.instancing = True

    for k in scenes:  # warm: pipelines, meshes
        frames(k, 2)
    rows: dict[str, list[dict[str, float]]] = {k: [] for k in scenes}
    for _ in range(blocks):
        for k in scenes:
            t = time.perf_counter()
            Scene.parse(dicts[k])
            parse = 1e3 * (time.perf_counter() - t)
            for row in frames(k, per_block):
                rows[k].append({**row, "parse": parse})
    return {k: {p: statistics.median(x[p] for x in v) for p in v[0]} for k, v in rows.items()}


def _plot(scaling: dict[int, dict], path: Path) -> None:
    """Over the mesh count: each form's total, and the separate form's parts."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    ns = sorted(scaling)
    fig, (ax, bx) = plt.subplots(1, 2, figsize=(11, 4.4), dpi=110)
    styles = {"separate": "o-", "one draw each": "v-.", "merged": "s--",
              "distinct materials": "D-", "merged, vertex colours": "x--"}
    for form, style in styles.items():
        have = [n for n in ns if form in scaling[n]]
        if have:
            ax.plot(have, [scaling[n][form]["total"] for n in have], style,
                    label=f"{form}: total")
    ax.plot(ns, [scaling[n]["separate"]["parse"] for n in ns], "^:",
            label="separate: Scene.parse (not in total)")
    ax.set_title("total a frame")
    for part, style, color in (("prepare", "o", "tab:blue"), ("encode", "v", "tab:green"),
                               ("gpu_and_readback", "s", "tab:purple")):
        for form, dash in (("separate", "-"), ("merged", "--")):
            bx.plot(ns, [scaling[n][form][part] for n in ns], style + dash, color=color,
                    label=f"{form}: {part}", alpha=1.0 if form == "separate" else 0.55)
    bx.set_title("its parts: separate (solid) and merged (dashed)")
    for a in (ax, bx):
        a.set_xscale("log")
        a.set_yscale("log")
        a.set_xlabel("meshes (unit cubes)")
        a.set_ylabel("ms (median)")
        a.grid(True, which="both", alpha=0.3)
        a.legend(fontsize=7)
    fig.suptitle(f"Cost per mesh: N cubes as N meshes or as one merged mesh, {SIZE}²")
    fig.tight_layout()
    fig.savefig(path)


def _before(tree: Path, argv: list[str]) -> dict[int, dict]:
    """The same run with ``tree``'s package, in a new process (before, then this tree)."""
    out = Path(os.environ.get("TMPDIR", "/tmp")) / f"meshes-before-{os.getpid()}.json"
    env = {**os.environ, "WGPU_SHADE_BENCH_TREE": str(tree), "PYTHONPATH": str(tree)}
    subprocess.run([sys.executable, __file__, *argv, "--json", str(out)], env=env, check=True,
                   cwd=tree, timeout=1800)
    data = json.loads(out.read_text())
    out.unlink()
    return {int(k): v for k, v in data.items()}


def _table(scaling: dict[int, dict]) -> list[str]:
    parts = ("parse", "prepare", "encode", "gpu_and_readback", "total", "cpu_main", "cpu_all")
    head = " | ".join(f"{p} (ms)" for p in parts)
    lines = [f"| cubes | form | draws | {head} | / merged: total | cpu_main | cpu_all |",
             "|---:|---|" + "---:|" * (len(parts) + 4)]
    for n in sorted(scaling):
        for form, row in scaling[n].items():
            one = scaling[n].get(BASE.get(form, "merged"), scaling[n]["merged"])
            cells = " | ".join([f"{row['draws']:.0f}" if "draws" in row else ""]
                               + [f"{row[p]:.1f}" if p in row else "" for p in parts])
            ratios = " | ".join(f"{row[p] / one[p]:.2f}" if p in row else ""
                                for p in ("cpu_main", "cpu_all"))
            ratios = (f"**{row['total'] / one['total']:.2f}** | {ratios}"
                      if not form.startswith("merged") else " | | ")
            lines.append(f"| {n} | {form} | {cells} | {ratios} |")
    return lines


def main(argv: list[str] | None = None) -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--blocks", type=int, default=6, help="alternating blocks per form")
    ap.add_argument("--frames", type=int, default=5, help="frames a block")
    ap.add_argument("--counts", type=int, nargs="+", default=list(COUNTS))
    ap.add_argument("--quick", action="store_true", help="1 block of 2 frames, writes nothing")
    ap.add_argument("--out", type=Path, default=None)
    ap.add_argument("--before", type=Path, help="another checkout, timed first in its own "
                                                "process")
    ap.add_argument("--json", type=Path, help=argparse.SUPPRESS)
    args = ap.parse_args(argv)
    if args.quick:
        args.blocks, args.frames = 1, 2
    load0 = os.getloadavg()[0]
    before = None
    if args.before:
        own = ["--blocks", str(args.blocks), "--frames", str(args.frames), "--counts",
               *map(str, args.counts)]
        before = _before(args.before.resolve(), own)
    r = Renderer()
    scaling = {}
    for n in args.counts:
        scaling[n] = measure(r, n, args.blocks, args.frames)
        print(n, {k: round(v["total"], 1) for k, v in scaling[n].items()}, flush=True)
    if args.json:
        args.json.write_text(json.dumps(scaling))
        return
    table = _table(scaling)
    if before is not None:
        table = ["After (this tree):", "", *table, "", f"Before ({args.before}, its own "
                 "process just before):", "", *_table(before)]
    print("\n".join(table))
    load = (f"load average {load0:.1f} at the start, {os.getloadavg()[0]:.1f} at the end "
            f"({os.cpu_count()} CPUs)")
    print(load)
    out = args.out or (None if args.quick else ROOT / "docs" / "benchmarks")
    if out is None:
        return
    out.mkdir(parents=True, exist_ok=True)
    _plot(scaling, out / "meshes.png")
    (out / "meshes.md").write_text(
        "# Cost per mesh\n\n"
        f"`python {' '.join(sys.argv)}` ({time.strftime('%Y-%m-%d %H:%M %Z')}, adapter "
        f"{r.info.get('device')}; {load}).\n\n"
        f"N unit cubes on a grid, {SIZE}x{SIZE}, 4 point lights, Phong: as N `cube` meshes "
        "(separate: drawn as instances of one draw call), the same with "
        "`Renderer.instancing = False` (one draw each: a draw call a mesh) or as one inline "
        "mesh holding the same triangles (merged). One process, "
        f"{args.blocks} blocks of {args.frames} frames alternating between the forms; "
        "medians; `draws`: draw calls a frame (`Image.info['draw_calls']`). "
        "`parse` is `Scene.parse` of the scene's dict (pydantic), timed apart from "
        "the frame; `prepare`, `encode`, `gpu_and_readback` and `total` are "
        "`Image.info['ms']` of `Renderer.render` given the parsed Scene; `cpu_main` is the "
        "rendering thread's CPU time (Python, wgpu-py), `cpu_all` the process's (lavapipe's "
        "threads too): on a busy machine these move less than wall time. Target: 1000 "
        f"separate cubes at most {TARGET}x the merged mesh.\n\n"
        + "\n".join(table) + "\n\n![scaling over the mesh count](meshes.png)\n")


if __name__ == "__main__":
    main()
