"""Blend states, named once: pipelines ask for them by name."""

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
