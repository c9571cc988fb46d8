"""pyrender as a measured peer: the headless renderer a user would pick instead on a CPU.  A
wgpu-shade scene rebuilt in pyrender (the same triangles, model transforms, camera, lights,
colours and image size), rendered by ``OffscreenRenderer`` through OSMesa (Mesa's llvmpipe GL)
and read back, colour and depth, as pyrender always does, in the process that times
wgpu-shade.

Settings (``settings()``): pyrender 0.1.45's ``OffscreenRenderer(w, h)``, its default
flags (colour + depth read back), ``MetallicRoughnessMaterial`` (base colour = diffuse,
metallic 0, roughness 0.5, double sided unless culled), ``PointLight`` / ``DirectionalLight``
of the scene's diffuse colours at intensity 1, ``PerspectiveCamera`` of the scene's fovy and
near / far.  Its shader is PBR, so the images are alike, not equal: this measures speed.

Installing it: pyrender pins ``PyOpenGL==3.1.0``, which the gl profile's OSMesa tests cannot use
(they need >= 3.1.5), so no extra holds it.  It goes in by hand, beside the test extras:

    .venv/bin/pip install --no-deps pyrender "pyglet<2" freetype-py imageio networkx

and runs with ``PYOPENGL_PLATFORM=osmesa`` (set here when unset, before OpenGL is imported).
"""

from __future__ import annotations

import math
import os
from collections.abc import Callable

import numpy as np

from wgpu_shade import Scene
from wgpu_shade.assets import geometry
from wgpu_shade.scene import transforms

SETTINGS = ("pyrender {version} (OSMesa, Mesa llvmpipe GL): OffscreenRenderer, default flags "
            "(colour + depth read back), MetallicRoughnessMaterial (metallic 0, roughness 0.5), "
            "point / directional lights at intensity 1")


def _import():
    os.environ.setdefault("PYOPENGL_PLATFORM", "osmesa")
    import pyrender

    return pyrender


def available() -> bool:
    try:
        _import()
    except Exception:  # noqa: BLE001 - ImportError, or OpenGL failing to find OSMesa
        return False
    return True


def settings() -> str:
    from importlib.metadata import version

    return SETTINGS.format(version=version("pyrender"))


def _mesh(pr, scene: Scene, i: int):
    import trimesh

    mesh = scene.meshes[i]
    md = geometry.build(mesh, scene.base_dir, f"meshes.{i}")
    tm = trimesh.Trimesh(md.positions, md.faces, vertex_normals=md.normals, process=False)
    mat = scene.material_of(mesh.material)
    material = pr.MetallicRoughnessMaterial(
        baseColorFactor=(*mat.diffuse[:3], mat.opacity), metallicFactor=0.0,
        roughnessFactor=0.5, doubleSided=scene.mesh_cull(mesh) != "back")
    return pr.Mesh.from_trimesh(tm, material=material, smooth=True), mesh.transform.to_matrix()


def _light(pr, scene: Scene, i: int):
    light = scene.lights[i]
    p = np.asarray(light.position, np.float64)
    color = scene.light_diffuse(i)[:3]
    pose = np.eye(4)
    if p[3] == 0:  # shines along -z of its pose: point it from p towards the origin
        z = p[:3] / np.linalg.norm(p[:3])
        x = np.cross([0.0, 1.0, 0.0] if abs(z[1]) < 0.9 else [1.0, 0.0, 0.0], z)
        x /= np.linalg.norm(x)
        pose[:3, :3] = np.c_[x, np.cross(z, x), z]
        return pr.DirectionalLight(color=color, intensity=1.0), pose
    pose[:3, 3] = p[:3] / p[3]
    return pr.PointLight(color=color, intensity=1.0), pose


def frame_for(scene: Scene | dict) -> Callable[[], np.ndarray]:
    """A function rendering ``scene`` in pyrender: one frame, colour and depth read back; it
    returns the colour, (H, W, 3) uint8."""
    pr = _import()
    scene = scene if isinstance(scene, Scene) else Scene.parse(scene)
    r, cam = scene.render, scene.camera
    world = pr.Scene(bg_color=(*scene.background[:3], 1.0),
                     ambient_light=scene.light_model.ambient[:3])
    for i in range(len(scene.meshes)):
        mesh, pose = _mesh(pr, scene, i)
        world.add(mesh, pose=pose)
    for i in range(len(scene.lights)):
        light, pose = _light(pr, scene, i)
        world.add(light, pose=pose)
    camera = pr.PerspectiveCamera(yfov=math.radians(cam.fovy), aspectRatio=r.width / r.height,
                                  znear=cam.near, zfar=cam.far)
    world.add(camera, pose=np.linalg.inv(transforms.view_matrix(cam)))
    renderer = pr.OffscreenRenderer(r.width, r.height)

    def frame() -> np.ndarray:
        color, _depth = renderer.render(world)
        return color

    return frame
