"""Mesh files through trimesh: the one place they are loaded, and what the rest of assets reads
from what trimesh made (a part's world-space arrays, its file normals, texture coordinates,
vertex colours and material).  geometry.py, obj.py and gltf.py build on it; it imports none of
them.

* OBJ text is pre-processed before trimesh sees it (trimesh 5.2 traps: tabs and runs of
  whitespace normalised, so ``v<TAB>x y z`` lines are kept; negative, relative face indices
  resolved to positive ones), and the files it names (MTL, textures) must stay in its folder.
* An OBJ, PLY or OFF face of 4 or more corners is one polygon for face_sum, though trimesh
  splits it into a fan of triangles (``Part.polygons`` numbers them): for OBJ,
  :func:`obj_polygons` reads the faces' corners from the text and :func:`polygon_ids` finds
  each of trimesh's triangles among them; for PLY / OFF, :func:`fan_polygon_ids` makes the
  triangles trimesh makes of the file's faces, kept when they are exactly the mesh's.
* Whether a part's vertex normals came from the file is read from the loader's output before
  trimesh builds the mesh (``Trimesh.vertex_normals`` is computed from the faces otherwise, and
  trimesh has no public flag for it): the file's own normals are kept, others made here.
"""

from __future__ import annotations

import io
import os
import re
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from ..scene import SceneError
from ..scene.paths import resolve, scrub

# Trimesh.metadata key set on every part loaded here: did the file give its vertex normals?
FILE_NORMALS = "wgpu_shade.file_normals"
# Trimesh.metadata key set on an OBJ's parts (and a PLY's or OFF's mesh) with polygon faces:
# per triangle, the number of the file face it came from
POLYGONS = "wgpu_shade.polygons"
# file types trimesh.load hands back as the mesh itself (not a Scene) when they hold one
_BARE = {"obj", "stl", "ply", "off", "msh", "xaml"}


def preprocess_obj(text: str, name: str = "the OBJ file") -> str:
    """Normalise whitespace and resolve negative (relative) indices in f / l / p lines.  An
    index that is 0, or out of range once resolved, is a SceneError naming ``name`` and the
    line (OBJ counts from 1; a positive index may name a vertex given further down)."""
    rows = [raw.split() for raw in text.splitlines()]  # any whitespace: tabs, runs of spaces
    totals = dict.fromkeys(_KINDS, 0)
    for parts in rows:
        if parts and parts[0] in totals:
            totals[parts[0]] += 1
    counts = dict.fromkeys(_KINDS, 0)
    out = []
    for line, parts in enumerate(rows, 1):
        if not parts:
            out.append("")
            continue
        key = parts[0]
        if key in counts:
            counts[key] += 1
        elif key in ("f", "l", "p"):
            parts = [key, *_absolute_refs(parts[1:], counts, totals, f"{name} line {line}")]
        out.append(" ".join(parts))
    return "\n".join(out) + "\n"


_KINDS = ("v", "vt", "vn")
_WHAT = {"v": "vertex", "vt": "texture coordinate", "vn": "normal"}


def _absolute_refs(refs: list[str], counts: dict[str, int], totals: dict[str, int],
                   where: str) -> list[str]:
    """A face line's ``v/vt/vn`` references with negative indices made positive (counts: the
    v, vt and vn lines so far; totals: in the whole file), each checked to be in range; a
    trailing ``# comment`` dropped."""
    out = []
    for ref in refs:
        if ref.startswith("#"):
            break
        idx = ref.split("/")
        for k, kind in enumerate(_KINDS[:len(idx)]):
            if not idx[k].lstrip("-").isdigit():
                continue  # "1//3" (no texture coordinate), or text trimesh reports
            i = int(idx[k])
            if i < 0:
                i += counts[kind] + 1
            if not 1 <= i <= totals[kind]:
                raise SceneError(f"{where}: {_WHAT[kind]} index {idx[k]} is out of range "
                                 f"({_allowed(counts[kind], totals[kind], kind)})")
            idx[k] = str(i)
        out.append("/".join(idx))
    return out


def _allowed(before: int, total: int, kind: str) -> str:
    if total == 0:
        return f"the file has no {kind} lines"
    rel = f" or -1..-{before} counting back from this line" if before else ""
    return f"OBJ indices start at 1: allowed 1..{total}{rel}"


def obj_resolver(path: Path):
    """trimesh's resolver for the files an OBJ names: those in its folder only (the service's
    uploads must not reach other files)."""
    import trimesh

    class Confined(trimesh.resolvers.FilePathResolver):
        def get(self, name):
            try:
                resolve(name, path.parent, "mtllib", within=path.parent)
            except SceneError:
                raise FileNotFoundError(name) from None
            return super().get(name)

    return Confined(str(path.parent))


