"""Scene preparation for mesh files that carry their own materials (OBJ + MTL, glTF / GLB).

:func:`expand_file_materials` turns every ``file`` mesh whose OBJ names MTL materials into one
inline mesh per material, each with a :class:`~wgpu_shade.scene.Material` made from the MTL
(glTF / GLB files: one inline mesh per primitive, materials by gltf.py's mapping):

* ``Ka`` → ambient, ``Kd`` → diffuse, ``Ks`` → specular, ``Ke`` → emission, ``Ns`` → shininess
  (clamped to >= 0).  Keys the MTL leaves out keep the Material defaults.
* alpha: ``d`` (dissolve) when given; otherwise 1 − ``Tr``; with both, ``d`` wins (``Tr`` is
  ignored); clamped to [0, 1].
* ``illum`` 0 (constant colour): emission = Kd and ambient, diffuse and specular black, so the
  surface shows Kd whatever the lights; 1: specular black (Lambert only); 2: as given (the
  scene's ``render.specular`` model, Blinn–Phong by default).  Any other value is mapped to 2
  (3–10 are model 2 plus reflection / refraction / shadow effects this renderer does not have)
  with a ``warnings.warn``.
* ``map_Kd`` → ``diffuse_texture``, ``map_d`` → ``alpha_texture`` (the file name is the last
  word; options such as ``-s`` are ignored).  Like ``mtllib``, the name must stay inside the
  OBJ's folder (for the service: an uploaded file); one that leaves it is a SceneError.

A scene material whose name equals the MTL material's name overrides it; a mesh that names
``material`` keeps it for all its parts.  New materials are added as ``"<file stem>/<name>"``.

trimesh 5.2 is worked around: the MTL text is parsed here (trimesh drops lines with a trailing
``# comment`` and keeps ``d`` / ``Tr`` only in ``material.kwargs``); the OBJ text is
pre-processed before trimesh sees it by meshfiles.py (which loads every mesh file).
"""

from __future__ import annotations

import warnings
from pathlib import Path

import numpy as np

from ..memory import LruCache, MiB, array_bytes
from ..scene import Material, Mesh, Scene, SceneError
from ..scene.paths import resolve, scrub
from . import meshfiles
from .cache import register
from .gltf import GLTF_SUFFIXES
from .gltf import file_parts as gltf_parts
from .images import charge_texels, measured
from .normals import weld

_TEXTURES_BESIDE = ("the OBJ file's folder (textures must sit beside it, for the service among "
                    "the uploaded files)")

# a file's expansion, by path and stamp (with its MTL files' stamps): bytes of its meshes' arrays
CACHE = register(LruCache("file_expansions", 256 * MiB, 64,
                          lambda entry: array_bytes([m.__dict__ for _, _, m in entry[2] or ()])))


# -- OBJ / MTL text ---------------------------------------------------------------------------

def _floats(values: list[str]) -> list[float] | None:
    try:
        return [float(v) for v in values]
    except ValueError:
        return None


def parse_mtl(text: str) -> dict[str, dict]:
    """{material name: {"Ka": (r, g, b), ..., "Ns": n, "d": d, "Tr": tr, "illum": i}}, read
    from the text directly (comments after ``#`` removed, any whitespace, keys case-blind)."""
    names = {"ka": "Ka", "kd": "Kd", "ks": "Ks", "ke": "Ke", "ns": "Ns", "d": "d", "tr": "Tr",
             "illum": "illum", "map_kd": "map_Kd", "map_d": "map_d"}
    out: dict[str, dict] = {}
    cur = None
    for raw in text.splitlines():
        parts = raw.split("#", 1)[0].split()
        if not parts:
            continue
        key = parts[0].lower()
        if key == "newmtl":
            cur = out.setdefault(" ".join(parts[1:]), {})
            continue
        if cur is None or key not in names:
            continue
        if key.startswith("map_"):
            if len(parts) > 1:
                cur[names[key]] = parts[-1]
            continue
        vals = _floats(parts[1:])
        if not vals:
            continue  # e.g. "Ka spectral file.rfl": not supported, ignored
        name = names[key]
        if name in ("Ka", "Kd", "Ks", "Ke"):
            cur[name] = tuple(vals[:3]) if len(vals) >= 3 else (vals[0],) * 3
        elif name == "illum":
            cur[name] = int(vals[0])
        else:
            cur[name] = vals[0]
    return out


def _texture(values: dict, key: str, folder: Path | None, where: str) -> str | None:
    name = values.get(key)
    if name is None or folder is None:
        return name
    return str(resolve(name, folder, f"{where}: {key}", within=folder, sandbox=_TEXTURES_BESIDE))


def mtl_material(values: dict, where: str = "material", folder: Path | None = None) -> Material:
    """The Material for one MTL entry (the rules in the module docstring); texture names are
    resolved inside ``folder``."""
    if "d" in values:
        alpha = values["d"]
    elif "Tr" in values:
        alpha = 1.0 - values["Tr"]
    else:
        alpha = 1.0
    alpha = min(max(float(alpha), 0.0), 1.0)
    d = Material()
    ka = values.get("Ka", d.ambient[:3])
    kd = values.get("Kd", d.diffuse[:3])
    ks = values.get("Ks", d.specular[:3])
    ke = values.get("Ke", d.emission[:3])
    illum = values.get("illum", 2)
    if illum not in (0, 1, 2):
        warnings.warn(f"{where}: MTL illum {illum} is not supported; rendered as illum 2 "
                      f"(Blinn–Phong / the scene's specular model)", stacklevel=3)
        illum = 2
    if illum == 0:
        ke, ka, kd, ks = kd, (0.0,) * 3, (0.0,) * 3, (0.0,) * 3
    elif illum == 1:
        ks = (0.0,) * 3
    return Material(ambient=(*ka, 1.0), diffuse=(*kd, alpha), specular=(*ks, 1.0),
                    emission=(*ke, 1.0), shininess=max(float(values.get("Ns", 0.0)), 0.0),
                    alpha=alpha, diffuse_texture=_texture(values, "map_Kd", folder, where),
                    alpha_texture=_texture(values, "map_d", folder, where))


