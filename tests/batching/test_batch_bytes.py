"""A batch's in-flight bound in bytes (``Limits.max_in_flight_bytes``): what the items sent and
not yet written hold together, their inline meshes and their files at most (work.task_bytes),
whatever the worker count; one item goes whatever its size.  Checked on the admission
bookkeeping, on local workers and on a real local Ray cluster, with a sweep of large EXR files
whose driver peak RSS (its private memory, RssAnon) is sampled from /proc during the run."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

import wgpu_shade
from wgpu_shade.batching import Limits, LocalExecutor
from wgpu_shade.batching.executor import Retries
from wgpu_shade.batching.work import Task, task_bytes
from wgpu_shade.encode import FORMATS
from wgpu_shade.scene import Scene

from ..batch_scenes import scene

MiB = 1 << 20


def _task(key: int, size: int, fmt: str = "exr32", vertices: int = 0) -> Task:
    d = scene(2, "phong", 0.5, size=size)
    if vertices:
        d["meshes"] = [{"vertices": np.zeros((vertices, 3)).tolist(),
                        "faces": [[0, 1, 2]] * max(1, vertices // 3)}]
    return Task(key, Scene.parse(d).update({"render.hdr": True}), fmt, None)


def test_an_items_bytes_are_its_inputs_and_its_file_at_most():
    t = _task(0, 1024)
    assert task_bytes(t) == FORMATS["exr32"].max_bytes(1024, 1024) == 20 * MiB + (1 << 16)
    heavy = _task(0, 1024, vertices=30_000)
    assert task_bytes(heavy) - task_bytes(t) == 30_000 * 3 * 8 + 10_000 * 3 * 8  # float64, int64


def test_admission_holds_what_the_budget_has_no_room_for():
    tasks = [_task(k, 256, "png") for k in range(5)]  # 256 KiB + 64 KiB each
    one = task_bytes(tasks[0])
    q = Retries(tasks, 3, max_bytes=int(2.5 * one))
    sent = [q.admit(), q.admit()]
    assert all(sent) and q.admit() is None and q.bytes == 2 * one  # no room for a third
    q.outcome(sent[0], None)
    third = q.admit()
    assert third is not None and third.key == 2 and q.max_seen_bytes == 2 * one
    q.failed(sent[1], "died")  # a retry leaves the budget, then comes back first
    assert q.admit().key == 1
    big = Retries([_task(0, 2048)], 3, max_bytes=1)
    assert big.admit() is not None  # one item goes whatever its size


def _sweep(tmp_path: Path, n: int, size: int) -> tuple[Path, list[str]]:
    base = tmp_path / "base.json"
    base.write_text(json.dumps(scene(2, "phong", 0.5, size=size)))
    return base, ["materials.m.shininess=" + ",".join(str(4 + 4 * k) for k in range(n))]


def test_local_workers_send_only_what_the_budget_holds(renderer, tmp_path):
    base, sets = _sweep(tmp_path, 6, 512)
    one = FORMATS["exr32"].max_bytes(512, 512)
    loose = wgpu_shade.batch(base, tmp_path / "loose", sets=sets, format="exr32",
                             executor=LocalExecutor(2))
    tight = wgpu_shade.batch(base, tmp_path / "tight", sets=sets, format="exr32",
                             executor=LocalExecutor(2, Limits(max_in_flight_bytes=one + 1)))
    assert loose.exit_code == tight.exit_code == 0 and tight.rendered == 6
    assert loose.max_in_flight == 2 and loose.max_in_flight_bytes == 2 * one
    assert tight.max_in_flight == 1 and tight.max_in_flight_bytes == one
    for a, b in zip(loose.rows, tight.rows, strict=True):  # the same files, byte for byte
        assert a["sha256"] == b["sha256"] and a["bytes"] <= one


def _rss_anon() -> int:
    """This process's private resident memory (RssAnon): its own heap, not the Ray object
    store's shared pages it maps while reading results (RssShmem, the store's memory)."""
    for line in Path("/proc/self/status").read_text().splitlines():
        if line.startswith("RssAnon:"):
            return int(line.split()[1]) * 1024
    raise AssertionError("no RssAnon in /proc/self/status")


class PeakRss:
    """The peak of :func:`_rss_anon` while the block runs, sampled every 5 ms."""

    def __enter__(self) -> PeakRss:
        import threading

        self.start, self.peak, self._stop = _rss_anon(), 0, threading.Event()

        def sample() -> None:
            while not self._stop.wait(0.005):
                self.peak = max(self.peak, _rss_anon())

        self._thread = threading.Thread(target=sample, daemon=True)
        self._thread.start()
        return self

    def __exit__(self, *exc) -> None:
        self._stop.set()
        self._thread.join()
        self.peak = max(self.peak, _rss_anon())

    @property
    def grown(self) -> int:
        return self.peak - self.start


@pytest.mark.ray
def test_ray_batch_of_large_files_keeps_the_drivers_peak_rss_bounded(tmp_path):
    """12 float .npy files of 1024² (16 MiB each, uncompressed) on 2 actors that could hold 4:
    with a 40 MiB budget at most 2 are in flight, and the driver's peak RSS grows by less than
    the budget and one file more (the results are written as they come)."""
    import ray

    from wgpu_shade.batching.ray_executor import RayExecutor

    base, sets = _sweep(tmp_path, 12, 1024)
    one = FORMATS["hdr"].max_bytes(1024, 1024)
    budget = 40 * MiB
    ray.init(num_cpus=2, include_dashboard=False, log_to_driver=False)
    try:
        ex = RayExecutor(2, Limits(max_in_flight_bytes=budget, in_flight_per_worker=2))
        ex.start()
        with PeakRss() as rss:
            s = wgpu_shade.batch(base, tmp_path / "out", sets=sets, format="hdr", executor=ex)
        grown = rss.grown
    finally:
        ray.shutdown()
    assert s.exit_code == 0 and s.rendered == 12, [r["error"] for r in s.rows]
    assert s.max_in_flight == 2 and s.max_in_flight_bytes == 2 * one <= budget
    written = [r["bytes"] for r in s.rows]
    assert all(16 * MiB <= b <= one for b in written), written  # the estimate holds
    assert grown < budget + one, f"the driver's peak RSS grew {grown / MiB:.0f} MiB"


@pytest.mark.ray
def test_a_lost_node_loses_no_image(tmp_path, renderer):
    """A two-node cluster (ray.cluster_utils.Cluster: a head and a node of 1 CPU each), one
    actor on each, and a spare node of 1 CPU added once they are up; the node is removed
    partway through 60 scenes, once both actors have drawn.  Its actor comes back on the
    spare, its items are retried there, and every image arrives once, byte for byte the
    local run's; the manifest has 60 ok rows and the exit code is 0."""
    import ray
    from ray.cluster_utils import Cluster

    from wgpu_shade.batching.ray_executor import RayExecutor

    from .test_batch import rows, run_in_thread, wait_for

    base = tmp_path / "base.json"
    base.write_text(json.dumps(scene(2, "phong", 0.5, size=96, lights=4)))
    sets = ["materials.m.shininess=" + ",".join(str(2 + k) for k in range(60))]
    local = wgpu_shade.batch(base, tmp_path / "local", sets=sets, executor=LocalExecutor(0))
    # a CPU a node: the two actors cannot both land on the head (SPREAD alone is best effort)
    cluster = Cluster(initialize_head=True, head_node_args={"num_cpus": 1})
    node = cluster.add_node(num_cpus=1)
    ray.init(address=cluster.address, include_dashboard=False, log_to_driver=False)
    try:
        ex = RayExecutor(2)
        ex.start()
        cluster.add_node(num_cpus=1)  # where the lost node's actor comes back
        out = tmp_path / "ray"
        t, box = run_in_thread(lambda: wgpu_shade.batch(base, out, sets=sets, executor=ex))
        # (both actors have drawn: the lost one's process is then one of the workers seen)
        wait_for(lambda: len(rows(out)) >= 10
                 and len({r["worker"] for r in rows(out).values()}) >= 2, 240,
                 "ten rows, from both actors")
        cluster.remove_node(node)  # the node and its actor's process, mid-batch
        t.join(600)
        assert not t.is_alive(), "the batch did not finish after the node was lost"
    finally:
        ray.shutdown()
        cluster.shutdown()
    s = box["result"]
    assert s.exit_code == 0 and s.rendered == 60, [r["error"] for r in s.rows if r["error"]]
    got = rows(out)
    assert len(got) == 60 and all(r["status"] == "ok" for r in got.values())
    assert {r["name"]: r["sha256"] for r in s.rows} == {r["name"]: r["sha256"]
                                                        for r in local.rows}
    # both actors drew, and the lost one came back as a new process (a third worker id);
    # what it held when the node went was drawn again
    assert len({r["worker"] for r in s.rows}) >= 3, {r["worker"] for r in s.rows}
    assert any(r["attempts"] > 1 for r in s.rows)
