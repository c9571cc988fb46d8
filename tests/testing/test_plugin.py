"""The pytest plugin (wgpu_shade/testing) as a user gets it: pytest runs in a temporary project
(pytester) that has only a test file, the plugin loaded through its pytest11 entry point, the
scene rendered on lavapipe.  Inner runs are in-process (pytester's inline runs load entry points
as a fresh pytest does); the one without lavapipe is a subprocess, its Vulkan loader pointed at
no driver."""

from __future__ import annotations

import importlib.metadata
import json
import re
import sys
from pathlib import Path

import numpy as np
import pytest
from PIL import Image

from wgpu_shade.testing import compare as cmp
from wgpu_shade.testing.pytest_plugin import NO_LAVAPIPE

from ..test_gallery import BLANK_STD, CHROMIUM_FLAGS, chromium

PLUGIN = "wgpu_shade.testing.pytest_plugin"
SIZE = 64
# a red Blinn-Phong sphere: the highlight's size is the shininess, so changing it moves many
# pixels by far more than 2 LSB
SCENE = {
    "camera": {"eye": [0, 0, 4], "center": [0, 0, 0], "up": [0, 1, 0], "fovy": 40},
    "render": {"width": SIZE, "height": SIZE, "shading": "phong", "specular": "blinn"},
    "lights": [{"position": [1, 1, 2, 0], "diffuse": [1, 1, 1, 1], "specular": [1, 1, 1, 1]}],
    "materials": {"m": {"ambient": [0.2, 0, 0, 1], "diffuse": [0.8, 0.1, 0.1, 1],
                        "specular": [0.6, 0.6, 0.6, 1], "shininess": 32}},
    "meshes": [{"primitive": "sphere", "subdivisions": 3, "material": "m"}],
}
TEST_FILE = '''
import json

SCENE = json.loads({scene!r})


def test_sphere(wgpu_renderer, golden, request):
    # the plugin is there once, under its entry point's name, as `pip install wgpu-shade` has it
    pm = request.config.pluginmanager
    plugin = pm.get_plugin("wgpu_shade")
    assert plugin is not None and plugin.__name__ == {plugin!r}
    assert [name for name, p in pm.list_name_plugin() if p is plugin] == ["wgpu_shade"]
    golden.check(wgpu_renderer.render(SCENE), "sphere")
'''
FIGURES = re.compile(r"max (\d+) LSB, RMSE ([\d.]+) LSB, PSNR ([\d.]+) dB, ([\d.]+)% of pixels "
                     r"over 2 LSB \(allowed 0\.000%\)")


@pytest.fixture
def project(pytester: pytest.Pytester, monkeypatch: pytest.MonkeyPatch) -> pytest.Pytester:
    """A temporary project; the plugin must come from the installed entry point."""
    monkeypatch.delenv("PYTEST_DISABLE_PLUGIN_AUTOLOAD", raising=False)
    eps = importlib.metadata.entry_points(group="pytest11", name="wgpu_shade")
    if not eps:
        pytest.fail("the pytest11 entry point wgpu_shade is not installed in this environment: "
                    "pip install -e '.[test]' (ci/setup.sh does)", pytrace=False)
    assert [ep.value for ep in eps] == [PLUGIN]
    return pytester


def write_test(pytester: pytest.Pytester, shininess: float) -> None:
    scene = json.loads(json.dumps(SCENE))
    scene["materials"]["m"]["shininess"] = shininess
    pytester.makepyfile(test_render=TEST_FILE.format(scene=json.dumps(scene), plugin=PLUGIN))


def pixels(path: Path) -> np.ndarray:
    return np.asarray(Image.open(path).convert("RGB"), float)


