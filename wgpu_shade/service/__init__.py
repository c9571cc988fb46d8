"""The offscreen rendering service: ``wgpu-shade serve`` (FastAPI + uvicorn; the ``service`` extra).

One device per process: a single worker thread owns the :class:`~wgpu_shade.Renderer` and takes
jobs from a bounded queue (``worker``).  Request handlers (``routes``) read the body (bounded),
run the cheap checks (sizes, numbers, file names, mesh arrays; ``intake`` and ``prechecks``) on
the thread pool, queue the job (503 + Retry-After when the queue is full), wait for it (504 past
the time limit; a client that goes away has its queued job dropped, one that goes away during
its upload is counted ``cancelled`` too; a render already on the device then stops at its
next chunk of about ``render_chunk_s``, so the device is free again by then) and encode the
result with
:mod:`wgpu_shade.encode`; the device thread validates each scene against the schema just before
rendering it.  A wgpu error or device loss fails that one request with 500 and the worker makes
a new Renderer.  Every limit is a :class:`ServiceConfig` field (``config``), set by
``WGPU_SHADE_<FIELD>`` or ``wgpu-shade serve --<field>`` (``server``).  No request names a path
on disk: uploaded mesh files go into a private temporary directory that becomes the scene's
``base_dir`` and is removed afterwards.  ``/metrics`` is ``prometheus_client``'s (``metrics``);
with ``--workers N`` every worker process writes to one shared directory, so any worker's
scrape reports all of them.  Error replies are ``{"error": kind, "detail": ...}`` (``errors``),
FastAPI's and Starlette's own (a bad query value, 404, 405) included; ``/openapi.json`` states
what the service takes (``routes.service_schemas``: no ``base_dir``, no file names in a JSON
body, the configured limits).  Bound to a non-loopback address, ``serve`` requires a bearer
token on every path but ``/healthz``, ``/readyz`` and ``/`` (``auth``: ``--token``,
``WGPU_SHADE_TOKEN``, or a random one it prints; ``--no-auth`` to serve openly).

``/`` is the explorer (``explorer``): one offline page that edits a gallery figure or an
uploaded scene and re-renders it through /render, with ``/figures`` and ``/reference`` (the
float64 reference's difference image, under its own budgets).

FastAPI, uvicorn and prometheus_client are imported only when an app is made (``app``), so the
rest of the package (and ``wgpu-shade render``) does not need them.  The front end uses only
the public modules: ``wgpu_shade.api``, ``.scene``, ``.image`` and ``.encode``.
"""

from .app import create_app
from .config import ENV_PREFIX, ServiceConfig
from .server import add_arguments, main, serve

__all__ = ["ENV_PREFIX", "ServiceConfig", "add_arguments", "create_app", "main", "serve"]
