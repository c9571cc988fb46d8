"""The offscreen rendering service: ``wgpu-shade serve`` (FastAPI + uvicorn; the ``service`` extra).

One device per process: a single worker thread owns the :class:`~wgpu_shade.Renderer` and takes
jobs from a bounded queue.  Request handlers read the body (bounded), run the cheap checks
(sizes, numbers, file names, mesh arrays) on the thread pool, queue the job (503 + Retry-After
when the queue is full), wait for it (504 past the time limit; a client that goes away has its
queued job dropped) and encode the result; the device thread validates each scene against the
schema just before rendering it.  A wgpu error or device loss fails that one request with 500
and the worker makes a new Renderer.  Every limit is a :class:`ServiceConfig` field, set by
``WGPU_SHADE_<FIELD>`` or ``wgpu-shade serve --<field>``.  No request names a path on disk:
uploaded mesh files go into a private temporary directory that becomes the scene's
``base_dir`` and is removed afterwards.

FastAPI and uvicorn are imported only when an app is made, so the rest of the package (and
``wgpu-shade render``) does not need them.  (No ``from __future__ import annotations``: FastAPI
reads the route functions' annotations, which name classes imported inside ``create_app``.)
"""

import argparse
import asyncio
import base64
import binascii
import collections
import concurrent.futures
import contextlib
import gc
import io
import json
import logging
import math
import os
import re
import struct
import tempfile
import threading
import time
import zlib
from collections.abc import Callable, Collection, Mapping
from dataclasses import dataclass, field, fields, replace
from pathlib import Path
from typing import TYPE_CHECKING, Annotated, Any, Literal

import numpy as np

from . import __version__
from .assets import geometry
from .image import Image, srgb_encode
from .scene import MAX_MATERIALS, Mesh, Scene, SceneError

if TYPE_CHECKING:
    from fastapi import FastAPI, Request

    from .api import Renderer

log = logging.getLogger("wgpu_shade.service")
ENV_PREFIX = "WGPU_SHADE_"


@dataclass(frozen=True)
class ServiceConfig:
    """Queue, time limit and request limits; each is ``WGPU_SHADE_<NAME>`` in the environment."""

    queue_size: int = 16  # renders waiting for the device (the one rendering not counted)
    render_timeout_s: float = 30.0  # from the body being read to the image being ready
    max_body_bytes: int = 16 << 20
    max_pixels: int = 2048 * 2048  # render.width * render.height
    max_triangles: int = 1_000_000  # over all meshes
    max_vertices: int = 3_000_000  # inline vertices over all meshes
    max_lights: int = 64
    max_meshes: int = 256
    max_upload_files: int = 8
    max_upload_bytes: int = 16 << 20  # all uploaded files together
    max_abs_number: float = 1e9  # any number in the scene

    def __post_init__(self) -> None:
        for f in fields(self):
            if not getattr(self, f.name) > 0:
                raise ValueError(f"{f.name} must be > 0 (got {getattr(self, f.name)})")

    @classmethod
    def from_env(cls, env: Mapping[str, str] | None = None) -> "ServiceConfig":
        env = os.environ if env is None else env
        kw: dict[str, Any] = {}
        for f in fields(cls):
            raw = env.get(ENV_PREFIX + f.name.upper())
            if raw is not None:
                try:
                    kw[f.name] = type(f.default)(raw)
                except ValueError:
                    raise ValueError(f"{ENV_PREFIX}{f.name.upper()}={raw!r} is not "
                                     f"a valid {type(f.default).__name__}") from None
        return cls(**kw)

    def to_env(self) -> dict[str, str]:
        return {ENV_PREFIX + f.name.upper(): str(getattr(self, f.name)) for f in fields(self)}


# -- errors ---------------------------------------------------------------------------------

class ApiError(Exception):
    """An error reply: ``{"error": kind, "detail": ..., **extra}`` with ``status``."""

    def __init__(self, status: int, error: str, detail: str,
                 headers: dict[str, str] | None = None, **extra: Any) -> None:
        super().__init__(detail)
        self.status, self.error, self.detail = status, error, detail
        self.headers, self.extra = headers or {}, extra

    def body(self) -> dict[str, Any]:
        return {"error": self.error, "detail": self.detail, **self.extra}


def _invalid(detail: str) -> ApiError:
    return ApiError(422, "invalid_scene", detail)


def _limit(name: str, value: float | str, limit: float, what: str,
           status: int = 422) -> ApiError:
    return ApiError(status, "limit_exceeded", f"{what} = {value} exceeds {name} ({limit})",
                    limit=name, max=limit, value=value)


def _json_number(v: float) -> float | str:
    """``v`` as JSON can carry it (no inf, no 4000-digit integers)."""
    try:
        return float(v) if math.isfinite(v) and abs(v) < 1e300 else f"{v:.3g}"
    except OverflowError:
        return f"{float('inf')}"


def _check(cfg: ServiceConfig, name: str, value: float, what: str, status: int = 422) -> None:
    if value > getattr(cfg, name):
        raise _limit(name, value, getattr(cfg, name), what, status)


