"""The cross-process cache of wgpu's C header parse (gpu/fastffi.py): the same cffi declarations
as a parse, bounded in bytes, and a corrupt or truncated file only costs a parse."""

from __future__ import annotations

import os
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest
from cffi import FFI, model
from PIL import Image

from wgpu_shade.gpu import fastffi

ROOT = Path(__file__).resolve().parent.parent


@pytest.fixture(scope="module")
def header() -> str:
    from wgpu.backends.wgpu_native._ffi import get_wgpu_header

    return get_wgpu_header()


@pytest.fixture
def cache(tmp_path, monkeypatch) -> Path:
    folder = tmp_path / "cache"
    monkeypatch.setenv("WGPU_SHADE_CACHE_DIR", str(folder))
    monkeypatch.delenv("WGPU_SHADE_CACHE_BYTES", raising=False)
    monkeypatch.delenv("WGPU_SHADE_FFI_CACHE", raising=False)
    return folder


def _cdef(ffi: FFI, text: str) -> None:
    FFI.cdef(ffi, text)


def _described(ffi: FFI) -> dict:
    """Every declaration as text: its C name and quals, a struct's fields, an enum's values,
    and the sizes and field offsets cffi computes for each complete struct."""
    out: dict = {"constants": dict(ffi._parser._int_constants)}
    for name, (tp, quals) in ffi._parser._declarations.items():
        if not isinstance(tp, model.BaseTypeByIdentity):  # e.g. an enum constant's value
            out[name] = [repr(tp), quals]
            continue
        row = [tp._get_c_name(), quals, type(tp).__name__]
        if isinstance(tp, model.StructOrUnion) and tp.fldnames is not None:
            row += [tp.fldnames, [t._get_c_name() for t in tp.fldtypes], tp.fldbitsize,
                    tp.fldquals, ffi.sizeof(tp._get_c_name()),
                    [ffi.offsetof(tp._get_c_name(), f) for f in tp.fldnames if f]]
        if isinstance(tp, model.EnumType):
            row += [tp.enumerators, tp.enumvalues]
        out[name] = row
    return out


def test_the_cached_parse_is_cffis_parse(cache, header):
    """Stored once, loaded in a fresh FFI: every declaration, constant, struct layout and
    function type is what cffi's own parse of the header gives, and cffi's singletons (void)
    stay the module's objects."""
    parsed = FFI()
    parsed.cdef(header)
    first, second = FFI(), FFI()
    assert fastffi.cached_cdef(first, header, _cdef) == "stored"
    assert fastffi.cached_cdef(second, header, _cdef) == "hit"
    assert second._cdefsources == [header]
    assert _described(second) == _described(parsed)
    void = [tp for tp, _ in second._parser._declarations.values() if tp is model.void_type]
    ptrs = [tp for tp, _ in second._parser._declarations.values()
            if isinstance(tp, model.FunctionPtrType) and tp.result is model.void_type]
    assert void or ptrs, "void is no longer cffi.model.void_type after loading"
    # and the cached FFI works: a struct of the header, allocated and read
    s = second.new("WGPUExtent3D *", {"width": 3, "height": 4, "depthOrArrayLayers": 5})
    assert (s.width, s.height, s.depthOrArrayLayers) == (3, 4, 5)


def test_cache_is_keyed_by_the_text(cache, header):
    """Another header text is another file: a changed header is never answered from the old."""
    assert fastffi.cache_path(header) != fastffi.cache_path(header + "\n")
    other = "typedef struct { int a; } S;"
    assert fastffi.cached_cdef(FFI(), header, _cdef) == "stored"
    ffi = FFI()
    assert fastffi.cached_cdef(ffi, other, _cdef) == "stored"
    assert sorted(ffi._parser._declarations) == ["anonymous S", "typedef S"]


