"""Outputs other tools open (issue 16): OpenEXR read back by the openexr package, eye-space
depth against the geometry, JPEG and WebP composited over the background, output paths checked
before anything renders, depth by file name, and the notebook repr."""

from __future__ import annotations

import io
import json

import numpy as np
import OpenEXR
import pytest
from PIL import Image as PILImage

from wgpu_shade import Image, render_reference
from wgpu_shade.cli import main
from wgpu_shade.encode import FormatError, composite_rgb

from .service.test_service import LIMITS, ThreadServer

# a sphere in front of a wall at z = -2, seen from z = 5: window depth crowds near 1
SCENE = {"render": {"width": 48, "height": 32, "hdr": True, "depth": True},
         "camera": {"eye": [0, 0, 5], "center": [0, 0, 0], "near": 0.1, "far": 100},
         "lights": [{"position": [1, 2, 4, 1]}],
         "materials": {"m": {"diffuse": [0.9, 0.5, 0.2], "specular": [1, 1, 1],
                             "shininess": 30}},
         "meshes": [{"primitive": "sphere", "subdivisions": 2, "material": "m"},
                    {"primitive": "plane", "size": 20, "transform": {"translate": [0, 0, -2]}}]}


@pytest.fixture(scope="module")
def image(renderer) -> Image:
    return renderer.render(SCENE)


def read_exr(path) -> dict[str, np.ndarray]:
    return {k: v.pixels for k, v in OpenEXR.File(str(path), separate_channels=True)
            .channels().items()}


def test_exr_holds_the_hdr_colour_and_eye_depth(image, tmp_path):
    half = read_exr(image.save(tmp_path / "x.exr"))
    assert sorted(half) == ["A", "B", "G", "R", "Z"]
    for i, c in enumerate("RGBA"):
        assert half[c].dtype == np.float16
        assert np.array_equal(half[c], image.hdr[..., i].astype(np.float16))
    assert half["Z"].dtype == np.float32 and np.array_equal(half["Z"], image.eye_depth)
    full = read_exr(image.save(tmp_path / "y.exr", "exr32"))
    for i, c in enumerate("RGBA"):
        assert full[c].dtype == np.float32 and np.array_equal(full[c], image.hdr[..., i])
    assert image.hdr[..., :3].max() > 0.5  # a lit picture, not black
    no_depth = Image(image.color, image.hdr, None, scene=image.scene)
    assert "Z" not in read_exr(no_depth.save(tmp_path / "z.exr"))


def test_eye_depth_is_the_distance_in_front_of_the_camera(image):
    cov = image.depth < 1
    mid = image.eye_depth[16, 24]  # near the sphere's nearest point, 5 - 1 from the eye
    assert 4.0 - 1e-4 < mid < 4.05, mid  # (an icosphere's facets lie within the sphere)
    wall = cov & (image.eye_depth > 6.5)
    assert wall.sum() > 200 and np.abs(image.eye_depth[wall] - 7.0).max() < 1e-3
    assert image.depth[cov].min() > 0.97  # what window depth offers instead: 0.97 .. 1
    assert np.isinf(image.eye_depth[~cov]).all()
    ref = render_reference({**SCENE, "render": {**SCENE["render"], "width": 24, "height": 16}})
    assert 4.0 - 1e-4 < ref.eye_depth[8, 12] < 4.05  # the reference's, by the same formula
    ortho = {**SCENE, "camera": {**SCENE["camera"], "projection": "orthographic", "height": 6}}
    o = render_reference({**ortho, "render": {**SCENE["render"], "width": 24, "height": 16}})
    assert abs(o.eye_depth[0, 0] - 7.0) < 1e-6  # the wall, linear in window depth


def test_depth_by_file_name(image, tmp_path):
    assert np.array_equal(np.load(image.save(tmp_path / "x.depth.npy")), image.depth)
    assert np.array_equal(np.load(image.save(tmp_path / "x.eye_depth.npy")), image.eye_depth)
    assert np.array_equal(np.load(image.save(tmp_path / "x.npy")), image.hdr)  # as before
    with pytest.raises(FormatError, match="needs the camera"):
        Image(image.color, depth=image.depth).save(tmp_path / "y.eye_depth.npy")


