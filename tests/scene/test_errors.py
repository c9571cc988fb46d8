"""Bad input gets a clear error naming the field and its allowed range; degenerate geometry
never gives NaN pixels."""

from __future__ import annotations

import json
import math

import numpy as np
import pytest

from wgpu_shade import Scene, SceneError
from wgpu_shade.gpu import NO_ADAPTER, NoAdapterError, request_adapter
from wgpu_shade.reference import render_reference
from wgpu_shade.scene import TRANSPARENCY_MODES, Transparency

TRI = {"vertices": [[0, 0, 0], [1, 0, 0], [0, 1, 0]], "faces": [[0, 1, 2]]}


@pytest.mark.parametrize("scene,where,says", [
    ({"materials": {"m": {"shininess": -1}}}, "materials.m.shininess",
     "greater than or equal to 0"),
    ({"lights": [{"position": [0, 0, float("nan"), 1]}]}, "lights.0.position.2", "finite"),
    ({"lights": [{"diffuse": [1, float("inf"), 1]}]}, "lights.0.diffuse.1", "finite"),
    ({"camera": {"up": [0, 0, 0]}}, "camera", "up must be a non-zero vector"),
    ({"camera": {"up": [0, 0, 1]}}, "camera", "parallel"),
    ({"camera": {"near": 5, "far": 5}}, "camera", "near (5.0) must be < far (5.0)"),
    ({"camera": {"near": 0}}, "camera", "must be > 0"),
    ({"camera": {"fovy": 180}}, "camera.fovy", "less than 180"),
    ({"render": {"width": 0}}, "render.width", "greater than or equal to 1"),
    ({"render": {"height": 20000}}, "render.height", "less than or equal to 16384"),
    ({"render": {"shading": "smooth"}}, "render.shading", "'flat', 'gouraud' or 'phong'"),
    ({"lights": [{"spot_cutoff": 120}]}, "lights.0", "[0, 90] or exactly 180"),
    ({"lights": [{"position": [0, 0, 0, 1], "constant_attenuation": 0}]}, "lights.0",
     "must not all be 0"),
    ({"meshes": [{"vertices": [[0, 0, 0]], "faces": []}]}, "meshes.0", "no faces"),
    ({"meshes": [{**TRI, "faces": [[0, 1, 3]]}]}, "meshes.0", "allowed range 0..2"),
    ({"meshes": [{**TRI, "vertices": [[0, 0, 0], [1, 0, 0], [0, float("nan"), 0]]}]},
     "meshes.0.vertices: vertices[2] = [0.0, nan, 0.0]", "finite"),
    ({"meshes": [{**TRI, "normals": [[0, 0, 1]]}]}, "meshes.0", "one per vertex (3)"),
    ({"meshes": [{**TRI, "vertices": [[0, 0, 0], [1, 0], [0, 1, 0]]}]}, "meshes.0.vertices",
     "rows of 3 numbers"),
    ({"meshes": [{**TRI, "uvs": [[0, 0, 0]] * 3}]}, "meshes.0.uvs", "allowed: 2"),
    ({"meshes": [{**TRI, "faces": [[0, 1, 2.5]]}]}, "meshes.0.faces", "must be integers"),
    ({"meshes": [{**TRI, "colors": [[1, 0, "red"]] * 3}]}, "meshes.0.colors", "3 or 4 numbers"),
    ({"meshes": [{**TRI, "material": "nope"}]}, "meshes.0.material", "unknown material"),
    ({"meshes": [{"primitive": "sphere", "subdivisions": 9}]}, "meshes.0.subdivisions",
     "less than or equal to 8"),
    ({"meshes": [{"primitive": "sphere", "transform": {"scale": 0}}]}, "meshes.0.transform",
     "invertible"),
    ({"lights": [{"bogus": 1}]}, "lights.0.bogus", "unknown field (fields here: position"),
])
def test_invalid_scene_names_field_and_range(scene, where, says):
    with pytest.raises(SceneError) as e:
        Scene.parse(scene)
    msg = str(e.value)
    assert where in msg and says in msg, msg


def test_json_errors():
    with pytest.raises(SceneError, match="not valid JSON"):
        Scene.parse('{"camera": ')
    with pytest.raises(SceneError, match="NaN|finite"):
        Scene.parse('{"lights": [{"position": [NaN, 0, 1, 0]}]}')
    with pytest.raises(SceneError, match="cannot read scene file"):
        Scene.parse("/no/such/scene.json")


