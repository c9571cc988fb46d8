"""The documentation: the strict MkDocs build (one a session), the scene reference against the
schema, the lecture page against the gallery, the built pages' images, and the README's code
blocks run as written."""

from __future__ import annotations

import html
import io
import json
import os
import re
import shlex
import shutil
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
from PIL import Image as PILImage

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "docs" / "gen"))
import cookbook_doc  # noqa: E402, F401 - tests/test_docs reads its recipes
import gallery_doc  # noqa: E402
import schema_doc  # noqa: E402

README_MAX_LINES = 150


def _env() -> dict[str, str]:
    return {**os.environ, "PYTHONPATH": str(ROOT), "DISABLE_MKDOCS_2_WARNING": "true",
            "NO_MKDOCS_2_WARNING": "1"}


def _nav_pages() -> list[str]:
    text = (ROOT / "mkdocs.yml").read_text()
    nav = text[text.index("\nnav:"):]
    return re.findall(r":\s+([\w/.-]+\.md)\s*$", nav, re.M)


def test_strict_build_makes_every_page(site):
    pages = _nav_pages()
    assert len(pages) >= 30
    for page in pages:
        built = site / page.replace(".md", ".html")
        assert built.is_file(), f"{page} was not built"
        assert len(built.read_text()) > 2000, f"{page} is empty"


def _is_blank(png: bytes | Path) -> bool:
    data = png.read_bytes() if isinstance(png, Path) else png
    a = np.asarray(PILImage.open(io.BytesIO(data)).convert("RGB"), np.float64)
    return a.std() < 1.0 or a.max() < 8  # one flat colour, or black


def test_the_cookbook_shows_every_recipe_with_the_image_it_made(site):

    page = (site / "cookbook.html").read_text()
    text = html.unescape(re.sub(r"<[^>]+>", "", page))  # the code as shown, highlighting gone
    for r in cookbook_doc.RECIPES:
        img = site / "cookbook" / f"{r.slug}.png"
        assert f'src="cookbook/{r.slug}.png"' in page and img.is_file(), r.slug
        assert not _is_blank(img), r.slug
        assert r.code.strip().splitlines()[0] in text, r.slug
    assert len(cookbook_doc.RECIPES) >= 11


def test_built_pages_images_exist_and_are_not_blank(site):
    checked = 0
    for page in site.rglob("*.html"):
        for src in re.findall(r'<img[^>]+src="([^"]+)"', page.read_text()):
            if src.startswith(("http:", "https:", "data:")):
                continue
            img = (page.parent / html.unescape(src)).resolve()
            assert img.is_file(), f"{page.relative_to(site)} shows a missing image {src}"
            if img.suffix == ".png":
                assert not _is_blank(img), f"{src} on {page.relative_to(site)} is blank"
                checked += 1
    assert checked >= 40  # the lecture's figures, the README's pictures, the benchmarks' plots


def _all_fields() -> list[tuple[str, str]]:
    """Every property of every model of Scene.model_json_schema(), recursively (the $defs
    hold each nested model once)."""
    return [(name, field) for name, m in schema_doc.models().items()
            for field in m.get("properties", {})]


def test_every_schema_field_is_on_the_scene_reference_page(site):
    page = (site / "scene" / "reference.html").read_text()
    fields = _all_fields()
    assert len(fields) > 100 and ("Mesh", "subdivisions") in fields
    missing = [f"{m}.{f}" for m, f in fields if f'id="{schema_doc.anchor(m, f)}"' not in page]
    assert not missing, f"not on the scene reference page: {missing}"
    # each row carries the field's description and its defaults per profile
    row = page[page.index('id="light-diffuse"'):]
    row = row[:row.index("</tr>")]
    assert "I_d: diffuse intensity" in row
    assert "[0.0, 0.0, 0.0, 1.0]" in row and "[1.0, 1.0, 1.0, 1.0]" in row  # gl: others black


def test_every_schema_field_has_a_description():
    undescribed = [f"{m}.{f}" for m, model in schema_doc.models().items()
                   for f, p in model.get("properties", {}).items()
                   if len(p.get("description", "").strip()) < 8]
    assert not undescribed, f"fields without a description in scene/schema.py: {undescribed}"


def test_plane_subdivisions_and_orientation_as_documented():
    """The scene reference's claims about the plane: z = 0 facing +z, 2^n cells a side,
    n at most 8."""
    from wgpu_shade.assets.geometry import build
    from wgpu_shade.scene import Mesh, SceneError

    for n in (0, 3):
        m = build(Mesh(primitive="plane", subdivisions=n))
        assert m.n_triangles == 2 * 4 ** n
        assert np.all(m.positions[:, 2] == 0) and np.all(m.normals == [0, 0, 1])
    with pytest.raises((SceneError, ValueError), match="less than or equal to 8"):
        Mesh(primitive="plane", subdivisions=9)


def test_lecture_page_shows_every_gallery_figure(site):
    page = (site / "lecture.html").read_text()
    names = gallery_doc.figure_names()
    assert len(names) >= 30
    for name in names:
        assert f'src="gallery/{name}.png"' in page, f"{name} is not on the lecture page"
    assert 'href="scene/reference.html#fog-mode"' in page  # a figure links its fields


