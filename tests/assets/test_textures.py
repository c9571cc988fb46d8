"""Diffuse textures (issue 8): sRGB-decoded, mipmapped, trilinear; they modulate k_a and k_d in
every shading mode, and the reference samples the same levels the same way."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
import trimesh
from PIL import Image as PILImage

from wgpu_shade import Scene, SceneError
from wgpu_shade.assets import expand_file_materials
from wgpu_shade.assets.textures import mip_chain
from wgpu_shade.colorimetry import srgb_decode
from wgpu_shade.reference import render_reference

from ..conftest import compare

DATA = Path(__file__).resolve().parents[1] / "data"
CHECKER = str(DATA / "checker.png")
LIGHTS = [{"position": [0.5, 1, 2, 0], "specular": [1, 1, 1]},
          {"position": [-2, 0.5, 2, 1], "diffuse": [0.4, 0.4, 0.5], "quadratic_attenuation": 0.1}]
TEXTURED = {"diffuse": [1, 1, 1], "ambient": [0.6, 0.6, 0.6], "specular": [0.4, 0.4, 0.4],
            "shininess": 24, "diffuse_texture": CHECKER}


def quad_scene(shading: str = "phong", size: int = 96, **material) -> dict:
    """An inline quad with texture coordinates 0..4 (repeat), seen at a grazing angle, so the
    LOD runs from magnification near the camera to several levels of minification far off."""
    return {"render": {"width": size, "height": size, "shading": shading},
            "camera": {"eye": [0, -4.5, 1.2], "center": [0, 0, 0], "fovy": 50},
            "lights": LIGHTS, "materials": {"t": {**TEXTURED, **material}},
            "meshes": [{"vertices": [[-2, -2, 0], [2, -2, 0], [2, 2, 0], [-2, 2, 0]],
                        "faces": [[0, 1, 2], [0, 2, 3]],
                        "uvs": [[0, 0], [4, 0], [4, 4], [0, 4]], "material": "t"}]}


def sphere_scene(shading: str = "phong", size: int = 96, **material) -> dict:
    """A textured icosphere (its longitude / latitude coordinates); for flat shading fewer,
    larger faces, so enough pixels lie away from the per-face colour jumps."""
    return {"render": {"width": size, "height": size, "shading": shading},
            "camera": {"eye": [0, 0.5, 3.2]}, "lights": LIGHTS,
            "materials": {"t": {**TEXTURED, **material}},
            "meshes": [{"primitive": "sphere", "subdivisions": 2 if shading == "flat" else 4,
                        "material": "t",
                        "transform": {"rotate": [35, 0.3, 1, 0]}}]}


def _png(path: Path, rgba) -> str:
    PILImage.fromarray(np.asarray(rgba, np.uint8)).save(path)
    return str(path)


# Measured on lavapipe (Mesa 22.3, 96×96): max 4 LSB on the quad (0.1–0.2 % of its pixels
# above 3), 2 on the sphere, in all three modes (flat: 0.5 px from edges, where the per-face
# colour jumps).  With the LOD from exact derivatives instead of the GPU's 2×2-quad
# differences: 7–8 LSB on the quad (3–4 % above 3), 22 on the sphere
# (test_lod_from_quads_like_the_gpu).
@pytest.mark.parametrize("make", [quad_scene, sphere_scene], ids=["quad", "sphere"])
@pytest.mark.parametrize("shading,edge", [("phong", 0), ("gouraud", 0), ("flat", 0.5)])
def test_textured_against_reference(renderer, make, shading, edge):
    c = compare(renderer, make(shading), edge_px=edge)
    assert c.max_lsb <= 4 and c.excluded_share < (0.4 if shading == "flat" else 0.06), str(c)
    assert c.compared > 2000


def test_lod_from_quads_like_the_gpu(renderer):
    """lavapipe takes texture derivatives as differences across 2×2 pixel quads; the reference
    does the same.  Exact derivatives pick visibly different mip levels on the grazing quad."""
    scene = Scene.parse(quad_scene())
    scene = scene.model_copy(update={"render": scene.render.model_copy(update={"depth": True})})
    gpu = renderer.render(scene).color.astype(int)
    quad, exact = render_reference(scene), render_reference(scene, lod="analytic")
    mask = quad.info["mesh_id"] >= 0
    d_quad = np.abs(gpu - quad.color).max(-1)[mask]
    d_exact = np.abs(gpu - exact.color).max(-1)[mask]
    assert d_quad.max() <= 4 < d_exact.max()
    assert (d_exact > 3).sum() > 20


@pytest.mark.parametrize("shading", ["flat", "gouraud", "phong"])
def test_white_texture_changes_nothing(renderer, tmp_path, shading):
    """c + (texel − 1)·modulated with a white texel is c: bit-identical to no texture."""
    white = _png(tmp_path / "white.png", np.full((4, 4, 3), 255))
    plain = sphere_scene(shading, diffuse_texture=None)
    textured = sphere_scene(shading, diffuse_texture=white)
    assert np.array_equal(renderer.render(plain).color, renderer.render(textured).color)


@pytest.mark.parametrize("shading", ["flat", "gouraud", "phong"])
def test_texture_scales_ka_and_kd_only(renderer, tmp_path, shading):
    """A black texture leaves exactly emission and specular: as k_a = k_d = 0 untextured."""
    black = _png(tmp_path / "black.png", np.zeros((2, 2, 3)))
    textured = sphere_scene(shading, diffuse_texture=black, emission=[0.1, 0.05, 0])
    plain = sphere_scene(shading, diffuse_texture=None, emission=[0.1, 0.05, 0],
                         ambient=[0, 0, 0], diffuse=[0, 0, 0])
    for draw in (renderer.render, render_reference):
        a, b = draw(textured).color.astype(int), draw(plain).color.astype(int)
        assert np.abs(a - b).max() <= 1
        assert (a[..., :3] > 0).any()  # the specular highlight and the emission remain


def test_texture_orientation(renderer):
    """(u, v) = (0, 0) is the image's lower-left corner: the plane seen from +z shows the
    image upright, its blue marker at the top left."""
    scene = {"render": {"width": 64, "height": 64}, "camera": {"eye": [0, 0, 2.414]},
             "light_model": {"ambient": [1, 1, 1]},
             "materials": {"t": {"ambient": [1, 1, 1], "diffuse": [0, 0, 0],
                                 "diffuse_texture": CHECKER}},
             "meshes": [{"primitive": "plane", "material": "t"}]}
    img = renderer.render(scene).color.astype(int)
    def marker(c):
        return (c[..., 2] > 150) & (c[..., 0] < 90) & (c[..., 1] < 90)

    assert marker(img[1:7, 1:7]).all()  # the plane fills the view
    for corner in (img[1:7, 57:63], img[57:63, 1:7], img[57:63, 57:63]):
        assert not marker(corner).any()


def test_mip_chain_is_linear_light_box_filtered():
    img = np.zeros((4, 2, 4), np.uint8)
    img[..., 3] = 255
    img[::2, :, :3] = 255  # alternate white and black rows
    levels = mip_chain(img)
    assert [lv.shape[:2] for lv in levels] == [(4, 2), (2, 1), (1, 1)]
    # the mean of white and black in linear light is 0.5, sRGB-encoded 188, not 128
    assert (levels[1][..., :3] == 188).all() and (levels[2][..., :3] == 188).all()
    assert srgb_decode(np.array(188 / 255)) == pytest.approx(0.5, abs=0.003)


def test_alpha_modes_without_texture(renderer):
    """mask compares the material's alpha with the cutoff; opaque ignores it."""
    def scene(**m):
        return {"render": {"width": 32, "height": 32, "background": [0, 0, 1]},
                "materials": {"m": {"diffuse": [1, 0, 0, 0.3], **m}},
                "lights": [{}], "meshes": [{"primitive": "sphere", "material": "m"}]}
    for s, covered in ((scene(alpha_mode="mask"), False),
                       (scene(alpha_mode="mask", alpha_cutoff=0.25), True),
                       (scene(alpha_mode="opaque"), True)):
        for img in (renderer.render(s).color, render_reference(s).color):
            centre = img[16, 16]
            assert (centre[0] > 150 and centre[2] < 100) == covered, (s, centre)
            assert covered or (centre[:3] == (0, 0, 255)).all()