def test_update_then_pass_then_changed_shininess_fails(project):
    write_test(project, 32)
    run = project.runpytest("--wgpu-shade-update")
    run.assert_outcomes(passed=1)
    gold = project.path / "golden" / "sphere.png"  # golden/ beside the test file
    assert gold.is_file(), run.stdout.str()
    assert pixels(gold).shape == (SIZE, SIZE, 3) and pixels(gold).std() > BLANK_STD
    run.stdout.fnmatch_lines(["wgpu-shade: wrote 1 golden image(s): *sphere.png"])
    written = gold.read_bytes()

    run = project.runpytest("--wgpu-shade-report", "ok-report")
    run.assert_outcomes(passed=1)
    assert "no golden failures" in (project.path / "ok-report" / "index.html").read_text()

    write_test(project, 4)
    run = project.runpytest()
    run.assert_outcomes(failed=1)
    out = run.stdout.str()
    m = FIGURES.search(out)
    assert m, out
    max_lsb, rmse, psnr, share = (float(g) for g in m.groups())
    assert max_lsb > 20 and rmse > 1 and psnr < 45 and share > 1, m.group(0)
    assert "--wgpu-shade-update" in out
    actual, diff = (Path(p) for p in re.search(r"wrote (\S+\.actual\.png) and (\S+\.diff\.png)",
                                               out).groups())
    assert gold.read_bytes() == written, "a failing run changed the golden"
    got, want = np.asarray(Image.open(actual)), np.asarray(Image.open(gold))
    assert int(np.abs(got.astype(int) - want.astype(int)).max()) == max_lsb
    heat = pixels(diff)
    assert heat.shape == (SIZE, SIZE, 3) and heat.max() == 255 and (heat.sum(-1) == 0).mean() > 0.5

    run = project.runpytest("--wgpu-shade-update")  # the intended change: refreshed, then passes
    run.stdout.fnmatch_lines(["wgpu-shade: wrote 1 golden image(s): *sphere.png"])
    assert np.array_equal(np.asarray(Image.open(gold)), got)
    project.runpytest().assert_outcomes(passed=1)


def test_report_lists_the_failure_and_opens_in_chromium(project, tmp_path):
    write_test(project, 32)
    project.runpytest("--wgpu-shade-update").assert_outcomes(passed=1)
    write_test(project, 4)
    run = project.runpytest("--wgpu-shade-report", "report")
    run.assert_outcomes(failed=1)
    index = project.path / "report" / "index.html"
    run.stdout.fnmatch_lines([f"wgpu-shade: 1 golden failure(s), report {index}"])
    page = index.read_text()
    assert "1 golden failure" in page and "test_render.py::test_sphere" in page
    assert FIGURES.search(page), page
    assert not re.search(r"(src|href)\s*=\s*\"(https?:)?//", page) and "<script" not in page
    srcs = re.findall(r'<img src="([^"]+)"', page)
    assert [Path(s).name for s in srcs] == ["sphere.golden.png", "sphere.actual.png",
                                            "sphere.diff.png"]
    assert all((index.parent / s).is_file() for s in srcs)
    loaded, shot = open_in_chromium(index, tmp_path / "report.png")
    assert loaded == [SIZE] * 3, loaded
    assert shot.std() > BLANK_STD, "the screenshot is blank"


def open_in_chromium(page: Path, shot: Path) -> tuple[list[int], np.ndarray]:
    """Debian's chromium through playwright (executable_path: no browser is downloaded): the
    natural width of every image the page loaded, and a screenshot."""
    from playwright.sync_api import sync_playwright

    args = [a for a in CHROMIUM_FLAGS if a != "--headless"]
    with sync_playwright() as p:
        browser = p.chromium.launch(executable_path=chromium(), args=args, headless=True,
                                    timeout=60_000)
        try:
            tab = browser.new_page(viewport={"width": 1000, "height": 700})
            tab.goto(page.as_uri(), wait_until="load", timeout=60_000)
            widths = tab.evaluate("[...document.images].map(i => i.complete ? i.naturalWidth : 0)")
            tab.screenshot(path=str(shot), full_page=True)
        finally:
            browser.close()
    return widths, pixels(shot)


def test_missing_golden_names_the_flag_and_the_ini_folder(project):
    project.makeini("[pytest]\nwgpu_shade_golden_dir = refs/images\n")
    write_test(project, 32)
    run = project.runpytest()
    run.assert_outcomes(failed=1)
    want = project.path / "refs" / "images" / "sphere.png"
    run.stdout.fnmatch_lines([f"*golden 'sphere': {want} does not exist; run pytest with "
                              "--wgpu-shade-update to write it*"])
    assert not want.exists() and not (project.path / "golden").exists()
    project.runpytest("--wgpu-shade-update").assert_outcomes(passed=1)
    assert want.is_file() and not (project.path / "golden").exists()
    written = want.stat().st_mtime_ns, want.read_bytes()
    run = project.runpytest("--wgpu-shade-update")  # unchanged pixels: the file is left alone
    run.assert_outcomes(passed=1)
    assert "wrote" not in run.stdout.str()
    assert (want.stat().st_mtime_ns, want.read_bytes()) == written
    project.runpytest().assert_outcomes(passed=1)


