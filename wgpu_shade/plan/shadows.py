"""Shadow maps (``lights[i].shadow``): where each shadowed light's maps look from, and what the
shaders read of them.  A point light has six maps, the faces of a cube around it (90° each); a
spot light whose cone fits in 120° one perspective map over its cone (wider cones take the
cube); a directional light one orthographic map over the scene's bounding sphere.  Every map
is a layer of one depth texture array, the largest size any light asks for.

What a layer holds is the matrix from *eye* space to that map's clip space, so the shadow pass
draws each mesh with its Draw record's modelview (the frame's own records) and the lighting looks
a shade point up where it already is: in eye space."""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from ..assets import Prepared
from ..scene import Light, Scene, transforms
from .structs import zeros

CUBE_ABOVE_DEG = 60.0  # a spot light whose cone's half-angle exceeds this takes the cube
FOV_MARGIN_DEG = 2.0  # the spot map's field of view: the cone's plus this
# the cube's faces: +x, -x, +y, -y, +z, -z (look direction, up), as in OpenGL's cube maps
CUBE = ((( 1, 0, 0), (0, -1, 0)), ((-1, 0, 0), (0, -1, 0)), ((0, 1, 0), (0, 0, 1)),
        ((0, -1, 0), (0, 0, -1)), ((0, 0, 1), (0, -1, 0)), ((0, 0, -1), (0, -1, 0)))
DEPTH_SLOPE_BIAS = 1.0  # the shadow pass's slope-scaled depth bias (texels of depth slope)


@dataclass(frozen=True, eq=False)
class ShadowMaps:
    """The frame's shadow maps: ``lights`` the ShadowLight rows (one a light; ``faces`` 0 for
    a light without shadow), ``layers`` (L, 4, 4) float64 eye -> map clip, ``size`` texels."""

    lights: np.ndarray
    layers: np.ndarray
    size: int

    @property
    def key(self) -> tuple[int, int]:
        """What the device texture is made for: (size, layers)."""
        return self.size, len(self.layers)


def scene_sphere(prepared: Prepared) -> tuple[np.ndarray, float]:
    """The world-space sphere around the meshes' bounding boxes: centre, radius (> 0)."""
    scene, boxes = prepared.scene, {}
    corners = []
    signs = np.array([[x, y, z] for x in (0, 1) for y in (0, 1) for z in (0, 1)], np.float64)
    for mesh, g in zip(scene.meshes, prepared.geometry, strict=True):
        box = boxes.get(id(g))
        if box is None:
            pos = g.data.positions
            lo, hi = (pos.min(0), pos.max(0)) if len(pos) else (np.zeros(3), np.zeros(3))
            box = boxes[id(g)] = lo + signs * (hi - lo)
        m = mesh.transform.to_matrix()
        corners.append(box @ m[:3, :3].T + m[:3, 3])
    if not corners:
        return np.zeros(3), 1.0
    pts = np.concatenate(corners)
    lo, hi = pts.min(0), pts.max(0)
    return (lo + hi) / 2, max(float(np.linalg.norm(hi - lo)) / 2, 1e-6)


def _up_for(direction: np.ndarray) -> np.ndarray:
    """An up vector not parallel to ``direction``."""
    axis = np.eye(3)[int(np.argmin(np.abs(direction)))]
    return np.cross(np.cross(direction, axis), direction)


def _world_light(light: Light, view: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """The light's world position (xyz, or the unit direction towards it for w = 0) and its
    unit spot direction."""
    to_world = np.linalg.inv(view) if light.space == "camera" else np.eye(4)
    pos = to_world @ np.asarray(light.position, np.float64)
    sd = to_world[:3, :3] @ np.asarray(light.spot_direction, np.float64)
    sd = sd / max(np.linalg.norm(sd), 1e-30)
    if pos[3] == 0:
        return pos[:3] / np.linalg.norm(pos[:3]), sd
    return pos[:3] / pos[3], sd


def _depth_range(at: np.ndarray, centre: np.ndarray, radius: float) -> tuple[float, float]:
    """near and far planes from a light at ``at`` holding the sphere (near kept above 1e-4 of
    far: a light inside the scene)."""
    d = float(np.linalg.norm(at - centre))
    far = (d + radius) * 1.01
    return max(d - radius, far * 1e-4), far


def _cone_half(light: Light) -> float:
    """A spot light's cone half-angle in degrees (the smooth cone's outer one)."""
    return light.spot_outer_angle if light.smooth_cone else light.spot_cutoff


def layer_count(light: Light) -> int:
    """The maps a shadowed light needs: 1 (directional, or a spot whose cone fits), or 6."""
    if light.directional:
        return 1
    return 1 if light.is_spot and _cone_half(light) <= CUBE_ABOVE_DEG else 6


def map_size(scene: Scene) -> int:
    """The side of every shadow map of the scene: the largest a light asks for (0: none)."""
    return max((light.shadow.size for light in scene.lights if light.shadow is not None),
               default=0)


def texels(scene: Scene) -> int:
    """The texels of the scene's shadow maps (one array: the largest size, every layer)."""
    layers = sum(layer_count(light) for light in scene.lights if light.shadow is not None)
    return map_size(scene) ** 2 * layers


def light_layers(light: Light, view: np.ndarray, centre: np.ndarray, radius: float
                 ) -> tuple[list[np.ndarray], float]:
    """World -> map clip matrices of one shadowed light, and a map texel's width at clip w = 1
    (a texel at a point is that times the point's clip w) for a map of one texel."""
    where, sd = _world_light(light, view)
    if light.directional:
        eye = centre + where * 2 * radius
        v = transforms.look_at(eye, centre, _up_for(where))
        p = transforms.ortho(-radius, radius, -radius, radius, 0.5 * radius, 3.5 * radius)
        return [p @ v], 2 * radius
    near, far = _depth_range(where, centre, radius)
    if layer_count(light) == 1:
        fov = 2 * _cone_half(light) + FOV_MARGIN_DEG
        v = transforms.look_at(where, where + sd, _up_for(sd))
        return [transforms.perspective(fov, 1.0, near, far) @ v], \
            2 * math.tan(math.radians(fov) / 2)
    p = transforms.perspective(90.0, 1.0, near, far)
    faces = [p @ transforms.look_at(where, where + np.asarray(d, np.float64), up)
             for d, up in CUBE]
    return faces, 2.0


def shadow_maps(prepared: Prepared, view: np.ndarray) -> ShadowMaps | None:
    """The scene's shadow maps, or None when no light has a shadow."""
    scene = prepared.scene
    if not scene.has_shadows:
        return None
    centre, radius = scene_sphere(prepared)
    size = map_size(scene)
    rows = zeros("ShadowLight", len(scene.lights))
    eye_to_world = np.linalg.inv(view)
    layers: list[np.ndarray] = []
    for i, light in enumerate(scene.lights):
        if light.shadow is None:
            continue
        world, texel = light_layers(light, view, centre, radius)
        rows[i]["layer"], rows[i]["faces"] = len(layers), len(world)
        rows[i]["pcf"] = light.shadow.pcf
        rows[i]["texel"] = texel / size
        rows[i]["normal_offset"] = light.shadow.bias
        layers += [m @ eye_to_world for m in world]
    return ShadowMaps(rows, np.array(layers), size)


def pack_layers(maps: ShadowMaps) -> np.ndarray:
    """The layers as the shaders' ``shadow_layers`` array (f32, column-major mat4x4)."""
    return np.ascontiguousarray(maps.layers.transpose(0, 2, 1), np.float32)
