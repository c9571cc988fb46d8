"""The GPU frame's structure: the transparency mode is a typed value checked against the pass
registry, bindings are declared once (WGSL and layouts from the same specs), pipeline and layout
keys come from whole descriptors, fragment entry points are generated, and a render target's
eviction takes the passes' state with it."""

from __future__ import annotations

import json
import re

import pytest

from wgpu_shade.gpu import bindings, shaders
from wgpu_shade.gpu.keys import descriptor_key
from wgpu_shade.gpu.passes import PASSES
from wgpu_shade.gpu.targets import MAX_TARGETS
from wgpu_shade.plan.structs import wgsl_dir
from wgpu_shade.scene import TRANSPARENCY_MODES


def test_registered_passes_are_the_scene_modes():
    assert sorted(PASSES) == sorted(TRANSPARENCY_MODES)
    assert all(cls.name == name for name, cls in PASSES.items())


def test_no_binding_is_declared_by_hand_in_wgsl():
    for f in wgsl_dir().glob("*.wgsl"):
        assert "@group(" not in f.read_text(), f.name


@pytest.mark.parametrize("precision,textured", [("f32", False), ("f32", True), ("f16", True)])
def test_mesh_module_declares_each_binding_once_from_its_spec(renderer, precision, textured):
    parts = renderer.draws.shader_parts
    src = shaders.mesh_source(precision, textured, parts)
    groups = [bindings.FRAME, bindings.DRAW, bindings.PEEL, bindings.EXACT]
    groups += [bindings.TEXTURE] if textured else []
    for g in groups:
        for b in g.bindings:
            assert src.count(b.declaration(g.index)) == 1, b.name
            assert b.layout_entry()["binding"] == b.index
    assert ("surface_map" in src) == textured


def test_generated_entry_points_cover_every_pass_output_and_shading(renderer):
    parts = renderer.draws.shader_parts
    code = shaders.mesh_source("f32", False, parts)
    entries = set(re.findall(r"@fragment\s+fn (\w+)", code))
    outputs = [shaders.OPAQUE] + [o for p in parts for o in p.outputs]
    want = {o.entry(s) for o in outputs for s in shaders.SHADINGS} | {"fs_peel_depth"}
    assert entries == want
    module = renderer.draws.mesh_module("f32", False)  # compiles: every generated entry is valid
    assert renderer.draws.mesh_module("f32", False) is module  # one per precision / texture kind


def test_layouts_are_keyed_by_their_entries(renderer):
    layouts = renderer.layouts
    same = bindings.Group("same as peel", 2, bindings.PEEL.bindings)
    assert layouts.group(same) is layouts.group(bindings.PEEL)
    assert layouts.group(bindings.PEEL) is not layouts.group(bindings.EXACT)
    _, filled = layouts.pipeline((bindings.FRAME, bindings.DRAW, bindings.TEXTURE))
    assert filled == (2,)  # the index between them is derived, not kept by hand


def test_descriptor_keys_follow_the_whole_descriptor():
    a = {"fragment": {"targets": [{"format": "rgba8unorm", "blend": None}],
                      "constants": {"X": 1.0}}, "multisample": {"count": 1}}
    b = json.loads(json.dumps(a))
    assert descriptor_key(a) == descriptor_key(b)
    b["fragment"]["constants"]["X"] = True  # a bool is not the float 1.0
    assert descriptor_key(a) != descriptor_key(b)
    b["fragment"]["constants"]["X"] = 1.0
    b["multisample"]["count"] = 4
    assert descriptor_key(a) != descriptor_key(b)


def test_evicted_target_takes_the_pass_state_with_it(renderer):
    scene = {"render": {"width": 8, "height": 8, "transparency": "peel:2"},
             "meshes": [{"primitive": "cube", "material": {"diffuse": [1, 0, 0, 0.5]}}]}
    renderer.render(scene)
    first = renderer.targets.get(8, 8, "rgba8unorm-srgb", 1, False)
    assert first.state  # the peel textures live with the target
    for k in range(MAX_TARGETS):
        scene["render"]["width"] = 9 + k
        renderer.render(scene)
    again = renderer.targets.get(8, 8, "rgba8unorm-srgb", 1, False)
    assert again is not first and not again.state
