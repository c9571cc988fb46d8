"""The opaque pass: clear, then the opaque meshes (and, for ``sorted``, the blended ones after
them, straight-alpha "over", without depth writes)."""

from __future__ import annotations

from typing import TYPE_CHECKING

from ..frame import Frame
from ..pipelines import PassVariant

if TYPE_CHECKING:
    from ..renderer import Renderer

OPAQUE = PassVariant()


def opaque_pass(renderer: Renderer, enc, frame: Frame) -> None:
    tgt = frame.target
    msaa = frame.samples > 1
    pass_ = enc.begin_render_pass(
        color_attachments=[{
            "view": tgt.msaa_view if msaa else tgt.color_view,
            "resolve_target": tgt.color_view if msaa else None,
            "clear_value": tuple(float(c) for c in frame.scene.background), "load_op": "clear",
            "store_op": "store",
        }],
        depth_stencil_attachment={"view": tgt.depth_view, "depth_clear_value": frame.far_depth,
                                  "depth_load_op": "clear", "depth_store_op": "store"},
    )
    n = len(frame.opaque) - len(frame.blended)  # frame.opaque ends with the blended meshes
    renderer.draw_meshes(pass_, frame, frame.opaque[:n], OPAQUE)
    if frame.blended:
        over = PassVariant(targets=((frame.fmt, "over"),),
                           depth=(frame.scene.render.depth_test, False))
        renderer.draw_meshes(pass_, frame, frame.blended, over)
    pass_.end()
