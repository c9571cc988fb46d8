"""Fidelity to the lecture (issue 13, items 15 and 16).

15. ``face_sum`` is N_v = ΣN_i / |ΣN_i| over the *polygons* around a vertex: a quad counts once,
    whatever its triangulation.
16. ``render.interpolation``: ``perspective`` (the default, GL hardware's rule) or ``screen``
    (the lecture's scan-line rule, WGSL ``@interpolate(linear)``) for every varying, on the GPU
    and in the reference alike."""

from __future__ import annotations

import math
import re

import numpy as np
import pytest

from wgpu_shade import Scene
from wgpu_shade.assets.geometry import build
from wgpu_shade.assets.obj import expand_file_materials
from wgpu_shade.gpu import shaders
from wgpu_shade.reference import render_reference
from wgpu_shade.scene import Mesh, SceneError

from ..conftest import compare

# -- 15: face_sum over polygons ----------------------------------------------------------------

CUBE_V = "".join(f"v {x} {y} {z}\n" for x in (-1, 1) for y in (-1, 1) for z in (-1, 1))
# the six faces, counter-clockwise seen from outside (vertex k: x = k & 4, y = k & 2, z = k & 1)
CUBE_QUADS = [(1, 2, 4, 3), (5, 7, 8, 6), (1, 5, 6, 2), (3, 4, 8, 7), (1, 3, 7, 5), (2, 6, 8, 4)]
CORNER = np.array([1.0, 1.0, -1.0]) / math.sqrt(3)


def _cube_obj(path, rotate: int = 0, mtl: bool = False) -> str:
    """A cube of 6 quads sharing its 8 corners, no normals; ``rotate`` starts every quad at
    another corner (so trimesh splits it along the other diagonal)."""
    lines = [CUBE_V]
    if mtl:
        (path.parent / "cube.mtl").write_text("newmtl grey\nKd 0.5 0.5 0.5\n")
        lines.insert(0, "mtllib cube.mtl\nusemtl grey\n")
    for q in CUBE_QUADS:
        k = rotate % 4
        q = q[k:] + q[:k]
        lines.append("f " + " ".join(map(str, q)) + "\n")
    path.write_text("".join(lines))
    return str(path)


def _normal_at(md, point) -> np.ndarray:
    rows = np.flatnonzero(np.all(np.isclose(md.positions, point), axis=1))
    assert len(rows), point
    n = md.normals[rows]
    assert np.allclose(n, n[0]), n  # every copy of the corner (texture seams) alike
    return n[0]


@pytest.mark.parametrize("rotate", [0, 1])
def test_face_sum_counts_each_quad_once(tmp_path, rotate):
    """The issue's cube of 6 quads: the corner (1, 1, −1) gets (1, 1, −1)/√3, not
    (0.408, 0.408, −0.816), whichever diagonal splits the quads."""
    md = build(Mesh(file=_cube_obj(tmp_path / "cube.obj", rotate)))
    assert md.n_triangles == 12
    for corner in ([1, 1, -1], [-1, -1, -1], [1, -1, 1], [-1, 1, 1]):
        want = np.array(corner) / math.sqrt(3)
        assert np.allclose(_normal_at(md, corner), want, atol=1e-12), (corner, rotate)


def _cube_points():
    return [tuple(float(c) for c in line.split()[1:]) for line in CUBE_V.splitlines()]


# the cube's faces, 0-based, with its top (y = 1) face a pentagon (a fifth corner mid-edge, at
# (0, 1, −1)) and its x = −1 face two triangles: a file of mixed polygons
MIXED = [[4, 6, 7, 5], [0, 4, 5, 1], [2, 3, 7, 6, 8], [0, 2, 6, 4], [1, 5, 7, 3], [0, 1, 3],
         [0, 3, 2]]
