"""The cheap checks of a request body, before it is queued (sizes, numbers, file names, inline
and base64 mesh arrays), and the schema's validation with the limits that need it, which runs on
the device thread.  No scene names a path on disk: meshes, textures and IES files name uploads.

The limits count the scene as it renders: :func:`validate` expands its files first (a glTF's
KHR_lights_punctual lights join ``lights`` for ``max_lights``; a mesh file's materials or glTF
primitives become meshes for ``max_meshes``).  Whatever preparing the scene and its files raises
is the user's error, a 422 naming the field and the file as uploaded (never the upload folder
nor a Python module); only the device failing is a 5xx."""

from __future__ import annotations

import base64
import binascii
import io
import json
import logging
import re
from collections.abc import Collection, Mapping
from typing import Any

import numpy as np

from ..api import expand, scene_counts, shadow_texels, triangle_count
from ..encode import needs
from ..scene import Scene, SceneError
from ..scene.paths import scrub
from ..scene.sources import MESH_SUFFIXES
from .config import ServiceConfig
from .errors import ApiError, check_limit, invalid, json_number, over_limit, short

IMAGE_SUFFIXES = (".png", ".jpg", ".jpeg")  # textures (MTL map_Kd / map_d, Material fields)
IES_SUFFIXES = (".ies",)  # intensity diagrams (lights[].distribution.ies)
UPLOAD_SUFFIXES = (*MESH_SUFFIXES, ".mtl", ".bin", *IMAGE_SUFFIXES, *IES_SUFFIXES)  # .bin: glTF
_NAME = re.compile(r"[A-Za-z0-9][A-Za-z0-9._-]{0,127}")
# inline mesh arrays: (numpy kind, allowed row widths, base64 dtype)
ARRAYS = {"vertices": ("f", (3,), "<f4"), "normals": ("f", (3,), "<f4"), "uvs": ("f", (2,), "<f4"),
           "colors": ("f", (3, 4), "<f4"), "faces": ("i", (3,), "<u4")}
_BIG_LISTS = {"lights": "max_lights", "meshes": "max_meshes"}
_MAX_ITEMS = 64  # any other list or object (the schema needs 4×4 at most)...
# ...but for the sampled curves: spectra (values, wavelengths; the gallery's have 81 samples)
# and intensity diagrams (angles_deg, intensity)
_SAMPLED = ("values", "wavelengths", "angles_deg", "intensity")
_MAX_SAMPLES = 1024
log = logging.getLogger("wgpu_shade.service")


def plain_name(name: object) -> bool:
    return isinstance(name, str) and _NAME.fullmatch(name) is not None and ".." not in name


def parse_json(body: bytes) -> Any:
    def no_constant(c: str) -> None:
        raise ValueError(f"{c} is not valid JSON")

    try:
        return json.loads(body, parse_constant=no_constant)
    except RecursionError:
        raise ApiError(400, "invalid_request", "body is not valid JSON: nested too deep") \
            from None
    except ValueError as e:  # JSONDecodeError, bad UTF-8, NaN/Infinity, over-long integers
        raise ApiError(400, "invalid_request", f"body is not valid JSON: {e}") from None