OBJ = "".join(f"v {x} {y} 0\nvt {u} {v}\n" for x, y, u, v in
              ((-1, -1, 0, 0), (1, -1, 1, 0), (1, 1, 1, 1), (-1, 1, 0, 1)))
OBJ = "mtllib quad.mtl\nusemtl tex\n" + OBJ + "vn 0 0 1\nf 1/1/1 2/2/1 3/3/1\nf 1/1/1 3/3/1 4/4/1\n"


def _obj(tmp_path: Path, mtl: str) -> str:
    (tmp_path / "quad.obj").write_text(OBJ)
    (tmp_path / "quad.mtl").write_text(mtl)
    return str(tmp_path / "quad.obj")


@pytest.mark.parametrize("shading", ["gouraud", "phong"])
def test_mtl_map_kd_and_map_d(renderer, tmp_path, shading):
    for name in ("checker.png", "ramp.png"):
        (tmp_path / name).write_bytes((DATA / name).read_bytes())
    obj = _obj(tmp_path, "newmtl tex\nKa 0.2 0.2 0.2\nKd 1 1 1\nmap_Kd -s 1 1 1 checker.png\n"
                         "map_d ramp.png  # alpha 0 on the left, 1 on the right\n")
    scene = {"render": {"width": 64, "height": 64, "shading": shading,
                        "background": [0, 0, 1]},
             "camera": {"eye": [0, 0, 2.414]}, "lights": [{}], "meshes": [{"file": obj}]}
    mat = next(iter(expand_file_materials(Scene.parse(scene)).materials.values()))
    assert mat.diffuse_texture == str(tmp_path / "checker.png")
    assert mat.alpha_texture == str(tmp_path / "ramp.png")
    c = compare(renderer, scene)
    assert c.max_lsb <= 3, str(c)
    img = renderer.render(scene).color.astype(int)
    # alpha 0 on the left: the blue background; 1 on the right: the checker
    assert (img[28:36, 0, 2] > 240).all() and (img[28:36, 0, :2] < 30).all()
    assert (img[28:36, 60:64, 2] < 120).any() and (img[28:36, 60:64, 0] > 200).any()


