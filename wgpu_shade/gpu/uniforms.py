"""The frame's uniforms on the device: the Frame, lights, materials and tables buffers (bind
group 0) and one Draw record a mesh (bind group 1, at dynamic offsets), written each frame."""

from __future__ import annotations

import numpy as np
import wgpu

from ..plan import Plan
from ..plan.structs import struct_dtypes
from ..scene import MAX_LIGHTS, MAX_MATERIALS
from . import bindings
from .frame import Frame

DRAW_STRIDE = 256  # dynamic uniform offsets must be multiples of 256
_U = wgpu.BufferUsage


class Uniforms:
    def __init__(self, device, layouts: bindings.Layouts) -> None:
        self.device = device
        self.layouts = layouts
        dt = struct_dtypes()
        usage = _U.UNIFORM | _U.COPY_DST
        self.frame = device.create_buffer(size=dt["Frame"].itemsize, usage=usage)
        self.lights = device.create_buffer(size=dt["Light"].itemsize * MAX_LIGHTS, usage=usage)
        self.materials = device.create_buffer(size=dt["Material"].itemsize * MAX_MATERIALS,
                                              usage=usage)
        self.tables = self.draws = None
        self.draw_capacity = 0
        self.frame_group = self.draw_group = None
        self._tables_buffer(16)

    def _tables_buffer(self, nbytes: int) -> None:
        """The ``tables`` storage buffer (spectra, intensity diagrams), grown as needed; group 0
        is rebuilt around it."""
        if self.tables is not None and self.tables.size >= nbytes:
            return
        size = max(nbytes, 2 * (self.tables.size if self.tables else 0), 16)
        self.tables = self.device.create_buffer(size=size, usage=_U.STORAGE | _U.COPY_DST)
        self.frame_group = self.layouts.bind_group(
            bindings.FRAME, frame=self.frame, lights=self.lights, materials=self.materials,
            tables=self.tables)

    def _draws_buffer(self, n: int) -> None:
        if n > self.draw_capacity:
            self.draw_capacity = max(n, 2 * self.draw_capacity, 16)
            self.draws = self.device.create_buffer(
                size=self.draw_capacity * DRAW_STRIDE, usage=_U.UNIFORM | _U.COPY_DST)
            self.draw_group = self.layouts.bind_group(bindings.DRAW, draw={
                "buffer": self.draws, "offset": 0, "size": struct_dtypes()["Draw"].itemsize})

    def write(self, plan: Plan, frame: Frame) -> None:
        q = self.device.queue
        q.write_buffer(self.frame, 0, plan.frame.tobytes())
        q.write_buffer(self.lights, 0, plan.lights.tobytes())
        q.write_buffer(self.materials, 0, plan.materials.tobytes())
        self._tables_buffer(plan.tables.nbytes)
        q.write_buffer(self.tables, 0, plan.tables.tobytes())
        if not frame.meshes:
            return
        scene = frame.scene
        self._draws_buffer(len(frame.meshes))
        draws = np.zeros((len(frame.meshes), DRAW_STRIDE), np.uint8)
        first = np.cumsum([0] + [gm.n_triangles for gm in frame.meshes])
        for i, m in enumerate(scene.meshes):
            d = plan.draw(frame.models[i], scene.material_of(m.material),
                          scene.material_of(m.back_material or m.material), i,
                          int(first[i]) & 0xFFFFFFFF)
            draws[i, : d.nbytes] = np.frombuffer(d.tobytes(), np.uint8)
        q.write_buffer(self.draws, 0, draws.tobytes())

    @staticmethod
    def offset(i: int) -> list[int]:
        return [i * DRAW_STRIDE]
