"""The opaque pass: clear, then the opaque meshes (and, for ``sorted``, the blended ones after
them, straight-alpha "over", without depth writes).  ``chunk`` (x, y, w, h; first, last)
scissors the pass to one chunk of the frame (gpu.chunks): the first chunk clears, the others
load what the chunks before them drew, and only the last one resolves MSAA."""

from __future__ import annotations

from typing import TYPE_CHECKING

from ..frame import Frame
from ..pipelines import PassVariant

if TYPE_CHECKING:
    from ..renderer import Renderer

OPAQUE = PassVariant()


def opaque_pass(renderer: Renderer, enc, frame: Frame,
                chunk: tuple[tuple[int, int, int, int], bool, bool] | None = None) -> None:
    tgt = frame.target
    msaa = frame.samples > 1
    rect, first, last = chunk or (None, True, True)
    load = "clear" if first else "load"
    pass_ = enc.begin_render_pass(
        color_attachments=[{
            "view": tgt.msaa_view if msaa else tgt.color_view,
            "resolve_target": tgt.color_view if msaa and last else None,
            "clear_value": tuple(float(c) for c in frame.scene.background), "load_op": load,
            "store_op": "store",
        }],
        depth_stencil_attachment={"view": tgt.depth_view, "depth_clear_value": frame.far_depth,
                                  "depth_load_op": load, "depth_store_op": "store"},
    )
    if rect is not None:
        pass_.set_scissor_rect(*rect)
    n = len(frame.opaque) - len(frame.blended)  # frame.opaque ends with the blended meshes
    renderer.draw_meshes(pass_, frame, frame.opaque[:n], OPAQUE)
    if frame.blended:
        over = PassVariant(targets=((frame.fmt, "over"),),
                           depth=(frame.scene.render.depth_test, False))
        renderer.draw_meshes(pass_, frame, frame.blended, over)
    pass_.end()
