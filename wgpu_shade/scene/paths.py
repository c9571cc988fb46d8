"""Scene-relative file names: the one place a name a scene (or a file it names) gives is turned
into a path, and where a sandbox is enforced (an OBJ's MTL and textures stay in the OBJ's
folder; the service's uploads stay in their upload folder)."""

from __future__ import annotations

import os
import re
from pathlib import Path

from .schema import SceneError


def resolve(name: str | Path, base_dir: str | Path | None, where: str, *,
            within: str | Path | None = None, sandbox: str = "the folder it must stay in") -> Path:
    """``name`` joined to ``base_dir`` when it is relative (absolute names, and any name when
    ``base_dir`` is empty, are taken as they are).

    With ``within`` (a sandbox root) the joined path is resolved (``..`` and symlinks followed)
    and returned only if it lies inside that root (the root itself does not count); otherwise a
    SceneError "``where`` 'name' leaves ``sandbox``" names the field and the name as given,
    never a server path (``sandbox`` says in words what the root is)."""
    path = Path(name)
    if base_dir and not path.is_absolute():
        path = Path(base_dir) / path
    if within is None:
        return path
    root = Path(within).resolve()
    full = path.resolve()
    if full == root or not full.is_relative_to(root):
        raise SceneError(f"{where} {str(name)!r} leaves {sandbox}")
    return full


def _forms(folder: str | Path) -> list[str]:
    """``folder`` as given, absolute and resolved: the ways a path under it can be spelt."""
    forms = {str(folder), os.path.abspath(folder)}
    try:
        forms.add(str(Path(folder).resolve()))
    except (OSError, RuntimeError):
        pass
    return sorted((f for f in forms if f not in ("", ".", os.sep)), key=len, reverse=True)


def shown(name: str | Path, base_dir: str | Path | None) -> str:
    """How an error names a file: a relative name as given; an absolute one (an MTL's texture,
    a glTF's embedded image) relative to the scene's folder when it lies inside it, so that the
    service's upload folder is never shown."""
    text = str(name)
    return scrub(text, base_dir) if base_dir and Path(text).is_absolute() else text


def scrub(text: str, folder: str | Path | None) -> str:
    """``text`` (an error message) with ``folder`` cut from every path in it, so that a file
    inside it is named relative to it."""
    if not folder:
        return text
    for form in _forms(folder):
        f = re.escape(form)
        text = re.sub(rf"(?<![\w.~/-]){f}{re.escape(os.sep)}+", "", text)
        text = re.sub(rf"(?<![\w.~/-]){f}(?![\w.~/-])", ".", text)
    return text
