"""Time to first image (issue 14): what a new process's first render no longer pays for, each
cut checked to give the same result as what it replaced.  (No timings here: the time is
measured by benchmarks/startup.py.)"""

from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parent.parent


def test_icosphere_is_trimeshs_bit_for_bit():
    """The numpy icosphere (no trimesh import) is trimesh.creation.icosphere's, every bit of
    every vertex and the same faces in the same order, unit-normalised as before."""
    import trimesh

    from wgpu_shade.assets.geometry import _icosphere

    for s in range(7):
        m = trimesh.creation.icosphere(subdivisions=s, radius=1.0)
        v = np.asarray(m.vertices, np.float64)
        v = v / np.linalg.norm(v, axis=1, keepdims=True)
        ours_v, ours_f = _icosphere(s)
        assert ours_v.tobytes() == v.tobytes(), f"subdivisions={s}: vertices differ"
        assert ours_f.dtype == np.int64 and np.array_equal(ours_f, m.faces), f"s={s}: faces"


def test_importing_the_library_leaves_the_collector_alone():
    """``import wgpu_shade`` (a new process) does not touch the caller's cyclic collector:
    on stays on, off stays off, nothing is frozen or unfrozen, and while it imports an enabled
    collector keeps running (it is not paused for the import)."""
    code = ("import gc, json, sys; gc.disable() if sys.argv[1] == 'off' else None; "
            "x = [[] for _ in range(1000)]; gc.freeze() if sys.argv[1] == 'frozen' else None; "
            "before = [gc.isenabled(), gc.get_freeze_count()]; runs = []; "
            "gc.callbacks.append(lambda phase, info: runs.append(phase)); "
            "import wgpu_shade, wgpu_shade.cli; "
            "print(json.dumps([before, [gc.isenabled(), gc.get_freeze_count()], "
            "runs.count('start')]))")
    env = {**os.environ, "PYTHONPATH": str(ROOT)}
    for state in ("on", "off", "frozen"):
        p = subprocess.run([sys.executable, "-c", code, state], env=env, capture_output=True,
                           text=True, timeout=120)
        assert p.returncode == 0, p.stderr
        before, after, collections = json.loads(p.stdout.strip().splitlines()[-1])
        assert before[0] == (state != "off") and (before[1] > 0) == (state == "frozen"), state
        if state == "frozen":  # still frozen (some of the frozen objects may die meanwhile)
            assert after[0] and 0 < after[1] <= before[1], (state, before, after)
        else:
            assert after == before, state
        assert (collections > 0) == (state != "off"), (state, collections)


def test_the_console_script_renders_the_pixels_of_renderer_render(tmp_path, renderer):
    """``wgpu-shade render`` (``cli.run``, which turns the collector off for its own process)
    in a new process gives the pixels ``Renderer.render`` gives here."""
    from PIL import Image

    from wgpu_shade.cli import default_scene

    out = tmp_path / "out.png"
    code = "import sys; from wgpu_shade.cli import run; sys.exit(run())"  # the console script
    env = {**os.environ, "PYTHONPATH": str(ROOT)}
    p = subprocess.run([sys.executable, "-c", code, "render", "-o", str(out), "--width", "160",
                        "--height", "100"], env=env, capture_output=True, text=True,
                       timeout=180)
    assert p.returncode == 0, p.stderr
    scene = default_scene().update({"render.width": 160, "render.height": 100})
    here = renderer.render(scene).color
    assert here.std() > 10  # a lit scene, not a blank image
    assert np.array_equal(np.asarray(Image.open(out)), here)


def test_a_render_imports_only_what_it_needs(tmp_path):
    """``wgpu-shade render`` (a new process, the default scene) does not import trimesh, scipy,
    the reference renderer, the gallery or the service; the image is the one it was."""
    out = tmp_path / "out.png"
    code = ("import sys, json; from wgpu_shade.cli import main; main(['render', '-o', "
            f"{str(out)!r}]); print(json.dumps(sorted(sys.modules)))")
    env = {**os.environ, "PYTHONPATH": str(ROOT)}
    p = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, env=env,
                       timeout=120, check=True)
    mods = set(json.loads(p.stdout.strip().splitlines()[-1]))
    for name in ("trimesh", "scipy", "wgpu_shade.reference", "wgpu_shade.gallery",
                 "wgpu_shade.service", "fastapi"):
        assert name not in mods, f"{name} imported by a plain render"
    assert out.stat().st_size > 10_000  # a real image (the default scene is not blank)


def test_cli_serve_and_gallery_still_parse():
    """Their arguments are added only for their own command, and still are."""
    env = {**os.environ, "PYTHONPATH": str(ROOT)}
    for cmd, flag in (("serve", "--port"), ("gallery", "--size")):
        p = subprocess.run([sys.executable, "-m", "wgpu_shade.cli", cmd, "--help"],
                           capture_output=True, text=True, env=env, timeout=60)
        assert p.returncode == 0 and flag in p.stdout, p.stderr
