"""The pipeline cache.  A pipeline is built from its inputs only (frame, mesh and pass
variants: frozen, hashed once they are made, a frame or a mesh at a time), so those inputs are
a complete cheap key for the draws; behind it, pipelines are shared by a key derived from the
whole descriptor (keys.py), so two inputs that give the same descriptor compile once."""

from __future__ import annotations

from collections.abc import Hashable
from dataclasses import dataclass
from typing import NamedTuple

from ..memory import LruCache
from ..plan.shadows import DEPTH_SLOPE_BIAS
from ..plan.structs import struct_dtypes
from . import bindings
from .blends import BLENDS
from .frame import FrameVariant, MeshVariant
from .keys import descriptor_key, gpu_objects, gpu_uid
from .shaders import INSTANCED_SUFFIX, MATERIAL_ATTRIBUTES, MATERIAL_LOCATION

# depth tests turned around for reversed-Z, so ``less`` still means "nearer passes"
_REVERSED_TEST = {"less": "greater", "less-equal": "greater-equal", "greater": "less",
                  "greater-equal": "less-equal"}


@dataclass(frozen=True)
class PassVariant:
    """What a pass asks of its mesh pipelines: the entry point's suffix (or a whole
    ``fragment`` entry), colour ``targets`` ((format, blend name) pairs; None: the frame's
    target, replaced), ``depth`` (compare, write; None: the scene's) and its bind group 2."""

    suffix: str = ""
    targets: tuple | None = None
    depth: tuple | None = None
    group: bindings.Group | None = None
    fragment: str | None = None


class Pipeline(NamedTuple):
    gpu: object  # GPURenderPipeline
    filled: tuple[int, ...]  # bind group indices the layout filled with the empty group


def record_layout(modelview_only: bool = False) -> dict:
    """An instanced draw's last vertex buffer: the draw records (Uniforms.records, the storage
    array ``draws``), one a instance, as instance.wgsl's ModelviewIn and mesh.wgsl's
    InstanceIn (``modelview_only``: the first alone, the shadow pass's)."""
    fields = _DRAW.fields
    mv, nm = fields["modelview"][1], fields["normal_matrix"][1]
    words = fields["material_front"][1]
    assert [fields[k][1] - words for k in ("material_back", "index", "first_triangle")] == [
        4, 8, 12], "InstanceIn.words reads these four u32 in a row"
    attrs = ([("float32x4", mv + 16 * k) for k in range(4)]
             + [("float32x4", nm + 16 * k) for k in range(3)] + [("uint32x4", words)])
    if modelview_only:
        attrs = attrs[:4]
    return {"array_stride": _DRAW.itemsize, "step_mode": "instance",
            "attributes": [{"format": f, "offset": o, "shader_location": INSTANCE_LOCATION + k}
                           for k, (f, o) in enumerate(attrs)]}


def front_material_layout() -> dict:
    """With many materials, an instanced draw's vertex buffer after the records: each mesh's
    front material (Uniforms.fronts), one a instance, as shaders.MATERIAL_IN."""
    fields = _MATERIAL.fields
    scalars = fields["shininess"][1]
    assert [fields[k][1] - scalars for k in ("alpha", "spectrum_row", "alpha_cutoff")] == [
        4, 8, 12], "MaterialIn.scalars reads these four words in a row"
    attrs = ([("float32x4", fields[k][1]) for k in ("ambient", "diffuse", "specular",
                                                       "emission")]
             + [("uint32x4", scalars), ("uint32", fields["alpha_mode"][1])])
    assert len(attrs) == MATERIAL_ATTRIBUTES
    return {"array_stride": _MATERIAL.itemsize, "step_mode": "instance",
            "attributes": [{"format": f, "offset": o, "shader_location": MATERIAL_LOCATION + k}
                           for k, (f, o) in enumerate(attrs)]}


def has_material_in(limits) -> bool:
    """Whether a device's vertex attributes reach MaterialIn's locations."""
    return limits["max-vertex-attributes"] >= MATERIAL_LOCATION + MATERIAL_ATTRIBUTES


