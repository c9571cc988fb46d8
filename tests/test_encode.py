"""One encoder (wgpu_shade/encode.py) behind Image.save, `wgpu-shade render -o` and the service:
every format round-trips through each of them, and a bad name is a clear error."""

from __future__ import annotations

import io
from pathlib import Path

import numpy as np
import png as pypng
import pytest
from PIL import Image as PILImage

from wgpu_shade import Image, Scene
from wgpu_shade.cli import default_scene, main
from wgpu_shade.encode import (
    FORMATS,
    FormatError,
    composite_rgb,
    encode,
    format_for,
    needs,
    to_16bit,
)

from .service.test_service import LIMITS, SMALL, ThreadServer

SCENE = {**SMALL, "render": {**SMALL["render"], "width": 24, "height": 16, "hdr": True,
                             "depth": True}}


def decode(data: bytes, fmt: str) -> np.ndarray:
    """A file's samples, read by other libraries than the one that wrote it where possible."""
    if fmt in ("png", "jpeg", "webp"):
        return np.asarray(PILImage.open(io.BytesIO(data)))
    if fmt in ("exr", "exr32"):  # the colour channels (tests/test_outputs.py reads Z)
        from wgpu_shade.client import decode as decode_reply

        return decode_reply(data, fmt)["hdr"].astype({"exr": np.float16}.get(fmt, np.float32))
    if fmt == "png16":
        w, h, rows, meta = pypng.Reader(bytes=data).asDirect()
        assert meta["bitdepth"] == 16 and meta["alpha"] and not meta["greyscale"]
        return np.vstack([np.asarray(r, np.uint16) for r in rows]).reshape(h, w, 4)
    return np.load(io.BytesIO(data), allow_pickle=False)


def expected(img: Image, fmt: str, output: str = "srgb") -> np.ndarray:
    if fmt in ("jpeg", "webp"):  # JPEG is lossy: tests/test_outputs.py compares it by PSNR
        return composite_rgb(img, output) if fmt == "webp" else None
    return {"png": img.color, "png16": to_16bit(img.hdr, output) if img.hdr is not None else None,
            "hdr": img.hdr, "depth": img.depth, "rgba8": img.color, "eye_depth": img.eye_depth,
            "exr": None if img.hdr is None else img.hdr.astype(np.float16),
            "exr32": img.hdr}[fmt]


def same(got: np.ndarray, want: np.ndarray | None, fmt: str) -> bool:
    if fmt == "jpeg":
        return got.ndim == 3 and got.shape[2] == 3
    return got.dtype == want.dtype and np.array_equal(got, want)


@pytest.fixture(scope="module")
def image(renderer) -> Image:
    return renderer.render(SCENE)


@pytest.mark.parametrize("fmt", list(FORMATS))
def test_image_save_round_trips_every_format(image, tmp_path, fmt):
    path = image.save(tmp_path / f"x{FORMATS[fmt].suffix}", fmt)
    got, want = decode(path.read_bytes(), fmt), expected(image, fmt)
    assert same(got, want, fmt)


def test_png16_is_the_16bit_float_colour_and_rounds_to_the_8bit(renderer):
    for output in ("srgb", "linear"):
        img = renderer.render({**SCENE, "render": {**SCENE["render"], "output": output}})
        got = decode(encode(img, "png16", output), "png16")
        assert np.array_equal(got, to_16bit(img.hdr, output))
        assert np.abs(np.round(got / 257.0) - img.color).max() <= 1
        PILImage.open(io.BytesIO(encode(img, "png16", output))).load()  # Pillow reads it too


def test_suffix_picks_the_format(image, tmp_path):
    assert format_for("a.png") == "png" and format_for("A.PNG") == "png"
    assert format_for("a.npy") == "hdr" and format_for("a.npy", has_hdr=False) == "rgba8"
    image.save(tmp_path / "a.png")
    assert np.array_equal(np.asarray(PILImage.open(tmp_path / "a.png")), image.color)
    image.save(tmp_path / "a.npy")
    assert np.array_equal(np.load(tmp_path / "a.npy"), image.hdr)
    Image(image.color).save(tmp_path / "b.npy")  # no float colour: the 8-bit one, as before
    b = np.load(tmp_path / "b.npy")
    assert b.dtype == np.uint8 and np.array_equal(b, image.color)


