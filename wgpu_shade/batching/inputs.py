"""What a batch renders: its inputs (scene files, folders and globs of them, ``.jsonl`` files
with a scene a line, mesh files named or globbed: a scene of that mesh, as everywhere, see
scene.sources) expanded into sources, each with a name for its outputs.  Reading a
source's text is cheap and happens here; parsing it is the driver's, per item, so that a bad
scene is an error row and never a stopped batch."""

from __future__ import annotations

import glob
import hashlib
import json
from collections.abc import Iterable, Iterator
from dataclasses import dataclass
from importlib import resources
from pathlib import Path

from ..scene import sources
from ..scene.sources import MESH_SUFFIXES

SCENE_SUFFIXES = (".json", ".jsonl")
MAX_INPUT_BYTES = 64 * 1024 * 1024  # one scene file or one .jsonl line (a named limit)


class UsageError(ValueError):
    """A batch that cannot start: an input that does not exist or holds no scenes, a bad
    ``--set``, format or executor option (exit status 2)."""


@dataclass(frozen=True)
class Source:
    """One scene as given: ``name`` (outputs are named after it), ``label`` (the input as the
    manifest shows it: a path, or ``path:LINE`` for a .jsonl line), its JSON ``text`` and the
    folder its relative mesh files are looked up in."""

    name: str
    label: str
    text: str
    base_dir: str

    @property
    def digest(self) -> str:
        return hashlib.sha256(self.text.encode()).hexdigest()


def default_source() -> Source:
    """The built-in scene (``wgpu-shade render``'s default), when a batch names no input."""
    path = resources.files("wgpu_shade") / "scenes" / "default.json"
    return Source("default", "<built-in>", path.read_text(), str(Path.cwd()))


def _read(path: Path) -> str:
    size = path.stat().st_size
    if size > MAX_INPUT_BYTES:
        raise UsageError(f"{path}: {size} bytes, over the limit of {MAX_INPUT_BYTES} a file")
    return path.read_text()


def _lines(path: Path) -> Iterator[Source]:
    base = str(path.resolve().parent)
    for i, line in enumerate(_read(path).splitlines(), 1):
        if line.strip():
            yield Source(f"{path.stem}-{i:05d}", f"{path}:{i}", line, base)


def _file(path: Path, name: str) -> Iterator[Source]:
    if path.suffix.lower() in MESH_SUFFIXES:
        data, folder = sources.scene_data(path)
        yield Source(name, str(path), json.dumps(data), str(folder))
    elif path.suffix.lower() == ".jsonl":
        yield from _lines(path)
    else:
        yield Source(name, str(path), _read(path), str(path.resolve().parent))


def _folder(folder: Path) -> Iterator[Source]:
    files = sorted(p for p in folder.rglob("*") if p.suffix.lower() in SCENE_SUFFIXES
                   and p.is_file())
    for p in files:  # a/b.json -> a__b: names unique within the folder
        yield from _file(p, "__".join(p.relative_to(folder).with_suffix("").parts))


def expand(inputs: Iterable[str | Path]) -> list[Source]:
    """Every source of ``inputs``, in order (a folder's and a glob's files sorted); none: the
    built-in scene.  Raises UsageError for an input that is missing or holds no scene file."""
    inputs = [str(i) for i in inputs]
    if not inputs:
        return [default_source()]
    out: list[Source] = []
    for given in inputs:
        path = Path(given)
        if path.is_dir():
            found = list(_folder(path))
        elif path.is_file():
            found = list(_file(path, path.stem))
        elif glob.has_magic(given):
            found = [s for p in sorted(glob.glob(given, recursive=True))
                     if Path(p).is_file()
                     and Path(p).suffix.lower() in (*SCENE_SUFFIXES, *MESH_SUFFIXES)
                     for s in _file(Path(p), Path(p).stem)]
        else:
            raise UsageError(f"input {given!r}: no such file or folder")
        if not found:
            raise UsageError(f"input {given!r}: no scene files (.json, .jsonl) in it")
        out.extend(found)
    return out
