"""wgpu_shade.client against a real `wgpu-shade serve` (uvicorn in a subprocess): it uploads the
files a scene names (a texture named twice, an OBJ with its MTL and that MTL's texture map) and
returns the Image the local renderer makes; an error reply is a ServiceError naming the field.
Against a misbehaving stub server (http.server in a thread): a reply dripped for a minute, error
replies that are not the service's JSON, an undecodable 200; and files outside the upload root
refused before anything is sent."""

from __future__ import annotations

import io
import shutil
import threading
import time
from collections.abc import Callable, Iterator
from contextlib import contextmanager
from http.server import BaseHTTPRequestHandler, ThreadingHTTPServer
from pathlib import Path

import numpy as np
import pytest
import trimesh
from PIL import Image as PILImage

from wgpu_shade import Scene
from wgpu_shade.client import Client, ServiceError, decode

from .test_http import cli_server

ROOT = Path(__file__).resolve().parents[2]
GALLERY = ROOT / "examples" / "gallery"


@pytest.fixture(scope="module")
def server(tmp_path_factory):
    with cli_server(tmp_path_factory.mktemp("serve")) as served:
        yield served


@pytest.fixture(scope="module")
def obj_folder(tmp_path_factory) -> Path:
    """A textured quad as OBJ + MTL + PNG, the MTL and the PNG named by the files only."""
    d = tmp_path_factory.mktemp("obj")
    shutil.copy(ROOT / "tests" / "data" / "ramp.png", d / "ramp.png")
    (d / "quad.mtl").write_text("newmtl skin\nKa 1 1 1\nKd 0.9 0.9 0.9\nmap_Kd ramp.png\n")
    (d / "quad.obj").write_text(
        "mtllib quad.mtl\nv -1 -1 0\nv 1 -1 0\nv 1 1 0\nv -1 1 0\n"
        "vt 0 0\nvt 1 0\nvt 1 1\nvt 0 1\nusemtl skin\nf 1/1 2/2 3/3\nf 1/1 3/3 4/4\n")
    return d


def small(scene: dict, **render) -> dict:
    return {**scene, "render": {**scene.get("render", {}), "width": 64, "height": 48, **render}}


def test_scene_file_with_textures_renders_as_locally(renderer, server):
    path = GALLERY / "textures_mipmap.json"  # both materials name ../meshes/checker.png
    scene = small(Scene.parse(path).model_dump(mode="json", exclude_unset=True,
                                               exclude={"base_dir"}))
    with Client(server.url) as c:
        img = c.render(scene, base_dir=GALLERY, root=GALLERY.parent)  # ../meshes: examples/
    want = renderer.render(Scene.parse(scene, GALLERY))
    assert np.array_equal(img.color, want.color)
    assert img.color[..., :3].std() > 10 and img.info["triangles"] == want.info["triangles"]


def test_obj_with_mtl_and_texture_map(renderer, server, obj_folder):
    scene = small({"meshes": [{"file": "quad.obj"}]}, hdr=True)  # no camera, no lights
    with Client(server.url) as c:
        img = c.render(scene, base_dir=obj_folder)
        exr = c.render_bytes(scene, "exr", base_dir=obj_folder)
    want = renderer.render(Scene.parse(scene, obj_folder))
    assert np.array_equal(img.color, want.color)
    assert np.array_equal(img.hdr, want.hdr)  # asked for by the scene: one more render
    assert np.array_equal(decode(exr, "exr")["hdr"], want.hdr.astype(np.float16))
    tex = want.color[want.color[..., :3].sum(-1) > 30][:, :3]
    assert tex.std() > 10  # the ramp shows: the MTL's texture map reached the service


def test_a_mesh_path_and_a_trimesh_render_as_locally(renderer, server, tmp_path):
    stl = tmp_path / "ball.stl"
    trimesh.creation.icosphere(2).export(stl)
    want = renderer.render(stl)
    with Client(server.url) as c:
        via_path = c.render(stl)  # uploaded as the scene's one mesh file
        via_object = c.render(trimesh.load(stl))  # sent inline
        (tmp_path / "tp.3ds").write_bytes(b"MM\xff\xfe\x00\x80binary")
        with pytest.raises(ValueError, match=r"neither a scene .*\.obj"):
            c.render(tmp_path / "tp.3ds")
    assert np.array_equal(via_path.color, want.color)
    assert np.array_equal(via_object.color, renderer.render(trimesh.load(stl)).color)
    assert (via_path.color[..., :3].std()) > 10


def test_error_reply_is_a_service_error(server):
    with Client(server.url) as c, pytest.raises(ServiceError) as e:
        c.render(small({"lights": [{"position": [0, 0, 1, 0], "spot_cutoff": 120}]}))
    assert e.value.status == 422 and "lights.0" in e.value.detail
    assert "spot_cutoff" in e.value.detail
    with Client(server.url) as c, pytest.raises(FileNotFoundError):
        c.render({"meshes": [{"file": "no_such.obj"}]}, base_dir=ROOT)


def _png() -> bytes:
    out = io.BytesIO()
    PILImage.new("RGBA", (2, 2), (9, 8, 7, 255)).save(out, "png")
    return out.getvalue()


PNG = _png()
TINY = {"render": {"width": 8, "height": 8}}


