"""Triangle meshes in float64 from a scene's Mesh: primitives, inline arrays or files (trimesh),
with vertex normals from the source or from face normals (the lecture's normalised sum, or area-
or angle-weighted; normals.py).  Both the GPU path and the reference renderer start from these
arrays; files are loaded by meshfiles.py."""

from __future__ import annotations

import functools
import math
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from ..scene import Mesh, SceneError
from ..scene.paths import resolve
from . import meshfiles
from .normals import face_normals, unit, vertex_normals, weld

__all__ = ["MeshData", "build", "face_normals", "finish", "flat_arrays", "sphere_uv", "unit",
           "vertex_normals", "weld"]


@dataclass(frozen=True, eq=False)
class MeshData:
    positions: np.ndarray  # (V, 3) float64, model space
    normals: np.ndarray  # (V, 3) float64, unit or zero
    faces: np.ndarray  # (F, 3) int64
    colors: np.ndarray | None  # (V, 4) float64 or None
    uv: np.ndarray | None = None  # (V, 2) float64 texture coordinates, when asked for

    @property
    def n_triangles(self) -> int:
        return len(self.faces)


# -- primitives ---------------------------------------------------------------------------

# trimesh's icosahedron (trimesh/resources/creation.json), the icosphere's start
_A, _B = 0.5257311121191336, 0.85065080835204
_ICO_VERTICES = ((-_A, _B, 0.0), (_A, _B, 0.0), (-_A, -_B, 0.0), (_A, -_B, 0.0),
                 (0.0, -_A, _B), (0.0, _A, _B), (0.0, -_A, -_B), (0.0, _A, -_B),
                 (_B, 0.0, -_A), (_B, 0.0, _A), (-_B, 0.0, -_A), (-_B, 0.0, _A))
_ICO_FACES = ((0, 11, 5), (0, 5, 1), (0, 1, 7), (0, 7, 10), (0, 10, 11), (1, 5, 9), (5, 11, 4),
              (11, 10, 2), (10, 7, 6), (7, 1, 8), (3, 9, 4), (3, 4, 2), (3, 2, 6), (3, 6, 8),
              (3, 8, 9), (4, 9, 5), (2, 4, 11), (6, 2, 10), (8, 6, 7), (9, 8, 1))


def _to_radius(v: np.ndarray) -> None:
    """Push the vertices onto the unit sphere in place, as trimesh's icosphere does."""
    scalar = np.sqrt(np.dot(v**2, [1, 1, 1]))
    v += v / scalar.reshape((-1, 1)) * (1.0 - scalar).reshape((-1, 1))


