"""What a scene will draw, counted before anything is built or parsed: triangles and vertices
of primitives (from their subdivisions), inline arrays (their lengths) and mesh files (from
their headers, or for OBJ from its ``v`` and ``f`` lines, read as bytes: no geometry made).  A
limit is checked on these counts first, so a scene that is too big is refused in milliseconds,
not after seconds of building and framing it (the exact count after building stays the final
check).  A file's count is a lower bound where the header says less than the mesh becomes
(polygons split into fans, instanced glTF meshes)."""

from __future__ import annotations

import json
import math
import struct
from dataclasses import dataclass
from pathlib import Path

from ..scene import Mesh, Scene
from ..scene.paths import resolve

HEADER_BYTES = 1 << 16  # a PLY / OFF header is read this far at most


@dataclass(frozen=True)
class Counts:
    triangles: int = 0
    vertices: int = 0

    def __add__(self, other: Counts) -> Counts:
        return Counts(self.triangles + other.triangles, self.vertices + other.vertices)


def primitive_counts(mesh: Mesh) -> Counts:
    """A primitive's triangles and vertices, as geometry.py makes them."""
    s = mesh.subdivisions
    if mesh.primitive == "sphere":  # icosphere: 20·4^s faces, 10·4^s + 2 vertices
        s = 3 if s is None else s
        return Counts(20 * 4 ** s, 10 * 4 ** s + 2)
    if mesh.primitive == "plane":
        cells = 2 ** (0 if s is None else s)
        return Counts(2 * cells * cells, (cells + 1) ** 2)
    if mesh.primitive == "cube":
        return Counts(12, 24)
    s = min(3 if s is None else s, 5)  # torus: geometry._torus's grid
    nu, nv = max(12 * 2 ** s // 2, 6), max(6 * 2 ** s // 2, 3)
    return Counts(2 * nu * nv, (nu + 1) * (nv + 1))


def mesh_counts(mesh: Mesh, base_dir: str | None, where: str) -> Counts:
    if mesh.primitive is not None:
        return primitive_counts(mesh)
    if mesh.file is not None:
        path = resolve(mesh.file, base_dir, f"{where}.file")
        return file_counts(path) if path.is_file() else Counts()
    return Counts(0 if mesh.faces is None else len(mesh.faces),
                  0 if mesh.vertices is None else len(mesh.vertices))


def scene_counts(scene: Scene) -> list[Counts]:
    """Each mesh's counts: nothing built, no file parsed."""
    return [mesh_counts(m, scene.base_dir, f"meshes.{i}") for i, m in enumerate(scene.meshes)]


def file_counts(path: Path) -> Counts:
    """A mesh file's triangles and vertices from its header or lines; Counts() for a kind it
    cannot count (the build's own count then decides)."""
    reader = _READERS.get(path.suffix.lower())
    if reader is None:
        return Counts()
    try:
        return reader(path)
    except Exception:  # malformed, in any of many ways: the loader says what is wrong with it
        return Counts()


def _obj(path: Path) -> Counts:
    """``f`` lines (each at least one triangle: a lower bound, exact for triangle meshes) and
    ``v`` lines, counted on the bytes (bytes.count: tens of milliseconds for 50 MB)."""
    data = b"\n" + path.read_bytes()
    lines = lambda key: sum(data.count(b"\n" + key + sep) for sep in (b" ", b"\t"))  # noqa: E731
    return Counts(lines(b"f"), lines(b"v"))


def _header(path: Path) -> list[str]:
    with open(path, "rb") as f:
        head = f.read(HEADER_BYTES)
    return head.split(b"end_header")[0].decode("ascii", "replace").splitlines()


def _ply(path: Path) -> Counts:
    counts = {}
    for line in _header(path):
        words = line.split()
        if len(words) == 3 and words[0] == "element":
            counts[words[1]] = int(words[2])
    return Counts(counts.get("face", 0), counts.get("vertex", 0))


def _off(path: Path) -> Counts:
    lines = [ln.split("#")[0].strip() for ln in _header(path)]
    lines = [ln for ln in lines if ln]
    head = lines[0].split()
    numbers = head[1:] if len(head) > 1 else lines[1].split()
    return Counts(int(numbers[1]), int(numbers[0]))


def _stl(path: Path) -> Counts:
    size = path.stat().st_size
    with open(path, "rb") as f:
        head = f.read(84)
    if len(head) == 84:
        n = struct.unpack("<I", head[80:84])[0]
        if size == 84 + 50 * n:  # binary
            return Counts(n, 3 * n)
    n = path.read_bytes().count(b"endfacet")
    return Counts(n, 3 * n)


def _gltf_doc(path: Path) -> dict:
    data = path.read_bytes()
    if path.suffix.lower() == ".glb":
        length, kind = struct.unpack("<II", data[12:20])
        if kind != 0x4E4F534A:  # "JSON"
            raise ValueError("no JSON chunk")
        data = data[20:20 + length]
    return json.loads(data)


def _gltf(path: Path) -> Counts:
    """Each node's mesh (each mesh once if no node names it): its primitives' triangles
    (indices, else positions, over 3) and positions."""
    doc = _gltf_doc(path)
    accessors, meshes = doc.get("accessors", []), doc.get("meshes", [])
    used = [n["mesh"] for n in doc.get("nodes", []) if isinstance(n.get("mesh"), int)]
    total = Counts()
    for k in used or range(len(meshes)):
        for p in meshes[k].get("primitives", []):
            if p.get("mode", 4) != 4:  # not a triangle list: the loader decides
                continue
            n_pos = _count(accessors[p["attributes"]["POSITION"]])
            n_idx = _count(accessors[p["indices"]]) if "indices" in p else n_pos
            total += Counts(math.floor(n_idx / 3), n_pos)
    return total


def _count(accessor: dict) -> int:
    n = accessor["count"]
    if not isinstance(n, int) or isinstance(n, bool) or n < 0:
        raise ValueError("not a count")  # a malformed file: the loader says so
    return n


_READERS = {".obj": _obj, ".ply": _ply, ".off": _off, ".stl": _stl, ".gltf": _gltf,
            ".glb": _gltf}