def test_cache_stays_within_its_byte_budget(cache, header, monkeypatch):
    """The cdef files together stay within WGPU_SHADE_CACHE_BYTES, oldest dropped first; an
    entry larger than the budget is not written; a bad budget is a clear error."""
    cache.mkdir(parents=True)
    for i in range(5):  # older entries of other headers, 60 kB each
        f = cache / f"cdef-old{i}.pickle"
        f.write_bytes(b"x" * 60_000)
        os.utime(f, (time.time() - 100 + i, time.time() - 100 + i))
    (cache / "unrelated.bin").write_bytes(b"y" * 500_000)  # not ours: left alone
    budget = 300_000
    monkeypatch.setenv("WGPU_SHADE_CACHE_BYTES", str(budget))
    assert fastffi.cache_budget() == budget
    assert fastffi.cached_cdef(FFI(), header, _cdef) == "stored"
    ours = sorted(cache.glob("cdef-*.pickle"))
    total = sum(f.stat().st_size for f in ours)
    assert total <= budget, total
    assert fastffi.cache_path(header) in ours  # the new entry stays
    assert (cache / "cdef-old4.pickle").exists() and not (cache / "cdef-old0.pickle").exists()
    assert (cache / "unrelated.bin").exists()

    monkeypatch.setenv("WGPU_SHADE_CACHE_BYTES", "100000")  # smaller than one header's entry
    fastffi.cache_path(header).unlink()
    assert fastffi.cached_cdef(FFI(), header, _cdef) == "parsed"
    assert not fastffi.cache_path(header).exists()
    for bad in ("-1", "lots"):
        monkeypatch.setenv("WGPU_SHADE_CACHE_BYTES", bad)
        with pytest.raises(ValueError, match="WGPU_SHADE_CACHE_BYTES must be an integer >= 0"):
            fastffi.cache_budget()