def _subdivide(v: np.ndarray, f: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Every face split in four at its edges' midpoints: trimesh.remesh.subdivide's arithmetic
    and vertex order (unique edges sorted by trimesh's packed row key, (hi << 32) ^ lo)."""
    edges = np.sort(f[:, [0, 1, 1, 2, 2, 0]].reshape((-1, 2)), axis=1)
    off = np.int64(2**31)  # grouping.hashable_rows: two int columns in one uint64
    key = (edges[:, 0] + off).astype(np.uint64) ^ ((edges[:, 1] + off).astype(np.uint64)
                                                   << np.uint64(32))
    _, unique, inverse = np.unique(key, return_index=True, return_inverse=True)
    mid = v[edges[unique]].mean(axis=1)
    m = inverse.reshape((-1, 3)) + len(v)
    faces = np.column_stack([f[:, 0], m[:, 0], m[:, 2], m[:, 0], f[:, 1], m[:, 1],
                             m[:, 2], m[:, 1], f[:, 2], m[:, 0], m[:, 1], m[:, 2]])
    return np.vstack((v, mid)), faces.reshape((-1, 3))


@functools.lru_cache(maxsize=32)
def _icosphere(subdivisions: int) -> tuple[np.ndarray, np.ndarray]:
    """The unit icosphere, bit for bit trimesh.creation.icosphere's (tests/test_startup.py
    compares them) without importing trimesh (0.3-0.5 s of a new process)."""
    v, f = np.array(_ICO_VERTICES, np.float64), np.array(_ICO_FACES, np.int64)
    for _ in range(subdivisions):
        v, f = _subdivide(v, f)
        _to_radius(v)
    if subdivisions <= 0:
        _to_radius(v)
    return v / np.linalg.norm(v, axis=1, keepdims=True), f


def _grid(nu: int, nv: int) -> np.ndarray:
    """Faces of an (nu+1)×(nv+1) vertex grid, counter-clockwise seen from +normal: every
    quad's first triangle, then every quad's second (:func:`_grid_quads` numbers them)."""
    i, j = np.meshgrid(np.arange(nu), np.arange(nv), indexing="ij")
    a = (i * (nv + 1) + j).ravel()
    b, c, d = a + (nv + 1), a + (nv + 2), a + 1
    return np.concatenate([np.stack([a, b, c], 1), np.stack([a, c, d], 1)])


def _grid_quads(faces: np.ndarray) -> np.ndarray:
    """The quad of each of :func:`_grid`'s faces, for face_sum."""
    n = len(faces) // 2
    return np.arange(2 * n) % n


def _plane(size: float, cells: int):
    t = np.linspace(-size / 2, size / 2, cells + 1)
    x, y = np.meshgrid(t, t, indexing="ij")
    pos = np.stack([x.ravel(), y.ravel(), np.zeros(x.size)], 1)
    nrm = np.tile([0.0, 0.0, 1.0], (len(pos), 1))
    return pos, nrm, _grid(cells, cells), pos[:, :2] / size + 0.5


def _cube(size: float):
    """24 vertices (4 per face) so each face keeps its own normal, 12 triangles."""
    pos, nrm, faces, uv = [], [], [], []
    h = size / 2
    for axis in range(3):
        for sign in (1.0, -1.0):
            n = np.zeros(3)
            n[axis] = sign
            u = np.zeros(3)
            u[(axis + 1) % 3] = 1.0
            w = np.cross(n, u)
            base = len(pos)
            for du, dw in ((-1, -1), (1, -1), (1, 1), (-1, 1)):
                pos.append((n + du * u + dw * w) * h)
                nrm.append(n)
                uv.append(((du + 1) / 2, (dw + 1) / 2))
            faces += [(base, base + 1, base + 2), (base, base + 2, base + 3)]
    return np.array(pos), np.array(nrm), np.array(faces, np.int64), np.array(uv, np.float64)


def _torus(radius: float, tube: float, subdivisions: int):
    nu, nv = 12 * 2 ** min(subdivisions, 5) // 2, 6 * 2 ** min(subdivisions, 5) // 2
    nu, nv = max(nu, 6), max(nv, 3)
    u = np.linspace(0, 2 * math.pi, nu + 1)
    v = np.linspace(0, 2 * math.pi, nv + 1)
    uu, vv = np.meshgrid(u, v, indexing="ij")
    ring = np.stack([np.cos(uu), np.sin(uu), np.zeros_like(uu)], -1)
    nrm = ring * np.cos(vv)[..., None] + np.array([0, 0, 1.0]) * np.sin(vv)[..., None]
    pos = ring * radius + nrm * tube
    uv = np.stack([uu / (2 * math.pi), vv / (2 * math.pi)], -1)
    return pos.reshape(-1, 3), nrm.reshape(-1, 3), _grid(nu, nv), uv.reshape(-1, 2)


def sphere_uv(v: np.ndarray, f: np.ndarray):
    """Longitude / latitude texture coordinates of a unit sphere's vertices (see Mesh), with
    the vertices of triangles across the u = 0 / 1 seam and at the poles split: (vertices,
    faces, uv), vertices rows taken from ``v``."""
    u = 0.5 + np.arctan2(v[:, 0], v[:, 2]) / (2 * math.pi)
    w = 0.5 + np.arcsin(np.clip(v[:, 1], -1, 1)) / math.pi
    cu = u[f]  # (F, 3) per corner
    wraps = cu.max(1) - cu.min(1) > 0.5
    cu = np.where(wraps[:, None] & (cu < 0.5), cu + 1.0, cu)  # repeat wrapping makes u+1 = u
    pole = np.abs(v[f][:, :, 1]) > 1 - 1e-12
    others = np.where(pole, 0.0, cu).sum(1) / np.maximum((~pole).sum(1), 1)
    cu = np.where(pole, others[:, None], cu)  # a pole's u: the mean of its triangle's others
    keys = np.stack([f.ravel(), np.round(cu.ravel() * 2**30)], 1)
    _, first, inverse = np.unique(keys, axis=0, return_index=True, return_inverse=True)
    vert = f.ravel()[first]
    return vert, inverse.reshape(f.shape), np.stack([cu.ravel()[first], w[vert]], 1)


def _primitive(mesh: Mesh, want_uv: bool = False):
    """(positions, normals, faces, uv, polygons): the plane's, cube's and torus's quads are
    polygons (two triangles each); the sphere's triangles are its own."""
    s = mesh.subdivisions
    if mesh.primitive == "sphere":
        v, f = _icosphere(3 if s is None else s)
        if want_uv:
            rows, f, uv = sphere_uv(v, f)
            return v[rows] * mesh.radius, v[rows].copy(), f, uv, None
        return v * mesh.radius, v.copy(), f, None, None
    if mesh.primitive == "cube":
        pos, nrm, faces, uv = _cube(mesh.size)
        return pos, nrm, faces, uv, np.arange(len(faces)) // 2  # faces made two a square
    if mesh.primitive == "plane":
        pos, nrm, faces, uv = _plane(mesh.size, 1 if s is None else 2**s)
    else:
        pos, nrm, faces, uv = _torus(mesh.radius, mesh.tube_radius, 3 if s is None else s)
    return pos, nrm, faces, uv, _grid_quads(faces)


# -- files --------------------------------------------------------------------------------

def _load_file(path: Path, want_uv: bool = False, normal_mode: str = "auto"):
    if not path.is_file():
        raise SceneError(f"mesh file not found: {path.name}")
    # no force="mesh": concatenating a Scene that way drops the file's vertex normals
    found = meshfiles.parts(meshfiles.load(path))
    if not found:
        raise SceneError(f"mesh file {path.name} holds no triangle mesh")
    pos, nrm, faces, cols, uvs, polys = [], [], [], [], [], []
    offset = 0
    for part in found:
        polys.append(part.polygons + (polys[-1].max() + 1 if polys else 0))
        uvs.append(part.uv)
        pos.append(part.vertices)
        faces.append(part.faces + offset)
        offset += len(pos[-1])
        nrm.append(part.normals)
        cols.append(part.colors)
    normals = None if any(n is None for n in nrm) else np.concatenate(nrm)
    colors = None if any(c is None for c in cols) else np.concatenate(cols)
    uv = None if any(t is None for t in uvs) else np.concatenate(uvs)
    pos, faces, polygons = np.concatenate(pos), np.concatenate(faces), np.concatenate(polys)
    if normals is None:  # (normals made here already follow normal_mode: True)
        return (*weld(pos, faces, colors, uv if want_uv else None, normal_mode, polygons),
                want_uv, polygons)
    return pos, normals, faces, colors, uv, False, polygons


def build(mesh: Mesh, base_dir: str | None = None, where: str = "mesh",
          uv: bool = False) -> MeshData:
    """The mesh's arrays in model space (with texture coordinates when ``uv``; without, the
    arrays of an untextured mesh stay as they were). Raises SceneError naming ``where``."""
    colors = tex = None
    polygons = mesh.polygons  # inline; primitives and files: their own
    if mesh.primitive is not None:
        pos, nrm, faces, tex, polygons = _primitive(mesh, uv)
    elif mesh.vertices is not None:
        pos = np.asarray(mesh.vertices, np.float64)
        faces = np.asarray(mesh.faces, np.int64)
        nrm = None if mesh.normals is None else np.asarray(mesh.normals, np.float64)
        if mesh.colors is not None:
            colors = np.asarray(mesh.colors, np.float64)
        if mesh.uvs is not None:
            tex = np.asarray(mesh.uvs, np.float64)
    else:
        p = resolve(mesh.file, base_dir, f"{where}.file")
        if not p.is_file():
            raise SceneError(f"{where}.file: mesh file not found: {mesh.file!r}")
        try:
            pos, nrm, faces, colors, tex, welded, polygons = _load_file(p, uv, mesh.normal_mode)
        except SceneError as e:  # the file's own fault: named by the field and the file
            raise SceneError(f"{where}.file: {e}") from None
        where = f"{where} ({p.name})"
    if uv and tex is None:
        raise SceneError(f"{where}: the material has a texture but the mesh has no texture "
                         f"coordinates (give uvs, or a file with them)")
    if mesh.file is not None and welded:  # normals made on the welded mesh already
        return finish(pos, nrm, faces, colors, "auto", where, tex)
    return finish(pos, nrm, faces, colors, mesh.normal_mode, where, tex if uv else None,
                  polygons)


def finish(pos, nrm, faces, colors, normal_mode: str, where: str, uv=None,
           polygons=None) -> MeshData:
    """Check the arrays and make the vertex normals (``polygons``: per face, the polygon it is
    part of, for face_sum)."""
    if len(faces) == 0:
        raise SceneError(f"{where}: mesh has no faces")
    if faces.min() < 0 or faces.max() >= len(pos):
        raise SceneError(f"{where}: face indices outside 0..{len(pos) - 1}")
    for name, arr in (("vertices", pos), ("normals", nrm), ("colors", colors), ("uvs", uv)):
        if arr is not None and not np.isfinite(arr).all():
            bad = int(np.argmax(~np.isfinite(arr).all(axis=1)))
            raise SceneError(f"{where}: {name}[{bad}] = {arr[bad].tolist()} is not finite")
    if normal_mode != "auto" or nrm is None:
        nrm = vertex_normals(pos, faces, "face_sum" if normal_mode == "auto" else normal_mode,
                             polygons)
    else:
        nrm = unit(nrm)
    return MeshData(pos, nrm, faces, colors, uv)


def flat_arrays(md: MeshData, gl_provoking: bool):
    """De-indexed triangles for flat shading: (positions, shade_points, shade_normals, colors),
    each (3F, k), and the corners' texture coordinates (or None).  Every corner of a face
    carries the same shade point and normal, so the colour is one per primitive.
    ``gl_provoking``: OpenGL's rule, the last vertex's position, normal and colour; otherwise
    the face centroid and unit face normal (colour: the corners' mean)."""
    tri = md.faces
    pos = md.positions[tri]  # (F, 3, 3)
    if gl_provoking:
        sp, sn = pos[:, 2], md.normals[tri[:, 2]]
        col = None if md.colors is None else md.colors[tri[:, 2]]
    else:
        sp, sn = pos.mean(1), unit(face_normals(md.positions, tri))
        col = None if md.colors is None else md.colors[tri].mean(1)
    rep = lambda a: None if a is None else np.repeat(a, 3, axis=0)  # noqa: E731
    uv = None if md.uv is None else md.uv[tri].reshape(-1, 2)
    return pos.reshape(-1, 3), rep(sp), rep(sn), rep(col), uv
