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

from ..scene import MAX_LIGHTS, Light, Scene, SceneError
from ..scene.paths import resolve
from .gltf import GLTF_SUFFIXES


def read_gltf_json(path: Path) -> dict:
    """The JSON document of a ``.gltf`` file or of a GLB's first chunk."""
    data = Path(path).read_bytes()
    if data[:4] == b"glTF":
        length, kind = struct.unpack_from("<II", data, 12)
        if kind != 0x4E4F534A:  # "JSON"
            raise ValueError("the GLB's first chunk is not JSON")
        data = data[20:20 + length]
    return json.loads(data)


def _node_matrix(node: dict) -> np.ndarray:
    if "matrix" in node:
        return np.asarray(node["matrix"], float).reshape(4, 4).T  # column-major
    x, y, z, w = node.get("rotation", (0.0, 0.0, 0.0, 1.0))
    r = np.array([
        [1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)],
        [2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)],
        [2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)],
    ])
    m = np.eye(4)
    m[:3, :3] = r * np.asarray(node.get("scale", (1.0, 1.0, 1.0)), float)
    m[:3, 3] = node.get("translation", (0.0, 0.0, 0.0))
    return m


def _world_matrices(doc: dict) -> dict[int, np.ndarray]:
    """World matrix of every node reachable from the default scene (all roots if none)."""
    nodes = doc.get("nodes", [])
    scenes = doc.get("scenes", [])
    if scenes:
        roots = scenes[doc.get("scene", 0)].get("nodes", [])
    else:
        children = {c for n in nodes for c in n.get("children", [])}
        roots = [i for i in range(len(nodes)) if i not in children]
    out: dict[int, np.ndarray] = {}
    stack = [(i, np.eye(4)) for i in roots]
    while stack:
        i, parent = stack.pop()
        if i in out:
            continue  # a malformed file with a cycle
        out[i] = parent @ _node_matrix(nodes[i])
        stack.extend((c, out[i]) for c in nodes[i].get("children", []))
    return out


def _unit(v: np.ndarray) -> list[float]:
    return (v / np.linalg.norm(v)).tolist()


def _light(spec: dict, world: np.ndarray) -> Light:
    kind = spec.get("type")
    color = np.asarray(spec.get("color", (1.0, 1.0, 1.0)), float)
    rgb = (color * float(spec.get("intensity", 1.0)) / math.pi).tolist()
    fields: dict = {"ambient": (0.0, 0.0, 0.0, 1.0), "diffuse": rgb, "specular": rgb}
    if kind == "directional":
        fields["position"] = (*_unit(world[:3, 2]), 0.0)
    elif kind in ("point", "spot"):
        fields["position"] = (*world[:3, 3].tolist(), 1.0)
        if "range" in spec:
            fields.update(attenuation="range_window", range=float(spec["range"]))
        else:
            fields["attenuation"] = "inverse_square"
        if kind == "spot":
            cone = spec.get("spot", {})
            outer = math.degrees(float(cone.get("outerConeAngle", math.pi / 4)))
            fields.update(spot_direction=_unit(-world[:3, 2]),
                          spot_inner_angle=math.degrees(float(cone.get("innerConeAngle", 0.0))),
                          spot_outer_angle=min(outer, 90.0))
    else:
        raise ValueError(f"type {kind!r} (allowed: directional, point, spot)")
    return Light(**fields)


@lru_cache(maxsize=32)
def _file_lights(path: str, mtime_ns: int, size: int) -> tuple[tuple[int, Light], ...]:
    doc = read_gltf_json(Path(path))
    specs = doc.get("extensions", {}).get("KHR_lights_punctual", {}).get("lights", [])
    nodes = doc.get("nodes", [])
    out = []
    for i, world in sorted(_world_matrices(doc).items()):
        ref = nodes[i].get("extensions", {}).get("KHR_lights_punctual")
        if ref is None:
            continue
        k = ref.get("light")
        if not isinstance(k, int) or not 0 <= k < len(specs):
            raise ValueError(f"node {i} names light {k!r} (allowed 0..{len(specs) - 1})")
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
        if lt.directional:
            update["position"] = (*_unit(m[:3, :3] @ np.asarray(lt.position[:3])), 0.0)
        if lt.is_spot:
            update["spot_direction"] = tuple(_unit(m[:3, :3] @ np.asarray(lt.spot_direction)))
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
        try:
            added += file_lights(p, mesh.transform.to_matrix())
        except (OSError, ValueError) as e:
            raise SceneError(f"meshes.{i}.file: {e}") from None
    if not added:
        return scene
    lights = [*scene.lights, *added]
    if len(lights) > MAX_LIGHTS:
        raise SceneError(f"lights: {len(lights)} lights, files' included "
                         f"(allowed up to {MAX_LIGHTS})")
    return scene.model_copy(update={"lights": lights})
