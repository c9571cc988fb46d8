"""The rendering service against in-process rendering of the same scene.

    PYTHONPATH=. .venv/bin/python benchmarks/service.py [--requests 100] [--rounds 5]

A 256×256, 5,000-triangle scene (a torus, inline as base64 arrays, 4 point lights, per-fragment
Phong).  *In-process*: ``Renderer.render`` of the scene dict in a loop (dict with numpy arrays
in, numpy image out), plain and after ``gc.freeze()`` (which the service does once it has its
device: scene validation allocates many small objects, and the full collections they trigger
otherwise rescan every long-lived object).  *Service*: ``wgpu-shade serve`` in a subprocess,
POST /render (JSON in, PNG out) from 1, 4 and 16 concurrent keep-alive clients in this process.
Blocks alternate, so that other load on the machine hits all alike.  Latency is per request as
the client sees it.  Writes the markdown table to docs/benchmarks/service.md.
"""

from __future__ import annotations

import argparse
import base64
import gc
import http.client
import json
import os
import platform
import re
import subprocess
import sys
import tempfile
import time
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path

import httpx
import numpy as np

from wgpu_shade import Renderer

ROOT = Path(__file__).resolve().parents[1]


def torus(n: int = 50) -> tuple[np.ndarray, np.ndarray]:
    """An n×n torus grid: n·n vertices, 2·n·n triangles (5,000 for n = 50)."""
    u, v = np.meshgrid(np.linspace(0, 2 * np.pi, n, endpoint=False),
                       np.linspace(0, 2 * np.pi, n, endpoint=False), indexing="ij")
    pos = np.stack([(1 + 0.4 * np.cos(v)) * np.cos(u), (1 + 0.4 * np.cos(v)) * np.sin(u),
                    0.4 * np.sin(v)], -1).reshape(-1, 3).astype(np.float32)
    i, j = np.meshgrid(np.arange(n), np.arange(n), indexing="ij")
    a, b = i * n + j, (i + 1) % n * n + j
    c, d = (i + 1) % n * n + (j + 1) % n, i * n + (j + 1) % n
    faces = np.concatenate([np.stack([a, b, c], -1).reshape(-1, 3),
                            np.stack([a, c, d], -1).reshape(-1, 3)]).astype(np.uint32)
    return pos, faces


def scenes() -> tuple[dict, bytes]:
    """The scene as a dict for the library and as the JSON body for the service."""
    pos, faces = torus()
    common = {"render": {"width": 256, "height": 256, "shading": "phong"},
              "lights": [{"position": p} for p in ([2, 2, 3, 1], [-2, 1, 3, 1], [0, -2, 2, 1],
                                                   [0, 0, 4, 1])],
              "materials": {"m": {"diffuse": [0.7, 0.5, 0.3], "specular": [1, 1, 1],
                                  "shininess": 40}}}
    mesh = {"material": "m", "transform": {"rotate": [35, 1, 0.3, 0]}}
    lib = {**common, "meshes": [{**mesh, "vertices": pos, "faces": faces}]}
    b64 = lambda a: base64.b64encode(a.astype(a.dtype.newbyteorder("<")).tobytes()).decode()  # noqa: E731
    body = {**common, "meshes": [{**mesh, "vertices_b64": b64(pos), "faces_b64": b64(faces)}]}
    return lib, json.dumps(body).encode()


def percentiles(lat: list[float]) -> tuple[float, float]:
    ms = np.asarray(lat) * 1e3
    return float(np.percentile(ms, 50)), float(np.percentile(ms, 99))


def in_process(renderer: Renderer, scene: dict, n: int) -> tuple[float, list[float]]:
    """(renders/s, latencies) of n renders in a row."""
    lat = []
    t0 = time.perf_counter()
    for _ in range(n):
        t = time.perf_counter()
        renderer.render(scene)
        lat.append(time.perf_counter() - t)
    return n / (time.perf_counter() - t0), lat


def start_server(log: Path) -> tuple[subprocess.Popen, str]:
    env = {**os.environ, "PYTHONPATH": os.pathsep.join(filter(None, [str(ROOT),
                                                                     os.environ.get("PYTHONPATH")]))}
    proc = subprocess.Popen([sys.executable, "-m", "wgpu_shade.cli", "serve", "--port", "0",
                             "--no-access-log", "--queue-size", "32"],
                            stdout=log.open("w"), stderr=subprocess.STDOUT, env=env)
    deadline = time.monotonic() + 120
    while not (m := re.search(r"running on http://([\d.]+):(\d+)", log.read_text())):
        if proc.poll() is not None or time.monotonic() > deadline:
            raise SystemExit(f"the server did not start:\n{log.read_text()}")
        time.sleep(0.05)
    url = f"http://{m[1]}:{m[2]}"
    while httpx.get(url + "/readyz").status_code != 200:
        time.sleep(0.05)
    return proc, url