def load_obj(path: Path):
    """trimesh's load of the pre-processed OBJ text (MTL files still found next to it), each
    part's triangles numbered by the file polygon they came from (metadata POLYGONS)."""
    text = preprocess_obj(path.read_text(errors="replace"), path.name)
    loaded = _load(io.StringIO(text), "obj", obj_resolver(path))
    polygons = obj_polygons(text)
    if polygons is not None:
        for part in parts(loaded):
            part.mesh.metadata[POLYGONS] = polygon_ids(part.mesh, polygons)
    return loaded


# -- OBJ polygons (face_sum counts each once) ---------------------------------------------------

def obj_polygons(text: str) -> tuple[np.ndarray, np.ndarray, np.ndarray] | None:
    """The fan triangles (corners 0, k, k + 1, as trimesh splits a face) of every ``f`` line
    of the pre-processed OBJ ``text`` with 4 or more corners: (the ``v`` lines' positions
    (N, 3), the triangles' ``v`` indices (T, 3), the number of the face each came from (T,)),
    or None when there is no such face (or a line trimesh reads its own way)."""
    lines = text.splitlines()
    flines = [line for line in lines if line.startswith("f ")]
    by_corners: dict[int, list[int]] = {}  # (pre-processed: one space between references)
    for face, line in enumerate(flines):
        if (n := line.count(" ")) > 3:
            by_corners.setdefault(n, []).append(face)
    if not by_corners:
        return None
    tris, ids = [], []
    try:
        for n, faces in by_corners.items():  # the faces of n corners at once
            refs = re.sub(r"/[^ ]*", "", " ".join(flines[f][2:] for f in faces))
            idx = np.array(refs.split(), np.int64).reshape(-1, n) - 1
            k = np.arange(1, n - 1)
            tris.append(np.stack([np.repeat(idx[:, :1], n - 2, 1), idx[:, k], idx[:, k + 1]],
                                 -1).reshape(-1, 3))
            ids.append(np.repeat(np.array(faces, np.int64) + 1, n - 2))
        vlines = [line for line in lines if line.startswith("v ")]
        if all(line.count(" ") == 3 for line in vlines):
            pos = np.array(" ".join(line[2:] for line in vlines).split(), np.float64)
        else:  # x y z w, or x y z r g b: the first three
            pos = np.array([line.split()[1:4] for line in vlines], np.float64)
        pos, tri, face_ids = pos.reshape(-1, 3), np.concatenate(tris), np.concatenate(ids)
    except ValueError:
        return None
    if tri.min() < 0 or tri.max() >= len(pos):
        return None  # (the face checks report such indices)
    return pos, tri, face_ids


def _row_ids(a: np.ndarray) -> np.ndarray:
    """A number per distinct row of ``a`` (np.unique(axis=0)'s inverse, by one lexsort)."""
    order = np.lexsort(a.T[::-1])
    s = a[order]
    new = np.r_[True, (s[1:] != s[:-1]).any(1)]
    ids = np.empty(len(a), np.int64)
    ids[order] = np.cumsum(new) - 1
    return ids


def polygon_ids(mesh, polygons: tuple | None) -> np.ndarray:
    """Per triangle of the trimesh ``mesh``: the number of the OBJ face it is part of (from
    :func:`obj_polygons`; triangles matched by their corners' positions, in any order), or a
    number of its own (a triangle in the file, or one not found)."""
    f = np.asarray(mesh.faces, np.int64)
    ids = -1 - np.arange(len(f))  # negative: never a file face's number
    if polygons is None or not len(f):
        return ids
    pos, tri, face = polygons
    v = np.asarray(mesh.vertices, np.float64)
    # one number per distinct position (+ 0.0: -0.0 and 0.0 are the same point)
    corner = _row_ids(np.concatenate([pos, v]) + 0.0)
    file_keys = np.sort(corner[:len(pos)][tri], axis=1)
    mesh_keys = np.sort(corner[len(pos):][f], axis=1)
    key = _row_ids(np.concatenate([file_keys, mesh_keys]))
    owner = np.full(int(key.max()) + 1, -1, np.int64)
    owner[key[:len(tri)][::-1]] = face[::-1]  # the first face with the triangle owns it
    found = owner[key[len(tri):]]
    return np.where(found >= 0, found, ids)


