"""transparency = weighted: weighted blended OIT (McGuire & Bavoil 2013), one geometry pass into
an accumulation and a revealage target, then a full-screen composite (see oit_weighted.wgsl)."""

from __future__ import annotations

import wgpu

from ..bindings import WEIGHTED_COMPOSITE
from ..chunks import WHOLE, Part
from ..frame import Frame
from ..pipelines import PassVariant
from ..shaders import FragmentOutput, ShaderPart
from .base import TransparencyPass, register, scissor

_T = wgpu.TextureUsage
WEIGHTED = FragmentOutput("_weighted", "WeightedOut",
                          "return weighted({color}, {eye_depth}, f.clip.z);")


@register
class WeightedPass(TransparencyPass):
    name = "weighted"
    shader = ShaderPart(("oit_weighted",), outputs=(WEIGHTED,))

    def _state(self, frame: Frame) -> dict:
        f32 = (frame.scene.render.oit_precision == "f32"
               and "float32-blendable" in self.draws.features)
        st = self.state(frame, f32)
        if st is not None:
            return st
        dev = self.draws.device
        size = (frame.target.width, frame.target.height, 1)
        usage = _T.RENDER_ATTACHMENT | _T.TEXTURE_BINDING
        fa, fr = ("rgba32float", "r32float") if f32 else ("rgba16float", "r16float")
        accum = dev.create_texture(size=size, format=fa, usage=usage)
        reveal = dev.create_texture(size=size, format=fr, usage=usage)
        return self.keep(frame, {
            "formats": (fa, fr), "accum": accum.create_view(), "reveal": reveal.create_view(),
            "bind": self.draws.layouts.bind_group(
                WEIGHTED_COMPOSITE, accum_tex=accum.create_view(),
                reveal_tex=reveal.create_view()),
            "bytes": size[0] * size[1] * (16 + 4 if f32 else 8 + 2)}, f32)

    def encode(self, frame: Frame, enc, part: Part = WHOLE) -> None:
        st = self._state(frame)
        fa, fr = st["formats"]
        load = "clear" if part.first else "load"
        pass_ = enc.begin_render_pass(
            color_attachments=[
                {"view": st["accum"], "clear_value": (0, 0, 0, 0), "load_op": load,
                 "store_op": "store"},
                {"view": st["reveal"], "clear_value": (1, 1, 1, 1), "load_op": load,
                 "store_op": "store"}],
            depth_stencil_attachment={"view": frame.target.depth_view, "depth_load_op": "load",
                                      "depth_store_op": "store"},
        )
        pv = PassVariant(WEIGHTED.suffix, ((fa, "add"), (fr, "reveal")),
                         (frame.scene.render.depth_test, False))
        scissor(pass_, part)
        self.draws.draw_meshes(pass_, frame, frame.transparent, pv)
        pass_.end()
        if part.last:
            self.composite(frame, enc, "fs_weighted", WEIGHTED_COMPOSITE, st["bind"])
        frame.info["oit_memory_bytes"] = st["bytes"]
