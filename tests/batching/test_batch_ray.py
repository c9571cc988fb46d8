"""wgpu-shade batch on Ray: a real local cluster (``ray.init(num_cpus=2)``, shared by this
module), real actors with real lavapipe devices; one actor's process SIGKILLed mid-batch."""

from __future__ import annotations

import json
import os
import signal

import pytest
import ray

import wgpu_shade
from wgpu_shade.batching import Limits
from wgpu_shade.batching.ray_executor import RayExecutor

from ..batch_scenes import scene, write_twelve
from .test_batch import check_twelve, expected_png, rows, run_in_thread, wait_for


@pytest.fixture(scope="module")
def cluster():
    ray.init(num_cpus=2, include_dashboard=False, log_to_driver=False)
    try:
        yield ray
    finally:
        ray.shutdown()


def test_ray_batch_of_twelve_one_invalid(cluster, renderer, tmp_path):
    paths = write_twelve(tmp_path / "scenes")
    out = tmp_path / "out"
    ex = RayExecutor(2)
    s = wgpu_shade.batch(tmp_path / "scenes", out, executor=ex)
    assert s.exit_code == 1 and s.rendered == 11 and s.failed == 1
    got = check_twelve(renderer, paths, out)
    assert len({r["worker"] for r in got.values() if r["status"] == "ok"}) == 2
    assert s.max_in_flight <= 2 * Limits().in_flight_per_worker


def test_a_killed_actor_costs_a_retry_not_an_image(cluster, renderer, tmp_path):
    base = tmp_path / "base.json"
    base.write_text(json.dumps(scene(10, "phong", 0.5, size=256, lights=8)))  # ~70 ms each
    out = tmp_path / "out"
    ex = RayExecutor(2)
    ex.start()
    victim = ex.pids()[0]  # asked of the actor: its own os.getpid()
    sets = ["materials.m.shininess=" + ",".join(str(v) for v in range(2, 34, 2))]  # 16 items
    t, box = run_in_thread(lambda: wgpu_shade.batch(base, out, sets=sets, executor=ex))
    wait_for(lambda: len(rows(out)) >= 2, 180, "two rows")
    os.kill(victim, signal.SIGKILL)  # it holds one or two of the 14 left
    t.join(240)
    assert not t.is_alive()
    s = box["result"]
    assert s.exit_code == 0 and s.rendered == 16, [r["error"] for r in s.rows]
    assert len(rows(out)) == 16  # each image once
    retried = [r for r in s.rows if r["attempts"] > 1]  # what the victim held, run again
    assert 1 <= len(retried) <= 2 and all(r["worker"] != f"{r['worker'].split(':')[0]}:{victim}"
                                          for r in retried), retried
    assert victim not in {int(w.rsplit(":", 1)[1]) for w in (r["worker"] for r in s.rows[-4:])}
    assert sorted(p.name for p in out.glob("*.png")) == sorted(r["output"] for r in s.rows)
    for r in s.rows:
        want = wgpu_shade.Scene.parse(base).set("materials.m.shininess",
                                                r["values"]["materials.m.shininess"])
        assert (out / r["output"]).read_bytes() == expected_png(renderer, want)