class RenderFailed(RuntimeError):
    """The device failed during a render (wgpu error, device lost)."""


class DeviceUnavailable(RuntimeError):
    """No Renderer could be made."""


# -- the device worker ------------------------------------------------------------------------

@dataclass(eq=False)
class Job:
    make_scene: Callable[[], Scene]  # validation: runs on the device thread, see RenderWorker
    future: concurrent.futures.Future = field(default_factory=concurrent.futures.Future)
    submitted: float = field(default_factory=time.perf_counter)
    started: float = 0.0
    render_s: float = 0.0
    scene: Scene | None = None


class QueueFull(Exception):
    pass


class RenderWorker:
    """The process's one Renderer, used only from this worker's thread, fed by a bounded queue.

    A job validates its scene here, just before rendering it, rather than on a request thread:
    the schema's validation is GIL-bound, and run beside a render it stalls the render thread
    at its wgpu calls (measured: renders 2.5× slower at 4 concurrent requests on 2 cores).
    Serialised here, a job costs what ``Renderer.render(dict)`` costs in-process, and the
    request threads do only I/O, JSON, base64 and encoding."""

    def __init__(self, factory: Callable[[], "Renderer"], queue_size: int) -> None:
        self._factory = factory
        self._size = queue_size
        self._jobs: collections.deque[Job] = collections.deque()
        self._cv = threading.Condition()
        self._closed = False
        self._thread = threading.Thread(target=self._run, name="wgpu-shade-device", daemon=True)
        self.renderer: Renderer | None = None
        self.error: str | None = None  # why there is no renderer
        self.busy = False
        self.resets = 0
        self.mean_job_s = 0.05  # running mean, for Retry-After

    @property
    def depth(self) -> int:
        return len(self._jobs)

    @property
    def ready(self) -> bool:
        return self.renderer is not None

    def start(self) -> None:
        self._thread.start()

    def stop(self, timeout: float = 10.0) -> None:
        with self._cv:
            self._closed = True
            for job in self._jobs:
                job.future.cancel()
            self._jobs.clear()
            self._cv.notify_all()
        self._thread.join(timeout)

    def submit(self, make_scene: Callable[[], Scene]) -> Job:
        job = Job(make_scene)
        with self._cv:
            if len(self._jobs) >= self._size:
                raise QueueFull
            self._jobs.append(job)
            self._cv.notify()
        return job

    def discard(self, job: Job) -> None:
        """Drop a job that has not started (its future is cancelled, so it would be skipped
        anyway; removing it frees its queue slot now)."""
        if job.future.cancel():
            with self._cv:
                try:
                    self._jobs.remove(job)
                except ValueError:
                    pass

    def _take(self) -> Job | None:
        with self._cv:
            while not self._jobs and not self._closed:
                self._cv.wait()
            return None if self._closed else self._jobs.popleft()

    def _reset(self) -> None:
        old, self.renderer = self.renderer, None
        del old  # drop the failed device before making a new one
        try:
            self.renderer = self._factory()
            self.error = None
        except Exception as e:  # NoAdapterError, or wgpu failing to make a device
            self.error = f"{type(e).__name__}: {e}"
            log.error("no renderer: %s", self.error)

    def _run(self) -> None:
        self._reset()
        # The start-up objects (app, device, pipelines) stay for good: freezing them keeps the
        # full collections that scene validation's many small objects trigger from scanning them
        # (in the benchmark: p99 57 -> 24 ms, throughput +20 %).
        gc.collect()
        gc.freeze()
        while (job := self._take()) is not None:
            if not job.future.set_running_or_notify_cancel():
                continue  # cancelled while queued
            self.busy = True
            job.started = time.perf_counter()
            try:
                job.scene = job.make_scene()
            except Exception as e:  # ApiError: invalid, or over a limit
                job.future.set_exception(e)
                self.busy = False
                continue
            try:
                if self.renderer is None:
                    self._reset()
                if self.renderer is None:
                    raise DeviceUnavailable(self.error)
                t = time.perf_counter()
                img = self.renderer.render(job.scene)
                job.render_s = time.perf_counter() - t
            except (SceneError, DeviceUnavailable) as e:
                job.future.set_exception(e)
            except Exception as e:
                log.exception("render failed; making a new device")
                self.resets += 1
                self._reset()  # before replying: the next request finds the new device
                job.future.set_exception(RenderFailed(f"{type(e).__name__}: {e}"))
            else:
                self.mean_job_s += 0.1 * (time.perf_counter() - job.started - self.mean_job_s)
                job.future.set_result(img)
            finally:
                self.busy = False


# -- metrics (Prometheus text format) -----------------------------------------------------------

BUCKETS = (0.005, 0.01, 0.025, 0.05, 0.1, 0.25, 0.5, 1.0, 2.5, 5.0, 10.0, 30.0)


