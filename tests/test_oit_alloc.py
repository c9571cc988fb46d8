"""transparency = exact hands out its list nodes a subgroup at a time where the device has
subgroups (oit_exact_alloc_subgroup.wgsl) and one fragment at a time where it has not
(oit_exact_alloc_atomic.wgsl): the same image, bit for bit, and the same fragment count, also
when the pool overflows."""

from __future__ import annotations

import numpy as np

from wgpu_shade import Renderer
from wgpu_shade.gpu import shaders

from . import oit_scenes as S
from .conftest import ADAPTER

SIZE = 64


def mesh_source(r: Renderer) -> str:
    parts = [p.shader for p in r.passes.values() if p.shader and r.features.issuperset(p.features)]
    return shaders.mesh_source("f32", False, parts)


def test_subgroup_and_atomic_allocation_agree(renderer):
    assert "subgroup" in renderer.features  # lavapipe offers it: the fast path is tested
    plain = Renderer(adapter=ADAPTER)
    plain.features = plain.features - {"subgroup"}
    assert "subgroupExclusiveAdd" in mesh_source(renderer)
    assert "subgroupExclusiveAdd" not in mesh_source(plain)
    for scene in (S.layers(8, size=SIZE), S.cyclic(size=SIZE), S.occluded(size=SIZE),
                  S.layers(8, size=SIZE, output="srgb", hdr=True)):
        a, b = renderer.render(scene), plain.render(scene)
        assert a.info["oit_fragments"] == b.info["oit_fragments"] > 1000
        assert a.info["oit_fragments_lost"] == 0
        assert np.array_equal(a.color, b.color)
        assert a.color[..., :3].std() > 10  # a picture, not a blank


def test_overflow_is_counted_with_subgroup_allocation(renderer):
    n = renderer.render(S.layers(8, size=SIZE)).info["oit_fragments"]
    img = renderer.render(S.layers(8, size=SIZE, oit_max_fragments=n // 3))
    assert img.info["oit_fragments"] == n
    assert img.info["oit_fragments_lost"] == n - n // 3
