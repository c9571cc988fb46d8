"""pyrender's offscreen call shape, on wgpu-shade: a pyrender script switches by changing one
line, ``pyrender.OffscreenRenderer`` to ``wgpu_shade.OffscreenRenderer``.

    r = wgpu_shade.OffscreenRenderer(viewport_width=640, viewport_height=480)
    color, depth = r.render(scene)                        # (H, W, 3) uint8, (H, W) float32
    color, depth = r.render(scene, flags=RenderFlags.RGBA)   # (H, W, 4)
    depth = r.render(scene, flags=RenderFlags.DEPTH_ONLY)

``depth`` is pyrender's: linear eye depth (the distance in front of the camera along its view
axis), 0 where nothing was drawn, always returned.  ``scene`` is a ``pyrender.Scene`` or
anything :meth:`wgpu_shade.Scene.parse` takes (a Scene, dict, JSON, a scene or mesh path, a
trimesh object).  pyrender culls back faces unless ``SKIP_CULL_FACES`` (or a material is
double sided); so does this, for every scene.  ``FLAT`` is flat shading.  Flags that need
what wgpu-shade does not model (shadows, wireframe, segmentation, normals drawn) raise
ValueError naming them.  pyrender itself is not needed to render, only to build its scenes.

How a pyrender.Scene maps to the classic model (:func:`from_pyrender`; docs/guides/pyrender.md):

- meshes: each primitive's positions, normals, indices and COLOR_0 as an inline mesh, its
  node's world pose (and each instance pose) as the model matrix; a double-sided material is
  not culled.  Textures are not mapped (the base colour factor is used; a warning says so).
- MetallicRoughnessMaterial (pyrender's only material): ambient = base colour, diffuse =
  base·(1 − 0.04)·(1 − metallic) (pyrender's c_diff), specular = F0 = mix(0.04, base,
  metallic) × (n + 8)/8, Blinn–Phong exponent n = 2/α² − 2 with α = roughness² (the exponent
  whose lobe matches GGX's width; (n + 8)/8π is normalised Blinn–Phong's factor, its 1/π
  carried by the light), emission = emissiveFactor, alpha = the base colour's.
- lights: colour × intensity / π for diffuse and specular (pyrender's diffuse is c_diff/π ×
  radiance); point and spot lights fall off as plain 1/d² (attenuation 0, 0, 1), spots with
  the smooth cone of their inner and outer angles; a light shines along −z of its pose.
- ambient_light is the global ambient; bg_color the background (its numbers written as they
  are, as pyrender's clear does); the camera looks along −z of
  its pose (y up), PerspectiveCamera's yfov, znear, zfar (None, pyrender's infinite far plane:
  10⁵ × znear) and OrthographicCamera's xmag, ymag.
- output: sRGB (pyrender writes colour^(1/2.2)), Blinn specular, per-fragment shading."""

from __future__ import annotations

import enum
import math
import warnings
from typing import Any

import numpy as np

from .api import Renderer
from .colorimetry import srgb_decode
from .scene import Scene


class RenderFlags(enum.IntFlag):
    """pyrender's RenderFlags, with its values (so ``pyrender.RenderFlags.RGBA`` works too)."""

    NONE = 0
    DEPTH_ONLY = 1
    OFFSCREEN = 2
    FLIP_WIREFRAME = 4
    ALL_WIREFRAME = 8
    ALL_SOLID = 16
    SHADOWS_DIRECTIONAL = 32
    SHADOWS_POINT = 64
    SHADOWS_SPOT = 128
    SHADOWS_ALL = 224
    VERTEX_NORMALS = 256
    FACE_NORMALS = 512
    SKIP_CULL_FACES = 1024
    RGBA = 2048
    FLAT = 4096
    SEG = 8192


SUPPORTED = (RenderFlags.DEPTH_ONLY | RenderFlags.OFFSCREEN | RenderFlags.ALL_SOLID
             | RenderFlags.SKIP_CULL_FACES | RenderFlags.RGBA | RenderFlags.FLAT)
INFINITE_FAR = 1e5  # zfar None (an infinite far plane in pyrender): this many times znear
F0_DIELECTRIC = 0.04  # pyrender's (and glTF's) reflectance at normal incidence
TRIANGLES = 4  # glTF's primitive mode for triangle lists
MAX_SHININESS = 1e4  # roughness 0 would be an infinite exponent