class Histogram:
    def __init__(self) -> None:
        self.counts = [0] * (len(BUCKETS) + 1)
        self.sum = 0.0

    def observe(self, v: float) -> None:
        self.counts[next((i for i, b in enumerate(BUCKETS) if v <= b), len(BUCKETS))] += 1
        self.sum += v

    def lines(self, name: str) -> list[str]:
        out, acc = [], 0
        for le, c in zip([*map(str, BUCKETS), "+Inf"], self.counts, strict=True):
            acc += c
            out.append(f'{name}_bucket{{le="{le}"}} {acc}')
        return [*out, f"{name}_sum {self.sum:.6f}", f"{name}_count {acc}"]


FAILURE_KINDS = ("invalid_request", "invalid_scene", "limit_exceeded", "overloaded", "timeout",
                 "cancelled", "render_failed", "unavailable", "internal_error")


class Metrics:
    """Updated on the event loop only."""

    def __init__(self) -> None:
        self.renders = 0
        self.failures = dict.fromkeys(FAILURE_KINDS, 0)
        self.latency = Histogram()  # a /render request, body read to reply ready
        self.render = Histogram()  # the device's part

    def text(self, worker: RenderWorker) -> str:
        p = "wgpu_shade"
        lines = [
            f"# HELP {p}_renders_total Renders that returned an image.",
            f"# TYPE {p}_renders_total counter", f"{p}_renders_total {self.renders}",
            f"# HELP {p}_failures_total Failed /render requests by kind.",
            f"# TYPE {p}_failures_total counter",
            *(f'{p}_failures_total{{kind="{k}"}} {v}' for k, v in self.failures.items()),
            f"# HELP {p}_queue_depth Renders waiting for the device.",
            f"# TYPE {p}_queue_depth gauge", f"{p}_queue_depth {worker.depth}",
            f"# HELP {p}_renders_in_progress Renders on the device now (0 or 1).",
            f"# TYPE {p}_renders_in_progress gauge", f"{p}_renders_in_progress {int(worker.busy)}",
            f"# HELP {p}_device_ready Whether the device is ready.",
            f"# TYPE {p}_device_ready gauge", f"{p}_device_ready {int(worker.ready)}",
            f"# HELP {p}_device_resets_total Devices recreated after a render failed.",
            f"# TYPE {p}_device_resets_total counter", f"{p}_device_resets_total {worker.resets}",
            f"# HELP {p}_request_seconds /render latency of successful renders.",
            f"# TYPE {p}_request_seconds histogram", *self.latency.lines(f"{p}_request_seconds"),
            f"# HELP {p}_render_seconds Device time of successful renders.",
            f"# TYPE {p}_render_seconds histogram", *self.render.lines(f"{p}_render_seconds"),
        ]
        return "\n".join(lines) + "\n"


# -- request parsing and scene preparation ---------------------------------------------------

Format = Literal["png", "png16", "hdr", "depth"]
FORMAT_DOC = ("png: 8-bit RGBA; png16: 16-bit RGBA from the float colour; hdr: float32 RGBA "
              ".npy, linear, unclamped; depth: float32 .npy, window depth in [0, 1]")
MEDIA = {"png": "image/png", "png16": "image/png", "hdr": "application/x-npy",
         "depth": "application/x-npy"}
MESH_SUFFIXES = (".obj", ".glb", ".gltf", ".ply", ".stl")
IMAGE_SUFFIXES = (".png", ".jpg", ".jpeg")  # textures (MTL map_Kd / map_d, Material fields)
IES_SUFFIXES = (".ies",)  # intensity diagrams (lights[].distribution.ies)
UPLOAD_SUFFIXES = (*MESH_SUFFIXES, ".mtl", ".bin", *IMAGE_SUFFIXES, *IES_SUFFIXES)  # .bin: glTF
_NAME = re.compile(r"[A-Za-z0-9][A-Za-z0-9._-]{0,127}")
# inline mesh arrays: (numpy kind, allowed row widths, base64 dtype)
_ARRAYS = {"vertices": ("f", (3,), "<f4"), "normals": ("f", (3,), "<f4"), "uvs": ("f", (2,), "<f4"),
           "colors": ("f", (3, 4), "<f4"), "faces": ("i", (3,), "<u4")}
_BIG_LISTS = {"lights": "max_lights", "meshes": "max_meshes"}
_MAX_ITEMS = 64  # any other list or object (the schema needs 4×4 at most)


def _plain_name(name: object) -> bool:
    return isinstance(name, str) and _NAME.fullmatch(name) is not None and ".." not in name


def parse_json(body: bytes) -> Any:
    def no_constant(c: str) -> None:
        raise ValueError(f"{c} is not valid JSON")

    try:
        return json.loads(body, parse_constant=no_constant)
    except RecursionError:
        raise ApiError(400, "invalid_request", "body is not valid JSON: nested too deep") \
            from None
    except ValueError as e:  # JSONDecodeError, bad UTF-8, NaN/Infinity, over-long integers
        raise ApiError(400, "invalid_request", f"body is not valid JSON: {e}") from None


