"""Where ``render.specialize: values`` gains on the per-fragment frame: the uniform reads or
the folding of the 0s and 1s its constants allow.  floor_minimal's ``scene("back")`` in one
process, blocks alternating (a collection before each, as benchmarks/core.py): floor_minimal
itself, the default (values read from uniforms), ``specialize: values``, and ``values`` with
every baked colour, attenuation and material value moved off 0 and 1 by an ulp or so
(``1 - 1e-7``, ``1e-30``: nothing for the compiler to fold, the same loads saved).  If the
last is as fast as ``values``, the saving is the loads.

    PYTHONPATH=. python benchmarks/values_bisect.py [--blocks 10] [--frames 5]"""

from __future__ import annotations

import argparse
import copy
import gc
import os
import statistics
import time

from floor_minimal import FloorMinimal, scene

from wgpu_shade import Renderer


def unfoldable(d: dict) -> dict:
    """``d`` with its baked values moved off 0 and 1 (the frame's look is unchanged)."""
    d = copy.deepcopy(d)
    for light in d["lights"]:
        light["diffuse"] = [1 - 1e-7, 1 - 2e-7, 1 - 3e-7, 1]
        light["specular"] = [1 - 4e-7, 1 - 5e-7, 1 - 6e-7, 1]
        light["ambient"] = [1e-30, 2e-30, 3e-30, 1]
        light["constant_attenuation"] = 1 + 1e-7
    d["light_model"]["ambient"] = [0.2 + 1e-7, 0.2 + 2e-7, 0.2 + 3e-7, 1]
    m = d["materials"]["m"]
    m["ambient"] = [1 - 1e-7, 0.5 + 1e-7, 0.2 + 1e-7, 1]
    m["diffuse"] = [1 - 2e-7, 0.5 + 2e-7, 0.2 + 2e-7, 1]
    m["emission"] = [1e-30, 1e-30, 1e-30, 1]
    return d


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--blocks", type=int, default=10)
    ap.add_argument("--frames", type=int, default=5)
    args = ap.parse_args()
    r = Renderer()
    base = scene("back")
    values = copy.deepcopy(base)
    values["render"]["specialize"] = "values"
    flat = unfoldable(values)
    floor = FloorMinimal(r.device, "back")
    cases = {"floor_minimal": floor.frame, "default (uniforms)": lambda: r.render(base),
             "specialize: values": lambda: r.render(values),
             "values, nothing to fold": lambda: r.render(flat)}
    for f in cases.values():
        for _ in range(3):
            f()
    times: dict[str, list[float]] = {k: [] for k in cases}
    for _ in range(args.blocks):
        for k, f in cases.items():
            gc.collect()  # (as benchmarks/core.py: a collection does not land in a block)
            for _ in range(args.frames):
                t = time.perf_counter()
                f()
                times[k].append(1e3 * (time.perf_counter() - t))
    floor_ms = statistics.median(times["floor_minimal"])
    print("| case | ms | / floor_minimal |\n|---|---:|---:|")
    for k, v in times.items():
        print(f"| {k} | {statistics.median(v):.2f} | {statistics.median(v) / floor_ms:.2f}× |")
    print(f"load average {os.getloadavg()[0]:.1f} ({os.cpu_count()} CPUs)")


if __name__ == "__main__":
    main()
