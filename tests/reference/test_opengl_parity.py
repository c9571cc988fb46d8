"""The ``gl`` profile against real fixed-function OpenGL: Mesa 22.3's OSMesa (compatibility
profile, llvmpipe) driven through PyOpenGL by tests/opengl_fixed.py, which shares only the
triangle arrays with wgpu_shade (camera, transforms, normal matrix, light and spot transforms,
lighting, clamping, fog, provoking vertex and rasterisation are GL's own).

Rule, for Gouraud and flat shading: every pixel where both images cover the pixel centre with the
same surface (both depth buffers < 1 and within 1e-4 of each other) must agree within 1/255 in
every channel (RGBA).  Flat shading also leaves out pixels whose centre lies within 1/256 px of
an edge of the visible triangle (the reference renderer's ``edge_distance``): the colour jumps
there and the two rasterisers (GL's y-up and Vulkan's y-down window, vertices snapped to 1/256 px)
may give such a pixel to the neighbouring triangle.  The share of covered pixels left out is
asserted below 2%.

Measured (Mesa 22.3.6 OSMesa/llvmpipe against lavapipe): Gouraud max 1 LSB, 0.00% left out in
every scene (the rasterisers agree on every covered pixel, silhouettes included; both depth
buffers within 2e-7); flat max 0 LSB, 0.13-0.86% left out (edge pixels only).  No difference
needed a wider tolerance: Mesa evaluates fog per fragment from the interpolated |z_e| (its
default GL_EYE_PLANE_ABSOLUTE_NV distance), interpolates colours perspective-correctly, and
clamps lit colours per vertex, exactly as the ``gl`` profile does; the 1-LSB differences are
float32 rounding at the 8-bit quantisation step.

Without OSMesa the tests fail (never skip) with "OSMesa not found: apt-get install libosmesa6".
Needs: apt ``libosmesa6``; pip ``pyopengl``.
"""

from __future__ import annotations

import copy
from pathlib import Path

import numpy as np
import pytest

from wgpu_shade import Scene
from wgpu_shade.reference import render_reference

from .. import opengl_fixed

ROOT = Path(__file__).resolve().parents[2]
SIZE = 112
RED = {"ambient": [0.25, 0.05, 0.05], "diffuse": [0.8, 0.15, 0.1], "specular": [0.6, 0.6, 0.6],
       "shininess": 30}
BLUE = {"ambient": [0.05, 0.05, 0.2], "diffuse": [0.2, 0.3, 0.85], "specular": [0.9, 0.9, 0.9],
        "shininess": 90, "emission": [0.0, 0.05, 0.1]}
DULL = {"ambient": [0.2, 0.2, 0.2], "diffuse": [0.6, 0.6, 0.6], "specular": [0.1, 0.1, 0.1],
        "shininess": 5}


def base(**parts) -> dict:
    """A sphere, a rotated torus and a ground plane, gl profile."""
    scene = {
        "camera": {"eye": [0.3, 0.8, 4.5], "center": [0, 0, 0], "fovy": 45, "near": 0.5,
                   "far": 20},
        "render": {"width": SIZE, "height": SIZE, "profile": "gl"},
        "materials": {"red": RED, "blue": BLUE, "dull": DULL},
        "meshes": [
            {"primitive": "sphere", "subdivisions": 3, "material": "red",
             "transform": {"translate": [-0.6, 0, 0]}},
            {"primitive": "torus", "subdivisions": 3, "radius": 0.55, "tube_radius": 0.22,
             "material": "blue", "transform": {"translate": [0.9, 0.2, -0.5],
                                               "rotate": [50, 1, 0.3, 0], "scale": 1.2}},
            {"primitive": "plane", "size": 5, "subdivisions": 2, "material": "dull",
             "transform": {"translate": [0, -1.05, 0], "rotate": [-90, 1, 0, 0]}},
        ],
    }
    scene.update(copy.deepcopy(parts))
    return scene


def colour_grid(n: int = 6) -> dict:
    """An n×n grid of triangles, bumped in z, each vertex its own random colour: under flat
    shading every triangle takes its LAST vertex's lit colour (GL's provoking vertex)."""
    rng = np.random.default_rng(7)
    t = np.linspace(-1.2, 1.2, n + 1)
    x, y = np.meshgrid(t, t, indexing="ij")
    z = 0.25 * np.sin(2 * x) * np.cos(3 * y)
    verts = np.stack([x.ravel(), y.ravel(), z.ravel()], 1)
    faces = []
    for i in range(n):
        for j in range(n):
            a, b, c, d = i * (n + 1) + j, (i + 1) * (n + 1) + j, (i + 1) * (n + 1) + j + 1, \
                i * (n + 1) + j + 1
            faces += [[a, b, c], [a, c, d]]
    colors = np.c_[rng.uniform(0.05, 1, (len(verts), 3)), np.ones(len(verts))]
    return {"vertices": verts.tolist(), "faces": faces, "colors": colors.tolist(),
            "material": {"specular": [0.5, 0.5, 0.5], "shininess": 20,
                         "emission": [0.05, 0.0, 0.0]}}


