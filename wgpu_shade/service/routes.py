"""The HTTP routes: /render, /healthz, /readyz, /metrics, every error reply as ``{"error",
"detail"}`` (FastAPI's and Starlette's own too), and the OpenAPI document: what the service
takes, which is the Scene schema less what a JSON body cannot name (``base_dir``, files), with
the base64 mesh fields and the configured limits.  Each route reads the app's :class:`State`.
/render's ``format`` choices are :data:`wgpu_shade.encode.FORMATS`' served ones when the app is
made (:func:`render_route`).  (No ``from __future__ import annotations``: FastAPI reads the
route functions' annotations.)"""

import asyncio
import contextlib
import logging
import math
import time
from collections.abc import Awaitable, Callable
from dataclasses import dataclass, fields
from http import HTTPStatus
from typing import Annotated, Any, Literal

from fastapi import FastAPI, Query, Request
from fastapi.exceptions import RequestValidationError
from fastapi.openapi.utils import get_openapi
from fastapi.responses import JSONResponse, PlainTextResponse, Response
from starlette.concurrency import run_in_threadpool
from starlette.exceptions import HTTPException
from starlette.requests import ClientDisconnect

from ..api import Image, RenderTimeout
from ..encode import FORMATS, encode, served
from ..scene import Scene, SceneError
from .auth import OPEN_PATHS
from .config import ServiceConfig
from .errors import ApiError, invalid, short
from .intake import read_body, read_multipart, stage_scene
from .metrics import MEDIA_TYPE, Metrics
from .prechecks import ARRAYS
from .worker import DeviceUnavailable, Job, QueueFull, RenderFailed, RenderWorker

log = logging.getLogger("wgpu_shade.service")

PNG_LEVEL = 1  # zlib level of PNG replies: the encoding is on the request's clock


@dataclass
class State:
    """What the routes share: ``app.state.service``."""

    config: ServiceConfig
    worker: RenderWorker
    metrics: Metrics


def _state(request: Request) -> State:
    return _state_of(request.app)


def _state_of(app: FastAPI) -> State:
    return app.state.service


# -- /render ----------------------------------------------------------------------------------

def _reraise(e: BaseException) -> None:
    """A job's exception as the reply it means."""
    if isinstance(e, SceneError):
        raise invalid(short(str(e))) from None
    if isinstance(e, RenderFailed):
        raise ApiError(500, "render_failed", f"the device failed: {e}; it has been recreated, "
                       "the request can be retried") from None
    if isinstance(e, RenderTimeout):  # the worker stopped it at the deadline
        raise ApiError(504, "timeout", "the render did not finish within render_timeout_s",
                       limit="render_timeout_s") from None
    if isinstance(e, DeviceUnavailable):
        raise ApiError(503, "unavailable", f"no device: {e}", {"Retry-After": "5"}) from None
    raise e


async def _wait(request: Request, worker: RenderWorker, job: Job, deadline: float) -> Image:
    """The job's image; 504 past the deadline; a client gone away drops the queued job.  Either
    way a job that is rendering stops at its next chunk (``RenderWorker.discard``)."""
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
                except Exception as e:
                    _reraise(e)
            if await request.is_disconnected():
                raise ApiError(499, "cancelled", "the client went away")
    finally:
        if not fut.done():
            worker.discard(job)
            fut.cancel()


def _submit(s: State, make_scene, deadline: float) -> Job:
    try:
        return s.worker.submit(make_scene, deadline)
    except QueueFull:
        wait = math.ceil((s.worker.depth + 1) * s.worker.mean_job_s)
        raise ApiError(503, "overloaded", f"the render queue is full (queue_size "
                       f"{s.config.queue_size})", {"Retry-After": str(max(1, wait))},
                       limit="queue_size") from None


async def _render(request: Request, s: State, fmt: str, t0: float) -> tuple[Image, Job, bytes]:
    """Read, precheck, queue, wait, encode: the image, its job and its bytes."""
    body = await read_body(request, s.config.max_body_bytes, s.config.body_timeout_s)
    with contextlib.ExitStack() as stack:
        if request.headers.get("content-type", "").startswith("multipart/form-data"):
            text, files = await read_multipart(request, body, s.config)
        else:
            text, files = body, None
        make_scene = await run_in_threadpool(stage_scene, text, fmt, s.config, files, stack)
        job = _submit(s, make_scene, t0 + s.config.render_timeout_s)
        img = await _wait(request, s.worker, job, t0 + s.config.render_timeout_s)
    content = await run_in_threadpool(encode, img, fmt, job.scene.output, PNG_LEVEL)
    return img, job, content


