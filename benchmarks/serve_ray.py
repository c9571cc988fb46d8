"""``serve --ray``'s router hop: request latency through Serve's proxy, the router and a render
replica, against a tree before the router (proxy straight to the replica), each in its own
``wgpu-shade serve --ray --replicas 2`` started from its checkout, one after the other.

    PYTHONPATH=. .venv/bin/python benchmarks/serve_ray.py --before /tmp/before [--requests 60]

Per tree: /healthz (no render) and POST /render of a 128² lit sphere (PNG out), sequential
keep-alive requests from this process after 10 warm-up ones; medians and p90 in ms.  Prints a
markdown table (docs/guides/batch.md quotes it)."""

from __future__ import annotations

import argparse
import os
import signal
import socket
import statistics
import subprocess
import sys
import time
from pathlib import Path

import httpx

ROOT = Path(__file__).resolve().parents[1]
SCENE = {"render": {"width": 128, "height": 128}, "camera": {"eye": [0, 0, 4]},
         "lights": [{"position": [1, 1, 2, 0]}],
         "meshes": [{"primitive": "sphere", "subdivisions": 3}]}


def _port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def measure(tree: Path, requests: int) -> dict[str, list[float]]:
    port = _port()
    proc = subprocess.Popen(
        [sys.executable, "-m", "wgpu_shade.cli", "serve", "--ray", "--replicas", "2",
         "--port", str(port)], env={**os.environ, "PYTHONPATH": str(tree)}, cwd=tree,
        start_new_session=True, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    url = f"http://127.0.0.1:{port}"
    try:
        deadline = time.monotonic() + 240
        with httpx.Client(base_url=url, timeout=60) as c:
            while True:
                try:
                    if c.get("/readyz").status_code == 200:
                        break
                except httpx.TransportError:
                    pass
                assert time.monotonic() < deadline, "serve --ray did not start"
                time.sleep(0.5)
            out: dict[str, list[float]] = {"healthz": [], "render": []}
            for k in range(10 + requests):
                for name, call in (("healthz", lambda: c.get("/healthz")),
                                   ("render", lambda: c.post("/render", json=SCENE))):
                    t = time.perf_counter()
                    r = call()
                    ms = 1e3 * (time.perf_counter() - t)
                    assert r.status_code == 200, (name, r.status_code, r.text[:200])
                    if k >= 10:
                        out[name].append(ms)
            return out
    finally:
        os.killpg(proc.pid, signal.SIGTERM)
        try:
            proc.wait(60)
        except subprocess.TimeoutExpired:
            os.killpg(proc.pid, signal.SIGKILL)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--before", type=Path, required=True)
    ap.add_argument("--requests", type=int, default=60)
    args = ap.parse_args()
    rows = []
    for label, tree in (("before (proxy → replica)", args.before.resolve()),
                        ("router (proxy → router → replica)", ROOT)):
        got = measure(tree, args.requests)
        rows.append((label, {k: (statistics.median(v), statistics.quantiles(v, n=10)[-1])
                             for k, v in got.items()}))
    print("| path | /healthz median | p90 | /render 128² median | p90 |\n|---|---:|---:|---:|---:|")
    for label, v in rows:
        print(f"| {label} | {v['healthz'][0]:.1f} | {v['healthz'][1]:.1f} | "
              f"{v['render'][0]:.1f} | {v['render'][1]:.1f} |")
    print(f"load average {os.getloadavg()[0]:.1f} ({os.cpu_count()} CPUs)")


if __name__ == "__main__":
    main()
