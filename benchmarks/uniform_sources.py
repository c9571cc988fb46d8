"""Where the per-fragment frame's constants come from, and what that costs on lavapipe.

floor_minimal's frame (``benchmarks/floor_minimal.py``: its mesh, lights, vertex stage and
readback) three ways, the fragment stage's material, attenuation and ambient values (14 scalars)

- *constants*: written into the shader, as floor_minimal has them;
- *uniform*: read from the uniform block beside the lights (what wgpu-shade's default does);
- *immediates*: read from wgpu-native's immediate data (Vulkan push constants, the
  ``immediates`` feature; ``set_immediates`` before the draw).

The three images are the same bits (printed).  Timed in one process, blocks alternating
(``benchmarks/core.interleaved``), both cull modes; medians of wall and process-CPU ms.

    PYTHONPATH=. python benchmarks/uniform_sources.py [--frames 50]
"""

from __future__ import annotations

import argparse
import contextlib
import statistics
import sys
from pathlib import Path

import numpy as np
import wgpu

sys.path.insert(0, str(Path(__file__).resolve().parent.parent))
from benchmarks import floor_minimal as fm  # noqa: E402
from benchmarks.core import interleaved  # noqa: E402

# ambient x kd (rgb, pad), kd, ks, (c1, c2, c3, shininess): floor_minimal's constants
VALUES = np.array([0.2, 0.1, 0.04, 0, 1, 0.5, 0.2, 0, 0.5, 0.5, 0.5, 0, 1, 0.05, 0.01, 30],
                  np.float32)
SOURCES = {
    "constants": {"AMB": "vec3(0.2) * vec3(1., 0.5, 0.2)", "KD": "vec3(1., 0.5, 0.2)",
                  "KS": "vec3(0.5)", "C1": "1.", "C2": "0.05", "C3": "0.01", "SHIN": "30."},
    "uniform": {"AMB": "u.x.amb.rgb", "KD": "u.x.kd.rgb", "KS": "u.x.ks.rgb", "C1": "u.x.att.x",
                "C2": "u.x.att.y", "C3": "u.x.att.z", "SHIN": "u.x.att.w"},
    "immediates": {"AMB": "pc.amb.rgb", "KD": "pc.kd.rgb", "KS": "pc.ks.rgb", "C1": "pc.att.x",
                   "C2": "pc.att.y", "C3": "pc.att.z", "SHIN": "pc.att.w"},
}
WGSL = fm.WGSL.replace(
    "struct U { mvp: mat4x4<f32>, view: mat4x4<f32>, lights: array<Light, 8> };",
    "struct X { amb: vec4<f32>, kd: vec4<f32>, ks: vec4<f32>, att: vec4<f32> };\n"
    "struct U { mvp: mat4x4<f32>, view: mat4x4<f32>, lights: array<Light, 8>, x: X };").replace(
    "var c = vec3(0.2) * vec3(1., 0.5, 0.2);", "var c = AMB;").replace(
    "pow(max(dot(R, V), 0.), 30.)", "pow(max(dot(R, V), 0.), SHIN)").replace(
    "min(1. / (1. + 0.05 * length(d) + 0.01 * dot(d, d)), 1.)",
    "min(1. / (C1 + C2 * length(d) + C3 * dot(d, d)), 1.)").replace(
    "(vec3(1., 0.5, 0.2) * ndl + vec3(0.5) * s)", "(KD * ndl + KS * s)")


class Variant(fm.FloorMinimal):
    """floor_minimal with its fragment constants from ``source``."""

    def __init__(self, device: wgpu.GPUDevice, cull: str, source: str) -> None:
        code = WGSL
        for name, text in SOURCES[source].items():
            code = code.replace(name, text)
        self.immediates = source == "immediates"
        if self.immediates:
            code = "var<immediate> pc: X;\n" + code
        bgl = device.create_bind_group_layout(entries=[{
            "binding": 0, "visibility": wgpu.ShaderStage.VERTEX | wgpu.ShaderStage.FRAGMENT,
            "buffer": {"type": "uniform"}}])
        layout = device.create_pipeline_layout(bind_group_layouts=[bgl],
                                               immediate_size=VALUES.nbytes * self.immediates)
        super().__init__(device, cull, code, layout,
                         np.concatenate([fm.uniform_data(), VALUES]))  # struct U's order

    @contextlib.contextmanager
    def _set_immediates(self, rp):
        rp.set_immediates(0, VALUES, 0, VALUES.nbytes)
        yield

    def encode(self, enc, around=None) -> None:
        super().encode(enc, self._set_immediates if self.immediates else around)


def main(argv: list[str] | None = None) -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--frames", type=int, default=50)
    args = ap.parse_args(argv)
    adapter = wgpu.gpu.request_adapter_sync()
    dev = adapter.request_device_sync(required_features=["immediates"],
                                      required_limits={"max-immediate-size": VALUES.nbytes})
    print("| cull | source | ms | CPU ms | / constants (wall, CPU) | image |")
    print("|---|---|---:|---:|---:|---|")
    for cull in ("none", "back"):
        vs = {s: Variant(dev, cull, s) for s in SOURCES}
        imgs = {s: v.frame() for s, v in vs.items()}
        wall, cpu = interleaved({s: v.frame for s, v in vs.items()}, args.frames, 3, 5)
        w0, c0 = statistics.median(wall["constants"]), statistics.median(cpu["constants"])
        for s in SOURCES:
            w, c = statistics.median(wall[s]), statistics.median(cpu[s])
            same = "the same bits" if np.array_equal(imgs[s], imgs["constants"]) else "DIFFERS"
            print(f"| {cull} | {s} | {w:.2f} | {c:.2f} | {w / w0:.2f}×, {c / c0:.2f}× | {same} |")


if __name__ == "__main__":
    main()