INSTANCE_LOCATION = 8  # InstanceIn's first location (after a mesh's own, 0 to 4)
_DRAW = struct_dtypes()["Draw"]
_MATERIAL = struct_dtypes()["Material"]


def vertex_layouts(flat: bool, vertex_colors: bool, textured: bool = False,
                   instanced: bool = False, material_in: bool = False) -> list[dict]:
    """The vertex buffers of a mesh (meshes.py uploads them in this order), then, for an
    instanced draw, the draw records (record_layout) and, with ``material_in``, the front
    materials (front_material_layout)."""
    def at(loc: int, fmt: str = "float32x3", stride: int = 12, step: str = "vertex"):
        return {"array_stride": stride, "step_mode": step,
                "attributes": [{"format": fmt, "offset": 0, "shader_location": loc}]}

    # without vertex colours a one-element buffer feeds location 2: stride 0, so every vertex
    # of every instance (an instanced draw starts at its first mesh's) reads that element
    layouts = [at(0), at(1), at(2, "float32x4", 16) if vertex_colors
               else at(2, "float32x4", 0, "instance")]
    if flat:
        layouts.append(at(3))
    if textured:  # texture coordinates (untextured shaders have no such input)
        layouts.append(at(4, "float32x2", 8))
    if instanced:
        layouts.append(record_layout())
        if material_in:
            layouts.append(front_material_layout())
    return layouts


def mesh_descriptor(fv: FrameVariant, mv: MeshVariant, pv: PassVariant, module,
                    layout, instanced: bool = False, material_in: bool = False) -> dict:
    """The render pipeline descriptor of a mesh draw: everything it holds comes from the three
    variants (and the module and layout they pick), whether it draws instances of several
    meshes (mesh.wgsl INSTANCED) and, with many materials, whether those fetch their front
    material (``material_in``: the module's vertex entries were made so)."""
    targets = pv.targets if pv.targets is not None else ((fv.fmt, "replace"),)
    test, write = pv.depth if pv.depth is not None else (fv.depth_test, fv.depth_write)
    if fv.reversed_z:
        test = _REVERSED_TEST.get(test, test)
    consts = dict(fv.constants)
    consts["VERTEX_COLORS"] = float(mv.vertex_colors)
    consts["TWO_SIDE"] = float(mv.two_side)
    if instanced:  # (left out otherwise: mesh.wgsl's default, false, holds)
        consts["INSTANCED"] = 1.0
    return {
        "layout": layout,
        "vertex": {"module": module,
                   "entry_point": f"vs_{fv.shading}{INSTANCED_SUFFIX if instanced else ''}",
                   "constants": consts,
                   "buffers": vertex_layouts(fv.shading == "flat", mv.vertex_colors,
                                             mv.textured, instanced,
                                             instanced and fv.many_materials and material_in)},
        "primitive": {"topology": "triangle-list", "front_face": fv.front_face,
                      "cull_mode": mv.cull},
        "depth_stencil": {"format": "depth32float", "depth_write_enabled": write,
                          "depth_compare": test},
        "multisample": {"count": fv.samples},
        "fragment": {"module": module, "entry_point": pv.fragment or f"fs_{fv.shading}{pv.suffix}",
                     "constants": consts,
                     "targets": [{"format": f, "blend": BLENDS[b]} for f, b in targets]},
    }


def mesh_groups(fv: FrameVariant, mv: MeshVariant, pv: PassVariant
                ) -> tuple[bindings.Group, ...]:
    frame = bindings.frame_group(fv.many_materials, fv.shadowed)
    return ((frame, bindings.DRAW) + ((pv.group,) if pv.group else ())
            + ((bindings.TEXTURE,) if mv.textured else ()))


