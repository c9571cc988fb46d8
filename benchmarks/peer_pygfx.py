"""pygfx as a measured peer: a wgpu-shade scene rebuilt in pygfx (the same triangles, model
transforms, camera, lights, colours and image size), rendered offscreen and read back into numpy,
in the process that times wgpu-shade, so the two are timed side by side in alternating blocks.

Settings (stated in every table that uses them, see ``settings()``): ``WgpuRenderer`` on a
``rendercanvas.offscreen`` canvas of the image's size, ``pixel_ratio=1``, ``pixel_scale=1``,
``ppaa="none"``, ``MeshPhongMaterial`` (colour = diffuse, specular, shininess, opacity = alpha;
vertex colours where the mesh has them); point lights with ``decay=0``, directional lights, the
global ambient as an ``AmbientLight``; ``side="front"`` for culled meshes, else ``"both"``.
One frame is ``canvas.draw()``: render + readback to a numpy array.  pygfx uses its own device
on the same adapter (lavapipe here).  The lighting equations differ in detail (pygfx's Phong is
three.js's), so the images are alike, not equal: this measures speed, not accuracy.

pygfx is optional (the ``bench`` extra): ``available()`` says whether it imports."""

from __future__ import annotations

from collections.abc import Callable

import numpy as np

from wgpu_shade import Scene
from wgpu_shade.assets import geometry
from wgpu_shade.scene import transforms

SETTINGS = ("pygfx {version}: WgpuRenderer on an offscreen canvas, pixel_ratio 1, pixel_scale 1, "
            "ppaa none, MeshPhongMaterial, point lights decay 0; a frame is canvas.draw() "
            "(render + readback)")


def available() -> bool:
    try:
        import pygfx  # noqa: F401
        from rendercanvas.offscreen import RenderCanvas  # noqa: F401
    except ImportError:
        return False
    return True


def settings() -> str:
    import pygfx
    return SETTINGS.format(version=pygfx.__version__)


def _mesh(gfx, scene: Scene, i: int, alpha_mode: str):
    mesh = scene.meshes[i]
    md = geometry.build(mesh, scene.base_dir, f"meshes.{i}")
    model = mesh.transform.to_matrix()
    pos = md.positions @ model[:3, :3].T + model[:3, 3]
    nrm = md.normals @ np.linalg.inv(model[:3, :3])  # the inverse transpose, row vectors
    attrs = {"positions": pos.astype(np.float32), "normals": nrm.astype(np.float32),
             "indices": md.faces.astype(np.uint32)}
    mat = scene.material_of(mesh.material)
    kw = {"color": (*mat.diffuse[:3], mat.opacity), "specular": mat.specular[:3],
          "shininess": mat.shininess, "alpha_mode": alpha_mode,
          "side": "front" if scene.mesh_cull(mesh) == "back" else "both"}
    if md.colors is not None:
        attrs["colors"] = md.colors.astype(np.float32)
        kw["color_mode"] = "vertex"
    return gfx.Mesh(gfx.Geometry(**attrs), gfx.MeshPhongMaterial(**kw))


def _light(gfx, scene: Scene, i: int):
    light = scene.lights[i]
    p = np.asarray(light.position, np.float64)
    color = scene.light_diffuse(i)[:3]
    if p[3] == 0:
        out = gfx.DirectionalLight(color, 1)
        out.local.position = tuple(p[:3])  # shines from there towards the origin
    else:
        out = gfx.PointLight(color, 1, decay=0)
        out.local.position = tuple(p[:3] / p[3])
    return out


def frame_for(scene: Scene | dict, alpha_mode: str = "auto") -> Callable[[], np.ndarray]:
    """A function rendering ``scene`` (rgb, perspective, world-space lights) in pygfx: one frame,
    read back as an (H, W, 4) uint8 array.  ``alpha_mode``: every material's (e.g.
    ``weighted_blend``; ``auto``: pygfx's default)."""
    import pygfx as gfx
    from rendercanvas.offscreen import RenderCanvas

    scene = scene if isinstance(scene, Scene) else Scene.parse(scene)
    r, cam = scene.render, scene.camera
    canvas = RenderCanvas(size=(r.width, r.height), pixel_ratio=1)
    renderer = gfx.renderers.WgpuRenderer(canvas, pixel_ratio=1, pixel_scale=1, ppaa="none")
    world = gfx.Scene()
    world.add(gfx.Background.from_color(scene.background))
    for i in range(len(scene.meshes)):
        world.add(_mesh(gfx, scene, i, alpha_mode))
    world.add(gfx.AmbientLight(scene.light_model.ambient[:3], 1))
    for i in range(len(scene.lights)):
        world.add(_light(gfx, scene, i))
    camera = gfx.PerspectiveCamera(cam.fovy, r.width / r.height, depth_range=(cam.near, cam.far))
    camera.local.position = tuple(float(x) for x in cam.eye)
    camera.world.reference_up = tuple(float(x) for x in cam.up)
    camera.look_at(tuple(float(x) for x in cam.center))
    canvas.request_draw(lambda: renderer.render(world, camera))

    def frame() -> np.ndarray:
        return np.asarray(canvas.draw())

    return frame


def view_matrix_of(scene: Scene) -> np.ndarray:
    """wgpu-shade's view matrix of the scene (to compare cameras in tests and checks)."""
    return transforms.view_matrix(scene.camera)
