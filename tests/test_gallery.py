"""The example gallery (examples/gallery/): rendered at 96 px, opened in headless Chromium, every
image loaded and non-blank, each within tolerance of its golden image and of the float64 reference.

Goldens (tests/golden/*.png) are regenerated with ``python -m wgpu_shade.gallery --write-goldens``
(on lavapipe), or by ``pytest tests/test_gallery.py --wgpu-shade-update`` (the plugin's flag).
Chromium is required: without it the test fails, it never skips.
"""

from __future__ import annotations

import re
import shutil
import subprocess
from pathlib import Path

import numpy as np
import pytest
from PIL import Image

from wgpu_shade.gallery import GOLDEN_DIR, GOLDEN_SIZE, Result, load, render_gallery

# Golden tolerance: every channel within 2 LSB, or (a few pixels on rasterisation edges may flip
# after a driver update) a PSNR of at least 45 dB.
GOLDEN_MAX_LSB, GOLDEN_MIN_PSNR = 2, 45.0
# Against the float64 reference, every scene but the approximate transparency modes: RMSE at most
# 1 LSB and at most 1 % of the pixels off by more than 2 LSB (silhouette pixels that the GPU
# and the reference rasteriser cover differently; tests/reference/test_against_reference.py
# masks those).
REFERENCE_MAX_RMSE, REFERENCE_MAX_OVER = 1.0, 0.01
# Textured scenes: also at most 2 % over 2 LSB (measured at 96 px: 1.1 % and 1.3 %): a texture's
# high-contrast texel edges turn the GPU's filtering differences into 3–9 LSB (see README).
TEXTURE_MAX_OVER = 0.02
BLANK_STD = 4.0  # a rendered figure's pixel standard deviation is above this (8-bit units)
CHROMIUM_FLAGS = ["--headless", "--no-sandbox", "--disable-gpu", "--disable-quic",
                  "--no-first-run", "--disable-background-networking",
                  "--disable-component-update", "--disable-sync"]


def chromium() -> str:
    path = shutil.which("chromium") or shutil.which("chromium-browser")
    if path is None and Path("/usr/bin/chromium").exists():
        path = "/usr/bin/chromium"
    if path is None:
        pytest.fail("chromium not found: apt-get install chromium", pytrace=False)
    return path


def run_chromium(args: list[str], profile: Path) -> subprocess.CompletedProcess:
    cmd = [chromium(), *CHROMIUM_FLAGS, f"--user-data-dir={profile}", *args]
    return subprocess.run(cmd, capture_output=True, text=True, timeout=120, check=False)


@pytest.fixture(scope="module")
def gallery(renderer, tmp_path_factory) -> tuple[Path, list[Result]]:
    out = tmp_path_factory.mktemp("gallery")
    return out, render_gallery(out, GOLDEN_SIZE, renderer=renderer, progress=False)


def test_every_scene_has_a_caption_and_a_formula():
    _, groups = load()
    assert len(groups) >= 13
    for g in groups:
        assert (g.entries or g.figures) and g.title and len(g.caption) > 40, g.id
        assert re.search(r"[=·²^]", g.caption), f"{g.id}: caption states no formula"


def test_index_html_is_offline(gallery):
    out, results = gallery
    page = (out / "index.html").read_text()
    assert not re.search(r"(src|href)\s*=\s*\"(https?:)?//", page), "external resource"
    assert "<link" not in page and "@import" not in page and "url(" not in page
    figures = [f for g in load()[1] for f in g.figures]  # the physical reference's, shipped
    assert len(figures) == 3 and page.count("<img ") == len(results) + len(figures)
    for f in figures:
        assert f'src="{Path(f.file).name}"' in page and (out / Path(f.file).name).is_file()
    for r in results:
        assert f'src="{r.png.name}"' in page and r.png.is_file()
        assert "RMSE" in page and r.entry.label in page.replace("&#x27;", "'")


def test_images_load_in_chromium(gallery, tmp_path):
    out, results = gallery
    url = (out / "index.html").as_uri()
    dom = run_chromium(["--dump-dom", "--virtual-time-budget=5000", url], tmp_path / "p1")
    status = re.search(r'<pre id="status">([^<]*)</pre>', dom.stdout)
    assert status, f"no status in the DOM (rc {dom.returncode}): {dom.stderr[-2000:]}"
    n = len(results) + sum(len(g.figures) for g in load()[1])
    assert status.group(1) == f"loaded {n}/{n}"

    shot = tmp_path / "screenshot.png"
    run_chromium([f"--screenshot={shot}", "--window-size=1280,2400",
                  "--hide-scrollbars", url], tmp_path / "p2")
    assert shot.is_file(), "chromium wrote no screenshot"
    pixels = np.asarray(Image.open(shot).convert("RGB"), float)
    assert pixels.shape[:2] == (2400, 1280)
    assert pixels.std() > BLANK_STD, "the screenshot is blank"
    shutil.copy(shot, out / "screenshot.png")  # kept beside the gallery for a look


def test_no_image_is_blank(gallery):
    pngs = [(r.entry.name, r.png) for r in gallery[1]]
    pngs += [(f.file, gallery[0] / Path(f.file).name) for g in load()[1] for f in g.figures]
    for name, png in pngs:
        rgb = np.asarray(Image.open(png).convert("RGB"), float)
        assert rgb.std() > BLANK_STD, f"{name}: blank (std {rgb.std():.2f})"


def test_matches_goldens(gallery, golden):
    """Through the project's own pytest plugin (the ``golden`` fixture): goldens in tests/golden
    beside this file; a failure writes <name>.actual.png and <name>.diff.png and states why."""
    assert golden.directory == GOLDEN_DIR, "the plugin's golden folder is the gallery's"
    bad = [out.message for r in gallery[1]
           if not (out := golden.compare(r.png, r.entry.name, max_lsb=GOLDEN_MAX_LSB,
                                         min_psnr=GOLDEN_MIN_PSNR)).ok]
    assert not bad, "\n".join(bad)


def test_matches_reference(gallery):
    """The exact paths agree with the float64 reference; sorted and weighted transparency are
    approximations and are shown (in the page) with their error, not held to it."""
    for r in gallery[1]:
        if r.settings.get("transparency") in ("sorted", "weighted"):
            assert r.rmse_lsb > 2, f"{r.entry.name}: the cyclic overlap shows no error"
            continue
        assert r.rmse_lsb <= REFERENCE_MAX_RMSE, (r.entry.name, r.rmse_lsb)
        over = TEXTURE_MAX_OVER if r.entry.group == "textures" else REFERENCE_MAX_OVER
        assert r.over_2lsb <= over, (r.entry.name, r.over_2lsb)