def service(pool: ThreadPoolExecutor, url: str, body: bytes, n: int,
            concurrency: int) -> tuple[float, list[float]]:
    """(renders/s, latencies) of n POST /render from ``concurrency`` keep-alive clients (the
    stdlib's http.client: a light load generator, as it shares the cores with the server)."""
    host, port = url.removeprefix("http://").split(":")

    def client(k: int) -> list[float]:
        conn, out = http.client.HTTPConnection(host, int(port), timeout=120), []
        try:
            for _ in range(k, n, concurrency):
                t = time.perf_counter()
                conn.request("POST", "/render", body, {"Content-Type": "application/json"})
                r = conn.getresponse()
                data = r.read()
                if r.status != 200 or data[:4] != b"\x89PNG":
                    raise RuntimeError(f"{r.status}: {data[:200]!r}")
                out.append(time.perf_counter() - t)
        finally:
            conn.close()
        return out

    t0 = time.perf_counter()
    lat = [x for xs in pool.map(client, range(concurrency)) for x in xs]
    return n / (time.perf_counter() - t0), lat


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--requests", type=int, default=100, help="per block")
    ap.add_argument("--rounds", type=int, default=5)
    ap.add_argument("--out", type=Path, default=ROOT / "docs" / "benchmarks" / "service.md")
    args = ap.parse_args()
    lib, body = scenes()
    renderer = Renderer()
    levels = (1, 4, 16)
    keys = ("in", "frozen", *levels)
    rps: dict = {k: [] for k in keys}
    lat: dict = {k: [] for k in keys}
    with tempfile.TemporaryDirectory() as tmp, ThreadPoolExecutor(max(levels)) as pool:
        proc, url = start_server(Path(tmp) / "server.log")
        try:
            in_process(renderer, lib, 10)  # warm-up: pipelines, connections
            for c in levels:
                service(pool, url, body, 2 * c, c)
            for _ in range(args.rounds):  # alternating blocks: drift in load hits all alike
                for key in keys:
                    if key == "frozen":  # what the service does with its start-up objects
                        gc.collect()
                        gc.freeze()
                    r, ls = (in_process(renderer, lib, args.requests) if key in ("in", "frozen")
                             else service(pool, url, body, args.requests, key))
                    gc.unfreeze()
                    rps[key].append(r)
                    lat[key] += ls
        finally:
            proc.terminate()
            proc.wait(30)
    ratio = lambda k, b: float(np.median(np.divide(rps[k], rps[b])))  # noqa: E731
    names = {"in": "in-process `Renderer.render`", "frozen": "in-process, after `gc.freeze()`"}
    rows = []
    for key in keys:
        p50, p99 = percentiles(lat[key])
        name = names.get(key, "service, POST /render → PNG")
        rows.append(f"| {name} | {1 if key in names else key} | {np.median(rps[key]):.1f} | "
                    f"{p50:.1f} | {p99:.1f} | "
                    + (f"**{ratio(key, 'in'):.2f}**" if key not in names else
                       f"{ratio(key, 'in'):.2f}") + f" | {ratio(key, 'frozen'):.2f} |")
    table = "\n".join([
        "| mode | concurrency | renders/s | p50 ms | p99 ms | ÷ in-process | ÷ frozen |",
        "|---|---:|---:|---:|---:|---:|---:|", *rows])
    text = (f"# Service benchmark\n\n`PYTHONPATH=. .venv/bin/python benchmarks/service.py`\n\n"
            f"256×256, 5,000-triangle torus (inline base64 mesh), 4 point lights, per-fragment "
            f"Phong, PNG out.  {args.rounds} rounds of alternating blocks of {args.requests} "
            f"renders (in-process, in-process with the start-up objects frozen out of the "
            f"garbage collector as the service does, then the service at each concurrency); "
            f"renders/s and ratios are medians over rounds, latencies over all requests.  "
            f"{renderer.info.get('device')}, {os.cpu_count()} cores shared by the server and "
            f"its clients, Python {platform.python_version()}.\n\n{table}\n")
    args.out.parent.mkdir(parents=True, exist_ok=True)
    args.out.write_text(text)
    print(text)


if __name__ == "__main__":
    main()
