"""Issue 13, item 4: a render that times out gives the device back.  A real server (the CLI, a
subprocess on 127.0.0.1) with a render timeout of a few GOOD frames gets a heavy in-limits
scene (2048², MSAA 4, spectral:16, 64 lights, 327,680 triangles: about 90 s in one submit),
answers 504, and a good request sent right after it does not wait for the heavy one."""

from __future__ import annotations

import math
import time

import httpx
import numpy as np
import pytest

from wgpu_shade import Renderer, RenderTimeout, gallery
from wgpu_shade.api import triangle_count
from wgpu_shade.gpu import chunks
from wgpu_shade.plan import cost

from ..conftest import ADAPTER
from .test_service import cli_server, decode, metrics


def lights(n: int) -> list[dict]:
    return [{"position": [i % 8 - 3.5, i // 8 - 3.5, 3, 1], "diffuse": [0.03, 0.03, 0.03],
             "specular": [0.02, 0.02, 0.02]} for i in range(n)]


# the request: every figure at (or under) the service's default limits
HEAVY = {"render": {"width": 2048, "height": 2048, "msaa": 4, "color": "spectral:16"},
         "lights": lights(64),
         "meshes": [{"primitive": "sphere", "subdivisions": 7}]}  # 20 * 4**7 = 327,680
# a good request well over a chunk (render_chunk_s = 0.25): about 1 s here on an idle machine
GOOD = {"render": {"width": 1024, "height": 1024, "msaa": 4, "color": "spectral:16"},
        "lights": lights(16),
        "meshes": [{"primitive": "sphere", "subdivisions": 5}]}


def post(c: httpx.Client, scene: dict) -> tuple[httpx.Response, float]:
    t = time.perf_counter()
    r = c.post("/render", json=scene)
    return r, time.perf_counter() - t


def test_after_a_504_the_device_is_free(renderer, tmp_path):
    """The limit is derived from GOOD's frame time measured here and now (4x it, at least 2 s),
    so GOOD fits in it however loaded the machine is, and HEAVY (about 90x GOOD) does not.
    What must hold whatever the timings: HEAVY gets its 504, and GOOD, sent right after it,
    renders and waits for the device less than one whole limit (had HEAVY run on, GOOD would
    have waited for most of HEAVY's ~90 GOOD-times)."""
    renderer.render(GOOD)  # compiles
    t = time.perf_counter()
    renderer.render(GOOD)
    limit = max(2.0, 4 * (time.perf_counter() - t))
    with cli_server(tmp_path, "--render-timeout-s", f"{limit:.2f}") as (url, _), \
            httpx.Client(base_url=url, timeout=600) as c:
        for _ in range(5):  # the first compiles GOOD's pipelines: that may take over the limit
            if (first := post(c, GOOD)[0]).status_code == 200:
                break
        timeouts = metrics(c)['wgpu_shade_failures_total{kind="timeout"}']
        r, t_504 = post(c, HEAVY)
        assert r.status_code == 504, r.text
        assert r.json()["limit"] == "render_timeout_s"
        good, t_good = post(c, GOOD)  # sent right after the 504
        assert good.status_code == 200, good.text
        queued = float(good.headers["x-queue-time-ms"]) / 1e3  # the device still busy
        print(f"\nlimit {limit:.2f} s; HEAVY 504 after {t_504:.2f} s; then GOOD in "
              f"{t_good:.2f} s, of which {queued:.2f} s waiting for the device")
        assert queued < limit, (queued, limit)
        assert np.array_equal(decode(good), decode(first))
        m = metrics(c)
        assert m['wgpu_shade_failures_total{kind="timeout"}'] == timeouts + 1
        assert m["wgpu_shade_device_resets_total"] == 0  # a timeout is no device failure


def test_a_client_that_goes_away_stops_its_render(tmp_path):
    """HEAVY with the default 30 s limit, its client gone after 2 s: the render stops too."""
    with cli_server(tmp_path) as (url, _), httpx.Client(base_url=url, timeout=60) as c:
        with httpx.Client(base_url=url, timeout=2) as quick, pytest.raises(httpx.ReadTimeout):
            quick.post("/render", json=HEAVY)
        gone = time.perf_counter()
        while metrics(c)["wgpu_shade_renders_in_progress"] > 0:
            assert time.perf_counter() - gone < 3, "the render went on"
            time.sleep(0.02)
        print(f"\ndevice free {time.perf_counter() - gone:.2f} s after the client went away")
        assert metrics(c)['wgpu_shade_failures_total{kind="cancelled"}'] == 1


def test_a_stopped_frame_raises_and_the_next_frame_is_exact(renderer):
    """The library side: ``Renderer.render(..., timeout_s=...)`` stops between chunks with
    RenderTimeout, and the Renderer's next frame is the image an untouched Renderer gives."""
    scene = {**HEAVY, "render": {**HEAVY["render"], "width": 1024, "height": 1024}}
    t = time.perf_counter()
    with pytest.raises(RenderTimeout, match="timeout_s"):
        renderer.render(scene, timeout_s=0.5)
    # the prepare step (the sphere built, if not cached), then at most a chunk: not the ~45 s
    # of the whole frame
    assert time.perf_counter() - t < 0.5 + 3.5
    small = {**GOOD, "render": {**GOOD["render"], "width": 256, "height": 256}}
    assert np.array_equal(renderer.render(small).color,
                          Renderer(adapter=ADAPTER).render(small).color)


def _variants():
    """Every gallery scene, its longer side 256 pixels (4 tiles of 64), and those that allow it
    with MSAA 4, depth and float colour on top (the 1-sample depth pass is chunked too)."""
    _, groups = gallery.load()
    for e in (e for g in groups for e in g.entries):
        scene = gallery.sized(e.scene, 256)
        yield e.name, scene
        r = scene.render
        if r.transparency in (None, "none", "sorted"):
            yield e.name + "+msaa4", scene.model_copy(update={"render": r.model_copy(
                update={"msaa": 4, "depth": True, "hdr": True})})


@pytest.mark.parametrize("split", ["ranges", "rects"])
@pytest.mark.parametrize(("name", "scene"), list(_variants()), ids=lambda v: v
                         if isinstance(v, str) else "")
def test_chunks_change_no_pixel(renderer, name, scene, split, monkeypatch):
    """A frame drawn in chunks is the frame drawn in one submit, bit for bit: chunks of
    triangle ranges (about 8 of them), or (every draw taken as having large triangles) of one
    64×64 tile of one mesh each."""
    whole = renderer.render(scene)
    if split == "ranges":
        monkeypatch.setattr(chunks, "BIG", math.inf)
        triangles = sum(triangle_count(m, scene.base_dir) for m in scene.meshes)
        r = scene.render
        chunk_s = cost.draw_s(scene, r.width * r.height, triangles, r.msaa) / 8
    else:
        monkeypatch.setattr(chunks, "BIG", 0.0)
        monkeypatch.setattr(chunks, "SIDES", (64,))  # transparency parts: tiles of 64 too
        chunk_s = 1e-9
    chunked = renderer.render(scene, timeout_s=600, chunk_s=chunk_s)
    assert chunked.info["chunks"] >= 2
    assert np.array_equal(chunked.color, whole.color)
    for a, b in ((chunked.hdr, whole.hdr), (chunked.depth, whole.depth)):
        assert (a is None) == (b is None)
        if a is not None:
            assert np.array_equal(a, b, equal_nan=True)


def _transparent(mode: str, n_lights: int = 8) -> dict:
    return {"render": {"width": 200, "height": 150, "transparency": mode},
            "lights": lights(n_lights),
            "materials": {"a": {"diffuse": [0.8, 0.2, 0.2, 0.5]},
                          "b": {"diffuse": [0.2, 0.8, 0.2, 0.4]}},
            "meshes": [{"primitive": "sphere", "subdivisions": 3, "material": "a",
                        "transform": {"translate": [-0.4, 0, 0]}},
                       {"primitive": "sphere", "subdivisions": 3, "material": "b",
                        "transform": {"translate": [0.4, 0, 0.3]}},
                       {"primitive": "cube", "size": 3, "transform": {"translate": [0, 0, -2]}}]}


@pytest.mark.parametrize(("mode", "chunk_s"), [("weighted", 8e-4), ("peel:4", 3e-3),
                                               ("exact", 2e-3)])
def test_transparency_parts_change_no_pixel(renderer, mode, chunk_s):
    """Issue 25, item 1: a transparency pass of a frame that may be stopped goes in parts
    (rectangles of tiles, a peel's layers), each submitted and waited for; the image is the
    one-submit image, bit for bit."""
    scene = _transparent(mode)
    whole = renderer.render(scene)
    parts = renderer.render(scene, timeout_s=600, chunk_s=chunk_s)
    assert parts.info["transparency_parts"] >= 4, parts.info
    assert np.array_equal(parts.color, whole.color)


def test_pass_parts_cover_every_pixel_and_step_once_within_the_budget():
    """gpu.chunks.PassParts, whatever the measured times do to its scale: each pixel of the
    rectangle in each step exactly once, one first part and one last; one step of each
    rectangle within the budget it was chosen under (or twice the fixed cost, when that alone
    fills it) unless it is one pixel; each part as many steps as the budget of its moment
    holds."""
    import random

    rng = random.Random(25)
    for _ in range(300):
        rect = (rng.randint(0, 50), rng.randint(0, 50), rng.randint(1, 300), rng.randint(1, 200))
        steps = rng.choice([1, 2, 4, 7])
        fixed = rng.choice([0.0, 1e-4, 1e-3, 0.3])
        meshes = [((rng.randint(0, 200), rng.randint(0, 150), rng.randint(0, 200),
                    rng.randint(0, 150)), rng.uniform(0, 3)) for _ in range(rng.randint(1, 6))]
        pp = chunks.PassParts(rect, steps, fixed, meshes, 0.25)
        cover = np.zeros((rect[3], rect[2], steps), int)
        seen = []
        for part in pp:
            budget = pp.chunk_s / pp.scale
            x, y, w, h = part.rect
            j, e = part.steps or (0, steps)
            cover[y - rect[1]:y - rect[1] + h, x - rect[0]:x - rect[0] + w, j:e] += 1
            unit = w * h == 1
            est = pp._cost
            per_step = est / (e - j)
            if j == 0:  # a new rectangle: one step of it fits the budget it was chosen under
                assert per_step <= max(budget, 2 * fixed) * (1 + 1e-9) or unit, (part, est)
            # as many of its steps as the budget of the moment holds (at least one)
            assert est <= max(budget, per_step) * (1 + 1e-9), (part, est, budget)
            seen.append(part)
            pp.took(rng.uniform(0.01, 1.0) * est)
        assert (cover == 1).all()
        assert [p.first for p in seen].count(True) == 1 and seen[0].first
        assert [p.last for p in seen].count(True) == 1 and seen[-1].last


def test_a_frame_stopped_in_its_transparency_pass_leaves_the_renderer_exact(renderer):
    """A heavy exact-transparency frame (its pass alone estimated far over the limit) stops
    with RenderTimeout, and the next frame is a fresh Renderer's."""
    heavy = _transparent("exact", 64)
    heavy["render"].update(width=1024, height=1024, color="spectral:16")
    with pytest.raises(RenderTimeout):
        renderer.render(heavy, timeout_s=0.3)
    small = _transparent("exact")
    assert np.array_equal(renderer.render(small).color,
                          Renderer(adapter=ADAPTER).render(small).color)
