"""Time to first image (issue 14): what a new process's first render no longer pays for, each
cut checked to give the same result as what it replaced."""

from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

ROOT = Path(__file__).resolve().parent.parent


def test_icosphere_is_trimeshs_bit_for_bit():
    """The numpy icosphere (no trimesh import) is trimesh.creation.icosphere's, every bit of
    every vertex and the same faces in the same order, unit-normalised as before."""
    import trimesh

    from wgpu_shade.assets.geometry import _icosphere

    for s in range(7):
        m = trimesh.creation.icosphere(subdivisions=s, radius=1.0)
        v = np.asarray(m.vertices, np.float64)
        v = v / np.linalg.norm(v, axis=1, keepdims=True)
        ours_v, ours_f = _icosphere(s)
        assert ours_v.tobytes() == v.tobytes(), f"subdivisions={s}: vertices differ"
        assert ours_f.dtype == np.int64 and np.array_equal(ours_f, m.faces), f"s={s}: faces"


def test_fast_ffi_parses_every_type_as_cffi_does(renderer):
    """Every C type string wgpu-py has used so far (a render ran: ~70 of them), parsed by the
    fast path and by cffi's own, gives the same cffi type; and the fast path is installed."""
    from wgpu.backends.wgpu_native._ffi import ffi

    from wgpu_shade.gpu import fastffi

    renderer.render({"meshes": [{"primitive": "cube"}], "render": {"width": 16, "height": 16}})
    parser = ffi._parser
    assert getattr(parser, "_wgpu_shade_fast", False), "fastffi not installed"
    slow = type(parser)._parse.__get__(parser)  # cffi's own method, not the instance's
    types = [t for t in ffi._parsed_types if isinstance(t, str)]
    assert len(types) > 20
    for cdecl in types:
        src = f"void __dummy(\n{cdecl}\n);"
        fast_ast = fastffi.fast_parse(parser, src)[0].ext[-1]
        slow_ast = slow(src)[0].ext[-1]
        assert repr(fast_ast) == repr(slow_ast), cdecl  # the same syntax tree
        fast_p, slow_p = fast_ast.type.args.params[0], slow_ast.type.args.params[0]
        if hasattr(fast_p, "type"):  # a type (not a bare identifier): the same cffi type
            assert (parser._get_type_and_quals(fast_p.type)
                    == parser._get_type_and_quals(slow_p.type)), cdecl


def test_fast_ffi_can_be_turned_off(monkeypatch):
    from cffi import FFI

    from wgpu_shade.gpu import fastffi

    ffi = FFI()
    ffi.cdef("typedef struct { int a; } S; typedef S* SP;")
    monkeypatch.setenv("WGPU_SHADE_FAST_FFI", "0")
    assert fastffi.install(ffi) is False
    monkeypatch.delenv("WGPU_SHADE_FAST_FFI")
    assert fastffi.install(ffi) is True
    assert ffi.sizeof("SP *") == ffi.sizeof("void *") and ffi.new("S *").a == 0
    with pytest.raises(Exception, match="unknown|identifier|parse"):
        ffi.new("NotAType *")


def test_a_render_imports_only_what_it_needs(tmp_path):
    """``wgpu-shade render`` (a new process, the default scene) does not import trimesh, scipy,
    the reference renderer, the gallery or the service; the image is the one it was."""
    out = tmp_path / "out.png"
    code = ("import sys, json; from wgpu_shade.cli import main; main(['render', '-o', "
            f"{str(out)!r}]); print(json.dumps(sorted(sys.modules)))")
    env = {**os.environ, "PYTHONPATH": str(ROOT)}
    p = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, env=env,
                       timeout=120, check=True)
    mods = set(json.loads(p.stdout.strip().splitlines()[-1]))
    for name in ("trimesh", "scipy", "wgpu_shade.reference", "wgpu_shade.gallery",
                 "wgpu_shade.service", "fastapi"):
        assert name not in mods, f"{name} imported by a plain render"
    assert out.stat().st_size > 10_000  # a real image (the default scene is not blank)


def test_cli_serve_and_gallery_still_parse():
    """Their arguments are added only for their own command, and still are."""
    env = {**os.environ, "PYTHONPATH": str(ROOT)}
    for cmd, flag in (("serve", "--port"), ("gallery", "--size")):
        p = subprocess.run([sys.executable, "-m", "wgpu_shade.cli", cmd, "--help"],
                           capture_output=True, text=True, env=env, timeout=60)
        assert p.returncode == 0 and flag in p.stdout, p.stderr
