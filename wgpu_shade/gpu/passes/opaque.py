"""The opaque pass: clear, then the opaque meshes (and, for ``sorted``, the blended ones after
them, straight-alpha "over", without depth writes).  With a ``chunk`` (gpu.chunks) it draws
that chunk's triangle ranges, scissored to its rectangle, over what the chunks before it drew
(the first one clears), and leaves MSAA unresolved: ``resolve_pass`` follows the last."""

from __future__ import annotations

from ..chunks import Chunk
from ..draws import Draws
from ..frame import Frame
from ..pipelines import PassVariant

OPAQUE = PassVariant()


def opaque_pass(draws: Draws, enc, frame: Frame, chunk: Chunk | None = None) -> None:
    tgt = frame.target
    msaa = frame.samples > 1
    load = "clear" if chunk is None or chunk.first else "load"
    pass_ = enc.begin_render_pass(
        color_attachments=[{
            "view": tgt.msaa_view if msaa else tgt.color_view,
            "resolve_target": tgt.color_view if msaa and chunk is None else None,
            "clear_value": tuple(float(c) for c in frame.scene.background), "load_op": load,
            "store_op": "store",
        }],
        depth_stencil_attachment={"view": tgt.depth_view, "depth_clear_value": frame.far_depth,
                                  "depth_load_op": load, "depth_store_op": "store"},
    )
    n = len(frame.opaque) - len(frame.blended)  # frame.opaque ends with the blended meshes
    opaque, blended = frame.opaque[:n], frame.blended
    ranges = None
    if chunk is not None:
        if chunk.rect is not None:
            pass_.set_scissor_rect(*chunk.rect)
        ranges = chunk.ranges
        opaque = [i for i in opaque if i in ranges]
        blended = [i for i in blended if i in ranges]
    if opaque:
        draws.draw_meshes(pass_, frame, opaque, OPAQUE, ranges)
    if blended:
        over = PassVariant(targets=((frame.fmt, "over"),),
                           depth=(frame.scene.render.depth_test, False))
        draws.draw_meshes(pass_, frame, blended, over, ranges)
    pass_.end()


def resolve_pass(enc, frame: Frame) -> None:
    """The MSAA resolve of a target the chunks drew (no draws: load, store, resolve)."""
    tgt = frame.target
    pass_ = enc.begin_render_pass(color_attachments=[{
        "view": tgt.msaa_view, "resolve_target": tgt.color_view, "load_op": "load",
        "store_op": "store"}])
    pass_.end()