def _array(value: Any, path: str, name: str, cfg: ServiceConfig) -> np.ndarray | list:
    """An inline mesh array (JSON rows or base64) as a checked numpy array, so that broken data
    is rejected here with one message instead of one pydantic error per element."""
    kind, widths, dtype = _ARRAYS[name]
    if path.endswith("_b64"):
        if not isinstance(value, str):
            raise _invalid(f"{path}: must be a base64 string")
        try:
            raw = base64.b64decode(value, validate=True)
        except (binascii.Error, ValueError):
            raise _invalid(f"{path}: not valid base64") from None
        width = widths[-1]
        if len(raw) % (4 * width):
            raise _invalid(f"{path}: {len(raw)} bytes is not a whole number of {width}-component "
                           f"little-endian {dtype[1:]} rows")
        arr = np.frombuffer(raw, dtype).reshape(-1, width)
    else:
        if not isinstance(value, list) or not value:
            return value  # the schema reports wrong types and empty lists
        try:
            arr = np.asarray(value)
        except (ValueError, OverflowError):
            arr = np.empty(0, object)  # ragged
        if arr.dtype.kind == "f" and kind == "i" and np.all(np.isfinite(arr)) \
                and np.array_equal(arr, np.floor(arr)):
            arr = arr.astype(np.int64)  # 2.0 is an index, as pydantic would take it
    allowed = "iu" if kind == "i" else "iuf"
    if arr.ndim != 2 or arr.shape[1] not in widths or arr.dtype.kind not in allowed:
        what = "integer" if kind == "i" else "number"
        rows = " or ".join(f"{w} {what}s" for w in widths)
        raise _invalid(f"{path}: must be a list of rows of {rows}")
    if kind == "f":
        bad = ~np.isfinite(arr).all(1)
        if bad.any():
            i = int(np.argmax(bad))
            raise _invalid(f"{path}[{i}] = {arr[i].tolist()}: must be finite (no NaN or inf)")
    if arr.size and np.abs(arr).max() > cfg.max_abs_number:
        i = int(np.argmax((np.abs(arr) > cfg.max_abs_number).any(1)))
        raise _limit("max_abs_number", float(np.abs(arr[i]).max()), cfg.max_abs_number,
                     f"|{path}[{i}]|")
    return arr.astype(np.int64 if kind == "i" else np.float64)


def _prepare_mesh(m: dict, i: int, uploads: Collection[str], cfg: ServiceConfig,
                  ) -> tuple[int, int]:
    """Checks a raw mesh in place; returns its (inline vertices, inline faces)."""
    if "file" in m:
        name, path = m["file"], f"meshes.{i}.file"
        if not _plain_name(name):
            raise _invalid(f"{path}: {name!r} must be the plain name of an uploaded file "
                           "(no directories, '..' or absolute paths)")
        if name not in uploads:
            have = ", ".join(sorted(uploads)) or "none: send multipart/form-data to upload"
            raise _invalid(f"{path}: {name!r} is not an uploaded file (uploaded: {have})")
        if not name.lower().endswith(MESH_SUFFIXES):
            raise _invalid(f"{path}: {name!r} is not a mesh file ({', '.join(MESH_SUFFIXES)})")
    for name in _ARRAYS:
        key = name if name in m else f"{name}_b64"
        if name in m and key + "_b64" in m:
            raise _invalid(f"meshes.{i}: give {name} or {name}_b64, not both")
        if key in m:
            value = m.pop(key)
            width = _ARRAYS[name][1][-1] if key.endswith("_b64") else 1
            n = len(value) * 3 // 4 // (4 * width) if isinstance(value, str) \
                else len(value) if isinstance(value, list) else 0
            cap = "max_triangles" if name == "faces" else "max_vertices"
            _check(cfg, cap, n, f"len(meshes.{i}.{key})")  # before decoding it
            m[name] = _array(value, f"meshes.{i}.{key}", name, cfg)
    count = lambda k: len(m[k]) if isinstance(m.get(k), np.ndarray) else 0  # noqa: E731
    return count("vertices"), count("faces")


def _check_textures(data: dict, uploads: Collection[str]) -> None:
    """A material's texture fields name uploaded image files, never server paths."""
    found = []
    if isinstance(data.get("materials"), dict):
        found += [(f"materials.{k}", m) for k, m in data["materials"].items()]
    for i, m in enumerate(data.get("meshes") or []):
        if isinstance(m, dict):
            found += [(f"meshes.{i}.{k}", m[k]) for k in ("material", "back_material") if k in m]
    for path, mat in found:
        for key in ("diffuse_texture", "alpha_texture"):
            name = mat.get(key) if isinstance(mat, dict) else None
            if name is None:
                continue
            if not _plain_name(name) or name not in uploads:
                have = ", ".join(sorted(uploads)) or "none: send multipart/form-data to upload"
                raise _invalid(f"{path}.{key}: {name!r} must be the plain name of an uploaded "
                               f"file (uploaded: {have})")
            if not name.lower().endswith(IMAGE_SUFFIXES):
                raise _invalid(f"{path}.{key}: {name!r} is not an image file "
                               f"({', '.join(IMAGE_SUFFIXES)})")


