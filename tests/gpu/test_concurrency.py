"""A Renderer shared by threads, and Renderers across fork (issue 13, items 12 and 13).

Each scenario runs in a child Python, in its own session: unfixed, the threads abort the
interpreter (SIGABRT in wgpuQueueSubmit) and the forked workers hang for good, and a test must
fail rather than take pytest down with it.  A hung child is killed with its whole process
group (the Pool's workers too)."""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
from pathlib import Path

import pytest

from wgpu_shade.api import ForkedDeviceError as ApiForkedDeviceError
from wgpu_shade.gpu import ForkedDeviceError, NoAdapterError
from wgpu_shade.gpu.device import FORKED

from ..conftest import ADAPTER

ROOT = Path(__file__).resolve().parents[2]

LIGHTS = [{"position": [2, 3, 2, 1], "diffuse": [1, 0.9, 0.8], "quadratic_attenuation": 0.02},
          {"position": [0, 0, 1, 0], "diffuse": [0.2, 0.2, 0.3], "space": "camera"}]
GLASS = {"diffuse": [0.3, 0.6, 1.0], "specular": [1, 1, 1], "shininess": 80, "alpha": 0.4}
CLAY = {"diffuse": [0.8, 0.4, 0.2], "shininess": 4}


def _scene(width: int, height: int, meshes: list[dict], **render) -> dict:
    return {"camera": {"eye": [0, 1.5, 5], "center": [0, 0, 0]}, "lights": LIGHTS,
            "render": {"width": width, "height": height, **render}, "meshes": meshes}


# four frames that differ in size, format, passes and targets, so that concurrent calls would
# trample each other's uniforms, targets and readback buffers
SCENES = [
    _scene(48, 32, [{"primitive": "torus", "material": CLAY}], shading="phong"),
    _scene(40, 40, [{"primitive": "sphere", "material": GLASS, "transform": {
        "translate": [0.4, 0, 0.5]}}, {"primitive": "cube", "material": CLAY}],
        transparency="exact"),
    _scene(36, 28, [{"primitive": "sphere", "subdivisions": 2, "material": CLAY}], hdr=True,
           msaa=4, depth=True, shading="gouraud"),
    _scene(56, 24, [{"primitive": "cube", "material": GLASS}, {"primitive": "torus",
           "material": {**GLASS, "alpha": 0.6}, "transform": {"rotate": [60, 1, 0, 0]}}],
           shading="flat", transparency="peel:4"),
]


def run_child(code: str, *args: str, timeout: float) -> subprocess.CompletedProcess:
    """``python -c code args``, this checkout first on the path; a child past ``timeout`` is
    killed with its process group and the test fails."""
    env = {**os.environ, "WGPU_SHADE_ADAPTER": ADAPTER,
           "PYTHONPATH": os.pathsep.join(filter(None, [str(ROOT), os.environ.get("PYTHONPATH")]))}
    proc = subprocess.Popen([sys.executable, "-c", code, *args], stdout=subprocess.PIPE,
                            stderr=subprocess.PIPE, text=True, env=env, cwd=ROOT,
                            start_new_session=True)
    try:
        out, err = proc.communicate(timeout=timeout)
    except subprocess.TimeoutExpired:
        os.killpg(proc.pid, signal.SIGKILL)
        out, err = proc.communicate()
        pytest.fail(f"the child hung (killed after {timeout} s)\n{out}\n{err[-3000:]}")
    return subprocess.CompletedProcess(proc.args, proc.returncode, out, err)


def _summary(res: subprocess.CompletedProcess) -> dict:
    assert res.returncode == 0, f"exit status {res.returncode}\n{res.stdout}\n{res.stderr[-3000:]}"
    return json.loads(res.stdout.strip().splitlines()[-1])


# -- item 12: one Renderer, four threads ------------------------------------------------------

THREADS = r"""
import json, sys, threading
import numpy as np
from wgpu_shade import Renderer

scenes = json.loads(sys.argv[1])
renderer = Renderer(adapter=sys.argv[2])
alone = [renderer.render(s) for s in scenes]  # sequential: the images to match
start = threading.Barrier(4)
errors, differ, done = [], [], []

def work(k):
    start.wait()  # all four threads begin together
    for j in range(10):
        i = (k + j) % len(scenes)  # at any moment the threads render different scenes
        try:
            img = renderer.render(scenes[i])
        except Exception as e:
            errors.append(f"thread {k} frame {j}: {type(e).__name__}: {e}")
            continue
        for name in ("color", "hdr", "depth"):
            a, b = getattr(img, name), getattr(alone[i], name)
            if (a is None) != (b is None) or (a is not None and not np.array_equal(a, b)):
                differ.append(f"thread {k} frame {j} scene {i}: {name}")
        done.append(1)

threads = [threading.Thread(target=work, args=(k,)) for k in range(4)]
for t in threads:
    t.start()
for t in threads:
    t.join()
print(json.dumps({"renders": len(done), "errors": errors, "differ": differ}))
"""