@pytest.mark.parametrize("damage", ["truncated", "flipped", "empty", "foreign pickle"])
def test_a_damaged_cache_file_is_parsed_again_and_rewritten(cache, header, damage):
    assert fastffi.cached_cdef(FFI(), header, _cdef) == "stored"
    path = fastffi.cache_path(header)
    good = path.read_bytes()
    bad = {"truncated": good[: len(good) // 2],
           "flipped": good[:-100] + bytes([good[-100] ^ 1]) + good[-99:],
           "empty": b"",
           "foreign pickle": b"\x80\x04K\x01."}[damage]
    path.write_bytes(bad)
    ffi = FFI()
    assert fastffi.cached_cdef(ffi, header, _cdef) == "stored"  # parsed, then rewritten
    assert path.read_bytes() == good
    assert ffi.sizeof("WGPUExtent3D") == 12


def _render(out: Path, env: dict) -> subprocess.CompletedProcess:
    code = "import sys; from wgpu_shade.cli import run; sys.exit(run())"  # the console script
    return subprocess.run([sys.executable, "-c", code, "render", "-o", str(out), "--width",
                           "160", "--height", "100"], env=env, capture_output=True, text=True,
                          timeout=180)


def test_new_processes_render_the_same_image_with_and_without_the_cache(tmp_path, renderer):
    """The CLI in new processes: cache off, cache written, cache hit, cache truncated: four
    times the same pixels, and those of Renderer.render in this process (cffi's own parse)."""
    folder = tmp_path / "cache"
    env = {**os.environ, "PYTHONPATH": str(ROOT), "WGPU_SHADE_CACHE_DIR": str(folder)}
    env.pop("WGPU_SHADE_CACHE_BYTES", None)
    images = {}
    for case in ("off", "stored", "hit", "truncated"):
        if case == "truncated":  # the header's file and the type strings' file
            for f in folder.glob("cdef-*.pickle"):
                f.write_bytes(f.read_bytes()[:1000])
        run_env = {**env, "WGPU_SHADE_FFI_CACHE": "0" if case == "off" else "1"}
        out = tmp_path / f"{case}.png"
        p = _render(out, run_env)
        assert p.returncode == 0, p.stderr
        images[case] = np.asarray(Image.open(out))
        files = sorted(folder.glob("cdef-*.pickle")) if folder.exists() else []
        assert len(files) == (0 if case == "off" else 2), case
    header, types = files  # rewritten whole after the truncation
    assert header.stat().st_size > 100_000 and types.stat().st_size > 5_000
    from wgpu_shade.cli import default_scene

    scene = default_scene().update({"render.width": 160, "render.height": 100})
    here = renderer.render(scene).color
    assert here.std() > 10  # a lit scene, not a blank image
    for case, img in images.items():
        assert np.array_equal(img, here), case


def test_the_collector_is_left_as_it_was():
    """Importing wgpu_shade pauses the cyclic collector only while it loads: on stays on, off
    stays off, objects the process froze stay frozen; the console script's render turns it off
    only in its own (ending) process."""
    code = ("import gc, sys; gc.disable() if sys.argv[1] == 'off' else None; "
            "x = [[] for _ in range(1000)]; gc.freeze() if sys.argv[1] == 'frozen' else None; "
            "import wgpu_shade; "
            "from wgpu_shade.cli import main; main(['render', '--dump-scene']); "
            "print(gc.isenabled(), gc.get_freeze_count() > 0)")
    env = {**os.environ, "PYTHONPATH": str(ROOT)}
    for state, want in (("on", "True False"), ("off", "False False"),
                        ("frozen", "True True")):  # a process's own freeze is kept
        p = subprocess.run([sys.executable, "-c", code, state], env=env, capture_output=True,
                           text=True, timeout=120)
        assert p.returncode == 0, p.stderr
        assert p.stdout.split("\n")[-2] == want, (state, p.stdout[-200:])


def _type_row(tp_quals, declarations: dict) -> tuple:
    tp, quals = tp_quals
    declared = [name for name, (d, _) in declarations.items() if d is tp]
    return tp._get_c_name(), quals, declared


def test_cached_type_strings_are_cffis_parses(cache, header, renderer):
    """The type strings a render parsed (~70), written and read back into a fresh FFI made
    from the cached header: each gives the type cffi's own parse gives, and a declared type is
    the very object of the declarations."""
    from wgpu.backends.wgpu_native._ffi import ffi as used

    renderer.render({"meshes": [{"primitive": "cube"}], "render": {"width": 16, "height": 16}})
    plain = FFI()
    plain.cdef(header)
    cdecls = []
    for t in used._parsed_types:  # (it also holds failed look-ups such as "__name__")
        try:
            plain._parser.parse_type_and_quals(t)
        except Exception:
            continue
        cdecls.append(t)
    assert len(cdecls) > 20
    first = FFI()
    fastffi.cached_cdef(first, header, _cdef)
    state = fastffi.cache_type_parses(first, header)
    for c in cdecls:
        first._parser.parse_type_and_quals(c)
    assert len(state["new"]) == len(cdecls)
    assert fastffi.store_type_parses(first, header, state)

    second = FFI()
    assert fastffi.cached_cdef(second, header, _cdef) == "hit"
    state = fastffi.cache_type_parses(second, header)
    assert len(state["known"]) == len(cdecls) and not state["new"]
    for c in cdecls:
        got = second._parser.parse_type_and_quals(c)
        assert got is state["known"][c]  # answered from the file
        want = plain._parser.parse_type_and_quals(c)
        assert (_type_row(got, second._parser._declarations)
                == _type_row(want, plain._parser._declarations)), c
        if not got[0].is_raw_function:  # (ffi.typeof refuses a bare function type)
            assert second.getctype(second.typeof(c)) == plain.getctype(plain.typeof(c)), c
    assert not state["new"]  # nothing parsed, nothing to write
    assert fastffi.store_type_parses(second, header, state) is False


def test_a_damaged_types_file_is_ignored_and_rewritten(cache, header):
    ffi = FFI()
    fastffi.cached_cdef(ffi, header, _cdef)
    state = fastffi.cache_type_parses(ffi, header)
    ffi._parser.parse_type_and_quals("WGPUExtent3D *")
    fastffi.store_type_parses(ffi, header, state)
    path = fastffi._types_path(header)
    good = path.read_bytes()
    path.write_bytes(good[:-7])
    again = FFI()
    fastffi.cached_cdef(again, header, _cdef)
    state = fastffi.cache_type_parses(again, header)
    assert state["known"] == {}  # ignored
    assert again.sizeof("WGPUExtent3D *") == again.sizeof("void *")
    assert "WGPUExtent3D *" in state["new"]
    assert fastffi.store_type_parses(again, header, state)
    assert fastffi._loads(path.read_bytes(), kind="types").keys() == {"WGPUExtent3D *", "void *"}
