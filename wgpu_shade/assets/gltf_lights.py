"""glTF's KHR_lights_punctual lights as scene lights.

A ``file`` mesh naming a ``.gltf`` / ``.glb`` brings the lights its nodes carry (unless the mesh
says ``file_lights: false``), placed by the node hierarchy and then by the mesh's ``transform``.
The mapping, by the extension's text:

* ``point`` → a positional light at the node's origin; ``spot`` → the same, aimed down the
  node's −Z, with the smooth cone (``spot_inner_angle`` / ``spot_outer_angle``);
  ``directional`` → ``position`` w = 0 towards the node's +Z (the light shines down −Z).
* ``range`` → ``attenuation = range_window``; no range (infinite) → ``inverse_square``.
* Units: point and spot ``intensity`` is in candela, directional in lux.  The light's diffuse and
  specular colour are ``color · intensity / π``: the lecture's diffuse term k_d·I·(N·L) then
  equals glTF's Lambert BRDF (k_d/π)·E with E = intensity·(N·L)/d² (lux), so a glTF viewer and
  wgpu-shade agree on diffuse brightness.  Ambient is 0 (glTF has no ambient light).
"""

from __future__ import annotations

import json
import math
import struct
from functools import lru_cache
from pathlib import Path

import numpy as np
from pydantic import ValidationError

from ..scene import MAX_LIGHTS, Light, Scene, SceneError
from ..scene.paths import resolve
from .gltf import GLTF_SUFFIXES


def read_gltf_json(path: Path) -> dict:
    """The JSON document of a ``.gltf`` file or of a GLB's first chunk.  Raises ValueError."""
    data = Path(path).read_bytes()
    if data[:4] == b"glTF":
        if len(data) < 20:
            raise ValueError("the GLB is shorter than its header")
        length, kind = struct.unpack_from("<II", data, 12)
        if kind != 0x4E4F534A:  # "JSON"
            raise ValueError("the GLB's first chunk is not JSON")
        data = data[20:20 + length]
    try:
        doc = json.loads(data)
    except RecursionError:
        raise ValueError("its JSON is nested too deeply") from None
    except ValueError as e:  # JSONDecodeError, bad UTF-8
        raise ValueError(f"its JSON is not valid: {e}") from None
    if not isinstance(doc, dict):
        raise ValueError("its JSON is not an object")
    return doc


# -- the fields read here, checked: a malformed file is a ValueError naming the field ---------

def _got(v) -> str:
    s = json.dumps(v) if isinstance(v, (type(None), bool, int, float, str, list, dict)) else repr(v)
    return s if len(s) <= 40 else s[:37] + "..."


def _number(v, where: str) -> float:
    if isinstance(v, bool) or not isinstance(v, (int, float)) or not math.isfinite(v):
        raise ValueError(f"{where} must be a finite number (got {_got(v)})")
    return float(v)


def _numbers(v, n: int, where: str) -> list[float]:
    if not isinstance(v, list) or len(v) != n:
        raise ValueError(f"{where} must be a list of {n} numbers (got {_got(v)})")
    return [_number(x, f"{where}[{k}]") for k, x in enumerate(v)]


def _object(v, where: str) -> dict:
    if not isinstance(v, dict):
        raise ValueError(f"{where} must be an object (got {_got(v)})")
    return v


def _list(v, where: str) -> list:
    if not isinstance(v, list):
        raise ValueError(f"{where} must be a list (got {_got(v)})")
    return v


def _index(v, n: int, where: str) -> int:
    if isinstance(v, bool) or not isinstance(v, int) or not 0 <= v < n:
        allowed = f"0..{n - 1}" if n else "none: the list is empty"
        raise ValueError(f"{where} must be an index (allowed {allowed}; got {_got(v)})")
    return v


