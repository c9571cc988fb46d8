"""Issue 25: limits checked before the work, file contents as the user's errors (a glTF
mutation fuzzer over a real GLB), error texts without Python's internals, numbers that are
numbers, and a server that a page of another site cannot drive (Content-Type, X-Wgpu-Shade,
Host) nor a dripping upload hold.  Real servers on 127.0.0.1 and real lavapipe renders."""

from __future__ import annotations

import copy
import io
import json
import random
import re
import socket
import struct
import zlib
from pathlib import Path

import httpx
import pytest
from PIL import Image as PILImage

from wgpu_shade import Renderer, Scene, SceneError
from wgpu_shade.assets import counts, framing, geometry, meshfiles
from wgpu_shade.service import ServiceConfig
from wgpu_shade.service.errors import ApiError, public_text
from wgpu_shade.service.prechecks import precheck, validate
from wgpu_shade.testing.fuzz import mutate, read_glb, write_glb

from ..conftest import ADAPTER
from .test_http import cli_server
from .test_service import ThreadServer, device_resets, multipart

GLB = Path(__file__).parents[2] / "examples" / "meshes" / "AlphaBlendModeTest.glb"
SMALL = {"render": {"width": 24, "height": 24}, "lights": [{"position": [1, 1, 2, 0]}]}
# what an error text must never carry: Python's and its libraries' own words
INTERNALS = re.compile(r"https?://|0x[0-9a-f]{4,}|Traceback|NoneType|numpy\.|pydantic|"
                       r"\[type=|sys\.\w|Plugin\.|No module named|object has no attribute|"
                       r"\b(?:TypeError|KeyError|IndexError|AttributeError|ValueError)\b")
HEADER = {"X-Wgpu-Shade": "1"}


@pytest.fixture(scope="module")
def server():
    cfg = ServiceConfig(max_pixels=64 * 64, max_meshes=256, max_upload_bytes=8 << 20)
    with ThreadServer(cfg, lambda: Renderer(adapter=ADAPTER)) as s:
        yield s


@pytest.fixture(scope="module")
def client(server):
    with server.client() as c:
        yield c


# -- item 2: limits before work ---------------------------------------------------------------

def _nothing_built(monkeypatch) -> None:
    def refuse(*_a, **_k):
        raise AssertionError("built or loaded before the limit was checked")

    monkeypatch.setattr(geometry, "build", refuse)
    monkeypatch.setattr(meshfiles, "load", refuse)
    monkeypatch.setattr(framing, "bounds", refuse)


def test_too_many_primitive_triangles_are_refused_before_anything_is_built(monkeypatch):
    """256 spheres of subdivision 8 (336 M triangles in a 15 KB scene): the issue saw a 504
    after 30 s; counted from the subdivisions, the refusal builds nothing."""
    cfg = ServiceConfig(max_meshes=256)
    data = {"render": {"width": 64, "height": 64},
            "meshes": [{"primitive": "sphere", "subdivisions": 8}] * 256}
    _nothing_built(monkeypatch)
    with pytest.raises(ApiError) as e:
        validate(precheck(data, "png", cfg), cfg)
    assert e.value.status == 422 and e.value.extra["limit"] == "max_triangles"
    assert e.value.extra["value"] == 20 * 4 ** 8  # the first sphere is over already
    assert "meshes.0" in e.value.detail


def test_an_obj_with_too_many_faces_is_refused_from_its_lines(tmp_path, monkeypatch):
    """The OBJ's f lines are counted on its bytes; trimesh never parses it."""
    n = 3000
    lines = [f"v {i} {i % 7} 0" for i in range(n + 2)] + [f"f {i + 1} {i + 2} {i + 3}"
                                                         for i in range(n)]
    (tmp_path / "big.obj").write_text("\n".join(lines) + "\n")
    assert counts.file_counts(tmp_path / "big.obj") == counts.Counts(n, n + 2)
    cfg = ServiceConfig(max_triangles=1000)
    _nothing_built(monkeypatch)
    with pytest.raises(ApiError) as e:
        validate(precheck({**SMALL, "meshes": [{"file": "big.obj"}]}, "png", cfg, {"big.obj"}),
                 cfg, str(tmp_path))
    assert e.value.extra == {"limit": "max_triangles", "max": 1000, "value": n}


@pytest.mark.parametrize("path", sorted(p for p in (Path(__file__).parents[2] / "examples"
                                                   / "meshes").iterdir()
                                       if p.suffix in (".obj", ".glb", ".ply", ".stl")))
def test_file_counts_match_what_is_built(path):
    """A header count is the built mesh's count (OBJ quads: at least the faces)."""
    built = geometry.build(Scene.parse({"meshes": [{"file": path.name}]},
                                       base_dir=path.parent).meshes[0], str(path.parent), "m")
    counted = counts.file_counts(path)
    assert 0 < counted.triangles <= built.n_triangles


