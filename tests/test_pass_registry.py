"""A transparency mode added at run time: its name in ``scene.TRANSPARENCY_MODES``
(``scene.add_transparency_mode``) and its pass registered against it
(``gpu.passes.register``) are all it takes.  A Renderer made afterwards draws it, and every
front end offers it: the CLI's help, the tuner's knob, and a service made afterwards renders it
(the client sends the scene as written)."""

from __future__ import annotations

from collections.abc import Iterator

import numpy as np
import pytest

from wgpu_shade import Renderer, SceneError
from wgpu_shade.client import Client, decode
from wgpu_shade.gpu.passes import register, unregister
from wgpu_shade.gpu.passes.base import SortedPass
from wgpu_shade.scene import TRANSPARENCY_MODES, add_transparency_mode, remove_transparency_mode
from wgpu_shade.tuning.knobs import transparency

from .conftest import ADAPTER
from .service.test_service import LIMITS, ThreadServer
from .test_registry import render_help

GLASS = {"render": {"width": 48, "height": 32, "transparency": "sorted"},
         "camera": {"eye": [0, 0, 4]},
         "lights": [{"position": [1, 2, 3, 0]}],
         "meshes": [{"primitive": "cube", "material": {"diffuse": [0.9, 0.2, 0.1, 1]}},
                    {"primitive": "sphere", "subdivisions": 2, "radius": 0.8,
                     "transform": {"translate": [0.4, 0, 1]},
                     "material": {"diffuse": [0.1, 0.4, 0.9, 0.5]}}]}


@pytest.fixture
def throwaway() -> Iterator[str]:
    """A mode drawn as sorted is, under its own name, for the length of a test."""
    add_transparency_mode("throwaway")

    @register
    class Throwaway(SortedPass):
        name = "throwaway"

    try:
        yield "throwaway"
    finally:
        unregister("throwaway")
        remove_transparency_mode("throwaway")


def _as(mode: str) -> dict:
    return {**GLASS, "render": {**GLASS["render"], "transparency": mode}}


def test_a_mode_added_at_run_time_is_drawn(throwaway):
    r = Renderer(adapter=ADAPTER)
    got, want = r.render(_as(throwaway)), r.render(_as("sorted"))
    assert np.array_equal(got.color, want.color)
    assert got.info["transparency"] == throwaway
    assert len(np.unique(got.color.reshape(-1, 4), axis=0)) > 10  # (a picture, not a fill)


def test_a_renderer_made_before_refuses_it_by_name():
    r = Renderer(adapter=ADAPTER)
    add_transparency_mode("late")
    try:
        @register
        class Late(SortedPass):
            name = "late"

        with pytest.raises(SceneError, match="unknown mode 'late'"):
            r.render(_as("late"))
        assert np.array_equal(Renderer(adapter=ADAPTER).render(_as("late")).color,
                              r.render(_as("sorted")).color)
    finally:
        unregister("late")
        remove_transparency_mode("late")


def test_front_ends_offer_it(throwaway, capsys):
    assert "throwaway" in render_help(capsys)
    assert throwaway in transparency().values
    with ThreadServer(LIMITS) as s, Client(s.url) as client:  # made after the registration
        got = decode(client.render_bytes(_as(throwaway), "png"), "png")
    want = Renderer(adapter=ADAPTER).render(_as("sorted")).color
    assert np.array_equal(got["color"], want)


def test_a_pass_needs_its_mode_and_builtins_stay():
    with pytest.raises(ValueError, match="add it with scene.add_transparency_mode"):
        @register
        class Nameless(SortedPass):
            name = "nameless"
    with pytest.raises(ValueError, match="built in"):
        remove_transparency_mode("exact")
    with pytest.raises(ValueError, match="not one of"):
        add_transparency_mode("sorted")
    assert TRANSPARENCY_MODES[:5] == ["none", "sorted", "weighted", "peel", "exact"]
