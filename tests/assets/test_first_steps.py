"""First steps as a new user takes them (issue 16): a mesh file in its own units renders lit and
whole with no camera and no lights written; the rule keeps every scene that names either as it
was; --dump-scene gives a scene that renders the same; light positions of three numbers; error
texts that name the field and its value; the notes when one setting changes another."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest
import trimesh
from PIL import Image as PILImage
from scipy import ndimage

from wgpu_shade import Scene, SceneError
from wgpu_shade.assets import framing
from wgpu_shade.assets.framing import HEADLIGHT
from wgpu_shade.cli import main

MESHES = Path(__file__).resolve().parents[2] / "examples" / "meshes"

SIZE = {"width": 96, "height": 72}


@pytest.fixture(scope="module")
def dragon(tmp_path_factory):
    """A closed mesh in its own units (millimetres, far from the origin): an ellipsoid 500 by
    300 by 200 around (800, 300, -400), as a binary STL."""
    m = trimesh.creation.icosphere(3)
    m.vertices = m.vertices * [250, 150, 100] + [800, 300, -400]
    path = tmp_path_factory.mktemp("mesh") / "dragon.stl"
    m.export(path)
    return path


def _covered(img) -> np.ndarray:
    return img.depth < 1.0


def test_bare_mesh_renders_lit_and_whole(renderer, dragon):
    scene = {"meshes": [{"file": str(dragon)}], "render": {**SIZE, "depth": True}}
    img = renderer.render(scene)
    cov = _covered(img)
    assert img.scene.lights == [HEADLIGHT] and img.scene.camera.fovy == 45
    # whole: inside the frame (a margin of background all round), nothing clipped by near/far,
    # no background through it
    assert not cov[0].any() and not cov[-1].any() and not cov[:, 0].any() and not cov[:, -1].any()
    assert np.array_equal(ndimage.binary_fill_holes(cov), cov)
    assert 0.1 < cov.mean() < 0.6
    # lit: the same view with no lights is the ambient term only (0.2 * 0.2 -> sRGB 124)
    dark = renderer.render({**scene, "camera": img.scene.camera.model_dump(), "lights": []})
    lit_mean, dark_mean = img.color[cov][:, :3].mean(), dark.color[cov][:, :3].mean()
    assert lit_mean > dark_mean + 40, (lit_mean, dark_mean)
    assert img.color[cov][:, :3].std() > 10  # shaded across the surface, not a flat fill


def test_mesh_file_on_the_command_line(renderer, dragon, tmp_path, capsys):
    out = tmp_path / "dragon.png"
    assert main(["render", str(dragon), "-o", str(out), "--width", "96", "--height", "72",
                 "--shading", "flat"]) == 0
    assert "note" not in capsys.readouterr().err  # a mesh file asks for the fitted view
    want = renderer.render({"meshes": [{"file": str(dragon)}],
                            "render": {**SIZE, "shading": "flat"}})
    assert np.array_equal(np.asarray(PILImage.open(out)), want.color)


def test_naming_camera_or_lights_keeps_the_old_defaults(renderer, dragon):
    mesh = {"meshes": [{"file": str(dragon)}], "render": SIZE}
    for extra in ({"lights": []}, {"camera": {"eye": [800, 300, 2000], "center": [800, 300, 0],
                                               "far": 5000}}):
        s = renderer.render({**mesh, **extra}).scene
        assert s.lights == [] and s.camera == Scene.parse({**mesh, **extra}).camera
    gl = renderer.render({**mesh, "render": {**SIZE, "profile": "gl"}}).scene
    assert gl.lights == [] and gl.camera.fovy == 45  # OpenGL's no light; the camera is fitted
    # a glTF's own lights count: its scene gets no headlight (tests/data/khr_lights.gltf)
    gltf = Path(__file__).parents[1] / "data" / "khr_lights.gltf"
    s = renderer.render({"meshes": [{"file": str(gltf)}], "render": SIZE}).scene
    assert s.lights and HEADLIGHT not in s.lights


def test_dump_scene_renders_as_the_original(renderer, dragon, capsys):
    for argv, scene in (([str(dragon)], {"meshes": [{"file": str(dragon)}]}), ([], None)):
        assert main(["render", *argv, "--dump-scene", "--width", "64", "--height", "48"]) == 0
        dumped = json.loads(capsys.readouterr().out)
        assert dumped["render"]["transparency"] in ("exact", "sorted")  # defaults written out
        assert all(light["diffuse"] for light in dumped["lights"])
        if scene is None:
            from wgpu_shade.cli import default_scene

            scene = default_scene().model_dump(exclude_unset=True)
        scene = {**scene, "render": {**scene.get("render", {}), "width": 64, "height": 48}}
        assert np.array_equal(renderer.render(dumped).color, renderer.render(scene).color)


def test_light_position_of_three_numbers_is_a_point(renderer):
    base = {"render": {"width": 32, "height": 32}, "meshes": [{"primitive": "sphere"}]}
    three = renderer.render({**base, "lights": [{"position": [1, 1, 3]}]}).color
    four = renderer.render({**base, "lights": [{"position": [1, 1, 3, 1]}]}).color
    assert np.array_equal(three, four) and three[..., :3].max() > 100
    with pytest.raises(SceneError) as e:
        Scene.parse({"lights": [{"position": [0, 5]}]})
    assert "lights.0.position: position needs [x, y, z]" in str(e.value)
    assert "w = 0 directional" in str(e.value)


def test_error_text_names_the_field_not_the_whole_object():
    with pytest.raises(SceneError) as e:
        Scene.parse({"render": {"transparency": "weighted", "msaa": 4, "width": 64}})
    msg = str(e.value)
    assert "transparency 'weighted' needs msaa 1" in msg
    assert "'width'" not in msg and "{" not in msg, msg  # the object is not repeated
    with pytest.raises(SceneError) as e:  # a plain field still shows the value it got
        Scene.parse({"render": {"width": 0}})
    assert "render.width" in str(e.value) and "(got 0)" in str(e.value)


def test_notes_and_info_say_what_was_chosen(tmp_path, capsys):
    scene = tmp_path / "glass.json"
    scene.write_text(json.dumps({
        "camera": {"eye": [0, 0, 4]}, "lights": [{}],
        "materials": {"glass": {"diffuse": [0.2, 0.5, 0.9, 0.4]}},
        "meshes": [{"primitive": "sphere", "subdivisions": 1, "material": "glass"}]}))
    args = ["render", str(scene), "-o", str(tmp_path / "g.png"), "--width", "24", "--height", "24"]
    assert main([*args, "--msaa", "4", "--info"]) == 0
    out = capsys.readouterr()
    assert "msaa 4 switches transparency from 'exact' to 'sorted'" in out.err
    info = json.loads(out.out)
    assert info["transparency"] == "sorted"
    assert all(round(ms, 2) == ms for ms in info["ms"].values())  # no timer noise digits
    assert main([*args, "--transparency", "none"]) == 0
    assert "viewers show washed out" in capsys.readouterr().err
    assert main([*args, "--transparency", "exact"]) == 0
    assert "note:" not in capsys.readouterr().err  # nothing changed behind the user's back


def test_file_boxes_are_kept_within_their_budget(tmp_path):
    """The fitted camera needs each mesh file's points; they are kept (BOX_CACHE_ENTRIES files, by
    name, modification time and size), and a file that changes is measured again."""
    framing._file_points.cache_clear()
    tri = trimesh.Trimesh([[0, 0, 0], [1, 0, 0], [0, 1, 0]], [[0, 1, 2]])
    for i in range(framing.BOX_CACHE_ENTRIES + 5):
        path = tmp_path / f"t{i}.stl"
        tri.copy().apply_scale(i + 1).export(path)
        lo, hi = framing.bounds(Scene.parse({"meshes": [{"file": str(path)}]}))
        assert np.allclose(hi, [i + 1, i + 1, 0])
    assert framing._file_points.cache_info().currsize == framing.BOX_CACHE_ENTRIES
    tri.copy().apply_scale(100).export(path)  # the last file, changed
    assert np.allclose(framing.bounds(Scene.parse({"meshes": [{"file": str(path)}]}))[1],
                       [100, 100, 0])


def _lit(img) -> np.ndarray:
    c = img.color[..., :3].astype(int)
    return np.abs(c - c[0, 0]).sum(-1) > 10


@pytest.mark.parametrize("name", ["teapot.obj", "spot.obj", "CornellBox-Glossy.obj"])
def test_the_fitted_camera_frames_the_silhouette(renderer, name):
    """The mesh, not its box, fills the frame: at least 80 % of it along the limiting axis,
    and nothing cut at the border."""
    img = renderer.render({"meshes": [{"file": str(MESHES / name)}],
                           "render": {"width": 160, "height": 120}})
    ys, xs = np.nonzero(_lit(img))
    span = max((xs.max() - xs.min() + 1) / 160, (ys.max() - ys.min() + 1) / 120)
    assert span >= 0.8, span
    assert xs.min() > 0 and ys.min() > 0 and xs.max() < 159 and ys.max() < 119


def test_a_z_up_stl_is_seen_from_the_side(renderer, tmp_path):
    """An STL resting on z = 0 (the 3D-printing convention) is framed z-up: it looks as the same
    model y-up does; --up y (Scene.up) says otherwise."""
    m = trimesh.load(MESHES / "teapot.obj", force="mesh", process=False)
    m.apply_transform(trimesh.transformations.rotation_matrix(np.pi / 2, [1, 0, 0]))
    m.apply_translation([0, 0, -m.bounds[0][2]])
    stl = tmp_path / "teapot.stl"
    m.export(stl)
    size = {"render.width": 96, "render.height": 72}
    y_up = _lit(renderer.render(Scene.parse(MESHES / "teapot.obj").update(size)))
    guessed = renderer.render(Scene.parse(stl).update(size))
    assert guessed.scene.camera.up == (0.0, 0.0, 1.0)
    iou = (y_up & _lit(guessed)).sum() / (y_up | _lit(guessed)).sum()
    assert iou > 0.97, iou
    told = _lit(renderer.render(Scene.parse(stl).update({**size, "up": "y"})))
    assert (y_up & told).sum() / (y_up | told).sum() < 0.9  # seen from above, as before
