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
has parsed comes out equal both ways.

The header itself (about 100 kB of C) is parsed once per process by ``ffi.cdef`` when wgpu-py's
backend is imported: 0.17 s of pycparser and cffi.  :func:`load_wgpu_native` imports that
backend with ``cdef`` answered from a cache file instead: the parser's state after parsing that
very text (its declarations, constants and counters: cffi model objects, no C types yet),
pickled, keyed by the SHA-256 of the header text and the cffi, pycparser and Python versions.
The file lives in :func:`cache_dir` (``WGPU_SHADE_CACHE_DIR``, else ``$XDG_CACHE_HOME/wgpu_shade``
or ``~/.cache/wgpu_shade``), is written atomically (a temporary file renamed), carries a digest
of its payload, and the folder's ``cdef-*`` files are kept within :data:`CACHE_BYTES`
(``WGPU_SHADE_CACHE_BYTES``; oldest dropped first).  A missing, corrupt, truncated or foreign
file is ignored: the header is parsed as usual and the file rewritten.
``WGPU_SHADE_FFI_CACHE=0`` turns the cache off.  Like any pickle, the cache trusts its folder:
it is made private (0700) to the user.

The same goes for the type strings wgpu-py parses one by one after that (about 70 by the first
image, ~20-40 ms even with the fast parse): :func:`load_wgpu_native` answers
``parse_type_and_quals`` from a second file (``cdef-<key>.types.pickle``) where it has the
string, and at exit writes the ones it had to parse.  An entry holds the cffi type the parse
gave, its declared structs, enums and typedefs by name (so the answer is the very object the
parse returns); a parse that declared something (a new struct name) is not kept."""

from __future__ import annotations

import hashlib
import os
import pickle
import re
import sys
import tempfile
from pathlib import Path

_TYPE_PREFIX = "void __dummy(\n"  # what cffi's parse_type_and_quals hands to _parse
_IDENT = re.compile(r"[A-Za-z_]\w*")
CHECKED_CFFI = ((1, 15), (2, 2))  # [first, last) cffi versions this was checked with
CACHE_BYTES = 4 * 2**20  # the cdef cache folder's budget (one wgpu header: ~170 kB)
_MAGIC = b"wgpu-shade cdef cache 2\n"
_DIGEST = 32  # bytes of SHA-256 after the magic
# the Parser attributes a parse sets; the rest (_options, _recomplete, weak node map) are
# per-call scratch that a finished cdef leaves empty
_STATE = ("_declarations", "_included_declarations", "_anonymous_counter", "_int_constants",
          "_uses_new_feature", "_inside_extern_python", "_partial_length")


def _supported(cparser, version: tuple) -> bool:
    names = ("_preprocess", "_common_type_names", "_get_parser", "CDEF_SOURCE_STRING", "lock")
    return (CHECKED_CFFI[0] <= version[:2] < CHECKED_CFFI[1]
            and all(hasattr(cparser, n) for n in names)
            and hasattr(cparser.Parser, "_parse"))


def _cffi_supported() -> bool:
    import cffi
    from cffi import cparser

    return _supported(cparser, tuple(cffi.__version_info__))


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
    if ffi is None:
        ffi = load_wgpu_native()
    if os.environ.get("WGPU_SHADE_FAST_FFI", "1") == "0" or not _cffi_supported():
        return False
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


# -- the header's parse, cached across processes ----------------------------------------------

def cache_dir() -> Path:
    """The folder of wgpu-shade's cross-process caches."""
    given = os.environ.get("WGPU_SHADE_CACHE_DIR")
    if given:
        return Path(given)
    base = os.environ.get("XDG_CACHE_HOME") or os.path.join(os.path.expanduser("~"), ".cache")
    return Path(base) / "wgpu_shade"


def cache_budget() -> int:
    """Bytes the ``cdef-*`` cache files may take together (``WGPU_SHADE_CACHE_BYTES``)."""
    text = os.environ.get("WGPU_SHADE_CACHE_BYTES")
    if text is None:
        return CACHE_BYTES
    try:
        value = int(text)
    except ValueError:
        value = -1
    if value < 0:
        raise ValueError(f"WGPU_SHADE_CACHE_BYTES must be an integer >= 0 (got {text!r})")
    return value


def cache_path(csource: str) -> Path:
    """The cache file of ``csource``'s parse under this cffi, pycparser and Python."""
    import cffi
    import pycparser

    key = hashlib.sha256()
    for part in (csource, cffi.__version__, pycparser.__version__, sys.version, _MAGIC.decode()):
        key.update(part.encode() + b"\0")
    return cache_dir() / f"cdef-{key.hexdigest()[:32]}.pickle"


