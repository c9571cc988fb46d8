"""The frame's uniforms on the device: the Frame, lights, materials and tables buffers (bind
group 0) and one Draw record a mesh (bind group 1), written each frame twice over: packed in a
storage buffer that the vertex stages index by instance (an instanced draw reads one record a
mesh), and one a 256-byte slot of a uniform buffer bound at a dynamic offset, the draw call's
first mesh's (what the fragment stage reads per fragment stays a uniform read).  The records a
frame may hold are a budget (``max_draw_records``, at most what the device's storage binding
and buffer sizes hold)."""

from __future__ import annotations

import numpy as np
import wgpu

from ..assets import MaterialPairs
from ..plan import Plan
from ..plan.structs import struct_dtypes
from ..scene import MAX_LIGHTS, transforms
from . import bindings
from .frame import MAX_UNIFORM_MATERIALS, Frame

DRAW_STRIDE = 256  # dynamic uniform offsets must be multiples of 256
MAX_DRAW_RECORDS = 1 << 17  # default budget: meshes a frame (400 bytes each: 50 MiB)
_U = wgpu.BufferUsage
DRAW = struct_dtypes()["Draw"]  # (read once: a frame's records need no call into the plan)


def draw_record_bytes() -> int:
    """A Draw record's size, as packed in the storage buffer (its array stride)."""
    return DRAW.itemsize


def device_draw_records(limits) -> int:
    """The most records a device's buffers hold: the storage binding and the uniform slots."""
    return min(limits["max-storage-buffer-binding-size"] // draw_record_bytes(),
               limits["max-buffer-size"] // DRAW_STRIDE)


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
        self.materials = device.create_buffer(
            size=dt["Material"].itemsize * MAX_UNIFORM_MATERIALS, usage=usage)
        # more materials than the uniform array holds: a storage array (bindings.FRAME_MANY)
        self.many = self.tables = self.draws = self.records = None
        self.draw_capacity = 0
        self.frame_group = self.draw_group = None
        self._groups: dict[bool, object] = {}  # many materials -> group 0
        self.written: Plan | None = None  # the plan the group 0 buffers hold
        self.written_models: list | None = None  # and the models the draw records were made of
        self._storage(0, 16)

    def _storage(self, many_bytes: int, table_bytes: int) -> None:
        """The ``tables`` (and, for a plan of many materials, ``many``) storage buffers, each
        grown (doubling) to hold what a plan has; group 0 is rebuilt around what grew."""
        grown = False
        for name, nbytes in (("many", many_bytes), ("tables", table_bytes)):
            buf = getattr(self, name)
            if nbytes and (buf is None or buf.size < nbytes):
                size = max(nbytes, 2 * (buf.size if buf else 0), 16)
                setattr(self, name, self.device.create_buffer(
                    size=size, usage=_U.STORAGE | _U.COPY_DST))
                grown = True
        if grown:
            self._groups = {False: self.layouts.bind_group(
                bindings.FRAME, frame=self.frame, lights=self.lights, materials=self.materials,
                tables=self.tables)}
            if self.many is not None:
                self._groups[True] = self.layouts.bind_group(
                    bindings.FRAME_MANY, frame=self.frame, lights=self.lights,
                    materials=self.many, tables=self.tables)

    def _draws_buffer(self, n: int) -> None:
        """Room for ``n`` records (the renderer checked ``n`` against the budget), grown by
        doubling up to the budget; group 1 is rebuilt around them."""
        if n > self.draw_capacity:
            self.draw_capacity = min(max(n, 2 * self.draw_capacity, 16),
                                     max(n, self.max_draw_records))
            self.draws = self.device.create_buffer(
                size=self.draw_capacity * DRAW_STRIDE, usage=_U.UNIFORM | _U.COPY_DST)
            self.records = self.device.create_buffer(
                size=self.draw_capacity * draw_record_bytes(), usage=_U.STORAGE | _U.COPY_DST)
            self.draw_group = self.layouts.bind_group(bindings.DRAW, draw={
                "buffer": self.draws, "offset": 0, "size": draw_record_bytes()},
                draws=self.records)

    def write(self, plan: Plan, frame: Frame) -> None:
        q = self.device.queue
        same_plan = plan is self.written  # (a Plan is immutable: the same one, the same bytes)
        if not same_plan:
            many = len(plan.materials) > MAX_UNIFORM_MATERIALS
            self._storage(plan.materials.nbytes if many else 0, plan.tables.nbytes)
            self.frame_group = self._groups[many]
            q.write_buffer(self.frame, 0, plan.frame.tobytes())
            q.write_buffer(self.lights, 0, plan.lights.tobytes())
            q.write_buffer(self.many if many else self.materials, 0, plan.materials.tobytes())
            q.write_buffer(self.tables, 0, plan.tables.tobytes())
            self.written = plan
        if not frame.meshes or (same_plan and frame.models is self.written_models):
            return  # (gpu.memo hands a repeated frame the same models: the same records)
        self.written_models = frame.models
        n = len(frame.meshes)
        self._draws_buffer(n)
        front, back = material_rows(plan, frame.scene, frame.pairs)
        tris = frame.triangles()
        first = np.cumsum(tris) - tris  # the triangles of the meshes before
        records = draw_records(plan, frame.models, front, back, first)
        q.write_buffer(self.records, 0, records.view(np.uint8))  # mesh i: draws[i] in WGSL
        slots = np.zeros((n, DRAW_STRIDE), np.uint8)  # mesh i: `draw` at offset(i)
        slots[:, : records.dtype.itemsize] = records.view(np.uint8).reshape(n, -1)
        q.write_buffer(self.draws, 0, slots)

    @staticmethod
    def offset(i: int) -> list[int]:
        return [i * DRAW_STRIDE]


def draw_record(plan: Plan, model: np.ndarray, front: int, back: int, index: int,
                first_triangle: int = 0) -> np.ndarray:
    """One mesh's Draw record (``front`` / ``back``: its material rows)."""
    d = np.zeros((), DRAW)
    d["index"] = index
    d["first_triangle"] = first_triangle
    mv = plan.view @ model
    d["modelview"] = mv.T
    nm = np.eye(4)
    nm[:3, :3] = transforms.normal_matrix(mv)
    d["normal_matrix"] = nm.T
    d["material_front"] = front
    d["material_back"] = back
    return d


def draw_records(plan: Plan, models: np.ndarray, front: np.ndarray, back: np.ndarray,
                 first_triangle: np.ndarray) -> np.ndarray:
    """Every mesh's Draw record at once, each the bytes ``draw_record`` makes for it: ``models``
    (n, 4, 4) float64, ``front`` / ``back`` their material rows, ``first_triangle`` (n,).
    The stacked matmul and inverse run the same BLAS / LAPACK call per matrix as one
    matrix does, so the records are bit for bit the one-at-a-time ones."""
    n = len(models)
    d = np.zeros(n, DRAW)
    d["index"] = np.arange(n)
    d["first_triangle"] = np.asarray(first_triangle, np.int64) & 0xFFFFFFFF
    mv = np.matmul(plan.view, models)
    d["modelview"] = mv.transpose(0, 2, 1)
    nm = np.zeros((n, 4, 4))
    nm[:, 3, 3] = 1.0
    nm[:, :3, :3] = np.linalg.inv(mv[:, :3, :3]).transpose(0, 2, 1)
    d["normal_matrix"] = nm.transpose(0, 2, 1)
    d["material_front"] = front
    d["material_back"] = back
    return d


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