MIXED_POINTS = _cube_points() + [(0.0, 1.0, -1.0)]
MIXED_CORNERS = ([1, 1, -1], [1, 1, 1], [1, -1, 1])  # three polygons each (not the triangles)


def _write_ply(path, binary: bool) -> str:
    """Binary: the cube of quads; ASCII: the mixed polygons."""
    import struct

    pts, faces = (_cube_points(), [[i - 1 for i in q] for q in CUBE_QUADS]) if binary else (
        MIXED_POINTS, MIXED)
    head = ["ply", f"format {'binary_little_endian' if binary else 'ascii'} 1.0",
            f"element vertex {len(pts)}", "property float x", "property float y",
            "property float z", f"element face {len(faces)}",
            "property list uchar int vertex_indices", "end_header"]
    if binary:
        body = b"".join(struct.pack("<3f", *p) for p in pts)
        body += b"".join(struct.pack(f"<B{len(f)}i", len(f), *f) for f in faces)
        path.write_bytes(("\n".join(head) + "\n").encode() + body)
    else:
        rows = [" ".join(map(str, p)) for p in pts]
        rows += [f"{len(f)} " + " ".join(map(str, f)) for f in faces]
        path.write_text("\n".join(head + rows) + "\n")
    return str(path)


def _write_off(path) -> str:
    """The cube of quads (trimesh's OFF reader fails on mixed polygons of its own)."""
    rows = [[i - 1 for i in q] for q in CUBE_QUADS]
    text = ["OFF", f"8 {len(rows)} 0"] + [" ".join(map(str, p)) for p in _cube_points()]
    text += ["4 " + " ".join(map(str, r)) for r in rows]
    path.write_text("\n".join(text) + "\n")
    return str(path)


@pytest.mark.parametrize("kind", ["ply", "ply-binary", "off"])
def test_face_sum_of_ply_and_off_polygons(tmp_path, kind):
    """PLY and OFF faces are polygons too: corners of three polygons get their diagonal
    direction (ASCII PLY: a pentagon, quads and two triangles)."""
    if kind == "ply":
        md = build(Mesh(file=_write_ply(tmp_path / "cube.ply", False)))
        corners = MIXED_CORNERS
    else:
        path = (_write_off(tmp_path / "cube.off") if kind == "off"
                else _write_ply(tmp_path / "cube.ply", True))
        md = build(Mesh(file=path))
        corners = ([1, 1, -1], [-1, -1, -1], [-1, 1, 1])
    for corner in corners:
        want = np.array(corner) / math.sqrt(3)
        assert np.allclose(_normal_at(md, corner), want, atol=1e-12), (kind, corner)


def test_face_sum_of_a_mixed_obj(tmp_path):
    """An OBJ of a pentagon, quads and triangles (trimesh splits those faces itself, one line
    at a time): each polygon counts once."""
    path = tmp_path / "mixed.obj"
    path.write_text("".join(f"v {x} {y} {z}\n" for x, y, z in MIXED_POINTS)
                    + "".join("f " + " ".join(str(i + 1) for i in f) + "\n" for f in MIXED))
    md = build(Mesh(file=str(path)))
    for corner in MIXED_CORNERS:
        want = np.array(corner) / math.sqrt(3)
        assert np.allclose(_normal_at(md, corner), want, atol=1e-12), corner


def test_face_sum_of_an_obj_with_materials(tmp_path):
    """Through the MTL expansion (one inline mesh a material): the polygons travel along."""
    path = _cube_obj(tmp_path / "cube.obj", mtl=True)
    scene = expand_file_materials(Scene.parse({"meshes": [{"file": path}]}))
    mesh = scene.meshes[0]
    assert mesh.file is None and mesh.polygons is not None
    assert np.allclose(_normal_at(build(mesh), [1, 1, -1]), CORNER, atol=1e-12)
    explicit = mesh.model_copy(update={"normal_mode": "face_sum"})
    assert np.allclose(_normal_at(build(explicit), [1, 1, -1]), CORNER, atol=1e-12)