def test_no_lavapipe_is_an_error_not_a_skip(project, monkeypatch):
    """The Vulkan loader pointed at no driver: the run stops with the error, exit status 3."""
    for var in ("VK_ICD_FILENAMES", "VK_DRIVER_FILES"):
        monkeypatch.setenv(var, str(project.path / "no-such-driver.json"))
    write_test(project, 32)
    run = project.runpytest_subprocess(timeout=240)
    out = run.stdout.str() + run.stderr.str()
    assert run.ret == 3, out
    assert NO_LAVAPIPE in out and "skipped" not in out, out
    assert NO_LAVAPIPE == "lavapipe not found: apt-get install mesa-vulkan-drivers"


def test_this_suite_has_the_plugin_once(request):
    pm = request.config.pluginmanager
    mods = [name for name, p in pm.list_name_plugin() if getattr(p, "__name__", "") == PLUGIN]
    assert len(mods) == 1, mods
    assert request.getfixturevalue("wgpu_renderer") is request.getfixturevalue("renderer")


def test_tolerance_share_and_psnr():
    """The pass rule on two arrays: at most max_share of the pixels over max_lsb, or (given)
    a PSNR of at least min_psnr; the figures it states."""
    want = np.full((10, 10, 4), 100, np.uint8)
    got = want.copy()
    got[0, :3, 1] = 110  # 3 % of the pixels 10 LSB off, in one channel
    c = cmp.compare(got, want)
    assert (c.max_lsb, c.share_over(2), c.share_over(10)) == (10, 0.03, 0.0)
    assert c.rmse == pytest.approx(np.sqrt(300 / 400))
    assert c.psnr == pytest.approx(20 * np.log10(255 / c.rmse))
    assert not c.passes(cmp.Tolerance(2))
    assert c.passes(cmp.Tolerance(2, max_share=0.03))
    assert not c.passes(cmp.Tolerance(2, max_share=0.029))
    assert c.passes(cmp.Tolerance(10))
    assert c.passes(cmp.Tolerance(2, min_psnr=c.psnr)) and not c.passes(
        cmp.Tolerance(2, min_psnr=c.psnr + 0.01))
    assert "max 10 LSB, RMSE 0.866 LSB, PSNR 49.38 dB" in c.describe(cmp.Tolerance(2))
    heat = cmp.heat_map(c.diff)
    assert heat[0, 0].tolist() == [255, 255, 255] and heat[5, 5].tolist() == [0, 0, 0]


@pytest.mark.parametrize("kwargs, field", [
    ({"max_lsb": -1}, "max_lsb must be an integer in 0..255"),
    ({"max_lsb": 2.5}, "max_lsb must be an integer in 0..255"),
    ({"min_psnr": 0}, "min_psnr must be None or a number of dB > 0"),
    ({"max_share": 1.5}, "max_share must be a share of pixels in 0..1"),
])
def test_bad_tolerance_names_the_argument(kwargs, field):
    with pytest.raises(ValueError, match=re.escape(field)):
        cmp.Tolerance(**kwargs)


def test_quiet_and_light_in_a_run_that_does_not_use_it(project):
    """An unrelated project's pytest run (the plugin loaded through its entry point, as every
    run in the venv loads it) prints nothing of wgpu-shade; importing the plugin loads no wgpu,
    pydantic or numpy module (they come with the first fixture: its import cost, about 1.5 s
    under load, is paid only by runs that render)."""
    project.makepyfile(test_plain="def test_one():\n    assert 1 + 1 == 2\n")
    run = project.runpytest_subprocess()
    run.assert_outcomes(passed=1)
    assert "wgpu-shade:" not in run.stdout.str() + run.stderr.str()  # (pytest lists plugins)
    probe = project.run(sys.executable, "-c", (
        "import sys, wgpu_shade.testing.pytest_plugin; "
        "print(sorted({m.split('.')[0] for m in sys.modules} & {'wgpu', 'pydantic', 'numpy'}))"))
    assert probe.ret == 0 and probe.outlines[-1] == "[]", probe.outlines
