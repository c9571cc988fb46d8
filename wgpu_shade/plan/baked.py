"""render.specialize = values: a scene's light colours, attenuation and spot shape, its global
ambient and (when every mesh uses one) its material written into the shader as WGSL constants,
in place of wgsl/values.wgsl, which reads them from the uniforms.

On lavapipe every uniform scalar a fragment shader reads is a load per 4x4 block, and constants
let the compiler fold the 0s and 1s scenes are full of (white lights, no ambient).  Light
positions and spot directions are eye space, so they move with the camera: they stay uniforms,
and an orbiting camera keeps its module.  The price: a compile (60-110 ms on lavapipe) for each
new set of values.  The folding changes how the compiler fuses multiply-adds, so the lit colour
may differ from the uniform module's by an ulp of f32 (tests/plan/test_baked.py measures it)."""

from __future__ import annotations

import hashlib
from dataclasses import dataclass

import numpy as np

from ..scene import Scene

MATERIAL_SCAN_MESHES = 64  # above this many meshes the material is not compiled in (not scanned)
# Light fields that follow the camera: read from the uniform even in a specialised module
CAMERA_FIELDS = ("position", "spot_direction")


@dataclass(frozen=True)
class Values:
    """What a specialised module bakes: its key (a digest of the values) and its WGSL."""

    key: str
    lights: np.ndarray  # Light[n], the camera fields zeroed
    global_ambient: np.ndarray  # vec4
    material: np.ndarray | None  # one Material row, or None: read per draw

    def wgsl(self) -> str:
        """The replacement for wgsl/values.wgsl."""
        if self.material is None:
            material = "    return materials[row];\n"
        else:
            material = f"    return {_literal(self.material)};  // every mesh's\n"
        return ("// values.wgsl specialised to one scene's values (wgpu_shade/plan/baked.py)\n"
                "const BAKED: bool = true;\n\n"
                "fn baked_light(i: u32, light: Light) -> Light {\n"
                "    var b = light;\n" + _light_fields(self.lights) + "    return b;\n}\n\n"
                "fn global_ambient() -> vec4<f32> {\n"
                f"    return {_vector(self.global_ambient, 'f32')};\n}}\n\n"
                "fn material_at(row: u32) -> Material {\n" + material + "}\n")


def _light_fields(lights: np.ndarray) -> str:
    """Assignments of every baked field: one line where all lights have it alike, else a case
    a light (a switch, not a constant array: the light loop's index would make the compiler
    copy an indexed constant array to memory)."""
    shared, cases = [], [[] for _ in lights]
    for name in lights.dtype.names:
        if name in CAMERA_FIELDS:
            continue
        col = lights[name]
        if all(np.array_equal(col[0], c) for c in col[1:]):
            shared.append(f"    b.{name} = {_field(col[0])};\n")
        else:
            for k, c in enumerate(col):
                cases[k].append(f"b.{name} = {_field(c)}; ")
    out = "".join(shared)
    if any(cases):
        out += "    switch i {\n" + "".join(
            f"        case {k}u: {{ {''.join(c)}}}\n" for k, c in enumerate(cases)
        ) + "        default: {}\n    }\n"
    return out


def _field(v) -> str:
    v = np.asarray(v)
    kind = "u32" if v.dtype.kind in "ui" else "f32"
    return _scalar(v, kind) if v.ndim == 0 else _vector(v.ravel(), kind)


def values(lights: np.ndarray, frame: np.ndarray, materials: np.ndarray,
           material_row: int | None) -> Values:
    """What a specialised module bakes of the packed ``lights``, ``frame`` and ``materials``;
    ``material_row``: the one material row every mesh uses (front and back), or None."""
    lights = lights.copy()
    for f in CAMERA_FIELDS:
        lights[f] = 0
    ambient = np.ascontiguousarray(frame["global_ambient"]).reshape(4)
    material = None if material_row is None else materials[material_row].copy()
    h = hashlib.blake2b(lights.tobytes(), digest_size=12)
    h.update(ambient.tobytes())
    h.update(b"-" if material is None else material.tobytes())
    return Values(h.hexdigest(), lights, ambient, material)


def single_material(scene: Scene, index: dict) -> int | None:
    """The material row (``index``: Material -> row) every mesh draws with, front and back."""
    if not scene.meshes or len(scene.meshes) > MATERIAL_SCAN_MESHES:
        return None
    refs = {id(r): r for m in scene.meshes for r in (m.material, m.back_material or m.material)}
    rows = {index[scene.material_of(r)] for r in refs.values()}
    return rows.pop() if len(rows) == 1 else None


def _scalar(x, kind: str) -> str:
    if kind == "u32":
        return f"{int(x)}u"
    return f"{float(x)!r}f"  # the float32's exact value (repr of the double holding it)


def _vector(a: np.ndarray, kind: str) -> str:
    return f"vec{len(a)}<{kind}>({', '.join(_scalar(x, kind) for x in a)})"


def _literal(row: np.void) -> str:
    """A struct row as a WGSL constructor, fields in the dtype's (= the WGSL struct's) order."""
    parts = [_field(row[name]) for name in row.dtype.names]
    return f"{_struct_name(row.dtype)}({', '.join(parts)})"


def _struct_name(dtype: np.dtype) -> str:
    from .structs import struct_dtypes

    for name, dt in struct_dtypes().items():
        if dt == dtype:
            return name
    raise KeyError(dtype)