SCENES = {
    "contract": ROOT / "examples" / "contract.json",
    # light 0 positional with all three attenuation terms (gl defaults: white diffuse and
    # specular); light 1 a spot; light 2 directional with its specular left out (gl: black)
    "point_spot_directional": base(
        light_model={"ambient": [0.1, 0.1, 0.12]},
        lights=[
            {"position": [0.5, 1.5, 1.5, 1], "constant_attenuation": 0.4,
             "linear_attenuation": 0.2, "quadratic_attenuation": 0.1},
            {"position": [0, 3, 1, 1], "spot_direction": [0, -1, -0.3], "spot_cutoff": 35,
             "spot_exponent": 6, "diffuse": [0.9, 0.8, 0.3], "specular": [1, 1, 0.5],
             "ambient": [0.05, 0.05, 0.0], "quadratic_attenuation": 0.05},
            {"position": [-1, 0.5, 0.8, 0], "diffuse": [0.2, 0.25, 0.4]},
        ]),
    "fog_exp": base(fog={"mode": "exp", "color": [0.7, 0.75, 0.8], "density": 0.22},
                    lights=[{"position": [1, 1, 1, 0]}]),
    "fog_exp2_ortho": base(
        camera={"projection": "orthographic", "eye": [0.3, 0.8, 4.5], "height": 3.6,
                "near": 1, "far": 12},
        fog={"mode": "exp2", "color": [0.2, 0.3, 0.2], "density": 0.2},
        lights=[{"position": [-1, 2, 1, 0], "specular": [0.8, 0.8, 0.8]}]),
    "two_sided": base(
        light_model={"two_side": True},
        lights=[{"position": [0.3, 1, 0.5, 0]},
                {"position": [0, -1, 1, 0], "diffuse": [0.3, 0.3, 0.3]}]),
    "flat_vertex_colours": {
        "camera": {"eye": [0.4, -0.6, 4], "center": [0, 0, 0], "fovy": 40, "near": 1,
                   "far": 10},
        "render": {"width": SIZE, "height": SIZE, "profile": "gl", "shading": "flat",
                   "background": [0.1, 0.1, 0.1, 1]},
        "lights": [{"position": [1, 1, 2, 0]},
                   {"position": [-2, 0, 2, 1], "diffuse": [0.3, 0.3, 0.6],
                    "linear_attenuation": 0.2}],
        "meshes": [colour_grid()],
    },
    "headlight_local_viewer": base(
        light_model={"local_viewer": True},
        lights=[{"position": [0, 0, 0, 1], "space": "camera", "linear_attenuation": 0.1},
                {"position": [0.3, 0.2, 0, 1], "space": "camera", "spot_direction": [0, 0, -1],
                 "spot_cutoff": 12, "spot_exponent": 3, "diffuse": [0.5, 0.5, 0],
                 "specular": [0.5, 0.5, 0.5]}]),
}
# the plane turned over: the camera and the lights see its back face, lit with the blue material
SCENES["two_sided"]["meshes"][2]["transform"]["rotate"] = [90, 1, 0, 0]
SCENES["two_sided"]["meshes"][2]["back_material"] = "blue"

EDGE_PX = 1 / 256


def load(name: str, shading: str) -> Scene:
    s = SCENES[name]
    scene = Scene.parse(s if isinstance(s, dict) else str(s))
    assert scene.is_gl, name
    return scene.model_copy(update={"render": scene.render.model_copy(
        update={"shading": shading, "depth": True})})


def require_osmesa() -> None:
    """A failure, never a skip, when OSMesa or PyOpenGL is missing."""
    try:
        opengl_fixed.available()
    except opengl_fixed.OSMesaMissing as e:
        pytest.fail(str(e), pytrace=False)


@pytest.mark.parametrize("shading", ["gouraud", "flat"])
@pytest.mark.parametrize("name", list(SCENES))
def test_gl_profile_matches_fixed_function_opengl(renderer, name, shading):
    require_osmesa()
    scene = load(name, shading)
    gpu = renderer.render(scene)
    gl_color, gl_depth = opengl_fixed.render(scene, depth=True)
    h, w = gl_depth.shape
    for img in (gpu.color, gl_color):  # not two blank images
        rgb = img[..., :3].astype(float)
        assert rgb.std() > 15 and rgb.max() > 120, f"{name}: image looks blank"

    gpu_cov, gl_cov = gpu.depth < 1, gl_depth < 1
    covered = gpu_cov | gl_cov
    mask = gpu_cov & gl_cov & (np.abs(gpu.depth - gl_depth) < 1e-4)
    if shading == "flat":
        mask &= render_reference(scene).info["edge_distance"] >= EDGE_PX
    diff = np.abs(gpu.color.astype(int) - gl_color.astype(int)).max(-1)
    left_out = 1 - mask.sum() / covered.sum()
    where = tuple(int(v) for v in np.unravel_index(np.argmax(np.where(mask, diff, -1)), diff.shape))
    msg = (f"{name}/{shading}: max {diff[mask].max()} LSB over {mask.sum()} pixels "
           f"({100 * left_out:.2f}% of {covered.sum()} covered left out); worst at (row, col) "
           f"{where}: wgpu {gpu.color[where].tolist()} vs OpenGL {gl_color[where].tolist()}")
    print(msg)
    assert mask.sum() > 0.2 * h * w, msg
    assert left_out < 0.02, msg
    assert diff[mask].max() <= 1, msg
