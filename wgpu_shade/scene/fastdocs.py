"""A faster pydantic ``use_attribute_docstrings`` for the scene's models (the same descriptions).

The scene's models take each field's description from the docstring under it
(``use_attribute_docstrings``).  On Python < 3.13 pydantic finds each class's source by walking
the stack (``inspect.getmodule`` and ``findsource`` on the frames, each a scan of
``sys.modules``), cuts the class's block out with the tokenizer and parses it: about 45 ms of
the schema's import, a new process's first image.  :func:`install` has pydantic's
``extract_docstrings_from_cls`` answer the classes of one module (schema.py) from one parse of
that module's source instead: each top-level class's node through pydantic's own
``DocstringVisitor``, as pydantic does with the node it parses from the class's block.  Any
other class, a class name defined twice, or a source that cannot be read goes to pydantic's
own function.  It is only used with the pydantic versions it was checked with, and
``WGPU_SHADE_FAST_DOCS=0`` turns it off; tests/test_fast_docs.py checks that every model's JSON
schema (every description in it) is the one pydantic's own search gives."""

from __future__ import annotations

import ast
import os
import sys
from collections import Counter
from collections.abc import Callable
from typing import Any

CHECKED_PYDANTIC = ((2, 10), (2, 15))  # [first, last) pydantic versions this was checked with


def class_docstrings(source: str) -> dict[str, dict[str, str]]:
    """{class name: {field: docstring}} of every top-level class of ``source`` whose name is
    defined once, by pydantic's DocstringVisitor."""
    from pydantic._internal._docs_extraction import DocstringVisitor

    classes = [n for n in ast.parse(source).body if isinstance(n, ast.ClassDef)]
    once = {name for name, k in Counter(n.name for n in classes).items() if k == 1}
    out = {}
    for node in classes:
        if node.name in once:
            visitor = DocstringVisitor()
            visitor.generic_visit(node)
            out[node.name] = visitor.attrs
    return out


def _supported() -> bool:
    import pydantic
    from pydantic._internal import _docs_extraction, _fields

    version = tuple(int(p) for p in pydantic.VERSION.split(".")[:2])
    return (sys.version_info < (3, 13) and CHECKED_PYDANTIC[0] <= version < CHECKED_PYDANTIC[1]
            and hasattr(_docs_extraction, "DocstringVisitor")
            and getattr(_fields, "extract_docstrings_from_cls", None)
            is _docs_extraction.extract_docstrings_from_cls)


def install(module: str, path: str) -> Callable[[], None]:
    """While ``module`` (its source at ``path``) defines its models: pydantic's docstring
    search answers its classes from one parse.  Returns the function that puts pydantic's own
    back (a no-op where it was left as it is: turned off, not checked, source unreadable)."""
    if os.environ.get("WGPU_SHADE_FAST_DOCS", "1") == "0" or not _supported():
        return lambda: None
    from pydantic._internal import _fields

    try:
        with open(path, encoding="utf-8") as f:
            docs = class_docstrings(f.read())
    except (OSError, SyntaxError, UnicodeDecodeError):
        return lambda: None
    original = _fields.extract_docstrings_from_cls

    def extract(cls: type[Any], use_inspect: bool = False) -> dict[str, str]:
        if cls.__module__ == module and cls.__qualname__ in docs:
            return dict(docs[cls.__qualname__])
        return original(cls, use_inspect=use_inspect)

    _fields.extract_docstrings_from_cls = extract

    def restore() -> None:
        _fields.extract_docstrings_from_cls = original

    return restore
