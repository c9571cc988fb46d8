"""No cap on materials: a scene's materials are a storage array as long as the scene has
(the device's storage binding size is the bound, a SceneError past it).  Past the 256 a uniform
array held: 324 cubes, each its own inline material, equal within 1 LSB the same cubes merged
into one mesh coloured per vertex (GL's colour material: the vertex colour is ambient and
diffuse), and the float64 reference."""

from __future__ import annotations

import numpy as np
import pytest

from wgpu_shade import Renderer, SceneError
from wgpu_shade.assets.geometry import build
from wgpu_shade.scene import Mesh

from ..conftest import ADAPTER, compare

N = 18  # N × N cubes: 324 distinct materials, and the default one
SPEC = {"specular": [0.4, 0.4, 0.4, 1], "shininess": 12}


def _colours() -> np.ndarray:
    return np.random.default_rng(7).uniform(0.05, 1, (N * N, 3)).round(4)


def _where(i: int) -> list[float]:
    return [i % N - N / 2 + 0.5, i // N - N / 2 + 0.5, 0.0]


def _scene(meshes: list, size: int = 96) -> dict:
    return {"render": {"width": size, "height": size}, "camera": {"eye": [0, -6, 24]},
            "lights": [{"position": [3, -4, 10, 0]}], "meshes": meshes}


def cubes() -> dict:
    return _scene([{"primitive": "cube", "size": 0.8, "transform": {"translate": _where(i)},
                    "material": {"ambient": [*c, 1], "diffuse": [*c, 1], **SPEC}}
                   for i, c in enumerate(_colours().tolist())])


def merged() -> dict:
    md = build(Mesh(primitive="cube", size=0.8))
    k = len(md.positions)
    pos = np.concatenate([md.positions + _where(i) for i in range(N * N)])
    faces = np.concatenate([md.faces + i * k for i in range(N * N)])
    colors = np.repeat(np.c_[_colours(), np.ones(N * N)], k, axis=0)
    return _scene([{"vertices": pos.tolist(), "faces": faces.tolist(),
                    "normals": np.tile(md.normals, (N * N, 1)).tolist(),
                    "colors": colors.tolist(), "material": {"diffuse": [1, 1, 1, 1], **SPEC}}])


def test_more_materials_than_a_uniform_array_held(renderer):
    many, one = renderer.render(cubes()), renderer.render(merged())
    assert len(np.unique(many.color.reshape(-1, 4), axis=0)) > 300  # (the cubes, all seen)
    diff = np.abs(many.color.astype(int) - one.color.astype(int))
    assert diff.max() <= 1, f"{diff.max()} LSB apart"


@pytest.mark.parametrize("interpolation", ["perspective", "screen"])
def test_many_materials_against_the_reference(renderer, interpolation):
    # (the per-fragment stage gets its front material as flat varyings here: gpu/shaders.py)
    scene = _scene(cubes()["meshes"], 48)
    scene["render"]["interpolation"] = interpolation
    c = compare(renderer, scene)
    assert c.max_lsb <= 1 and c.compared > 1000


def test_many_two_sided_materials_against_the_reference(renderer):
    """Back faces (their material read from the array) and front faces (from the varyings) of
    open quads, seen from both sides."""
    quads = [{"primitive": "plane", "size": 0.8, "material": m["material"],
              "back_material": {"diffuse": [0.2, 0.9 - 0.002 * i, 0.3, 1], **SPEC},
              "transform": {"translate": _where(i), "rotate": [70 if i % 2 else -110, 1, 0, 0]}}
             for i, m in enumerate(cubes()["meshes"])]
    scene = _scene(quads, 48)
    scene["render"]["cull"] = "none"
    scene["light_model"] = {"two_side": True}
    c = compare(renderer, scene)
    assert c.max_lsb <= 1 and c.compared > 500


def test_past_the_device_is_a_scene_error():
    r = Renderer(adapter=ADAPTER)
    r.limits = {**r.limits, "max-storage-buffer-binding-size": 64 * 96}  # (64 materials)
    with pytest.raises(SceneError, match=r"materials: 325 distinct materials.*up to 64"):
        r.render(cubes())


@pytest.mark.parametrize("render", [{}, {"shading": "gouraud"}, {"shading": "flat"},
                                    {"interpolation": "screen"}, {"transparency": "exact"}],
                         ids=["phong", "gouraud", "flat", "screen", "exact"])
def test_fetched_and_read_front_materials_draw_alike(renderer, render):
    """An instanced draw of many materials fetches each instance's front material as vertex
    attributes (shaders.MATERIAL_IN) where the device has them (lavapipe: 32); without them it
    reads the storage array; one draw a mesh reads ``draw``'s row.  The same bits each way."""
    scene = cubes()
    scene["render"].update(render)
    if "transparency" in render:
        for m in scene["meshes"]:
            m["material"]["alpha"] = 0.6
    reading = Renderer(adapter=ADAPTER)
    reading.draws.material_in = False
    assert renderer.draws.material_in, "lavapipe has the vertex attributes MaterialIn needs"
    fetched, read = renderer.render(scene), reading.render(scene)
    try:
        renderer.instancing = False
        one_each = renderer.render(scene)
    finally:
        renderer.instancing = True
    assert fetched.info["draw_calls"] < one_each.info["draw_calls"]
    assert len(np.unique(fetched.color.reshape(-1, 4), axis=0)) > 300
    for other in (read, one_each):
        assert np.array_equal(fetched.color, other.color), \
            f"{int((fetched.color != other.color).any(-1).sum())} pixels differ"
