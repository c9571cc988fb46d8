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


_BUDGET_RUN = """
import json, random, sys
from pathlib import Path
from wgpu_shade import Renderer, Scene, SceneError
from wgpu_shade.testing import scenes

def rss():
    return int(Path("/proc/self/statm").read_text().split()[1]) * 4096

budget = json.loads(sys.argv[1])
r = Renderer(memory_bytes=budget)
rng, out, over = random.Random(31), [], 0
for k in range(45):
    try:
        r.render(Scene.parse(scenes.random_scene(rng)))
    except SceneError:
        pass
    if budget is not None and r.memory.nbytes > budget:
        over += 1
    if k in (14, 44):
        out.append(rss())
print(json.dumps({"rss": out, "over": over, "compiled": r.pipelines_compiled,
                  "evictions": r.memory.evictions}))
"""


@pytest.mark.slow
def test_the_memory_budget_holds_the_process_size():
    """45 random scenes (every kind of pipeline) in a process of their own, the RSS read from
    /proc after frames 15 and 45: with a 32 MiB budget the caches stay within it after every
    frame and the process grows by less than the budget and 48 MiB (the allocator's slack);
    without one, the same scenes grow it by more than 100 MiB (2.3-2.75 MiB a pipeline)."""
    import subprocess
    import sys

    def run(budget: int | None) -> dict:
        r = subprocess.run([sys.executable, "-c", _BUDGET_RUN, json.dumps(budget)],
                           capture_output=True, text=True, timeout=900, cwd=ROOT,
                           env={**__import__("os").environ, "PYTHONPATH": str(ROOT)})
        assert r.returncode == 0, r.stderr[-2000:]
        return json.loads(r.stdout.strip().splitlines()[-1])

    budget = 32 << 20
    bounded, free = run(budget), run(None)
    assert bounded["over"] == 0 and bounded["evictions"] > 0, bounded
    grown = bounded["rss"][1] - bounded["rss"][0]
    assert grown < budget + (48 << 20), f"grew {grown >> 20} MiB under a 32 MiB budget"
    assert free["rss"][1] - free["rss"][0] > 100 << 20, free  # the check can fail
