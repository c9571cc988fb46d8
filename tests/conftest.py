"""Shared fixtures: one lavapipe Renderer for the session, and image comparison that states
what it leaves out.  There is no skip: without lavapipe the run stops with an error."""

from __future__ import annotations

import os
import sys
from dataclasses import dataclass

import numpy as np
import pytest

from wgpu_shade import Renderer, Scene
from wgpu_shade.reference import render_reference

# The renderer and the "lavapipe not found" error are the plugin's (wgpu_shade/testing), the
# one implementation.  Installed (pip install -e ., as ci/setup.sh does) it comes through its
# pytest11 entry point, loaded before this file is imported; a checkout run without that install
# (PYTHONPATH) loads it here.  Never both: pytest refuses a plugin registered twice.
PLUGIN = "wgpu_shade.testing.pytest_plugin"
pytest_plugins = ["pytester"] + ([] if PLUGIN in sys.modules else [PLUGIN])

# Tests run on lavapipe, the platform; WGPU_SHADE_TEST_ADAPTER=gpu runs them on a real GPU (the
# session renderer through the plugin's --wgpu-shade-adapter, subprocesses through this name).
ADAPTER = os.environ.get("WGPU_SHADE_TEST_ADAPTER", "lavapipe")


def pytest_configure(config: pytest.Config) -> None:
    if config.getoption("wgpu_shade_adapter") is None:
        config.option.wgpu_shade_adapter = ADAPTER


# Markers by test module (pyproject.toml declares them): what a fast run leaves out.  A module
# is `slow` when it takes over ~12 s on a quiet 2-core machine; the rest of the suite runs in
# about a minute:  pytest -m "not slow and not browser and not ray and not service"
MARKED = {
    "browser": ("test_explorer.py", "test_docs_offline.py"),
    "ray": ("test_batch_ray.py", "test_ray_serve.py"),
    "service": ("test_service.py", "test_http.py", "test_schemathesis.py", "test_metrics.py",
                "test_hardening.py", "test_client.py", "test_timeout.py", "test_registry.py",
                "test_pass_registry.py", "test_concurrency.py", "test_user_errors.py"),
    "slow": ("test_tune.py", "test_differential.py", "test_fidelity.py", "test_gallery.py",
             "test_docs.py", "test_properties.py", "test_batch.py", "test_plugin.py",
             "test_memory.py", "test_trust.py", "test_clip_conformance.py",
             "test_opengl_parity.py", "test_startup.py", "test_bounds.py", "test_spectral.py",
             "test_baked.py", "test_against_reference.py", "test_stability.py",
             "test_precision.py", "test_shadows.py", "test_truth.py", "test_batch_bytes.py"),
}


def pytest_collection_modifyitems(items: list[pytest.Item]) -> None:
    for item in items:
        for mark, files in MARKED.items():
            if item.path.name in files:
                item.add_marker(mark)


@pytest.fixture(scope="session")
def renderer(wgpu_renderer: Renderer) -> Renderer:
    return wgpu_renderer


@dataclass
class Comparison:
    max_lsb: int  # over compared pixels
    compared: int
    covered: int  # pixels the reference covers
    excluded_share: float  # covered pixels left out (silhouettes, object boundaries, ...)
    diff: np.ndarray

    def __str__(self) -> str:
        return (f"max {self.max_lsb} LSB over {self.compared} pixels; "
                f"{100 * self.excluded_share:.2f}% of {self.covered} covered pixels left out")


def compare(renderer: Renderer, scene: dict | Scene, edge_px: float = 0.0,
            mask_margin: float = 0.0) -> Comparison:
    """GPU against the float64 reference on the pixels where both see the same surface: both
    cover the pixel centre and agree on its depth to 1e-4 (so silhouette and object-boundary
    pixels count wherever both rasterisers agree on coverage).  With ``edge_px`` it also leaves
    out pixels whose centre lies within that distance of an edge of the visible triangle (flat
    shading's colour jumps there and the GPU snaps vertices to 1/256 pixel); with
    ``mask_margin`` pixels where an alpha-mask test came within that of its cutoff."""
    scene = Scene.parse(scene)
    scene = scene.model_copy(update={"render": scene.render.model_copy(update={"depth": True})})
    gpu = renderer.render(scene)
    ref = render_reference(scene)
    covered = ref.info["mesh_id"] >= 0
    mask = covered & (gpu.depth < 1.0) & (np.abs(gpu.depth - ref.depth) < 1e-4)
    if edge_px > 0:
        mask &= ref.info["edge_distance"] >= edge_px
    if mask_margin > 0:
        mask &= ref.info["mask_margin"] >= mask_margin
    diff = np.abs(gpu.color.astype(int) - ref.color.astype(int)).max(-1)
    n_cov = int(covered.sum())
    return Comparison(int(diff[mask].max()) if mask.any() else 0, int(mask.sum()), n_cov,
                      1 - mask.sum() / max(n_cov, 1), np.where(mask, diff, 0))


DOCS_BUILD_TIMEOUT_S = 600  # a strict build: ~10 s rendering nothing, ~40 s with the cookbook


@pytest.fixture(scope="session")
def site(tmp_path_factory):
    """The documentation site, built once a session with ``mkdocs build --strict`` (a broken
    link, a missing anchor or reference, or a failing generator, such as a cookbook recipe that
    stops working, fails it); tests/test_docs.py and tests/test_docs_offline.py read it."""
    import subprocess
    from pathlib import Path

    root = Path(__file__).resolve().parents[1]
    out = tmp_path_factory.mktemp("site")
    env = {**os.environ, "PYTHONPATH": str(root), "DISABLE_MKDOCS_2_WARNING": "true",
           "NO_MKDOCS_2_WARNING": "1"}
    r = subprocess.run([sys.executable, "-m", "mkdocs", "build", "--strict", "-d", str(out)],
                       cwd=root, env=env, capture_output=True, text=True,
                       timeout=DOCS_BUILD_TIMEOUT_S)
    assert r.returncode == 0, f"mkdocs build --strict failed:\n{r.stdout[-2000:]}\n" \
                              f"{r.stderr[-6000:]}"
    return out