def _model_singletons() -> dict[int, str]:
    """cffi.model's module-level types (void_type, ...): pickled by name so that cffi's ``is``
    tests against them still hold after loading."""
    from cffi import model

    return {id(v): k for k, v in vars(model).items() if isinstance(v, model.BaseTypeByIdentity)}


def _dumps(state: dict, kind: str = "cdef") -> bytes:
    import io

    names = _model_singletons()
    buf = io.BytesIO()
    pickler = pickle.Pickler(buf, protocol=pickle.HIGHEST_PROTOCOL)
    pickler.persistent_id = lambda obj: names.get(id(obj))
    pickler.dump((kind, state))
    payload = buf.getvalue()
    return _MAGIC + hashlib.sha256(payload).digest() + payload


def _loads(data: bytes, kind: str = "cdef") -> dict:
    """The state pickled by :func:`_dumps`; ValueError if it is not intact."""
    import io

    from cffi import model

    head = len(_MAGIC)
    payload = data[head + _DIGEST:]
    if data[:head] != _MAGIC or hashlib.sha256(payload).digest() != data[head:head + _DIGEST]:
        raise ValueError("not an intact wgpu-shade cdef cache file")
    unpickler = pickle.Unpickler(io.BytesIO(payload))
    unpickler.persistent_load = lambda name: getattr(model, name)
    got, state = unpickler.load()
    if got != kind or not isinstance(state, dict):
        raise ValueError("unexpected cdef cache content")
    if kind == "cdef" and ("_declarations" not in state or set(state) - set(_STATE)):
        raise ValueError("unexpected cdef cache content")
    return state


def _fresh(ffi) -> bool:
    """Nothing declared yet: the parser's state after a cdef is then a function of the text."""
    p = ffi._parser
    return not (p._declarations or p._int_constants or p._included_declarations
                or p._recomplete or ffi._cdefsources)


def _load_cached(ffi, csource: str) -> bool:
    """Give a fresh ``ffi`` the cached parse of ``csource``; False where there is none."""
    path = cache_path(csource)
    try:
        state = _loads(path.read_bytes())
    except Exception:  # missing, unreadable, corrupt, truncated, from another layout
        return False
    with ffi._lock:  # what FFI._cdef does around its parse
        ffi._cdef_version = object()
        vars(ffi._parser).update(state)
        ffi._cdefsources.append(csource)
    return True


def _store(ffi, csource: str) -> bool:
    """Write ``ffi``'s parse of ``csource`` (its first and only cdef) to the cache, atomically,
    within the budget (False: not written); a failure only costs the next process the parse."""
    budget = cache_budget()
    p = ffi._parser
    if p._recomplete or ffi._cdefsources != [csource]:
        return False  # not a plain first cdef: not cacheable
    data = _dumps({k: getattr(p, k) for k in _STATE if hasattr(p, k)})
    return _write_atomic(cache_path(csource), data, budget)


def prune(folder: Path, budget: int, keep: Path | None = None) -> None:
    """Delete the oldest ``cdef-*`` files of ``folder`` until they fit in ``budget`` bytes
    (``keep``, the one just written, stays)."""
    files = []
    for f in folder.glob("cdef-*.pickle"):
        try:
            st = f.stat()
        except OSError:
            continue
        files.append((f != keep, -st.st_mtime, st.st_size, f))
    total = 0
    for _, _, size, f in sorted(files, key=lambda t: t[:2]):
        total += size
        if total > budget and f != keep:
            f.unlink(missing_ok=True)


class _Uncacheable(Exception):
    """A type that refers to an undeclared struct or enum object: not kept."""