class OffscreenRenderer:
    """pyrender.OffscreenRenderer's interface over a :class:`wgpu_shade.Renderer` (kept across
    calls: its pipelines and buffers are reused); ``renderer`` shares one."""

    def __init__(self, viewport_width: int, viewport_height: int, point_size: float = 1.0, *,
                 renderer: Renderer | None = None) -> None:
        self.viewport_width, self.viewport_height = int(viewport_width), int(viewport_height)
        self.point_size = point_size  # (pyrender's point clouds; kept for the signature)
        self.renderer = renderer or Renderer()

    def render(self, scene: Any, flags: int = RenderFlags.NONE,
               seg_node_map: Any = None) -> tuple[np.ndarray, np.ndarray] | np.ndarray:
        """``(color, depth)``, or ``depth`` alone with DEPTH_ONLY (see the module docstring)."""
        flags = RenderFlags(int(flags))
        if seg_node_map is not None or flags & ~SUPPORTED:
            extra = flags & ~SUPPORTED | (RenderFlags.SEG if seg_node_map is not None else 0)
            raise ValueError(f"flags {extra!r}: not modelled by wgpu-shade (supported: "
                             f"{SUPPORTED!r})")
        changes = {"render.width": self.viewport_width, "render.height": self.viewport_height,
                   "render.depth": True}
        if flags & RenderFlags.FLAT:
            changes["render.shading"] = "flat"
        changes["render.cull"] = "none" if flags & RenderFlags.SKIP_CULL_FACES else "back"
        if is_pyrender(scene):
            scene = from_pyrender(scene, self.viewport_width / self.viewport_height)
        img = self.renderer.render(Scene.parse(scene).update(changes))
        depth = np.where(np.isfinite(img.eye_depth), img.eye_depth, 0).astype(np.float32)
        if flags & RenderFlags.DEPTH_ONLY:
            return depth
        color = img.color if flags & RenderFlags.RGBA else img.color[..., :3]
        return np.ascontiguousarray(color), depth

    def delete(self) -> None:
        """pyrender frees its GL context here; the Renderer is freed with this object."""


def is_pyrender(obj: Any) -> bool:
    return type(obj).__module__.split(".")[0] == "pyrender"


def from_pyrender(scene: Any, aspect: float) -> dict:
    """A pyrender.Scene as a wgpu-shade scene dict (the mapping of the module docstring)."""
    meshes: list[dict] = []
    for node in scene.mesh_nodes:
        pose = np.asarray(scene.get_pose(node), np.float64)
        for prim in node.mesh.primitives:
            meshes += _primitive(prim, pose)
    lights = [_light(n.light, np.asarray(scene.get_pose(n), np.float64))
              for n in scene.light_nodes]
    out: dict[str, Any] = {
        "render": {"specular": "blinn", "shading": "phong", "output": "srgb",
                   "background": _background(scene.bg_color)},
        "light_model": {"ambient": [*map(float, np.asarray(scene.ambient_light)[:3]), 1.0]},
        "lights": lights, "meshes": meshes}
    node = scene.main_camera_node
    if node is not None:
        out["camera"] = _camera(node.camera, np.asarray(scene.get_pose(node), np.float64),
                                aspect)
    return out


def _background(bg: Any) -> list[float]:
    """pyrender clears to bg_color's numbers as they are (no encoding): decoded here, so the
    sRGB output writes them back."""
    bg = np.asarray(bg, np.float64)[:4]
    return [*map(float, srgb_decode(bg[:3])), float(bg[3]) if len(bg) > 3 else 1.0]