def test_face_sum_is_independent_of_the_triangulation(tmp_path):
    """A pentagon fan and a non-planar quad: the vertex normals do not change when the polygons
    are split differently (inline meshes name their polygons with ``polygons``)."""
    rng = np.random.default_rng(13)
    pos = rng.normal(size=(7, 3))
    # polygon 0: quad 0 1 2 3 (non-planar); polygon 1: pentagon 0 3 4 5 6
    split_a = [[0, 1, 2], [0, 2, 3], [0, 3, 4], [0, 4, 5], [0, 5, 6]]
    split_b = [[1, 2, 3], [1, 3, 0], [3, 4, 5], [3, 5, 6], [3, 6, 0]]
    normals = []
    for faces in (split_a, split_b):
        mesh = Mesh(vertices=pos, faces=faces, polygons=[0, 0, 1, 1, 1], normal_mode="face_sum")
        normals.append(build(mesh).normals)
    assert np.allclose(normals[0], normals[1], atol=1e-12)
    # counted once each: vertex 0 and vertex 3 are in both polygons, the others in one
    tri = Mesh(vertices=pos, faces=split_a, normal_mode="face_sum")
    assert not np.allclose(build(tri).normals[0], normals[0][0])


def test_polygons_field_is_checked():
    with pytest.raises(SceneError, match="polygons"):
        Scene.parse({"meshes": [{"vertices": [[0, 0, 0], [1, 0, 0], [0, 1, 0]],
                                 "faces": [[0, 1, 2]], "polygons": [0, 1]}]})


def test_triangle_meshes_keep_their_normals_bit_for_bit(tmp_path):
    """A mesh of triangles only: face_sum as before (each triangle its own polygon)."""
    import trimesh

    from wgpu_shade.assets.normals import vertex_normals

    path = tmp_path / "ico.obj"
    trimesh.creation.icosphere(subdivisions=2).export(path)
    md = build(Mesh(file=str(path), normal_mode="face_sum"))
    assert np.array_equal(md.normals, vertex_normals(md.positions, md.faces, "face_sum"))


def test_primitives_sum_their_quads():
    """The torus's quads count once with normal_mode face_sum: each vertex's normal is the
    normalised sum of the unit (Newell) normals of the quads around it."""
    md = build(Mesh(primitive="torus", subdivisions=1, normal_mode="face_sum"))
    n = md.n_triangles // 2  # the grid: first halves (a, b, c), then second halves (a, c, d)
    quads = np.c_[md.faces[:n], md.faces[n:, 2]]
    p = md.positions[quads]
    newell = np.cross(p, np.roll(p, -1, axis=1)).sum(1)
    unit = newell / np.linalg.norm(newell, axis=1, keepdims=True)
    acc = np.zeros_like(md.positions)
    for k in range(4):
        np.add.at(acc, quads[:, k], unit)
    want = acc / np.linalg.norm(acc, axis=1, keepdims=True)
    assert np.allclose(md.normals, want, atol=1e-12)


# -- 16: render.interpolation ------------------------------------------------------------------

def _receding(interpolation: str | None, size: int = 64, shading: str = "gouraud") -> dict:
    """A triangle from z = −1.2 to z = −12 seen by a 60° camera, red at the near corner, blue at
    the far ones: perspective and screen-space interpolation of the colour differ a lot."""
    r = {"width": size, "height": size, "shading": shading, "output": "linear"}
    if interpolation is not None:
        r["interpolation"] = interpolation
    return {
        "camera": {"eye": [0, 0, 0], "center": [0, 0, -1], "up": [0, 1, 0], "fovy": 60,
                   "near": 0.5, "far": 50},
        "render": r, "light_model": {"ambient": [1, 1, 1]}, "lights": [],
        "meshes": [{"vertices": [[0, -0.9, -1.2], [6, 4, -12], [-6, 4, -12]],
                    "faces": [[0, 1, 2]],
                    "colors": [[1, 0, 0], [0, 0, 1], [0, 0, 1]],
                    "material": {"ambient": [1, 1, 1], "diffuse": [0, 0, 0],
                                 "specular": [0, 0, 0]}}],
    }


