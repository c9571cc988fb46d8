"""glTF / GLB meshes and materials (issue 8): Khronos' AlphaBlendModeTest.glb shows BLEND blended,
MASK cut at its cutoff and OPAQUE opaque, on lavapipe and in the reference; the metallic-roughness
mapping; doubleSided."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest
import trimesh

from wgpu_shade import Scene, SceneError
from wgpu_shade.assets import expand_file_materials
from wgpu_shade.assets.gltf import phong_material
from wgpu_shade.colorimetry import srgb_decode
from wgpu_shade.reference import render_reference
from wgpu_shade.scene import transforms

from ..conftest import compare

GLB = Path(__file__).resolve().parents[2] / "examples" / "meshes" / "AlphaBlendModeTest.glb"
BG = (0.05, 0.25, 0.9)  # a blue the file's textures do not have
# plate node x translations and alpha modes (the file's nodes Test*)
PLATES = {"opaque": -3.0, "blend": -1.5, "cutoff_25": 0.0, "cutoff_default": 1.5,
          "cutoff_75": 3.0}
W, H = 416, 160


def plates(shading: str = "phong", **render) -> dict:
    """The plates from the front.  The backdrop's material ("MatBed", overridden by name) is
    made pure emission of the background colour, so behind the plates is one known colour."""
    return {"render": {"width": W, "height": H, "shading": shading, "background": BG, **render},
            "camera": {"eye": [0, 1.0, 8], "center": [0, 1.0, 0], "fovy": 20},
            "lights": [{"position": [0.2, 0.4, 1, 0]}],
            "light_model": {"ambient": [0.3, 0.3, 0.3]},
            "materials": {"MatBed": {"ambient": [0, 0, 0], "diffuse": [0, 0, 0],
                                     "emission": BG}},
            "meshes": [{"file": str(GLB)}]}


def plate_alpha(v: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """The lowest and highest texture alpha within ±12 texels of texture coordinate
    (0.4, v), the plate's centre line, read from the image directly (trimesh's v has its
    origin at the bottom): a pixel there sees nothing outside that range."""
    loaded = trimesh.load(str(GLB), process=False)
    img = loaded.geometry["TestBlendMesh"].visual.material.baseColorTexture.convert("RGBA")
    a = np.asarray(img)[..., 3] / 255.0
    rows = np.clip(((1 - v) * a.shape[0]).astype(int), 12, a.shape[0] - 13)
    c = int(0.4 * a.shape[1])
    win = np.stack([a[r - 12:r + 13, c - 12:c + 13] for r in rows])
    return win.min((1, 2)), win.max((1, 2))


def centre_column(x: float):
    """(pixel rows, pixel cols, texture alpha) along a plate's vertical centre line; alpha
    is NaN where the texture's alpha is not nearly constant around the point."""
    scene = Scene.parse(plates())
    view = transforms.view_matrix(scene.camera)
    proj = transforms.projection_matrix(scene.camera, W / H)
    y = np.linspace(0.12, 1.95, 400)  # plate-local y (vertices span 0.1 .. 1.97)
    pts = np.stack([np.full_like(y, x), y, np.zeros_like(y), np.ones_like(y)], 1)
    clip = pts @ (proj @ view).T
    ndc = clip[:, :2] / clip[:, 3:]
    cols = np.floor((ndc[:, 0] + 1) / 2 * W).astype(int)
    rows = np.floor((1 - ndc[:, 1]) / 2 * H).astype(int)
    v = 0.015 + (y - 0.1) / (1.97 - 0.1) * (0.95 - 0.015)  # the plate's linear uv map
    lo, hi = plate_alpha(v)
    return rows, cols, np.where(hi - lo < 0.1, (lo + hi) / 2, np.nan)


def linear(rgb8: np.ndarray) -> np.ndarray:
    return srgb_decode(rgb8[..., :3] / 255.0)


BG2 = (0.9, 0.1, 0.05)  # a second background: what changes with it is what shows through


@pytest.fixture(scope="module")
def images(renderer):
    """The plates over two backgrounds: C_i = a·plate + (1 − a)·B_i, so (C_1 − C_2) /
    (B_1 − B_2) = 1 − a measures the coverage a pixel shows, whatever the plate's colour."""
    out = []
    for bg in (BG, BG2):
        s = plates(background=bg)
        s["materials"]["MatBed"]["emission"] = bg
        out.append(linear(renderer.render(s).color))
    return out


def shown_alpha(images, rows, cols) -> np.ndarray:
    c1, c2 = images[0][rows, cols], images[1][rows, cols]
    return 1 - (c1[:, 2] - c2[:, 2]) / (BG[2] - BG2[2])  # blue: the largest difference