def test_primitive_counts_are_what_geometry_builds():
    from wgpu_shade.scene import Mesh

    for prim in ("sphere", "plane", "cube", "torus"):
        for s in (None, 0, 1, 2, 4):
            m = Mesh(primitive=prim, subdivisions=s)
            md = geometry.build(m, None, "m")
            assert counts.primitive_counts(m) == counts.Counts(md.n_triangles,
                                                               len(md.positions)), (prim, s)


# -- item 3: a file's bad content is the user's error; a glTF fuzzer --------------------------

def test_a_texture_that_is_not_an_image_is_a_422_without_a_reset(client, renderer):
    """The issue's repro: materials[4].pbrMetallicRoughness.baseColorTexture = "x" gave
    500 render_failed (AttributeError) and a device reset."""
    doc, rest = read_glb(GLB.read_bytes())
    for bad in ("x", 3, [1, 2]):
        doc["materials"][4]["pbrMetallicRoughness"]["baseColorTexture"] = bad
        before = device_resets(client)
        r = client.post("/render", **multipart({**SMALL, "meshes": [{"file": "m.glb"}]},
                                                {"m.glb": write_glb(doc, rest)}))
        assert r.status_code == 422, r.text
        detail = r.json()["detail"]
        assert "m.glb" in detail and "baseColorTexture" in detail, detail
        assert not INTERNALS.search(detail), detail
        assert device_resets(client) == before


FUZZ_CI = 40  # cases in CI; benchmarks/glb_fuzz.py runs more


def test_glb_fuzzer_library_raises_only_scene_errors(renderer, tmp_path):
    doc, rest = read_glb(GLB.read_bytes())
    rng = random.Random(25)
    for k in range(FUZZ_CI):
        (tmp_path / "m.glb").write_bytes(write_glb(mutate(doc, rng), rest))
        try:
            renderer.render(Scene.parse({**SMALL, "meshes": [{"file": "m.glb"}]},
                                        base_dir=tmp_path))
        except SceneError as e:
            assert "meshes.0" in str(e) and str(tmp_path) not in str(e), (k, str(e))


def test_glb_fuzzer_service_no_5xx_no_reset_no_internals(client):
    doc, rest = read_glb(GLB.read_bytes())
    rng = random.Random(2025)
    before = device_resets(client)
    for k in range(FUZZ_CI):
        r = client.post("/render", **multipart({**SMALL, "meshes": [{"file": "m.glb"}]},
                                                {"m.glb": write_glb(mutate(doc, rng), rest)}))
        assert r.status_code in (200, 422), (k, r.status_code, r.text)
        if r.status_code == 422:
            assert not INTERNALS.search(r.json()["detail"]), (k, r.json()["detail"])
    assert device_resets(client) == before


# -- item 7: error texts ------------------------------------------------------------------------

def test_public_text_says_the_issue_s_examples_without_internals():
    examples = [
        "body is not valid JSON: Exceeds the limit (4300 digits) for integer string "
        "conversion: value has 5000 digits; use sys.set_int_max_str_digits() to increase it",
        "cannot read texture t.png: Too much memory used in text chunks: 2000000>"
        "PngImagePlugin.MAX_TEXT_CHUNK",
        "1 validation error for Camera\neye.0\n  Value error, must be finite [type=value_error,"
        " input_value=inf, input_type=float]\n    For further information visit "
        "https://errors.pydantic.dev/2.14/v/value_error",
        "got numpy.int64", "list indices must be integers or slices, not NoneType",
        "'str' object has no attribute 'size'", "<_io.BytesIO object at 0x7f00aabbcc>"]
    for text in examples:
        assert not INTERNALS.search(public_text(text)), public_text(text)
    assert "5000" not in public_text(examples[0]) and "4300 digits" in public_text(examples[0])


def _ztxt_png() -> bytes:
    """A 4x4 PNG with a zTXt chunk that inflates to 2 MB (over PIL's MAX_TEXT_CHUNK)."""
    buf = io.BytesIO()
    PILImage.new("RGB", (4, 4), (200, 100, 50)).save(buf, "PNG")
    png = buf.getvalue()
    data = b"Comment\0\0" + zlib.compress(b"a" * (2 << 20), 9)
    chunk = struct.pack(">I", len(data)) + b"zTXt" + data
    chunk += struct.pack(">I", zlib.crc32(b"zTXt" + data) & 0xFFFFFFFF)
    return png[:33] + chunk + png[33:]  # after IHDR


