"""Render passes beyond the opaque one: one module per transparency mode, each putting the
transparent meshes of a frame over the opaque image already in the colour target.

A pass module exposes ``encode(renderer, frame, encoder)``; ``frame`` is the renderer's
:class:`~wgpu_shade.renderer.Frame`.  Blend states are named here once, and here is the
full-screen composite the modes share."""

from __future__ import annotations


def _blend(src: str, dst: str, src_a: str | None = None, dst_a: str | None = None) -> dict:
    return {"color": {"src_factor": src, "dst_factor": dst, "operation": "add"},
            "alpha": {"src_factor": src_a or src, "dst_factor": dst_a or dst, "operation": "add"}}


BLENDS: dict[str, dict | None] = {
    "replace": None,
    # straight-alpha "over" (sorted): C = α·I + (1 − α)·C, A = α + (1 − α)·A
    "over": _blend("src-alpha", "one-minus-src-alpha", "one", "one-minus-src-alpha"),
    # premultiplied "over" (composites): C = C_src + (1 − A_src)·C
    "premultiplied_over": _blend("one", "one-minus-src-alpha"),
    # front-to-back "under" (peeling): C = C + (1 − A)·C_src
    "under": _blend("one-minus-dst-alpha", "one"),
    "add": _blend("one", "one"),
    "reveal": _blend("zero", "one-minus-src"),  # R = R·(1 − α)
}


def composite(renderer, frame, enc, entry: str, layout: str, bind) -> None:
    """Full-screen premultiplied "over" of the transparent result onto the colour target,
    scissored to the transparent meshes' window rectangle."""
    rect = frame.transparent_rect()
    if rect[2] == 0 or rect[3] == 0:
        return  # nothing transparent on screen
    pass_ = enc.begin_render_pass(color_attachments=[{
        "view": frame.target["color_view"], "load_op": "load", "store_op": "store"}])
    pass_.set_scissor_rect(*rect)
    pass_.set_pipeline(renderer.composite_pipeline(entry, frame.fmt, "premultiplied_over", layout,
                                                   frame.scene.reversed_z))
    pass_.set_bind_group(0, bind)
    pass_.draw(3)
    pass_.end()
