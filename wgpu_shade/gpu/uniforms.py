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
        self.written: Plan | None = None  # the plan the group 0 buffers hold
        self.written_models: list | None = None  # and the models the draw records were made of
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
        same_plan = plan is self.written  # (a Plan is immutable: the same one, the same bytes)
        if not same_plan:
            q.write_buffer(self.frame, 0, plan.frame.tobytes())
            q.write_buffer(self.lights, 0, plan.lights.tobytes())
            q.write_buffer(self.materials, 0, plan.materials.tobytes())
            self._tables_buffer(plan.tables.nbytes)
            q.write_buffer(self.tables, 0, plan.tables.tobytes())
            self.written = plan
        if not frame.meshes or (same_plan and frame.models is self.written_models):
            return  # (gpu.memo hands a repeated frame the same models: the same records)
        self.written_models = frame.models
        n = len(frame.meshes)
        self._draws_buffer(n)
        front, back = material_rows(plan, frame.scene)
        first = np.cumsum([0] + [gm.n_triangles for gm in frame.meshes])[:n]
        records = plan.draws(np.asarray(frame.models, np.float64).reshape(n, 4, 4), front,
                             back, first)
        draws = np.zeros((n, DRAW_STRIDE), np.uint8)  # one record a 256-byte slot
        draws[:, : records.dtype.itemsize] = records.view(np.uint8).reshape(n, -1)
        q.write_buffer(self.draws, 0, draws)

    @staticmethod
    def offset(i: int) -> list[int]:
        return [i * DRAW_STRIDE]


def material_rows(plan: Plan, scene) -> tuple[np.ndarray, np.ndarray]:
    """Each mesh's front and back material rows; a reference is looked up once however many
    meshes share it (named ones by name: hashing a Material costs more than the lookup)."""
    rows: dict = {}

    def row(ref) -> int:
        key = ref if isinstance(ref, str) or ref is None else id(ref)
        if key not in rows:
            rows[key] = plan.material_index[scene.material_of(ref)]
        return rows[key]

    front = np.array([row(m.material) for m in scene.meshes], np.int64)
    back = np.array([row(m.back_material or m.material) for m in scene.meshes], np.int64)
    return front, back
