"""transparency = peel:N: depth peeling, N geometry passes front to back.  Pass k draws, per
pixel, the nearest fragment behind layer k − 1 into a layer texture (blending off, so the nearest
fragment's colour is what remains), and a full-screen pass adds that layer "under" the earlier
ones in an accumulation texture (see oit_peel.wgsl)."""

from __future__ import annotations

import wgpu

from .weighted import composite

_T = wgpu.TextureUsage


def _state(renderer, frame) -> dict:
    key = ("peel", frame.target["key"])
    st = renderer.pass_state.get(key)
    if st is None:
        dev = renderer.device
        w, h = frame.target["width"], frame.target["height"]
        fmt = "rgba32float" if "float32-blendable" in renderer.features else "rgba16float"
        usage = _T.RENDER_ATTACHMENT | _T.TEXTURE_BINDING
        accum = dev.create_texture(size=(w, h, 1), format=fmt, usage=usage)
        layer = dev.create_texture(size=(w, h, 1), format=fmt, usage=usage)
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
        def texture_bind(tex):
            return dev.create_bind_group(layout=clayout, entries=[
                {"binding": 0, "resource": tex.create_view()}])

        st = {"fmt": fmt, "accum": accum.create_view(), "layer": layer.create_view(),
              "depths": [d.create_view() for d in depths], "binds": binds,
              "accum_bind": texture_bind(accum),
              "layer_bind": texture_bind(layer),
              "bytes": w * h * (2 * (16 if fmt == "rgba32float" else 8) + 2 * 4)}
        renderer.pass_state[key] = st
    return st


def encode(renderer, frame, enc) -> None:
    st = _state(renderer, frame)
    # "no layer yet": the texture layer 0 samples holds the near plane's depth
    enc.begin_render_pass(color_attachments=[], depth_stencil_attachment={
        "view": st["depths"][1], "depth_clear_value": frame.near_depth, "depth_load_op": "clear",
        "depth_store_op": "store"}).end()
    targets = ((st["fmt"], "replace"),)
    under = renderer.composite_pipeline("fs_premultiplied", st["fmt"], "under", "premultiplied")
    for k in range(frame.scene.render.peel_layers):
        pass_ = enc.begin_render_pass(
            color_attachments=[{"view": st["layer"], "clear_value": (0, 0, 0, 0),
                                "load_op": "clear", "store_op": "store"}],
            depth_stencil_attachment={"view": st["depths"][k % 2],
                                      "depth_clear_value": frame.far_depth,
                                      "depth_load_op": "clear", "depth_store_op": "store"},
        )
        pass_.set_bind_group(2, st["binds"][k % 2])
        renderer.draw_meshes(pass_, frame, frame.transparent, lambda _, gm: renderer.mesh_pipeline(
            frame, gm, "peel", targets, ("less", True), "peel"))
        pass_.end()
        pass_ = enc.begin_render_pass(color_attachments=[{
            "view": st["accum"], "clear_value": (0, 0, 0, 0),
            "load_op": "clear" if k == 0 else "load", "store_op": "store"}])
        pass_.set_pipeline(under)
        pass_.set_bind_group(0, st["layer_bind"])
        pass_.draw(3)
        pass_.end()
    composite(renderer, frame, enc, "fs_premultiplied", "premultiplied", st["accum_bind"])
    frame.info["oit_memory_bytes"] = st["bytes"]
