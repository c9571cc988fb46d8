"""numpy structured dtypes for the WGSL structs, parsed from wgsl/structs.wgsl with WGSL's
alignment rules: the struct layout is written once, in WGSL, and Python follows it."""

from __future__ import annotations

import functools
import re
from importlib import resources
from pathlib import Path

import numpy as np

# WGSL type -> (align, size, numpy format)
_TYPES = {
    "f32": (4, 4, ("<f4", ())),
    "u32": (4, 4, ("<u4", ())),
    "i32": (4, 4, ("<i4", ())),
    "vec2<f32>": (8, 8, ("<f4", (2,))),
    "vec3<f32>": (16, 12, ("<f4", (3,))),
    "vec4<f32>": (16, 16, ("<f4", (4,))),
    "vec4<u32>": (16, 16, ("<u4", (4,))),
    "mat4x4<f32>": (16, 64, ("<f4", (4, 4))),  # column-major: store M.T
}


def wgsl_dir() -> Path:
    """The shader sources: inside the installed package, or ../wgsl in a source checkout."""
    packaged = resources.files("wgpu_shade") / "wgsl"
    if packaged.is_dir():
        return Path(str(packaged))
    return Path(__file__).resolve().parents[2] / "wgsl"


def wgsl_source(*names: str) -> str:
    """Concatenate named WGSL modules in the given order (no macro language, just files)."""
    d = wgsl_dir()
    return "\n".join((d / f"{n}.wgsl").read_text() for n in names)


def _strip_comments(src: str) -> str:
    return re.sub(r"//[^\n]*", "", src)


@functools.cache
def struct_dtypes() -> dict[str, np.dtype]:
    src = _strip_comments(wgsl_source("structs"))
    out: dict[str, np.dtype] = {}
    for name, body in re.findall(r"struct\s+(\w+)\s*\{(.*?)\}", src, re.S):
        names, formats, offsets = [], [], []
        offset, align_max = 0, 1
        for field, typ in re.findall(r"(\w+)\s*:\s*([\w<>]+)\s*,", body):
            align, size, fmt = _TYPES[typ]
            offset = -(-offset // align) * align
            names.append(field)
            formats.append(fmt)
            offsets.append(offset)
            offset += size
            align_max = max(align_max, align)
        itemsize = -(-offset // align_max) * align_max
        out[name] = np.dtype(
            {"names": names, "formats": formats, "offsets": offsets, "itemsize": itemsize}
        )
    return out


@functools.cache
def wgsl_constants() -> dict[str, int]:
    src = _strip_comments(wgsl_source("structs"))
    return {k: int(v) for k, v in re.findall(r"const\s+(\w+)\s*:\s*u32\s*=\s*(\d+)u\s*;", src)}


def zeros(struct: str, n: int | None = None) -> np.ndarray:
    dt = struct_dtypes()[struct]
    return np.zeros(() if n is None else n, dt)
