"""Cost per mesh: N unit cubes as N separate meshes against the same cubes merged into one inline
mesh (the same triangles, the same pixels), in one process.

The scene: a 10 x 10 x 10 grid (or N cubes of it) of unit cubes, 512 x 512, 4 point lights,
Phong shading.  "separate" is N ``{"primitive": "cube"}`` meshes, each with its own translate;
"merged" is one inline mesh holding every cube's 24 vertices and 12 triangles, translated.
Timed: ``Renderer.render`` of a parsed Scene (``prepare`` / ``encode`` / ``gpu_and_readback``
from ``Image.info["ms"]``), and apart from it the pydantic parse of the scene's dict
(``Scene.parse``), in blocks of frames that alternate between the two forms; medians.

    PYTHONPATH=. python benchmarks/meshes.py            # writes docs/benchmarks/meshes.{md,png}
    PYTHONPATH=. python benchmarks/meshes.py --quick    # smoke run, writes nothing
"""

from __future__ import annotations

import argparse
import os
import statistics
import sys
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parent.parent
if str(ROOT) not in sys.path:
    sys.path.insert(0, str(ROOT))

from wgpu_shade import Renderer, Scene  # noqa: E402

COUNTS = (10, 100, 1000, 3000)
TARGET = 1.5  # issue 14: 1000 separate cubes at most this times the merged mesh
SIZE = 512


def _offsets(n: int) -> np.ndarray:
    """Cube centres on a grid 2 apart (the cubes are 1 wide), 10 a row, 100 a layer, centred on
    the origin."""
    k = np.arange(n)
    grid = np.stack([k % 10, (k // 10) % 10, k // 100], 1).astype(np.float64)
    return 2.0 * (grid - grid.max(0) / 2)


def _base(n: int) -> dict:
    depth = 2.0 * (max(n - 1, 0) // 100)
    return {
        "camera": {"eye": [16.0, 14.0, 34.0 + depth], "center": [0, 0, 0], "fovy": 45,
                   "near": 1.0, "far": 200.0},
        "render": {"width": SIZE, "height": SIZE, "shading": "phong"},
        "lights": [{"position": [12 * np.cos(a), 14.0, 12 * np.sin(a) + 20, 1.0],
                    "diffuse": [0.5, 0.5, 0.5], "specular": [0.4, 0.4, 0.4]}
                   for a in (0.0, 1.6, 3.2, 4.8)],
        "materials": {"m": {"diffuse": [0.8, 0.5, 0.3], "specular": [0.5, 0.5, 0.5],
                            "shininess": 30}},
    }


def separate(n: int) -> dict:
    """N cube primitives, one mesh each."""
    d = _base(n)
    d["meshes"] = [{"primitive": "cube", "size": 1.0, "material": "m",
                    "transform": {"translate": [float(x) for x in o]}} for o in _offsets(n)]
    return d


def unit_cube() -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The cube primitive's own vertices, normals and faces (assets.geometry)."""
    from wgpu_shade.assets.geometry import build
    from wgpu_shade.scene import Mesh

    md = build(Mesh(primitive="cube", size=1.0))
    return md.positions, md.normals, md.faces


def merged(n: int) -> dict:
    """The same cubes as one inline mesh (each cube's vertices moved to its centre)."""
    pos, nrm, faces = unit_cube()
    offs = _offsets(n)
    d = _base(n)
    d["meshes"] = [{
        "vertices": (pos[None] + offs[:, None]).reshape(-1, 3).tolist(),
        "normals": np.tile(nrm, (n, 1)).tolist(),
        "faces": (faces[None] + len(pos) * np.arange(n)[:, None, None]).reshape(-1, 3).tolist(),
        "material": "m",
    }]
    return d


def _frames(r: Renderer, scene: Scene, k: int) -> list[dict[str, float]]:
    out = []
    for _ in range(k):
        t = time.perf_counter()
        img = r.render(scene)
        ms = dict(img.info["ms"])
        ms["wall"] = 1e3 * (time.perf_counter() - t)
        out.append(ms)
    return out


def measure(r: Renderer, n: int, blocks: int, per_block: int) -> dict[str, dict[str, float]]:
    """{form: {part: median ms}} for n cubes, the two forms' blocks alternating."""
    dicts = {"separate": separate(n), "merged": merged(n)}
    scenes = {k: Scene.parse(v) for k, v in dicts.items()}
    for s in scenes.values():  # warm: pipelines, meshes
        _frames(r, s, 2)
    rows: dict[str, list[dict[str, float]]] = {k: [] for k in scenes}
    for _ in range(blocks):
        for k, s in scenes.items():
            t = time.perf_counter()
            Scene.parse(dicts[k])
            parse = 1e3 * (time.perf_counter() - t)
            for row in _frames(r, s, per_block):
                rows[k].append({**row, "parse": parse})
    return {k: {p: statistics.median(x[p] for x in v) for p in v[0]} for k, v in rows.items()}
