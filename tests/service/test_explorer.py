"""The explorer (issue 16, part 1): the page ``wgpu-shade serve`` serves at ``/``, driven in
Debian's chromium through playwright (``executable_path``; no browser is downloaded) against a
real server subprocess, and its ``/reference`` endpoint over plain HTTP.

The images the page shows are compared with what ``Renderer.render`` gives in this process for
the settings the test itself derives (the figure's JSON file, the value it set, the page's
size rule), decoded pixel for pixel: the server renders with the same code on the same lavapipe,
so they agree to ``LSB`` (in practice exactly)."""

from __future__ import annotations

import base64
import io
import json
import shutil
import time
from pathlib import Path

import httpx
import numpy as np
import pytest
from PIL import Image as PILImage

from wgpu_shade import Scene
from wgpu_shade.gallery import GALLERY_DIR, error_lsb
from wgpu_shade.reference import render_reference

from .test_http import cli_server

LSB = 1  # page image against Renderer.render, per channel (same code, same device)
SIDE = 256  # the page's default "longer side"
FIGURE = "shading_phong"  # 256x128 at the default side: two spheres, one material "m"
# small reference budgets, so that the limits are cheap to reach
LIMITS = ("--reference-max-pixels", str(256 * 128), "--reference-max-triangles", "6000")
BLANK_STD = 4.0  # a rendered figure's pixel standard deviation is above this (8-bit units)


def chromium() -> str:
    path = shutil.which("chromium") or "/usr/bin/chromium"
    if not Path(path).exists():
        pytest.fail("chromium not found: apt-get install chromium", pytrace=False)
    return path


@pytest.fixture(scope="module")
def server(tmp_path_factory):
    with cli_server(tmp_path_factory.mktemp("explorer"), *LIMITS) as srv:
        yield srv


@pytest.fixture(scope="module")
def browser():
    from playwright.sync_api import sync_playwright

    with sync_playwright() as p:
        b = p.chromium.launch(executable_path=chromium(),
                              args=["--no-sandbox", "--disable-gpu"])
        yield b
        b.close()


class Page:
    """One explorer tab, with what it logged and every /render request it made."""

    def __init__(self, browser, url: str, scale: float = 1) -> None:
        self.page = browser.new_page(viewport={"width": 1400, "height": 1000},
                                     device_scale_factor=scale)
        self.errors: list[str] = []
        self.renders: list = []
        self.other_origins: list[str] = []
        self.page.on("console", lambda m: m.type == "error" and self.errors.append(m.text))
        self.page.on("pageerror", lambda e: self.errors.append(str(e)))
        self.page.on("request", self._request)
        self.origin = url.split("/?")[0].rstrip("/")
        if "/?" in url and "size=" not in url:  # the tests' fixed size (the page fits its width)
            url += f"&size={SIDE}"
        self.page.goto(url)
        self.idle()

    def _request(self, req) -> None:
        if req.url.endswith("/render") and req.method == "POST":
            self.renders.append(req)
        if not req.url.startswith((self.origin, "blob:", "data:")):
            self.other_origins.append(req.url)

    def idle(self, timeout_ms: int = 120_000) -> None:
        """Until the latest request's image is the one shown."""
        self.page.wait_for_function("() => window.explorer && window.explorer.shown > 0 && "
                                    "window.explorer.shown === window.explorer.seq && "
                                    "!window.explorer.pending", timeout=timeout_ms)

    def image(self) -> np.ndarray:
        """The shown PNG's pixels, decoded (the bytes of its blob, not a screenshot)."""
        b64 = self.page.evaluate("""async () => {
            const b = await (await fetch(document.getElementById('view').src)).arrayBuffer();
            let s = ''; for (const x of new Uint8Array(b)) s += String.fromCharCode(x);
            return btoa(s); }""")
        return np.asarray(PILImage.open(io.BytesIO(base64.b64decode(b64))).convert("RGBA"))

    def set_value(self, path: str, value: float) -> None:
        """A slider moved to ``value``, as a user's drag sends it (an input event)."""
        self.page.eval_on_selector(f'[data-path="{path}"]', """(e, v) => { e.value = v;
            e.dispatchEvent(new Event('input', {bubbles: true})); }""", value)

    def set_values(self, path: str, values: list[float]) -> None:
        """The slider dragged through ``values``: every input event in one task of the page, so
        no timer (the debounce) can run between them, however busy the machine is."""
        self.page.eval_on_selector(f'[data-path="{path}"]', """(e, vs) => { for (const v of vs) {
            e.value = v; e.dispatchEvent(new Event('input', {bubbles: true})); } }""", values)

    def close(self) -> None:
        self.page.close()


