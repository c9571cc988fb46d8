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
    LP_NUM_THREADS=1 PYTHONPATH=. python benchmarks/transparency_bisect.py --modes exact-tried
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

# The resolve's insertion sort and the bit-identical alternatives to it that were tried (each
# draws the same bits: max LSB 0).  Mode "exact"; --modes exact-tried.  GATHER and INSERTION
# are cut from the shipped composite.wgsl, so the variants patch what ships.
def _cut(text: str, start: str, end: str) -> str:
    """``text`` from the line that begins with ``start`` up to the one that begins with ``end``."""
    a = text.index(start)
    return text[a:text.index(end, a)]


_RESOLVE = (structs.wgsl_dir() / "composite.wgsl").read_text()
GATHER = _cut(_RESOLVE, "    var depths: array<f32, MAX_SORTED>;", "    var c = vec3<f32>(0.0);")
INSERTION = _cut(GATHER, "            var j = n;", "        }\n        n++;")
COMPOSITE_SORTED = "            let f = node_color(order[i], full);\n"


def _sub(text: str, *pairs: tuple[str, str]) -> str:
    for old, new in pairs:
        if old not in text:
            raise SystemExit(f"variant text does not apply: {old!r}")
        text = text.replace(old, new)
    return text


U64_KEYS = _sub(GATHER, (
    "    var depths: array<f32, MAX_SORTED>;\n    var order: array<u32, MAX_SORTED>;\n",
    "    var keys: array<u64, MAX_SORTED>;  // depth bits above the node\n"), (INSERTION, """\
            var j = n;
            while (j > 0u) {
                let kb = keys[j - 1u];
                if (!before_at(d, i - 1u, bitcast<f32>(u32(kb >> 32u)), u32(kb), words)) {
                    break;
                }
                keys[j] = kb;
                j--;
            }
            keys[j] = (u64(bitcast<u32>(d)) << 32u) | u64(i - 1u);
"""))
COLORS_IN_ARRAYS = _sub(GATHER, (
    "    var n = 0u;\n", "    var colors: array<vec2<u32>, MAX_SORTED>;\n    var n = 0u;\n"), (
    "                order[j] = order[j - 1u];\n",
    "                order[j] = order[j - 1u];\n                colors[j] = colors[j - 1u];\n"), (
    "            order[j] = i - 1u;\n",
    "            order[j] = i - 1u;\n"
    "            colors[j] = node_pair(i - 1u, NODE_COLOR_PAIR, words);\n"))
IN_ORDER_FIRST = """    {  // composite as walked while the walk is in order, else on to the sort
        var c = vec3<f32>(0.0);
        var t = 1.0;
        var in_order = true;
        var last_depth = 0.0;
        var last = 0u;
        for (var i = head; i != 0u; i = node_next(i - 1u, words)) {
            let d = node_depth(i - 1u, words);
            if (i != head && before_at(d, i - 1u, last_depth, last, words)) {
                in_order = false;
                break;
            }
            let f = node_color(i - 1u, full);
            c += t * f.a * f.rgb;
            t *= 1.0 - f.a;
            last_depth = d;
            last = i - 1u;
        }
        if (in_order) {
            return vec4<f32>(c, 1.0 - t);
        }
    }
"""
VARIANTS["exact-tried"] = [
    Variant("as it is"),
    Variant("sort keys in one u64 array (depth bits, node)", (
        ("composite.wgsl", GATHER, U64_KEYS),
        ("composite.wgsl", COMPOSITE_SORTED,
         "            let f = node_color(u32(keys[i]), full);\n"))),
    Variant("MAX_SORTED 16 instead of 64 (layers(16) lists are at most 14 long)", (
        ("composite.wgsl", "const MAX_SORTED: u32 = 64u;", "const MAX_SORTED: u32 = 16u;"),)),
    Variant("composite as walked while in order (80 % of 4x4 blocks), else sort", (
        ("composite.wgsl", RESOLVE_HEAD, IN_ORDER_FIRST + RESOLVE_HEAD),)),
    Variant("colours gathered into the arrays in the one walk (half nodes)", (
        ("composite.wgsl", GATHER, COLORS_IN_ARRAYS),
        ("composite.wgsl", COMPOSITE_SORTED, "            let f = vec4<f32>(unpack2x16float("
         "colors[i].x), unpack2x16float(colors[i].y));\n"))),
]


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
        r.drop_features(v.without)
        img = r.render(scene)
        r.render(scene)
    finally:
        structs.wgsl_dir = real
        shaders.wgsl_source.cache_clear()
    return r, img.color


def bisect(name: str, frames: int, warmup: int, block: int) -> list[str]:
    mode = name.split("-")[0]
    scene = layers(LAYERS, ALPHA, SIZE, mode)
    fns, images = {}, {}
    for v in VARIANTS[name]:
        r, images[v.name] = renderer_for(v, scene)
        fns[v.name] = lambda r=r: r.render(scene)
    wall, cpu = interleaved(fns, frames, warmup, block)
    base = VARIANTS[name][0].name
    out = [f"### `{name}`", "",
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
    ap.add_argument("--modes", nargs="+", default=["weighted", "exact"], choices=list(VARIANTS))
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
