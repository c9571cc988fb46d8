"""MkDocs (gen-files) script: appends the generated tables and the example meshes' measured
sizes to scene/reference.md, whose hand-written head introduces them."""

from __future__ import annotations

import sys
from pathlib import Path

import mkdocs_gen_files

sys.path.insert(0, str(Path(__file__).resolve().parent))
import meshes_doc  # noqa: E402
import schema_doc  # noqa: E402

with mkdocs_gen_files.open(schema_doc.PAGE, "a") as f:
    f.write("\n\n" + schema_doc.reference_markdown() + "\n" + meshes_doc.markdown())