def _ply_faces(path: Path, n_triangles: int) -> list | None:
    """A PLY file's faces (vertex index lists, file order), read by plyfile; None when the
    header counts as many faces as the mesh has triangles (no polygons)."""
    from plyfile import PlyData

    with open(path, "rb") as f:
        ply = PlyData.read(f, mmap=False)
    if "face" not in ply or ply["face"].count == n_triangles:
        return None
    face = ply["face"]
    names = [p.name for p in face.properties]
    name = next((k for k in ("vertex_index", "vertex_indices") if k in names), names[0])
    return [np.asarray(f, np.int64).reshape(-1) for f in face[name]]


def _off_faces(path: Path, n_triangles: int) -> list | None:
    """An OFF file's faces (vertex index lists, file order), read as trimesh reads them; None
    when there are as many as the mesh has triangles (no polygons)."""
    lines = [t.split() for raw in path.read_text(errors="replace").splitlines()
             if (t := raw.split("#", 1)[0].strip())]
    if len(lines) < 2:
        return None
    n_v, n_f = int(lines[1][0]), int(lines[1][1])
    if n_f == n_triangles:
        return None
    return [np.asarray(t[1:int(t[0]) + 1], np.int64) for t in lines[2 + n_v:2 + n_v + n_f]]


POLYGON_READERS = {"ply": _ply_faces, "off": _off_faces}  # file types with polygon faces


def fan_polygon_ids(polygons: list) -> tuple[np.ndarray, np.ndarray]:
    """The triangles trimesh makes of the faces ``polygons`` (vertex index lists, file order;
    trimesh.geometry.triangulate_quads: the triangles, then each quad's (0, 1, 2), then each
    quad's (2, 3, 0), then fans (0, k, k + 1) of the larger ones) and per triangle the number
    of the face it came from."""
    n = np.array([len(p) for p in polygons])
    tri, quad, big = (np.flatnonzero(n == 3), np.flatnonzero(n == 4), np.flatnonzero(n > 4))
    if len(quad) == 0 and len(big) == 0:
        return np.array([polygons[i] for i in tri], np.int64).reshape(-1, 3), tri
    q = np.array([polygons[i] for i in quad], np.int64).reshape(-1, 4)
    fans = [(polygons[i][[0, k, k + 1]], i) for i in big for k in range(1, n[i] - 1)]
    faces = np.concatenate([np.array([polygons[i] for i in tri], np.int64).reshape(-1, 3),
                            q[:, [0, 1, 2]], q[:, [2, 3, 0]],
                            np.array([f for f, _ in fans], np.int64).reshape(-1, 3)])
    ids = np.concatenate([tri, quad, quad, np.array([i for _, i in fans], np.int64)])
    return faces, ids.astype(np.int64)


def mark_file_polygons(loaded, path: Path, file_type: str) -> None:
    """Set POLYGONS on a PLY / OFF file's mesh when its triangles are exactly the ones trimesh
    makes of the file's faces (a re-indexed mesh, e.g. split at texture seams, is left with
    its triangles as polygons)."""
    import trimesh

    if not isinstance(loaded, trimesh.Trimesh):
        return
    try:
        polygons = POLYGON_READERS[file_type](path, len(loaded.faces))
    except Exception:  # trimesh read it: what it made stands (each triangle its own polygon)
        return
    if not polygons or all(len(p) == 3 for p in polygons):
        return
    faces, ids = fan_polygon_ids(polygons)
    if np.array_equal(faces, np.asarray(loaded.faces, np.int64)):
        loaded.metadata[POLYGONS] = ids


def load(path: Path):
    """What trimesh loads from a mesh file (OBJ text pre-processed): a Trimesh, or a Scene of
    them (always for glTF / GLB).  Raises SceneError."""
    import trimesh
    from trimesh.exchange.load import mesh_loaders

    file_type = path.suffix.lower().lstrip(".")
    try:
        if file_type == "obj":
            return load_obj(path)
        if file_type not in mesh_loaders:  # archives, 2D paths, voxels: no file normals known
            return trimesh.load(str(path), process=False)
        resolver = trimesh.resolvers.FilePathResolver(os.path.abspath(path))
        with open(path, "rb") as f:
            loaded = _load(f, file_type, resolver)
        if file_type in POLYGON_READERS:
            mark_file_polygons(loaded, path, file_type)
        return loaded
    except SceneError:
        raise
    except Exception as e:  # trimesh raises many kinds
        raise SceneError(f"cannot load mesh file {path.name}: {public_reason(e, path)}") \
            from None


_ESCAPES = re.compile(r"'(.*)' escapes resolver root '.*", re.S)