def _check_distributions(data: dict, uploads: Collection[str]) -> None:
    """A light's IES file names an uploaded .ies file, never a server path."""
    for i, light in enumerate(data.get("lights") or []):
        dist = light.get("distribution") if isinstance(light, dict) else None
        name = dist.get("ies") if isinstance(dist, dict) else None
        if name is None:
            continue
        path = f"lights.{i}.distribution.ies"
        if not _plain_name(name) or name not in uploads:
            have = ", ".join(sorted(uploads)) or "none: send multipart/form-data to upload"
            raise _invalid(f"{path}: {name!r} must be the plain name of an uploaded file "
                           f"(uploaded: {have})")
        if not name.lower().endswith(IES_SUFFIXES):
            raise _invalid(f"{path}: {name!r} is not an IES file (.ies)")


def _check_tree(data: dict, cfg: ServiceConfig) -> None:
    """Sizes of lists and objects, and magnitudes of numbers, before the schema sees them
    (iterative: no recursion limit)."""
    stack: list[tuple[Any, str]] = [(data, "")]
    while stack:
        v, path = stack.pop()
        if isinstance(v, bool) or v is None or isinstance(v, (str, np.ndarray)):
            continue
        if isinstance(v, (int, float)):
            if abs(v) > cfg.max_abs_number:
                raise _limit("max_abs_number", _json_number(abs(v)), cfg.max_abs_number,
                             f"|{path}|")
            continue
        items = v.items() if isinstance(v, dict) else enumerate(v)
        if path in _BIG_LISTS:
            _check(cfg, _BIG_LISTS[path], len(v), f"len({path})")
        elif len(v) > (MAX_MATERIALS - 1 if path == "materials" else _MAX_ITEMS):
            raise _invalid(f"{path or '<scene>'}: {len(v)} items is more than this field takes")
        stack.extend((x, f"{path}.{k}" if path else str(k)) for k, x in items)


def _triangles(m: Mesh, base_dir: str | None, i: int) -> int:
    if m.faces is not None:
        return len(m.faces)
    s = m.subdivisions
    if m.primitive == "sphere":  # icosphere: 20 · 4^s
        return 20 * 4 ** (3 if s is None else s)
    if m.primitive == "plane":
        return 2 * 4 ** (0 if s is None else s)
    if m.primitive == "cube":
        return 12
    return geometry.build(m, base_dir, f"meshes.{i}").n_triangles  # torus, files


def precheck(data: Any, fmt: str, cfg: ServiceConfig, uploads: Collection[str] = ()) -> dict:
    """The cheap checks of a parsed JSON body, before it is queued: sizes, numbers, file names,
    inline (and base64) mesh arrays, which become numpy arrays.  Sets render.hdr / render.depth
    as ``fmt`` needs.  Raises ApiError."""
    if not isinstance(data, dict):
        raise _invalid("a scene must be a JSON object")
    if "base_dir" in data:
        raise _invalid("base_dir: not accepted by the service (upload mesh files instead)")
    meshes = data.get("meshes")
    n_vert = n_face = 0
    if isinstance(meshes, list):
        _check(cfg, "max_meshes", len(meshes), "len(meshes)")
        for i, m in enumerate(meshes):
            if isinstance(m, dict):
                v, f = _prepare_mesh(m, i, uploads, cfg)
                n_vert, n_face = n_vert + v, n_face + f
                _check(cfg, "max_vertices", n_vert, "inline vertices")
                _check(cfg, "max_triangles", n_face, "inline triangles")
    _check_textures(data, uploads)
    _check_distributions(data, uploads)
    _check_tree(data, cfg)
    render = data.get("render", {})
    if isinstance(render, dict):
        w, h = render.get("width", 1), render.get("height", 1)
        if isinstance(w, int) and isinstance(h, int):
            _check(cfg, "max_pixels", w * h, "render.width * render.height")
        if fmt in ("png16", "hdr", "depth"):
            data["render"] = {**render, "depth" if fmt == "depth" else "hdr": True}
    return data


def validate(data: dict, cfg: ServiceConfig, base_dir: str | None = None) -> Scene:
    """The schema's validation of a prechecked body, and the limits that need it (pixels with
    defaults, triangles of primitives and files).  Raises ApiError."""
    try:
        scene = Scene.parse(data, base_dir=base_dir)
    except RecursionError:
        raise _invalid("scene nested too deeply") from None
    except SceneError as e:
        raise _invalid(_short(str(e))) from None
    r = scene.render
    _check(cfg, "max_pixels", r.width * r.height, "render.width * render.height")
    tris = 0
    for i, m in enumerate(scene.meshes):
        try:
            tris += _triangles(m, base_dir, i)
        except SceneError as e:
            raise _invalid(_short(str(e))) from None
        _check(cfg, "max_triangles", tris, "triangles")
    return scene