def render_route(names: tuple[str, ...]) -> Callable[..., Awaitable[Response]]:
    """/render with ``format`` one of ``names`` (a Literal: FastAPI checks it, the OpenAPI
    document lists it with each format's doc), replying in each one's media type."""
    media = {name: FORMATS[name].media_type for name in names}
    doc = "; ".join(f"{name}: {FORMATS[name].doc}" for name in names)
    Format = Literal[names]  # a Literal of a tuple: Literal[name0, name1, ...]

    async def render(request: Request,
                     format: Annotated[Format, Query(description=doc)] = "png") -> Response:
        """Render a scene (JSON, or multipart/form-data with uploaded mesh files)."""
        return await _reply(request, format, media[format])

    return render


async def _reply(request: Request, format: str, media_type: str) -> Response:
    s, t0 = _state(request), time.perf_counter()
    try:
        img, job, content = await _render(request, s, format, t0)
    except ApiError as e:
        s.metrics.failed(e.error)
        raise
    except ClientDisconnect:  # gone during the upload: nobody to answer, nothing went wrong
        s.metrics.failed("cancelled")
        raise ApiError(499, "cancelled", "the client went away during the upload") from None
    except Exception as e:  # a bug: still a JSON reply, and counted
        log.exception("internal error")
        s.metrics.failed("internal_error")
        raise ApiError(500, "internal_error", f"{type(e).__name__}: {e}") from None
    s.metrics.rendered(time.perf_counter() - t0, job.render_s)
    return Response(content, media_type=media_type, headers={
        "X-Render-Time-Ms": f"{1e3 * job.render_s:.3f}",
        "X-Queue-Time-Ms": f"{1e3 * (job.started - job.submitted):.3f}",
        "X-Shader-Variant": str(img.info.get("variant", "")),
        "X-Triangles": str(img.info.get("triangles", "")),
        "X-Image-Size": f"{img.width}x{img.height}"})


ERROR_REF = {"$ref": "#/components/schemas/Error"}
ERROR_SCHEMA = {
    "type": "object", "required": ["error", "detail"], "title": "Error",
    "description": "Every error reply.  With a limit exceeded: its name, maximum and the value.",
    "properties": {
        "error": {"type": "string", "description": "the kind: invalid_request, invalid_scene, "
                  "limit_exceeded, overloaded, timeout, render_failed, unavailable, "
                  "unauthorized, internal_error, or the HTTP status (not_found, ...)"},
        "detail": {"type": "string", "description": "what was wrong, naming the field"},
        "limit": {"type": "string", "description": "the limit exceeded (a ServiceConfig field)"},
        "max": {"type": "number"}, "value": {"type": ["number", "string"]}}}
ERRORS = {s: {"description": d, "content": {"application/json": {"schema": ERROR_REF}}}
          for s, d in (
    (400, "malformed body"), (408, "the body did not arrive within body_timeout_s"),
    (413, "body or uploads over a limit"),
    (415, "not application/json, and no X-Wgpu-Shade: 1 header (a server without a token)"),
    (421, "a Host header not the server's (loopback, without a token)"),
    (422, "invalid scene, or over a limit"), (500, "the device failed (it is recreated)"),
    (503, "queue full (Retry-After) or no device"), (504, "render_timeout_s passed"))}
MULTIPART = {"type": "object", "required": ["scene"], "properties": {
    "scene": {"type": "string", "description": "the scene JSON: the JSON body's Scene, where "
              "meshes[].file, a material's diffuse_texture / alpha_texture and "
              "lights[].distribution.ies may also name uploaded files, by their plain names"},
    "files": {"type": "array", "items": {"type": "string", "format": "binary"},
              "description": "mesh files (OBJ + MTL, GLB, PLY, STL) and textures "
                             "(PNG, JPEG), any field name"}}}