def public_reason(e: BaseException, path: Path) -> str:
    """What went wrong in loading ``path``, as a user may read it: never a server path (the
    file's folder is cut from the text) nor a missing Python module's name."""
    if isinstance(e, ImportError):  # e.g. trimesh's text decoding wanting charset_normalizer
        return (f"not a readable {path.suffix.lstrip('.').upper() or 'mesh'} file (reading it "
                "needs an optional package this installation lacks)")
    if isinstance(e, KeyError) and e.args:
        return f"malformed file: a field it needs is missing ({e.args[0]!r})"
    text = str(e)
    if m := _ESCAPES.match(text):  # trimesh's resolver: a reference outside the folder
        return f"it refers to {m.group(1)!r}, which leaves the mesh file's folder"
    return scrub(text, path.parent)


def _load(file_obj, file_type: str, resolver):
    """trimesh.load(file_obj, file_type, resolver, process=False) for a type trimesh has a mesh
    loader for, with each part's FILE_NORMALS set from the loader's keyword arguments (which
    hold ``vertex_normals`` only when the file did)."""
    import trimesh
    from trimesh.exchange.load import mesh_loaders

    kwargs = {"process": False}
    kwargs.update(mesh_loaders[file_type](file_obj=file_obj, file_type=file_type,
                                          resolver=resolver, metadata=None, process=False))
    for part in kwargs["geometry"].values() if "geometry" in kwargs else [kwargs]:
        if isinstance(part, dict):
            normals, vertices = part.get("vertex_normals"), part.get("vertices")
            given = normals is not None and np.shape(normals) == np.shape(vertices)
            part["metadata"] = {**(part.get("metadata") or {}), FILE_NORMALS: given}
    loaded = trimesh.load_scene(kwargs)
    if file_type in _BARE and len(loaded.geometry) == 1:  # as trimesh.load returns it
        return next(iter(loaded.geometry.values()))
    return loaded


@dataclass(frozen=True, eq=False)
class Part:
    """One triangle mesh of a loaded file, placed by its node: ``name`` (the geometry's name in
    a Scene, else ""), ``mesh`` (the trimesh.Trimesh), ``matrix`` (4×4 world transform)."""

    name: str
    mesh: object
    matrix: np.ndarray

    @property
    def vertices(self) -> np.ndarray:
        """World-space positions, float64."""
        m = self.matrix
        return np.asarray(self.mesh.vertices, np.float64) @ m[:3, :3].T + m[:3, 3]

    @property
    def faces(self) -> np.ndarray:
        return np.asarray(self.mesh.faces, np.int64)

    @property
    def normals(self) -> np.ndarray | None:
        """The file's vertex normals in world space (by the inverse transpose), else None."""
        if not self.mesh.metadata.get(FILE_NORMALS, False):
            return None
        n = np.asarray(self.mesh.vertex_normals, np.float64)
        return n @ np.linalg.inv(self.matrix[:3, :3])

    @property
    def polygons(self) -> np.ndarray:
        """Per triangle, the number of the polygon it is part of (an OBJ face of 4 or more
        corners); elsewhere every triangle is one of its own."""
        ids = self.mesh.metadata.get(POLYGONS)
        if ids is None or len(ids) != len(self.mesh.faces):
            return np.arange(len(self.mesh.faces))
        return np.unique(ids, return_inverse=True)[1].reshape(-1)

    @property
    def uv(self) -> np.ndarray | None:
        """Texture coordinates (TextureVisuals.uv, one per vertex), else None."""
        g = self.mesh
        uv = getattr(getattr(g, "visual", None), "uv", None)
        if getattr(g.visual, "kind", None) != "texture" or uv is None:
            return None
        if len(uv) != len(g.vertices):
            return None
        return np.asarray(uv, np.float64)[:, :2]

    @property
    def colors(self) -> np.ndarray | None:
        """Per-vertex RGBA in [0, 1] when the file has vertex colours, else None."""
        visual = self.mesh.visual
        if getattr(visual, "kind", None) != "vertex":
            return None
        return np.asarray(getattr(visual, "vertex_colors", None), np.float64) / 255.0

    @property
    def material(self):
        """The trimesh material (an OBJ's SimpleMaterial, a glTF PBRMaterial), or None."""
        return getattr(getattr(self.mesh, "visual", None), "material", None)


def parts(loaded) -> list[Part]:
    """The triangle meshes in what :func:`load` returned, each with its world transform."""
    import trimesh

    if isinstance(loaded, trimesh.Scene):
        out = []
        for node in loaded.graph.nodes_geometry:
            matrix, name = loaded.graph[node]
            g = loaded.geometry.get(name)
            if isinstance(g, trimesh.Trimesh) and len(g.faces):
                out.append(Part(name, g, np.asarray(matrix, np.float64)))
        return out
    return [Part("", loaded, np.eye(4))] if isinstance(loaded, trimesh.Trimesh) else []