def _short(msg: str, limit: int = 4000) -> str:
    return msg if len(msg) <= limit else msg[:limit] + f"... ({len(msg) - limit} more characters)"


# -- encoding ---------------------------------------------------------------------------------

def png(rgba: np.ndarray) -> bytes:
    """An RGBA PNG of (H, W, 4) uint8 (8-bit) or uint16 (16-bit) samples: zlib level 1 on rows
    with PNG's "sub" filter, about twice as fast as Pillow's encoder at a similar size."""
    h, w, _ = rgba.shape
    bits = 8 * rgba.dtype.itemsize
    data = np.ascontiguousarray(rgba, f">u{rgba.dtype.itemsize}").view(np.uint8).reshape(h, -1)
    bpp = 4 * rgba.dtype.itemsize
    rows = np.empty((h, 1 + data.shape[1]), np.uint8)
    rows[:, 0] = 1  # sub: each byte minus the same byte of the pixel to its left, modulo 256
    rows[:, 1:1 + bpp] = data[:, :bpp]
    np.subtract(data[:, bpp:], data[:, :-bpp], out=rows[:, 1 + bpp:])

    def chunk(kind: bytes, body: bytes) -> bytes:
        return struct.pack(">I", len(body)) + kind + body + struct.pack(
            ">I", zlib.crc32(kind + body))

    return (b"\x89PNG\r\n\x1a\n" + chunk(b"IHDR", struct.pack(">IIBBBBB", w, h, bits, 6, 0, 0, 0))
            + chunk(b"IDAT", zlib.compress(rows.tobytes(), 1)) + chunk(b"IEND", b""))


def to_16bit(rgba: np.ndarray, output: str) -> np.ndarray:
    """Linear float colour -> uint16, sRGB-encoded (not alpha) for output 'srgb'."""
    c = np.clip(np.asarray(rgba, np.float64), 0.0, 1.0)
    if output == "srgb":
        c[..., :3] = srgb_encode(c[..., :3])
    return np.floor(c * 65535 + 0.5).astype(np.uint16)


def encode(img: Image, fmt: str, output: str) -> bytes:
    if fmt in ("png", "png16"):
        return png(img.color if fmt == "png" else to_16bit(img.hdr, output))
    buf = io.BytesIO()
    np.save(buf, img.hdr if fmt == "hdr" else img.depth, allow_pickle=False)
    return buf.getvalue()


# -- the app ------------------------------------------------------------------------------------

def _default_factory() -> "Renderer":
    from .api import Renderer

    return Renderer()


async def _read_body(request: "Request", limit: int) -> bytes:
    declared = request.headers.get("content-length", "")
    if declared.isdigit() and int(declared) > limit:
        raise _limit("max_body_bytes", int(declared), limit, "Content-Length", 413)
    chunks, size = [], 0
    async for chunk in request.stream():
        size += len(chunk)
        if size > limit:
            raise _limit("max_body_bytes", size, limit, "body bytes", 413)
        chunks.append(chunk)
    return b"".join(chunks)


async def _read_multipart(request: "Request", body: bytes, cfg: ServiceConfig,
                          ) -> tuple[bytes, dict[str, bytes]]:
    """(scene JSON, {file name: bytes}) from a multipart/form-data body."""
    from starlette.datastructures import UploadFile
    from starlette.formparsers import MultiPartException, MultiPartParser

    async def stream():
        yield body

    try:
        form = await MultiPartParser(request.headers, stream(), max_files=cfg.max_upload_files + 1,
                                     max_fields=16, max_part_size=cfg.max_body_bytes).parse()
    except MultiPartException as e:
        if e.message.startswith("Too many files"):
            raise _limit("max_upload_files", f"more than {cfg.max_upload_files + 1}",
                         cfg.max_upload_files, "uploaded files", 413) from None
        raise ApiError(400, "invalid_request", f"bad multipart body: {e.message}") from None
    try:
        scene = form.get("scene")
        if scene is None:
            raise ApiError(422, "invalid_request", "multipart body needs a 'scene' field (JSON)")
        text = await scene.read() if isinstance(scene, UploadFile) else scene.encode()
        uploads = [(k, v) for k, v in form.multi_items() if k != "scene"]
        _check(cfg, "max_upload_files", len(uploads), "uploaded files", 413)
        files: dict[str, bytes] = {}
        for key, up in uploads:
            if not isinstance(up, UploadFile):
                raise ApiError(422, "invalid_request", f"form field {key!r}: expected a file")
            name = up.filename
            if not _plain_name(name) or not name.lower().endswith(UPLOAD_SUFFIXES):
                raise ApiError(422, "invalid_request",
                               f"uploaded file name {name!r}: must be a plain name ([A-Za-z0-9._-],"
                               f" no '..') ending in {', '.join(UPLOAD_SUFFIXES)}")
            if name in files:
                raise ApiError(422, "invalid_request", f"file {name!r} uploaded twice")
            files[name] = await up.read()
            _check(cfg, "max_upload_bytes", sum(map(len, files.values())), "uploaded bytes", 413)
    finally:
        await form.close()
    return text, files


