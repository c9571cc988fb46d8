"""Reading a /render request: the body (bounded), multipart uploads (bounded, plain names),
and the prechecked scene with its uploads in a private temporary directory."""

from __future__ import annotations

import asyncio
import contextlib
import math
import tempfile
import time
from collections.abc import Callable
from pathlib import Path
from typing import TYPE_CHECKING

from .config import ServiceConfig
from .errors import ApiError, check_limit, over_limit
from .prechecks import UPLOAD_SUFFIXES, parse_json, plain_name, precheck, validate

if TYPE_CHECKING:
    from starlette.datastructures import FormData
    from starlette.requests import Request

    from ..scene import Scene


async def read_body(request: Request, limit: int, timeout_s: float = math.inf) -> bytes:
    """The body, at most ``limit`` bytes, all of it within ``timeout_s`` (a 408 past it: a
    client that drips its upload does not hold a connection for long)."""
    declared = request.headers.get("content-length", "")
    if declared.isdigit() and int(declared) > limit:
        raise over_limit("max_body_bytes", int(declared), limit, "Content-Length", 413)
    chunks, size = [], 0
    deadline = time.monotonic() + timeout_s
    stream = request.stream().__aiter__()
    while True:
        try:
            chunk = await asyncio.wait_for(stream.__anext__(), deadline - time.monotonic())
        except StopAsyncIteration:
            break
        except TimeoutError:
            raise ApiError(408, "invalid_request", f"the request body did not arrive within "
                           f"body_timeout_s ({timeout_s:g} s)", limit="body_timeout_s") from None
        size += len(chunk)
        if size > limit:
            raise over_limit("max_body_bytes", size, limit, "body bytes", 413)
        chunks.append(chunk)
    return b"".join(chunks)


async def _parse_form(request: Request, body: bytes, cfg: ServiceConfig) -> FormData:
    from starlette.formparsers import MultiPartException, MultiPartParser

    async def stream():
        yield body

    try:
        return await MultiPartParser(request.headers, stream(),
                                     max_files=cfg.max_upload_files + 1, max_fields=16,
                                     max_part_size=cfg.max_body_bytes).parse()
    except MultiPartException as e:
        if e.message.startswith("Too many files"):
            raise over_limit("max_upload_files", f"more than {cfg.max_upload_files + 1}",
                             cfg.max_upload_files, "uploaded files", 413) from None
        raise ApiError(400, "invalid_request", f"bad multipart body: {e.message}") from None


async def _read_uploads(form: FormData, cfg: ServiceConfig) -> dict[str, bytes]:
    """{file name: bytes} of every form field but ``scene``."""
    from starlette.datastructures import UploadFile

    uploads = [(k, v) for k, v in form.multi_items() if k != "scene"]
    check_limit(cfg, "max_upload_files", len(uploads), "uploaded files", 413)
    files: dict[str, bytes] = {}
    for key, up in uploads:
        if not isinstance(up, UploadFile):
            raise ApiError(422, "invalid_request", f"form field {key!r}: expected a file")
        name = up.filename
        if not plain_name(name) or not name.lower().endswith(UPLOAD_SUFFIXES):
            raise ApiError(422, "invalid_request",
                           f"uploaded file name {name!r}: must be a plain name ([A-Za-z0-9._-],"
                           f" no '..') ending in {', '.join(UPLOAD_SUFFIXES)}")
        if name in files:
            raise ApiError(422, "invalid_request", f"file {name!r} uploaded twice")
        files[name] = await up.read()
        check_limit(cfg, "max_upload_bytes", sum(map(len, files.values())), "uploaded bytes",
                    413)
    return files


async def read_multipart(request: Request, body: bytes, cfg: ServiceConfig,
                         ) -> tuple[bytes, dict[str, bytes]]:
    """(scene JSON, {file name: bytes}) from a multipart/form-data body."""
    from starlette.datastructures import UploadFile

    form = await _parse_form(request, body, cfg)
    try:
        scene = form.get("scene")
        if scene is None:
            raise ApiError(422, "invalid_request", "multipart body needs a 'scene' field (JSON)")
        text = await scene.read() if isinstance(scene, UploadFile) else scene.encode()
        files = await _read_uploads(form, cfg)
    finally:
        await form.close()
    return text, files


def _write_uploads(directory: str, files: dict[str, bytes]) -> None:
    for name, data in files.items():
        with open(Path(directory) / name, "xb") as f:
            f.write(data)


def stage_scene(text: bytes, fmt: str, cfg: ServiceConfig, files: dict[str, bytes] | None,
                stack: contextlib.ExitStack) -> Callable[[], Scene]:
    """Parses and prechecks the scene JSON and writes the uploads (if any) into a private
    temporary directory that ``stack`` removes; returns the job's validation, against it."""
    data = precheck(parse_json(text), fmt, cfg, files or ())
    if files is None:
        return lambda: validate(data, cfg)
    tmp = stack.enter_context(tempfile.TemporaryDirectory(prefix="wgpu-shade-"))
    _write_uploads(tmp, files)
    return lambda: validate(data, cfg, tmp)