def test_file_parts_and_materials():
    scene = expand_file_materials(Scene.parse(plates()))
    assert len(scene.meshes) == 9 and all(m.file is None for m in scene.meshes)
    assert scene.meshes[-1].material == "MatBed"  # the scene's material overrides by name
    mats = [scene.materials[m.material] for m in scene.meshes[:-1]]
    modes = sorted((m.alpha_mode, m.alpha_cutoff) for m in mats)
    assert ("mask", 0.25) in modes and ("mask", 0.5) in modes and ("mask", 0.75) in modes
    assert sum(mode == "blend" for mode, _ in modes) == 2  # the plate and a decal
    assert all(m.diffuse_texture and "#" in m.diffuse_texture for m in mats)
    bed = scene.meshes[-1]
    assert bed.cull == "back" and bed.two_side is False  # doubleSided false
    assert sum(m.cull == "none" and m.two_side for m in scene.meshes) == 8


@pytest.mark.parametrize("cutoff,name", [(0.25, "cutoff_25"), (0.5, "cutoff_default"),
                                         (0.75, "cutoff_75")])
def test_mask_cut_at_its_cutoff(images, cutoff, name):
    rows, cols, alpha = centre_column(PLATES[name])
    shown = shown_alpha(images, rows, cols)
    above, below = alpha > cutoff + 0.04, alpha < cutoff - 0.04
    assert above.sum() > 40 and below.sum() > 40
    # kept: drawn opaque (the background does not show at all); under the cutoff: discarded
    assert np.abs(shown[above] - 1).max() < 0.01
    assert np.abs(shown[below]).max() < 0.01
    assert np.abs(images[0][rows[below], cols[below]] - BG).max() < 0.01


def test_blend_blended_and_opaque_opaque(images):
    rows, cols, alpha = centre_column(PLATES["opaque"])
    shown = shown_alpha(images, rows, cols)
    ok = np.isfinite(alpha)
    assert (alpha[ok] < 0.02).sum() > 20  # OPAQUE ignores alpha, even where it is 0
    assert np.abs(shown[ok] - 1).max() < 0.01
    rows, cols, alpha = centre_column(PLATES["blend"])
    shown = shown_alpha(images, rows, cols)
    ok = np.isfinite(alpha)
    assert (ok & (alpha > 0.2) & (alpha < 0.8)).sum() > 100
    # BLEND: C = a·plate + (1 − a)·background, with a the texture's alpha
    assert np.abs(shown[ok] - alpha[ok]).max() < 0.05


# Measured on lavapipe (Mesa 22.3): max 6 LSB phong, 5 gouraud and flat (0.5 px from edges),
# 99.9 % of pixels within 4.  Left out besides: pixels where a mask test came within 0.02 of
# its cutoff (one pixel of the view from above differs by 144 LSB there: plate or backdrop).
@pytest.mark.parametrize("shading,edge,tol", [("phong", 0, 6), ("gouraud", 0, 6),
                                              ("flat", 0.5, 6)])
def test_alpha_blend_mode_test_against_reference(renderer, shading, edge, tol):
    scene = plates(shading)
    c = compare(renderer, scene, edge_px=edge, mask_margin=0.02)
    assert c.max_lsb <= tol and c.excluded_share < (0.1 if edge else 0.05), str(c)
    del scene["materials"]  # the backdrop textured, seen from above: minified, mipmapped
    scene["camera"] = {"eye": [0, 4, 6], "center": [0, 0.8, 0], "fovy": 40}
    c = compare(renderer, scene, edge_px=edge, mask_margin=0.02)
    assert c.max_lsb <= tol and c.excluded_share < (0.1 if edge else 0.05), str(c)


class _PBR:
    def __init__(self, **kw):
        self.baseColorFactor = self.metallicFactor = self.roughnessFactor = None
        self.alphaCutoff = self.emissiveFactor = self.alphaMode = None
        self.metallicRoughnessTexture = None
        self.doubleSided = False
        self.__dict__.update(kw)


@pytest.mark.parametrize("metallic,rough", [(0, 1), (1, 0.5), (0.25, 0.3), (0.5, 0.05)])
def test_metallic_roughness_mapping(metallic, rough):
    base = np.array([0.8, 0.4, 0.2, 0.6])
    m = phong_material(_PBR(baseColorFactor=base, metallicFactor=metallic,
                            roughnessFactor=rough, emissiveFactor=[0.1, 0.2, 0.3]), None)
    np.testing.assert_allclose(m.diffuse, [*(base[:3] * (1 - metallic)), 0.6])
    np.testing.assert_allclose(m.ambient[:3], m.diffuse[:3])
    np.testing.assert_allclose(m.specular[:3], 0.04 + (base[:3] - 0.04) * metallic)
    a = rough**2
    assert m.shininess == pytest.approx(min(max(2 / a**2 - 2, 0), 128))
    assert m.emission[:3] == (0.1, 0.2, 0.3) and m.alpha == 0.6 and m.alpha_mode == "opaque"
    assert m.opacity == 1  # OPAQUE ignores alpha
    assert math.isfinite(m.shininess)


