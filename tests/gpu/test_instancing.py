"""Instanced draws (issue 14, cost per mesh): meshes next to each other in the scene that share
their buffers, pipeline and texture are one instanced draw, each instance taking its transforms,
its materials (and, in the exact pass, its order word) from its own draw record by
instance_index.
The image is the one a draw a mesh gives, bit for bit, in every shading, pass and precision;
the records a frame may hold are a named budget."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from wgpu_shade import Renderer, SceneError
from wgpu_shade.gpu.uniforms import (
    DRAW_STRIDE,
    MAX_DRAW_RECORDS,
    device_draw_records,
    draw_record_bytes,
)

CHECKER = str(Path(__file__).resolve().parents[1] / "data" / "checker.png")
SIZE = 96
N = 12


def _scene(n: int = N, alpha: float = 1.0, primitive: str = "sphere", **render) -> dict:
    """``n`` copies of one primitive on a diagonal that runs away from the camera, scene order
    far to near (so the transparency passes' back-to-front order keeps them consecutive), each
    overlapping the next on screen; meshes 4 and 5 have another material and one cube in the
    middle is another mesh kind: runs of 6, 1 and 6 meshes (the materials change inside the
    first)."""
    meshes = []
    for k in range(n):
        t = (k - n / 2) / 2
        mesh = {"primitive": primitive, "subdivisions": 1, "radius": 0.6, "size": 1.0,
                "material": "other" if k in (4, 5) else "front",
                "transform": {"translate": [0.75 * t, -0.45 * t, 0.9 * t]}}
        meshes.append(mesh)
    meshes.insert(n // 2, {"primitive": "cube", "size": 0.8, "material": "front",
                           "transform": {"translate": [-1.2, -1.4, 0.5]}})
    return {"render": {"width": SIZE, "height": SIZE, **render},
            "camera": {"eye": [0.5, 1.5, 8.0], "center": [0, 0, 0], "fovy": 45},
            "lights": [{"position": [2, 3, 6, 1], "specular": [0.6, 0.6, 0.6]},
                       {"position": [-3, 1, 2, 1], "diffuse": [0.3, 0.4, 0.9]}],
            "light_model": {"two_side": True},
            "materials": {"front": {"diffuse": [0.8, 0.5, 0.3, alpha],
                                    "specular": [0.5, 0.5, 0.5], "shininess": 20},
                          "other": {"diffuse": [0.2, 0.7, 0.4, alpha], "shininess": 8}},
            "meshes": meshes}


def _both(renderer: Renderer, scene: dict):
    """The scene instanced and drawn one draw a mesh, by the same Renderer."""
    try:
        renderer.instancing = False
        one_each = renderer.render(scene)
    finally:
        renderer.instancing = True
    return renderer.render(scene), one_each


CASES = {
    "phong": {},
    "flat": {"shading": "flat"},  # de-indexed buffers: draw(), not draw_indexed()
    "gouraud": {"shading": "gouraud"},
    "msaa": {"msaa": 4, "depth": True},  # and the 1-sample depth pass
    "f16": {"precision": "f16"},
    "hdr": {"hdr": True, "depth": True},
    "cull": {"cull": "back"},
}
TRANSPARENT = {
    "weighted": {"transparency": "weighted"},
    "exact": {"transparency": "exact"},  # order word: each instance's first_triangle + prim
    "exact_full": {"transparency": "exact", "hdr": True},
    "sorted": {"transparency": "sorted"},
    "peel": {"transparency": "peel:3"},
}


def _check(inst, one) -> None:
    for a, b in ((inst.color, one.color), (inst.hdr, one.hdr), (inst.depth, one.depth)):
        assert (a is None) == (b is None)
        if a is not None:
            assert np.array_equal(a, b), f"{int((a != b).any(-1).sum())} pixels differ"


@pytest.mark.parametrize("render", CASES.values(), ids=CASES.keys())
def test_instanced_opaque_frames_are_one_draw_a_mesh_frames(renderer, render):
    inst, one = _both(renderer, _scene(**render))
    _check(inst, one)
    assert (inst.color[..., :3].max(-1) > 30).mean() > 0.1, "the meshes are on screen, lit"
    passes = 2 if render.get("msaa", 1) > 1 else 1  # (the depth pass draws them again)
    assert one.info["draw_calls"] == passes * (N + 1)
    assert inst.info["draw_calls"] == passes * 3  # the cube splits the runs, materials do not


@pytest.mark.parametrize("render", TRANSPARENT.values(), ids=TRANSPARENT.keys())
def test_instanced_transparent_frames_are_one_draw_a_mesh_frames(renderer, render):
    if "exact" in render.get("transparency", "") and "primitive-index" not in renderer.features:
        pytest.fail("transparency exact needs primitive-index (lavapipe has it)")
    inst, one = _both(renderer, _scene(alpha=0.5, **render))
    _check(inst, one)
    assert inst.info["transparent_meshes"] == N + 1
    assert inst.info["draw_calls"] < one.info["draw_calls"]


def test_instanced_textured_and_f64(renderer):
    """Textured copies share the texture's bind group (one draw); f64 lighting where the
    device has it."""
    scene = _scene(primitive="cube")
    scene["materials"]["front"]["diffuse_texture"] = CHECKER
    for render in ({}, {"shading": "gouraud"}) + (
            ({"precision": "f64"},) if "shader-f64" in renderer.features else ()):
        scene["render"].update(render)
        inst, one = _both(renderer, scene)
        _check(inst, one)
        assert inst.info["draw_calls"] < one.info["draw_calls"]


def test_the_records_follow_a_mesh_of_more_buffers(renderer):
    """An instanced draw fetches the records from the vertex buffer slot after its mesh's own
    (pipelines.record_layout): a textured mesh between two runs binds its texture coordinates
    there, and the run after it must bind the records again."""
    scene = _scene(primitive="cube")
    scene["materials"]["textured"] = {"diffuse_texture": CHECKER}
    scene["meshes"][N // 2]["material"] = "textured"  # the middle cube: one buffer more
    inst, one = _both(renderer, scene)
    _check(inst, one)
    assert inst.info["draw_calls"] == 3


def test_the_draw_records_are_a_named_budget(renderer):
    """A frame holds up to ``max_draw_records`` records (meshes): one more is an error naming
    the budget and the allowed range; the buffers never grow past the budget; the budget
    itself must fit the device's buffers."""
    device_max = device_draw_records(renderer.limits)
    assert MAX_DRAW_RECORDS <= device_max
    small = Renderer(max_draw_records=4)
    img = small.render(_scene(n=3))  # sphere, cube, sphere, sphere: 4 records, 3 draws
    assert img.info["draw_calls"] == 3
    assert small.uniforms.records.size == 4 * draw_record_bytes()
    assert small.uniforms.draws.size == 4 * DRAW_STRIDE
    with pytest.raises(SceneError, match=r"meshes: 5 meshes.*max_draw_records.*0\.\.4"):
        small.render(_scene(n=4))
    for bad in (0, device_max + 1):
        with pytest.raises(ValueError, match="max_draw_records"):
            Renderer(max_draw_records=bad)