_HEADER = lambda d: {"description": d, "schema": {"type": "string"}}  # noqa: E731
ERRORS[503]["headers"] = {"Retry-After": _HEADER("seconds to wait (queue full, no device)")}


def render_doc(names: tuple[str, ...]) -> dict[str, Any]:
    """/render's OpenAPI replies (the media types of ``names``) and request bodies."""
    media = dict.fromkeys((FORMATS[name].media_type for name in names), {})
    return {
        "responses": {200: {"description": "the image", "content": media, "headers": {
                                "X-Render-Time-Ms": _HEADER("device time of the render"),
                                "X-Queue-Time-Ms": _HEADER("time waiting for the device"),
                                "X-Shader-Variant": _HEADER("the shader variant (Image.info)"),
                                "X-Triangles": _HEADER("triangles drawn"),
                                "X-Image-Size": _HEADER("WIDTHxHEIGHT")}},
                      **ERRORS},
        "openapi_extra": {"requestBody": {"required": True, "content": {
            "application/json": {"schema": {"$ref": "#/components/schemas/Scene"}},
            "multipart/form-data": {"schema": MULTIPART}}}}}


# -- the other endpoints ------------------------------------------------------------------------

async def healthz() -> dict:
    """The process is alive."""
    return {"status": "ok"}


async def readyz(request: Request) -> JSONResponse:
    """The device is ready to render."""
    worker = _state(request).worker
    renderer = worker.renderer
    if renderer is None:
        return JSONResponse({"ready": False, "error": worker.error}, 503)
    return JSONResponse({"ready": True, "adapter": renderer.info.get("device"),
                         "queue_depth": worker.depth})


async def prometheus(request: Request) -> PlainTextResponse:
    """Prometheus text format: renders, failures by kind, queue depth, latency (under Ray
    Serve: every replica's, added up)."""
    text = await run_in_threadpool(_state(request).metrics.text)
    return PlainTextResponse(text, media_type=MEDIA_TYPE)


async def api_error(request: Request, e: ApiError) -> JSONResponse:
    return JSONResponse(e.body(), e.status, e.headers)


async def invalid_parameters(request: Request, e: RequestValidationError) -> JSONResponse:
    """FastAPI's own 422 (a query value: ``?format=tiff``) as ``{"error", "detail"}``."""
    parts = []
    for err in e.errors():
        where, *names = [str(x) for x in err.get("loc", ())] or ["request"]
        value = short(repr(err.get("input")), 200)
        parts.append(f"{where} parameter {'.'.join(names)} = {value}: {err.get('msg')}")
    if request.url.path == "/render":
        _state(request).metrics.failed("invalid_request")
    return JSONResponse({"error": "invalid_request", "detail": "; ".join(parts)}, 422)


async def http_error(request: Request, e: HTTPException) -> JSONResponse:
    """Starlette's own errors (404, 405) as ``{"error", "detail"}``."""
    try:
        kind = HTTPStatus(e.status_code).phrase.lower().replace(" ", "_").replace("-", "_")
    except ValueError:
        kind = "http_error"
    return JSONResponse({"error": kind, "detail": str(e.detail)}, e.status_code, e.headers)


def _number_bounds(node: Any, bound: float) -> None:
    """Every number in the document within ±``bound`` (max_abs_number), in place."""
    if isinstance(node, dict):
        if node.get("type") in ("number", "integer"):
            b = bound if node["type"] == "number" else math.floor(bound)
            node["maximum"] = min(node.get("maximum", b), b)
            node["minimum"] = max(node.get("minimum", -b), -b)
        for v in node.values():
            _number_bounds(v, bound)
    elif isinstance(node, list):
        for v in node:
            _number_bounds(v, bound)