# -- per-file work, cached --------------------------------------------------------------------

def _stat(p: Path):
    st = p.stat()
    return (st.st_mtime_ns, st.st_size)


def _mtl_files(path: Path) -> list[Path]:
    """The OBJ's mtllib files; names that leave the OBJ's directory are ignored."""
    libs = []
    for line in path.read_text(errors="replace").splitlines():
        parts = line.split("#", 1)[0].split()
        if parts and parts[0] == "mtllib":
            libs += [p for name in parts[1:] if (p := _beside(path, name)) is not None]
    return libs


def _beside(path: Path, name: str) -> Path | None:
    """The file ``name`` in the OBJ's folder, or None when the name leaves it."""
    try:
        return resolve(name, path.parent, "mtllib", within=path.parent)
    except SceneError:
        return None


def _file_parts(path: Path):
    """[(mtl name, Material, Mesh)] for an OBJ with MTL materials, else None."""
    mtl: dict[str, dict] = {}
    for lib in _mtl_files(path):
        if lib.is_file():
            mtl.update(parse_mtl(lib.read_text(errors="replace")))
    if not mtl:
        return None
    out = []
    for part in meshfiles.parts(meshfiles.load(path)):
        if getattr(part.material, "name", None) not in mtl:
            return None  # a part without a file material: leave the whole file alone
        out.append(_part(path, part, mtl))
    return out or None


def _part(path: Path, part: meshfiles.Part, mtl: dict[str, dict]) -> tuple[str, Material, Mesh]:
    name = part.material.name
    v, f, n, uv, polygons = part.vertices, part.faces, part.normals, part.uv, part.polygons
    if n is None:  # weld corners at the same point so vertex normals see the adjacency
        v, n, f, _, uv = weld(v, f, None, uv, "auto", polygons)
    if len(np.unique(polygons)) == len(f):
        polygons = None  # triangles only: each its own polygon, as without the field
    fields = {"vertices": v, "faces": f, "normals": n, "uvs": uv, "polygons": polygons}
    base = Mesh(**{k: a for k, a in fields.items() if a is not None})
    material = mtl_material(mtl[name], f"{path.name}: material {name!r}", path.parent)
    return name, material, base


def _cached_parts(path: Path):
    try:
        key = (str(path.resolve()), *_stat(path))
    except OSError:
        return None  # geometry.build reports the missing file
    hit = CACHE.get(key)
    if hit is not None:
        libs, stats, parts, texels = hit
        try:
            if [_stat(p) if p.is_file() else None for p in libs] == stats:
                charge_texels(texels, path.name)  # the images the expansion decoded
                return parts
        except OSError:
            pass
    with measured() as texels:
        if path.suffix.lower() in GLTF_SUFFIXES:
            libs, parts = [], gltf_parts(path)  # buffers and images are inside a GLB
        else:
            libs = _mtl_files(path)
            parts = _file_parts(path)
    stats = [_stat(p) if p.is_file() else None for p in libs]
    CACHE.put(key, (libs, stats, parts, texels[0]))
    return parts


def _file_parts_of(name: str, base_dir: str | None, where: str):
    """_cached_parts of the file ``name``; whatever goes wrong in reading it is a SceneError
    naming ``where`` (the mesh's field) and the file, never a server path."""
    p = resolve(name, base_dir, where)
    try:
        return _cached_parts(p)
    except SceneError as e:
        raise SceneError(f"{where}: {scrub(str(e), base_dir)}") from None
    except Exception as e:  # a malformed file that the loaders let through
        raise SceneError(f"{where}: cannot read mesh file {p.name}: "
                         f"{meshfiles.public_reason(e, p)}") from None


def expand_file_materials(scene: Scene) -> Scene:
    """``scene`` with every OBJ ``file`` mesh that has MTL materials split into one inline mesh
    per material, and every glTF / GLB file mesh into one inline mesh per primitive (see the
    module docstring).  Other meshes pass through unchanged; a scene without such meshes is
    returned as it is.  (A glTF file's KHR_lights_punctual lights are a separate step.)"""
    meshes, materials, changed = [], dict(scene.materials), False
    for i, mesh in enumerate(scene.meshes):
        parts = None
        if mesh.file is not None and Path(mesh.file).suffix.lower() in (".obj", *GLTF_SUFFIXES):
            parts = _file_parts_of(mesh.file, scene.base_dir, f"meshes.{i}.file")
        if not parts:
            meshes.append(mesh)
            continue
        changed = True
        stem = Path(mesh.file).stem
        for name, material, base in parts:
            if mesh.material is not None:
                ref = mesh.material
            elif name in scene.materials:
                ref = name  # the scene's own material overrides the file's by name
            else:
                ref, k = f"{stem}/{name}", 1
                while ref in materials and materials[ref] != material:
                    k += 1
                    ref = f"{stem}/{name}#{k}"
                materials[ref] = material
            own = {k: v for k in ("cull", "two_side") if (v := getattr(mesh, k)) is not None}
            meshes.append(base.model_copy(update={
                "transform": mesh.transform, "normal_mode": mesh.normal_mode,
                "material": ref, "back_material": mesh.back_material, **own}))
    if not changed:
        return scene
    return scene.model_copy(update={"meshes": meshes, "materials": materials})
