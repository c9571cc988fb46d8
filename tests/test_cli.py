"""The command line (`wgpu-shade render`), as the README's first set-up command uses it: the
PNG it writes is the API's render, overrides apply, and a bad scene exits 2 naming the field."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
from PIL import Image as PILImage

from wgpu_shade import Scene
from wgpu_shade.cli import default_scene, main

GALLERY = Path(__file__).resolve().parent.parent / "examples" / "gallery"


def test_default_scene_png_is_the_api_render(renderer, tmp_path):
    out = tmp_path / "default.png"
    assert main(["render", "-o", str(out), "--width", "80", "--height", "50"]) == 0
    png = np.asarray(PILImage.open(out))
    s = default_scene()
    want = renderer.render(s.model_copy(update={"render": s.render.model_copy(
        update={"width": 80, "height": 50})})).color
    assert png.shape == (50, 80, 4) and np.array_equal(png, want)
    assert png[..., :3].std() > 10  # a picture, not a flat fill


def test_hdr_npy_and_color_override(renderer, tmp_path):
    scene = GALLERY / "spectral_metamers.json"
    rgb, spec = tmp_path / "rgb.npy", tmp_path / "spec.npy"
    assert main(["render", str(scene), "-o", str(rgb), "--width", "48", "--height", "32"]) == 0
    assert main(["render", str(scene), "-o", str(spec), "--width", "48", "--height", "32",
                 "--color", "spectral:16"]) == 0
    a, b = np.load(rgb), np.load(spec)
    assert a.dtype == np.float32 and a.shape == (32, 48, 4)
    assert np.abs(a - b).max() > 0.05  # the notched metamers differ spectrally
    want = renderer.render(Scene.parse(json.loads(scene.read_text()) | {"render": {
        **json.loads(scene.read_text()).get("render", {}), "width": 48, "height": 32,
        "color": "spectral:16", "hdr": True}}, base_dir=GALLERY)).hdr
    assert np.array_equal(b, want)


def test_bad_scene_exits_2_naming_the_field(tmp_path, capsys):
    bad = tmp_path / "bad.json"
    bad.write_text(json.dumps({"lights": [{"position": [0, 0, 1, 0], "spot_cutoff": 120}]}))
    assert main(["render", str(bad), "-o", str(tmp_path / "x.png")]) == 2
    err = capsys.readouterr().err
    assert "lights.0" in err and "spot_cutoff" in err and "[0, 90]" in err
    assert main(["render", "-o", str(tmp_path / "x.png"), "--color", "spectral:2"]) == 2
    assert "render.color" in capsys.readouterr().err
    assert not (tmp_path / "x.png").exists()


def test_a_file_no_reader_takes_is_one_line_naming_what_works(tmp_path, capsys):
    tds = tmp_path / "tp.3ds"
    tds.write_bytes(b"MM\xff\xfe\x00\x80binary")
    assert main(["render", str(tds), "-o", str(tmp_path / "x.png")]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "neither a scene" in err[0] and ".obj, .ply, .stl" in err[0], err
    assert main(["render", str(tmp_path / "none.ply"), "-o", str(tmp_path / "x.png")]) == 2
    err = capsys.readouterr().err  # no note about the fitted camera before the error
    assert "mesh file not found" in err and "note" not in err
    assert not (tmp_path / "x.png").exists()
