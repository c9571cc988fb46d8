"""The documentation site read offline, as a newcomer opens site/index.html from the file
system: the search box shows and finds pages (Material's offline plugin), the API page shows no
raw Sphinx markup (docs/gen/griffe_rst.py), and the CLI's help none either.  Debian's chromium
through playwright (no browser download)."""

from __future__ import annotations

import re

import pytest

from wgpu_shade.cli import main

from .test_gallery import chromium

RAW = re.compile(r":(?:func|class|attr|meth|mod|data|exc):`|``")


@pytest.fixture(scope="module")
def browser():
    from playwright.sync_api import sync_playwright

    with sync_playwright() as p:
        b = p.chromium.launch(executable_path=chromium(), args=["--no-sandbox", "--disable-gpu"])
        yield b
        b.close()


def test_search_works_from_the_file_system(site, browser):
    page = browser.new_page(viewport={"width": 1280, "height": 800})
    errors: list[str] = []
    page.on("pageerror", lambda e: errors.append(str(e)))
    page.on("requestfailed", lambda r: errors.append(f"request failed: {r.url}"))  # no CDN
    page.goto((site / "index.html").as_uri())
    box = page.locator("input.md-search__input")  # shown only once the search has loaded
    box.wait_for(state="visible", timeout=20_000)
    box.click()
    box.type("spot_cutoff")  # keystrokes, as a reader types (the search listens for them)
    meta = page.locator(".md-search-result__meta")
    page.wait_for_function("document.querySelector('.md-search-result__meta') && "
                           "/matching document/.test(document.querySelector("
                           "'.md-search-result__meta').textContent)", timeout=20_000)
    assert "matching document" in meta.inner_text() and not errors, errors
    assert page.locator(".md-search-result__item").count() >= 1


def test_api_page_and_cli_help_show_no_raw_markup(site, capsys):
    text = re.sub(r"<[^>]+>", "", (site / "reference" / "api.html").read_text())
    assert "eye_depth" in text and not RAW.search(text), RAW.search(text)
    for argv in ([], ["render"], ["serve"], ["gallery"], ["tune"], ["batch"]):
        with pytest.raises(SystemExit):
            main([*argv, "--help"])
        shown = capsys.readouterr().out
        assert "usage: wgpu-shade" in shown and not RAW.search(shown), (argv, RAW.findall(shown))