def test_mtl_texture_must_stay_beside_the_obj(tmp_path):
    sub = tmp_path / "sub"
    sub.mkdir()
    (tmp_path / "x.png").write_bytes((DATA / "checker.png").read_bytes())
    obj = _obj(sub, "newmtl tex\nKd 1 1 1\nmap_Kd ../x.png\n")
    with pytest.raises(SceneError, match="map_Kd '../x.png' leaves the OBJ file's folder"):
        expand_file_materials(Scene.parse({"meshes": [{"file": obj}]}))


def test_texture_errors(renderer, tmp_path):
    def render(scene):
        return renderer.render(scene)

    # the error points where the texture is named: the materials entry, or the inline material
    with pytest.raises(SceneError, match=r"materials\.t\.diffuse_texture: texture file "
                                         r"not found: nothere\.png"):
        render(quad_scene(diffuse_texture="nothere.png"))
    inline = quad_scene(diffuse_texture="nothere.png")
    inline["meshes"][0]["material"] = inline["materials"].pop("t")
    for r in (render, render_reference):
        with pytest.raises(SceneError, match=r"meshes\.0\.material\.diffuse_texture: texture "
                                             r"file not found"):
            r(inline)
    bad = tmp_path / "bad.png"
    bad.write_bytes(b"not an image")
    with pytest.raises(SceneError, match="cannot read texture"):
        render(quad_scene(diffuse_texture=str(bad)))
    with pytest.raises(SceneError, match="cannot read texture"):
        render_reference(quad_scene(diffuse_texture=str(bad)))
    wide = tmp_path / "wide.png"  # tiny file, too wide: refused from the header, not decoded
    PILImage.new("L", (9000, 1)).save(wide)
    with pytest.raises(SceneError, match=r"diffuse_texture: texture is 9000x1 \(allowed "
                                         r"1\.\.8192 a side\)"):
        render(quad_scene(diffuse_texture=str(wide)))
    stl = tmp_path / "ball.stl"
    stl.write_bytes(trimesh.creation.icosphere(1).export(file_type="stl"))
    no_uv = {"materials": {"t": TEXTURED}, "meshes": [{"file": str(stl), "material": "t"}]}
    with pytest.raises(SceneError, match="no texture coordinates"):
        render(no_uv)
    two = {"materials": {"t": TEXTURED, "u": {"diffuse_texture": str(bad)}},
           "meshes": [{"primitive": "sphere", "material": "t", "back_material": "u"}]}
    with pytest.raises(SceneError, match=r"meshes\.0\.back_material"):
        render(two)
    for field, value, allowed in (("alpha_cutoff", 1.5, "less than or equal to 1"),
                                  ("alpha_mode", "clip", "'blend', 'mask' or 'opaque'"),
                                  ("diffuse_texture", "", "at least 1 character")):
        with pytest.raises(SceneError, match=rf"materials\.t\.{field}: .*{allowed}"):
            Scene.parse({"materials": {"t": {field: value}}})
    with pytest.raises(SceneError, match=r"meshes\.0: .*uvs has 2 entries"):
        Scene.parse({"meshes": [{"vertices": [[0, 0, 0], [1, 0, 0], [0, 1, 0]],
                                 "faces": [[0, 1, 2]], "uvs": [[0, 0], [1, 0]]}]})


def test_high_contrast_texture_against_reference(renderer):
    """The gallery's checker has 2-texel dark grid lines on bright cells: there lavapipe's
    filtering arithmetic (not modelled) shows, measured max 9 LSB on a cube (2 % of pixels over
    2 LSB; the README's accuracy section says what was ruled out)."""
    checker = str(Path(__file__).resolve().parents[2] / "examples" / "meshes" / "checker.png")
    scene = {"render": {"width": 128, "height": 128}, "camera": {"eye": [2, 1.6, 2.4]},
             "lights": [{"position": [1, 2, 3, 0]}],
             "materials": {"t": {"ambient": [1, 1, 1], "diffuse": [1, 1, 1],
                                 "diffuse_texture": checker}},
             "meshes": [{"primitive": "cube", "material": "t"}]}
    c = compare(renderer, scene)
    assert c.max_lsb <= 9 and (c.diff > 2).sum() < 0.03 * c.compared, str(c)


def test_a_back_material_of_another_texture_names_the_mesh():
    """One texture a mesh: a back material whose texture is not the front's is an error at
    that mesh (each material pair is checked once, whatever the meshes sharing it)."""
    from wgpu_shade.assets import prepare

    scene = {"materials": {"a": {"diffuse_texture": "x.png"}, "b": {}},
             "meshes": [{"primitive": "cube", "material": "b"},
                        {"primitive": "cube", "material": "a", "back_material": "b"}]}
    with pytest.raises(SceneError, match=r"meshes\.1\.back_material: its texture must be"):
        prepare(scene)