def figure_scene(name: str = FIGURE, **materials: dict) -> dict:
    """The figure's scene as the page sends it: its file, at the page's default size."""
    data = json.loads((GALLERY_DIR / f"{name}.json").read_text())
    r = data.setdefault("render", {})
    w, h = r.get("width", 512), r.get("height", 512)
    k = SIDE / max(w, h)
    r["width"], r["height"] = max(1, round(w * k)), max(1, round(h * k))
    for key, fields in materials.items():
        data["materials"][key].update(fields)
    return data


def assert_same(shown: np.ndarray, expected: np.ndarray) -> None:
    assert shown.shape == expected.shape, (shown.shape, expected.shape)
    d = np.abs(shown.astype(int) - expected.astype(int)).max()
    assert d <= LSB, f"the page's image is {d} LSB from Renderer.render's"


def test_page_loads_offline_and_the_first_image_appears(server, browser, renderer):
    html = httpx.get(server.url + "/").text
    assert "<script src" not in html and "stylesheet" not in html  # all inline
    tab = Page(browser, f"{server.url}/?figure={FIGURE}")
    try:
        shown = tab.image()
        assert shown[..., :3].std() > BLANK_STD, "blank first image"
        assert_same(shown, renderer.render(figure_scene()).color)
        info = tab.page.inner_text("#info")
        assert "5200 triangles" in info and "variant phong" in info and "ms" in info, info
        assert tab.page.locator('[data-path="materials.m.shininess"]').count() == 1
        assert tab.page.locator('[data-path="lights.0.position.0"]').count() == 1
        assert "(N·H)" in tab.page.inner_text("#formula")
        assert not tab.other_origins, tab.other_origins  # nothing from outside the service
        assert not tab.errors, tab.errors
    finally:
        tab.close()


def test_a_slider_renders_what_renderer_gives(server, browser, renderer):
    tab = Page(browser, f"{server.url}/?figure={FIGURE}")
    try:
        before = tab.image()
        tab.set_value("materials.m.shininess", 5)
        tab.idle()
        after = tab.image()
        expected = renderer.render(figure_scene(m={"shininess": 5.0})).color
        assert_same(after, expected)
        assert np.abs(after.astype(int) - before.astype(int)).max() > 20  # n = 60 -> 5 shows
        assert "<sup>5</sup>" in tab.page.inner_html("#formula")
        assert not tab.errors, tab.errors
    finally:
        tab.close()


def test_rapid_moves_are_debounced_and_the_last_one_wins(server, browser, renderer):
    tab = Page(browser, f"{server.url}/?figure={FIGURE}")
    try:
        first = len(tab.renders)
        values = [float(v) for v in range(100, 140, 2)]  # 20 moves, in two drags
        with tab.page.expect_event("request", lambda r: r.url.endswith("/render")):
            tab.set_values("materials.m.shininess", values[:10])  # (sent after the debounce)
        tab.set_values("materials.m.shininess", values[10:])  # that render is now obsolete
        tab.idle()
        sent = len(tab.renders) - first
        assert sent == 2, f"20 moves in two drags sent {sent} renders"
        body = json.loads(tab.renders[-1].post_data)
        assert body["materials"]["m"]["shininess"] == values[-1]
        expected = renderer.render(figure_scene(m={"shininess": values[-1]})).color
        assert_same(tab.image(), expected)
        assert not tab.errors, tab.errors
    finally:
        tab.close()


