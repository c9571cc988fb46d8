"""One registry per choice, every front end derived from it: an output format registered at run
time (``encode.register_format``) is offered by ``wgpu-shade render --help``, by a service made
afterwards (its OpenAPI enum, a real render in it), by the client (asked for and decoded) and by
``Image.save`` (picked by its suffix); the built-in formats agree across the same front ends; and
a transparency mode added to ``scene.TRANSPARENCY_MODES`` reaches the CLI's help and the tuner's
knob."""

from __future__ import annotations

import struct
from collections.abc import Iterator

import numpy as np
import pytest

import wgpu_shade.scene
from wgpu_shade import Image, Renderer
from wgpu_shade.cli import main
from wgpu_shade.client import Client, decode, formats
from wgpu_shade.encode import (
    FORMATS,
    FormatError,
    encode,
    format_for,
    register_format,
    served,
    unregister_format,
)
from wgpu_shade.service import create_app
from wgpu_shade.tuning.knobs import transparency

from .conftest import ADAPTER
from .service.test_service import LIMITS, SMALL, ThreadServer

OCTETS = "application/octet-stream"


def _gray_bytes(img: Image, fmt: str, output: str, level: int | None) -> bytes:
    """The 8-bit colour's first channel, after its height and width (little-endian uint32)."""
    red = np.ascontiguousarray(img.color[..., 0])
    return struct.pack("<II", *red.shape) + red.tobytes()


def _gray_arrays(content: bytes) -> dict[str, np.ndarray]:
    h, w = struct.unpack_from("<II", content)
    return {"gray": np.frombuffer(content, np.uint8, offset=8).reshape(h, w)}


def _register() -> None:
    register_format("rawgray", (".gray",), OCTETS, "8-bit red channel, raw", _gray_bytes,
                    _gray_arrays)


@pytest.fixture
def rawgray() -> Iterator[str]:
    """A throwaway format for one test: unregistered after, so no other test sees it."""
    _register()
    try:
        yield "rawgray"
    finally:
        unregister_format("rawgray")
    assert "rawgray" not in FORMATS


def render_help(capsys: pytest.CaptureFixture[str]) -> str:
    """``wgpu-shade render --help``, its parser built now, whitespace folded (argparse wraps)."""
    with pytest.raises(SystemExit) as e:
        main(["render", "--help"])
    assert e.value.code == 0
    return " ".join(capsys.readouterr().out.split())


def format_enum(spec: dict) -> list[str]:
    """The enum of /render's ``format`` query parameter in an OpenAPI document."""
    params = spec["paths"]["/render"]["post"]["parameters"]
    (param,) = [p for p in params if p["name"] == "format" and p["in"] == "query"]
    return param["schema"]["enum"]


def app_spec() -> dict:
    """The OpenAPI document of an app made now (not started: no device is needed)."""
    return create_app(LIMITS, lambda: Renderer(adapter=ADAPTER), token="").openapi()


def assert_front_ends_agree(capsys: pytest.CaptureFixture[str]) -> None:
    """Every registered format in the CLI's help (--format's choices and doc, -o's endings),
    every served one in the service's enum, media types and the client's list."""
    text = render_help(capsys)
    choices = text.split("--format {", 1)[1].split("}", 1)[0].split(",")
    assert choices == list(FORMATS)
    spec = app_spec()
    assert format_enum(spec) == list(served()) == list(formats())
    media = spec["paths"]["/render"]["post"]["responses"]["200"]["content"]
    for name, fmt in FORMATS.items():
        assert f"{name}: {' '.join(fmt.doc.split())}" in text, name
        for end in fmt.picks:
            assert end in text, (name, end)
        assert (name in format_enum(spec)) == fmt.served
        if fmt.served:
            assert fmt.media_type in media, name


def test_builtin_formats_agree_across_front_ends(capsys):
    assert set(served()) == set(FORMATS) - {"rgba8"}  # rgba8: files only, as before
    assert_front_ends_agree(capsys)


def test_registered_format_in_the_cli_help(rawgray, capsys):
    text = render_help(capsys)
    assert "rawgray: 8-bit red channel, raw" in text and ".gray (rawgray)" in text
    assert_front_ends_agree(capsys)


def test_registered_format_saved_by_suffix(rawgray, renderer, tmp_path):
    img = renderer.render(SMALL)
    assert format_for("x.GRAY") == "rawgray"
    path = img.save(tmp_path / "x.gray")
    assert path.read_bytes() == encode(img, "rawgray")
    assert np.array_equal(decode(path.read_bytes(), "rawgray")["gray"], img.color[..., 0])
    with pytest.raises(FormatError, match="format rawgray writes .gray files"):
        img.save(tmp_path / "x.png", "rawgray")


def test_registered_format_served_and_decoded_by_the_client(rawgray, renderer):
    want = renderer.render(SMALL)
    with ThreadServer(LIMITS) as s:  # the app is made after the registration
        with s.client() as c:
            assert "rawgray" in format_enum(c.get("/openapi.json").json())
            r = c.post("/render", json=SMALL, params={"format": "rawgray"})
            assert r.status_code == 200, r.text
            assert r.headers["content-type"] == OCTETS
            assert r.content == encode(want, "rawgray")
        with Client(s.url) as client:
            got = decode(client.render_bytes(SMALL, "rawgray"), "rawgray")["gray"]
    assert np.array_equal(got, want.color[..., 0])


def test_unregistered_format_is_offered_nowhere(capsys):
    _register()
    unregister_format("rawgray")
    assert "rawgray" not in format_enum(app_spec()) and "rawgray" not in formats()
    assert "rawgray" not in render_help(capsys)
    with pytest.raises(FormatError, match="cannot tell the format"):
        format_for("x.gray")
    with Client() as c, pytest.raises(ValueError, match="use one of"):
        c.request(SMALL, "rawgray")  # refused before anything is sent


def test_register_refuses_a_taken_name_or_a_bad_suffix():
    with pytest.raises(ValueError, match="registered already"):
        register_format("png", (".png",), "image/png", "again", _gray_bytes, _gray_arrays)
    with pytest.raises(ValueError, match="start with a dot"):
        register_format("bad", ("gray",), OCTETS, "no dot", _gray_bytes, _gray_arrays)
    assert "bad" not in FORMATS


def test_transparency_modes_reach_the_cli_help_and_the_tuner(monkeypatch, capsys):
    modes = wgpu_shade.scene.TRANSPARENCY_MODES
    assert "peel:N (N depth-peeled layers)" in render_help(capsys)
    assert transparency().values[-1] == "exact" and "none" not in transparency().values
    monkeypatch.setattr(wgpu_shade.scene, "TRANSPARENCY_MODES", (*modes, "dither"))
    text = render_help(capsys)
    assert all(m in text for m in ("none", "sorted", "weighted", "peel:N", "exact", "dither"))
    knob = transparency()
    assert "dither" in knob.values and knob.truth == "exact"  # exact stays the truth
    monkeypatch.undo()
    assert "dither" not in transparency().values and "dither" not in render_help(capsys)