def test_a_new_gallery_figure_needs_no_docs_edit(tmp_path, monkeypatch):
    """A scene added to gallery.json without a committed PNG is on the page and rendered."""
    gallery = tmp_path / "gallery"
    shutil.copytree(gallery_doc.GALLERY, gallery)
    (gallery / "docs_test.json").write_text(json.dumps({
        "render": {"width": 64, "height": 48},
        "materials": {"m": {"diffuse": [0.2, 0.6, 0.9]}},
        "meshes": [{"primitive": "sphere", "subdivisions": 2, "material": "m"}]}))
    manifest = json.loads((gallery / "gallery.json").read_text())
    manifest["groups"].append({"id": "docs_test", "title": "A new idea", "caption": "I = k_d",
                               "scenes": [{"file": "docs_test.json", "label": "new"}]})
    (gallery / "gallery.json").write_text(json.dumps(manifest))
    monkeypatch.setattr(gallery_doc, "GALLERY", gallery)
    monkeypatch.setattr(gallery_doc, "IMAGES", tmp_path / "images")  # nothing committed
    text = gallery_doc.lecture_markdown()
    assert "## A new idea" in text and "(gallery/docs_test.png)" in text
    png = gallery_doc.render_png("docs_test")
    assert PILImage.open(io.BytesIO(png)).size == (64, 48) and not _is_blank(png)


def test_service_reference_is_the_openapi_document(site):
    page = (site / "reference" / "service.html").read_text()
    from wgpu_shade.service import ServiceConfig, create_app

    spec = create_app(ServiceConfig(), token="").openapi()
    for path, ops in spec["paths"].items():
        for method in ops:
            assert f"{method.upper()} {path}" in page
    assert "max_texels = 16777216" in page  # the limits, from /render's description


# -- the README ----------------------------------------------------------------------------

def _blocks(lang: str) -> list[str]:
    text = (ROOT / "README.md").read_text()
    return re.findall(rf"^```{lang}\n(.*?)^```", text, re.M | re.S)


def test_readme_is_short():
    assert len((ROOT / "README.md").read_text().splitlines()) <= README_MAX_LINES


def test_commands_are_runnable_as_written():
    """A newcomer's shell has no wgpu-shade on its PATH: each code block of the README that runs
    a bare ``wgpu-shade`` activates the venv first, and no page says to pip install the package
    by name (it is not on PyPI)."""
    readme = (ROOT / "README.md").read_text()
    for block in re.findall(r"```sh\n(.*?)```", readme, re.S):
        bare = [x for x in block.splitlines() if x.startswith("wgpu-shade ")]
        assert not bare or "source .venv/bin/activate" in block.split(bare[0])[0], bare[0]
    for page in [ROOT / "README.md", *sorted((ROOT / "docs").rglob("*.md"))]:
        assert not re.search(r"pip install wgpu-shade\b(?![\[@])", page.read_text()), page


def _check_output(path: Path) -> None:
    if path.is_dir():  # a batch's folder: its manifest and images
        assert (path / "manifest.jsonl").is_file(), f"{path.name}/manifest.jsonl was not written"
        images = sorted(path.glob("*.png"))
        assert images, f"{path.name} holds no image"
        for image in images:
            _check_output(image)
        return
    assert path.is_file(), f"{path.name} was not written"
    if path.suffix == ".png":
        assert not _is_blank(path), f"{path.name} is blank"
    elif path.suffix == ".npy":
        a = np.load(path)
        assert np.isfinite(a).all() and a[..., :3].max() > 0.05, f"{path.name} is black"


def _workdir(tmp_path: Path) -> Path:
    """A folder like a checkout's root for the README's relative paths."""
    (tmp_path / "examples").symlink_to(ROOT / "examples")
    return tmp_path


def test_readme_python_example_runs(tmp_path):
    blocks = _blocks("python")
    assert blocks, "the README has no Python example"
    cwd = _workdir(tmp_path)
    for code in blocks:
        r = subprocess.run([sys.executable, "-c", code], cwd=cwd, env=_env(),
                           capture_output=True, text=True, timeout=300)
        assert r.returncode == 0, f"README Python block failed:\n{code}\n{r.stderr[-3000:]}"
        outputs = re.findall(r"""["']([\w.-]+\.(?:png|npy))["']""", code)
        assert outputs
        for name in outputs:
            _check_output(cwd / name)


def test_readme_cli_examples_run(tmp_path):
    """Every ``wgpu-shade`` command of the README's sh blocks (the set-up block's commands
    install things and run the tests, so they are CI's, not this test's)."""
    commands = [shlex.split(line, comments=True) for block in _blocks("sh")
                for line in block.splitlines() if line.startswith("wgpu-shade ")]
    assert len(commands) >= 3, "the README lost its CLI examples"
    cwd = _workdir(tmp_path)
    for argv in commands:
        r = subprocess.run([sys.executable, "-m", "wgpu_shade.cli", *argv[1:]], cwd=cwd,
                           env=_env(), capture_output=True, text=True, timeout=300)
        assert r.returncode == 0, f"README command failed: {shlex.join(argv)}\n{r.stderr}"
        _check_output(cwd / argv[argv.index("-o") + 1])