def test_service_error_texts_carry_no_internals(client):
    long_width = b'{"render": {"width": ' + b"9" * 5000 + b"}}"
    r = client.post("/render", content=long_width, headers={"content-type": "application/json"})
    assert r.status_code == 400 and not INTERNALS.search(r.json()["detail"]), r.text
    scene = {**SMALL, "materials": {"t": {"diffuse_texture": "t.png"}},
             "meshes": [{"primitive": "plane", "material": "t"}]}
    r = client.post("/render", **multipart(scene, {"t.png": _ztxt_png()}))
    assert r.status_code in (200, 422), r.text
    if r.status_code == 422:
        assert "t.png" in r.json()["detail"] and not INTERNALS.search(r.json()["detail"]), r.text
    far = {**SMALL, "meshes": [{"vertices": [[0, 0, 0], [1e308, 0, 0], [0, 1, 0]],
                                "faces": [[0, 1, 2]]}]}
    far.pop("lights")
    r = client.post("/render", json=far)
    assert r.status_code == 422 and not INTERNALS.search(r.json()["detail"]), r.text


# -- item 8: numbers are numbers ------------------------------------------------------------------

@pytest.mark.parametrize(("field", "value"), [("render.width", True), ("render.width", "64"),
                                              ("camera.fovy", "45"), ("render.hdr", 1),
                                              ("lights.0.diffuse", [True, 0, 0])])
def test_a_bool_is_not_a_number_nor_a_string(client, field, value):
    head, _, leaf = field.partition(".")
    scene = copy.deepcopy(SMALL)
    if head == "lights":
        scene["lights"][0]["diffuse"] = value
    else:
        scene.setdefault(head, {})[leaf] = value
    with pytest.raises(SceneError, match=re.escape(field)):
        Scene.parse(scene)
    r = client.post("/render", json=scene)
    assert r.status_code == 422 and field in r.json()["detail"], r.text
    assert Scene.parse({"render": {"width": 64.0}}).render.width == 64  # 64.0 is 64


# -- item 9: slow clients and other sites' pages -------------------------------------------------

def test_a_dripping_upload_gets_a_408_and_the_server_keeps_serving(tmp_path):
    with cli_server(tmp_path, "--body-timeout-s", "1") as srv, srv.client() as c:
        with socket.create_connection((srv.host, srv.port), timeout=30) as s:
            s.sendall(b"POST /render HTTP/1.1\r\nHost: 127.0.0.1\r\nContent-Type: "
                      b"application/json\r\nContent-Length: 400\r\n\r\n{")
            reply = b""
            s.settimeout(0.25)
            for _ in range(80):  # one byte a quarter second: 20 s of dripping at most
                if b"\r\n\r\n" not in reply:
                    try:
                        s.sendall(b" ")
                    except OSError:
                        pass
                try:
                    got = s.recv(4096)
                except TimeoutError:
                    continue
                if not got:
                    break  # closed
                reply += got
                head, _, body = reply.partition(b"\r\n\r\n")
                length = re.search(rb"content-length: (\d+)", head, re.I)
                if length and len(body) >= int(length[1]):
                    break
        assert reply.startswith(b"HTTP/1.1 408"), reply[:200]
        assert b"body_timeout_s" in reply
        assert c.post("/render", json=SMALL).status_code == 200


def test_other_sites_pages_cannot_drive_an_open_server(tmp_path):
    """A "simple" cross-origin POST (text/plain, or multipart without the header) is refused;
    JSON and multipart with X-Wgpu-Shade: 1 render; a Host that is not the server's (DNS
    rebinding) is refused."""
    with cli_server(tmp_path) as srv, httpx.Client(base_url=srv.url, timeout=60) as c:
        text = json.dumps(SMALL)
        r = c.post("/render", content=text, headers={"content-type": "text/plain"})
        assert r.status_code == 415 and r.json()["error"] == "invalid_request", r.text
        assert "X-Wgpu-Shade" in r.json()["detail"]
        form = {"files": {"scene": (None, text)}}  # multipart/form-data, as a <form> posts it
        r = c.post("/render", **form)
        assert r.status_code == 415, r.text
        assert c.post("/render", headers=HEADER, **form).status_code == 200
        assert c.post("/render", json=SMALL).status_code == 200
        for host in ("evil.example", f"evil.example:{srv.port}", "127.0.0.1.evil.example"):
            r = c.post("/render", json=SMALL, headers={"host": host})
            assert r.status_code == 421 and "Host" in r.json()["detail"], (host, r.text)
        for host in (f"127.0.0.1:{srv.port}", f"localhost:{srv.port}", "localhost"):
            assert c.get("/healthz", headers={"host": host}).status_code == 200, host


def test_a_token_server_needs_no_header(tmp_path):
    """With a token (a header no other site's page can send) a multipart upload needs no
    X-Wgpu-Shade header and any Host is served."""
    with cli_server(tmp_path, "--token", "s3cret") as srv, \
            httpx.Client(base_url=srv.url, timeout=60,
                         headers={"Authorization": "Bearer s3cret"}) as c:
        form = {"files": {"scene": (None, json.dumps(SMALL))}}
        assert c.post("/render", **form).status_code == 200
        assert c.post("/render", json=SMALL, headers={"host": "render.example"}
                      ).status_code == 200
