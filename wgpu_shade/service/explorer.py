"""The explorer: ``GET /`` serves one offline page (``static/explorer.html``: its script and
style inline, nothing from a CDN) that edits a scene and re-renders it through ``POST /render``.
``GET /figures`` lists the gallery's figures as scenes the service takes (file names made plain,
the files served by ``GET /figures/files/{name}`` for the page to upload), with the schema's
defaults for the controls.  ``POST /reference`` renders a scene on the device and with the
float64 reference and answers the difference image with max and RMSE (8-bit LSB): the same body
and limits as /render, plus ``reference_max_pixels``, ``reference_max_triangles`` and
``reference_timeout_s``, and one
reference at a time (the reference is numpy on the CPU, orders of magnitude slower).
(No ``from __future__ import annotations``: FastAPI reads the route functions' annotations.)"""

import asyncio
import base64
import concurrent.futures
import contextlib
import functools
import json
import threading
import time
from pathlib import Path
from typing import Any

import numpy as np
from fastapi import FastAPI, Request
from fastapi.responses import FileResponse, HTMLResponse, JSONResponse
from starlette.concurrency import run_in_threadpool

from ..api import Image, render_reference
from ..encode import encode
from ..gallery import GALLERY_DIR, error_lsb
from ..scene import Fog, Light, LightModel, Material, RenderSettings
from .errors import ApiError, check_limit
from .intake import read_body, read_multipart, stage_scene
from .routes import ERRORS, MULTIPART, _state, _submit, _wait

PAGE = Path(__file__).resolve().parent / "static" / "explorer.html"
DIFF_MAX_GAIN = 64  # the difference image is scaled so its max is white, by at most this


class ReferenceSlot:
    """One reference render at a time, on its own thread (a timed-out one runs to its end there,
    holding the slot, while /render goes on)."""

    def __init__(self) -> None:
        self.lock = threading.Lock()
        self.pool = concurrent.futures.ThreadPoolExecutor(1, thread_name_prefix="reference")


# -- the page and the figures -----------------------------------------------------------------

async def page() -> HTMLResponse:
    """The explorer (one HTML page, working offline)."""
    return HTMLResponse(PAGE.read_text(encoding="utf-8"))


def _plain(scene: dict, files: set[str]) -> dict:
    """The scene with its file fields (mesh files, textures) as plain names, collected in
    ``files``: the page uploads them beside the scene."""
    def name(path: str) -> str:
        files.add(Path(path).name)
        return Path(path).name

    for mesh in scene.get("meshes", []):
        if "file" in mesh:
            mesh["file"] = name(mesh["file"])
    for mat in scene.get("materials", {}).values():
        for key in ("diffuse_texture", "alpha_texture"):
            if mat.get(key):
                mat[key] = name(mat[key])
    return scene


def _sidecars(names: set[str], directory: Path) -> set[str]:
    """The MTL files an OBJ names (``mtllib``), which travel with it."""
    out = set(names)
    for n in names:
        if n.lower().endswith(".obj"):
            for line in (directory / n).read_text(errors="replace").splitlines():
                if line.startswith("mtllib "):
                    out.add(Path(line.split(None, 1)[1].strip()).name)
    return out


def _figure(group: dict, entry: dict, files_dir: Path) -> dict:
    data = json.loads((GALLERY_DIR / entry["file"]).read_text())
    if "render" in entry:
        data["render"] = {**data.get("render", {}), **entry["render"]}
    names: set[str] = set()
    scene = _plain(data, names)
    return {"id": entry.get("name", Path(entry["file"]).stem), "group": group["id"],
            "title": group["title"], "caption": group["caption"], "label": entry["label"],
            "scene": scene, "files": sorted(_sidecars(names, files_dir))}


@functools.lru_cache(maxsize=1)
def figures_doc() -> dict[str, Any]:
    """The gallery's figures and the schema's defaults (what a field left out means)."""
    manifest = json.loads((GALLERY_DIR / "gallery.json").read_text())
    files_dir = (GALLERY_DIR / ".." / "meshes").resolve()
    figs = [_figure(g, e, files_dir) for g in manifest["groups"] for e in g.get("scenes", [])]
    dump = lambda m: m.model_dump(mode="json")  # noqa: E731
    return {"title": manifest["title"], "figures": figs,
            "defaults": {"material": dump(Material()), "light": dump(Light()),
                         "render": dump(RenderSettings()), "fog": dump(Fog()),
                         "light_model": dump(LightModel())}}


def _files() -> dict[str, Path]:
    files_dir = (GALLERY_DIR / ".." / "meshes").resolve()
    names = {n for f in figures_doc()["figures"] for n in f["files"]}
    return {n: files_dir / n for n in names if (files_dir / n).is_file()}


async def figures() -> JSONResponse:
    """The gallery's figures: each one's scene (file names plain), the files it uploads, its
    group's title and caption (the lecture's formula), and the schema's defaults."""
    return JSONResponse(figures_doc())


