"""MkDocs (gen-files) script: the cookbook page, each recipe run as shown for its image."""

from __future__ import annotations

import sys
from pathlib import Path

import mkdocs_gen_files

sys.path.insert(0, str(Path(__file__).resolve().parent))
import cookbook_doc  # noqa: E402

for recipe in cookbook_doc.RECIPES:
    with mkdocs_gen_files.open(f"cookbook/{recipe.slug}.png", "wb") as f:
        f.write(cookbook_doc.run(recipe))
with mkdocs_gen_files.open("cookbook.md", "w") as f:
    f.write(cookbook_doc.page())
