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
from ..plan.shadows import ShadowMaps, pack_layers
from ..plan.structs import struct_dtypes, wgsl_constants
from ..scene import MAX_LIGHTS, transforms
from . import bindings
from .frame import MAX_UNIFORM_MATERIALS, Frame

MAX_SHADOW_LAYERS = wgsl_constants()["MAX_SHADOW_LAYERS"]  # wgsl/structs.wgsl

DRAW_STRIDE = 256  # dynamic uniform offsets must be multiples of 256
MAX_DRAW_RECORDS = 1 << 17  # default budget: meshes a frame (400 bytes each: 50 MiB)
_U = wgpu.BufferUsage
_U_TEX = wgpu.TextureUsage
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
        self.many = self.tables = self.draws = self.records = self.fronts = None
        self.draw_capacity = 0
        self.frame_group = self.draw_group = None
        self._groups: dict[tuple[bool, bool], object] = {}  # (many, shadowed) -> group 0
        self.shadows = Shadows(device, layouts)
        self.written: Plan | None = None  # the plan the group 0 buffers hold
        self.written_models: list | None = None  # and the models the draw records were made of
        self._storage(0, 16)

    def _storage(self, many_bytes: int, table_bytes: int) -> None:
        """The ``tables`` (and, for a plan of many materials, ``many``) storage buffers, each
        grown (doubling) to hold what a plan has; group 0 is rebuilt around what grew."""
        grown = False
        for name, nbytes in (("many", many_bytes), ("tables", table_bytes)):
            buf = getattr(self, name)
            if nbytes:
                setattr(self, name, self._grown(buf, nbytes, _U.STORAGE | _U.COPY_DST))
                grown = grown or getattr(self, name) is not buf
        if grown:
            self._groups = {}

    def _grown(self, buf, nbytes: int, usage):
        """``buf``, or when it holds less than ``nbytes`` a new buffer of ``usage``, doubling."""
        if buf is not None and buf.size >= nbytes:
            return buf
        size = max(nbytes, 2 * (buf.size if buf else 0), 16)
        return self.device.create_buffer(size=size, usage=usage)

    def _group0(self, many: bool, shadowed: bool):
        """Group 0 for a plan of ``many`` materials, with shadow maps or not (made when first
        asked for, again after a buffer or the shadow maps it names were replaced)."""
        key = (many, shadowed)
        group = self._groups.get(key)
        if group is None:
            extra = self.shadows.resources() if shadowed else {}
            group = self._groups[key] = self.layouts.bind_group(
                bindings.frame_group(many, shadowed), frame=self.frame, lights=self.lights,
                materials=self.many if many else self.materials, tables=self.tables, **extra)
        return group

    def _draws_buffer(self, n: int) -> None:
        """Room for ``n`` records (the renderer checked ``n`` against the budget), grown by
        doubling up to the budget; group 1 is rebuilt around them."""
        if n > self.draw_capacity:
            self.draw_capacity = min(max(n, 2 * self.draw_capacity, 16),
                                     max(n, self.max_draw_records))
            self.draws = self.device.create_buffer(
                size=self.draw_capacity * DRAW_STRIDE, usage=_U.UNIFORM | _U.COPY_DST)
            self.records = self.device.create_buffer(
                size=self.draw_capacity * draw_record_bytes(),
                usage=_U.STORAGE | _U.VERTEX | _U.COPY_DST)  # (VERTEX: pipelines.record_layout)
            self.draw_group = self.layouts.bind_group(bindings.DRAW, draw={
                "buffer": self.draws, "offset": 0, "size": draw_record_bytes()},
                draws=self.records)

    def write(self, plan: Plan, frame: Frame) -> None:
        q = self.device.queue
        same_plan = plan is self.written  # (a Plan is immutable: the same one, the same bytes)
        many = len(plan.materials) > MAX_UNIFORM_MATERIALS
        if not same_plan:
            self._storage(plan.materials.nbytes if many else 0, plan.tables.nbytes)
            if plan.shadows is not None and self.shadows.fit(plan.shadows):
                self._groups = {k: g for k, g in self._groups.items() if not k[1]}
            self.frame_group = self._group0(many, plan.shadows is not None)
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
        if many:  # each mesh's front material row (pipelines.front_material_layout)
            rows = plan.materials[front]
            self.fronts = self._grown(self.fronts, rows.nbytes, _U.VERTEX | _U.COPY_DST)
            q.write_buffer(self.fronts, 0, rows.view(np.uint8))

    @staticmethod
    def offset(i: int) -> list[int]:
        return [i * DRAW_STRIDE]


class Shadows:
    """The shadow maps on the device (plan.shadows): one depth texture array, the largest size
    and layer count a scene asked for (grown, never shrunk below the last scene's), its rows and
    layer matrices, and the shadow pass's per-layer uniform slots (group 0 of that pass)."""

    def __init__(self, device, layouts: bindings.Layouts) -> None:
        self.device, self.layouts = device, layouts
        self.key: tuple[int, int] | None = None  # (size, layers) of the texture
        self.texture = self.array_view = self.layer_views = None
        self.lights = self.layers = self.slots = self.pass_group = None
        self.sampler = device.create_sampler(compare="less-equal", mag_filter="linear",
                                             min_filter="linear")

    def fit(self, maps: ShadowMaps) -> bool:
        """Make room for ``maps`` and write its rows and matrices; True when the texture or the
        buffers were made anew (the groups naming them must be too)."""
        size, n = maps.key
        made = False
        if self.key is None or self.key[0] != size or self.key[1] < n:
            self.key = (size, max(n, 1))
            self.texture = self.device.create_texture(
                size=(size, size, self.key[1]), format="depth32float",
                usage=_U_TEX.RENDER_ATTACHMENT | _U_TEX.TEXTURE_BINDING)
            self.array_view = self.texture.create_view(dimension="2d-array")
            self.layer_views = [self.texture.create_view(
                dimension="2d", base_array_layer=k, array_layer_count=1)
                for k in range(self.key[1])]
            self.slots = self.device.create_buffer(size=self.key[1] * DRAW_STRIDE,
                                                   usage=_U.UNIFORM | _U.COPY_DST)
            self.pass_group = self.layouts.bind_group(bindings.SHADOW_PASS, shadow_pass={
                "buffer": self.slots, "offset": 0, "size": 64})
            made = True
        rows, layers = maps.lights, pack_layers(maps)
        if self.lights is None:  # the uniform arrays, whole (shadow_map.wgsl)
            self.lights = self.device.create_buffer(size=rows.itemsize * MAX_LIGHTS,
                                                    usage=_U.UNIFORM | _U.COPY_DST)
            self.layers = self.device.create_buffer(size=64 * MAX_SHADOW_LAYERS,
                                                    usage=_U.UNIFORM | _U.COPY_DST)
            made = True
        q = self.device.queue
        q.write_buffer(self.lights, 0, rows.tobytes())
        q.write_buffer(self.layers, 0, layers.tobytes())
        slots = np.zeros((len(layers), DRAW_STRIDE), np.uint8)
        slots[:, :64] = layers.view(np.uint8).reshape(len(layers), 64)
        q.write_buffer(self.slots, 0, slots)
        return made

    def resources(self) -> dict:
        return {"shadow_maps": self.array_view, "shadow_sampler": self.sampler,
                "shadow_lights": self.lights, "shadow_layers": self.layers}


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
