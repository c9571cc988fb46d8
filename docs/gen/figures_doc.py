"""The figures of the hand-written pages: docs/figures/<name>.json scenes, their PNGs beside
them (``python docs/gen/figures_doc.py --write`` renders them; a scene without its PNG is
rendered while the site is built)."""

from __future__ import annotations

import sys
from pathlib import Path

FIGURES = Path(__file__).resolve().parents[1] / "figures"


def scenes() -> list[Path]:
    return sorted(FIGURES.glob("*.json"))


def render_png(scene: Path) -> bytes:
    from wgpu_shade import render
    from wgpu_shade.encode import png8_pillow

    return png8_pillow(render(scene).color)


if __name__ == "__main__":
    if sys.argv[1:] != ["--write"]:
        sys.exit("usage: python docs/gen/figures_doc.py --write")
    for s in scenes():
        s.with_suffix(".png").write_bytes(render_png(s))
        print("wrote", s.with_suffix(".png"))