def _node_matrix(node: dict, where: str) -> np.ndarray:
    if "matrix" in node:
        return np.asarray(_numbers(node["matrix"], 16, f"{where}.matrix"), float).reshape(4, 4).T
    x, y, z, w = _numbers(node.get("rotation", [0.0, 0.0, 0.0, 1.0]), 4, f"{where}.rotation")
    r = np.array([
        [1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)],
        [2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)],
        [2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)],
    ])
    m = np.eye(4)
    m[:3, :3] = r * np.asarray(_numbers(node.get("scale", [1.0, 1.0, 1.0]), 3, f"{where}.scale"))
    m[:3, 3] = _numbers(node.get("translation", [0.0, 0.0, 0.0]), 3, f"{where}.translation")
    return m


def _nodes(doc: dict) -> list[dict]:
    nodes = _list(doc.get("nodes", []), "nodes")
    return [_object(n, f"nodes[{i}]") for i, n in enumerate(nodes)]


def _roots(doc: dict, nodes: list[dict]) -> list[int]:
    scenes = _list(doc.get("scenes", []), "scenes")
    if scenes:
        k = _index(doc.get("scene", 0), len(scenes), "scene")
        scene = _object(scenes[k], f"scenes[{k}]")
        listed = _list(scene.get("nodes", []), f"scenes[{k}].nodes")
        return [_index(i, len(nodes), f"scenes[{k}].nodes[{j}]") for j, i in enumerate(listed)]
    children = {c for i, n in enumerate(nodes) for c in _children(n, i, len(nodes))}
    return [i for i in range(len(nodes)) if i not in children]


def _children(node: dict, i: int, n: int) -> list[int]:
    kids = _list(node.get("children", []), f"nodes[{i}].children")
    return [_index(c, n, f"nodes[{i}].children[{j}]") for j, c in enumerate(kids)]


def _world_matrices(doc: dict) -> dict[int, np.ndarray]:
    """World matrix of every node reachable from the default scene (all roots if none)."""
    nodes = _nodes(doc)
    out: dict[int, np.ndarray] = {}
    stack = [(i, np.eye(4)) for i in _roots(doc, nodes)]
    while stack:
        i, parent = stack.pop()
        if i in out:
            continue  # a malformed file with a cycle
        out[i] = parent @ _node_matrix(nodes[i], f"nodes[{i}]")
        stack.extend((c, out[i]) for c in _children(nodes[i], i, len(nodes)))
    return out


def _unit(v: np.ndarray, where: str = "the node's transform") -> list[float]:
    n = float(np.linalg.norm(v))
    if not (math.isfinite(n) and n > 0):
        raise ValueError(f"{where} gives the light no direction (a zero scale?)")
    return (v / n).tolist()


def _spot(spec: dict) -> tuple[float, float]:
    """(inner, outer) cone angles in degrees."""
    cone = _object(spec.get("spot", {}), "spot")
    outer = _number(cone.get("outerConeAngle", math.pi / 4), "spot.outerConeAngle")
    inner = _number(cone.get("innerConeAngle", 0.0), "spot.innerConeAngle")
    return math.degrees(inner), min(math.degrees(outer), 90.0)


def _light(spec: dict, world: np.ndarray) -> Light:
    """The Light for one KHR_lights_punctual entry at a node's world matrix; a malformed
    entry is a ValueError naming the field (``intensity``, ``spot.outerConeAngle``, ...)."""
    spec = _object(spec, "the light")
    kind = spec.get("type")
    color = np.asarray(_numbers(spec.get("color", [1.0, 1.0, 1.0]), 3, "color"))
    rgb = (color * _number(spec.get("intensity", 1.0), "intensity") / math.pi).tolist()
    fields: dict = {"ambient": (0.0, 0.0, 0.0, 1.0), "diffuse": rgb, "specular": rgb}
    if kind == "directional":
        fields["position"] = (*_unit(world[:3, 2]), 0.0)
    elif kind in ("point", "spot"):
        fields["position"] = (*world[:3, 3].tolist(), 1.0)
        if "range" in spec:
            fields.update(attenuation="range_window", range=_number(spec["range"], "range"))
        else:
            fields["attenuation"] = "inverse_square"
        if kind == "spot":
            inner, outer = _spot(spec)
            fields.update(spot_direction=_unit(-world[:3, 2]), spot_inner_angle=inner,
                          spot_outer_angle=outer)
    else:
        raise ValueError(f"type {kind!r} (allowed: directional, point, spot)")
    try:
        return Light(**fields)
    except ValidationError as e:
        msg = "; ".join(f"{'.'.join(map(str, err['loc']))}: {err['msg']}" for err in e.errors())
        raise ValueError(f"not a valid light: {msg}") from None


