"""The rendering service (``wgpu-shade serve``) against real servers on 127.0.0.1 with a real
HTTP client: images equal the library's, concurrency, overload, time limits, cancellation, device
loss, every limit, bad input, a bounded fuzz run and memory over 1,000 renders."""

from __future__ import annotations

import base64
import copy
import io
import json
import os
import re
import struct
import subprocess
import sys
import threading
import time
import zlib
from collections.abc import Iterator
from concurrent.futures import ThreadPoolExecutor
from contextlib import contextmanager
from pathlib import Path

import httpx
import numpy as np
import pytest
import trimesh
import uvicorn
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from PIL import Image as PILImage

from wgpu_shade import Renderer, Scene
from wgpu_shade.assets import geometry
from wgpu_shade.encode import to_16bit
from wgpu_shade.service import ServiceConfig, create_app

from ..conftest import ADAPTER

# the main test server's limits: small, so that every limit is cheap to reach
LIMITS = ServiceConfig(queue_size=64, max_body_bytes=1 << 20, max_pixels=128 * 128,
                       max_triangles=50_000, max_vertices=100_000, max_lights=8, max_meshes=16,
                       max_upload_files=3, max_upload_bytes=256 << 10, max_abs_number=1e6)
SMALL = {"render": {"width": 32, "height": 32},
         "lights": [{"position": [1, 1, 2, 0], "diffuse": [1, 0.8, 0.6]}],
         "materials": {"m": {"diffuse": [0.2, 0.6, 0.9], "specular": [1, 1, 1], "shininess": 20}},
         "meshes": [{"primitive": "sphere", "subdivisions": 2, "material": "m"}]}
# 64 spot lights, per-fragment, a million pixels: about a second on lavapipe
SLOW = {"render": {"width": 1024, "height": 1024, "shading": "phong"},
        "lights": [{"position": [i % 5 - 2, i % 3 - 1, 3, 1], "spot_cutoff": 30}
                   for i in range(64)],
        "meshes": [{"primitive": "sphere", "subdivisions": 6}]}
TRI = {"vertices": [[0, 0, 0], [1, 0, 0], [0, 1, 0]], "faces": [[0, 1, 2]]}


# -- servers ------------------------------------------------------------------------------------

class ThreadServer:
    """uvicorn in a background thread of this process (so tests can inject a renderer)."""

    def __init__(self, config: ServiceConfig, factory=None) -> None:
        self.app = create_app(config, factory or (lambda: Renderer(adapter=ADAPTER)))
        self.server = uvicorn.Server(uvicorn.Config(self.app, host="127.0.0.1", port=0,
                                                    log_level="warning", access_log=False))
        self.thread = threading.Thread(target=self.server.run, daemon=True)

    def __enter__(self) -> ThreadServer:
        self.thread.start()
        deadline = time.monotonic() + 60
        while not self.server.started:
            assert self.thread.is_alive() and time.monotonic() < deadline, "server did not start"
            time.sleep(0.02)
        port = self.server.servers[0].sockets[0].getsockname()[1]
        self.url = f"http://127.0.0.1:{port}"
        wait_ready(self.url)
        return self

    def __exit__(self, *exc) -> None:
        self.server.should_exit = True
        self.thread.join(30)

    def client(self, **kw) -> httpx.Client:
        return httpx.Client(base_url=self.url, timeout=kw.pop("timeout", 60), **kw)


def wait_ready(url: str, timeout: float = 60) -> None:
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        try:
            if httpx.get(url + "/readyz", timeout=5).status_code == 200:
                return
        except httpx.TransportError:
            pass
        time.sleep(0.05)
    raise AssertionError(f"{url} never became ready")


@pytest.fixture(scope="module")
def server() -> Iterator[ThreadServer]:
    with ThreadServer(LIMITS) as s:
        yield s


@pytest.fixture(scope="module")
def client(server: ThreadServer) -> Iterator[httpx.Client]:
    with server.client() as c:
        yield c


def metrics(c: httpx.Client) -> dict[str, float]:
    text = c.get("/metrics").text
    return {m[1]: float(m[2]) for m in re.finditer(r"^([a-z_]+(?:\{[^}]*\})?) (\S+)$", text,
                                                    re.M)}


def device_resets(c: httpx.Client) -> float:
    return metrics(c)["wgpu_shade_device_resets_total"]


def decode(r: httpx.Response) -> np.ndarray:
    assert r.status_code == 200, r.text
    return np.asarray(PILImage.open(io.BytesIO(r.content)))


def b64(a: np.ndarray, dtype: str) -> str:
    return base64.b64encode(np.ascontiguousarray(a, dtype).tobytes()).decode()


# -- images equal the library's -------------------------------------------------------------------

TORUS = geometry.build(Scene.parse({"meshes": [{"primitive": "torus"}]}).meshes[0])


