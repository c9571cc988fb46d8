"""wgpu_shade.client against a real `wgpu-shade serve` (uvicorn in a subprocess): it uploads the
files a scene names (a texture named twice, an OBJ with its MTL and that MTL's texture map) and
returns the Image the local renderer makes; an error reply is a ServiceError naming the field."""

from __future__ import annotations

import shutil
from pathlib import Path

import numpy as np
import pytest

from wgpu_shade import Scene
from wgpu_shade.client import Client, ServiceError, decode

from .test_http import cli_server

ROOT = Path(__file__).resolve().parent.parent
GALLERY = ROOT / "examples" / "gallery"


@pytest.fixture(scope="module")
def server(tmp_path_factory):
    with cli_server(tmp_path_factory.mktemp("serve")) as served:
        yield served


@pytest.fixture(scope="module")
def obj_folder(tmp_path_factory) -> Path:
    """A textured quad as OBJ + MTL + PNG, the MTL and the PNG named by the files only."""
    d = tmp_path_factory.mktemp("obj")
    shutil.copy(ROOT / "tests" / "data" / "ramp.png", d / "ramp.png")
    (d / "quad.mtl").write_text("newmtl skin\nKa 1 1 1\nKd 0.9 0.9 0.9\nmap_Kd ramp.png\n")
    (d / "quad.obj").write_text(
        "mtllib quad.mtl\nv -1 -1 0\nv 1 -1 0\nv 1 1 0\nv -1 1 0\n"
        "vt 0 0\nvt 1 0\nvt 1 1\nvt 0 1\nusemtl skin\nf 1/1 2/2 3/3\nf 1/1 3/3 4/4\n")
    return d


def small(scene: dict, **render) -> dict:
    return {**scene, "render": {**scene.get("render", {}), "width": 64, "height": 48, **render}}


def test_scene_file_with_textures_renders_as_locally(renderer, server):
    path = GALLERY / "textures_mipmap.json"  # both materials name ../meshes/checker.png
    scene = small(Scene.parse(path).model_dump(mode="json", exclude_unset=True,
                                               exclude={"base_dir"}))
    with Client(server.url) as c:
        img = c.render(scene, base_dir=GALLERY)
    want = renderer.render(Scene.parse(scene, GALLERY))
    assert np.array_equal(img.color, want.color)
    assert img.color[..., :3].std() > 10 and img.info["triangles"] == want.info["triangles"]


def test_obj_with_mtl_and_texture_map(renderer, server, obj_folder):
    scene = small({"meshes": [{"file": "quad.obj"}]}, hdr=True)  # no camera, no lights
    with Client(server.url) as c:
        img = c.render(scene, base_dir=obj_folder)
        exr = c.render_bytes(scene, "exr", base_dir=obj_folder)
    want = renderer.render(Scene.parse(scene, obj_folder))
    assert np.array_equal(img.color, want.color)
    assert np.array_equal(img.hdr, want.hdr)  # asked for by the scene: one more render
    assert np.array_equal(decode(exr, "exr")["hdr"], want.hdr.astype(np.float16))
    tex = want.color[want.color[..., :3].sum(-1) > 30][:, :3]
    assert tex.std() > 10  # the ramp shows: the MTL's texture map reached the service


def test_error_reply_is_a_service_error(server):
    with Client(server.url) as c, pytest.raises(ServiceError) as e:
        c.render(small({"lights": [{"position": [0, 0, 1, 0], "spot_cutoff": 120}]}))
    assert e.value.status == 422 and "lights.0" in e.value.detail
    assert "spot_cutoff" in e.value.detail
    with Client(server.url) as c, pytest.raises(FileNotFoundError):
        c.render({"meshes": [{"file": "no_such.obj"}]}, base_dir=ROOT)
