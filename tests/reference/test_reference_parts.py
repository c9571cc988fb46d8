"""The reference's parts on their own: it stays independent of the GPU path (no imports of
wgpu_shade.plan, wgpu_shade.gpu or wgpu), and the lighting's incident part and reflection
model give the formulas of the lecture / KHR_lights_punctual, checked by hand here."""

from __future__ import annotations

import ast
import math
from pathlib import Path

import numpy as np

from wgpu_shade.assets import expand, prepare
from wgpu_shade.reference import lighting
from wgpu_shade.reference.fog import fog_factor
from wgpu_shade.reference.raster import clip_polygon

PACKAGE = Path(__file__).resolve().parents[2] / "wgpu_shade" / "reference"


def _imports(path: Path) -> list[str]:
    """Absolute names of what a module of wgpu_shade.reference imports."""
    names = []
    for node in ast.walk(ast.parse(path.read_text())):
        if isinstance(node, ast.Import):
            names += [a.name for a in node.names]
        elif isinstance(node, ast.ImportFrom):
            base = "wgpu_shade.reference".split(".")[: max(0, 2 - node.level + 1)] \
                if node.level else []
            mod = ".".join(base + ([node.module] if node.module else []))
            names += [mod] + [f"{mod}.{a.name}" for a in node.names]
    return names


def test_reference_imports_neither_plan_nor_gpu():
    for path in sorted(PACKAGE.glob("*.py")):
        for name in _imports(path):
            assert not name.startswith(("wgpu_shade.plan", "wgpu_shade.gpu", "wgpu.")), \
                f"{path.name} imports {name}"
            assert name != "wgpu", f"{path.name} imports wgpu"


def _lights(*lights: dict) -> lighting.EyeLights:
    prepared = prepare({"camera": {"eye": [0, 0, 5]}, "lights": list(lights),
                        "meshes": [{"primitive": "plane"}]})
    return lighting.eye_lights(prepared, np.eye(4))  # camera space: positions as given


P = np.array([[0.0, 0.0, 0.0], [1.0, 0.0, 0.0], [0.0, 4.0, -1.0]])


def test_incident_attenuation_forms():
    d = np.linalg.norm(np.array([0.0, 0.0, 3.0]) - P, axis=1)
    forms = {
        "inverse_square": ({}, 1 / d**2),
        "gl": ({"constant_attenuation": 0.5, "linear_attenuation": 0.25,
                "quadratic_attenuation": 0.125}, 1 / (0.5 + 0.25 * d + 0.125 * d**2)),
        "clamped": ({"constant_attenuation": 0.1}, np.minimum(1 / 0.1, 1.0)),
        "range_window": ({"range": 4.0}, np.clip(1 - (d / 4) ** 4, 0, 1) / d**2),
    }
    for form, (extra, expected) in forms.items():
        lights = _lights({"position": [0, 0, 3, 1], "attenuation": form, "space": "camera",
                          **extra})
        inc = lighting.incident(lights, 0, P)
        np.testing.assert_allclose(inc.scale, np.broadcast_to(expected, (3,)), rtol=1e-12)
        np.testing.assert_allclose(np.linalg.norm(inc.direction, axis=1), 1.0)


def test_incident_directional_and_smooth_cone():
    lights = _lights({"position": [0, 0, 2, 0], "space": "camera"},
                     {"position": [0, 0, 3, 1], "attenuation": "inverse_square",
                      "spot_direction": [0, 0, -1], "spot_inner_angle": 10,
                      "spot_outer_angle": 30, "space": "camera"})
    sun = lighting.incident(lights, 0, P)
    np.testing.assert_array_equal(sun.scale, 1.0)
    np.testing.assert_allclose(sun.direction, np.broadcast_to([0, 0, 1], (3, 3)))
    spot = lighting.incident(lights, 1, P)
    cos_a = (P[:, 2] - 3) / -np.linalg.norm(P - [0, 0, 3], axis=1)  # −L·spot direction
    cos_out, cos_in = math.cos(math.radians(30)), math.cos(math.radians(10))
    t = np.clip((cos_a - cos_out) / (cos_in - cos_out), 0, 1)
    d2 = ((P - [0, 0, 3]) ** 2).sum(1)
    np.testing.assert_allclose(spot.scale, t * t / d2, rtol=1e-12)
    assert spot.scale[0] == 1 / 9 and spot.scale[2] == 0  # on the axis; outside the cone


def test_reflect_returns_diffuse_and_specular_apart():
    prepared = prepare({"camera": {"eye": [0, 0, 5]}, "meshes": [{"primitive": "plane"}],
                        "materials": {"m": {"diffuse": [0.5, 0.25, 1, 1],
                                            "specular": [1, 1, 1, 1], "shininess": 8}}})
    scene = prepared.scene
    surf = lighting.surface(scene, lighting.eye_lights(prepared, np.eye(4)),
                            scene.materials["m"], None, 2)
    n = np.array([[0.0, 0.0, 1.0], [0.0, 0.0, 1.0]])
    l_dir = lighting.unit(np.array([[0.0, 0.6, 0.8], [0.0, 0.0, -1.0]]))  # the second: behind
    v = np.broadcast_to([0.0, 0.0, 1.0], (2, 3))
    ld, ls = np.array([1.0, 1.0, 1.0]), np.array([0.5, 0.5, 0.5])
    for blinn in (True, False):
        diffuse, specular = lighting.reflect(n, l_dir, v, surf, ld, ls, blinn)
        np.testing.assert_allclose(diffuse[0], 0.8 * np.array([0.5, 0.25, 1]))
        np.testing.assert_array_equal(diffuse[1], 0.0)
        np.testing.assert_array_equal(specular[1], 0.0)  # N·L <= 0: no highlight
        # N·H (Blinn), or R·V with R = 2(N·L)N − L (Phong)
        h_or_r = lighting.unit(l_dir[0] + v[0])[2] if blinn else 2 * 0.8 * 1.0 - 0.8
        np.testing.assert_allclose(specular[0], 0.5 * h_or_r**8)


def test_fog_linear_and_clipping():
    scene = expand({"camera": {"eye": [0, 0, 5]}, "meshes": [{"primitive": "plane"}],
                    "fog": {"mode": "linear", "start": 2, "end": 6}})
    np.testing.assert_allclose(fog_factor(scene, np.array([1.0, 4.0, 8.0])), [1, 0.5, 0])
    # a triangle crossing the near plane z = 0 becomes two; one wholly behind it, none
    tri = np.array([[0, 0, -1, 1], [1, 0, 0.5, 1], [0, 1, 0.5, 1.0]])
    assert len(clip_polygon(tri)) == 2
    assert clip_polygon(tri - [0, 0, 2, 0]) == []