def _write_uploads(directory: str, files: dict[str, bytes]) -> None:
    for name, data in files.items():
        with open(Path(directory) / name, "xb") as f:
            f.write(data)


def _prepare(text: bytes, fmt: str, cfg: ServiceConfig, files: dict[str, bytes] | None,
             stack: contextlib.ExitStack) -> Callable[[], Scene]:
    """Parses and prechecks the scene JSON and writes the uploads (if any) into a private
    temporary directory that ``stack`` removes; returns the job's validation, against it."""
    data = precheck(parse_json(text), fmt, cfg, files or ())
    if files is None:
        return lambda: validate(data, cfg)
    tmp = stack.enter_context(tempfile.TemporaryDirectory(prefix="wgpu-shade-"))
    _write_uploads(tmp, files)
    return lambda: validate(data, cfg, tmp)


async def _wait(request: "Request", worker: RenderWorker, job: Job, deadline: float) -> Image:
    """The job's image; 504 past the deadline; a client gone away drops the queued job."""
    fut = asyncio.wrap_future(job.future)
    try:
        while True:
            remaining = deadline - time.perf_counter()
            if remaining <= 0:
                raise ApiError(504, "timeout", "the render did not finish within "
                               "render_timeout_s", limit="render_timeout_s")
            done, _ = await asyncio.wait({fut}, timeout=min(0.05, remaining))
            if done:
                try:
                    return fut.result()
                except ApiError:
                    raise
                except SceneError as e:
                    raise _invalid(_short(str(e))) from None
                except RenderFailed as e:
                    raise ApiError(500, "render_failed", f"the device failed: {e}; it has "
                                   "been recreated, the request can be retried") from None
                except DeviceUnavailable as e:
                    raise ApiError(503, "unavailable", f"no device: {e}",
                                   {"Retry-After": "5"}) from None
            if await request.is_disconnected():
                raise ApiError(499, "cancelled", "the client went away")
    finally:
        if not fut.done():
            worker.discard(job)
            fut.cancel()


