"""Errors that suggest the fix (issue 28): one line per mistake, each with its field path, a
"did you mean" for field and material names, named and hex colours accepted, and assignment to
a frozen scene pointing to Scene.set; and a linear fog given without a range spans the scene's
depths instead of fogging it to its colour."""

from __future__ import annotations

import numpy as np
import pytest

from wgpu_shade import Scene, SceneError
from wgpu_shade.api import resolved
from wgpu_shade.render_cli import notes


def error_lines(scene: dict) -> list[str]:
    with pytest.raises(SceneError) as e:
        Scene.parse(scene)
    return str(e.value).splitlines()[1:]


@pytest.mark.parametrize("scene, line", [
    ({"lights": [{"positon": [1, 2, 3]}]},
     "lights.0.positon: unknown field; did you mean 'position'?"),
    ({"materials": {"m": {"difuse": [1, 0, 0]}}},
     "materials.m.difuse: unknown field; did you mean 'diffuse'?"),
    ({"meshes": [{"primitive": "sphere", "material": {"shinyness": 3}}]},
     "meshes.0.material.shinyness: unknown field; did you mean 'shininess'?"),
    ({"rendr": {"width": 64}}, "rendr: unknown field; did you mean 'render'?"),
    ({"materials": {"red": {"diffuse": [1, 0]}}},
     "materials.red.diffuse: a colour is [r, g, b] or [r, g, b, a] in 0..1, or a name"),
    ({"camera": {"eye": [1, 2]}}, "camera.eye: too few numbers (got [1, 2])"),
    ({"render": {"background": "whyte"}},
     "render.background: unknown colour 'whyte'; did you mean 'white'?"),
    ({"materials": {"red": {}}, "meshes": [{"primitive": "sphere", "material": "rde"}]},
     "meshes.0.material: unknown material 'rde'; did you mean 'red'? (materials defined: 'red')"),
])
def test_one_line_per_mistake_that_suggests_the_fix(scene, line):
    lines = error_lines(scene)
    assert len(lines) == 1, lines
    assert lines[0].strip().startswith(line), lines


def test_named_and_hex_colours_are_srgb_decoded():
    s = Scene.parse({"render": {"background": "white"}, "lights": [{"diffuse": "#808080"}],
                     "materials": {"m": {"diffuse": "#ff000080"}}})
    assert s.render.background == (1.0, 1.0, 1.0, 1.0)
    assert np.allclose(s.lights[0].diffuse, (0.2158605, 0.2158605, 0.2158605, 1.0))
    assert np.allclose(s.materials["m"].diffuse, (1.0, 0.0, 0.0, 128 / 255))


def test_assigning_to_a_frozen_scene_points_to_set():
    s = Scene.parse({"lights": [{}]})
    with pytest.raises(AttributeError, match=r"scene.set\('render.width', 64\)"):
        s.render.width = 64
    with pytest.raises(AttributeError, match=r"scene.set\('lights.0.diffuse', "):
        s.lights[0].diffuse = (1, 0, 0, 1)
    assert s.set("render.width", 64).render.width == 64


BALLS = {"meshes": [{"primitive": "sphere"}, {"primitive": "sphere",
                                              "transform": {"translate": [0, 0, -6]}}],
         "camera": {"eye": [0, 0, 5]}, "lights": [{"position": [0, 0, 1, 0]}]}


def test_an_empty_fog_spans_the_scene_and_the_gl_profile_says_why_not(renderer):
    fog = resolved({**BALLS, "fog": {}}).fog
    assert (fog.start, fog.end) == (4.0, 12.0)  # the box's nearest and farthest eye depths
    given = resolved({**BALLS, "fog": {"end": 30}}).fog
    assert (given.start, given.end) == (0.0, 30.0)  # a range given stays as given
    img = renderer.render({**BALLS, "fog": {}, "render": {"width": 64, "height": 48}})
    plain = renderer.render({**BALLS, "render": {"width": 64, "height": 48}})
    centre = img.color[24, 32, :3].astype(int)
    assert centre.sum() > 0.8 * plain.color[24, 32, :3].astype(int).sum() > 100  # not black
    gl = Scene.parse({**BALLS, "fog": {}, "render": {"profile": "gl"}})
    assert (resolved(gl).fog.start, resolved(gl).fog.end) == (0.0, 1.0)
    assert any("start 0 and end 1" in n for n in notes(gl))
    assert not any("fog" in n for n in notes(Scene.parse({**BALLS, "fog": {}})))
