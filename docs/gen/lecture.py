"""MkDocs (gen-files) script: the lecture page's figures, from examples/gallery/ (see
gallery_doc.py); figures without a committed PNG are rendered now."""

from __future__ import annotations

import sys
from pathlib import Path

import mkdocs_gen_files

sys.path.insert(0, str(Path(__file__).resolve().parent))
import gallery_doc  # noqa: E402

with mkdocs_gen_files.open(gallery_doc.PAGE, "a") as f:
    f.write("\n\n" + gallery_doc.lecture_markdown())

for name in gallery_doc.figure_names():
    if not (gallery_doc.IMAGES / f"{name}.png").is_file():
        with mkdocs_gen_files.open(f"gallery/{name}.png", "wb") as f:
            f.write(gallery_doc.render_png(name))
