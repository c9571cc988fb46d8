"""A long-lived renderer draws exactly what a fresh one draws: the named regressions of the
differential harness (wgpu_shade/testing/differential.py; its sample runs in
test_differential.py, its soak in benchmarks/soak.py)."""

from __future__ import annotations

import gc

import numpy as np
import pytest

from wgpu_shade import Renderer, Scene
from wgpu_shade.gpu.keys import descriptor_key
from wgpu_shade.memory import Held, LruCache
from wgpu_shade.reference import render_reference
from wgpu_shade.scene import Light

from ..conftest import ADAPTER


def _slider_scene(c: float) -> dict:
    return {"render": {"width": 32, "height": 32, "specialize": "values"},
            "camera": {"eye": [0, 0, 3]},
            "lights": [{"position": [0, 0, 5, 1], "diffuse": [c, c, c, 1]}],
            "materials": {"m": {"diffuse": [0.8, 0.8, 0.8, 1]}},
            "meshes": [{"primitive": "sphere", "material": "m"}]}


def test_slider_over_specialised_values_draws_what_a_fresh_renderer_draws():
    """Issue 24's defect 1: pipelines were keyed by id() of value-specialised modules that
    the module cache had let go; a new module at a reused address got an old pipeline (9 of
    300 frames darker).  Here the module budget is 1 so every frame evicts one, and every
    frame is compared with a fresh Renderer's."""
    kept = Renderer(adapter=ADAPTER, max_specialized_modules=1)
    for k in range(40):
        c = round(0.1 + 0.021 * k, 4)
        gc.collect()  # the evicted module's address is free for the next one
        img = kept.render(_slider_scene(c))
        want = Renderer(adapter=ADAPTER).render(_slider_scene(c))
        assert np.array_equal(img.color, want.color), (k, c)
    assert kept.pipelines.cache.evictions == 0 < len(kept.pipelines.cache)  # dropped, not evicted
    assert len(kept.pipelines.cache) <= 2  # only the live module's pipelines are kept


def test_a_pipeline_goes_when_its_module_goes():
    r = Renderer(adapter=ADAPTER, max_specialized_modules=1)
    r.render(_slider_scene(0.3))
    before = len(r.pipelines.cache)
    r.render(_slider_scene(0.4))  # a new module: the first one's pipelines go with it
    assert len(r.pipelines.cache) == before
    assert not any(k for k in r.pipelines._built_from if not r.pipelines._built_from[k])


def test_keys_never_hold_an_id():
    """A descriptor names device objects by wgpu's never-reused uid; anything else that is not
    content is refused, not keyed by id()."""
    r = Renderer(adapter=ADAPTER)
    module = r.draws.composite_module()
    key = descriptor_key({"module": module, "n": 1})
    assert ("gpu", module.uid) in [v for _, v in key]
    with pytest.raises(TypeError, match="lasting identity"):
        descriptor_key({"module": object()})


def test_held_keys_hold_their_object():
    cache = LruCache("t", None, 4)
    obj = [1]
    cache.put(Held(obj), "v")
    del obj
    gc.collect()
    assert len([k for k in cache._items if isinstance(k.obj, list)]) == 1  # still alive


def test_in_place_light_replacement_is_a_new_plan():
    """The memo compared a Scene's lists by the id() of their items: a light replaced in place
    by one made at the dead one's address kept the old plan.  It now holds the items."""
    r = Renderer(adapter=ADAPTER)
    first = r.render({"render": {"width": 16, "height": 16}, "camera": {"eye": [0, 0, 3]},
                      "lights": [{"position": [0, 0, 5, 1], "diffuse": [0.2, 0.2, 0.2]}],
                      "meshes": [{"primitive": "sphere"}]})
    scene = first.scene
    for c in (0.9, 0.5, 0.7):
        scene.lights.pop()  # the old light dies first: the new one may take its address
        gc.collect()
        scene.lights.append(Light(position=(0, 0, 5, 1), diffuse=(c, c, c, 1.0)))
        img = r.render(scene)
        want = Renderer(adapter=ADAPTER).render(scene.model_dump_json(exclude_unset=True))
        assert np.array_equal(img.color, want.color), c


RECEDING_FLOOR = {
    "camera": {"eye": [0, 1, 0], "center": [0, 0.5, -5], "fovy": 50, "near": 0.1, "far": 100},
    "render": {"width": 160, "height": 120, "shading": "gouraud", "interpolation": "screen",
               "output": "linear"},
    "lights": [{"position": [0, 3, -3, 1]}],
    "materials": {"m": {"diffuse": [0.8, 0.8, 0.8], "specular": [0.5, 0.5, 0.5],
                        "shininess": 16}},
    "meshes": [{"vertices": [[-20, 0, -1], [20, 0, -1], [20, 0, -40], [-20, 0, -40]],
                "faces": [[0, 1, 2], [0, 2, 3]], "normals": [[0, 1, 0]] * 4,
                "material": "m"}]}


@pytest.mark.parametrize("shading", ["flat", "gouraud", "phong"])
@pytest.mark.parametrize("interpolation", ["perspective", "screen"])
def test_floor_off_the_frame_sides_matches_the_reference(renderer, shading, interpolation):
    """Issue 24's defect 2: with screen interpolation lavapipe lit 540 of 11,174 pixels of this
    floor (gouraud) and was 40 LSB off (phong).  Every pixel lit, 0 LSB from the reference."""
    scene = Scene.parse(RECEDING_FLOOR).update({"render.shading": shading,
                                                "render.interpolation": interpolation})
    gpu, ref = renderer.render(scene), render_reference(scene)
    lit = ref.color[..., :3].max(-1) > 0
    assert lit.sum() == 11174 == (gpu.color[..., :3].max(-1) > 0).sum()
    diff = np.abs(gpu.color.astype(int) - ref.color.astype(int)).max(-1)
    assert diff.max() == 0, diff.max()