def test_dragging_on_the_image_moves_the_light(server, browser):
    """shading_phong's light is directional, its camera on +z: a press at the image's centre
    points it at the viewer, (0, 0, 1)."""
    tab = Page(browser, f"{server.url}/?figure={FIGURE}")
    try:
        box = tab.page.locator("#view").bounding_box()
        n = len(tab.renders)
        tab.page.mouse.click(box["x"] + box["width"] / 2, box["y"] + box["height"] / 2)
        tab.idle()
        assert len(tab.renders) > n
        pos = json.loads(tab.renders[-1].post_data)["lights"][0]["position"]
        assert np.allclose(pos, [0, 0, 1, 0], atol=0.02), pos
        assert not tab.errors, tab.errors
    finally:
        tab.close()


def test_error_button_shows_the_reference_difference(server, browser, renderer):
    tab = Page(browser, f"{server.url}/?figure={FIGURE}")
    try:
        tab.page.click("#error-btn")
        tab.page.wait_for_selector("#diff-stats", timeout=120_000)
        scene = figure_scene()
        mx, rmse, _ = error_lsb(renderer.render(scene).color, render_reference(scene).color)
        text = tab.page.inner_text("#diff-stats")
        assert f"max {mx} LSB" in text and f"RMSE {rmse:.3f} LSB" in text, text
        assert not tab.errors, tab.errors
    finally:
        tab.close()


def test_mesh_figure_uploads_its_files(server, browser):
    tab = Page(browser, f"{server.url}/?figure=mesh_cornell")
    try:
        assert tab.image()[..., :3].std() > BLANK_STD
        assert "multipart/form-data" in tab.renders[-1].headers.get("content-type", "")
        assert not tab.errors, tab.errors
    finally:
        tab.close()


# -- /reference and /figures without a browser ------------------------------------------------

SMALL = {"render": {"width": 32, "height": 32}, "lights": [{"position": [1, 1, 2, 0]}],
         "materials": {"m": {"specular": [0.5, 0.5, 0.5], "shininess": 20}},
         "meshes": [{"primitive": "sphere", "subdivisions": 2, "material": "m"}]}


def _with(render: dict | None = None, **kw) -> dict:
    scene = json.loads(json.dumps(SMALL))
    scene["render"].update(render or {})
    scene.update(kw)
    return scene


def test_reference_endpoint_and_its_limits(server, renderer):
    with server.client(timeout=120) as c:
        r = c.post("/reference", json=SMALL)
        assert r.status_code == 200, r.text
        j = r.json()
        mx, rmse, over = error_lsb(renderer.render(SMALL).color, render_reference(SMALL).color)
        assert (j["max_lsb"], j["width"], j["height"]) == (mx, 32, 32)
        assert j["rmse_lsb"] == pytest.approx(rmse, abs=1e-4)
        png = base64.b64decode(j["difference"].removeprefix("data:image/png;base64,"))
        assert PILImage.open(io.BytesIO(png)).size == (32, 32)
        cases = [  # (scene, status, limit)
            (_with({"width": 256, "height": 129}), 422, "reference_max_pixels"),
            (_with({"width": 4096, "height": 4096}), 422, "max_pixels"),  # /render's limit
            (_with(meshes=[{"primitive": "sphere", "subdivisions": 5}]), 422,
             "reference_max_triangles"),  # 20480 triangles
        ]
        for scene, status, limit in cases:
            r = c.post("/reference", json=scene)
            assert (r.status_code, r.json().get("limit")) == (status, limit), r.text
        r = c.post("/reference", json=_with({"shading": "nonsense"}))
        assert r.status_code == 422 and "render.shading" in r.json()["detail"]
        r = c.post("/reference", content=b"{", headers={"content-type": "application/json"})
        assert r.status_code == 400


