"""``OUT_DIR/manifest.jsonl``: one JSON row a scene, appended and flushed as each finishes, so a
batch killed at any moment leaves a valid prefix (a torn last line is cut off when the file is
next opened).  A finished batch rewrites it (atomically) with the last row of each name, so
that a rerun's rows replace the earlier ones.  Rows: name, input, values, output, format,
status (``ok``/``error``), error, sha256, bytes, ms, variant, worker, attempts, recipe."""

from __future__ import annotations

import hashlib
import json
import os
from pathlib import Path
from typing import IO, Any

NAME = "manifest.jsonl"


def sha256_file(path: Path) -> str | None:
    h = hashlib.sha256()
    try:
        with path.open("rb") as f:
            for block in iter(lambda: f.read(1 << 20), b""):
                h.update(block)
    except OSError:
        return None
    return h.hexdigest()


def write_atomic(path: Path, data: bytes) -> None:
    """``data`` into a temporary file beside ``path``, then renamed over it: a reader (or a
    rerun after a kill) sees the old file or the whole new one, never part of one."""
    tmp = path.with_name(f".{path.name}.{os.getpid()}.tmp")
    try:
        tmp.write_bytes(data)
        os.replace(tmp, path)
    finally:
        tmp.unlink(missing_ok=True)


def remove_temporaries(folder: Path) -> int:
    """Temporary files a killed batch left behind (never renamed, so never an output)."""
    n = 0
    for p in folder.glob(".*.tmp"):
        p.unlink(missing_ok=True)
        n += 1
    return n


class Manifest:
    def __init__(self, out_dir: Path):
        self.path = Path(out_dir) / NAME
        self._file: IO[str] | None = None

    def load(self) -> dict[str, dict[str, Any]]:
        """The last row of each name; lines that do not parse (a torn last line) are left out."""
        rows: dict[str, dict[str, Any]] = {}
        try:
            text = self.path.read_text()
        except FileNotFoundError:
            return rows
        for line in text.splitlines():
            try:
                row = json.loads(line)
            except json.JSONDecodeError:
                continue
            if isinstance(row, dict) and isinstance(row.get("name"), str):
                rows[row["name"]] = row
        return rows

    def _repair(self) -> None:
        """Cut a torn last line, so the next row starts on a line of its own."""
        try:
            data = self.path.read_bytes()
        except FileNotFoundError:
            return
        if data and not data.endswith(b"\n"):
            with self.path.open("r+b") as f:
                f.truncate(data.rfind(b"\n") + 1)

    def append(self, row: dict[str, Any]) -> None:
        if self._file is None:
            self._repair()
            self._file = self.path.open("a")
        self._file.write(json.dumps(row, separators=(",", ":")) + "\n")
        self._file.flush()

    def close(self) -> None:
        if self._file is not None:
            self._file.close()
            self._file = None

    def compact(self, first: list[str]) -> None:
        """Rewrite with one row a name: ``first`` (this batch's items, in order), then any
        other names the folder's earlier batches left."""
        self.close()
        rows = self.load()
        mine = set(first)
        order = [n for n in first if n in rows] + [n for n in rows if n not in mine]
        text = "".join(json.dumps(rows[n], separators=(",", ":")) + "\n" for n in order)
        write_atomic(self.path, text.encode())
