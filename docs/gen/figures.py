"""MkDocs (gen-files) script: renders docs/figures/*.json whose PNG is not committed."""

from __future__ import annotations

import sys
from pathlib import Path

import mkdocs_gen_files

sys.path.insert(0, str(Path(__file__).resolve().parent))
import figures_doc  # noqa: E402

for scene in figures_doc.scenes():
    if not scene.with_suffix(".png").is_file():
        with mkdocs_gen_files.open(f"figures/{scene.stem}.png", "wb") as f:
            f.write(figures_doc.render_png(scene))

# the gallery's pre-rendered figures (the physical reference's: docs/gen/truth_figures.py)
GALLERY_FIGURES = Path(__file__).resolve().parents[2] / "examples" / "gallery" / "figures"
for png in sorted(GALLERY_FIGURES.glob("*.png")):
    with mkdocs_gen_files.open(f"figures/{png.name}", "wb") as f:
        f.write(png.read_bytes())
