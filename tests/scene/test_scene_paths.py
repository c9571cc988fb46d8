"""scene.paths.resolve: the one resolver of scene-relative file names and its sandbox (issue 12)."""

from __future__ import annotations

import os
from pathlib import Path

import pytest

from wgpu_shade import Scene, SceneError
from wgpu_shade.assets import expand_file_materials
from wgpu_shade.scene.paths import resolve


def test_relative_names_join_the_base_dir_absolute_ones_stay(tmp_path):
    assert resolve("a/b.obj", tmp_path, "meshes.0.file") == tmp_path / "a" / "b.obj"
    assert resolve("b.obj", None, "meshes.0.file") == Path("b.obj")
    assert resolve("b.obj", "", "meshes.0.file") == Path("b.obj")
    other = tmp_path.parent / "elsewhere.obj"
    assert resolve(str(other), tmp_path, "meshes.0.file") == other  # no sandbox: as given


def test_sandbox_keeps_names_inside_and_names_the_field_not_the_server_path(tmp_path):
    (tmp_path / "sub").mkdir()
    assert resolve("sub/../m.obj", tmp_path, "f", within=tmp_path) == tmp_path.resolve() / "m.obj"
    for name in ("../m.obj", "sub/../../m.obj", str(tmp_path.parent / "m.obj"), ".", ""):
        with pytest.raises(SceneError) as e:
            resolve(name, tmp_path, "meshes.2.file", within=tmp_path, sandbox="the uploaded files")
        msg = str(e.value)
        assert msg == f"meshes.2.file {name!r} leaves the uploaded files"
        assert str(tmp_path) not in msg.replace(name, "")  # the name as written, nothing more


def test_sandbox_follows_symlinks(tmp_path):
    outside = tmp_path / "outside.png"
    outside.write_bytes(b"x")
    box = tmp_path / "box"
    box.mkdir()
    os.symlink(outside, box / "link.png")
    with pytest.raises(SceneError, match="'link.png' leaves"):
        resolve("link.png", box, "materials.m.diffuse_texture", within=box)


def test_mtllib_outside_the_obj_folder_is_not_read(tmp_path):
    """An OBJ's mtllib that leaves its folder is ignored (the file stays one plain mesh)."""
    sub = tmp_path / "sub"
    sub.mkdir()
    (tmp_path / "m.mtl").write_text("newmtl red\nKd 1 0 0\n")
    obj = sub / "x.obj"
    obj.write_text("mtllib ../m.mtl\nv 0 0 0\nv 1 0 0\nv 0 1 0\nusemtl red\nf 1 2 3\n")
    s = Scene.parse({"meshes": [{"file": "x.obj"}]}, base_dir=sub)
    assert expand_file_materials(s) is s
    (sub / "m.mtl").write_text("newmtl red\nKd 1 0 0\n")
    obj.write_text(obj.read_text().replace("../m.mtl", "m.mtl"))
    out = expand_file_materials(s)
    assert out.materials["x/red"].diffuse[:3] == (1.0, 0.0, 0.0)
