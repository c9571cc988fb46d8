"""What the explorer waits for: POST /render and POST /reference of gallery figures, as the page
sends them (the figure's scene at the page's default 256 px longer side; a mesh figure as
multipart with its files), against a ``wgpu-shade serve`` subprocess on 127.0.0.1.

    PYTHONPATH=. .venv/bin/python benchmarks/explorer.py [--repeats 7]

Rounds alternate over the figures, so that other load on the machine hits all alike; medians
over the repeats (after one warm-up each, which compiles the pipelines).  Round trip: as the
client sees it (JSON in, PNG out); device: the reply's X-Render-Time-Ms.  Reference: the whole
/reference call (the device render, the float64 reference, the difference PNG).
"""

from __future__ import annotations

import argparse
import json
import os
import re
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import httpx

ROOT = Path(__file__).resolve().parents[1]
FIGURES = ["shading_phong", "spotlights", "phong_decomposition", "mesh_cornell",
           "intensity_diagram"]
SIDE = 256


def start_server(log: Path) -> tuple[subprocess.Popen, str]:
    env = {**os.environ, "PYTHONPATH": str(ROOT)}
    proc = subprocess.Popen([sys.executable, "-m", "wgpu_shade.cli", "serve", "--port", "0",
                             "--no-access-log"], stdout=log.open("w"), stderr=subprocess.STDOUT,
                            env=env)
    deadline = time.monotonic() + 60
    while not (m := re.search(r"running on (http://127\.0\.0\.1:\d+)", log.read_text())):
        assert proc.poll() is None and time.monotonic() < deadline, log.read_text()
        time.sleep(0.05)
    while httpx.get(m[1] + "/readyz").status_code != 200:
        time.sleep(0.05)
    return proc, m[1]


def request(fig: dict, files: dict[str, bytes]) -> dict:
    """The page's request for ``fig``: JSON, or multipart with the files it names."""
    scene = json.loads(json.dumps(fig["scene"]))
    r = scene.setdefault("render", {})
    w, h = r.get("width", 512), r.get("height", 512)
    k = SIDE / max(w, h)
    r["width"], r["height"] = max(1, round(w * k)), max(1, round(h * k))
    if not fig["files"]:
        return {"json": scene}
    return {"data": {"scene": json.dumps(scene)},
            "files": [("files", (n, files[n])) for n in fig["files"]]}


def main() -> None:
    p = argparse.ArgumentParser()
    p.add_argument("--repeats", type=int, default=7)
    args = p.parse_args()
    with tempfile.TemporaryDirectory() as tmp:
        proc, url = start_server(Path(tmp) / "server.log")
        try:
            run(url, args.repeats)
        finally:
            proc.terminate()
            proc.wait(30)


def run(url: str, repeats: int) -> None:
    c = httpx.Client(base_url=url, timeout=120, headers={"X-Wgpu-Shade": "1"})  # as the page
    doc = c.get("/figures").json()
    figs = {f["id"]: f for f in doc["figures"] if f["id"] in FIGURES}
    files = {n: c.get(f"/figures/files/{n}").content for f in figs.values() for n in f["files"]}
    reqs = {k: request(f, files) for k, f in figs.items()}
    trip: dict[str, list[float]] = {k: [] for k in FIGURES}
    device: dict[str, list[float]] = {k: [] for k in FIGURES}
    ref: dict[str, list[float]] = {k: [] for k in FIGURES}
    meta: dict[str, str] = {}
    refused: dict[str, str] = {}
    for rnd in range(repeats + 1):  # round 0: warm-up
        for k in FIGURES:
            t = time.perf_counter()
            r = c.post("/render", **reqs[k])
            r.raise_for_status()
            if rnd:
                trip[k].append(1e3 * (time.perf_counter() - t))
                device[k].append(float(r.headers["X-Render-Time-Ms"]))
            meta[k] = f"{r.headers['X-Image-Size']}, {r.headers['X-Triangles']} triangles"
            if rnd and rnd <= 3:
                t = time.perf_counter()
                r = c.post("/reference", **reqs[k])
                ref[k].append(1e3 * (time.perf_counter() - t) if r.status_code == 200
                              else float("nan"))
                if r.status_code != 200:
                    refused[k] = f"{r.status_code} ({r.json().get('limit')})"
    med = lambda xs: statistics.median(xs) if xs else float("nan")  # noqa: E731
    print("| figure | image | /render round trip ms | device ms | /reference ms |\n"
          "|---|---|---|---|---|")
    for k in FIGURES:
        ref_ms = refused.get(k) or f"{med(ref[k]):.0f}"
        print(f"| {k} | {meta[k]} | {med(trip[k]):.1f} | {med(device[k]):.1f} | {ref_ms} |")
    print(f"\nmedians of {repeats} (reference: of 3); load average {os.getloadavg()[0]:.1f} "
          f"on {os.cpu_count()} cores")


if __name__ == "__main__":
    main()
