"""The offline HTML summary of golden failures (``--wgpu-shade-report DIR``): per failure the
golden, the result and the heat map of |difference| side by side, as pytest-mpl shows them.
Every image is a file in DIR, referenced by a relative path: no network, no scripts."""

from __future__ import annotations

import html
import os
from dataclasses import dataclass
from pathlib import Path

STYLE = """body{font-family:sans-serif;margin:1.5em;background:#fafafa;color:#222}
section{background:#fff;border:1px solid #ccc;margin:1em 0;padding:.5em 1em}
.row{display:flex;gap:1em;flex-wrap:wrap}figure{margin:0}
img{image-rendering:pixelated;min-width:192px;border:1px solid #999;background:#ddd}
figcaption{font-size:90%;text-align:center}pre{white-space:pre-wrap;font-size:85%}
.missing{width:192px;height:192px;display:flex;align-items:center;justify-content:center;
border:1px dashed #999}"""


@dataclass(frozen=True)
class Failure:
    """One failed golden check; paths are absolute, None where that image does not exist."""

    nodeid: str
    name: str
    message: str
    golden: Path | None
    actual: Path
    diff: Path | None


def _figure(path: Path | None, caption: str, root: Path) -> str:
    if path is None:
        return (f'<figure><div class="missing">none</div>'
                f"<figcaption>{html.escape(caption)}</figcaption></figure>")
    rel = Path(os.path.relpath(path, root)).as_posix()
    return (f'<figure><img src="{html.escape(rel)}" alt="{html.escape(caption)}">'
            f"<figcaption>{html.escape(caption)}</figcaption></figure>")


def _section(f: Failure, root: Path) -> str:
    figures = "".join([_figure(f.golden, "golden", root), _figure(f.actual, "result", root),
                       _figure(f.diff, "|difference|", root)])
    return (f'<section class="failure"><h2>{html.escape(f.name)}</h2>'
            f"<p><code>{html.escape(f.nodeid)}</code></p>"
            f'<div class="row">{figures}</div><pre>{html.escape(f.message)}</pre></section>')


def write(directory: Path, failures: list[Failure]) -> Path:
    """``directory/index.html``; the images must lie under ``directory``."""
    directory.mkdir(parents=True, exist_ok=True)
    head = (f"{len(failures)} golden failure{'s' if len(failures) != 1 else ''}"
            if failures else "no golden failures")
    body = "".join(_section(f, directory) for f in failures)
    page = (f'<!DOCTYPE html><html lang="en"><head><meta charset="utf-8">'
            f"<title>wgpu-shade: {head}</title><style>{STYLE}</style></head>"
            f'<body><h1 id="summary">wgpu-shade: {head}</h1>'
            f"<p>golden | result | heat map of |difference| (black 0, white the largest)</p>"
            f"{body}</body></html>\n")
    path = directory / "index.html"
    path.write_text(page, encoding="utf-8")
    return path