def test_nan_in_mesh_file_is_reported(tmp_path):
    path = tmp_path / "bad.obj"
    path.write_text("v 0 0 0\nv 1 0 0\nv 0 nan 0\nf 1 2 3\n")
    scene = {"meshes": [{"file": str(path)}], "render": {"width": 8, "height": 8}}
    with pytest.raises(SceneError, match=r"meshes\.0 \(bad\.obj\): vertices\[2\].*not finite"):
        render_reference(scene)


def test_image_above_device_limit(renderer):
    lim = renderer.limits["max-texture-dimension-2d"]
    if lim >= 16384:  # the schema's own bound is the tighter one then
        with pytest.raises(SceneError, match="render.width"):
            renderer.render({"render": {"width": lim + 1}})
    else:
        with pytest.raises(SceneError, match=f"limit of {lim}"):
            renderer.render({"render": {"width": lim + 1, "height": 4}})


def test_no_adapter_message_names_the_package(monkeypatch):
    import wgpu

    monkeypatch.setattr(wgpu.gpu, "enumerate_adapters_sync", lambda: [])
    with pytest.raises(NoAdapterError) as e:
        request_adapter("lavapipe")
    assert "mesa-vulkan-drivers" in str(e.value) and str(e.value).startswith(NO_ADAPTER[:20])


@pytest.mark.parametrize("shading", ["flat", "gouraud", "phong"])
def test_degenerate_triangles_and_zero_normals_never_nan(renderer, shading):
    """Zero-area triangles, repeated vertices and zero / unnormalised normals: finite output
    everywhere, equal to the reference (zero normal: no diffuse or specular, only ambient)."""
    verts = [[-1, -1, 0], [1, -1, 0], [0, 1, 0], [0.5, 0.5, 0], [0.5, 0.5, 0], [2, 2, 0]]
    scene = {
        "render": {"width": 24, "height": 24, "hdr": True, "shading": shading},
        "lights": [{"position": [0, 0, 2, 1], "specular": [1, 1, 1]}],
        "meshes": [{"vertices": verts, "faces": [[0, 1, 2], [3, 4, 5], [3, 3, 3]],
                    "normals": [[0, 0, 0], [0, 0, 5], [0, 0, 1e-30], [0, 0, 0], [0, 0, 0],
                                [1, 1, 1]],
                    "material": {"specular": [1, 1, 1], "shininess": 8}}],
    }
    img = renderer.render(scene)
    assert np.isfinite(img.hdr).all()
    ref = render_reference(scene)
    assert np.isfinite(ref.hdr).all()
    covered = ref.info["mesh_id"] >= 0
    assert covered.sum() > 50
    assert np.abs(img.hdr - ref.hdr)[covered].max() < 2 / 255
    assert math.isfinite(float(img.hdr.sum()))


@pytest.mark.parametrize("mode", ["glass", "peel:0", "peel:x", "peel", "exact:2", "peel:257",
                                  "", "Exact"])
def test_unknown_transparency_mode_is_a_scene_error(mode):
    with pytest.raises(SceneError) as e:
        Scene.parse({"render": {"transparency": mode}})
    msg = str(e.value)
    assert "render.transparency" in msg, msg
    if ":" not in mode or not mode.startswith("peel"):  # names every mode
        assert all(m in msg for m in TRANSPARENCY_MODES), msg


@pytest.mark.parametrize("mode", ["none", "sorted", "weighted", "peel:1", "peel:8", "peel:256",
                                  "exact"])
def test_transparency_keeps_its_json_strings(mode):
    scene = Scene.parse({"render": {"transparency": mode}})
    t = scene.transparency
    assert isinstance(t, Transparency) and t == mode
    assert t.mode == mode.partition(":")[0]
    assert t.layers == (int(mode.partition(":")[2]) if mode.startswith("peel") else 0)
    dumped = scene.model_dump()["render"]["transparency"]
    assert type(dumped) is str and dumped == mode
    assert json.loads(scene.model_dump_json())["render"]["transparency"] == mode
    assert Scene.parse(scene.model_dump_json()).transparency == mode
    if mode.startswith("peel"):
        assert scene.render.peel_layers == t.layers


def test_default_transparency_is_typed():
    assert Scene.parse({}).transparency.mode == "exact"
    assert Scene.parse({"render": {"msaa": 4}}).transparency.mode == "sorted"
    assert Scene.parse({"render": {"profile": "gl"}}).transparency.mode == "none"
