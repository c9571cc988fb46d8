"""The benchmarks' measuring tools measure what they say.  Four had broken unseen: the
transparency bisect's shader variants all compiled the shipped shaders once the renderer read
its sources once a process (every variant then timed the same frame, 0 LSB apart), and its
fallback variants narrowed a feature set the renderer no longer read after it started; frame_stats
and first_steps called internals that had moved; explorer's client lacked the header the
service came to require.  Each is run here for real, briefly, on lavapipe."""

from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

import wgpu_shade.gpu.renderer as gpu_renderer
from benchmarks import floor_minimal, frame_stats
from benchmarks import transparency_bisect as bisect
from tests.oit_scenes import layers
from wgpu_shade.gpu import shaders


def _variant(name: str) -> bisect.Variant:
    return next(v for v in bisect.VARIANTS["exact"] if v.name.startswith(name))


def test_a_bisect_variant_renders_its_own_shaders_and_the_next_the_shipped_ones():
    scene = layers(4, 0.5, 48, "exact")
    _, shipped = bisect.renderer_for(bisect.Variant("as it is"), scene)
    _, trivial = bisect.renderer_for(_variant("lighting: a trivial one"), scene)
    _, again = bisect.renderer_for(bisect.Variant("as it is"), scene)
    assert shipped[..., :3].max() > 0 and shipped[..., :3].min() < 255  # a picture, not a blank
    assert np.abs(trivial.astype(int) - shipped.astype(int)).max() > 16  # the patch took effect
    assert np.array_equal(again, shipped)  # and did not outlive its variant


def test_a_bisect_fallback_variant_takes_the_fallback_and_draws_the_same_bits():
    scene = layers(4, 0.5, 48, "exact")
    fast, shipped = bisect.renderer_for(bisect.Variant("as it is"), scene)
    plain, fallback = bisect.renderer_for(_variant("collect: both fallbacks"), scene)
    for r, wide in ((fast, True), (plain, False)):
        src = shaders.mesh_source("f32", False, r.draws.shader_parts)
        assert ("subgroupExclusiveAdd" in src) == ("nodes: array<u64>" in src) == wide
    assert np.array_equal(fallback, shipped)


def test_frame_stats_counts_ours_and_the_floors_invocations_alike(monkeypatch):
    monkeypatch.setattr(gpu_renderer, "OPTIONAL_FEATURES",
                        gpu_renderer.OPTIONAL_FEATURES + ("pipeline-statistics-query",))
    renderer = gpu_renderer.Renderer()
    probe = frame_stats.Probe(renderer.device)
    ours = frame_stats.ours(renderer, probe, floor_minimal.scene("back"))
    floor = frame_stats.floor(floor_minimal.FloorMinimal(renderer.device, "back"), probe)
    assert ours["fragment-shader-invocations"] > 100_000
    assert ours == floor


ROOT = Path(__file__).resolve().parent.parent
# scripts that read the package's internals or its service, in modes that write nothing
SMOKE_RUNS = {
    "core": ["--quick", "--headline-only", "--no-peers"],
    "values_bisect": ["--blocks", "1", "--frames", "1"],
    "meshes": ["--quick", "--counts", "10"],
    "memory_soak": ["--frames", "10", "--every", "5", "--quick"],
    "first_steps": ["--repeats", "1", "--triangles", "1000"],
    "startup": ["--quick"],
}


@pytest.mark.slow
@pytest.mark.parametrize("script", sorted(SMOKE_RUNS))
def test_a_benchmark_script_still_runs(script):
    """Each of these had, or could get, a call into an internal that a refactor moved: run it
    for real, briefly, in its own process."""
    run = subprocess.run([sys.executable, str(ROOT / "benchmarks" / f"{script}.py"),
                          *SMOKE_RUNS[script]], cwd=ROOT, capture_output=True, text=True,
                         env={**os.environ, "PYTHONPATH": str(ROOT)}, timeout=600)
    assert run.returncode == 0, run.stderr[-3000:]
