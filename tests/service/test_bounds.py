"""Resource bounds (issue 13, items 1-3), against a real server subprocess (``wgpu-shade serve``)
whose resident set is read from /proc: an 8192² PNG (a few hundred KB) as a diffuse texture, a
glTF whose 13000² PNG is its metallic-roughness texture, 20 distinct large textures in a row;
and the same bounds in the library (texel budget, cache budgets, the mip chain's bytes)."""

from __future__ import annotations

import base64
import json
import os
import re
import struct
import subprocess
import sys
import time
import zlib
from collections.abc import Iterator
from contextlib import contextmanager
from pathlib import Path

import httpx
import numpy as np
import pytest

import wgpu_shade
from wgpu_shade import Renderer, SceneError

from ..conftest import ADAPTER

MiB = 1 << 20
CODE = Path(wgpu_shade.__file__).resolve().parents[1]  # the server runs the code under test


# -- images that are small on the wire and large decoded ------------------------------------------

def png(w: int, h: int, seed: int = 0, channels: int = 4) -> bytes:
    """A w×h 8-bit RGB(A) PNG of vertical stripes (colours from ``seed``), written a row at a
    time: every row after the first is filter "up" of zeros, so it compresses about 1000:1 and
    is made without ever holding the image."""
    rng = np.random.default_rng(seed)
    first = np.repeat(rng.integers(0, 256, (-(-w // 16), channels), dtype=np.uint8), 16, 0)[:w]
    if channels == 4:
        first[:, 3] = 255
    z = zlib.compressobj(9)
    body = [z.compress(b"\x00" + first.tobytes())]
    zero_row = b"\x02" + bytes(w * channels)
    body += [z.compress(zero_row) for _ in range(h - 1)]
    body.append(z.flush())

    def chunk(kind: bytes, data: bytes) -> bytes:
        return (struct.pack(">I", len(data)) + kind + data
                + struct.pack(">I", zlib.crc32(kind + data) & 0xFFFFFFFF))

    ihdr = struct.pack(">IIBBBBB", w, h, 8, 6 if channels == 4 else 2, 0, 0, 0)
    return (b"\x89PNG\r\n\x1a\n" + chunk(b"IHDR", ihdr) + chunk(b"IDAT", b"".join(body))
            + chunk(b"IEND", b""))


def textured_plane(texture: str, size: int = 64) -> dict:
    return {"render": {"width": size, "height": size},
            "camera": {"eye": [0, 0, 3], "center": [0, 0, 0], "fovy": 45},
            "lights": [{"position": [0, 0, 1, 0]}],
            "materials": {"t": {"diffuse": [1, 1, 1], "diffuse_texture": texture}},
            "meshes": [{"primitive": "plane", "size": 2, "material": "t"}]}


def gltf(images: dict[str, bytes]) -> bytes:
    """A one-triangle .gltf with everything embedded (data URIs); ``images`` maps material
    texture slots (``metallicRoughnessTexture``, ``normalTexture``, ...) to PNG bytes."""
    pos = np.array([[-1, -1, 0], [1, -1, 0], [0, 1, 0]], np.float32).tobytes()
    uv = np.array([[0, 0], [1, 0], [0.5, 1]], np.float32).tobytes()
    uri = "data:application/octet-stream;base64," + base64.b64encode(pos + uv).decode()
    pbr, mat = {"metallicFactor": 1.0, "roughnessFactor": 1.0}, {}
    doc_images, textures = [], []
    for k, (slot, data) in enumerate(images.items()):
        doc_images.append({"uri": "data:image/png;base64," + base64.b64encode(data).decode()})
        textures.append({"source": k})
        (pbr if slot in ("metallicRoughnessTexture", "baseColorTexture") else mat)[slot] = {
            "index": k}
    doc = {"asset": {"version": "2.0"}, "scene": 0, "scenes": [{"nodes": [0]}],
           "nodes": [{"mesh": 0}],
           "meshes": [{"primitives": [{"attributes": {"POSITION": 0, "TEXCOORD_0": 1},
                                       "material": 0}]}],
           "materials": [{"name": "m", "pbrMetallicRoughness": pbr, **mat}],
           "textures": textures, "images": doc_images,
           "buffers": [{"byteLength": len(pos) + len(uv), "uri": uri}],
           "bufferViews": [{"buffer": 0, "byteOffset": 0, "byteLength": len(pos)},
                           {"buffer": 0, "byteOffset": len(pos), "byteLength": len(uv)}],
           "accessors": [{"bufferView": 0, "componentType": 5126, "count": 3, "type": "VEC3",
                          "min": [-1, -1, 0], "max": [1, 1, 0]},
                         {"bufferView": 1, "componentType": 5126, "count": 3, "type": "VEC2"}]}
    return json.dumps(doc).encode()


GLTF_SCENE = {"render": {"width": 32, "height": 32}, "lights": [{"position": [0, 0, 1, 0]}],
              "camera": {"eye": [0, 0, 3], "center": [0, 0, 0]},
              "meshes": [{"file": "m.gltf"}]}


# -- a server subprocess and its resident set ---------------------------------------------------

@contextmanager
def server(tmp_path: Path, **env: object) -> Iterator[tuple[httpx.Client, int]]:
    """``wgpu-shade serve`` with ``WGPU_SHADE_<NAME>`` limits from ``env``; (client, pid)."""
    log_path = tmp_path / "server.log"
    log = log_path.open("w+")
    full = {**os.environ, "WGPU_SHADE_ADAPTER": ADAPTER,
            "PYTHONPATH": os.pathsep.join(filter(None, [str(CODE), os.environ.get("PYTHONPATH")])),
            **{f"WGPU_SHADE_{k.upper()}": str(v) for k, v in env.items()}}
    proc = subprocess.Popen([sys.executable, "-m", "wgpu_shade.cli", "serve", "--port", "0",
                             "--no-access-log"], stdout=log, stderr=log, env=full)
    try:
        deadline = time.monotonic() + 60
        while not (m := re.search(r"running on (http://\S+)", log_path.read_text())):
            assert proc.poll() is None, log_path.read_text()
            assert time.monotonic() < deadline, "server did not start"
            time.sleep(0.05)
        with httpx.Client(base_url=m[1], timeout=120) as c:
            while c.get("/readyz").status_code != 200:
                assert time.monotonic() < deadline, "server never became ready"
                time.sleep(0.05)
            yield c, proc.pid
    finally:
        proc.terminate()
        proc.wait(30)
        log.close()


def rss_mib(pid: int, field: str = "VmRSS") -> float:
    status = Path(f"/proc/{pid}/status").read_text()
    return int(re.search(rf"{field}:\s+(\d+) kB", status)[1]) / 1024


def reset_peak(pid: int) -> float:
    """Resets the process's peak resident set (VmHWM) to its current one; returns that."""
    Path(f"/proc/{pid}/clear_refs").write_text("5")
    return rss_mib(pid)


def upload(c: httpx.Client, scene: dict, files: dict[str, bytes]) -> httpx.Response:
    return c.post("/render", data={"scene": json.dumps(scene)}, headers={"X-Wgpu-Shade": "1"},
                  files=[("files", (name, data)) for name, data in files.items()])


def measured_upload(c: httpx.Client, pid: int, scene: dict, files: dict[str, bytes]):
    """``upload`` with the server's memory watched: (response, seconds, peak and resident MiB
    above the resident set before it, that resident set in MiB)."""
    base = reset_peak(pid)
    t = time.perf_counter()
    r = upload(c, scene, files)
    took = time.perf_counter() - t
    return r, took, rss_mib(pid, "VmHWM") - base, rss_mib(pid) - base, base


def warm(c: httpx.Client) -> None:
    """A small textured render first, so pipelines and allocator pools exist before measuring."""
    r = upload(c, textured_plane("w.png"), {"w.png": png(64, 64, seed=99)})
    assert r.status_code == 200, r.text


def metric(c: httpx.Client, name: str) -> float:
    m = re.search(rf"^{re.escape(name)} (\S+)$", c.get("/metrics").text, re.M)
    assert m, name
    return float(m[1])


# -- item 1: an 8192² PNG as diffuse_texture ------------------------------------------------------

BIG = 8192


@pytest.fixture(scope="module")
def big_png() -> bytes:
    data = png(BIG, BIG)
    assert len(data) < 400_000  # a few hundred KB on the wire (the issue's: 278 KB)
    return data


def test_8192_png_texture_is_refused_before_decoding(tmp_path, big_png):
    """Default limits: a clear 422 naming max_texels, at once, with no decoding (before the
    fix: a 504 after 30 s and a 7.4 GB peak)."""
    with server(tmp_path) as (c, pid):
        warm(c)
        r, took, peak, after, base = measured_upload(c, pid, textured_plane("big.png"),
                                                     {"big.png": big_png})
        print(f"\n8192² texture, default limits: {r.status_code} in {took:.2f} s, "
              f"peak +{peak:.0f} MiB, after +{after:.0f} MiB")
        assert r.status_code == 422, r.text
        body = r.json()
        assert body["error"] == "limit_exceeded" and body["limit"] == "max_texels", body
        assert body["value"] == BIG * BIG and "max_texels" in body["detail"], body
        assert took < 5 and peak < 64, (took, peak)
        assert upload(c, textured_plane("w.png"), {"w.png": png(64, 64)}).status_code == 200


def test_8192_png_texture_renders_in_bounded_memory(tmp_path, big_png):
    """max_texels raised to allow it: it renders, the server's peak resident set grows by less
    than 1 GiB and falls back once the texture is out of the (smaller) caches."""
    with server(tmp_path, max_texels=BIG * BIG, render_timeout_s=120) as (c, pid):
        warm(c)
        r, took, peak, after, base = measured_upload(c, pid, textured_plane("big.png"),
                                                     {"big.png": big_png})
        print(f"\n8192² texture, max_texels {BIG * BIG}: {r.status_code} in {took:.1f} s, "
              f"peak +{peak:.0f} MiB, after +{after:.0f} MiB")
        assert r.status_code == 200, r.text
        assert peak < 1024, peak
        t = time.perf_counter()
        assert upload(c, textured_plane("w.png"), {"w.png": png(64, 64)}).status_code == 200
        took = time.perf_counter() - t
        after_next = rss_mib(pid) - base  # the device frees what a frame used on its next one
        print(f"the next request: {took:.2f} s, RSS after it +{after_next:.0f} MiB")
        assert took < 2
        assert after_next < 128, after_next  # the 341 MiB chain is over each cache's 128 MiB


def test_mip_chain_memory_is_a_few_bands():
    """The chain of a 4096² image, in a subprocess: its peak beyond the image and its 8-bit
    levels is tens of MiB (the whole-level float64 chain: more than 1.5 GiB)."""
    code = ("import resource, numpy as np; from wgpu_shade.assets.textures import mip_chain;"
            "a = np.zeros((4096, 4096, 4), np.uint8); a[::3] = 200; a[..., 3] = 255;"
            "r0 = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss;"
            "lv = mip_chain(a);"
            "print((resource.getrusage(resource.RUSAGE_SELF).ru_maxrss - r0) / 1024,"
            " sum(x.nbytes for x in lv[1:]) / 2**20)")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                         env={**os.environ, "PYTHONPATH": str(CODE)}, timeout=300)
    assert out.returncode == 0, out.stderr
    grown, levels = map(float, out.stdout.split())
    print(f"\nmip chain of 4096²: peak +{grown:.0f} MiB beyond the image ({levels:.0f} MiB of "
          "levels)")
    assert grown < levels + 64, (grown, levels)


# -- item 2: glTF images that are not sampled ----------------------------------------------------

def test_gltf_13000_metallic_roughness_texture_is_refused(tmp_path):
    """A 13000² PNG as metallicRoughnessTexture: refused from its header like the same image
    as baseColorTexture (before the fix: 200 after 21.8 s, a 7.3 GB peak)."""
    doc = gltf({"metallicRoughnessTexture": png(13000, 13000, channels=3)})
    assert len(doc) < 1_000_000
    with server(tmp_path) as (c, pid):
        warm(c)
        r, took, peak, _, _ = measured_upload(c, pid, GLTF_SCENE, {"m.gltf": doc})
        print(f"\n13000² metallicRoughnessTexture: {r.status_code} in {took:.2f} s, "
              f"peak +{peak:.0f} MiB")
        assert r.status_code == 422, r.text
        detail = r.json()["detail"]
        assert "metallicRoughnessTexture" in detail and "13000x13000" in detail, detail
        assert "8192" in detail and "/tmp" not in detail, detail
        assert took < 10 and peak < 128, (took, peak)


def test_gltf_textures_count_against_max_texels(tmp_path):
    """Images inside a mesh file are held to the request's max_texels too: a 4096²
    metallic-roughness texture uses up the default budget, so the 4096² base colour texture
    is refused from its header, naming the limit."""
    doc = gltf({"metallicRoughnessTexture": png(4096, 4096, seed=1, channels=3),
                "baseColorTexture": png(4096, 4096, seed=2)})
    with server(tmp_path) as (c, _):
        r = upload(c, GLTF_SCENE, {"m.gltf": doc})
        assert r.status_code == 422, r.text
        detail = r.json()["detail"]
        assert "max_texels (16777216" in detail and "diffuse_texture" in detail, detail
        assert "/tmp" not in detail and "wgpu-shade-" not in detail, detail


def test_gltf_textures_not_sampled_are_not_decoded(tmp_path):
    """An 8192² normal texture (never sampled) and a 2048² metallic-roughness texture (its
    mean only): the render's peak is about the one decode of the 2048² image, and nothing
    decoded stays behind in the loaded file."""
    mr = png(2048, 2048, seed=3, channels=3)
    doc = gltf({"metallicRoughnessTexture": mr, "normalTexture": png(BIG, BIG, channels=3)})
    with server(tmp_path) as (c, pid):
        warm(c)
        r, _, peak, after, _ = measured_upload(c, pid, GLTF_SCENE, {"m.gltf": doc})
        print(f"\nglTF, 8192² normal + 2048² metallic-roughness: {r.status_code}, "
              f"peak +{peak:.0f} MiB, after +{after:.0f} MiB")
        assert r.status_code == 200, r.text
        assert peak < 96 and after < 32, (peak, after)  # 8192² RGB decoded: 192 MiB


def test_metallic_roughness_mean_is_the_float64_mean(tmp_path):
    """The histogram mean gives the float64 mean of the channel to the last bit."""
    import trimesh
    from PIL import Image as PILImage

    from wgpu_shade.assets.gltf import phong_material

    rng = np.random.default_rng(5)
    px = rng.integers(0, 256, (67, 45, 3), dtype=np.uint8)
    img = PILImage.fromarray(px)
    mat = trimesh.visual.material.PBRMaterial(metallicFactor=0.8, roughnessFactor=0.9,
                                              metallicRoughnessTexture=img)
    got = phong_material(mat, None)
    metallic = 0.8 * float(px.astype(np.float64)[..., 2].mean() / 255.0)
    assert got.specular[:3] == pytest.approx((0.04 * (1 - metallic) + metallic,) * 3, abs=0)


# -- item 3: caches -----------------------------------------------------------------------------

def test_20_distinct_large_textures_stay_within_the_cache_budgets(tmp_path):
    """20 distinct 2048² textures (21 MiB of mip levels each, on the CPU and again on the
    device) through a server whose texture caches have 64 MiB each: the resident set after the
    20th is within those budgets of the one after the first (before: every texture kept, about
    +850 MiB); /metrics shows the caches within their budgets."""
    budget = 64 * MiB
    with server(tmp_path, texture_cache_bytes=budget, gpu_texture_cache_bytes=budget) as (c, pid):
        warm(c)
        sizes = []
        for i in range(20):
            r = upload(c, textured_plane("t.png"), {"t.png": png(2048, 2048, seed=i)})
            assert r.status_code == 200, r.text
            sizes.append(rss_mib(pid))
        grown = sizes[-1] - sizes[0]
        print(f"\n20 distinct 2048² textures: RSS after the 1st {sizes[0]:.0f} MiB, after the "
              f"20th {sizes[-1]:.0f} MiB (+{grown:.0f}); max {max(sizes):.0f}")
        assert grown < 2 * budget / MiB + 48, sizes
        for name in ("textures", "gpu_textures"):
            held = metric(c, f'wgpu_shade_cache_bytes{{cache="{name}"}}')
            assert 0 < held <= budget, (name, held)
            assert metric(c, f'wgpu_shade_cache_budget_bytes{{cache="{name}"}}') == budget
        assert metric(c, 'wgpu_shade_cache_entries{cache="pipelines"}') >= 1


def test_renderer_cache_budgets_and_texel_budget(tmp_path):
    """Renderer(...) budgets: the device caches never hold more than given; max_texels refuses
    a render's textures from their headers, naming the limit."""
    from wgpu_shade.assets import textures

    for i in range(5):
        (tmp_path / f"t{i}.png").write_bytes(png(256, 256, seed=i))
    r = Renderer(adapter=ADAPTER, texture_cache_bytes=400_000, mesh_cache_bytes=10_000_000,
                 max_pipelines=4, max_texels=256 * 256)
    for i in range(3):
        scene = textured_plane(str(tmp_path / f"t{i}.png"), 16)
        r.render(scene)
        stats = r.cache_stats()
        assert stats["gpu_textures"]["bytes"] <= 400_000 and stats["gpu_textures"]["entries"] == 1
        assert stats["pipelines"]["entries"] <= 4
    assert stats["gpu_textures"]["evictions"] == 2
    assert 0 < stats["targets"]["bytes"] <= stats["targets"]["max_bytes"]
    assert textures.CACHE.max_bytes is not None and stats["textures"]["entries"] >= 1
    two = textured_plane(str(tmp_path / "t3.png"), 16)  # two textures not decoded yet
    two["materials"]["u"] = {"diffuse_texture": str(tmp_path / "t4.png")}
    two["meshes"].append({"primitive": "plane", "material": "u"})
    with pytest.raises(SceneError, match=r"max_texels \(65536"):
        r.render(two)


def test_lru_cache_evicts_least_recently_used_and_never_exceeds():
    from wgpu_shade.memory import LruCache

    c = LruCache("x", 100, 3, len)
    for k in "abc":
        c.put(k, b"." * 30)
    c.get("a")
    c.put("d", b"." * 30)  # 120 bytes: b (least recently used) goes
    assert c.get("b") is None and c.get("a") is not None and c.nbytes == 90
    c.put("e", b"." * 200)  # over the whole budget: not kept, and the others stay
    assert c.get("e") is None and c.nbytes == 90 and len(c) == 3