def _torus_b64() -> dict:
    return {"vertices_b64": b64(TORUS.positions, "<f4"), "faces_b64": b64(TORUS.faces, "<u4"),
            "normals_b64": b64(TORUS.normals, "<f4"), "transform": {"rotate": [60, 1, 0, 0]}}


SCENES = {
    "small": SMALL,
    # past the uniform array's 256 materials (a storage array): no cap but the body's bytes
    "300 materials": {**SMALL, "materials": {f"m{i}": {"diffuse": [i / 300, 0.5, 1 - i / 300]}
                                             for i in range(300)},
                      "meshes": [{"primitive": "cube", "material": f"m{i * 19}", "transform": {
                          "translate": [i % 4 / 2 - 0.75, i // 4 / 2 - 0.75, 0], "scale": 0.2}}
                          for i in range(16)]},
    "inline": {**SMALL, "meshes": [{**TRI, "colors": [[1, 0, 0], [0, 1, 0], [0, 0, 1]]}]},
    "gl-flat-msaa": {**SMALL, "render": {"width": 96, "height": 64, "shading": "flat",
                                         "msaa": 4, "profile": "gl"}},
    "fog-spot-transparent": {
        "render": {"width": 80, "height": 80, "shading": "gouraud"},
        "lights": [{"position": [0, 0, 4, 1], "spot_cutoff": 25, "spot_exponent": 4}],
        "materials": {"glass": {"diffuse": [0.3, 0.9, 0.3], "alpha": 0.5}},
        "fog": {"mode": "exp", "density": 0.1, "color": [0.5, 0.5, 0.5]},
        "meshes": [{"primitive": "cube", "transform": {"rotate": [30, 1, 1, 0]}},
                   {"primitive": "sphere", "material": "glass",
                    "transform": {"translate": [0.5, 0, 1.5], "scale": 0.6}}]},
}


@pytest.mark.parametrize("name", [*SCENES, "base64"])
def test_png_equals_library_render(client, renderer, name):
    if name == "base64":  # the library gets the same float32-rounded arrays
        scene = {**SMALL, "meshes": [_torus_b64()]}
        local = {**SMALL, "meshes": [{"vertices": np.float32(TORUS.positions),
                                      "faces": TORUS.faces, "normals": np.float32(TORUS.normals),
                                      "transform": {"rotate": [60, 1, 0, 0]}}]}
    else:
        scene = local = SCENES[name]
    r = client.post("/render", json=scene)
    want = renderer.render(local)
    assert r.headers["content-type"] == "image/png", r.text
    assert np.array_equal(decode(r), want.color)
    assert np.array_equal(png_decode(r.content), want.color)
    assert r.headers["x-shader-variant"] == want.info["variant"]
    assert float(r.headers["x-render-time-ms"]) > 0
    assert float(r.headers["x-queue-time-ms"]) >= 0


def png_decode(data: bytes) -> np.ndarray:
    """Our RGBA PNGs: one IDAT, the sub filter on every row."""
    assert data[:8] == b"\x89PNG\r\n\x1a\n"
    w, h, bits, ctype = struct.unpack(">IIBB", data[16:26])
    assert ctype == 6 and bits in (8, 16)
    pos, idat = 8, b""
    while pos < len(data):
        n, kind = struct.unpack(">I4s", data[pos:pos + 8])
        body = data[pos + 8:pos + 8 + n]
        assert struct.unpack(">I", data[pos + 8 + n:pos + 12 + n])[0] == zlib.crc32(kind + body)
        idat += body if kind == b"IDAT" else b""
        pos += 12 + n
    nb = bits // 8
    rows = np.frombuffer(zlib.decompress(idat), np.uint8).reshape(h, 1 + 4 * nb * w)
    assert (rows[:, 0] == 1).all()
    raw = np.cumsum(rows[:, 1:].reshape(h, w, 4 * nb), axis=1, dtype=np.uint64) % 256
    return raw.astype(np.uint8).view(f">u{nb}").reshape(h, w, 4).astype(f"u{nb}")


@pytest.mark.parametrize("output", ["srgb", "linear"])
def test_hdr_depth_and_16bit_formats(client, renderer, output):
    scene = {**SMALL, "render": {**SMALL["render"], "output": output}}
    want = renderer.render({**scene, "render": {**scene["render"], "hdr": True, "depth": True}})
    r = client.post("/render", json=scene, params={"format": "hdr"})
    assert r.headers["content-type"] == "application/x-npy"
    hdr = np.load(io.BytesIO(r.content))
    assert hdr.dtype == np.float32 and np.array_equal(hdr, want.hdr)
    r = client.post("/render", json=scene, params={"format": "depth"})
    depth = np.load(io.BytesIO(r.content))
    assert depth.shape == (32, 32) and np.array_equal(depth, want.depth)
    r = client.post("/render", json=scene, params={"format": "png16"})
    assert r.headers["content-type"] == "image/png"
    img16 = png_decode(r.content)
    assert np.array_equal(img16, to_16bit(want.hdr, output))
    # the 16-bit image rounds to the 8-bit one (up to the 8-bit path's own rounding)
    assert np.abs(np.round(img16 / 257.0) - want.color).max() <= 1
    PILImage.open(io.BytesIO(r.content)).load()  # a PNG other decoders read


# -- uploads ------------------------------------------------------------------------------------

OBJ = b"mtllib box.mtl\nusemtl red\n" + b"".join(
    b"v %g %g %g\n" % tuple(v) for v in trimesh.creation.box().vertices) + b"".join(
    b"f %d %d %d\n" % tuple(f + 1) for f in trimesh.creation.box().faces)
MTL = b"newmtl red\nKd 1 0 0\n"
UPLOADS = {
    "box.obj": OBJ, "box.mtl": MTL,
    "box.glb": trimesh.creation.box().export(file_type="glb"),
    "ball.ply": trimesh.creation.icosphere(2).export(file_type="ply"),
    "ball.stl": trimesh.creation.icosphere(2).export(file_type="stl"),
    # a glTF with KHR_lights_punctual lights: they join the scene's lights
    "lights.gltf": (Path(__file__).parents[1] / "data" / "khr_lights.gltf").read_bytes(),
}


def multipart(scene: dict, files: dict[str, bytes]) -> dict:
    """A /render request's keywords: the scene and its uploads, with the header an open server
    asks of multipart bodies (service/auth.py)."""
    return {"data": {"scene": json.dumps(scene)}, "headers": {"X-Wgpu-Shade": "1"},
            "files": [("files", (n, d, "application/octet-stream")) for n, d in files.items()]}


@pytest.mark.parametrize("names", [("box.obj", "box.mtl"), ("box.glb",), ("ball.ply",),
                                   ("ball.stl",), ("lights.gltf",)])
def test_uploaded_mesh_files(client, renderer, tmp_path, names):
    files = {n: UPLOADS[n] for n in names}
    scene = {**SMALL, "meshes": [{"file": names[0], "transform": {"rotate": [30, 1, 1, 0]}}]}
    r = client.post("/render", **multipart(scene, files))
    for n, d in files.items():
        (tmp_path / n).write_bytes(d)
    assert np.array_equal(decode(r), renderer.render(Scene.parse(scene, base_dir=tmp_path)).color)


TEX_OBJ = (b"mtllib quad.mtl\nusemtl tex\n"
           b"v -1 -1 0\nv 1 -1 0\nv 1 1 0\nv -1 1 0\nvt 0 0\nvt 1 0\nvt 1 1\nvt 0 1\n"
           b"f 1/1 2/2 3/3\nf 1/1 3/3 4/4\n")
TEX_PNG = (Path(__file__).resolve().parents[1] / "data" / "checker.png").read_bytes()


def test_uploaded_textures(client, renderer, tmp_path):
    """An uploaded MTL's map_Kd and a scene material's diffuse_texture both resolve to uploaded
    images, and the image is the one rendered locally from the same files."""
    files = {"quad.obj": TEX_OBJ, "quad.mtl": b"newmtl tex\nKd 1 1 1\nmap_Kd checker.png\n",
             "checker.png": TEX_PNG}
    via_mtl = {**SMALL, "meshes": [{"file": "quad.obj"}]}
    via_scene = {**SMALL, "materials": {"m": {"diffuse_texture": "checker.png"}},
                 "meshes": [{"primitive": "plane", "material": "m"}]}
    for n, d in files.items():
        (tmp_path / n).write_bytes(d)
    for scene in (via_mtl, via_scene):
        r = client.post("/render", **multipart(scene, files))
        assert r.status_code == 200, r.text
        want = renderer.render(Scene.parse(scene, base_dir=tmp_path)).color
        assert np.array_equal(decode(r), want)
        assert np.ptp(want[8:24, 8:24, :3]) > 50  # the checker, not a flat colour


@pytest.mark.parametrize("name", ["/etc/hostname.png", "../checker.png", "missing.png",
                                  "quad.obj", "sub/checker.png"])
def test_texture_must_be_an_uploaded_image(client, name):
    files = {"quad.obj": TEX_OBJ, "checker.png": TEX_PNG}
    for where, scene in (
            ("materials.m.diffuse_texture",
             {"materials": {"m": {"diffuse_texture": name}}, "meshes": [{"file": "quad.obj"}]}),
            ("meshes.0.material.alpha_texture",
             {"meshes": [{"file": "quad.obj", "material": {"alpha_texture": name}}]})):
        r = client.post("/render", **multipart({**SMALL, **scene}, files))
        assert r.status_code == 422 and where in r.json()["detail"], r.text


IES = (Path(__file__).resolve().parents[1] / "data" / "downlight.ies").read_bytes()


def _ies_scene(name: str) -> dict:
    return {**SMALL, "lights": [{"position": [0, 0, 3, 1], "spot_direction": [0, 0, -1],
                                 "distribution": {"ies": name}}]}


def test_uploaded_ies_distribution(client, renderer, tmp_path):
    """An uploaded .ies file shapes the light as in the API."""
    r = client.post("/render", **multipart(_ies_scene("lamp.ies"), {"lamp.ies": IES}))
    (tmp_path / "lamp.ies").write_bytes(IES)
    want = renderer.render(Scene.parse(_ies_scene("lamp.ies"), base_dir=tmp_path)).color
    assert np.array_equal(decode(r), want) and want[..., :3].max() > 50


@pytest.mark.parametrize("name", ["/etc/hostname", "../lamp.ies", "missing.ies", "box.obj",
                                  "sub/lamp.ies"])
def test_ies_must_be_an_uploaded_file(client, name):
    """A server path (or anything not uploaded) in distribution.ies is a 422, never opened."""
    files = {"lamp.ies": IES, "box.obj": OBJ}
    r = client.post("/render", **multipart(_ies_scene(name), files))
    assert r.status_code == 422 and "lights.0.distribution.ies" in r.json()["detail"], r.text
    r = client.post("/render", json=_ies_scene(name))
    assert r.status_code == 422 and "lights.0.distribution.ies" in r.json()["detail"], r.text


@pytest.mark.parametrize("name", ["/etc/hostname", "../box.obj", "sub/box.obj", "sub\\box.obj",
                                  "..", "missing.obj", "box.mtl", "~/box.obj"])
def test_file_must_be_an_uploaded_name(client, name):
    r = client.post("/render", **multipart({"meshes": [{"file": name}]}, {"box.obj": OBJ}))
    assert r.status_code == 422 and "meshes.0.file" in r.json()["detail"], r.text
    r = client.post("/render", json={"meshes": [{"file": name}]})  # JSON: no uploads at all
    assert r.status_code == 422 and "meshes.0.file" in r.json()["detail"]


def test_no_base_dir_and_bad_upload_names(client):
    r = client.post("/render", json={"base_dir": "/etc", "meshes": [{"primitive": "cube"}]})
    assert r.status_code == 422 and "base_dir" in r.json()["detail"]
    for bad in ("../box.obj", "/tmp/box.obj", ".hidden.obj", "box.exe", "a b.obj"):
        r = client.post("/render", **multipart({"meshes": [{"file": "box.obj"}]}, {bad: OBJ}))
        assert r.status_code == 422 and "uploaded file name" in r.json()["detail"], bad
    r = client.post("/render", files=[("files", ("box.obj", OBJ))],
                    headers={"X-Wgpu-Shade": "1"})
    assert r.status_code == 422 and "'scene'" in r.json()["detail"]


def test_uploads_cannot_reach_other_files(client, tmp_path):
    """References inside uploaded files (OBJ mtllib, MTL textures, PLY texture comments, glTF
    buffer URIs) to files outside the request's upload directory are never opened: an audit hook
    records every open() in this process, where the test server runs."""
    canary = tmp_path / "canary"
    canary.mkdir()
    (canary / "c.mtl").write_bytes(b"newmtl red\nKd 0 1 0\n")
    (canary / "c.png").write_bytes(PILImage.new("RGB", (1, 1)).tobytes())
    (canary / "c.bin").write_bytes(np.zeros(36, np.float32).tobytes())
    up = "../" * 40 + str(canary).lstrip("/")
    obj = (f"mtllib {canary}/c.mtl\nmtllib {up}/c.mtl\nusemtl red\n".encode() + OBJ)
    mtl = f"newmtl red\nKd 1 0 0\nmap_Kd {canary}/c.png\nmap_Ka {up}/c.png\n".encode()
    ply = UPLOADS["ball.ply"].replace(b"ply\n", f"ply\ncomment TextureFile {canary}/c.png\n"
                                      .encode(), 1)
    gltf = json.dumps({"asset": {"version": "2.0"}, "scenes": [{"nodes": [0]}],
                       "nodes": [{"mesh": 0}],
                       "meshes": [{"primitives": [{"attributes": {"POSITION": 0}}]}],
                       "accessors": [{"bufferView": 0, "componentType": 5126, "count": 3,
                                      "type": "VEC3", "max": [1, 1, 0], "min": [0, 0, 0]}],
                       "bufferViews": [{"buffer": 0, "byteLength": 36}],
                       "buffers": [{"uri": f"{canary}/c.bin", "byteLength": 36}]}).encode()
    gltf += b" " * (-len(gltf) % 4)
    glb = struct.pack("<4sII", b"glTF", 2, 20 + len(gltf)) + struct.pack("<I4s", len(gltf),
                                                                        b"JSON") + gltf
    opened: list[str] = []
    watching = threading.Event()

    def hook(event: str, args: tuple) -> None:
        if watching.is_set() and event == "open" and isinstance(args[0], (str, Path)):
            opened.append(os.path.realpath(args[0]))

    sys.addaudithook(hook)
    watching.set()
    try:
        for files, mesh in (({"x.obj": obj, "box.mtl": mtl}, "x.obj"),
                            ({"box.obj": OBJ, "box.mtl": mtl}, "box.obj"),
                            ({"x.ply": ply}, "x.ply"), ({"x.glb": glb}, "x.glb"),
                            ({"x.gltf": gltf}, "x.gltf")):
            r = client.post("/render", **multipart({**SMALL, "meshes": [{"file": mesh}]}, files))
            assert r.status_code in (200, 422), r.text
    finally:
        watching.clear()
    assert not [p for p in opened if p.startswith(str(canary.resolve()))]
    assert opened  # the hook saw the uploads being written and read


# -- limits and bad input ---------------------------------------------------------------------

def _faces(n: int) -> dict:
    return {"vertices_b64": b64(np.zeros((3, 3)), "<f4"),
            "faces_b64": b64(np.zeros((n, 3)), "<u4")}


@pytest.mark.parametrize("scene,limit", [
    ({"render": {"width": 129, "height": 128}}, "max_pixels"),
    ({"meshes": [{"primitive": "sphere", "subdivisions": 6}]}, "max_triangles"),  # 81,920
    ({"meshes": [{"primitive": "sphere", "subdivisions": 5}] * 3}, "max_triangles"),
    ({"meshes": [_faces(50_001)]}, "max_triangles"),
    ({"meshes": [{"vertices": [[0, 0, 0]] * 100_001, "faces": [[0, 0, 0]]}]}, "max_vertices"),
    ({"lights": [{}] * 9}, "max_lights"),
    ({"lights": [{"position": [0, 1, 0, 1], "shadow": {"size": 2048}}]}, "max_shadow_texels"),
    ({"meshes": [{"primitive": "cube"}] * 17}, "max_meshes"),
    ({"camera": {"eye": [0, 0, 2e6]}}, "max_abs_number"),
    ({"camera": {"eye": [0, 0, 10 ** 400]}}, "max_abs_number"),
    ({"meshes": [{"vertices_b64": b64([[0, 0, 0], [1, 0, 0], [0, 2e7, 0]], "<f4"),
                  "faces_b64": b64([[0, 1, 2]], "<u4")}]}, "max_abs_number"),
])
def test_scene_limits(client, scene, limit):
    r = client.post("/render", json={"render": {"width": 16, "height": 16}, **scene})
    assert r.status_code == 422, r.text
    body = r.json()
    assert body["error"] == "limit_exceeded" and body["limit"] == limit and limit in body["detail"]
    assert body["max"] == getattr(LIMITS, limit)


def test_body_and_upload_limits(client):
    big = b'{"x": "' + b"a" * (1 << 20) + b'"}'
    for content in (big, iter([big[:1000], big[1000:]])):  # with Content-Length, and chunked
        r = client.post("/render", content=content, headers={"content-type": "application/json"})
        assert r.status_code == 413 and r.json()["limit"] == "max_body_bytes", r.text
    many = {f"m{i}.stl": UPLOADS["ball.stl"][:100] for i in range(4)}
    r = client.post("/render", **multipart(SMALL, many))
    assert r.status_code == 413 and r.json()["limit"] == "max_upload_files"
    heavy = {"a.stl": b"\0" * (200 << 10), "b.stl": b"\0" * (100 << 10)}
    r = client.post("/render", **multipart(SMALL, heavy))
    assert r.status_code == 413 and r.json()["limit"] == "max_upload_bytes"
    assert client.post("/render", json=SMALL).status_code == 200


@pytest.mark.parametrize("body,status,says", [
    (b"{", 400, "not valid JSON"),
    (b"\xff\xfe\x00", 400, "not valid JSON"),
    (b'{"render": {"width": NaN}}', 400, "NaN"),
    (b'{"lights": [{"position": [Infinity, 0, 0, 1]}]}', 400, "Infinity"),
    (b'{"camera": {"fovy": 1' + b"0" * 5000 + b"}}", 400, "not valid JSON"),
    (b"[" * 100_000 + b"]" * 100_000, 400, "nested too deep"),
    (b"[1, 2]", 422, "JSON object"),
    (b'{"render": {"width": "wide"}}', 422, "render.width"),
    (b'{"render": {"shading": 3}}', 422, "render.shading"),
    (b'{"lights": {"a": 1}}', 422, "lights"),
    (b'{"materials": {"m": {"shininess": -1}}}', 422, "materials.m.shininess"),
    (b'{"camera": {"eye": [0, 0, 1e400]}}', 422, "camera.eye.2"),
    (b'{"unknown": 1}', 422, "unknown"),
    (b'{"meshes": [{"vertices": [[0, 0, 0], [1, 0]], "faces": [[0, 1, 1]]}]}', 422,
     "meshes.0.vertices"),
    (b'{"meshes": [{"vertices": [[0, 0, 0]], "faces": [[0, 1, 2]]}]}', 422, "meshes.0"),
    (b'{"meshes": [{"vertices": [["a", 0, 0]], "faces": [[0, 0, 0]]}]}', 422,
     "meshes.0.vertices"),
    (b'{"meshes": [{"vertices": [[0, 0, 0]], "faces": [[0, 0, 0.5]]}]}', 422, "meshes.0.faces"),
    (b'{"meshes": [{"vertices_b64": "@@@", "faces": [[0, 0, 0]]}]}', 422, "not valid base64"),
    (b'{"meshes": [{"vertices_b64": "AAAA", "faces": [[0, 0, 0]]}]}', 422, "whole number"),
    (json.dumps({"meshes": [{"vertices_b64": b64([[0, np.nan, 0]], "<f4"),
                             "faces": [[0, 0, 0]]}]}).encode(), 422, "meshes.0.vertices_b64[0]"),
    (b'{"meshes": [{"vertices_b64": "", "vertices": [[0, 0, 0]], "faces": [[0, 0, 0]]}]}', 422,
     "not both"),
    (json.dumps({"meshes": [{"vertices": ["a"] * 50_000, "faces": [[0, 0, 0]]}]}).encode(), 422,
     "meshes.0.vertices"),
])
def test_bad_input_is_a_4xx_naming_the_field(client, body, status, says):
    r = client.post("/render", content=body, headers={"content-type": "application/json"})
    assert r.status_code == status, r.text
    assert r.headers["content-type"] == "application/json"
    assert says in r.json()["detail"]


def test_broken_uploads_and_bad_format(client):
    for name, data in (("bad.stl", b"solid x\nfacet normal nonsense\n"), ("bad.obj", b"v 1 2\n"),
                       ("bad.ply", b"ply\nformat ascii 1.0\nelement vertex 3\n"),
                       ("bad.glb", b"glTF\x02\0\0\0garbage")):
        r = client.post("/render", **multipart({**SMALL, "meshes": [{"file": name}]},
                                                {name: data}))
        assert r.status_code == 422 and name in r.json()["detail"], r.text
    r = client.post("/render", json=SMALL, params={"format": "gif"})
    assert r.status_code == 422
    assert client.post("/render", json=SMALL).status_code == 200  # still serving


# -- concurrency, overload, time limit, cancellation, device loss ------------------------------

def test_16_clients_200_requests(server, renderer):
    variants = [{**SMALL, "lights": [{"position": [1, 1, 2, 0], "diffuse": [1, i / 8, 0.5]}]}
                for i in range(8)]
    want = [renderer.render(v).color for v in variants]

    def client_loop(k: int) -> list[bool]:
        with server.client() as c:
            return [np.array_equal(decode(c.post("/render", json=variants[i % 8])), want[i % 8])
                    for i in range(k, 200, 16)]

    with ThreadPoolExecutor(16) as pool:
        results = [ok for oks in pool.map(client_loop, range(16)) for ok in oks]
    assert len(results) == 200 and all(results)


def test_overload_is_503_not_a_hang():
    with ThreadServer(ServiceConfig(queue_size=1)) as s:
        def one(_):
            with s.client(timeout=60) as c:
                return c.post("/render", json=SLOW)

        t0 = time.monotonic()
        with ThreadPoolExecutor(8) as pool:
            replies = list(pool.map(one, range(8)))
        codes = sorted(r.status_code for r in replies)
        assert set(codes) == {200, 503} and codes.count(200) <= 3, codes
        busy = [r for r in replies if r.status_code == 503]
        assert all(int(r.headers["retry-after"]) >= 1 for r in busy)
        assert busy[0].json() == {"error": "overloaded", "detail": busy[0].json()["detail"],
                                  "limit": "queue_size"}
        assert time.monotonic() - t0 < 30
        with s.client() as c:
            assert metrics(c)['wgpu_shade_failures_total{kind="overloaded"}'] == codes.count(503)


def test_timeout_is_504_and_disconnect_cancels_queued_work():
    with ThreadServer(ServiceConfig(queue_size=4, render_timeout_s=0.3)) as s, s.client() as c:
        r = c.post("/render", json=SLOW)
        assert r.status_code == 504 and r.json()["limit"] == "render_timeout_s"
        assert c.post("/render", json=SMALL).status_code in (200, 504)  # device may be busy
    with ThreadServer(ServiceConfig(queue_size=4)) as s, s.client() as c:
        c.post("/render", json=SMALL)  # compile the small scene's pipelines first
        before = metrics(c)["wgpu_shade_renders_total"]
        def render_slow() -> None:
            with s.client() as other:
                assert other.post("/render", json=SLOW).status_code == 200

        slow = threading.Thread(target=render_slow)
        slow.start()
        while metrics(c)["wgpu_shade_renders_in_progress"] == 0:
            time.sleep(0.01)
        # queued behind SLOW, then the client gives up and closes its connection
        with s.client(timeout=0.2) as quick, pytest.raises(httpx.ReadTimeout):
            quick.post("/render", json=SMALL)
        deadline = time.monotonic() + 5
        while metrics(c)['wgpu_shade_failures_total{kind="cancelled"}'] < 1:
            assert time.monotonic() < deadline, "the queued job was not dropped"
            time.sleep(0.01)
        assert metrics(c)["wgpu_shade_queue_depth"] == 0
        slow.join()
        assert metrics(c)["wgpu_shade_renders_total"] == before + 1  # SLOW only


class FlakyRenderer(Renderer):
    """Loses its device (device.destroy()) on the next render after ``fail_next`` is set."""

    fail_next = threading.Event()

    def render(self, scene):
        if self.fail_next.is_set():
            self.fail_next.clear()
            self.device.destroy()
        return super().render(scene)


def test_device_loss_is_500_then_a_new_device(renderer):
    with ThreadServer(LIMITS, lambda: FlakyRenderer(adapter=ADAPTER)) as s, s.client() as c:
        first = c.post("/render", json=SMALL)
        FlakyRenderer.fail_next.set()
        r = c.post("/render", json=SMALL)
        assert r.status_code == 500 and r.json()["error"] == "render_failed", r.text
        assert "device" in r.json()["detail"].lower()
        assert c.get("/readyz").status_code == 200
        again = c.post("/render", json=SMALL)
        assert np.array_equal(decode(again), decode(first))
        assert np.array_equal(decode(again), renderer.render(SMALL).color)
        m = metrics(c)
        assert m["wgpu_shade_device_resets_total"] == 1
        assert m['wgpu_shade_failures_total{kind="render_failed"}'] == 1


# -- the other endpoints ------------------------------------------------------------------------

def test_health_ready_metrics_openapi(client):
    assert client.get("/healthz").json() == {"status": "ok"}
    ready = client.get("/readyz").json()
    assert ready["ready"] is True and ready["adapter"]
    client.post("/render", json=SMALL)
    text = client.get("/metrics")
    assert text.headers["content-type"].startswith("text/plain")
    for line in text.text.splitlines():  # Prometheus text format
        assert re.fullmatch(r"# (HELP|TYPE) \w+ .+|\w+(\{\w+=\"[^\"]*\"\})? [0-9.e+-]+", line), line
    m = metrics(client)
    assert m["wgpu_shade_renders_total"] >= 1
    assert m['wgpu_shade_request_seconds_bucket{le="+Inf"}'] == m["wgpu_shade_renders_total"]
    assert m["wgpu_shade_queue_depth"] == 0 and m["wgpu_shade_device_ready"] == 1
    spec = client.get("/openapi.json").json()
    assert set(spec["paths"]) >= {"/render", "/healthz", "/readyz", "/metrics"}
    body = spec["paths"]["/render"]["post"]["requestBody"]["content"]
    assert set(body) == {"application/json", "multipart/form-data"}
    schemas = spec["components"]["schemas"]
    assert "Scene" in schemas and "vertices_b64" in schemas["Mesh"]["properties"]


def test_triangle_counts_match_geometry():
    from wgpu_shade.api import triangle_count as _triangles

    for prim in ("sphere", "plane", "cube", "torus"):
        for sub in (None, 0, 1, 3):
            mesh = Scene.parse({"meshes": [{"primitive": prim, "subdivisions": sub}]}).meshes[0]
            assert _triangles(mesh, None, 0) == geometry.build(mesh).n_triangles, (prim, sub)


def test_config_from_env():
    cfg = ServiceConfig.from_env({"WGPU_SHADE_QUEUE_SIZE": "3",
                                  "WGPU_SHADE_RENDER_TIMEOUT_S": "1.5"})
    assert cfg.queue_size == 3 and cfg.render_timeout_s == 1.5
    assert ServiceConfig.from_env(cfg.to_env()) == cfg
    with pytest.raises(ValueError, match="WGPU_SHADE_MAX_PIXELS"):
        ServiceConfig.from_env({"WGPU_SHADE_MAX_PIXELS": "lots"})
    with pytest.raises(ValueError, match="queue_size"):
        ServiceConfig(queue_size=0)


# -- fuzz: no input gives a 5xx -------------------------------------------------------------------

BASES = [SMALL, *SCENES.values(),
         {"camera": {"projection": "orthographic", "height": 3}, "render": {"width": 16,
          "height": 16, "transparency": "peel:4", "depth": True},
          "light_model": {"two_side": True, "local_viewer": False},
          "lights": [{"position": [0, 1, 1, 1], "attenuation": "inverse_square"}],
          "materials": {"a": {"absorption": 2, "thickness": 0.3}},
          "meshes": [{**TRI, "material": "a", "normal_mode": "angle"}],
          "fog": {"mode": "depth_cue", "z_b": 10, "z_f": 1}},
         {"render": {"width": 24, "height": 24}, "meshes": [_torus_b64()]}]
leaves = (st.none() | st.booleans() | st.integers(-10, 300) | st.integers()
          | st.floats(allow_nan=True, allow_infinity=True) | st.floats(-10, 10)
          | st.text(max_size=12) | st.sampled_from(["phong", "flat", "sphere", "exact", "gl",
                                                   "peel:3", "weighted", "m", "AAAA"]))
json_values = st.recursive(leaves, lambda kids: st.lists(kids, max_size=5)
                           | st.dictionaries(st.text(max_size=10), kids, max_size=4),
                           max_leaves=20)


def _slots(v, out):
    """Every (container, key) in a JSON value."""
    items = v.items() if isinstance(v, dict) else enumerate(v) if isinstance(v, list) else ()
    for k, x in items:
        out.append((v, k))
        _slots(x, out)
    return out


@st.composite
def bodies(draw) -> bytes:
    kind = draw(st.sampled_from(["mutated"] * 6 + ["json", "bytes"]))
    if kind == "bytes":
        return draw(st.binary(max_size=200))
    if kind == "json":
        return json.dumps(draw(json_values)).encode()
    scene = copy.deepcopy(draw(st.sampled_from(BASES)))
    for _ in range(draw(st.integers(1, 3))):
        if not (slots := _slots(scene, [])):
            break
        container, key = draw(st.sampled_from(slots))
        if draw(st.booleans()) and isinstance(container, dict):
            del container[key]
        else:
            container[key] = draw(json_values)
    return json.dumps(scene, default=lambda a: a.tolist()).encode()


@settings(max_examples=150, deadline=None, derandomize=True, database=None,
          suppress_health_check=[HealthCheck.too_slow, HealthCheck.data_too_large])
@given(body=bodies(), fmt=st.sampled_from(["png", "png16", "hdr", "depth", "tiff"]))
def test_fuzz_no_5xx(client, body, fmt):
    r = client.post("/render", content=body, params={"format": fmt},
                    headers={"content-type": "application/json"})
    assert r.status_code < 500, (r.status_code, r.text, body[:500])
    if r.status_code >= 400:
        assert r.json()["detail"]


# -- memory: a subprocess server (the CLI), resident set after 100 and 1,000 renders ----------

@contextmanager
def cli_server(tmp_path: Path, *args: str) -> Iterator[tuple[str, int]]:
    log = (tmp_path / "server.log").open("w+")
    env = {**os.environ, "WGPU_SHADE_ADAPTER": ADAPTER,
           "PYTHONPATH": os.pathsep.join(filter(None, [str(Path(__file__).parents[2]),
                                                       os.environ.get("PYTHONPATH")]))}
    proc = subprocess.Popen([sys.executable, "-m", "wgpu_shade.cli", "serve", "--port", "0",
                             "--no-access-log", *args], stdout=log, stderr=log, env=env)
    try:
        deadline = time.monotonic() + 60
        while not (m := re.search(r"running on (http://\S+)", (tmp_path / "server.log")
                                  .read_text())):
            assert proc.poll() is None, (tmp_path / "server.log").read_text()
            assert time.monotonic() < deadline, "server did not start"
            time.sleep(0.05)
        wait_ready(m[1])
        yield m[1], proc.pid
    finally:
        proc.terminate()
        proc.wait(30)
        log.close()


def rss_mib(pid: int) -> float:
    status = Path(f"/proc/{pid}/status").read_text()
    return int(re.search(r"VmRSS:\s+(\d+) kB", status)[1]) / 1024


def test_memory_after_1000_renders(tmp_path):
    def scene(i: int) -> dict:  # a new inline mesh every time: the mesh cache keeps turning over
        rng = np.random.default_rng(i)
        v = rng.uniform(-1, 1, (30, 3))
        f = rng.integers(0, 30, (40, 3))
        return {**SMALL, "lights": [{"position": [1, 1, 2, 0], "diffuse": [1, (i % 10) / 10, 1]}],
                "meshes": [SMALL["meshes"][0], {"vertices_b64": b64(v, "<f4"),
                                                "faces_b64": b64(f, "<u4")}]}

    with cli_server(tmp_path, "--queue-size", "8") as (url, pid):
        def run(n: int) -> None:
            def loop(k: int) -> None:
                with httpx.Client(base_url=url, timeout=60) as c:
                    for i in range(k, n, 4):
                        assert c.post("/render", json=scene(i)).status_code == 200

            with ThreadPoolExecutor(4) as pool:
                list(pool.map(loop, range(4)))

        run(100)
        after_100 = rss_mib(pid)
        run(900)
        after_1000 = rss_mib(pid)
        with httpx.Client(base_url=url) as c:
            assert metrics(c)["wgpu_shade_renders_total"] == 1000
    assert after_1000 - after_100 < 50, (after_100, after_1000)


def test_lists_of_the_wrong_type_are_422_not_500(client):
    for body in ({"meshes": 3}, {"lights": 3}, {"meshes": "abc"}, {"lights": {"a": 1}}):
        r = client.post("/render", json=body)
        assert r.status_code == 422, (body, r.text)
        assert r.json()["error"] == "invalid_scene" and r.json()["detail"]
