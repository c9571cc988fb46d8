"""Clip conformance: triangles across each clip plane (the frame's four sides, near, far) and
across the eye plane, in a pairwise covering array of the variants (shading × interpolation ×
transparency mode × msaa × precision × cull × profile: every pair of values of any two of them
occurs in some row), each against the float64 reference on the pixels both see the triangle on.
The reference clips in homogeneous space and, for interpolation = screen, interpolates linearly
in the window between the clipped corners (Vulkan's NoPerspective rule); the GPU must agree."""

from __future__ import annotations

import itertools
import random

import numpy as np
import pytest

from wgpu_shade import Scene
from wgpu_shade.reference import render_reference
from wgpu_shade.testing import scenes

FACTORS = {
    "shading": ["flat", "gouraud", "phong"],
    "interpolation": ["perspective", "screen"],
    "transparency": ["none", "sorted", "weighted", "peel:4", "exact"],
    "msaa": [1, 4],
    "precision": ["f32", "f64", "f16"],
    "cull": ["none", "back", "front"],
    "profile": ["standard", "gl"],
}
# LSB over the pixels both renderers see the triangle on (depth within 1e-4); f16 lighting
# arithmetic has its own error (docs/guides/precision.md: max 3-43 LSB at highlights)
TOLERANCE = {"f32": 2, "f64": 2, "f16": 24}
EDGE_PX = {1: 1 / 256, 4: 0.75}  # flat: centres on an edge; msaa: samples across one


def allowed(row: dict) -> bool:
    return row["msaa"] == 1 or row["transparency"] in ("none", "sorted")


def covering_array(factors: dict[str, list]) -> list[dict]:
    """A pairwise covering array (greedy, deterministic): rows until every allowed pair of
    values of two factors is in some row."""
    names = list(factors)
    need = {(a, va, b, vb) for a, b in itertools.combinations(names, 2)
            for va in factors[a] for vb in factors[b]
            if allowed({**{n: factors[n][0] for n in names}, a: va, b: vb}
                       if {a, b} == {"msaa", "transparency"} else {"msaa": 1})}
    rows, rng = [], random.Random(24)
    while need:
        best, gain = None, -1
        for _ in range(60):
            row = {n: rng.choice(factors[n]) for n in names}
            a, va, b, vb = min(need)  # seed the row with a pair still needed
            row[a], row[b] = va, vb
            if not allowed(row):
                continue
            g = sum((x, row[x], y, row[y]) in need for x, y in itertools.combinations(names, 2))
            if g > gain:
                best, gain = row, g
        rows.append(best)
        need -= {(x, best[x], y, best[y]) for x, y in itertools.combinations(names, 2)}
    return rows


ROWS = covering_array(FACTORS)


def clip_scene(plane: str, row: dict) -> dict:
    eye = [0.3, 0.8, 4.0]
    tri = scenes.clip_triangle(random.Random(plane), plane, 0.1, 50.0)
    tri = {k: v for k, v in tri.items() if v is not None} | {"colors": [
        [1, 0.2, 0.2, 1], [0.2, 1, 0.2, 1], [0.2, 0.2, 1, 1]]}
    alpha = 1.0 if row["transparency"] == "none" else 0.6
    return {"camera": {"eye": eye, "near": 0.1, "far": 50.0, "fovy": 60},
            "render": {"width": 48, "height": 40, "output": "linear", "depth": True,
                       "background": [0.1, 0.1, 0.15, 1], **row},
            "lights": [{"position": [0.5, 1, 2, 0], "diffuse": [0.5, 0.5, 0.5, 1]},
                       {"position": [0, 0, 1, 1], "space": "camera",
                        "diffuse": [0.5, 0.4, 0.3, 1], "specular": [0.4, 0.4, 0.4, 1],
                        "linear_attenuation": 0.1}],
            "light_model": {"two_side": True, "ambient": [0.1, 0.1, 0.1, 1]},
            "materials": {"m": {"diffuse": [0.7, 0.5, 0.3, alpha], "specular": [0.5] * 3,
                                "ambient": [0.2, 0.2, 0.2, 1], "shininess": 20}},
            "meshes": [{**tri, "material": "m",
                        "transform": {"matrix": scenes.camera_to_world(eye)}}]}


def test_the_covering_array_covers_every_pair():
    names = list(FACTORS)
    for a, b in itertools.combinations(names, 2):
        for va, vb in itertools.product(FACTORS[a], FACTORS[b]):
            probe = {n: FACTORS[n][0] for n in names} | {a: va, b: vb}
            if not allowed(probe) and {a, b} == {"msaa", "transparency"}:
                continue
            assert any(r[a] == va and r[b] == vb for r in ROWS), (a, va, b, vb)
    assert all(allowed(r) for r in ROWS) and len(ROWS) < 40


@pytest.mark.parametrize("plane", scenes.CLIP_PLANES)
def test_clipped_triangles_match_the_reference_in_every_variant(renderer, plane):
    lit_somewhere = 0
    for row in ROWS:
        scene = Scene.parse(clip_scene(plane, row))
        gpu, ref = renderer.render(scene), render_reference(scene)
        seen = ref.info["mesh_id"] >= 0
        both = seen & (gpu.depth < 1.0) & (np.abs(gpu.depth - ref.depth) < 1e-4)
        if row["shading"] == "flat" or row["msaa"] > 1:
            both &= ref.info["edge_distance"] >= EDGE_PX[row["msaa"]]
        # coverage: the two rasterisers agree but for pixels on the triangle's edges
        assert abs(int(seen.sum()) - int((gpu.depth < 1.0).sum())) <= 0.1 * seen.sum() + 4, row
        if row["cull"] == "front" and not seen.any():
            continue
        diff = np.abs(gpu.color.astype(int) - ref.color.astype(int)).max(-1)
        assert both.sum() >= 0.5 * seen.sum(), (row, int(both.sum()), int(seen.sum()))
        worst = int(diff[both].max()) if both.any() else 0
        assert worst <= TOLERANCE[row["precision"]], (plane, row, worst)
        lit_somewhere += int(both.sum())
    assert lit_somewhere > 10 * len(ROWS)  # not a test on empty frames
