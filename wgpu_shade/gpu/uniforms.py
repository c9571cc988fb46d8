"""The frame's uniforms on the device: the Frame, lights, materials and tables buffers (bind
group 0) and one Draw record a mesh (bind group 1: one storage buffer, the records packed, bound
once a pass and indexed by instance), written each frame.  The records a frame may hold are a
budget (``max_draw_records``, at most the device's storage binding size over a record's)."""

from __future__ import annotations

import numpy as np
import wgpu

from ..plan import Plan
from ..plan.structs import struct_dtypes
from ..scene import MAX_LIGHTS, MAX_MATERIALS
from . import bindings
from .frame import Frame, MaterialPairs

MAX_DRAW_RECORDS = 1 << 18  # default budget: meshes (draw records) a frame, 36 MiB of records
_U = wgpu.BufferUsage


def draw_record_bytes() -> int:
    """A Draw record's size, as packed in the storage buffer (its array stride)."""
    return struct_dtypes()["Draw"].itemsize


class Uniforms:
    def __init__(self, device, layouts: bindings.Layouts,
                 max_draw_records: int = MAX_DRAW_RECORDS) -> None:
        self.device = device
        self.layouts = layouts
        self.max_draw_records = max_draw_records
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
        """Room for ``n`` records (the renderer checked ``n`` against the budget), grown by
        doubling up to the budget; group 1 is rebuilt around it."""
        if n > self.draw_capacity:
            self.draw_capacity = min(max(n, 2 * self.draw_capacity, 16),
                                     max(n, self.max_draw_records))
            self.draws = self.device.create_buffer(
                size=self.draw_capacity * draw_record_bytes(), usage=_U.STORAGE | _U.COPY_DST)
            self.draw_group = self.layouts.bind_group(bindings.DRAW, draws=self.draws)

    def write(self, plan: Plan, frame: Frame) -> None:
        q = self.device.queue
        q.write_buffer(self.frame, 0, plan.frame.tobytes())
        q.write_buffer(self.lights, 0, plan.lights.tobytes())
        q.write_buffer(self.materials, 0, plan.materials.tobytes())
        self._tables_buffer(plan.tables.nbytes)
        q.write_buffer(self.tables, 0, plan.tables.tobytes())
        if not frame.meshes:
            return
        n = len(frame.meshes)
        self._draws_buffer(n)
        front, back = material_rows(plan, frame.scene, frame.pairs)
        tris = frame.triangles()
        first = np.cumsum(tris) - tris  # the triangles of the meshes before
        records = plan.draws(frame.models, front, back, first)
        q.write_buffer(self.draws, 0, records.view(np.uint8))  # mesh i: draws[i] in WGSL


def material_rows(plan: Plan, scene, pairs: MaterialPairs | None = None
                  ) -> tuple[np.ndarray, np.ndarray]:
    """Each mesh's front and back material rows, looked up once per (material, back material)
    pair of references (``pairs``: MaterialPairs.of(scene), if known)."""
    pairs = MaterialPairs.of(scene) if pairs is None else pairs
    meshes = [scene.meshes[i] for i in pairs.firsts]
    front = np.array([plan.material_index[scene.material_of(m.material)] for m in meshes],
                     np.int64).reshape(-1)
    back = np.array([plan.material_index[scene.material_of(m.back_material or m.material)]
                     for m in meshes], np.int64).reshape(-1)
    return front[pairs.kinds], back[pairs.kinds]