def service_schemas(cfg: ServiceConfig) -> dict[str, Any]:
    """The Scene schema as the service takes it in a JSON body, and the schemas it refers to:
    no ``base_dir`` and no files (a JSON body uploads none: ``meshes[].file``, textures and IES
    files are for multipart bodies), base64 mesh arrays, and the limits a schema can state
    (lights, meshes, mesh rows, image sides, every number); the rest is in /render's
    description."""
    scene = Scene.model_json_schema(ref_template="#/components/schemas/{model}")
    defs = scene.pop("$defs", {})
    props = scene["properties"]
    del props["base_dir"]
    props["lights"]["maxItems"] = min(props["lights"].get("maxItems", cfg.max_lights),
                                      cfg.max_lights)
    props["meshes"]["maxItems"] = cfg.max_meshes
    mesh = defs["Mesh"]["properties"]
    mesh.pop("file", None)
    mesh.update({f"{k}_b64": {"type": "string", "format": "byte",
                              "description": f"{k}: base64 of little-endian {dtype[1:]} rows, "
                                             f"{widths[-1]} a row"}
                 for k, (_, widths, dtype) in ARRAYS.items()})
    defs["Mesh"]["allOf"] = [{"not": {"required": [k, f"{k}_b64"]}} for k in ARRAYS]  # one of
    for k in ARRAYS:  # rows of one mesh (all meshes together: the same limits, in the text)
        cap = cfg.max_triangles if k == "faces" else cfg.max_vertices
        for alt in mesh[k].get("anyOf", [mesh[k]]):
            if alt.get("type") == "array":
                alt["maxItems"] = min(alt.get("maxItems", cap), cap)
    no_file = {"type": "null", "default": None}
    for key in ("diffuse_texture", "alpha_texture"):
        defs["Material"]["properties"][key] = dict(no_file)
    defs["Distribution"]["properties"]["ies"] = dict(no_file)
    for side in ("width", "height"):
        field = defs["RenderSettings"]["properties"][side]
        field["maximum"] = min(field.get("maximum", cfg.max_pixels), cfg.max_pixels)
    _number_bounds(defs, cfg.max_abs_number)
    _number_bounds(scene, cfg.max_abs_number)
    return {**defs, "Scene": scene, "Error": ERROR_SCHEMA}


def _limits_doc(cfg: ServiceConfig) -> str:
    limits = "; ".join(f"{f.name} = {getattr(cfg, f.name)}" for f in fields(cfg))
    return ("Render a scene: a JSON body (the Scene schema) or multipart/form-data with the "
            "scene and the files it names.  The service's limits (413 or 422 naming the "
            f"limit; render.width * render.height <= max_pixels): {limits}.")


def _secure(schema: dict[str, Any]) -> None:
    """Every path but the probes needs the bearer token (the app has one)."""
    schema["components"]["securitySchemes"] = {"bearer": {"type": "http", "scheme": "bearer"}}
    for path, ops in schema["paths"].items():
        if path in OPEN_PATHS:
            continue
        for op in ops.values():
            op["security"] = [{"bearer": []}]
            op["responses"]["401"] = {"description": "no bearer token, or the wrong one",
                                      "content": {"application/json": {"schema": ERROR_REF}}}


def openapi(app: FastAPI) -> dict[str, Any]:
    """FastAPI's document, with what the service takes as the JSON body (:func:`service_schemas`),
    its limits in /render's description, and the bearer token where the app has one."""
    if app.openapi_schema is None:
        cfg = _state_of(app).config
        schema = get_openapi(title=app.title, version=app.version,
                             description=app.description, routes=app.routes)
        schemas = schema.setdefault("components", {}).setdefault("schemas", {})
        for unused in ("HTTPValidationError", "ValidationError"):  # replied as Error
            schemas.pop(unused, None)
        schemas.update(service_schemas(cfg))
        schema["paths"]["/render"]["post"]["description"] = _limits_doc(cfg)
        if getattr(app.state, "token", None):
            _secure(schema)
        app.openapi_schema = schema
    return app.openapi_schema


def add_routes(app: FastAPI) -> None:
    app.add_exception_handler(ApiError, api_error)
    app.add_exception_handler(RequestValidationError, invalid_parameters)
    app.add_exception_handler(HTTPException, http_error)
    names = served()  # the formats registered now, when the app is made
    app.add_api_route("/render", render_route(names), methods=["POST"], response_class=Response,
                      **render_doc(names))
    app.add_api_route("/healthz", healthz, methods=["GET"])
    app.add_api_route("/readyz", readyz, methods=["GET"],
                      responses={503: {"description": "no device yet (or it failed)"}})
    app.add_api_route("/metrics", prometheus, methods=["GET"], response_class=PlainTextResponse)
    app.openapi = lambda: openapi(app)  # type: ignore[method-assign]