def test_gltf_defaults_and_double_sided(renderer, tmp_path):
    """A material-less GLB: glTF's default (metallic 1, roughness 1, single-sided): its back
    faces culled; a scene mesh's own cull / two_side override the file's."""
    path = tmp_path / "box.glb"
    path.write_bytes(trimesh.creation.box().export(file_type="glb"))
    scene = expand_file_materials(Scene.parse({"meshes": [{"file": str(path)}]}))
    (mesh,) = scene.meshes
    assert mesh.cull == "back" and mesh.two_side is False
    mat = scene.materials[mesh.material]
    assert mat.diffuse[:3] == (0, 0, 0) and mat.specular[:3] == (1, 1, 1) and mat.shininess == 0
    over = expand_file_materials(Scene.parse({"meshes": [{"file": str(path), "cull": "front"}]}))
    assert over.meshes[0].cull == "front"
    inside = {"camera": {"eye": [0, 0, 0.2], "center": [0, 0, -1], "near": 0.01},
              "render": {"width": 16, "height": 16, "background": [0, 0, 1]},
              "meshes": [{"file": str(path)}]}
    img = renderer.render(inside).color  # from inside the box every face is a back face
    assert (img[..., 2] == 255).all() and (img[..., :2] == 0).all()
    ref = render_reference(inside).color
    assert np.array_equal(img, ref)


def test_bad_gltf_is_a_scene_error(tmp_path):
    bad = tmp_path / "bad.glb"
    bad.write_bytes(b"glTF not really")
    with pytest.raises(SceneError, match="bad.glb"):
        expand_file_materials(Scene.parse({"meshes": [{"file": str(bad)}]}))


# measured: 0 LSB for peel:4, sorted and sorted + MSAA 4, 1 LSB for weighted (one layer: its
# weighted average is the fragment itself, up to the fp16 accumulation)
@pytest.mark.parametrize("mode,msaa,tol", [("peel:4", 1, 1), ("sorted", 1, 1), ("sorted", 4, 1),
                                           ("weighted", 1, 2)])
def test_textured_blend_in_every_transparency_mode(renderer, mode, msaa, tol):
    """The BLEND plate through the other transparency modes (one layer, no overlap) agrees with
    exact on the plate's centre line."""
    exact = renderer.render(plates()).color.astype(int)
    got = renderer.render(plates(transparency=mode, msaa=msaa)).color.astype(int)
    rows, cols, alpha = centre_column(PLATES["blend"])
    ok = np.isfinite(alpha) & (alpha > 0.1)
    assert np.abs(got[rows[ok], cols[ok]] - exact[rows[ok], cols[ok]]).max() <= tol
    if msaa == 1:
        ref = render_reference(plates(transparency=mode)).color.astype(int)
        if mode != "weighted":
            assert np.abs(ref[rows[ok], cols[ok]] - got[rows[ok], cols[ok]]).max() <= 4


@pytest.mark.parametrize("precision", ["f16", "f64"])
def test_textured_precisions(renderer, precision):
    if f"shader-{precision}" not in renderer.features:
        pytest.fail(f"lavapipe lacks shader-{precision}")  # the platform has both
    c = compare(renderer, plates(precision=precision), mask_margin=0.02)
    assert c.max_lsb <= 6, str(c)  # measured 6 for both, as f32


def test_relative_base_dir(renderer, monkeypatch):
    """A scene whose base_dir is relative (a CLI run from elsewhere) finds the GLB's embedded
    textures: the expanded texture references are absolute, so base_dir is joined once."""
    root = GLB.parent.parent.parent
    monkeypatch.chdir(root)
    scene = {"camera": {"eye": [0, 1, 9], "center": [0, 1, 0]},
             "render": {"width": 48, "height": 32},
             "lights": [{"position": [0, 1, 1, 0]}],
             "meshes": [{"file": "../meshes/AlphaBlendModeTest.glb"}]}
    a = renderer.render(Scene.parse(scene, base_dir="examples/gallery")).color
    b = renderer.render(Scene.parse(scene, base_dir=str(root / "examples" / "gallery"))).color
    assert np.array_equal(a, b) and a[..., :3].max() > 100
