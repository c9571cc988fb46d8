"""``wgpu-shade serve --ray --replicas 2``: a real Ray Serve deployment in a subprocess (its
own local Ray cluster), 20 concurrent requests, images compared with the library's."""

from __future__ import annotations

import io
import os
import signal
import socket
import subprocess
import sys
import threading
import time
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path

import httpx
import numpy as np
import pytest
from PIL import Image as PILImage

from wgpu_shade import Scene

from ..batch_scenes import scene

ROOT = Path(__file__).resolve().parents[2]
START_S = 240  # a cold Ray cluster, Serve's controller and proxy, two devices (2 loaded cores)


def free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


@pytest.fixture(scope="module")
def served():
    port = free_port()
    proc = subprocess.Popen(
        [sys.executable, "-m", "wgpu_shade.cli", "serve", "--ray", "--replicas", "2",
         "--port", str(port), "--max-pixels", str(96 * 96), "--queue-size", "4"],
        env={**os.environ, "PYTHONPATH": str(ROOT)}, start_new_session=True,
        stdout=subprocess.DEVNULL, stderr=subprocess.PIPE)
    url = f"http://127.0.0.1:{port}"
    try:
        deadline, ok = time.monotonic() + START_S, 0
        while ok < 6:  # both replicas ready: several replies in a row from whichever answers
            assert proc.poll() is None, proc.stderr.read().decode()[-3000:]
            assert time.monotonic() < deadline, f"serve --ray not ready in {START_S} s"
            try:
                ok = ok + 1 if httpx.get(url + "/readyz", timeout=5).status_code == 200 else 0
            except httpx.TransportError:
                ok = 0
            time.sleep(0.5)
        yield url
    finally:
        os.killpg(proc.pid, signal.SIGTERM)
        try:
            proc.wait(60)
        except subprocess.TimeoutExpired:
            os.killpg(proc.pid, signal.SIGKILL)
            proc.wait(10)


def test_twenty_concurrent_requests_on_two_replicas(served, renderer):
    scenes = [scene(4 + 20 * (i % 5), ("flat", "gouraud", "phong")[i % 3], (i % 5) / 4)
              for i in range(20)]
    with httpx.Client(base_url=served, timeout=120) as client, ThreadPoolExecutor(20) as pool:
        replies = list(pool.map(lambda s: client.post("/render", json=s), scenes))
    codes = [r.status_code for r in replies]
    assert set(codes) <= {200, 503}, codes
    assert codes.count(200) >= 2, codes
    for s, r in zip(scenes, replies, strict=True):
        if r.status_code == 503:
            assert r.json()["error"] == "overloaded" and "retry-after" in r.headers
            continue
        got = np.asarray(PILImage.open(io.BytesIO(r.content)).convert("RGBA"))
        want = renderer.render(Scene.parse(s)).color
        assert np.array_equal(got, want), s
        assert r.headers["x-image-size"] == "64x64"
    assert len({r.content for r in replies if r.status_code == 200}) > 1


def test_same_limits_and_errors(served):
    with httpx.Client(base_url=served, timeout=60) as client:
        big = client.post("/render", json=scene(10, "phong", 0.5, size=128))
        assert big.status_code == 422
        assert big.json()["error"] == "limit_exceeded" and big.json()["limit"] == "max_pixels"
        bad = scene(10, "phong", 0.5)
        bad["render"]["shading"] = "bogus"
        r = client.post("/render", json=bad)
        assert r.status_code == 422 and r.json()["error"] == "invalid_scene"
        assert "render.shading" in r.json()["detail"]
        assert client.get("/nowhere").json()["error"] == "not_found"


def _sample(text: str, name: str) -> float:
    from prometheus_client.parser import text_string_to_metric_families

    for fam in text_string_to_metric_families(text):
        for s in fam.samples:
            labels = ",".join(f'{k}="{v}"' for k, v in s.labels.items())
            if name in (s.name, f"{s.name}{{{labels}}}"):
                return s.value
    raise AssertionError(f"{name} not in /metrics")