def test_interpolation_setting():
    assert Scene.parse({}).render.interpolation == "perspective"
    assert Scene.parse({"render": {"interpolation": "screen"}}).render.interpolation == "screen"
    with pytest.raises(SceneError, match="interpolation"):
        Scene.parse({"render": {"interpolation": "noperspective"}})


def test_screen_interpolation_module_hands_on_varyings_times_w():
    """No varying is left to the device's @interpolate(linear) (lavapipe's clipper gets it
    wrong): in the screen module each stage interface has a screen form whose perspective
    varyings are multiplied by clip w on the way out and divided by the interpolated w on the
    way in, and the entry points use it; the default module has no such form."""
    for textured in (False, True):
        plain = shaders.mesh_source("f32", textured, [], "perspective")
        screen = shaders.mesh_source("f32", textured, [], "screen")
        assert "@interpolate(linear)" not in plain + screen and "_screen" not in plain
        for shading, (_, struct, _) in shaders.SHADINGS.items():
            body = re.search(rf"struct {struct}_screen {{(.*?)\n}}", screen, re.S).group(1)
            persp = re.findall(r"@interpolate\(perspective\) (\w+):", body)
            assert persp[-1] == "screen_w" and len(persp) > 1
            to = re.search(rf"fn to_screen_{struct}\(.*?\n}}", screen, re.S).group(0)
            back = re.search(rf"fn from_screen_{struct}\(.*?\n}}", screen, re.S).group(0)
            for name in persp[:-1]:
                assert f"o.{name} * w" in to and f"s.{name} / s.screen_w" in back, name
            assert f"fn vs_{shading}(v: " in screen and f"-> {struct}_screen" in screen
            assert f"fn fs_{shading}(f_screen: {struct}_screen" in screen


@pytest.mark.parametrize("shading", ["gouraud", "phong", "flat"])
def test_receding_triangle_gpu_matches_reference(renderer, shading):
    """GPU against the float64 reference in both modes (measured: 0 LSB; allowed 1), and screen
    against perspective measurably different: the colour (Gouraud, Phong) or, flat, the fog's
    eye depth, a varying too."""
    images = {}
    for interp in ("perspective", "screen"):
        scene = _receding(interp, shading=shading)
        scene["fog"] = {"mode": "linear", "start": 1, "end": 30, "color": [1, 1, 1]}
        c = compare(renderer, scene)
        assert c.max_lsb <= 1 and c.compared > 1500, (interp, shading, str(c))
        images[interp] = renderer.render(Scene.parse(scene)).color.astype(int)
    diff = np.abs(images["screen"] - images["perspective"]).max()
    assert diff >= (10 if shading == "flat" else 30), diff


def test_clipped_receding_triangle(renderer):
    """A corner behind the near plane: the vertex clipping makes gets its attributes at its
    window-space place along the edge in screen mode (as lavapipe's clipper does; with the
    clip-space one the reference is off by 147 LSB)."""
    for interp in ("perspective", "screen"):
        scene = _receding(interp)
        scene["meshes"][0]["vertices"][0] = [0, -0.3, -0.2]  # near = 0.5
        c = compare(renderer, scene)
        assert c.max_lsb <= 1 and c.compared > 1500, (interp, str(c))


def test_screen_interpolation_is_linear_in_the_window(renderer):
    """The lecture's rule itself: the colour changes by the same step per pixel down the
    window (screen), not so with perspective (rows are lines of constant depth here, so down a
    column is where the two differ)."""
    img = {i: render_reference(Scene.parse(_receding(i, 128))).hdr for i in ("perspective",
                                                                            "screen")}
    for interp, linear in (("screen", True), ("perspective", False)):
        red = img[interp][:, 64, 0]
        rows = np.flatnonzero(red > 0)[2:-2]
        assert len(rows) > 30
        steps = np.diff(red[rows])
        assert np.allclose(steps, steps.mean(), atol=1e-9) == linear, interp


