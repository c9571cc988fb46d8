"""/metrics by prometheus_client: with `serve --workers 2` every scrape, whichever worker answers
it, adds up the renders of all workers; one worker (and every app the tests make in one process)
keeps its metrics in its own registry."""

from __future__ import annotations

import os
import re
import socket
import subprocess
import sys
from pathlib import Path

import httpx

from wgpu_shade.service import ServiceConfig, create_app
from wgpu_shade.service.metrics import Metrics

from ..conftest import ADAPTER
from .test_service import SMALL, metrics, wait_ready

ROOT = Path(__file__).resolve().parents[2]


def free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def test_apps_in_one_process_have_their_own_metrics():
    apps = [create_app(ServiceConfig()) for _ in range(3)]  # no "Duplicated timeseries"
    a, b = (app.state.metrics for app in apps[:2])
    a.rendered(0.02, 0.01)
    a.failed("timeout")
    text_a, text_b = a.text().decode(), b.text().decode()
    assert re.search(r"^wgpu_shade_renders_total 1\.0$", text_a, re.M)
    assert re.search(r"^wgpu_shade_renders_total 0\.0$", text_b, re.M)
    assert 'wgpu_shade_failures_total{kind="timeout"} 1.0' in text_a
    assert 'wgpu_shade_failures_total{kind="timeout"} 0.0' in text_b
    assert not Metrics().shared  # no PROMETHEUS_MULTIPROC_DIR here


def test_two_workers_every_scrape_adds_up(tmp_path):
    n_renders, n_scrapes = 10, 8
    port = free_port()
    tmp = tmp_path / "tmp"  # the server's temporary files, the metrics directory among them
    tmp.mkdir()
    env = {k: v for k, v in os.environ.items() if k != "PROMETHEUS_MULTIPROC_DIR"}
    env.update(WGPU_SHADE_ADAPTER=ADAPTER, TMPDIR=str(tmp), PYTHONPATH=os.pathsep.join(
        filter(None, [str(ROOT), os.environ.get("PYTHONPATH")])))
    log = (tmp_path / "server.log").open("w+")
    proc = subprocess.Popen([sys.executable, "-m", "wgpu_shade.cli", "serve", "--workers", "2",
                             "--port", str(port), "--no-access-log"],
                            stdout=log, stderr=log, env=env)
    url = f"http://127.0.0.1:{port}"
    try:
        assert list(tmp.glob("wgpu-shade-metrics-*")) or proc.poll() is None
        wait_ready(url, timeout=120)
        assert proc.poll() is None, (tmp_path / "server.log").read_text()
        assert len(list(tmp.glob("wgpu-shade-metrics-*"))) == 1
        for i in range(n_renders):  # a new connection each: the workers share them out
            scene = {**SMALL, "lights": [{"position": [1, 1, 2, 0], "diffuse": [1, i / 10, 1]}]}
            with httpx.Client(base_url=url, timeout=120) as c:
                assert c.post("/render", json=scene).status_code == 200
        with httpx.Client(base_url=url, timeout=30) as c:  # one failure, counted once
            assert c.post("/render", json={"meshes": 3}).status_code == 422
        seen = []
        for _ in range(n_scrapes):
            with httpx.Client(base_url=url, timeout=30) as c:
                m = metrics(c)
            seen.append(m["wgpu_shade_renders_total"])
            assert m['wgpu_shade_request_seconds_bucket{le="+Inf"}'] == n_renders
            assert m["wgpu_shade_render_seconds_count"] == n_renders
            assert m['wgpu_shade_failures_total{kind="invalid_scene"}'] == 1
            assert m["wgpu_shade_queue_depth"] == 0
            assert m["wgpu_shade_renders_in_progress"] == 0
        assert seen == [n_renders] * n_scrapes, seen
    finally:
        proc.terminate()
        proc.wait(60)
        log.close()
    assert not list(tmp.glob("wgpu-shade-metrics-*")), "the metrics directory was left behind"