async def figure_file(name: str) -> FileResponse:
    """A file a figure names (a mesh, its MTL, a texture); nothing else on disk."""
    path = _files().get(name)
    if path is None:
        raise ApiError(404, "not_found", f"{name!r} is not a file of the gallery's figures")
    return FileResponse(path)


# -- /reference ---------------------------------------------------------------------------------

def _png_b64(rgba: np.ndarray) -> str:
    data = encode(Image(color=np.ascontiguousarray(rgba, np.uint8)), "png", "srgb", 1)
    return "data:image/png;base64," + base64.b64encode(data).decode()


def difference(gpu: np.ndarray, ref: np.ndarray) -> dict[str, Any]:
    """Max, RMSE (RGB, 8-bit LSB), the share of pixels off by more than 2 LSB, and the
    difference image |gpu − ref|, scaled by ``gain`` so that its max is white."""
    mx, rmse, over = error_lsb(gpu, ref)
    d = np.abs(gpu[..., :3].astype(np.int16) - ref[..., :3].astype(np.int16))
    gain = int(min(DIFF_MAX_GAIN, max(1, 255 // max(mx, 1))))
    rgba = np.concatenate([np.clip(d * gain, 0, 255), np.full(d.shape[:2] + (1,), 255)], -1)
    return {"max_lsb": mx, "rmse_lsb": round(rmse, 4), "over_2lsb": round(over, 6),
            "gain": gain, "difference": _png_b64(rgba.astype(np.uint8))}


def _limited(make_scene, cfg):
    """The job's validation, then the reference's pixel budget (before the device renders)."""
    def make():
        scene = make_scene()
        r = scene.render
        check_limit(cfg, "reference_max_pixels", r.width * r.height,
                    "render.width * render.height")
        return scene
    return make


def _run_reference(scene, stack: contextlib.ExitStack, slot: ReferenceSlot) -> Image:
    try:
        return render_reference(scene)
    finally:  # the uploads and the slot are the reference thread's until it ends
        stack.close()
        slot.lock.release()


async def _gpu_and_reference(request: Request, slot: ReferenceSlot, t0: float) -> dict:
    s = _state(request)
    cfg = s.config
    body = await read_body(request, cfg.max_body_bytes, cfg.body_timeout_s)
    with contextlib.ExitStack() as stack:
        if request.headers.get("content-type", "").startswith("multipart/form-data"):
            text, files = await read_multipart(request, body, cfg)
        else:
            text, files = body, None
        make_scene = await run_in_threadpool(stage_scene, text, "png", cfg, files, stack)
        job = _submit(s, _limited(make_scene, cfg), t0 + cfg.render_timeout_s)
        img = await _wait(request, s.worker, job, t0 + cfg.render_timeout_s)
        check_limit(cfg, "reference_max_triangles", int(img.info.get("triangles", 0)),
                    "triangles")
        if not slot.lock.acquire(blocking=False):
            raise ApiError(503, "overloaded", "a reference render is running (one at a time)",
                           {"Retry-After": "2"})
        t1 = time.perf_counter()
        fut = slot.pool.submit(_run_reference, job.scene, stack.pop_all(), slot)
    remaining = max(0.0, t0 + cfg.reference_timeout_s - time.perf_counter())
    try:
        # shielded: a timeout must not cancel a job still queued, or the slot stays taken
        ref = await asyncio.wait_for(asyncio.shield(asyncio.wrap_future(fut)), remaining)
    except asyncio.TimeoutError:
        raise ApiError(504, "timeout", "the reference did not finish within "
                       "reference_timeout_s", limit="reference_timeout_s") from None
    out = await run_in_threadpool(difference, img.color, ref.color)
    out.update(render_ms=round(1e3 * job.render_s, 3),
               reference_ms=round(1e3 * (time.perf_counter() - t1), 3),
               width=img.width, height=img.height)
    return out


async def reference(request: Request) -> JSONResponse:
    """The scene (the /render body: JSON, or multipart with its files) rendered on the device
    and by the float64 reference: ``{max_lsb, rmse_lsb, over_2lsb, gain, difference (a PNG data
    URL of |gpu − ref| × gain), render_ms, reference_ms, width, height}``."""
    slot: ReferenceSlot = request.app.state.reference_slot
    return JSONResponse(await _gpu_and_reference(request, slot, time.perf_counter()))


REFERENCE_DOC = {
    "responses": {200: {"description": "max, RMSE and the difference image (JSON)"}, **ERRORS},
    "openapi_extra": {"requestBody": {"required": True, "content": {
        "application/json": {"schema": {"$ref": "#/components/schemas/Scene"}},
        "multipart/form-data": {"schema": MULTIPART}}}}}


def add_explorer(app: FastAPI) -> None:
    """The page at /, the figures and their files, and /reference."""
    app.state.reference_slot = ReferenceSlot()
    app.add_api_route("/", page, methods=["GET"], response_class=HTMLResponse,
                      include_in_schema=False)
    app.add_api_route("/figures", figures, methods=["GET"])
    app.add_api_route("/figures/files/{name}", figure_file, methods=["GET"],
                      include_in_schema=False)
    app.add_api_route("/reference", reference, methods=["POST"], **REFERENCE_DOC)