class PipelineCache:
    """At most ``max_entries`` pipelines (None: no budget), least recently used go first.  A
    pipeline lives no longer than the device objects its descriptor names (its shader module,
    its layout): ``forget(obj)`` drops those built from ``obj``, as a module cache does when it
    lets a module go."""

    def __init__(self, device, max_entries: int | None = 256) -> None:
        self.device = device
        # the builder's inputs -> (descriptor key, Pipeline); descriptor key -> Pipeline
        self._by_inputs = LruCache("pipeline_inputs", None, max_entries,
                                   on_evict=self._unnamed)
        self.cache = self._by_descriptor = LruCache("pipelines", None, max_entries,
                                                    on_evict=self._dropped)
        self._inputs: dict[Hashable, set] = {}  # descriptor key -> the inputs naming it
        self._built_from: dict[int, set] = {}  # device object uid -> descriptor keys
        self.compiled = 0

    def get(self, inputs: Hashable) -> Pipeline | None:
        """The pipeline kept for ``inputs``, or None: then :meth:`put` builds it."""
        hit = self._by_inputs.get(inputs)
        return None if hit is None else hit[1]

    def put(self, inputs: Hashable, desc: dict, filled: tuple[int, ...],
            nbytes: int = 0) -> Pipeline:
        """The pipeline of descriptor ``desc`` (compiled unless an equal descriptor was),
        kept for ``inputs``; ``nbytes``: what it weighs in a memory budget (the driver's
        compiled code: memory_costs.PIPELINE_BYTES)."""
        key = descriptor_key(desc)
        pipe = self._by_descriptor.get(key)
        if pipe is None:
            pipe = Pipeline(self.device.create_render_pipeline(**desc), filled)
            self._by_descriptor.put(key, pipe, nbytes)
            for uid in gpu_objects(key):
                self._built_from.setdefault(uid, set()).add(key)
            self.compiled += 1
        self._by_inputs.put(inputs, (key, pipe))
        self._inputs.setdefault(key, set()).add(inputs)
        return pipe

    def forget(self, obj: object) -> int:
        """Drop every pipeline built from device object ``obj``; how many went."""
        keys = self._built_from.pop(gpu_uid(obj), set())
        for key in keys:
            if self._by_descriptor.pop(key) is not None:
                self._dropped(key, None)
        return len(keys)

    def _unnamed(self, inputs: Hashable, hit: tuple) -> None:
        names = self._inputs.get(hit[0])
        if names is not None:
            names.discard(inputs)
            if not names:
                del self._inputs[hit[0]]

    def _dropped(self, key: Hashable, _pipe: object) -> None:
        """A pipeline left: so do the inputs that name it and its place in the index."""
        for inputs in self._inputs.pop(key, ()):
            self._by_inputs.pop(inputs)
        for uid in gpu_objects(key):
            deps = self._built_from.get(uid)
            if deps is not None:
                deps.discard(key)
                if not deps:
                    del self._built_from[uid]


@dataclass(frozen=True)
class CompositeVariant:
    """A full-screen pass of composite.wgsl: entry point, target format and blend, its group."""

    entry: str
    fmt: str
    blend: str
    group: bindings.Group
    reversed_z: bool


def shadow_descriptor(module, layout) -> dict:
    """The shadow pass's pipeline: positions only (every mesh's first vertex buffer) and the
    records' modelview (record_layout), both faces, depth only, with a slope-scaled depth bias
    (plan.shadows.DEPTH_SLOPE_BIAS)."""
    return {
        "layout": layout,
        "vertex": {"module": module, "entry_point": "vs_shadow",
                   "buffers": [vertex_layouts(False, False)[0], record_layout(True)]},
        "primitive": {"topology": "triangle-list", "cull_mode": "none"},
        "depth_stencil": {"format": "depth32float", "depth_write_enabled": True,
                          "depth_compare": "less", "depth_bias_slope_scale": DEPTH_SLOPE_BIAS},
        "multisample": {"count": 1},
    }


def composite_descriptor(cv: CompositeVariant, module, layout) -> dict:
    return {
        "layout": layout,
        "vertex": {"module": module, "entry_point": "vs_fullscreen"},
        "primitive": {"topology": "triangle-list"},
        "fragment": {"module": module, "entry_point": cv.entry,
                     "constants": {"REVERSED_Z": float(cv.reversed_z)},
                     "targets": [{"format": cv.fmt, "blend": BLENDS[cv.blend]}]},
    }