@contextmanager
def stub(reply: Callable[[BaseHTTPRequestHandler], None]) -> Iterator[tuple[str, list[dict]]]:
    """A server on 127.0.0.1 whose ``reply`` answers each POST: yields its URL and each
    request's headers (lower-case names).  Its handler threads are daemons, each bounded by
    its own reply; the server stops when the block ends."""
    seen: list[dict] = []

    class Handler(BaseHTTPRequestHandler):
        def do_POST(self) -> None:
            self.rfile.read(int(self.headers.get("Content-Length", 0)))
            seen.append({k.lower(): v for k, v in self.headers.items()})
            reply(self)

        def log_message(self, *args) -> None:
            pass

    server = ThreadingHTTPServer(("127.0.0.1", 0), Handler)
    server.daemon_threads = True
    thread = threading.Thread(target=server.serve_forever, args=(0.05,), daemon=True)
    thread.start()
    try:
        yield f"http://127.0.0.1:{server.server_port}", seen
    finally:
        server.shutdown()
        server.server_close()
        thread.join(10)


def answer(status: int, body: bytes, kind: str = "application/json"):
    def reply(h: BaseHTTPRequestHandler) -> None:
        h.send_response(status)
        h.send_header("Content-Type", kind)
        h.send_header("Content-Length", str(len(body)))
        h.end_headers()
        h.wfile.write(body)
    return reply


def drip(h: BaseHTTPRequestHandler) -> None:
    """A 200 header, then one byte a second for 60 s (or until the client hangs up)."""
    h.send_response(200)
    h.send_header("Content-Type", "image/png")
    h.send_header("Content-Length", "60")
    h.end_headers()
    for _ in range(60):
        try:
            h.wfile.write(b"x")
        except OSError:
            return
        time.sleep(1)


def test_a_dripping_reply_times_out_as_a_whole():
    with stub(drip) as (url, _), Client(url, timeout=3) as c:
        t0 = time.monotonic()
        with pytest.raises(ServiceError) as e:
            c.render_bytes(TINY)
        took = time.monotonic() - t0
    assert (e.value.status, e.value.error) == (0, "timeout") and "3 s" in e.value.detail
    assert took < 30  # httpx's per-read timeout alone would wait the whole minute


@pytest.mark.parametrize("body, shown", [
    (b"[1, 2, 3]", "[1, 2, 3]"), (b'"no such thing"', "no such thing"),
    (b"{not json", "{not json"), (b"", "Unprocessable"), (b"\xff\xfe", "\ufffd"),
    (b'{"detail": [{"loc": ["body"]}]}', '[{"loc": ["body"]}]')])
def test_every_error_reply_is_a_service_error(body, shown):
    with stub(answer(422, body)) as (url, _), Client(url) as c, \
            pytest.raises(ServiceError) as e:
        c.render_bytes(TINY)
    assert e.value.status == 422 and e.value.error == "http_error"
    assert shown in e.value.detail


def test_an_undecodable_reply_is_a_service_error():
    with stub(answer(200, b"<html>a proxy</html>", "text/html")) as (url, _), Client(url) as c, \
            pytest.raises(ServiceError) as e:
        c.render(TINY)
    assert (e.value.status, e.value.error) == (200, "bad_reply")
    assert "decoded as png" in e.value.detail and "text/html" in e.value.detail
    assert " at 0x" not in str(e.value)  # no <_io.BytesIO object at 0x...>
    for fmt in ("png", "png16", "exr", "hdr"):
        with pytest.raises(ValueError, match=f"could not be decoded as {fmt}$"):
            decode(b"junk", fmt)


def test_every_request_sends_the_csrf_header(obj_folder):
    with stub(answer(200, PNG, "image/png")) as (url, seen), Client(url) as c:
        assert c.render(TINY).color.shape == (2, 2, 4)
        c.render_bytes({"meshes": [{"file": "quad.obj"}]}, base_dir=obj_folder)
    assert [h.get("x-wgpu-shade") for h in seen] == ["1", "1"]
    assert seen[1]["content-type"].startswith("multipart/form-data")


@pytest.fixture
def sandbox(tmp_path) -> Path:
    """tmp/secret.txt beside tmp/scene/, the root, where link.png and evil.mtl are symlinks to
    it and quad.obj names evil.mtl."""
    (tmp_path / "secret.txt").write_text("not for the service\n")
    scene = tmp_path / "scene"
    scene.mkdir()
    (scene / "link.png").symlink_to(tmp_path / "secret.txt")
    (scene / "evil.mtl").symlink_to(tmp_path / "secret.txt")
    (scene / "quad.obj").write_text("mtllib evil.mtl\nv 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 3\n")
    return scene


@pytest.mark.parametrize("scene, where, name", [
    ({"meshes": [{"file": "../secret.txt"}]}, "meshes.0.file", "../secret.txt"),
    ({"meshes": [{"file": "/etc/hostname"}]}, "meshes.0.file", "/etc/hostname"),
    ({"materials": {"skin": {"diffuse_texture": "../secret.txt"}}},
     "materials.skin.diffuse_texture", "../secret.txt"),
    ({"materials": {"skin": {"alpha_texture": "link.png"}}},
     "materials.skin.alpha_texture", "link.png"),
    ({"lights": [{"distribution": {"ies": "../secret.txt"}}]},
     "lights.0.distribution.ies", "../secret.txt"),
    ({"meshes": [{"file": "quad.obj"}]}, "meshes.0.file, in quad.obj", "evil.mtl")])
def test_files_outside_the_root_are_refused_before_sending(sandbox, scene, where, name):
    with stub(answer(200, PNG, "image/png")) as (url, seen), Client(url) as c:
        with pytest.raises(ValueError) as e:
            c.render_bytes(scene, base_dir=sandbox)
        assert not seen  # refused before anything was sent
        if not Path(name).is_absolute():
            c.render_bytes(scene, base_dir=sandbox, root=sandbox.parent)  # a wider root: sent
            assert len(seen) == 1
    assert str(e.value).startswith(f"{where}: {name!r} leaves the upload root")
    assert str(sandbox.parent) not in str(e.value)  # the name as written, never a resolved path