def test_jpeg_and_webp_are_rgb_over_the_background(renderer, tmp_path):
    # no blending: alpha 0.5 is written into the colour's alpha, and a preview must not keep it
    scene = {**SCENE, "render": {**SCENE["render"], "transparency": "none",
                                 "background": [0.2, 0.4, 0.6, 1]},
             "materials": {"m": {**SCENE["materials"]["m"], "alpha": 0.5}}}
    img = renderer.render(scene)
    assert (img.color[..., 3] == 128).sum() > 100
    want = composite_rgb(img)
    px = img.color[16, 24].astype(float)
    bg = np.round(255 * np.array([0.4845, 0.6654, 0.7977]))  # sRGB of the background
    assert np.abs(want[16, 24] - (px[:3] * px[3] / 255 + bg * (1 - px[3] / 255))).max() <= 1
    webp = np.asarray(PILImage.open(img.save(tmp_path / "x.webp")))
    assert webp.shape == (32, 48, 3) and np.array_equal(webp, want)  # lossless
    jpeg = np.asarray(PILImage.open(img.save(tmp_path / "x.jpg")), np.float64)
    mse = ((jpeg - want) ** 2).mean()
    assert jpeg.shape == (32, 48, 3) and 10 * np.log10(255 ** 2 / mse) > 30


def test_repr_png_is_the_colour(image):
    png = image._repr_png_()
    assert np.array_equal(np.asarray(PILImage.open(io.BytesIO(png))), image.color)
    assert repr(image).startswith("Image(48x32, hdr, depth")


def test_output_checked_before_rendering(tmp_path, capsys):
    # the scene names a mesh file that does not exist: a render would fail on that instead
    scene = tmp_path / "s.json"
    scene.write_text(json.dumps({"meshes": [{"file": "missing.obj"}], "lights": []}))
    assert main(["render", str(scene), "-o", str(tmp_path / "x.tiff")]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "'x.tiff'" in err and ".exr" in err and ".jpg" in err
    blocker = tmp_path / "file"
    blocker.write_text("")
    assert main(["render", str(scene), "-o", str(blocker / "x.png")]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "cannot make its folder" in err and "missing" not in err
    assert main(["render", str(scene), "-o", str(tmp_path / "new" / "x.png")]) == 2
    assert "missing.obj" in capsys.readouterr().err  # a good name renders (and fails there)
    assert not list(tmp_path.glob("**/x.*"))


def test_cli_exr_with_depth(renderer, tmp_path):
    scene = tmp_path / "s.json"
    scene.write_text(json.dumps({k: v for k, v in SCENE.items() if k != "render"}))
    out = tmp_path / "x.exr"
    assert main(["render", str(scene), "-o", str(out), "--depth", "--width", "48",
                 "--height", "32"]) == 0
    channels = read_exr(out)
    want = renderer.render(SCENE)
    assert np.array_equal(channels["R"], want.hdr[..., 0].astype(np.float16))
    assert np.array_equal(channels["Z"], want.eye_depth)


def test_service_exr_matches_image_save(image, tmp_path):
    scene = {**SCENE, "render": {"width": 48, "height": 32, "depth": True}}  # exr: hdr implied
    with ThreadServer(LIMITS) as s, s.client() as c:
        r = c.post("/render", json=scene, params={"format": "exr"})
        assert r.status_code == 200, r.text
        assert r.headers["content-type"] == "image/x-exr"
        (tmp_path / "reply.exr").write_bytes(r.content)
        got = read_exr(tmp_path / "reply.exr")
        want = read_exr(image.save(tmp_path / "local.exr"))
        assert sorted(got) == sorted(want) == ["A", "B", "G", "R", "Z"]  # Z: depth was asked for
        assert all(np.array_equal(got[k], want[k]) for k in want)
        r = c.post("/render", json=scene, params={"format": "jpeg"})
        assert r.status_code == 200 and r.headers["content-type"] == "image/jpeg"
