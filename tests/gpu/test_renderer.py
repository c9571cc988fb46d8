"""The renderer as a library: variants and the pipeline cache, readback at any size, outputs,
struct layout, the public scene contract, many lights, files, and the CLI."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from wgpu_shade import Scene, render
from wgpu_shade.gpu.frame import MAX_UNIFORM_MATERIALS
from wgpu_shade.plan.structs import struct_dtypes, wgsl_constants
from wgpu_shade.reference import render_reference
from wgpu_shade.scene import MAX_LIGHTS

from ..conftest import ADAPTER, compare

ROOT = Path(__file__).resolve().parents[2]
CONTRACT = ROOT / "examples" / "contract.json"


def small(**render) -> dict:
    return {"render": {"width": 32, "height": 32, **render},
            "lights": [{"position": [1, 1, 1, 0]}],
            "meshes": [{"primitive": "sphere", "subdivisions": 2,
                        "material": {"specular": [1, 1, 1], "shininess": 20}}]}


def test_variant_follows_features_and_cache_is_reused():
    from wgpu_shade import Renderer

    renderer = Renderer(adapter=ADAPTER)  # its own, so other tests' pipelines don't count
    plain = renderer.render(small())
    again = renderer.render(small())
    assert again.info["pipelines_compiled"] == 0  # same kind of scene: nothing compiled
    assert again.info["variant"] == plain.info["variant"]
    np.testing.assert_array_equal(again.color, plain.color)

    spot = small()
    spot["lights"].append({"position": [0, 2, 2, 1], "spot_cutoff": 30,
                           "spot_direction": [0, -1, -1]})
    fog = {**small(), "fog": {"mode": "exp", "density": 0.1}}
    names = {plain.info["variant"]}
    for scene in (spot, fog, small(specular="phong"), small(shading="gouraud")):
        img = renderer.render(scene)
        assert img.info["pipelines_compiled"] == 1
        names.add(img.info["variant"])
    assert len(names) == 5
    # a different size or colour does not change the variant: uniforms, not code
    other = small(width=40, height=24)
    other["lights"][0]["diffuse"] = [0.3, 0.2, 0.1]
    assert renderer.render(other).info["pipelines_compiled"] == 0


def test_scene_without_spots_or_fog_runs_none_of_their_code(renderer):
    from wgpu_shade.assets import prepare
    from wgpu_shade.plan import make_plan

    c = make_plan(prepare(small())).constants
    assert c["HAS_SPOT"] == 0 and c["FOG_MODE"] == 0 and c["HAS_POSITIONAL"] == 0
    assert c["ATTENUATION_FORMS"] == 0 and c["N_LIGHTS"] == 1


@pytest.mark.parametrize("w,h", [(1, 1), (3, 5), (65, 7), (257, 3), (300, 200)])
def test_readback_any_width(renderer, w, h):
    scene = small(width=w, height=h, output="linear")
    img = renderer.render(scene)
    ref = render_reference(scene)
    assert img.color.shape == (h, w, 4)
    assert np.abs(img.color.astype(int) - ref.color.astype(int)).max() <= 1


def test_outputs_hdr_depth_and_srgb(renderer):
    scene = small(hdr=True, depth=True, output="srgb")
    scene["lights"][0]["diffuse"] = [4, 4, 4]  # HDR: values above 1 survive in float output
    img = renderer.render(scene)
    assert img.hdr.dtype == np.float32 and img.hdr[..., :3].max() > 2
    assert img.depth.shape == (32, 32) and img.depth.min() < 1 and img.depth.max() == 1
    ref = render_reference(scene)
    covered = ref.info["mesh_id"] >= 0
    assert np.abs(img.depth - ref.depth)[covered].max() < 1e-5
    # sRGB: 8-bit values are the encoded float values
    lin = np.clip(img.hdr[..., :3], 0, 1)
    enc = np.where(lin <= 0.0031308, 12.92 * lin, 1.055 * lin ** (1 / 2.4) - 0.055)
    assert np.abs(img.color[..., :3] - np.floor(enc * 255 + 0.5)).max() <= 1


def test_msaa_depth_and_hdr(renderer):
    img = renderer.render(small(msaa=4, depth=True, hdr=True))
    assert img.depth.min() < 1 and np.isfinite(img.hdr).all()


def test_struct_layout_is_defined_once():
    consts = wgsl_constants()
    assert consts["MAX_LIGHTS"] == MAX_LIGHTS and consts["MAX_MATERIALS"] == MAX_UNIFORM_MATERIALS
    dt = struct_dtypes()
    # WGSL alignment: vec3 + f32 share 16 bytes; struct sizes round to 16
    assert dt["Light"].fields["spot_exponent"][1] == dt["Light"].fields["spot_direction"][1] + 12
    assert dt["Light"].itemsize % 16 == 0 and dt["Material"].itemsize % 16 == 0
    assert dt["Light"].itemsize * MAX_LIGHTS <= 65536  # fits one uniform binding


def test_256_lights(renderer):
    """Up to MAX_LIGHTS lights in one uniform array; 256 point lights match the reference."""
    rng = np.random.default_rng(1)
    lights = [{"position": [*rng.uniform(-3, 3, 2), rng.uniform(1, 3), 1],
               "diffuse": (rng.uniform(0, 1, 3) / 64).tolist(),
               "specular": (rng.uniform(0, 1, 3) / 64).tolist()} for _ in range(256)]
    scene = {"render": {"width": 48, "height": 48}, "lights": lights,
             "meshes": [{"primitive": "sphere", "subdivisions": 2,
                         "material": {"specular": [1, 1, 1], "shininess": 10}}]}
    c = compare(renderer, scene)
    assert c.max_lsb <= 1 and c.excluded_share < 0.01, c


def test_contract_scene_renders_as_written(renderer):
    """The scene JSON of the core issue is a public contract."""
    scene = json.loads(CONTRACT.read_text())
    img = renderer.render(scene)
    assert img.color.shape == (256, 256, 4)
    c = compare(renderer, scene)
    assert c.max_lsb <= 1 and c.excluded_share < 0.01, c
    # the sphere is lit red with a white highlight; the triangle is there; background clear
    sphere = img.color[100:156, 100:156]
    assert sphere[..., 0].mean() > 3 * sphere[..., 1].mean()
    assert img.color[..., :3].max() > 240
    assert img.color[0, 0, 3] == 0  # gl profile: glClearColor's default (0, 0, 0, 0)
    assert (img.color[150:180, 40:60, 0] > 0).any()


def test_mesh_file_and_normal_modes(renderer, tmp_path):
    """A mesh file through trimesh (OBJ written here), with each vertex normal mode."""
    import trimesh

    path = tmp_path / "ico.obj"
    trimesh.creation.icosphere(subdivisions=2).export(path)
    for mode in ("auto", "face_sum", "area", "angle"):
        scene = {"render": {"width": 48, "height": 48},
                 "lights": [{"position": [1, 1, 1, 0]}],
                 "meshes": [{"file": str(path), "normal_mode": mode,
                             "material": {"specular": [1, 1, 1], "shininess": 30}}]}
        c = compare(renderer, scene)
        assert c.max_lsb <= 1 and c.compared > 300, (mode, c)


@pytest.mark.parametrize("ext", ["ply", "stl", "glb"])
def test_mesh_formats(renderer, tmp_path, ext):
    import trimesh

    path = tmp_path / f"torus.{ext}"
    trimesh.creation.torus(1.0, 0.4).export(path)
    scene = {"render": {"width": 48, "height": 48}, "lights": [{"position": [1, 1, 1, 0]}],
             "meshes": [{"file": path.name, "transform": {"rotate": [60, 1, 0, 0]}}]}
    scene = Scene.parse(scene, base_dir=tmp_path)  # relative paths: from the scene's folder
    c = compare(renderer, scene)
    assert c.max_lsb <= 1 and c.compared > 300, (ext, c)


def test_file_normals_are_kept(tmp_path):
    """``auto`` keeps the normals an OBJ carries; ``face_sum`` recomputes them."""
    from wgpu_shade.assets.geometry import build
    from wgpu_shade.scene import Mesh

    path = tmp_path / "tent.obj"
    path.write_text("v -1 0 0\nv 0 0 1\nv 1 0 0\nv 0 1 0\nvn 0 0 1\n"
                    "f 1//1 3//1 4//1\nf 1//1 2//1 3//1\n")
    auto = build(Mesh(file=str(path)))
    assert np.allclose(auto.normals, [0, 0, 1])
    summed = build(Mesh(file=str(path), normal_mode="face_sum"))
    assert not np.allclose(summed.normals, [0, 0, 1])


def test_render_convenience_and_reference():
    img = render(small())
    ref = render(small(), reference=True)
    assert img.color.shape == ref.color.shape == (32, 32, 4)


def test_cli_render_default_and_reference(tmp_path):
    out = tmp_path / "default.png"
    cmd = [sys.executable, "-m", "wgpu_shade.cli", "render", "-o", str(out), "--info",
           "--width", "160", "--height", "100"]
    res = subprocess.run(cmd, capture_output=True, text=True, timeout=300)
    assert res.returncode == 0, res.stderr
    info = json.loads(res.stdout)
    assert info["variant"].startswith("phong-L4") and info["ms"]["total"] > 0
    from PIL import Image

    img = np.asarray(Image.open(out))
    assert img.shape == (100, 160, 4) and img[..., :3].std() > 10
    ref_out = tmp_path / "contract.png"
    res = subprocess.run([sys.executable, "-m", "wgpu_shade.cli", "render", str(CONTRACT),
                          "-o", str(ref_out), "--reference"], capture_output=True, text=True,
                         timeout=300)
    assert res.returncode == 0, res.stderr
    assert np.asarray(Image.open(ref_out)).shape == (256, 256, 4)


def test_cli_reports_bad_scene(tmp_path):
    bad = tmp_path / "bad.json"
    bad.write_text(json.dumps({"materials": {"m": {"shininess": -1}}}))
    res = subprocess.run([sys.executable, "-m", "wgpu_shade.cli", "render", str(bad)],
                         capture_output=True, text=True, timeout=120)
    assert res.returncode == 2
    assert "materials.m.shininess" in res.stderr and "greater than or equal to 0" in res.stderr


def test_ubershader_renders_the_same(renderer):
    """specialize = false switches every feature on (the benchmark's ubershader): same image."""
    scene = small(shading="phong")
    a = renderer.render(scene)
    scene["render"]["specialize"] = False
    b = renderer.render(scene)
    assert a.info["variant"] != b.info["variant"]
    assert np.abs(a.color.astype(int) - b.color.astype(int)).max() <= 1
