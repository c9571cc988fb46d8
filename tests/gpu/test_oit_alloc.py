"""transparency = exact hands out its list nodes a subgroup at a time where the device has
subgroups (oit_exact_alloc_subgroup.wgsl) and one fragment at a time where it has not
(oit_exact_alloc_atomic.wgsl), and writes and reads them in 64-bit words where it has
shader-int64 (oit_exact_store_64.wgsl, oit_exact_read_64.wgsl) or in 32-bit ones
(oit_exact_store_32.wgsl, oit_exact_read_32.wgsl): every combination gives the same image, bit
for bit, and the same fragment count, also when the pool overflows."""

from __future__ import annotations

import numpy as np
import pytest

from wgpu_shade import Renderer
from wgpu_shade.gpu import shaders

from .. import oit_scenes as S
from ..conftest import ADAPTER

SIZE = 64


def mesh_source(r: Renderer) -> str:
    return shaders.mesh_source("f32", False, r.draws.shader_parts)


def lacking(r: Renderer, without: set[str]) -> Renderer:
    """``r`` made to build its modules as on a device without the features ``without``."""
    r.drop_features(without)
    return r


@pytest.mark.parametrize("without", [{"subgroup"}, {"shader-int64"}, {"subgroup", "shader-int64"}])
def test_fast_and_plain_node_paths_agree(renderer, without):
    assert renderer.features >= {"subgroup", "shader-int64"}  # lavapipe: the fast paths run
    plain = lacking(Renderer(adapter=ADAPTER), without)
    fast_src, plain_src = mesh_source(renderer), mesh_source(plain)
    assert "subgroupExclusiveAdd" in fast_src and "nodes: array<u64>" in fast_src
    assert ("subgroupExclusiveAdd" in plain_src) == ("subgroup" not in without)
    assert ("nodes: array<u64>" in plain_src) == ("shader-int64" not in without)
    wide = "shader-int64" in plain.draws.features
    assert ("list_nodes: array<u64>" in shaders.composite_source(wide)) == wide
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