@lru_cache(maxsize=32)
def _file_lights(path: str, mtime_ns: int, size: int) -> tuple[tuple[int, Light], ...]:
    doc = read_gltf_json(Path(path))
    ext = _object(doc.get("extensions", {}), "extensions")
    khr = _object(ext.get("KHR_lights_punctual", {}), "extensions.KHR_lights_punctual")
    specs = _list(khr.get("lights", []), "extensions.KHR_lights_punctual.lights")
    nodes = _nodes(doc)
    out = []
    for i, world in sorted(_world_matrices(doc).items()):
        node_ext = _object(nodes[i].get("extensions", {}), f"nodes[{i}].extensions")
        ref = node_ext.get("KHR_lights_punctual")
        if ref is None:
            continue
        where = f"nodes[{i}].extensions.KHR_lights_punctual"
        k = _index(_object(ref, where).get("light"), len(specs), f"{where}.light")
        try:
            out.append((k, _light(specs[k], world)))
        except ValueError as e:
            raise ValueError(f"KHR_lights_punctual light {k} (node {i}): {e}") from None
    return tuple(out)


def file_lights(path: Path, transform: np.ndarray | None = None) -> list[Light]:
    """The KHR_lights_punctual lights of a glTF file, in world space after ``transform``."""
    st = Path(path).stat()
    lights = [lt for _, lt in _file_lights(str(path), st.st_mtime_ns, st.st_size)]
    if transform is None:
        return lights
    m = np.asarray(transform, float)
    out = []
    for lt in lights:
        update: dict = {"position": tuple((m @ np.asarray(lt.position)).tolist())}
        where = "the mesh's transform"
        if lt.directional:
            update["position"] = (*_unit(m[:3, :3] @ np.asarray(lt.position[:3]), where), 0.0)
        if lt.is_spot:
            update["spot_direction"] = tuple(_unit(m[:3, :3] @ np.asarray(lt.spot_direction),
                                                   where))
        out.append(lt.model_copy(update=update))
    return out


def add_file_lights(scene: Scene) -> Scene:
    """``scene`` with the lights of its glTF ``file`` meshes appended (world space)."""
    added = []
    for i, mesh in enumerate(scene.meshes):
        if mesh.file is None or not mesh.file_lights:
            continue
        if Path(mesh.file).suffix.lower() not in GLTF_SUFFIXES:
            continue
        p = resolve(mesh.file, scene.base_dir, f"meshes.{i}.file")
        where = f"meshes.{i}.file: {p.name}"
        try:
            added += file_lights(p, mesh.transform.to_matrix())
        except OSError as e:
            raise SceneError(f"{where}: cannot read it ({e.strerror})") from None
        except ValueError as e:  # the checks above: the field named
            raise SceneError(f"{where}: {e}") from None
        except Exception as e:  # anything they missed is still the file's fault
            raise SceneError(f"{where}: malformed glTF ({type(e).__name__}: {e})") from None
    if not added:
        return scene
    lights = [*scene.lights, *added]
    if len(lights) > MAX_LIGHTS:
        raise SceneError(f"lights: {len(lights)} lights, files' included "
                         f"(allowed up to {MAX_LIGHTS})")
    return scene.model_copy(update={"lights": lights})
