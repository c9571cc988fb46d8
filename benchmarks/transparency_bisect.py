"""Where the transparent frame's time goes: ``layers(16)`` at 512x512, ``weighted`` and
``exact``, each against variants of itself with one part of the work taken out or swapped.

A variant is a scratch copy of ``wgsl/`` with one text replacement (the renderer reads its
shaders from ``wgpu_shade.plan.structs.wgsl_dir()``, pointed at the copy while the variant's own
``Renderer`` compiles its pipelines), or the same shaders on a device whose feature list is
narrowed (the fallback paths).  Every variant renders the same scene; all of a mode's variants
are timed in one process, interleaved in blocks (the order reversed every other round).  The
variants are measurements only: most of them draw a wrong picture (the "max LSB" column says how
wrong against the real one).  Rows are ``Renderer.render`` wall and process-CPU medians and
minima; with ``LP_NUM_THREADS=1`` lavapipe rasterizes on one thread, so CPU time is the work
done and less noisy on a loaded machine.

    PYTHONPATH=. python benchmarks/transparency_bisect.py                 # both modes
    LP_NUM_THREADS=1 PYTHONPATH=. python benchmarks/transparency_bisect.py --frames 30
"""

from __future__ import annotations

import argparse
import os
import shutil
import statistics
import sys
import tempfile
from dataclasses import dataclass
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parent.parent
if str(ROOT) not in sys.path:
    sys.path.insert(0, str(ROOT))

import wgpu_shade.gpu.shaders as shaders  # noqa: E402
import wgpu_shade.plan.structs as structs  # noqa: E402
from benchmarks.common import load_average  # noqa: E402
from benchmarks.core import interleaved  # noqa: E402
from tests.oit_scenes import layers  # noqa: E402
from wgpu_shade import Renderer  # noqa: E402

SIZE, LAYERS, ALPHA = 512, 16, 0.5


@dataclass(frozen=True)
class Variant:
    name: str
    patches: tuple[tuple[str, str, str], ...] = ()  # (wgsl file, old text, new text)
    without: frozenset[str] = frozenset()  # device features taken away


RESOLVE_HEAD = "    // gather the list sorted (insertion as it is walked), depths in registers\n"
LIGHTING = ("mesh.wgsl", "    let lit = light_parts(f.eye_position, n, m, f.color);",
            "    let lit = Lit(vec4<f32>(m.diffuse.rgb * (0.5 + 0.5 * n.z), m.alpha), "
            "vec3<f32>(0.0));")
COLLECT = ("oit_exact.wgsl", "    let k = alloc_node();\n",
           "    if (c.r + c.g + c.b + c.a < -1.0) { put_pair(0u, 1u, 1u); }\n"
           "    let k = arrayLength(&nodes);\n")  # k past the pool: nothing allocated or stored
VARIANTS = {
    "weighted": [
        Variant("as it is"),
        Variant("lighting: a trivial one (N.z times the diffuse colour)", (LIGHTING,)),
        Variant("weight function: alpha only", (
            ("oit_weighted.wgsl", "    let w = oit_weight(c.a, eye_depth, window_depth);",
             "    let w = c.a * frame.oit_weight.z;"),)),
        Variant("composite: a constant colour, no texture reads", (
            ("composite.wgsl", "    let accum = textureLoad(accum_tex, p, 0);",
             "    if (p.x >= 0) { return vec4<f32>(0.1, 0.1, 0.1, 0.5); }\n"
             "    let accum = textureLoad(accum_tex, p, 0);"),)),
    ],
    "exact": [
        Variant("as it is"),
        Variant("lighting: a trivial one (N.z times the diffuse colour)", (LIGHTING,)),
        Variant("resolve: a constant colour where a list starts (no walk, no sort)", (
            ("composite.wgsl", RESOLVE_HEAD,
             "    if (head != 0u) { return vec4<f32>(0.25, 0.25, 0.25, 0.5); }\n"),)),
        Variant("resolve: lists composited as walked (no sort)", (
            ("composite.wgsl", RESOLVE_HEAD,
             "    { var c = vec3<f32>(0.0); var t = 1.0;\n"
             "      for (var i = head; i != 0u; i = node_next(i - 1u, words)) {\n"
             "          let f = node_color(i - 1u, full); c += t * f.a * f.rgb; t *= 1.0 - f.a; }\n"
             "      return vec4<f32>(c, 1.0 - t); }\n"),)),
        Variant("collect: no node allocated or stored (shading kept)", (COLLECT,)),
        Variant("collect: one atomicAdd per fragment (no subgroups)",
                without=frozenset({"subgroup"})),
        Variant("collect: 32-bit node stores (no shader-int64)",
                without=frozenset({"shader-int64"})),
        Variant("collect: both fallbacks (the layout of before, plus a word)",
                without=frozenset({"subgroup", "shader-int64"})),
    ],
}


