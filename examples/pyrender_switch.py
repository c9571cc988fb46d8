"""A pyrender user's script, switched to wgpu-shade by one line: the import of
OffscreenRenderer.  It builds its pyrender.Scene (a mesh, a camera, a directional and a point
light) and renders it offscreen, colour and linear depth, as pyrender does.

    python examples/pyrender_switch.py wgpu     MESH OUT.npz   # from wgpu_shade import ...
    python examples/pyrender_switch.py pyrender MESH OUT.npz   # from pyrender import ...

pyrender is the user's own install (``pip install --no-deps pyrender "pyglet<2" freetype-py
imageio networkx``: its PyOpenGL pin is broken); tests/test_offscreen.py runs both and compares
them."""

import os
import sys

os.environ.setdefault("PYOPENGL_PLATFORM", "osmesa")  # pyrender's headless GL

import numpy as np
import pyrender
import trimesh

if sys.argv[1] == "wgpu":
    from wgpu_shade import OffscreenRenderer  # the one line that changes
else:
    from pyrender import OffscreenRenderer

tm = trimesh.load(sys.argv[2], force="mesh")
mesh = pyrender.Mesh.from_trimesh(tm, material=pyrender.MetallicRoughnessMaterial(
    baseColorFactor=(0.8, 0.3, 0.2, 1.0), metallicFactor=0.0, roughnessFactor=0.5))
scene = pyrender.Scene(bg_color=(0.1, 0.1, 0.1, 1.0), ambient_light=(0.1, 0.1, 0.1))
scene.add(mesh)
centre, size = tm.bounds.mean(0), float(np.linalg.norm(tm.extents))
eye = np.eye(4)
eye[:3, 3] = centre + [0.3 * size, 0.2 * size, 1.2 * size]
eye[:3, :3] = trimesh.transformations.rotation_matrix(0.25, [0, 1, 0])[:3, :3]
scene.add(pyrender.PerspectiveCamera(yfov=np.pi / 4, znear=0.05 * size, zfar=5 * size), pose=eye)
scene.add(pyrender.DirectionalLight(color=[1, 1, 1], intensity=3.0), pose=eye)
lamp = np.eye(4)
lamp[:3, 3] = centre + size
scene.add(pyrender.PointLight(color=[1, 0.9, 0.8], intensity=3.0 * size**2), pose=lamp)

r = OffscreenRenderer(viewport_width=160, viewport_height=120)
color, depth = r.render(scene)
r.delete()
np.savez(sys.argv[3], color=color, depth=depth)
