"""pyrender's call shape (wgpu_shade.OffscreenRenderer): a pyrender user's script
(examples/pyrender_switch.py) with its one import line changed gives pyrender's silhouette and
depth (pyrender itself run through OSMesa, in a subprocess, as installed by ci/setup.sh), and
the flags behave as pyrender's do."""

from __future__ import annotations

import importlib.util
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from wgpu_shade import OffscreenRenderer, RenderFlags

ROOT = Path(__file__).resolve().parents[1]
SCRIPT = ROOT / "examples" / "pyrender_switch.py"


def run_script(who: str, mesh: Path, out: Path) -> dict[str, np.ndarray]:
    if importlib.util.find_spec("pyrender") is None:
        pytest.fail("pyrender is not installed: ci/setup.sh installs it (pip install --no-deps "
                    "pyrender 'pyglet<2' freetype-py imageio networkx)", pytrace=False)
    done = subprocess.run([sys.executable, str(SCRIPT), who, str(mesh), str(out)],
                          capture_output=True, text=True, timeout=300)
    assert done.returncode == 0, done.stderr[-2000:]
    return dict(np.load(out))


@pytest.mark.parametrize("mesh", ["teapot.obj", "spot.obj"])
def test_a_pyrender_script_switched_by_one_line(tmp_path, mesh):
    path = ROOT / "examples" / "meshes" / mesh
    ours, theirs = (run_script(w, path, tmp_path / f"{w}.npz") for w in ("wgpu", "pyrender"))
    assert ours["color"].shape == theirs["color"].shape == (120, 160, 3)
    assert ours["depth"].dtype == np.float32 and ours["depth"].shape == (120, 160)
    a, b = ours["depth"] > 0, theirs["depth"] > 0  # 0 where nothing, as pyrender
    assert (a & b).sum() / (a | b).sum() >= 0.99  # the same silhouette
    both = a & b
    rel = np.abs(ours["depth"][both] - theirs["depth"][both]) / theirs["depth"][both]
    assert rel.max() < 1e-3  # linear eye depth, within 0.1 %
    # colours alike (the classic model's mapping of the PBR material), not equal
    assert np.abs(ours["color"][both].mean(0) - theirs["color"][both].mean(0)).max() < 12
    assert np.abs(ours["color"][~a].astype(int) - theirs["color"][~b]).max() <= 2  # background


def test_flags_and_any_scene(renderer):
    r = OffscreenRenderer(64, 48, renderer=renderer)
    scene = {"camera": {"eye": [0, 0, 5]}, "lights": [{}], "meshes": [{"primitive": "sphere"}]}
    color, depth = r.render(scene)
    assert color.shape == (48, 64, 3) and color.dtype == np.uint8
    assert depth[0, 0] == 0 and 3.5 < depth[24, 32] < 4.5  # the sphere's front, 4 from the eye
    rgba, _ = r.render(scene, flags=RenderFlags.RGBA)
    assert rgba.shape == (48, 64, 4) and np.array_equal(rgba[..., :3], color)
    only = r.render(scene, flags=RenderFlags.DEPTH_ONLY)
    assert np.array_equal(only, depth)
    flat, _ = r.render(scene, flags=RenderFlags.FLAT)
    assert not np.array_equal(flat, color)
    with pytest.raises(ValueError, match="SHADOWS_DIRECTIONAL"):
        r.render(scene, flags=RenderFlags.SHADOWS_DIRECTIONAL)
    with pytest.raises(ValueError, match="SEG"):
        r.render(scene, seg_node_map={})


def test_image_to_pil(renderer):
    img = renderer.render({"render": {"width": 8, "height": 6}, "meshes": [{"primitive": "cube"}]})
    pil = img.to_pil()
    assert pil.size == (8, 6) and pil.mode == "RGBA"
    assert np.array_equal(np.asarray(pil), img.color)