def shader_copy(patches: tuple[tuple[str, str, str], ...]) -> Path:
    d = Path(tempfile.mkdtemp(prefix="wgsl_bisect_")) / "wgsl"
    shutil.copytree(structs.wgsl_dir(), d)
    for name, old, new in patches:
        text = (d / name).read_text()
        if old not in text:
            raise SystemExit(f"variant patch does not apply to {name}: {old!r}")
        (d / name).write_text(text.replace(old, new))
    return d


def renderer_for(v: Variant, scene: dict) -> tuple[Renderer, np.ndarray]:
    """A Renderer whose pipelines were compiled from the variant's shaders."""
    real = structs.wgsl_dir
    d = shader_copy(v.patches)
    structs.wgsl_dir = lambda: d
    shaders.wgsl_source.cache_clear()  # the sources are read once a process: read the copy's
    try:
        r = Renderer()
        r.features = r.features - v.without
        img = r.render(scene)
        r.render(scene)
    finally:
        structs.wgsl_dir = real
        shaders.wgsl_source.cache_clear()
    return r, img.color


def bisect(mode: str, frames: int, warmup: int, block: int) -> list[str]:
    scene = layers(LAYERS, ALPHA, SIZE, mode)
    fns, images = {}, {}
    for v in VARIANTS[mode]:
        r, images[v.name] = renderer_for(v, scene)
        fns[v.name] = lambda r=r: r.render(scene)
    wall, cpu = interleaved(fns, frames, warmup, block)
    base = VARIANTS[mode][0].name
    out = [f"### `{mode}`", "",
           "| variant | ms | min ms | CPU ms | min CPU ms | CPU − as it is | max LSB |",
           "|---|---:|---:|---:|---:|---:|---:|"]
    for name in fns:
        lsb = int(np.abs(images[name].astype(int) - images[base].astype(int)).max())
        out.append(f"| {name} | {statistics.median(wall[name]):.2f} | {min(wall[name]):.2f} | "
                   f"{statistics.median(cpu[name]):.2f} | {min(cpu[name]):.2f} | "
                   f"{statistics.median(cpu[name]) - statistics.median(cpu[base]):+.2f} | "
                   f"{lsb} |")
    return out + [""]


def main(argv: list[str] | None = None) -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--modes", nargs="+", default=list(VARIANTS), choices=list(VARIANTS))
    ap.add_argument("--frames", type=int, default=20)
    ap.add_argument("--warmup", type=int, default=2)
    ap.add_argument("--block", type=int, default=3)
    args = ap.parse_args(argv)
    load0 = load_average()
    out = [f"layers({LAYERS}) at {SIZE}×{SIZE}; {args.frames} frames a variant, blocks of "
           f"{args.block}; LP_NUM_THREADS={os.environ.get('LP_NUM_THREADS', 'default')}", ""]
    for mode in args.modes:
        out += bisect(mode, args.frames, args.warmup, args.block)
    out.append(f"load average {load0:.1f} at the start, {load_average():.1f} at the end")
    print("\n".join(out))


if __name__ == "__main__":
    main()