def _primitive(prim: Any, pose: np.ndarray) -> list[dict]:
    if prim.mode not in (None, TRIANGLES):
        raise ValueError(f"a pyrender primitive of mode {prim.mode}: only triangles (mode 4) "
                         "are rendered")
    pos = np.asarray(prim.positions, np.float64)
    faces = (np.arange(len(pos)).reshape(-1, 3) if prim.indices is None
             else np.asarray(prim.indices, np.int64).reshape(-1, 3))
    mesh: dict[str, Any] = {"vertices": pos, "faces": faces,
                            "material": classic_material(prim.material)}
    if prim.normals is not None:
        mesh["normals"] = np.asarray(prim.normals, np.float64)
    if prim.color_0 is not None:
        c = np.asarray(prim.color_0)
        mesh["colors"] = c / 255.0 if c.dtype.kind == "u" else c.astype(np.float64)
    if prim.material is not None and getattr(prim.material, "doubleSided", False):
        mesh["cull"] = "none"
    if prim.material is not None and getattr(prim.material, "baseColorTexture", None) is not None:
        warnings.warn("pyrender textures are not mapped: the base colour factor is used",
                      stacklevel=4)
    poses = [np.eye(4)] if prim.poses is None else np.asarray(prim.poses, np.float64)
    return [{**mesh, "transform": {"matrix": (pose @ p).tolist()}} for p in poses]


def classic_material(m: Any) -> dict:
    """pyrender's MetallicRoughnessMaterial as ambient, diffuse, specular and shininess."""
    base = np.ones(4) if m is None else np.asarray(_get(m, "baseColorFactor", np.ones(4)),
                                                    np.float64)
    metallic = float(_get(m, "metallicFactor", 1.0))
    roughness = float(_get(m, "roughnessFactor", 1.0))
    emissive = np.asarray(_get(m, "emissiveFactor", np.zeros(3)), np.float64)
    alpha = roughness ** 2
    n = min(2.0 / alpha ** 2 - 2.0, MAX_SHININESS) if alpha > 0 else MAX_SHININESS
    f0 = F0_DIELECTRIC * (1 - metallic) + base[:3] * metallic
    diffuse = base[:3] * (1 - F0_DIELECTRIC) * (1 - metallic)
    return {"ambient": [*base[:3], 1.0], "diffuse": [*diffuse, float(base[3])],
            "specular": [*(f0 * (n + 8) / 8), 1.0], "shininess": float(n),
            "emission": [*emissive[:3], 1.0]}


def _get(m: Any, name: str, default: Any) -> Any:
    v = getattr(m, name, None) if m is not None else None
    return default if v is None else v


def _light(light: Any, pose: np.ndarray) -> dict:
    color = np.asarray(light.color, np.float64)[:3] * float(light.intensity) / math.pi
    rgba = [*map(float, color), 1.0]
    ahead = -pose[:3, 2]  # a light shines along -z of its pose
    kind = type(light).__name__
    if kind == "DirectionalLight":
        return {"position": [*(-ahead).tolist(), 0.0], "diffuse": rgba, "specular": rgba}
    out = {"position": [*pose[:3, 3].tolist(), 1.0], "diffuse": rgba, "specular": rgba,
           "constant_attenuation": 0, "linear_attenuation": 0, "quadratic_attenuation": 1}
    if kind == "SpotLight":
        out.update(spot_direction=ahead.tolist(),
                   spot_inner_angle=math.degrees(light.innerConeAngle),
                   spot_outer_angle=math.degrees(light.outerConeAngle))
    elif kind != "PointLight":
        raise ValueError(f"a pyrender {kind}: only directional, point and spot lights")
    return out


def _camera(cam: Any, pose: np.ndarray, aspect: float) -> dict:
    eye = pose[:3, 3]
    out: dict[str, Any] = {"eye": eye.tolist(), "center": (eye - pose[:3, 2]).tolist(),
                           "up": pose[:3, 1].tolist(), "near": float(cam.znear)}
    far = cam.zfar if cam.zfar is not None else INFINITE_FAR * cam.znear
    out["far"] = float(far)
    kind = type(cam).__name__
    if kind == "PerspectiveCamera":
        if cam.aspectRatio is not None and not math.isclose(cam.aspectRatio, aspect):
            warnings.warn(f"the camera's aspectRatio {cam.aspectRatio:g} is not the "
                          f"viewport's {aspect:g}: the viewport's is used", stacklevel=4)
        out["fovy"] = math.degrees(cam.yfov)
    elif kind == "OrthographicCamera":
        out.update(projection="orthographic", left=-cam.xmag, right=cam.xmag,
                   bottom=-cam.ymag, top=cam.ymag)
    else:
        raise ValueError(f"a pyrender {kind}: only perspective and orthographic cameras")
    return out
