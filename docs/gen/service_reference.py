"""MkDocs (gen-files) script: appends the service reference, from the app's OpenAPI document,
to reference/service.md."""

from __future__ import annotations

import sys
from pathlib import Path

import mkdocs_gen_files

sys.path.insert(0, str(Path(__file__).resolve().parent))
import service_doc  # noqa: E402

with mkdocs_gen_files.open(service_doc.PAGE, "a") as f:
    f.write("\n\n" + service_doc.service_markdown())
