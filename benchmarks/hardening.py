"""Issue 25's figures, through a real `wgpu-shade serve` on 127.0.0.1: how long the device
stays busy after a 504 (a tiny render is sent again and again right after the 504; the time
until one succeeds), and how long a scene over a limit takes to be refused.

    python benchmarks/hardening.py            # prints the table; --out FILE writes it as well

The heavy scenes are the issue's: 2048², 64 point lights, 20 translucent spheres, with
transparency exact and spectral:16, peel:256, weighted with spectral:405; the opaque one is
tests/service/test_timeout.py's HEAVY.  The refusals: 256 spheres of subdivision 8 (336 M
triangles), an OBJ of 1.9 M faces (uploaded), against the default max_triangles of 1 M."""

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
TINY = {"render": {"width": 16, "height": 16}, "meshes": [{"primitive": "sphere",
                                                           "subdivisions": 1}]}
HEADER = {"X-Wgpu-Shade": "1"}


def lights(n: int) -> list[dict]:
    return [{"position": [i % 8 - 3.5, i // 8 - 3.5, 3, 1], "diffuse": [0.03] * 3,
             "specular": [0.02] * 3} for i in range(n)]


def spheres(n: int) -> list[dict]:
    return [{"primitive": "sphere", "subdivisions": 3, "material": "glass",
             "transform": {"translate": [(i % 5 - 2) * 0.6, (i // 5 - 1.5) * 0.6, -0.1 * i]}}
            for i in range(n)]


def transparent(mode: str, color: str) -> dict:
    return {"render": {"width": 2048, "height": 2048, "transparency": mode, "color": color},
            "lights": lights(64), "materials": {"glass": {"diffuse": [0.6, 0.7, 0.9, 0.4]}},
            "meshes": spheres(20)}


HEAVY = {"exact, spectral:16": transparent("exact", "spectral:16"),
         "peel:256, spectral:16": transparent("peel:256", "spectral:16"),
         "weighted, spectral:405": transparent("weighted", "spectral:405"),
         "opaque (test_timeout HEAVY)": {
             "render": {"width": 2048, "height": 2048, "msaa": 4, "color": "spectral:16"},
             "lights": lights(64), "meshes": [{"primitive": "sphere", "subdivisions": 7}]}}


def big_obj(path: Path, faces: int) -> None:
    """The issue's shape of file: few vertices, short face lines (8 bytes each: 15.2 MB)."""
    path.write_bytes(b"v 0 0 0\nv 1 0 0\nv 0 1 0\n" + b"f 1 2 3\n" * faces)


def serve(log: Path, timeout_s: float) -> tuple[subprocess.Popen, str]:
    proc = subprocess.Popen([sys.executable, "-m", "wgpu_shade.cli", "serve", "--port", "0",
                             "--render-timeout-s", str(timeout_s), "--no-access-log"],
                            stdout=log.open("w"), stderr=subprocess.STDOUT,
                            env={**os.environ, "PYTHONPATH": str(ROOT)})
    deadline = time.monotonic() + 60
    while not (m := re.search(r"running on (http://127\.0\.0\.1:\d+)", log.read_text())):
        if time.monotonic() > deadline or proc.poll() is not None:
            raise SystemExit(log.read_text())
        time.sleep(0.05)
    while httpx.get(m[1] + "/readyz").status_code != 200:
        time.sleep(0.05)
    return proc, m[1]


def busy_after_504(c: httpx.Client, scene: dict) -> tuple[int, float, float]:
    """(status, seconds to the reply, seconds from it until a tiny render succeeds)."""
    t = time.perf_counter()
    r = c.post("/render", json=scene)
    answered = time.perf_counter()
    while c.post("/render", json=TINY).status_code != 200:
        pass
    return r.status_code, answered - t, time.perf_counter() - answered


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeat", type=int, default=3)
    ap.add_argument("--out", type=Path)
    args = ap.parse_args()
    rows = []
    with tempfile.TemporaryDirectory() as tmp:
        proc, url = serve(Path(tmp) / "log", 2.0)
        try:
            with httpx.Client(base_url=url, timeout=900) as c:
                c.post("/render", json=TINY)
                for name, scene in HEAVY.items():
                    runs = [busy_after_504(c, scene) for _ in range(args.repeat)]
                    rows.append((f"504: {name}", runs[0][0],
                                 statistics.median(r[1] for r in runs),
                                 statistics.median(r[2] for r in runs)))
                obj = Path(tmp) / "big.obj"
                big_obj(obj, 1_900_000)
                sph = {"render": {"width": 64, "height": 64},
                       "meshes": [{"primitive": "sphere", "subdivisions": 8}] * 256}
                for name, send in (
                        ("refuse: 256 spheres, subdivision 8", lambda: c.post(
                            "/render", json=sph)),
                        (f"refuse: OBJ of 1.9 M faces ({obj.stat().st_size >> 20} MB)",
                         lambda: c.post("/render", headers=HEADER, data={"scene": json.dumps(
                             {"meshes": [{"file": "big.obj"}]})},
                             files=[("files", ("big.obj", obj.read_bytes()))]))):
                    times, status = [], 0
                    for _ in range(args.repeat):
                        t = time.perf_counter()
                        status = send().status_code
                        times.append(time.perf_counter() - t)
                    rows.append((name, status, statistics.median(times), 0.0))
        finally:
            proc.terminate()
            proc.wait(30)
    lines = ["| request | status | reply after | device busy after the reply |",
             "|---|---|---|---|"]
    lines += [f"| {n} | {s} | {a:.2f} s | {b:.2f} s |" for n, s, a, b in rows]
    table = "\n".join(lines)
    print(table)
    if args.out:
        args.out.write_text(table + "\n")


if __name__ == "__main__":
    main()
