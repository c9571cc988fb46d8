"""transparency = weighted: weighted blended OIT (McGuire & Bavoil 2013), one geometry pass into
an accumulation and a revealage target, then a full-screen composite (see oit_weighted.wgsl)."""

from __future__ import annotations

import wgpu

from . import composite

_T = wgpu.TextureUsage


def _state(renderer, frame) -> dict:
    f32 = (frame.scene.render.oit_precision == "f32"
           and "float32-blendable" in renderer.features)
    key = ("weighted", frame.target["key"], f32)
    st = renderer.pass_state.get(key)
    if st is None:
        dev = renderer.device
        size = (frame.target["width"], frame.target["height"], 1)
        usage = _T.RENDER_ATTACHMENT | _T.TEXTURE_BINDING
        fa, fr = ("rgba32float", "r32float") if f32 else ("rgba16float", "r16float")
        accum = dev.create_texture(size=size, format=fa, usage=usage)
        reveal = dev.create_texture(size=size, format=fr, usage=usage)
        tex = {"texture": {"sample_type": "unfilterable-float"},
               "visibility": wgpu.ShaderStage.FRAGMENT}
        layout = renderer.bind_layout("weighted", [{"binding": 0, **tex}, {"binding": 1, **tex}])
        st = {"formats": (fa, fr), "accum": accum.create_view(), "reveal": reveal.create_view(),
              "bind": dev.create_bind_group(layout=layout, entries=[
                  {"binding": 0, "resource": accum.create_view()},
                  {"binding": 1, "resource": reveal.create_view()}]),
              "bytes": size[0] * size[1] * (16 + 4 if f32 else 8 + 2)}
        renderer.pass_state[key] = st
    return st


def encode(renderer, frame, enc) -> None:
    st = _state(renderer, frame)
    fa, fr = st["formats"]
    targets = ((fa, "add"), (fr, "reveal"))
    pass_ = enc.begin_render_pass(
        color_attachments=[
            {"view": st["accum"], "clear_value": (0, 0, 0, 0), "load_op": "clear",
             "store_op": "store"},
            {"view": st["reveal"], "clear_value": (1, 1, 1, 1), "load_op": "clear",
             "store_op": "store"}],
        depth_stencil_attachment={"view": frame.target["depth_view"], "depth_load_op": "load",
                                  "depth_store_op": "store"},
    )
    depth = (frame.scene.render.depth_test, False)
    renderer.draw_meshes(pass_, frame, frame.transparent, lambda _, gm: renderer.mesh_pipeline(
        frame, gm, "weighted", targets, depth))
    pass_.end()
    composite(renderer, frame, enc, "fs_weighted", "weighted", st["bind"])
    frame.info["oit_memory_bytes"] = st["bytes"]