def test_default_is_perspective(renderer):
    """No interpolation given renders as perspective, byte for byte."""
    a = renderer.render(Scene.parse(_receding(None)))
    b = renderer.render(Scene.parse(_receding("perspective")))
    assert np.array_equal(a.color, b.color)


@pytest.mark.parametrize("shading", ["gouraud", "phong", "flat"])
def test_interpolation_textured(renderer, tmp_path, shading):
    """Texture coordinates are varyings too: a checker on the receding triangle, GPU against
    the reference in both modes (measured: perspective 2 LSB, screen 0), and the two modes
    far apart."""
    from PIL import Image as PILImage

    tex = np.zeros((16, 16, 3), np.uint8)
    tex[(np.arange(16)[:, None] // 4 + np.arange(16)[None, :] // 4) % 2 == 0] = 255
    PILImage.fromarray(tex).save(tmp_path / "check.png")
    images = {}
    for interp in ("perspective", "screen"):
        scene = _receding(interp, 64, shading)
        m = scene["meshes"][0]
        m["uvs"] = [[0.5, 0], [1, 1], [0, 1]]
        m["material"].update(diffuse_texture=str(tmp_path / "check.png"), diffuse=[1, 1, 1])
        c = compare(renderer, scene)
        assert c.compared > 1500 and c.max_lsb <= 2, (interp, str(c))
        images[interp] = renderer.render(Scene.parse(scene)).color.astype(int)
    assert np.abs(images["screen"] - images["perspective"]).max() > 100


def test_cli_interpolation(tmp_path):
    """``wgpu-shade render --interpolation screen`` renders the receding triangle screen-space
    interpolated (the PNG differs from the default one's)."""
    import json

    from PIL import Image as PILImage

    from wgpu_shade.cli import main

    scene = tmp_path / "receding.json"
    scene.write_text(json.dumps(_receding(None, 48)))
    out = {}
    for interp in (None, "screen"):
        png = tmp_path / f"{interp}.png"
        extra = ["--interpolation", interp] if interp else []
        assert main(["render", str(scene), "-o", str(png), "--reference", *extra]) == 0
        out[interp] = np.asarray(PILImage.open(png)).astype(int)
    assert np.abs(out["screen"] - out[None]).max() >= 30


def test_inline_polygons_render_on_gpu_and_reference(renderer, tmp_path):
    """An inline cube of 12 triangles with and without ``polygons`` (the same arrays): two GPU
    meshes (the buffer cache tells them apart), each as the reference draws it."""
    md = build(Mesh(file=_cube_obj(tmp_path / "cube.obj")))
    n = md.n_triangles // 2  # trimesh: every quad's first triangle, then every second
    mesh = {"vertices": md.positions.tolist(), "faces": md.faces.tolist(),
            "normal_mode": "face_sum", "material": {"diffuse": [0.8, 0.8, 0.8]},
            "transform": {"rotate": [30, 1, 1, 0]}}
    images = []
    for polygons in (None, (np.arange(2 * n) % n).tolist()):
        scene = {"render": {"width": 64, "height": 64, "shading": "gouraud"},
                 "camera": {"eye": [0, 0, 5]}, "lights": [{"position": [2, 3, 4, 1]}],
                 "meshes": [{**mesh, **({"polygons": polygons} if polygons else {})}]}
        c = compare(renderer, scene)
        assert c.max_lsb <= 1 and c.compared > 500, str(c)
        images.append(renderer.render(Scene.parse(scene)).color.astype(int))
    assert np.abs(images[0] - images[1]).max() > 10
