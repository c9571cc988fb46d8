"""render.precision: the lighting arithmetic in f16, f32 (default) or f64, against the float64
reference.  Measured on lavapipe (the numbers in the docstrings are what these scenes give)."""

from __future__ import annotations

import copy

import numpy as np
import pytest

from wgpu_shade import Renderer, SceneError

from ..conftest import ADAPTER, compare
from ..reference.test_against_reference import SCENES

NAMES = ["directional_blinn", "point_gl_attenuation", "spot", "fog_exp", "many_coloured_lights"]


def with_precision(name: str, precision: str, scale: float = 1.0) -> dict:
    """A reference scene in ``precision``, optionally scaled up whole (camera, meshes, lights;
    attenuation coefficients adjusted so the lighting is the same)."""
    s = copy.deepcopy(SCENES[name])
    s["render"]["precision"] = precision
    if scale != 1:
        cam = s["camera"]
        cam["eye"] = [v * scale for v in cam["eye"]]
        cam["near"], cam["far"] = cam["near"] * scale, cam["far"] * scale
        for m in s["meshes"]:
            t = m.setdefault("transform", {})
            t["scale"] = scale
            t["translate"] = [v * scale for v in t.get("translate", [0, 0, 0])]
        for light in s["lights"]:
            if light["position"][3] != 0:
                light["position"] = [v * scale for v in light["position"][:3]] + [1]
                light["linear_attenuation"] = light.get("linear_attenuation", 0) / scale
                light["quadratic_attenuation"] = light.get("quadratic_attenuation", 0) / scale**2
    return s


@pytest.mark.parametrize("name", NAMES)
def test_f64_matches_reference(renderer, name):
    assert "shader-f64" in renderer.features  # lavapipe offers it
    c = compare(renderer, with_precision(name, "f64"))
    assert c.max_lsb <= 1 and c.excluded_share < 0.01, c


@pytest.mark.parametrize("name", NAMES)
def test_f16_error_is_bounded_at_unit_scale(renderer, name):
    """f16 (about 3 decimal digits): RMSE 0.3–1.5 LSB, max 3–43 LSB on these scenes (the
    largest at highlights, where pow amplifies the error of N·H)."""
    assert "shader-f16" in renderer.features
    c = compare(renderer, with_precision(name, "f16"))
    rmse = float(np.sqrt((c.diff.astype(float) ** 2).mean()))
    assert rmse < 2.5 and c.max_lsb <= 64, (rmse, c)


def test_f16_safe_range():
    """The documented safe range: eye-space distances up to about 100 (the scene scaled ×10:
    max 5 LSB); past 256, squared lengths overflow f16's 65504 and lighting breaks (×50 and
    up: max > 150 LSB), while f32 stays within 1 LSB."""
    r = Renderer(adapter=ADAPTER)
    assert compare(r, with_precision("point_gl_attenuation", "f16", 10)).max_lsb <= 16
    assert compare(r, with_precision("point_gl_attenuation", "f16", 50)).max_lsb > 150
    assert compare(r, with_precision("point_gl_attenuation", "f32", 50)).max_lsb <= 1


def test_precision_variants_are_cached_separately(renderer):
    scene = with_precision("directional_blinn", "f16")
    renderer.render(scene)
    assert renderer.render(scene).info["pipelines_compiled"] == 0
    scene["render"]["precision"] = "f32"
    a = renderer.render(scene).color
    scene["render"]["precision"] = "f16"
    assert not np.array_equal(a, renderer.render(scene).color)


def test_missing_feature_is_a_clear_error():
    r = Renderer(adapter=ADAPTER)
    r.drop_features({"shader-f16"})
    with pytest.raises(SceneError, match=r"render\.precision: 'f16' needs the device feature "
                                         r"shader-f16"):
        r.render(with_precision("spot", "f16"))
