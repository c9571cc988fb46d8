"""transparency = peel:N: depth peeling, front to back, two geometry passes a layer: a depth
pass finds each pixel's nearest fragment behind the last layer (no shading), a colour pass with
depth test "equal" shades just those and adds them "under" the earlier layers in an
accumulation texture; a full-screen pass puts the result over the opaque image (see
oit_peel.wgsl)."""

from __future__ import annotations

import wgpu

from . import composite

_T = wgpu.TextureUsage


def _state(renderer, frame) -> dict:
    key = ("peel", frame.target["key"])
    st = renderer.pass_state.get(key)
    if st is None:
        dev = renderer.device
        w, h = frame.target["width"], frame.target["height"]
        fmt = "rgba32float" if "float32-blendable" in renderer.features else "rgba16float"
        accum = dev.create_texture(size=(w, h, 1), format=fmt,
                                   usage=_T.RENDER_ATTACHMENT | _T.TEXTURE_BINDING)
        depths = [dev.create_texture(size=(w, h, 1), format="depth32float",
                                     usage=_T.RENDER_ATTACHMENT | _T.TEXTURE_BINDING)
                  for _ in range(2)]
        frag = wgpu.ShaderStage.FRAGMENT
        dtex = {"visibility": frag, "texture": {"sample_type": "depth"}}
        layout = renderer.bind_layout("peel", [{"binding": 0, **dtex}, {"binding": 1, **dtex}])
        opaque = frame.target["depth"].create_view()
        binds = [dev.create_bind_group(layout=layout, entries=[  # layer k samples depths[k - 1]
            {"binding": 0, "resource": opaque},
            {"binding": 1, "resource": depths[(k + 1) % 2].create_view()}]) for k in range(2)]
        clayout = renderer.bind_layout("premultiplied", [
            {"binding": 0, "visibility": frag, "texture": {"sample_type": "unfilterable-float"}}])
        st = {"fmt": fmt, "accum": accum.create_view(),
              "depths": [d.create_view() for d in depths], "binds": binds,
              "accum_bind": dev.create_bind_group(layout=clayout, entries=[
                  {"binding": 0, "resource": accum.create_view()}]),
              "bytes": w * h * ((16 if fmt == "rgba32float" else 8) + 2 * 4)}
        renderer.pass_state[key] = st
    return st


def encode(renderer, frame, enc) -> None:
    st = _state(renderer, frame)
    # "no layer yet": the texture layer 0 samples holds the near plane's depth
    enc.begin_render_pass(color_attachments=[], depth_stencil_attachment={
        "view": st["depths"][1], "depth_clear_value": frame.near_depth, "depth_load_op": "clear",
        "depth_store_op": "store"}).end()
    under = ((st["fmt"], "under"),)
    for k in range(frame.scene.render.peel_layers):
        depth = st["depths"][k % 2]
        pass_ = enc.begin_render_pass(color_attachments=[], depth_stencil_attachment={
            "view": depth, "depth_clear_value": frame.far_depth, "depth_load_op": "clear",
            "depth_store_op": "store"})
        pass_.set_bind_group(2, st["binds"][k % 2])
        renderer.draw_meshes(pass_, frame, frame.transparent, lambda _, gm: renderer.mesh_pipeline(
            frame, gm, "peel_depth", (), ("less", True), "peel", "fs_peel_depth"))
        pass_.end()
        pass_ = enc.begin_render_pass(
            color_attachments=[{"view": st["accum"], "clear_value": (0, 0, 0, 0),
                                "load_op": "clear" if k == 0 else "load", "store_op": "store"}],
            depth_stencil_attachment={"view": depth, "depth_load_op": "load",
                                      "depth_store_op": "store"})
        renderer.draw_meshes(pass_, frame, frame.transparent, lambda _, gm: renderer.mesh_pipeline(
            frame, gm, "peel", under, ("equal", False)))
        pass_.end()
    composite(renderer, frame, enc, "fs_premultiplied", "premultiplied", st["accum_bind"])
    frame.info["oit_memory_bytes"] = st["bytes"]
