"""``wgpu-shade serve``: its arguments, and uvicorn with one app (one worker) or one app per
worker process, whose metrics then meet in a shared directory (see :mod:`.metrics`)."""

from __future__ import annotations

import argparse
import os
import shutil
import tempfile
from dataclasses import fields, replace

from .config import ENV_PREFIX, MULTIPROC_ENV, ServiceConfig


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


def _serve_workers(workers: int, config: ServiceConfig, kw: dict) -> None:
    """Each worker process builds its app (and device) from the environment; their metrics go
    to a fresh directory, made before the workers start and removed when they have ended."""
    import uvicorn

    metrics_dir = tempfile.mkdtemp(prefix="wgpu-shade-metrics-")
    saved = os.environ.get(MULTIPROC_ENV)
    os.environ.update(config.to_env())
    os.environ[MULTIPROC_ENV] = metrics_dir
    try:
        uvicorn.run("wgpu_shade.service:create_app", factory=True, workers=workers, **kw)
    finally:
        shutil.rmtree(metrics_dir, ignore_errors=True)
        if saved is None:
            os.environ.pop(MULTIPROC_ENV, None)
        else:
            os.environ[MULTIPROC_ENV] = saved


def serve(host: str = "127.0.0.1", port: int = 8000, workers: int = 1,
          config: ServiceConfig | None = None, log_level: str = "info",
          access_log: bool = True) -> None:
    import uvicorn

    from .app import create_app

    config = config or ServiceConfig.from_env()
    kw = {"host": host, "port": port, "log_level": log_level, "access_log": access_log}
    if workers == 1:
        uvicorn.run(create_app(config), **kw)
    else:
        _serve_workers(workers, config, kw)


def main(args: argparse.Namespace) -> int:
    given = {f.name: getattr(args, f.name) for f in fields(ServiceConfig)
             if getattr(args, f.name) is not None}
    config = replace(ServiceConfig.from_env(), **given)
    serve(args.host, args.port, args.workers, config, args.log_level, args.access_log)
    return 0