def test_metrics_add_up_across_the_replicas(served):
    """The endpoint a Prometheus server scrapes, /metrics on Serve's proxy: whichever replica
    answers, it reads every replica's counts added up (immediately: each reply's counts reach
    the hub before the reply does, so no export interval is waited for)."""
    with httpx.Client(base_url=served, timeout=120) as client, ThreadPoolExecutor(2) as pool:
        base = _sample(client.get("/metrics").text, "wgpu_shade_renders_total")
        scenes = [scene(4 + 8 * i, "phong", 0.5) for i in range(8)]
        codes = [r.status_code for r in pool.map(lambda s: client.post("/render", json=s),
                                                 scenes)]
        reads = [client.get("/metrics").text for _ in range(6)]
    assert codes == [200] * 8, codes
    assert [_sample(t, "wgpu_shade_renders_total") for t in reads] == [base + 8] * 6
    assert all(_sample(t, 'wgpu_shade_replicas{state="live"}') == 2 for t in reads)
    counts = [_sample(t, "wgpu_shade_request_seconds_count") for t in reads]
    assert len(set(counts)) == 1 and counts[0] >= 8  # histograms add up too


def in_flight_scene(size: int) -> dict:
    """A render that takes a while (64 lights, 10,240 triangles: ~50 ms at 96² here)."""
    s = scene(4, "phong", 0.5, size=size, lights=64)
    s["meshes"][0]["subdivisions"] = 6
    return s


def through_a_loss(url: str, body: dict, lose, clients: int = 8) -> list[httpx.Response]:
    """``clients`` threads post ``body`` back to back (every replica busy, whatever the
    machine's speed) while ``lose()`` takes a replica away once 2 × ``clients`` replies came
    back; they stop 2 × ``clients`` replies after it.  Every reply, each within its timeout
    (a hang fails the test), then 4 more posted one at a time."""
    replies: list[httpx.Response] = []
    lost_at: list[int] = []
    done = threading.Event()

    def post_until_done() -> None:
        with httpx.Client(base_url=url, timeout=120) as c:
            while not done.is_set():
                replies.append(c.post("/render", json=body))

    with ThreadPoolExecutor(clients) as pool:
        futures = [pool.submit(post_until_done) for _ in range(clients)]
        deadline = time.monotonic() + 300
        while not lost_at or len(replies) < lost_at[0] + 2 * clients:
            assert time.monotonic() < deadline and not any(f.done() for f in futures), \
                [f.exception() for f in futures if f.done()]
            if not lost_at and len(replies) >= 2 * clients:
                lose()
                lost_at.append(len(replies))
            time.sleep(0.01)
        done.set()
        for f in futures:
            f.result(timeout=150)
    with httpx.Client(base_url=url, timeout=120) as c:
        return replies + [c.post("/render", json=body) for _ in range(4)]


def check_a_loss(replies: list[httpx.Response]) -> None:
    """Each answer an image, or a JSON 503 (lost twice, or the other replica's queue full
    with the retries), never a 500; some sent again (``x-retries``: the loss held requests);
    the last 4, one at a time after it, images."""
    codes = [r.status_code for r in replies]
    assert all(c in (200, 503) for c in codes), codes
    for r in replies:
        if r.status_code == 503:
            assert r.json()["error"] in ("unavailable", "overloaded"), r.json()
            assert "retry-after" in r.headers
    assert any("x-retries" in r.headers for r in replies), "no request was held by the loss"
    assert codes[-4:] == [200] * 4, codes[-4:]


def _replica_pids() -> list[int]:
    """The render replicas' processes (Ray names them ``ray::ServeReplica:<app>:<deployment>``;
    the router is another deployment)."""
    pids = []
    for d in Path("/proc").iterdir():
        if d.name.isdigit():
            try:
                cmd = (d / "cmdline").read_bytes()
            except OSError:
                continue
            if cmd.startswith(b"ray::ServeReplica:wgpu-shade:render"):
                pids.append(int(d.name))
    return pids


def test_a_lost_replica_costs_a_retry_and_the_other_serves_on(served):
    """One replica's process SIGKILLed under a steady load: each request gets its image (the
    router sends what the lost replica held to the other one) or a JSON 503, never the
    proxy's 500 and never a hang; the requests after it are served (by the other replica, and
    by the one Serve starts again).  Runs last in the module: the deployment is one replica
    short for a while."""
    pids = _replica_pids()
    assert len(pids) == 2, pids
    check_a_loss(through_a_loss(served, in_flight_scene(96),
                                lambda: os.kill(pids[0], signal.SIGKILL)))
