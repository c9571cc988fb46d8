"""One way in for geometry (scene.sources): the library takes a mesh file's path, a
trimesh.Trimesh and a trimesh.Scene wherever it takes a scene, and each renders what the same
geometry written as a scene renders, bit for bit; a file that is neither a scene nor a mesh file
gets one line naming what works."""

from __future__ import annotations

import numpy as np
import pytest
import trimesh

import wgpu_shade as ws
from wgpu_shade import Scene, SceneError


def lit(img: ws.Image) -> float:
    """The share of pixels off the background."""
    c = img.color[..., :3].astype(int)
    return float((np.abs(c - c[0, 0]).sum(-1) > 10).mean())


def test_a_mesh_path_is_a_scene_of_that_mesh(renderer, tmp_path):
    stl = tmp_path / "ball.stl"
    trimesh.creation.icosphere(2).export(stl)
    via_path = renderer.render(stl)
    via_str = renderer.render(str(stl))
    written = renderer.render(Scene.parse({"meshes": [{"file": "ball.stl"}]}, tmp_path))
    assert np.array_equal(via_path.color, written.color)
    assert np.array_equal(via_str.color, written.color)
    assert lit(written) > 0.1
    assert ws.render(stl).color.shape == written.color.shape  # the module-level front end


def test_trimesh_objects_render_as_their_inline_scene(renderer):
    ball = trimesh.creation.icosphere(2)
    inline = {"meshes": [{"vertices": ball.vertices, "faces": ball.faces}]}
    assert np.array_equal(renderer.render(ball).color, renderer.render(inline).color)

    box = trimesh.creation.box()
    box.visual.vertex_colors = np.tile([255, 0, 0, 255], (len(box.vertices), 1))
    moved = np.eye(4)
    moved[:3, 3] = [2, 0, 0]
    group = trimesh.Scene()
    group.add_geometry(ball, node_name="ball")
    group.add_geometry(box, node_name="box", transform=moved)
    scene = Scene.parse(group).update(SMALL_CHANGES)
    want = Scene.parse({"meshes": [
        {"vertices": ball.vertices, "faces": ball.faces},
        {"vertices": box.vertices, "faces": box.faces, "colors": np.tile([1.0, 0, 0, 1], (8, 1)),
         "transform": {"matrix": moved.tolist()}}]}).update(SMALL_CHANGES)
    got = renderer.render(scene)
    assert np.array_equal(got.color, renderer.render(want).color)
    red = got.color[..., 0].astype(int) - got.color[..., 1]
    assert (red > 100).mean() > 0.02 and lit(got) > 0.1  # the red box is there, and the ball


SMALL_CHANGES = {"render.width": 64, "render.height": 48}


@pytest.mark.parametrize("name, body", [("tp.3ds", b"MM\xff\xfe\x00\x80binary"),
                                        ("tp.stl.gz", b"\x1f\x8b\x08\x00\xff")])
def test_a_file_that_is_neither_names_what_works(tmp_path, name, body):
    path = tmp_path / name
    path.write_bytes(body)
    with pytest.raises(SceneError, match=r"neither a scene .* \(\.obj, \.ply, \.stl, \.glb"):
        Scene.parse(path)


def test_other_objects_and_missing_files(tmp_path):
    with pytest.raises(SceneError, match="cannot render a int: give a scene"):
        Scene.parse(3)
    with pytest.raises(SceneError, match="mesh file not found"):
        Scene.parse(tmp_path / "none.ply")
    with pytest.raises(SceneError, match="no triangles"):
        Scene.parse(trimesh.PointCloud(np.zeros((3, 3))))
