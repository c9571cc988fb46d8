"""``OUT_DIR/index.html``: the batch's contact sheet, written after every run from the manifest's
rows.  Each image with its settings (the swept values, its time, its status or error); for a
sweep, a grid: the last swept path across, every other combination (and each source) down.
Offline: the images are the folder's own files, no script."""

from __future__ import annotations

import html
import json
from collections.abc import Sequence
from pathlib import Path
from typing import Any

SHOWN = (".png", ".jpg", ".webp", ".gif")  # outputs a browser shows as pictures
THUMB_PX = 220


def _value(v: Any) -> str:
    return v if isinstance(v, str) else json.dumps(v)


def _cell(row: dict[str, Any], skip: Sequence[str] = ()) -> str:
    out = row.get("output")
    if row.get("status") != "ok" or out is None:
        body = f'<div class="err">{html.escape(str(row.get("error")))}</div>'
    elif Path(out).suffix in SHOWN:
        body = (f'<a href="{html.escape(out)}"><img src="{html.escape(out)}" '
                f'loading="lazy" alt="{html.escape(row["name"])}"></a>')
    else:
        body = f'<a href="{html.escape(out)}">{html.escape(out)}</a>'
    settings = "<br>".join(f"{html.escape(p)} = {html.escape(_value(v))}"
                           for p, v in row.get("values", {}).items() if p not in skip)
    ms = f'{row["ms"]:.0f} ms' if row.get("ms") else ""
    return (f'<figure>{body}<figcaption><b>{html.escape(row["name"])}</b><br>{settings}'
            f'<br><small>{html.escape(row.get("input") or "")} {ms}</small></figcaption>'
            "</figure>")


def grid(rows: list[dict[str, Any]], paths: Sequence[str]) -> str:
    """A table: the last swept path's values across, the rest (input, other values) down."""
    across = paths[-1]
    cols = list(dict.fromkeys(_value(r["values"].get(across)) for r in rows))
    lines: dict[str, dict[str, dict]] = {}
    for r in rows:
        key = " · ".join([r.get("input") or "", *(f"{p} = {_value(r['values'].get(p))}"
                                                  for p in paths[:-1])])
        lines.setdefault(key, {})[_value(r["values"].get(across))] = r
    head = "".join(f"<th>{html.escape(across)} = {html.escape(c)}</th>" for c in cols)
    body = "".join(
        f"<tr><th>{html.escape(k)}</th>"
        + "".join(f"<td>{_cell(cells[c], [across]) if c in cells else ''}</td>" for c in cols)
        + "</tr>" for k, cells in lines.items())
    return f"<table><tr><th></th>{head}</tr>{body}</table>"


def write_index(out_dir: Path, rows: list[dict[str, Any]], paths: Sequence[str],
                extra: Sequence[Path] = ()) -> Path:
    """Writes and returns ``out_dir/index.html`` (``paths``: the sweep's, in --set order;
    ``extra``: further files to show first, such as the orbit animations)."""
    ok = sum(r.get("status") == "ok" for r in rows)
    shown = "".join(f'<figure><img src="{html.escape(p.name)}" alt="{html.escape(p.name)}">'
                    f"<figcaption>{html.escape(p.name)}</figcaption></figure>" for p in extra)
    body = (grid(rows, paths) if paths and rows else
            '<div class="sheet">' + "".join(_cell(r) for r in rows) + "</div>")
    page = f"""<!doctype html>
<html lang="en"><head><meta charset="utf-8">
<title>wgpu-shade batch: {html.escape(out_dir.name)}</title>
<style>
body {{ font: 14px system-ui, sans-serif; margin: 1.5em; }}
img {{ max-width: {THUMB_PX}px; image-rendering: auto; display: block; }}
figure {{ display: inline-block; vertical-align: top; margin: 0 1em 1em 0; }}
figcaption {{ max-width: {THUMB_PX}px; overflow-wrap: anywhere; }}
table {{ border-collapse: collapse; }} td, th {{ border: 1px solid #ccc; padding: 4px; }}
.err {{ color: #a00; max-width: {THUMB_PX}px; }}
</style></head><body>
<h1>{html.escape(out_dir.name)}</h1>
<p>{len(rows)} images, {ok} ok, {len(rows) - ok} failed; every recipe in
<a href="manifest.jsonl">manifest.jsonl</a>.</p>
{shown}{body}
</body></html>
"""
    path = out_dir / "index.html"
    path.write_text(page, encoding="utf-8")
    return path