def _write_atomic(path: Path, data: bytes, budget: int) -> bool:
    if len(data) > budget:
        return False
    path.parent.mkdir(mode=0o700, parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(dir=path.parent, prefix=".cdef-", suffix=".tmp")
    try:
        with os.fdopen(fd, "wb") as f:
            f.write(data)
        os.replace(tmp, path)
    except BaseException:
        os.unlink(tmp)
        raise
    prune(path.parent, budget, keep=path)
    return True


def _types_path(csource: str) -> Path:
    return cache_path(csource).with_suffix(".types.pickle")


def _dump_type(result, names: dict[int, tuple[str, str]]) -> bytes:
    import io

    from cffi import model

    def persistent_id(obj):
        ref = names.get(id(obj))
        if ref is None and isinstance(obj, model.BaseTypeByIdentity) and not isinstance(
                obj, model.BaseType):
            raise _Uncacheable(obj)
        return ref

    buf = io.BytesIO()
    pickler = pickle.Pickler(buf, protocol=pickle.HIGHEST_PROTOCOL)
    pickler.persistent_id = persistent_id
    pickler.dump(result)
    return buf.getvalue()


def _load_type(data: bytes, declarations: dict):
    import io

    from cffi import model

    def persistent_load(ref):
        kind, name = ref
        return getattr(model, name) if kind == "model" else declarations[name][0]

    unpickler = pickle.Unpickler(io.BytesIO(data))
    unpickler.persistent_load = persistent_load
    return unpickler.load()


def _reference_names(parser) -> dict[int, tuple[str, str]]:
    names = {k: ("model", v) for k, v in _model_singletons().items()}
    for name, (tp, _) in parser._declarations.items():
        names.setdefault(id(tp), ("decl", name))
    return names


def cache_type_parses(ffi, csource: str) -> dict:
    """Answer ``ffi``'s type-string parses from the types file of ``csource`` (the header it
    was made from) and record the new ones; returns the dict of new parses (written at exit
    by :func:`store_type_parses`)."""
    parser = ffi._parser
    known: dict[str, tuple] = {}
    try:
        entries = _loads(_types_path(csource).read_bytes(), kind="types")
        known = {k: _load_type(v, parser._declarations) for k, v in entries.items()}
    except Exception:  # none yet, damaged, or naming what this header lacks: parse
        known = {}
    new: dict[str, tuple] = {}
    slow = parser.parse_type_and_quals

    def parse_type_and_quals(cdecl: str):
        if cdecl in known:
            return known[cdecl]
        before = (len(parser._declarations), parser._anonymous_counter)
        result = slow(cdecl)
        if (len(parser._declarations), parser._anonymous_counter) == before:
            known[cdecl] = new[cdecl] = result
        return result

    parser.parse_type_and_quals = parse_type_and_quals
    return {"known": known, "new": new}


def store_type_parses(ffi, csource: str, state: dict) -> bool:
    """Write the types file (the known and the new parses) when there were new ones."""
    if not state["new"]:
        return False
    names = _reference_names(ffi._parser)
    entries = {}
    for cdecl, result in state["known"].items():
        try:
            entries[cdecl] = _dump_type(result, names)
        except _Uncacheable:
            continue
    return _write_atomic(_types_path(csource), _dumps(entries, kind="types"), cache_budget())


def cached_cdef(ffi, csource: str, parse) -> str:
    """``parse(ffi, csource)`` (cffi's cdef) answered from the cache where it can be: "hit",
    "stored" (parsed, then written), or "parsed" (not cacheable, or the cache is off)."""
    if os.environ.get("WGPU_SHADE_FFI_CACHE", "1") == "0" or not _fresh(ffi):
        parse(ffi, csource)
        return "parsed"
    if _load_cached(ffi, csource):
        return "hit"
    parse(ffi, csource)
    try:
        return "stored" if _store(ffi, csource) else "parsed"
    except Exception:  # a full disk, a read-only home, an unpicklable type: parse next time
        return "parsed"


def load_wgpu_native():
    """Import wgpu-py's wgpu-native backend, its header's ``cdef`` answered by
    :func:`cached_cdef` and its later type strings by :func:`cache_type_parses` (new ones
    written at exit); returns its ffi.  Already imported: just that ffi."""
    name = "wgpu.backends.wgpu_native._ffi"
    if name not in sys.modules and _cffi_supported():
        from cffi import FFI

        cache_budget()  # a bad WGPU_SHADE_CACHE_BYTES fails here, not inside wgpu's import
        original = FFI.cdef
        seen: list = []

        def cdef(self, csource, override=False, packed=False, pack=None):
            if override or packed or pack is not None:
                return original(self, csource, override, packed, pack)
            if cached_cdef(self, csource, original) != "parsed":
                seen.append((self, csource))

        FFI.cdef = cdef  # only while the backend is imported
        try:
            import wgpu.backends.wgpu_native  # noqa: F401
        finally:
            FFI.cdef = original
        from wgpu.backends.wgpu_native._ffi import ffi

        for made, csource in seen:
            if made is ffi:
                _cache_types(ffi, csource)
    from wgpu.backends.wgpu_native._ffi import ffi

    return ffi


def _cache_types(ffi, csource: str) -> None:
    import atexit

    state = cache_type_parses(ffi, csource)

    def at_exit() -> None:
        try:
            store_type_parses(ffi, csource, state)
        except Exception:  # a full disk or a read-only home: parsed again next time
            pass

    atexit.register(at_exit)