def test_one_renderer_shared_by_four_threads_gives_the_sequential_images():
    """4 threads x 10 renders of four different scenes on one Renderer: no error, and every
    image (colour, HDR, depth) equal to the same scene rendered alone."""
    got = _summary(run_child(THREADS, json.dumps(SCENES), ADAPTER, timeout=300))
    assert got == {"renders": 40, "errors": [], "differ": []}


# -- item 13: fork -----------------------------------------------------------------------------

FORK_AFTER_DEVICE = r"""
import json, multiprocessing as mp, sys, time
import numpy as np
import wgpu_shade.api
from wgpu_shade.api import ForkedDeviceError, Renderer

scene, adapter = json.loads(sys.argv[1]), sys.argv[2]
parent = Renderer(adapter=adapter)
want = parent.render(scene).color  # the parent has rendered: its device is live

def attempt(how):
    t = time.perf_counter()
    try:
        r = parent if how == "inherited" else Renderer(adapter=adapter)
        r.render(scene)
        outcome = "rendered"
    except ForkedDeviceError as e:
        outcome = str(e)
    return how, outcome, time.perf_counter() - t

with mp.get_context("fork").Pool(2) as pool:  # Linux's default start method up to 3.13
    forked = pool.map(attempt, ["inherited", "new", "inherited", "new"])
with mp.get_context("spawn").Pool(1) as pool:  # the fix the message names
    spawned = pool.apply(wgpu_shade.api.render, (scene,)).color
print(json.dumps({"forked": forked, "spawn_equal": bool(np.array_equal(spawned, want)),
                  "parent_equal": bool(np.array_equal(parent.render(scene).color, want))}))
"""


def test_forked_child_of_a_renderer_fails_at_once_naming_the_fix():
    """After the parent has rendered, a forked Pool worker neither renders with the inherited
    Renderer nor makes a new one: both raise ForkedDeviceError within seconds (unfixed: they
    hang for good).  The spawn start method renders the same image, and the parent's Renderer
    still works."""
    got = _summary(run_child(FORK_AFTER_DEVICE, json.dumps(SCENES[0]), ADAPTER, timeout=180))
    assert [how for how, _, _ in got["forked"]] == ["inherited", "new", "inherited", "new"]
    for how, outcome, seconds in got["forked"]:
        assert outcome == FORKED, (how, outcome)
        assert seconds < 5, (how, seconds)
    assert "spawn" in FORKED and "create the Renderer only after forking" in FORKED
    assert got["spawn_equal"] and got["parent_equal"]


FORK_BEFORE_DEVICE = r"""
import json, multiprocessing as mp, sys
import numpy as np
import wgpu_shade.api
from wgpu_shade import Renderer

scene, adapter = json.loads(sys.argv[1]), sys.argv[2]
with mp.get_context("fork").Pool(1) as pool:  # no device yet: each child makes its own
    child = pool.apply(wgpu_shade.api.render, (scene,)).color
want = Renderer(adapter=adapter).render(scene).color
print(json.dumps({"equal": bool(np.array_equal(child, want))}))
"""


def test_fork_before_any_device_renders_in_the_child():
    """The other fix the message names: a Renderer made only after forking works, and gives
    the parent's image."""
    got = _summary(run_child(FORK_BEFORE_DEVICE, json.dumps(SCENES[0]), ADAPTER, timeout=180))
    assert got == {"equal": True}


def test_forked_device_error_is_a_no_adapter_error_exported_by_the_api():
    """Callers that handle a missing adapter (the CLI's exit 2, the service's 503) handle this
    one too; the class is the same object in wgpu_shade.gpu and wgpu_shade.api."""
    assert ApiForkedDeviceError is ForkedDeviceError
    assert issubclass(ForkedDeviceError, NoAdapterError) and issubclass(ForkedDeviceError,
                                                                        RuntimeError)
