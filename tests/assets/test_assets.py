"""OBJ + MTL materials (issue 8): the file's materials reach the scene, the scene overrides them by
name, and each trimesh 5.2 trap has its own small file in tests/data/."""

from __future__ import annotations

import warnings
from pathlib import Path

import numpy as np
import pytest

from wgpu_shade import Scene
from wgpu_shade.assets.meshfiles import preprocess_obj
from wgpu_shade.assets.obj import expand_file_materials, parse_mtl

from ..conftest import compare

ROOT = Path(__file__).resolve().parents[2]
DATA = Path(__file__).resolve().parents[1] / "data"
CORNELL = ROOT / "examples" / "meshes" / "CornellBox-Glossy.obj"


def cornell(size: int = 64, **render) -> dict:
    return {"camera": {"eye": [0, 0.8, 3.3], "center": [0, 0.8, 0], "fovy": 38},
            "render": {"width": size, "height": size, **render},
            "light_model": {"ambient": [0.1, 0.1, 0.1]},
            "lights": [{"position": [0, 1.45, 0.6, 1], "quadratic_attenuation": 0.5,
                        "constant_attenuation": 0.5}],
            "meshes": [{"file": str(CORNELL)}]}


def one(name: str, **mesh) -> Scene:
    return expand_file_materials(Scene.parse({"meshes": [{"file": str(DATA / name), **mesh}]}))


def mtl_by_hand(path: Path) -> dict[str, dict[str, list[float]]]:
    """The MTL's values read independently of the package: key -> floats, comments cut."""
    out, cur = {}, None
    for line in path.read_text().splitlines():
        words = line.split("#")[0].split()
        if not words:
            continue
        if words[0] == "newmtl":
            cur = out[words[1]] = {}
        elif cur is not None:
            cur[words[0]] = [float(w) for w in words[1:]]
    return out


def test_cornell_box_has_red_left_and_green_right_walls(renderer):
    img = renderer.render(cornell(64)).color.astype(int)
    left, right = img[24:40, 1:5, :3].reshape(-1, 3), img[24:40, 59:63, :3].reshape(-1, 3)
    assert (left[:, 0] > 2 * left[:, 1]).all() and (left[:, 0] > 2 * left[:, 2]).all(), left
    assert (right[:, 1] > right[:, 0] + 20).all() and (right[:, 1] > right[:, 2] + 20).all()
    back = img[20:30, 28:36, :3].reshape(-1, 3)
    assert (np.ptp(back, axis=1) < 12).all()  # the back wall stays near-white (grey)


def test_cornell_box_mtl_values_reach_the_scene():
    scene = expand_file_materials(Scene.parse(cornell()))
    mtl = mtl_by_hand(CORNELL.with_suffix(".mtl"))
    assert len(scene.meshes) == len(mtl) == 8
    for mesh in scene.meshes:
        assert mesh.file is None and mesh.vertices is not None
        name = mesh.material
        assert name.startswith("CornellBox-Glossy/")
        v, m = mtl[name.split("/", 1)[1]], scene.materials[name]
        np.testing.assert_allclose(m.ambient[:3], v["Ka"])  # "Ka ... # Red": trimesh drops it
        np.testing.assert_allclose(m.diffuse[:3], v["Kd"])
        np.testing.assert_allclose(m.specular[:3], v["Ks"])
        np.testing.assert_allclose(m.emission[:3], v["Ke"])
        assert m.shininess == v["Ns"][0]
        assert m.opacity == v.get("d", [1.0])[0]
    assert scene.materials["CornellBox-Glossy/light"].emission[:3] == (10, 10, 10)


def test_scene_material_overrides_by_name_and_explicit_material_wins():
    s = cornell()
    s["materials"] = {"leftWall": {"diffuse": [0, 0, 1]}, "mine": {"diffuse": [1, 1, 0]}}
    scene = expand_file_materials(Scene.parse(s))
    names = [m.material for m in scene.meshes]
    assert "leftWall" in names and "CornellBox-Glossy/leftWall" not in scene.materials
    assert "CornellBox-Glossy/rightWall" in names
    s["meshes"][0]["material"] = "mine"
    scene = expand_file_materials(Scene.parse(s))
    assert {m.material for m in scene.meshes} == {"mine"} and len(scene.meshes) == 8


def test_meshes_without_file_materials_pass_through_and_work_is_cached():
    s = Scene.parse({"meshes": [{"primitive": "sphere"},
                                {"file": str(ROOT / "examples" / "meshes" / "spot.obj")}]})
    assert expand_file_materials(s) is s
    a = expand_file_materials(Scene.parse(cornell()))
    b = expand_file_materials(Scene.parse(cornell()))
    assert all(x.vertices is y.vertices for x, y in zip(a.meshes, b.meshes, strict=True))


