"""transparency = peel:N: depth peeling, front to back, two geometry passes a layer: a depth
pass finds each pixel's nearest fragment behind the last layer (no shading), a colour pass with
depth test "equal" shades just those and adds them "under" the earlier layers in an
accumulation texture; a full-screen pass puts the result over the opaque image (see
oit_peel.wgsl)."""

from __future__ import annotations

import wgpu

from ..bindings import PEEL, PREMULTIPLIED_COMPOSITE
from ..chunks import WHOLE, Part
from ..frame import Frame
from ..pipelines import PassVariant
from ..shaders import FragmentOutput, ShaderPart
from .base import TransparencyPass, register, scissor

_T = wgpu.TextureUsage
PEELED = FragmentOutput("_peel", "@location(0) vec4<f32>", "return premultiplied({color});")


@register
class PeelPass(TransparencyPass):
    name = "peel"
    cost_factor = 2.0  # a depth pass and a shading pass a layer
    shader = ShaderPart(("oit_peel",), PEEL, (PEELED,))

    def _state(self, frame: Frame) -> dict:
        st = self.state(frame)
        if st is not None:
            return st
        r = self.draws
        w, h = frame.target.width, frame.target.height
        fmt = "rgba32float" if "float32-blendable" in r.features else "rgba16float"
        accum = r.device.create_texture(size=(w, h, 1), format=fmt,
                                        usage=_T.RENDER_ATTACHMENT | _T.TEXTURE_BINDING)
        depths = [r.device.create_texture(size=(w, h, 1), format="depth32float",
                                          usage=_T.RENDER_ATTACHMENT | _T.TEXTURE_BINDING)
                  for _ in range(2)]
        opaque = frame.target.depth.create_view()
        binds = [r.layouts.bind_group(PEEL, opaque_depth=opaque,  # layer k samples depths[k-1]
                                      prev_depth=depths[(k + 1) % 2].create_view())
                 for k in range(2)]
        return self.keep(frame, {
            "fmt": fmt, "accum": accum.create_view(),
            "depths": [d.create_view() for d in depths], "binds": binds,
            "accum_bind": r.layouts.bind_group(PREMULTIPLIED_COMPOSITE,
                                               accum_tex=accum.create_view()),
            "bytes": w * h * ((16 if fmt == "rgba32float" else 8) + 2 * 4)})

    def steps(self, frame: Frame) -> int:
        return frame.scene.transparency.layers

    def encode(self, frame: Frame, enc, part: Part = WHOLE) -> None:
        st = self._state(frame)
        first, end = part.steps or (0, self.steps(frame))
        if first == 0:  # "no layer yet": the texture layer 0 samples holds the near depth
            enc.begin_render_pass(color_attachments=[], depth_stencil_attachment={
                "view": st["depths"][1], "depth_clear_value": frame.near_depth,
                "depth_load_op": "clear", "depth_store_op": "store"}).end()
        find = PassVariant(targets=(), depth=("less", True), group=PEEL, fragment="fs_peel_depth")
        shade = PassVariant(PEELED.suffix, ((st["fmt"], "under"),), ("equal", False))
        # (a pass's clear takes the whole texture, scissor or not: the depth textures hold
        # only the part's own tile while it runs, and accum is cleared by the first part)
        for k in range(first, end):
            depth = st["depths"][k % 2]
            pass_ = enc.begin_render_pass(color_attachments=[], depth_stencil_attachment={
                "view": depth, "depth_clear_value": frame.far_depth, "depth_load_op": "clear",
                "depth_store_op": "store"})
            pass_.set_bind_group(2, st["binds"][k % 2])
            scissor(pass_, part)
            self.draws.draw_meshes(pass_, frame, frame.transparent, find)
            pass_.end()
            pass_ = enc.begin_render_pass(
                color_attachments=[{"view": st["accum"], "clear_value": (0, 0, 0, 0),
                                    "load_op": "clear" if k == 0 and part.first else "load",
                                    "store_op": "store"}],
                depth_stencil_attachment={"view": depth, "depth_load_op": "load",
                                          "depth_store_op": "store"})
            scissor(pass_, part)
            self.draws.draw_meshes(pass_, frame, frame.transparent, shade)
            pass_.end()
        if part.last:
            self.composite(frame, enc, "fs_premultiplied", PREMULTIPLIED_COMPOSITE,
                           st["accum_bind"])
        frame.info["oit_memory_bytes"] = st["bytes"]