def _array(value: Any, path: str, name: str, cfg: ServiceConfig) -> np.ndarray | list:
    """An inline mesh array (JSON rows or base64) as a checked numpy array, so that broken data
    is rejected here with one message instead of one pydantic error per element."""
    kind, widths, dtype = ARRAYS[name]
    if path.endswith("_b64"):
        if not isinstance(value, str):
            raise invalid(f"{path}: must be a base64 string")
        try:
            raw = base64.b64decode(value, validate=True)
        except (binascii.Error, ValueError):
            raise invalid(f"{path}: not valid base64") from None
        width = widths[-1]
        if len(raw) % (4 * width):
            raise invalid(f"{path}: {len(raw)} bytes is not a whole number of {width}-component "
                           f"little-endian {dtype[1:]} rows")
        arr = np.frombuffer(raw, dtype).reshape(-1, width)
    else:
        if not isinstance(value, list) or not value:
            return value  # the schema reports wrong types and empty lists
        try:
            arr = np.asarray(value)
        except (ValueError, OverflowError):
            arr = np.empty(0, object)  # ragged
        if arr.dtype.kind == "f" and kind == "i" and np.all(np.isfinite(arr)) \
                and np.array_equal(arr, np.floor(arr)):
            arr = arr.astype(np.int64)  # 2.0 is an index, as pydantic would take it
    allowed = "iu" if kind == "i" else "iuf"
    if arr.ndim != 2 or arr.shape[1] not in widths or arr.dtype.kind not in allowed:
        what = "integer" if kind == "i" else "number"
        rows = " or ".join(f"{w} {what}s" for w in widths)
        raise invalid(f"{path}: must be a list of rows of {rows}")
    if kind == "f":
        bad = ~np.isfinite(arr).all(1)
        if bad.any():
            i = int(np.argmax(bad))
            raise invalid(f"{path}[{i}] = {arr[i].tolist()}: must be finite (no NaN or inf)")
    if arr.size and np.abs(arr).max() > cfg.max_abs_number:
        i = int(np.argmax((np.abs(arr) > cfg.max_abs_number).any(1)))
        raise over_limit("max_abs_number", float(np.abs(arr[i]).max()), cfg.max_abs_number,
                     f"|{path}[{i}]|")
    return arr.astype(np.int64 if kind == "i" else np.float64)


def _prepare_mesh(m: dict, i: int, uploads: Collection[str], cfg: ServiceConfig,
                  ) -> tuple[int, int]:
    """Checks a raw mesh in place; returns its (inline vertices, inline faces)."""
    if "file" in m:
        name, path = m["file"], f"meshes.{i}.file"
        if not plain_name(name):
            raise invalid(f"{path}: {name!r} must be the plain name of an uploaded file "
                           "(no directories, '..' or absolute paths)")
        if name not in uploads:
            have = ", ".join(sorted(uploads)) or "none: send multipart/form-data to upload"
            raise invalid(f"{path}: {name!r} is not an uploaded file (uploaded: {have})")
        if not name.lower().endswith(MESH_SUFFIXES):
            raise invalid(f"{path}: {name!r} is not a mesh file ({', '.join(MESH_SUFFIXES)})")
    for name in ARRAYS:
        key = name if name in m else f"{name}_b64"
        if name in m and key + "_b64" in m:
            raise invalid(f"meshes.{i}: give {name} or {name}_b64, not both")
        if key in m:
            value = m.pop(key)
            width = ARRAYS[name][1][-1] if key.endswith("_b64") else 1
            n = len(value) * 3 // 4 // (4 * width) if isinstance(value, str) \
                else len(value) if isinstance(value, list) else 0
            cap = "max_triangles" if name == "faces" else "max_vertices"
            check_limit(cfg, cap, n, f"len(meshes.{i}.{key})")  # before decoding it
            m[name] = _array(value, f"meshes.{i}.{key}", name, cfg)
    count = lambda k: len(m[k]) if isinstance(m.get(k), np.ndarray) else 0  # noqa: E731
    return count("vertices"), count("faces")


def _list(data: dict, key: str) -> list:
    """``data[key]`` if it is a list, else [] (the schema reports a wrong type)."""
    value = data.get(key)
    return value if isinstance(value, list) else []


def _texels(data: bytes) -> int:
    """Texels of an uploaded image from its header (nothing decoded; 0 if PIL cannot read the
    header: the renderer reports that)."""
    from PIL import Image as PILImage

    try:
        with PILImage.open(io.BytesIO(data)) as img:
            return img.size[0] * img.size[1]
    except Exception:  # PIL raises many kinds, DecompressionBombError among them
        return 0