@pytest.mark.parametrize("name, fmt, says", [
    ("x.tiff", None, "png (.png)"), ("x", None, "hdr (.npy)"), ("x.png", "tiff", "unknown format"),
    ("x.png", "hdr", "format hdr writes .npy files"), ("x.npy", "png16", "writes .png files")])
def test_bad_names_are_clear_errors(image, tmp_path, name, fmt, says):
    with pytest.raises(FormatError) as e:
        image.save(tmp_path / name, fmt)
    assert says in str(e.value)
    assert not (tmp_path / name).exists()


def test_missing_data_is_a_clear_error(tmp_path):
    img = Image(np.zeros((2, 3, 4), np.uint8))
    for fmt, field in (("png16", "render.hdr"), ("hdr", "render.hdr"), ("depth", "render.depth")):
        with pytest.raises(FormatError, match=field):
            img.save(tmp_path / f"x{FORMATS[fmt].suffix}", fmt)
    assert not list(tmp_path.iterdir())


# -- the command line ---------------------------------------------------------------------------

@pytest.mark.parametrize("fmt", list(FORMATS))
def test_cli_writes_every_format(renderer, tmp_path, fmt):
    out = tmp_path / "new" / "folder" / f"img{FORMATS[fmt].suffix}"  # made by the CLI
    assert main(["render", "-o", str(out), "--format", fmt, "--width", "40",
                 "--height", "30"]) == 0
    s = default_scene()
    want = renderer.render(s.model_copy(update={"render": s.render.model_copy(update={
        "width": 40, "height": 30, "hdr": "hdr" in needs(fmt), "depth": "depth" in needs(fmt)})}))
    got = decode(out.read_bytes(), fmt)
    assert same(got, expected(want, fmt, s.output), fmt)


def test_cli_bad_output_name_exits_2_naming_the_formats(tmp_path, capsys):
    assert main(["render", "-o", str(tmp_path / "x.tiff")]) == 2
    err = capsys.readouterr().err
    assert "x.tiff" in err and "png16 (.png)" in err and "Traceback" not in err
    assert main(["render", "-o", str(tmp_path / "x.png"), "--format", "depth"]) == 2
    assert "writes .npy files" in capsys.readouterr().err
    with pytest.raises(SystemExit) as e:  # argparse names the choices
        main(["render", "-o", str(tmp_path / "x.png"), "--format", "gif"])
    assert e.value.code == 2 and "png16" in capsys.readouterr().err
    assert not list(tmp_path.iterdir())


# -- the service: its replies decode as Image.save's files do -----------------------------------

def test_service_formats_match_image_save(renderer, tmp_path):
    local = renderer.render(SCENE)
    with ThreadServer(LIMITS) as s, s.client() as c:
        for fmt in ("png", "png16", "hdr", "depth"):
            r = c.post("/render", json=SMALL | {"render": SCENE["render"]}, params={"format": fmt})
            assert r.status_code == 200, r.text
            assert r.headers["content-type"] == FORMATS[fmt].media_type
            saved = local.save(tmp_path / f"{fmt}{FORMATS[fmt].suffix}", fmt)
            assert np.array_equal(decode(r.content, fmt), decode(saved.read_bytes(), fmt))
            if fmt in ("hdr", "depth"):
                assert r.content == saved.read_bytes()  # .npy: the same bytes


def test_scene_output_is_used_for_png16(renderer, tmp_path):
    scene = Scene.parse({**SCENE, "render": {**SCENE["render"], "output": "linear"}})
    img = renderer.render(scene)
    path = img.save(Path(tmp_path) / "lin.png", "png16", scene.output)
    assert np.array_equal(decode(path.read_bytes(), "png16"), to_16bit(img.hdr, "linear"))
