"""What a batch leaves for a person (issue 28): short file names (the recipe in the manifest),
plain progress lines in a log, the contact sheet, and the turntable (--orbit) with its
animations; a mesh file is an input as everywhere."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import numpy as np
from PIL import Image as PILImage

from wgpu_shade.api import resolved
from wgpu_shade.batching.orbit import orbit_camera
from wgpu_shade.batching.sweep import short_names
from wgpu_shade.scene import Scene

ROOT = Path(__file__).resolve().parents[2]
SPOT = ROOT / "examples" / "meshes" / "spot.obj"
SIZE = ["--set", "render.width=64", "--set", "render.height=48"]


def test_short_names_tell_the_paths_apart():
    assert short_names(["materials.jade.shininess", "render.shading"]) == {
        "materials.jade.shininess": "shininess", "render.shading": "shading"}
    assert short_names(["lights.0.diffuse", "lights.1.diffuse"]) == {
        "lights.0.diffuse": "0.diffuse", "lights.1.diffuse": "1.diffuse"}


def test_a_log_gets_plain_progress_lines(tmp_path):
    run = subprocess.run([sys.executable, "-m", "wgpu_shade.cli", "batch", str(SPOT), "-o",
                          str(tmp_path / "out"), "--workers", "0", "--set",
                          "render.shading=flat,gouraud,phong", *SIZE],
                         capture_output=True, text=True, timeout=300)  # stderr: a pipe
    assert run.returncode == 0, run.stderr
    lines = [x for x in run.stderr.splitlines() if x.startswith("batch: ")]
    assert lines[-1].startswith("batch: 3/3 images") and len(lines) == 3, run.stderr
    assert "contact sheet" in run.stderr and (tmp_path / "out" / "index.html").is_file()


def test_orbit_frames_and_animations(renderer, tmp_path):
    out = tmp_path / "orbit"
    from wgpu_shade import batch

    s = batch(SPOT, out, sets=SIZE[1::2], orbit=4, workers=0)
    assert s.exit_code == 0 and [r["name"] for r in s.rows] == [
        f"spot_orbit-{k:03d}" for k in range(4)]
    frames = [np.asarray(PILImage.open(out / r["output"])) for r in s.rows]
    assert len({f.tobytes() for f in frames}) == 4  # four views
    base = Scene.parse(SPOT).update({"render.width": 64, "render.height": 48})
    assert np.array_equal(frames[0], renderer.render(base).color)  # azimuth 0: as rendered
    quarter = orbit_camera(base, 90.0)
    cam0, cam1 = resolved(base).camera, quarter.camera
    v0 = np.subtract(cam0.eye, cam0.center)
    v1 = np.subtract(cam1.eye, cam1.center)
    assert abs(np.dot(v0, v1) - np.dot(v0, cam0.up) * np.dot(v1, cam0.up)) < 1e-6 * (v0 @ v0)
    assert np.array_equal(frames[1], renderer.render(quarter).color)
    webp = PILImage.open(out / "spot_orbit.webp")
    assert webp.n_frames == 4 and (out / "spot_orbit.gif").is_file()
    webp.seek(2)
    assert np.abs(np.asarray(webp.convert("RGBA"), int) - frames[2]).max() <= 1  # lossless
    sheet = (out / "index.html").read_text()
    assert "spot_orbit.webp" in sheet and sheet.count("<img ") == 4 + 2