def test_reference_timeout_is_a_504_and_one_runs_at_a_time(tmp_path):
    """A reference longer than reference_timeout_s (a 128², 5120-triangle sphere takes about a
    second) is a 504 naming the limit; it runs on to its end on its own thread, and meanwhile
    another /reference is a 503 with Retry-After while /render goes on."""
    slow = _with({"width": 128, "height": 128},
                 meshes=[{"primitive": "sphere", "subdivisions": 4, "material": "m"}])
    with cli_server(tmp_path, "--reference-timeout-s", "0.05") as srv, srv.client() as c:
        t = time.perf_counter()
        r = c.post("/reference", json=slow)
        assert (r.status_code, r.json().get("limit")) == (504, "reference_timeout_s"), r.text
        assert time.perf_counter() - t < 5
        r = c.post("/reference", json=SMALL)
        assert r.status_code == 503 and r.headers["retry-after"], r.text
        assert c.post("/render", json=SMALL).status_code == 200


def test_figures_lists_the_gallery_and_serves_only_its_files(server):
    with server.client() as c:
        doc = c.get("/figures").json()
        gallery = json.loads((GALLERY_DIR / "gallery.json").read_text())
        # (the explorer's figures are scenes: the pre-rendered Mitsuba figures are not)
        assert len(doc["figures"]) == sum(len(g.get("scenes", [])) for g in gallery["groups"])
        for f in doc["figures"]:
            Scene.parse({k: v for k, v in f["scene"].items()})  # plain names parse
            for name in f["files"]:
                assert "/" not in name and c.get(f"/figures/files/{name}").status_code == 200
        cornell = next(f for f in doc["figures"] if f["id"] == "mesh_cornell")
        assert set(cornell["files"]) == {"CornellBox-Glossy.obj", "CornellBox-Glossy.mtl"}
        assert doc["defaults"]["material"]["shininess"] == 0.0
        for bad in ("gallery.json", "..%2Fgallery%2Fgallery.json", "SOURCES.md"):
            assert c.get(f"/figures/files/{bad}").status_code == 404
        # the spectral figures' 81-sample spectra pass the service's list-size precheck
        spectral = next(f for f in doc["figures"] if f["id"] == "spectral_metamers_81")
        scene = {**spectral["scene"], "render": {**spectral["scene"]["render"],
                                                 "width": 24, "height": 16}}
        r = c.post("/render", json=scene)
        assert r.status_code == 200, r.text


def test_with_a_token_the_page_sends_it(tmp_path, browser):
    """The page itself is open (static, no data); everything it fetches carries the token,
    taken from the address's #token=..., and without it the page says what is missing."""
    token = "explorer-token-0123456789"
    with cli_server(tmp_path, "--token", token) as srv:
        assert httpx.get(srv.url + "/").status_code == 200
        assert httpx.get(srv.url + "/figures").status_code == 401
        tab = Page(browser, f"{srv.url}/?figure={FIGURE}#token={token}")
        try:
            assert tab.image()[..., :3].std() > BLANK_STD
            assert tab.renders[-1].headers["authorization"] == f"Bearer {token}"
        finally:
            tab.close()
        page = browser.new_page()
        try:
            page.goto(f"{srv.url}/?figure={FIGURE}")
            page.wait_for_function("() => document.getElementById('status').textContent"
                                   ".includes('needs a token')", timeout=30_000)
        finally:
            page.close()


OBJ = "v -1 -1 0\nv 1 -1 0\nv 0 1 0\nf 1 2 3\n"


def test_paste_and_upload_a_scene(server, browser, renderer, tmp_path):
    """A pasted scene renders as written; an uploaded one goes with the files it names."""
    tab = Page(browser, f"{server.url}/?figure={FIGURE}")
    try:
        tab.page.fill("#paste", json.dumps(SMALL))
        tab.page.click("#use-paste")
        tab.page.wait_for_function("() => window.explorer.info.height === 256")  # 256²
        tab.idle()
        scene = _with({"width": 256, "height": 256})
        assert_same(tab.image(), renderer.render(scene).color)
        (tmp_path / "tri.obj").write_text(OBJ)
        up = {"render": {"width": 40, "height": 40}, "lights": [{"position": [0, 0, 1, 0]}],
              "meshes": [{"file": "tri.obj"}]}
        (tmp_path / "mine.json").write_text(json.dumps(up))
        tab.page.select_option("#size", "0")  # as written
        tab.page.set_input_files("#upload", [str(tmp_path / "mine.json"),
                                             str(tmp_path / "tri.obj")])
        tab.page.wait_for_function("() => window.explorer.info.width === 40")
        tab.idle()
        expected = renderer.render(Scene.parse(up, base_dir=tmp_path)).color
        assert_same(tab.image(), expected)
        assert "multipart/form-data" in tab.renders[-1].headers.get("content-type", "")
        assert not tab.errors, tab.errors
    finally:
        tab.close()