def test_cornell_box_gpu_against_reference(renderer):
    c = compare(renderer, cornell(96, shading="phong", specular="phong"))
    assert c.max_lsb <= 1, str(c)
    assert c.excluded_share < 0.05, str(c)


def test_tr_and_d_issue_43_d_wins():
    # Material.001 has d 0.75 then Tr 0.5, Material.002 the other order: d wins in both
    scene = one("tr-and-d-issue-43.obj")
    mats = {m.material: scene.materials[m.material] for m in scene.meshes}
    assert set(mats) == {"tr-and-d-issue-43/Material.001", "tr-and-d-issue-43/Material.002"}
    assert all(m.opacity == 0.75 for m in mats.values())
    assert all(m.alpha == m.diffuse[3] == 0.75 for m in mats.values())


def test_trap_dissolve_alpha_from_d_or_one_minus_tr():
    scene = one("trap_dissolve.obj")
    alpha = {m.material: scene.materials[m.material].opacity for m in scene.meshes}
    assert alpha == {"trap_dissolve/half": 0.5, "trap_dissolve/quarter": 0.25}


def test_trap_trailing_comment_in_mtl():
    assert parse_mtl("newmtl a\nKd 1 0 0 # red\n") == {"a": {"Kd": (1.0, 0.0, 0.0)}}
    m = one("trap_comment.obj").materials["trap_comment/red"]
    assert m.diffuse[:3] == (1, 0, 0) and m.ambient[:3] == (0.1, 0, 0)
    assert m.specular[:3] == (0.5, 0.5, 0.5) and m.shininess == 20


def test_trap_tab_separated_vertices():
    assert preprocess_obj("v\t1 2\t3\n") == "v 1 2 3\n"
    (mesh,) = one("trap_tab.obj").meshes
    assert len(mesh.vertices) == 4 and len(mesh.faces) == 2


def test_trap_negative_face_indices():
    text = "v 0 0 0\nv 1 0 0\nv 0 1 0\nvt 0 0\nvn 0 0 1\nvn 0 0 1\nf -3/-1 -2 -1//-2\n"
    assert preprocess_obj(text).splitlines()[-1] == "f 1/1 2 3//1"
    (mesh,) = one("trap_negative.obj").meshes
    v = np.asarray(mesh.vertices)[np.asarray(mesh.faces)]
    np.testing.assert_array_equal(v[0], [[0, 0, 0], [1, 0, 0], [0, 1, 0]])
    np.testing.assert_array_equal(v[1], [[5, 0, 0], [6, 0, 0], [5, 1, 0]])


def test_illum_models():
    with pytest.warns(UserWarning, match="illum 5"):
        scene = one("illum.obj")
    m = {k.split("/")[1]: v for k, v in scene.materials.items()}
    assert m["c0"].emission[:3] == (0.5, 0.25, 0.125)  # constant colour: Kd, no lighting
    assert m["c0"].diffuse[:3] == m["c0"].ambient[:3] == m["c0"].specular[:3] == (0, 0, 0)
    assert m["c1"].specular[:3] == (0, 0, 0) and m["c1"].diffuse[:3] == (0.5, 0.5, 0.5)
    assert m["c2"].specular[:3] == (1, 1, 1) and m["c2"].shininess == 0  # Ns -5 clamped
    assert m["c5"].specular[:3] == (1, 1, 1)  # mapped to illum 2
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        one("illum.obj")  # cached: the warning came once, with the file's first load


def test_mtllib_outside_the_obj_directory_is_not_read(tmp_path):
    (tmp_path / "outside.mtl").write_text("newmtl red\nKd 1 0 0\n")
    (tmp_path / "d").mkdir()
    obj = tmp_path / "d" / "x.obj"
    obj.write_text(f"mtllib ../outside.mtl\nmtllib {tmp_path}/outside.mtl\n"
                   "v 0 0 0\nv 1 0 0\nv 0 1 0\nusemtl red\nf 1 2 3\n")
    s = Scene.parse({"meshes": [{"file": str(obj)}]})
    assert expand_file_materials(s) is s


def test_obj_traps_fixed_without_materials_too(tmp_path):
    """An OBJ with no MTL goes through the same pre-processing: tab-separated vertices and
    negative (relative) face indices load right."""
    from wgpu_shade.assets.geometry import build
    from wgpu_shade.scene import Mesh

    path = tmp_path / "plain.obj"
    path.write_text("v\t0 0 0\nv\t1 0 0\nv\t0 1 0\nv 1 1 0\nf -4 -3 -2\nf -3 -1 -2\n")
    md = build(Mesh(file=str(path)))
    triangles = md.positions[md.faces].tolist()  # (vertex order may change: corners welded)
    assert len(md.positions) == 4
    assert triangles == [[[0, 0, 0], [1, 0, 0], [0, 1, 0]], [[1, 0, 0], [1, 1, 0], [0, 1, 0]]]
