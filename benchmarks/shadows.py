"""What a shadow map costs a frame, per light and per kind: the scene of tests/gpu/test_shadows.py
(a plane, a sphere, a cube) at 512², Phong, with 1 to 4 lights of one kind (spot, point,
directional), each with its shadow map (1024², pcf 3) or none, frames of the two alternating in
blocks; medians.  The cost per light is the shadowed frame minus the unshadowed one, over the
lights.

    PYTHONPATH=. python benchmarks/shadows.py            # writes docs/benchmarks/shadows.md
    PYTHONPATH=. python benchmarks/shadows.py --quick    # smoke run, writes nothing
"""

from __future__ import annotations

import argparse
import copy
import os
import statistics
import sys
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))
sys.path.insert(0, str(Path(__file__).resolve().parent.parent))

from common import adapter_name, add_run_args, check_run_args, run_header  # noqa: E402

from tests.gpu.test_shadows import shadowed  # noqa: E402
from wgpu_shade import Renderer, Scene  # noqa: E402

SIZE = 512
KINDS = ("spot", "point", "directional")
COUNTS = (1, 2, 4)
BLOCK = 3  # frames a block: the two forms alternate block by block


def scene(kind: str, lights: int, shadow: bool, pcf: int = 3) -> Scene:
    d = shadowed(kind, {"pcf": pcf} if shadow else None, SIZE)
    one = d["lights"][0]
    d["lights"] = [copy.deepcopy(one) for _ in range(lights)]
    for k, light in enumerate(d["lights"]):  # spread round the scene, each its own shadow
        if light["position"][3] != 0:
            light["position"] = [3 - 2 * k, 4, 2 - k, 1]
            if "spot_direction" in light:
                light["spot_direction"] = [-(3 - 2 * k), -4, -(2 - k)]
            light["diffuse"] = [30 / lights] * 3
        else:
            light["position"] = [0.6 - 0.4 * k, 1, 0.4, 0]
            light["diffuse"] = [0.9 / lights] * 3
    return Scene.parse(d)


def measure(r: Renderer, forms: dict[str, Scene], frames: int, warmup: int) -> dict[str, float]:
    """{form: median ms a frame (Renderer.render, wall)}, the forms' blocks alternating."""
    for s in forms.values():
        for _ in range(warmup):
            r.render(s)
    times: dict[str, list[float]] = {k: [] for k in forms}
    for _ in range(max(frames // BLOCK, 1)):
        for k, s in forms.items():
            for _ in range(BLOCK):
                t = time.perf_counter()
                r.render(s)
                times[k].append(1e3 * (time.perf_counter() - t))
    return {k: statistics.median(v) for k, v in times.items()}


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    add_run_args(ap, frames=24)
    args = ap.parse_args()
    out = check_run_args(ap, args)
    r = Renderer()
    load0 = os.getloadavg()[0]
    rows = []
    for kind in KINDS:
        for n in COUNTS:
            forms = {"none": scene(kind, n, False), "pcf 1": scene(kind, n, True, 1),
                     "pcf 3": scene(kind, n, True, 3)}
            ms = measure(r, forms, args.frames, args.warmup)
            rows.append((kind, n, ms))
            print(f"{kind:12s} {n} lights: " + ", ".join(f"{k} {v:.1f} ms" for k, v in ms.items()),
                  flush=True)
    if out is None:
        return
    head = run_header(adapter_name(r.info), load=(load0, os.getloadavg()[0]),
                      frames=f"{args.frames} a form, in blocks of {BLOCK} alternating",
                      size=f"{SIZE}²")
    lines = ["# What a shadow map costs a frame", ""]
    lines += [f"- {k}: {v}" for k, v in head.items()] + [""]
    lines += ["| light kind | lights | no shadows (ms) | pcf 1 (ms) | pcf 3 (ms) "
              "| per shadowed light, pcf 3 (ms) |", "|---|---:|---:|---:|---:|---:|"]
    for kind, n, ms in rows:
        per = (ms["pcf 3"] - ms["none"]) / n
        lines.append(f"| {kind} | {n} | {ms['none']:.1f} | {ms['pcf 1']:.1f} "
                     f"| {ms['pcf 3']:.1f} | {per:.1f} |")
    out.mkdir(parents=True, exist_ok=True)
    (out / "shadows.md").write_text("\n".join(lines) + "\n")
    print(f"wrote {out / 'shadows.md'}")


if __name__ == "__main__":
    main()
