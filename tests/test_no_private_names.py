"""No module of wgpu_shade reaches into another package's private names or patches it.

Read with ``ast`` from the source of every module under ``wgpu_shade/``:

* ``import x._y``, ``from x._y import z`` and ``from x import _y`` where ``x`` is not
  wgpu_shade's own (relative imports and ``wgpu_shade.*`` are);
* ``name._attr`` (and ``getattr(name, "_attr")``, ``setattr``, ``hasattr``, ``delattr``)
  where ``name`` was bound by an import of another package: the module itself or a name
  imported from it (``from cffi import FFI``; ``from wgpu.backends.wgpu_native import ffi``);
* ``importlib.import_module("x._y")`` and ``__import__("x._y")``;
* an assignment or ``del`` of an attribute of such a name (``FFI.cdef = ...``: a patch).

A name is private when it starts with ``_`` and is not a dunder (``__version__``, ``__file__``
are public).  The standard library's documented underscore names are allowed
(:data:`STDLIB_DOCUMENTED`, and namedtuple's API on anything); any other private name of the
standard library is refused like a third-party one."""

from __future__ import annotations

import ast
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
PACKAGE = ROOT / "wgpu_shade"

# documented in the Python library reference despite the underscore
STDLIB_DOCUMENTED = frozenset({
    "os._exit", "sys._getframe", "sys._current_frames", "sys._current_exceptions",
    "sys._xoptions", "sys._clear_type_cache", "sys._debugmallocstats", "sys._is_gil_enabled",
    "sys._enablelegacywindowsfsencoding", "sys._emscripten_info",
})
NAMEDTUPLE_API = frozenset({"_replace", "_asdict", "_fields", "_field_defaults", "_make"})

# Uses in modules that this change does not own, each to go when its module is fixed (the
# test below also fails when one of them is no longer there, so the list cannot go stale).
def _private(part: str) -> bool:
    return part.startswith("_") and not (part.startswith("__") and part.endswith("__"))


def _own(module: str) -> bool:
    return module == "wgpu_shade" or module.startswith("wgpu_shade.")


def _allowed(dotted: str) -> bool:
    if dotted in STDLIB_DOCUMENTED or dotted.rsplit(".", 1)[-1] in NAMEDTUPLE_API:
        return True
    return False


def _first_private(dotted: str) -> str | None:
    """``dotted`` cut after its first private part, or None when it has none."""
    parts = dotted.split(".")
    for i, part in enumerate(parts):
        if _private(part):
            return ".".join(parts[:i + 1])
    return None


def _bindings(tree: ast.AST) -> dict[str, str]:
    """{local name: the dotted name it stands for} for every import of another package."""
    bound: dict[str, str] = {}
    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            for a in node.names:
                if _own(a.name):
                    continue
                if a.asname:
                    bound[a.asname] = a.name
                else:
                    root = a.name.split(".")[0]
                    bound[root] = root
        elif isinstance(node, ast.ImportFrom) and not node.level and node.module:
            if _own(node.module):
                continue
            for a in node.names:
                if a.name != "*":
                    bound[a.asname or a.name] = f"{node.module}.{a.name}"
    return bound


def _dotted(node: ast.AST, bound: dict[str, str]) -> str | None:
    """The dotted name an expression ``a.b.c`` stands for, when ``a`` is an imported name."""
    attrs = []
    while isinstance(node, ast.Attribute):
        attrs.append(node.attr)
        node = node.value
    if isinstance(node, ast.Name) and node.id in bound:
        return ".".join([bound[node.id], *reversed(attrs)])
    return None


def private_uses(source: str, filename: str = "<source>") -> list[tuple[int, str]]:
    """[(line, the private name used)] of ``source``; patches read as ``patch: NAME``."""
    tree = ast.parse(source, filename)
    bound = _bindings(tree)
    found: list[tuple[int, str]] = []

    def check(line: int, dotted: str, kind: str = "") -> None:
        cut = _first_private(dotted)
        if cut is not None and not _allowed(cut):
            found.append((line, kind + cut))

    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            for a in node.names:
                if not _own(a.name):
                    check(node.lineno, a.name)
        elif isinstance(node, ast.ImportFrom) and not node.level and node.module:
            if not _own(node.module):
                check(node.lineno, node.module)
                for a in node.names:
                    check(node.lineno, f"{node.module}.{a.name}")
        elif isinstance(node, ast.Attribute):
            base = _dotted(node.value, bound)
            if base is not None:
                check(node.lineno, f"{base}.{node.attr}")
                if isinstance(node.ctx, (ast.Store, ast.Del)):
                    found.append((node.lineno, f"patch: {base}.{node.attr}"))
        elif isinstance(node, ast.Call) and node.args:
            func = node.func
            name = func.id if isinstance(func, ast.Name) else (
                func.attr if isinstance(func, ast.Attribute) else None)
            first = node.args[0]
            if name in ("getattr", "setattr", "hasattr", "delattr") and len(node.args) > 1:
                base, attr = _dotted(first, bound), node.args[1]
                if (base is not None and isinstance(attr, ast.Constant)
                        and isinstance(attr.value, str)):
                    check(node.lineno, f"{base}.{attr.value}")
                    if name in ("setattr", "delattr"):
                        found.append((node.lineno, f"patch: {base}.{attr.value}"))
            elif (name in ("import_module", "__import__") and isinstance(first, ast.Constant)
                    and isinstance(first.value, str) and not _own(first.value)):
                check(node.lineno, first.value)
    return sorted(set(found))


def _modules() -> list[Path]:
    return sorted(PACKAGE.rglob("*.py"))


def test_the_checker_finds_what_it_should():
    src = """
import os, sys, numpy as np
import pydantic._internal._fields
from pydantic._internal import _fields
from cffi import cparser, FFI
from cffi import _private_thing
from wgpu.backends.wgpu_native import ffi
from . import _own_private
from wgpu_shade.gpu import _also_ours
import importlib
os._exit(0); sys._getframe(); np.__version__
cparser._preprocess("x")
ffi._parser
getattr(ffi, "_backend")
FFI.cdef = None
importlib.import_module("pydantic._internal")
_own_private._x; _also_ours._y
Point = __import__("collections").namedtuple("Point", "x")
Point(1)._replace(x=2)
sys._git
"""
    got = {name for _, name in private_uses(src)}
    assert got == {
        "pydantic._internal", "cffi._private_thing", "cffi.cparser._preprocess",
        "wgpu.backends.wgpu_native.ffi._parser", "wgpu.backends.wgpu_native.ffi._backend",
        "patch: cffi.FFI.cdef", "sys._git",
    }, got


def test_no_module_uses_another_packages_private_names():
    """Every module under wgpu_shade/: no third-party (or undocumented stdlib) private name,
    no patched attribute of another package."""
    found: dict[tuple[str, str], int] = {}
    for path in _modules():
        rel = path.relative_to(ROOT).as_posix()
        for line, name in private_uses(path.read_text(encoding="utf-8"), rel):
            found.setdefault((rel, name), line)
    assert not found, "private names of other packages:\n" + "\n".join(
        f"  {rel}:{line}: {name}" for (rel, name), line in sorted(found.items()))
    assert len(_modules()) > 50  # the package, not an empty folder
