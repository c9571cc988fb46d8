"""How much work the per-fragment frame asks of lavapipe, ours against floor_minimal: the
device's pipeline-statistics query (vertex-shader, clipper and fragment-shader invocations) over
the opaque pass, on floor_minimal's scene, both culling modes.  Equal counts mean a gap in time
is the cost of each invocation (the shaders), not more of them.

    PYTHONPATH=. python benchmarks/frame_stats.py        # prints a markdown table
"""

from __future__ import annotations

import contextlib
import sys
from pathlib import Path

import numpy as np
import wgpu
from wgpu.backends.wgpu_native import extras

sys.path.insert(0, str(Path(__file__).resolve().parent.parent))
import wgpu_shade.gpu.renderer as gpu_renderer  # noqa: E402
from benchmarks import floor_minimal  # noqa: E402

STATS = ["vertex-shader-invocations", "clipper-invocations", "clipper-primitives-out",
         "fragment-shader-invocations"]


class Probe:
    """A one-query statistics set and the buffer it resolves into."""

    def __init__(self, device) -> None:
        self.device = device
        self.qs = extras.create_statistics_query_set(device, count=1, statistics=STATS)
        self.buf = device.create_buffer(
            size=256, usage=wgpu.BufferUsage.QUERY_RESOLVE | wgpu.BufferUsage.COPY_SRC)

    @contextlib.contextmanager
    def around(self, pass_):
        """The query over what the block records into ``pass_``."""
        extras.begin_pipeline_statistics_query(pass_, self.qs, 0)
        yield
        extras.end_pipeline_statistics_query(pass_)

    def resolve(self, enc) -> None:
        enc.resolve_query_set(self.qs, 0, 1, self.buf, 0)

    def read(self) -> dict[str, int]:
        counts = np.frombuffer(self.device.queue.read_buffer(self.buf, 0, 8 * len(STATS)),
                               np.uint64)
        return dict(zip(STATS, counts.tolist(), strict=True))


def ours(renderer, probe: Probe, scene: dict) -> dict[str, int]:
    """Renderer.render with the probe around its opaque draws (wrapped for this call only)."""
    draw, copy_out = renderer.draws.draw_meshes, gpu_renderer.readback.copy_out

    def probed(pass_, *a, **k):
        with probe.around(pass_):
            draw(pass_, *a, **k)

    def resolved(enc, frame):
        probe.resolve(enc)
        copy_out(enc, frame)

    renderer.draws.draw_meshes, gpu_renderer.readback.copy_out = probed, resolved
    try:
        renderer.render(scene)
    finally:
        del renderer.draws.draw_meshes
        gpu_renderer.readback.copy_out = copy_out
    return probe.read()


def floor(fm: floor_minimal.FloorMinimal, probe: Probe) -> dict[str, int]:
    """floor_minimal's frame, recorded as its ``frame()`` does, with the probe around the draw."""
    enc = fm.device.create_command_encoder()
    fm.encode(enc, probe.around)
    probe.resolve(enc)
    fm.device.queue.submit([enc.finish()])
    return probe.read()


def main() -> None:
    gpu_renderer.OPTIONAL_FEATURES += ("pipeline-statistics-query",)  # this process only
    renderer = gpu_renderer.Renderer()
    probe = Probe(renderer.device)
    print("| cull | contender | " + " | ".join(STATS) + " |")
    print("|---|---|" + "---:|" * len(STATS))
    for cull in ("none", "back"):
        scene = floor_minimal.scene(cull)
        rows = {"ours": ours(renderer, probe, scene),
                "ours, specialize = values": ours(
                    renderer, probe, {**scene, "render": {**scene["render"],
                                                          "specialize": "values"}}),
                "floor_minimal": floor(floor_minimal.FloorMinimal(renderer.device, cull), probe)}
        for who, counts in rows.items():
            print(f"| {cull} | {who} | " + " | ".join(f"{counts[s]:,}" for s in STATS) + " |")


if __name__ == "__main__":
    main()
