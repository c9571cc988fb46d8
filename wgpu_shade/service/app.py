"""The ASGI app: a device worker, its metrics and the routes, started and stopped with the
app's lifespan, behind the bearer-token check when the app has a token (``auth``)."""

from __future__ import annotations

import asyncio
import contextlib
import logging
import os
from collections.abc import Callable
from typing import TYPE_CHECKING, Any

from .auth import HOSTS_ENV, TOKEN_ENV
from .config import ServiceConfig

log = logging.getLogger("wgpu_shade.service")

if TYPE_CHECKING:
    from fastapi import FastAPI

    from ..api import Renderer


def _default_factory(cfg: ServiceConfig) -> Callable[[], Renderer]:
    def make() -> Renderer:
        from ..api import Renderer, configure_caches

        configure_caches(**cfg.asset_caches())
        return Renderer(**cfg.renderer_args())

    return make


def _check_trimesh() -> None:
    import trimesh

    if int(trimesh.__version__.split(".")[0]) < 5:  # 4.x resolves references anywhere on disk
        raise RuntimeError("the service needs trimesh >= 5, which keeps the files a mesh file "
                           "refers to (MTL, textures, glTF buffers) inside the upload directory")


_FROM_ENV = object()


HEARTBEAT_S = 5.0  # Ray Serve: a replica's registry to the hub at least this often


async def _heartbeat(metrics) -> None:
    while True:
        await asyncio.sleep(HEARTBEAT_S)
        try:
            await metrics.publish()
        except Exception:  # noqa: BLE001 - the hub gone (the app shutting down): keep serving
            log.warning("metrics hub unreachable", exc_info=True)


def _publish_before_replies(app: FastAPI, metrics) -> None:
    """Each reply's counts go to the hub first, then the reply (a hub lost: it goes anyway)."""
    @app.middleware("http")
    async def publish(request, call_next):
        response = await call_next(request)
        if request.url.path != "/metrics":
            try:
                await metrics.publish()
            except Exception:  # noqa: BLE001 - the hub lost: the reply still goes out
                log.warning("metrics hub unreachable", exc_info=True)
        return response


def create_app(config: ServiceConfig | None = None,
               renderer_factory: Callable[[], Renderer] | None = None,
               token: str | None = _FROM_ENV,  # type: ignore[assignment]
               allowed_hosts: tuple[str, ...] | None = _FROM_ENV,  # type: ignore[assignment]
               metrics_hub: Any = None) -> FastAPI:
    """The service as an ASGI app; ``uvicorn --factory wgpu_shade.service:create_app`` makes one
    per worker process from the environment.  ``renderer_factory`` is called on the device
    thread (tests pass one that fails on purpose).  With a ``token`` (by default
    ``WGPU_SHADE_TOKEN``; empty: none) every path but the probes needs ``Authorization: Bearer
    <token>``.  The app does not know the address it is served on: ``wgpu-shade serve`` decides
    the token from it (:func:`.auth.required_token`).  Without a token the app refuses what a
    page of another site could send (:func:`.auth.refusal`), and, with ``allowed_hosts`` (by
    default ``WGPU_SHADE_ALLOWED_HOSTS``, comma-separated; serve sets the loopback names when
    it binds to loopback), a Host header not among them (DNS rebinding).  ``metrics_hub``
    (Ray Serve: ray_serve.HubClient) adds every replica's metrics up: each reply's counts go to
    it before the reply does, and a heartbeat keeps this replica's gauges live."""
    from fastapi import FastAPI
    from starlette.concurrency import run_in_threadpool

    from ..api import version
    from .auth import BearerAuth, SameOrigin
    from .explorer import add_explorer
    from .metrics import Metrics
    from .routes import State, add_routes
    from .worker import RenderWorker

    _check_trimesh()
    cfg = config or ServiceConfig.from_env()
    if token is _FROM_ENV:
        token = os.environ.get(TOKEN_ENV)
    token = token or None
    if allowed_hosts is _FROM_ENV:
        names = os.environ.get(HOSTS_ENV, "")
        allowed_hosts = tuple(n.strip().lower() for n in names.split(",") if n.strip()) or None
    metrics = Metrics()
    metrics.hub = metrics_hub
    worker = RenderWorker(renderer_factory or _default_factory(cfg), cfg.queue_size, metrics,
                          cfg.render_chunk_s)
    metrics.watch_caches(lambda: worker.renderer)

    @contextlib.asynccontextmanager
    async def lifespan(app: FastAPI):
        worker.start()
        beat = None if metrics_hub is None else asyncio.create_task(_heartbeat(metrics))
        try:
            yield
        finally:
            if beat is not None:
                beat.cancel()
            await run_in_threadpool(worker.stop)
            metrics.close()

    app = FastAPI(title="wgpu-shade", version=version(), lifespan=lifespan,
                  description="Offscreen WGSL rendering of wgpu-shade scenes.")
    app.state.service = State(cfg, worker, metrics)
    app.state.worker, app.state.metrics, app.state.config = worker, metrics, cfg
    app.state.token = token
    add_routes(app)
    add_explorer(app)  # the page at /, /figures, /reference
    if metrics_hub is not None:
        _publish_before_replies(app, metrics)

    if token is not None:
        def refused(path: str) -> None:
            if path == "/render":
                metrics.failed("unauthorized")

        app.add_middleware(BearerAuth, token=token, on_refused=refused)
    else:  # a token is a header no other site's page can send: only an open server needs this
        app.add_middleware(SameOrigin, allowed_hosts=allowed_hosts)
    return app
