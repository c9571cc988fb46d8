"""A refactor's cost in one process: the same scenes through this checkout's ``Renderer`` and an
older commit's, frames interleaved in blocks (the order swapped every round), medians and the
ratio after / before measured in the same rounds.

The older package is exported with ``git archive`` into a temporary folder and imported under
another name (``wgpu_shade_before``: the package uses relative imports, so a rename is enough),
beside its own ``wgsl/``.  Scenes: ``benchmarks/core.py``'s icosphere(5) at 512² in each shading
and ``benchmarks/transparency.py``'s 16 stacked layers in each transparency mode.

    PYTHONPATH=. python benchmarks/before_after.py --before f652726            # writes nothing
    PYTHONPATH=. python benchmarks/before_after.py --before f652726 --out docs/benchmarks
"""

from __future__ import annotations

import argparse
import importlib
import io
import statistics
import subprocess
import sys
import tarfile
import tempfile
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parent.parent
if str(ROOT) not in sys.path:
    sys.path.insert(0, str(ROOT))

from benchmarks.common import adapter_name, load_average, run_header  # noqa: E402
from benchmarks.core import mesh_specs, scene_dict  # noqa: E402
from benchmarks.transparency import Mode, modes, scene_for  # noqa: E402
from wgpu_shade import Renderer  # noqa: E402

TRANSPARENCY_LAYERS = 16


def import_commit(rev: str, into: Path):
    """``wgpu_shade`` (and ``wgsl/``) as of ``rev``, importable as ``wgpu_shade_before``."""
    tar = subprocess.run(["git", "-C", str(ROOT), "archive", rev, "wgpu_shade", "wgsl"],
                         capture_output=True, check=True).stdout
    with tarfile.open(fileobj=io.BytesIO(tar)) as t:
        t.extractall(into, filter="data")
    (into / "wgpu_shade").rename(into / "wgpu_shade_before")
    sys.path.insert(0, str(into))
    return importlib.import_module("wgpu_shade_before")


def cases() -> list[tuple[str, dict]]:
    sphere = mesh_specs()["icosphere"]
    out = [(f"icosphere(5) {s}", scene_dict(sphere, s, 1, "srgb"))
           for s in ("flat", "gouraud", "phong")]
    out.append(("icosphere(5) phong msaa 4", scene_dict(sphere, "phong", 4, "srgb")))
    wanted = {"sorted", "weighted", "peel:4", "exact"}
    for m in modes(TRANSPARENCY_LAYERS):
        if m.name in wanted or m.name == "opaque frame":
            out.append((f"layers({TRANSPARENCY_LAYERS}) {m.name}",
                        scene_for(TRANSPARENCY_LAYERS, Mode(m.name, m.render, m.opaque))))
    return out


def block(renderer, scene: dict, n: int) -> list[float]:
    times = []
    for _ in range(n):
        t = time.perf_counter()
        renderer.render(scene)
        times.append(1e3 * (time.perf_counter() - t))
    return times


def measure(before, after, scene: dict, rounds: int, frames: int) -> tuple[float, float, bool]:
    """Median ms of each and whether the two images are identical."""
    same = bool(np.array_equal(before.render(scene).color, after.render(scene).color))
    for r in (before, after):  # warm: pipelines, meshes, targets
        block(r, scene, 2)
    tb, ta = [], []
    for k in range(rounds):
        pair = ((before, tb), (after, ta)) if k % 2 == 0 else ((after, ta), (before, tb))
        for r, out in pair:
            out += block(r, scene, frames)
    return statistics.median(tb), statistics.median(ta), same


def main(argv: list[str] | None = None) -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--before", required=True, help="the commit to compare with (e.g. f652726)")
    ap.add_argument("--rounds", type=int, default=8)
    ap.add_argument("--frames", type=int, default=5, help="frames per block")
    ap.add_argument("--out", type=Path, default=None, help="folder for before_after.md")
    args = ap.parse_args(argv)
    with tempfile.TemporaryDirectory() as tmp:
        old = import_commit(args.before, Path(tmp))
        before, after = old.Renderer(), Renderer()
        load0 = load_average()
        rows = []
        for name, scene in cases():
            b, a, same = measure(before, after, scene, args.rounds, args.frames)
            rows.append((name, b, a, same))
            print(f"{name:34s} before {b:7.2f} ms  after {a:7.2f} ms  ratio {a / b:5.3f}"
                  f"  {'identical' if same else 'IMAGES DIFFER'}", flush=True)
        meta = run_header(adapter_name(after.info), load=(load0, load_average()),
                          before=args.before, frames=f"{args.rounds} rounds x {args.frames}")
    if args.out:
        lines = ["# Before / after, one process", ""]
        lines += [f"- {k}: {v}" for k, v in meta.items()]
        lines += ["", "| scene | before ms | after ms | after / before | images |",
                  "|---|---:|---:|---:|---|"]
        lines += [f"| {n} | {b:.2f} | {a:.2f} | {a / b:.3f} | {'identical' if s else 'differ'} |"
                  for n, b, a, s in rows]
        args.out.mkdir(parents=True, exist_ok=True)
        (args.out / "before_after.md").write_text("\n".join(lines) + "\n")


if __name__ == "__main__":
    main()
