"""What a scene may be given as besides a Scene, a dict or JSON text: every front end (the API,
the CLI, the service client, batch) passes what it was given through :func:`scene_data`, so a
mesh path or a trimesh object works wherever a scene does.

- a path to a scene file (JSON);
- a path to a mesh file (``MESH_SUFFIXES``): a scene of that one mesh, with no camera and no
  lights, so it gets the fitted camera and the headlight;
- a ``trimesh.Trimesh`` or ``trimesh.Scene``: its triangles as inline meshes (a Scene's node
  transforms as matrices, per-vertex colours kept, each geometry's main colour as its diffuse
  colour). trimesh is recognised by its type's module, so this module never imports it.

Errors are ValueErrors with one line that names what works; :meth:`Scene.parse` turns them into
SceneErrors."""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np

# the mesh files a scene may name, in the order the messages list them (assets/meshfiles.py
# reads them through trimesh and plyfile)
MESH_SUFFIXES = (".obj", ".ply", ".stl", ".glb", ".gltf")


def formats_line() -> str:
    return ("a scene (.json) or a mesh file (" + ", ".join(MESH_SUFFIXES) + "), a dict, JSON "
            "text, a Scene, or a trimesh.Trimesh / trimesh.Scene")


def is_mesh_path(path: str | Path) -> bool:
    return Path(path).suffix.lower() in MESH_SUFFIXES


def is_trimesh(obj: Any) -> bool:
    return type(obj).__module__.split(".")[0] == "trimesh"


def is_path(data: Any) -> bool:
    """A path rather than JSON text (a string that does not open an object)."""
    return isinstance(data, Path) or (isinstance(data, str) and not data.lstrip().startswith("{"))


def read_scene_text(path: Path) -> str:
    """The scene file's text; a file that is no text gets the line naming what works."""
    try:
        return path.read_text(encoding="utf-8")
    except OSError as e:
        raise ValueError(f"cannot read scene file {path}: {e.strerror}") from None
    except UnicodeDecodeError:
        raise ValueError(f"{path.name} is neither a scene (JSON text) nor a mesh file "
                         f"wgpu-shade reads; give {formats_line()}") from None


def scene_data(data: Any) -> tuple[Any, Path | None]:
    """``data`` as what a Scene is parsed from (a Scene, dict or JSON text, unchanged), and the
    folder its file names are relative to (None: the caller's)."""
    if is_trimesh(data):
        return from_trimesh(data), None
    if not is_path(data):
        if isinstance(data, (str, dict)) or hasattr(data, "model_fields"):
            return data, None
        raise ValueError(f"cannot render a {type(data).__name__}: give {formats_line()}")
    path = Path(data)
    if is_mesh_path(path):
        if not path.is_file():
            raise ValueError(f"mesh file not found: {path}")
        full = path.resolve()  # absolute: a dumped scene renders from anywhere
        return {"meshes": [{"file": str(full)}]}, full.parent
    return read_scene_text(path), path.resolve().parent


def _mesh(m: Any, matrix: np.ndarray | None = None) -> dict:
    """One trimesh.Trimesh as an inline mesh."""
    if not hasattr(m, "faces") or len(getattr(m, "faces", ())) == 0:
        raise ValueError(f"a trimesh {type(m).__name__} has no triangles to render")
    mesh: dict[str, Any] = {"vertices": np.asarray(m.vertices, np.float64),
                            "faces": np.asarray(m.faces, np.int64)}
    visual = getattr(m, "visual", None)
    kind = getattr(visual, "kind", None)
    if kind == "vertex":
        mesh["colors"] = np.asarray(visual.vertex_colors, np.float64) / 255.0
    elif kind == "face":  # a face's colour on its corners: the faces' vertices split
        mesh = _split_face_colors(mesh, np.asarray(visual.face_colors, np.float64) / 255.0)
    else:
        main = getattr(getattr(visual, "material", None), "main_color", None)
        if main is not None:
            mesh["material"] = {"diffuse": (np.asarray(main, np.float64) / 255.0).tolist()}
    if matrix is not None and not np.allclose(matrix, np.eye(4)):
        mesh["transform"] = {"matrix": np.asarray(matrix, np.float64).tolist()}
    return mesh


def _split_face_colors(mesh: dict, colors: np.ndarray) -> dict:
    faces = mesh["faces"]
    return {"vertices": mesh["vertices"][faces.reshape(-1)],
            "faces": np.arange(faces.size).reshape(-1, 3),
            "colors": np.repeat(colors, 3, axis=0)}


def from_trimesh(obj: Any) -> dict:
    """A trimesh.Trimesh or trimesh.Scene as a scene dict of inline meshes."""
    if hasattr(obj, "graph") and hasattr(obj, "geometry"):  # a trimesh.Scene
        meshes = []
        for node in obj.graph.nodes_geometry:
            matrix, name = obj.graph[node]
            geom = obj.geometry[name]
            if hasattr(geom, "faces"):  # point clouds and paths have no surface to shade
                meshes.append(_mesh(geom, matrix))
        if not meshes:
            raise ValueError("the trimesh.Scene holds no triangle meshes")
        return {"meshes": meshes}
    return {"meshes": [_mesh(obj)]}
