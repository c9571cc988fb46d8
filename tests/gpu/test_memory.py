"""Repeated frames do not grow the process: the real RSS over many frames of the gallery's
scenes whose lights mix kinds (positional and directional, spot and not) or whose texture has an
alpha mode.  lavapipe (Mesa 22.3) compiles and keeps a new shader variant at every draw whose
branches test a uniform value; the shaders therefore select between light kinds instead of
branching (wgsl/lighting.wgsl incident_light).  Before that, these scenes grew the process by
0.6-3.4 MB a frame (and a chunked frame by 0.7 MB a chunk: 24 GB killed a test run)."""

from __future__ import annotations

import json
from pathlib import Path

import pytest

from wgpu_shade import Renderer, Scene

from ..conftest import ADAPTER

ROOT = Path(__file__).resolve().parents[2]
FRAMES = 150
MAX_GROWTH_KB = 64  # per frame; the leak was 580-3400


def _rss_kb() -> float:
    return int(Path("/proc/self/statm").read_text().split()[1]) * 4


@pytest.mark.parametrize("name", ["several_lights.json", "spotlights.json",
                                  "textures_mipmap.json", "intensity_diagram.json"])
def test_repeated_frames_keep_the_process_size(name):
    path = ROOT / "examples" / "gallery" / name
    d = json.loads(path.read_text())
    d.setdefault("render", {}).update({"width": 32, "height": 32})
    scene = Scene.parse(d, path.parent)
    r = Renderer(adapter=ADAPTER)
    for _ in range(20):
        img = r.render(scene)
    assert img.color[..., :3].std() > 3, "image looks blank"
    growth = []  # two windows: a leak grows both, a one-time allocation (an arena) only one
    for _ in range(2):
        before = _rss_kb()
        for _ in range(FRAMES // 2):
            r.render(scene)
        growth.append((_rss_kb() - before) / (FRAMES // 2))
    assert min(growth) < MAX_GROWTH_KB, f"{name}: {growth} KB a frame"
