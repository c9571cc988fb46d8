"""Mesh files through trimesh: the one place they are loaded, and what the rest of assets reads
from what trimesh made (a part's world-space arrays, its file normals, texture coordinates,
vertex colours and material).  geometry.py, obj.py and gltf.py build on it; it imports none of
them.

* OBJ text is pre-processed before trimesh sees it (trimesh 5.2 traps: tabs and runs of
  whitespace normalised, so ``v<TAB>x y z`` lines are kept; negative, relative face indices
  resolved to positive ones), and the files it names (MTL, textures) must stay in its folder.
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
    """trimesh's load of the pre-processed OBJ text (MTL files still found next to it)."""
    text = preprocess_obj(path.read_text(errors="replace"), path.name)
    return _load(io.StringIO(text), "obj", obj_resolver(path))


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
            return _load(f, file_type, resolver)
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