def _check_textures(data: dict, uploads: Collection[str], cfg: ServiceConfig) -> None:
    """A material's texture fields name uploaded image files, never server paths; the images
    they name hold at most max_texels texels together (read from their headers)."""
    found, named = [], set()
    if isinstance(data.get("materials"), dict):
        found += [(f"materials.{k}", m) for k, m in data["materials"].items()]
    for i, m in enumerate(_list(data, "meshes")):
        if isinstance(m, dict):
            found += [(f"meshes.{i}.{k}", m[k]) for k in ("material", "back_material") if k in m]
    for path, mat in found:
        for key in ("diffuse_texture", "alpha_texture"):
            name = mat.get(key) if isinstance(mat, dict) else None
            if name is None:
                continue
            if not plain_name(name) or name not in uploads:
                have = ", ".join(sorted(uploads)) or "none: send multipart/form-data to upload"
                raise invalid(f"{path}.{key}: {name!r} must be the plain name of an uploaded "
                               f"file (uploaded: {have})")
            if not name.lower().endswith(IMAGE_SUFFIXES):
                raise invalid(f"{path}.{key}: {name!r} is not an image file "
                               f"({', '.join(IMAGE_SUFFIXES)})")
            named.add(name)
    if isinstance(uploads, Mapping):
        total = sum(_texels(uploads[name]) for name in sorted(named))
        check_limit(cfg, "max_texels", total, "texels of the scene's textures")


def _check_distributions(data: dict, uploads: Collection[str]) -> None:
    """A light's IES file names an uploaded .ies file, never a server path."""
    for i, light in enumerate(_list(data, "lights")):
        dist = light.get("distribution") if isinstance(light, dict) else None
        name = dist.get("ies") if isinstance(dist, dict) else None
        if name is None:
            continue
        path = f"lights.{i}.distribution.ies"
        if not plain_name(name) or name not in uploads:
            have = ", ".join(sorted(uploads)) or "none: send multipart/form-data to upload"
            raise invalid(f"{path}: {name!r} must be the plain name of an uploaded file "
                           f"(uploaded: {have})")
        if not name.lower().endswith(IES_SUFFIXES):
            raise invalid(f"{path}: {name!r} is not an IES file (.ies)")


def _max_items(path: str) -> float:
    if path == "materials":  # as many as the body's bytes hold (max_body_bytes)
        return float("inf")
    tail = path.rsplit(".", 1)[-1]
    return _MAX_SAMPLES if tail in _SAMPLED or tail.endswith("_spectrum") \
        or tail == "spectrum" else _MAX_ITEMS


def _check_tree(data: dict, cfg: ServiceConfig) -> None:
    """Sizes of lists and objects, and magnitudes of numbers, before the schema sees them
    (iterative: no recursion limit)."""
    stack: list[tuple[Any, str]] = [(data, "")]
    while stack:
        v, path = stack.pop()
        if isinstance(v, bool) or v is None or isinstance(v, (str, np.ndarray)):
            continue
        if isinstance(v, (int, float)):
            if abs(v) > cfg.max_abs_number:
                raise over_limit("max_abs_number", json_number(abs(v)), cfg.max_abs_number,
                             f"|{path}|")
            continue
        items = v.items() if isinstance(v, dict) else enumerate(v)
        if path in _BIG_LISTS:
            check_limit(cfg, _BIG_LISTS[path], len(v), f"len({path})")
        elif len(v) > _max_items(path):
            raise invalid(f"{path or '<scene>'}: {len(v)} items is more than this field takes")
        stack.extend((x, f"{path}.{k}" if path else str(k)) for k, x in items)