def test_an_obsolete_render_is_aborted(server, browser, renderer):
    """A move while the previous render is still in flight aborts that request (the browser
    reports it failed: net::ERR_ABORTED) and only the newer image is shown."""
    heavy = {"render": {"width": 256, "height": 256}, "lights": [{"position": [1, 1, 2, 0]}],
             "materials": {"m": {"specular": [0.6, 0.6, 0.6], "shininess": 20}},
             # three times 327,680 triangles (under the service's 1M): a render must outlast the
             # move that obsoletes it, and repeated frames got faster (instancing, gpu.memo)
             "meshes": [{"primitive": "sphere", "subdivisions": 7, "material": "m"}] * 3}
    tab = Page(browser, f"{server.url}/?figure={FIGURE}")
    failed: list[str] = []
    tab.page.on("requestfailed", lambda r: r.url.endswith("/render") and failed.append(
        r.failure or ""))
    try:
        tab.page.fill("#paste", json.dumps(heavy))
        tab.page.click("#use-paste")
        tab.idle()
        last = 80.0
        for attempt in range(5):  # a render may finish before the move: try again (bounded)
            seq = tab.page.evaluate("() => window.explorer.seq")
            tab.set_value("materials.m.shininess", 50 + attempt)
            tab.page.wait_for_function(f"() => window.explorer.seq > {seq}")  # its fetch started
            last = 80.0 + attempt
            tab.set_value("materials.m.shininess", last)
            tab.idle()
            if failed:
                break
        assert failed and all("ABORTED" in f for f in failed), failed
        heavy["materials"]["m"]["shininess"] = last
        assert_same(tab.image(), renderer.render(heavy).color)
        assert not tab.errors, tab.errors
    finally:
        tab.close()


def test_fits_the_display_keeps_its_state_in_the_address_and_exports(server, browser, renderer,
                                                                     tmp_path):
    """Rendered at the displayed width times the device pixel ratio (not a small image drawn
    large); the edited scene in the address, so a reload or a shared link shows it again; the
    scene exported as JSON."""
    tab = Page(browser, f"{server.url}/?figure={FIGURE}&size=fit", scale=2)
    try:
        css = tab.page.evaluate("document.getElementById('view').clientWidth")
        shown = tab.image()
        assert shown.shape[1] == round(css * 2) and css > 300, (shown.shape, css)
        assert shown.shape[1] > 256  # larger than the old fixed 256 px, drawn at 1:1
        tab.set_value("materials.m.shininess", 5)
        tab.idle()
        edited = tab.image()
        address = tab.page.url
        assert "scene=" in address and "size=fit" in address
        with tab.page.expect_download() as dl:
            tab.page.click("#export")
        path = tmp_path / "exported.json"
        dl.value.save_as(path)
        exported = json.loads(path.read_text())
        assert exported["materials"]["m"]["shininess"] == 5
    finally:
        tab.close()
    again = Page(browser, address, scale=2)  # the link, opened anew
    try:
        assert_same(again.image(), edited)
        assert not again.errors, again.errors
    finally:
        again.close()
    sized = {**exported, "render": {**exported.get("render", {}), "width": 256, "height": 128}}
    assert_same(renderer.render(Scene.parse(sized, GALLERY_DIR)).color,
                renderer.render(figure_scene(m={"shininess": 5.0})).color)
