"""MkDocs (gen-files) script: the home page is the README, its links made site-relative (the
README links docs/x.md, the site has x.md), so the two cannot disagree."""

from __future__ import annotations

from pathlib import Path

import mkdocs_gen_files

ROOT = Path(__file__).resolve().parents[2]

text = (ROOT / "README.md").read_text()
text = text.replace("](docs/", "](")
# the README's set-up and layout name repository paths; on the site they stay as code
with mkdocs_gen_files.open("index.md", "w") as f:
    f.write(text)