def precheck(data: Any, fmt: str, cfg: ServiceConfig, uploads: Collection[str] = ()) -> dict:
    """The cheap checks of a parsed JSON body, before it is queued: sizes, numbers, file names,
    inline (and base64) mesh arrays, which become numpy arrays.  Sets render.hdr / render.depth
    as ``fmt`` needs.  Raises ApiError."""
    if not isinstance(data, dict):
        raise invalid("a scene must be a JSON object")
    if "base_dir" in data:
        raise invalid("base_dir: not accepted by the service (upload mesh files instead)")
    meshes = data.get("meshes")
    n_vert = n_face = 0
    if isinstance(meshes, list):
        check_limit(cfg, "max_meshes", len(meshes), "len(meshes)")
        for i, m in enumerate(meshes):
            if isinstance(m, dict):
                v, f = _prepare_mesh(m, i, uploads, cfg)
                n_vert, n_face = n_vert + v, n_face + f
                check_limit(cfg, "max_vertices", n_vert, "inline vertices")
                check_limit(cfg, "max_triangles", n_face, "inline triangles")
    _check_textures(data, uploads, cfg)
    _check_distributions(data, uploads)
    _check_tree(data, cfg)
    render = data.get("render", {})
    if isinstance(render, dict):
        w, h = render.get("width", 1), render.get("height", 1)
        if isinstance(w, int) and isinstance(h, int):
            check_limit(cfg, "max_pixels", w * h, "render.width * render.height")
        if needs(fmt):
            data["render"] = {**render, **dict.fromkeys(needs(fmt), True)}
    return data


def validate(data: dict, cfg: ServiceConfig, base_dir: str | None = None) -> Scene:
    """The schema's validation of a prechecked body, and the limits that need it, counted on
    the scene as it renders: after its files' lights and materials are expanded (lights with a
    glTF's KHR_lights_punctual ones, meshes with a file's parts; pixels with defaults,
    triangles of primitives and files).  Any error that preparing the scene and its files
    raises is a 422 naming the field, with file names as uploaded (``base_dir``, the upload
    folder, is never shown).  Raises ApiError; returns the parsed scene (the renderer
    prepares it again, from the same caches)."""
    try:
        scene = Scene.parse(data, base_dir=base_dir)
        # counted before anything is built: a scene of too many triangles costs milliseconds
        counted = 0
        for i, c in enumerate(scene_counts(scene)):
            counted += c.triangles
            if counted > cfg.max_triangles:
                raise over_limit("max_triangles", counted, cfg.max_triangles,
                                 f"triangles of meshes.0..{i} (counted from the scene and the "
                                 f"files' headers, before building them)")
        prepared = expand(scene)
    except ApiError:
        raise
    except RecursionError:
        raise invalid("scene nested too deeply") from None
    except SceneError as e:
        raise _invalid(e, base_dir) from None
    except Exception as e:  # not the device's: a file the checks missed is still the user's
        log.warning("scene preparation failed", exc_info=True)
        raise invalid(f"the scene or one of its files is malformed: {_public(e, base_dir)}") \
            from None
    r = prepared.render
    check_limit(cfg, "max_pixels", r.width * r.height, "render.width * render.height")
    check_limit(cfg, "max_lights", len(prepared.lights),
                "len(lights) with the lights of the glTF files")
    check_limit(cfg, "max_shadow_texels", shadow_texels(prepared),
                "texels of the lights' shadow maps (the largest shadow.size squared, times 6 "
                "a point light, 1 a spot or directional one)")
    check_limit(cfg, "max_meshes", len(prepared.meshes),
                "len(meshes) with each mesh file's parts (one a material or glTF primitive)")
    tris = 0
    for i, m in enumerate(prepared.meshes):
        try:
            tris += triangle_count(m, base_dir, f"meshes.{i}")
        except SceneError as e:
            raise _invalid(e, base_dir) from None
        check_limit(cfg, "max_triangles", tris, "triangles")
    return scene


def _public(e: BaseException, base_dir: str | None) -> str:
    return short(scrub(str(e), base_dir))


def _invalid(e: SceneError, base_dir: str | None) -> ApiError:
    return invalid(_public(e, base_dir))
