"""A faster first use of each C type in wgpu-py's cffi (about 13 ms -> 0.2 ms a type).

wgpu-py talks to wgpu-native through cffi in ABI mode.  Each C type string it uses for the first
time (``ffi.new("WGPURenderPipelineDescriptor *")``, about 70 of them by the first image) goes
through cffi's ``Parser._parse``, which puts a ``typedef int NAME;`` line for *every* typedef of
the header (about 600) in front of the few characters to parse, and pycparser parses the lot:
13 ms a type, 0.9 s of a new process's first image.  Only the typedef names that occur in the
parsed text can change how it parses (a typedef name is lexed as a type, any other identifier
as an identifier), so :func:`install` gives the wgpu ffi's parser a ``_parse`` that declares
just those: the same syntax tree, the same cffi types.  The header's own ``cdef`` and anything
not shaped like a type string keep cffi's own ``_parse``.

It leans on cffi internals (``cparser._preprocess``, ``_common_type_names``, ``_get_parser``),
so it installs only on the cffi versions it was checked with and where those names exist, and
``WGPU_SHADE_FAST_FFI=0`` turns it off; tests/test_startup.py checks that every type wgpu-py
has parsed comes out equal both ways."""

from __future__ import annotations

import os
import re

_TYPE_PREFIX = "void __dummy(\n"  # what cffi's parse_type_and_quals hands to _parse
_IDENT = re.compile(r"[A-Za-z_]\w*")
CHECKED_CFFI = ((1, 15), (2, 2))  # [first, last) cffi versions this was checked with


def _supported(cparser, version: tuple) -> bool:
    names = ("_preprocess", "_common_type_names", "_get_parser", "CDEF_SOURCE_STRING", "lock")
    return (CHECKED_CFFI[0] <= version[:2] < CHECKED_CFFI[1]
            and all(hasattr(cparser, n) for n in names)
            and hasattr(cparser.Parser, "_parse"))


def fast_parse(parser, csource: str):
    """cffi's ``Parser._parse`` for a type string, with only the typedefs it names declared."""
    import pycparser
    from cffi import cparser

    src, macros = cparser._preprocess(csource)
    decls = parser._declarations
    names = set(_IDENT.findall(src))
    typedefs = sorted(n for n in names if "typedef " + n in decls)
    common = sorted(cparser._common_type_names(src) - set(typedefs))
    lines = ['# 1 "<cdef automatic initialization code>"',
             *(f"typedef int {n};" for n in typedefs + common),
             "typedef int __dotdotdotint__, __dotdotdotfloat__, __dotdotdot__;",
             f'# 1 "{cparser.CDEF_SOURCE_STRING}"', src, ""]
    lock = cparser.lock
    if lock is not None:
        lock.acquire()  # pycparser is not thread-safe (as in cffi)
    try:
        ast = cparser._get_parser().parse("\n".join(lines))
    except pycparser.c_parser.ParseError as e:
        parser.convert_pycparser_error(e, src)
    finally:
        if lock is not None:
            lock.release()
    return ast, macros, src


def install(ffi=None) -> bool:
    """Give wgpu-py's ffi (or ``ffi``) the fast type parse; False where it was left as it is
    (turned off, or a cffi this was not checked with).  Idempotent."""
    if os.environ.get("WGPU_SHADE_FAST_FFI", "1") == "0":
        return False
    import cffi
    from cffi import cparser

    if not _supported(cparser, tuple(cffi.__version_info__)):
        return False
    if ffi is None:
        from wgpu.backends.wgpu_native._ffi import ffi
    parser = ffi._parser
    if getattr(parser, "_wgpu_shade_fast", False):
        return True
    slow = parser._parse

    def _parse(csource: str):
        if csource.startswith(_TYPE_PREFIX) and len(csource) < 4096:
            return fast_parse(parser, csource)
        return slow(csource)

    parser._parse = _parse
    parser._wgpu_shade_fast = True
    return True