def create_app(config: ServiceConfig | None = None,
               renderer_factory: Callable[[], "Renderer"] | None = None) -> "FastAPI":
    """The service as an ASGI app; ``uvicorn --factory wgpu_shade.service:create_app`` makes one
    per worker process from the environment.  ``renderer_factory`` is called on the device
    thread (tests pass one that fails on purpose)."""
    import trimesh
    from fastapi import FastAPI, Query, Request
    from fastapi.openapi.utils import get_openapi
    from fastapi.responses import JSONResponse, PlainTextResponse, Response
    from starlette.concurrency import run_in_threadpool

    if int(trimesh.__version__.split(".")[0]) < 5:  # 4.x resolves references anywhere on disk
        raise RuntimeError("the service needs trimesh >= 5, which keeps the files a mesh file "
                           "refers to (MTL, textures, glTF buffers) inside the upload directory")
    cfg = config or ServiceConfig.from_env()
    worker = RenderWorker(renderer_factory or _default_factory, cfg.queue_size)
    metrics = Metrics()

    @contextlib.asynccontextmanager
    async def lifespan(app: FastAPI):
        worker.start()
        yield
        await run_in_threadpool(worker.stop)

    app = FastAPI(title="wgpu-shade", version=__version__, lifespan=lifespan,
                  description="Offscreen WGSL rendering of wgpu-shade scenes.")
    app.state.worker, app.state.metrics, app.state.config = worker, metrics, cfg

    @app.exception_handler(ApiError)
    async def api_error(request: Request, e: ApiError) -> JSONResponse:
        return JSONResponse(e.body(), e.status, e.headers)

    errors = {s: {"description": d, "content": {"application/json": {}}} for s, d in (
        (400, "malformed body"), (413, "body or uploads over a limit"),
        (422, "invalid scene, or over a limit"), (500, "the device failed (it is recreated)"),
        (503, "queue full (Retry-After) or no device"), (504, "render_timeout_s passed"))}
    multipart = {"type": "object", "required": ["scene"], "properties": {
        "scene": {"type": "string", "description": "the scene JSON; meshes name uploads by "
                                                   "{\"file\": \"name.obj\"}"},
        "files": {"type": "array", "items": {"type": "string", "format": "binary"},
                  "description": "mesh files (OBJ + MTL, GLB, PLY, STL) and textures "
                                 "(PNG, JPEG), any field name"}}}

    @app.post("/render", response_class=Response, responses={
        200: {"description": "the image", "content": dict.fromkeys(MEDIA.values(), {})},
        **errors}, openapi_extra={"requestBody": {"required": True, "content": {
            "application/json": {"schema": {"$ref": "#/components/schemas/Scene"}},
            "multipart/form-data": {"schema": multipart}}}})
    async def render(request: Request,
                     format: Annotated[Format, Query(description=FORMAT_DOC)] = "png") -> Response:
        """Render a scene (JSON, or multipart/form-data with uploaded mesh files)."""
        t0 = time.perf_counter()
        try:
            body = await _read_body(request, cfg.max_body_bytes)
            ctype = request.headers.get("content-type", "")
            with contextlib.ExitStack() as stack:
                if ctype.startswith("multipart/form-data"):
                    text, files = await _read_multipart(request, body, cfg)
                else:
                    text, files = body, None
                make_scene = await run_in_threadpool(_prepare, text, format, cfg, files, stack)
                try:
                    job = worker.submit(make_scene)
                except QueueFull:
                    wait = math.ceil((worker.depth + 1) * worker.mean_job_s)
                    raise ApiError(503, "overloaded", f"the render queue is full "
                                   f"(queue_size {cfg.queue_size})", {"Retry-After":
                                   str(max(1, wait))}, limit="queue_size") from None
                img = await _wait(request, worker, job, t0 + cfg.render_timeout_s)
            content = await run_in_threadpool(encode, img, format, job.scene.output)
        except ApiError as e:
            metrics.failures[e.error] += 1
            raise
        except Exception as e:  # a bug: still a JSON reply, and counted
            log.exception("internal error")
            metrics.failures["internal_error"] += 1
            raise ApiError(500, "internal_error", f"{type(e).__name__}: {e}") from None
        metrics.renders += 1
        metrics.latency.observe(time.perf_counter() - t0)
        metrics.render.observe(job.render_s)
        return Response(content, media_type=MEDIA[format], headers={
            "X-Render-Time-Ms": f"{1e3 * job.render_s:.3f}",
            "X-Queue-Time-Ms": f"{1e3 * (job.started - job.submitted):.3f}",
            "X-Shader-Variant": str(img.info.get("variant", "")),
            "X-Triangles": str(img.info.get("triangles", "")),
            "X-Image-Size": f"{img.width}x{img.height}"})

    @app.get("/healthz")
    async def healthz() -> dict:
        """The process is alive."""
        return {"status": "ok"}

    @app.get("/readyz", responses={503: {"description": "no device yet (or it failed)"}})
    async def readyz() -> JSONResponse:
        """The device is ready to render."""
        renderer = worker.renderer
        if renderer is None:
            return JSONResponse({"ready": False, "error": worker.error}, 503)
        return JSONResponse({"ready": True, "adapter": renderer.info.get("device"),
                             "queue_depth": worker.depth})

    @app.get("/metrics", response_class=PlainTextResponse)
    async def prometheus() -> PlainTextResponse:
        """Prometheus text format: renders, failures by kind, queue depth, latency."""
        return PlainTextResponse(metrics.text(worker),
                                 media_type="text/plain; version=0.0.4; charset=utf-8")

    def openapi() -> dict:
        if app.openapi_schema is None:
            schema = get_openapi(title=app.title, version=app.version,
                                 description=app.description, routes=app.routes)
            scene = Scene.model_json_schema(ref_template="#/components/schemas/{model}")
            defs = scene.pop("$defs", {})
            defs["Mesh"]["properties"].update({
                f"{k}_b64": {"type": "string", "format": "byte",
                             "description": f"{k}: base64 of little-endian {dtype[1:]} rows, "
                                            f"{widths[-1]} a row"}
                for k, (_, widths, dtype) in _ARRAYS.items()})
            schema.setdefault("components", {}).setdefault("schemas", {}).update(
                defs, Scene=scene)
            app.openapi_schema = schema
        return app.openapi_schema

    app.openapi = openapi  # type: ignore[method-assign]
    return app


# -- command line -----------------------------------------------------------------------------

def add_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument("--host", default="127.0.0.1")
    p.add_argument("--port", type=int, default=8000)
    p.add_argument("--workers", type=int, default=1,
                   help="worker processes, each with its own device (default 1)")
    p.add_argument("--log-level", default="info")
    p.add_argument("--no-access-log", dest="access_log", action="store_false",
                   help="do not log each request")
    for f in fields(ServiceConfig):
        p.add_argument("--" + f.name.replace("_", "-"), type=type(f.default), metavar="N",
                       help=f"default {f.default} (env {ENV_PREFIX}{f.name.upper()})")


def serve(host: str = "127.0.0.1", port: int = 8000, workers: int = 1,
          config: ServiceConfig | None = None, log_level: str = "info",
          access_log: bool = True) -> None:
    import uvicorn

    config = config or ServiceConfig.from_env()
    kw = {"host": host, "port": port, "log_level": log_level, "access_log": access_log}
    if workers == 1:
        uvicorn.run(create_app(config), **kw)
    else:  # each worker process builds its app (and device) from the environment
        os.environ.update(config.to_env())
        uvicorn.run(f"{__name__}:create_app", factory=True, workers=workers, **kw)


def main(args: argparse.Namespace) -> int:
    given = {f.name: getattr(args, f.name) for f in fields(ServiceConfig)
             if getattr(args, f.name) is not None}
    config = replace(ServiceConfig.from_env(), **given)
    serve(args.host, args.port, args.workers, config, args.log_level, args.access_log)
    return 0
