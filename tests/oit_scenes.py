"""Transparent test scenes: stacked layers, intersecting triangles, three cyclically overlapping
quads (no back-to-front order exists), each over an opaque backdrop."""

from __future__ import annotations

import math

import numpy as np

BACKDROP = {"vertices": [[-3, -3, -2], [3, -3, -2], [3, 3, -2], [-3, 3, -2]],
            "faces": [[0, 1, 2], [0, 2, 3]],
            "colors": [[0.9, 0.9, 0.9, 1], [0.2, 0.2, 0.2, 1], [0.9, 0.9, 0.9, 1],
                       [0.2, 0.2, 0.2, 1]]}


def base(size: int = 96, mode: str = "exact", **render) -> dict:
    return {
        "camera": {"eye": [0, 0, 6], "fovy": 40, "near": 1, "far": 20},
        "render": {"width": size, "height": size, "transparency": mode, "output": "linear",
                   "background": [0, 0, 0, 1], **render},
        "light_model": {"ambient": [0.3, 0.3, 0.3, 1]},
        "lights": [{"position": [0.3, 0.5, 1, 0], "specular": [0.5, 0.5, 0.5]}],
        "meshes": [BACKDROP],
    }


def quad(center, size, color, alpha, tilt=0.0, axis=(1, 0, 0)) -> dict:
    h = size / 2
    return {"vertices": [[-h, -h, 0], [h, -h, 0], [h, h, 0], [-h, h, 0]],
            "faces": [[0, 1, 2], [0, 2, 3]],
            "material": {"ambient": color, "diffuse": color, "specular": [0.3, 0.3, 0.3],
                         "shininess": 20, "alpha": alpha},
            "transform": {"translate": list(center), "rotate": [tilt, *axis]}}


def layers(n: int, alpha: float | list[float] = 0.5, size: int = 96, mode: str = "exact",
           **render) -> dict:
    """n overlapping quads stacked in depth, drawn in a shuffled order."""
    s = base(size, mode, **render)
    alphas = alpha if isinstance(alpha, list) else [alpha] * n
    rng = np.random.default_rng(n)
    order = rng.permutation(n)
    for i in order:
        hue = i / n
        col = [0.5 + 0.5 * math.cos(2 * math.pi * (hue + k / 3)) for k in range(3)]
        off = 0.6 * np.array([math.cos(2.4 * i), math.sin(2.4 * i)])
        s["meshes"].append(quad([*off, -1.5 + 3 * i / max(n, 2)], 2.2, col, alphas[i],
                                tilt=10 + 5 * i, axis=(0.3, 1, 0)))
    return s


def cyclic(size: int = 96, mode: str = "exact", alpha: float = 0.6, **render) -> dict:
    """Three long quads, each over the next at one end and under it at the other."""
    s = base(size, mode, **render)
    for k, col in enumerate(([1, 0.2, 0.2], [0.2, 1, 0.2], [0.2, 0.3, 1])):
        ang = 120 * k
        m = quad([0, 0, 0], 1, col, alpha)
        # a 3.2 × 0.8 strip through the centre, rising in z along its length
        m["vertices"] = [[-1.6, -0.4, -0.35], [1.6, -0.4, 0.35], [1.6, 0.4, 0.35],
                         [-1.6, 0.4, -0.35]]
        c, sn = math.cos(math.radians(ang)), math.sin(math.radians(ang))
        m["transform"] = {"rotate": [ang, 0, 0, 1],
                          "translate": [0.5 * -sn, 0.5 * c, 0]}
        s["meshes"].append(m)
    return s


def intersecting(size: int = 96, mode: str = "exact", **render) -> dict:
    """Two triangles passing through each other, plus two quads behind them."""
    s = base(size, mode, **render)
    s["meshes"] += [
        {"vertices": [[-1.5, -1.2, -1], [1.5, -1.0, 1], [0, 1.5, 0]], "faces": [[0, 1, 2]],
         "material": {"diffuse": [1, 0.5, 0], "ambient": [1, 0.5, 0], "alpha": 0.5}},
        {"vertices": [[-1.5, -1.0, 1], [1.5, -1.2, -1], [0.2, 1.4, 0.1]], "faces": [[0, 1, 2]],
         "material": {"diffuse": [0, 0.5, 1], "ambient": [0, 0.5, 1], "alpha": 0.4}},
        quad([0.4, 0.3, -1.2], 2, [0.2, 1, 0.2], 0.5),
        quad([-0.4, -0.3, -1.5], 2, [1, 0.2, 0.8], 0.7),
    ]
    return s


def occluded(size: int = 96, mode: str = "exact", **render) -> dict:
    """A transparent closed sphere (front and back faces) with an opaque torus passing through
    it: opaque surfaces in front of some transparent fragments and behind others."""
    s = base(size, mode, **render)
    s["meshes"] += [
        {"primitive": "sphere", "subdivisions": 3,
         "material": {"diffuse": [0.3, 0.6, 1.0], "specular": [1, 1, 1], "shininess": 60,
                      "alpha": 0.4},
         "transform": {"translate": [0.3, 0, 0.5]}},
        {"primitive": "torus", "subdivisions": 3,
         "material": {"diffuse": [0.8, 0.4, 0.2], "shininess": 4},
         "transform": {"translate": [-0.5, 0, 0.3], "rotate": [60, 1, 0, 0]}},
    ]
    return s
