"""``wgpu-shade serve``: its arguments, and uvicorn with one app (one worker) or one app per
worker process, whose metrics then meet in a shared directory (see :mod:`.metrics`).  The bound
address decides who may render (:mod:`.auth`): loopback is open, any other address needs a
token (``--token``, ``WGPU_SHADE_TOKEN``, or one made and printed here) unless ``--no-auth``."""

from __future__ import annotations

import argparse
import logging
import os
import shutil
import sys
import tempfile
from collections.abc import Callable
from dataclasses import fields, replace
from typing import TYPE_CHECKING, Any

from .auth import HOSTS_ENV, LOOPBACK_HOSTS, TOKEN_ENV, is_loopback, required_token
from .config import ENV_PREFIX, MULTIPROC_ENV, ServiceConfig

if TYPE_CHECKING:
    from ..api import Renderer

log = logging.getLogger("wgpu_shade.service")


def add_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument("--host", default="127.0.0.1")
    p.add_argument("--port", type=int, default=8000)
    p.add_argument("--workers", type=int, default=1,
                   help="worker processes, each with its own device (default 1)")
    p.add_argument("--log-level", default="info")
    p.add_argument("--no-access-log", dest="access_log", action="store_false",
                   help="do not log each request")
    auth = p.add_mutually_exclusive_group()
    auth.add_argument("--token", help=f"require 'Authorization: Bearer TOKEN' on every path but "
                      f"/healthz, /readyz and the explorer's page /, on any address (env "
                      f"{TOKEN_ENV}, which keeps it out of the process list); without one a "
                      "non-loopback --host gets a random token, printed at start")
    auth.add_argument("--no-auth", action="store_true",
                      help=f"serve without a token on any address (ignores {TOKEN_ENV})")
    ray = p.add_argument_group("Ray Serve (the ray extra)")
    ray.add_argument("--ray", action="store_true",
                     help="serve the same app as a Ray Serve deployment (see --replicas)")
    ray.add_argument("--replicas", type=int, default=2,
                     help="--ray: replicas, each with its own device (default 2)")
    ray.add_argument("--ray-address", help="--ray: 'auto' or a cluster address (default: a "
                     "local cluster on this machine)")
    ray.add_argument("--gpus-per-replica", type=float, default=0.0,
                     help="--ray: GPUs each replica asks Ray for")
    ray.add_argument("--router-resource", metavar="NAME",
                     help="--ray: the router asks Ray for a little of this custom resource "
                     "(start the head node with it: the router then stays there)")
    for f in fields(ServiceConfig):
        p.add_argument("--" + f.name.replace("_", "-"), type=type(f.default), metavar="N",
                       help=f"default {f.default} (env {ENV_PREFIX}{f.name.upper()})")


def allowed_hosts(host: str) -> tuple[str, ...] | None:
    """The Host names a server bound to ``host`` answers without a token: on loopback, its
    own names (a DNS-rebinding page's Host is its domain); elsewhere any (it has a token, or
    --no-auth opened it on purpose)."""
    if not is_loopback(host):
        return None
    return tuple(dict.fromkeys((*LOOPBACK_HOSTS, host.strip("[]").lower())))


def _serve_workers(workers: int, config: ServiceConfig, kw: dict, token: str | None) -> None:
    """Each worker process builds its app (and device) from the environment; their metrics go
    to a fresh directory, made before the workers start and removed when they have ended."""
    import uvicorn

    metrics_dir = tempfile.mkdtemp(prefix="wgpu-shade-metrics-")
    saved = {k: os.environ.get(k) for k in (MULTIPROC_ENV, TOKEN_ENV, HOSTS_ENV)}
    os.environ.update(config.to_env())
    os.environ[MULTIPROC_ENV] = metrics_dir
    os.environ[TOKEN_ENV] = token or ""  # each worker's create_app reads them
    os.environ[HOSTS_ENV] = ",".join(allowed_hosts(kw["host"]) or ())
    try:
        uvicorn.run("wgpu_shade.service:create_app", factory=True, workers=workers, **kw)
    finally:
        shutil.rmtree(metrics_dir, ignore_errors=True)
        for k, v in saved.items():
            if v is None:
                os.environ.pop(k, None)
            else:
                os.environ[k] = v


def _run(app: Any, kw: dict) -> None:
    import uvicorn

    uvicorn.run(app, **kw)


def _announce(host: str, given: str | None, token: str | None) -> None:
    if token is not None and token != given:
        print(f"wgpu-shade serve: {host} is not a loopback address, so every request but "
              f"/healthz and /readyz needs the header\n    Authorization: Bearer {token}\n"
              f"(choose the token with --token or {TOKEN_ENV}; --no-auth serves without one)",
              file=sys.stderr, flush=True)
    elif token is None and not is_loopback(host):
        log.warning("serving on %s without a token (--no-auth): anyone who can reach the "
                    "port can render", host)


def serve(host: str = "127.0.0.1", port: int = 8000, workers: int = 1,
          config: ServiceConfig | None = None, log_level: str = "info",
          access_log: bool = True, token: str | None = None, no_auth: bool = False,
          renderer_factory: Callable[[], Renderer] | None = None) -> None:
    """Serves until interrupted.  ``token``: required on any address; without one a
    non-loopback ``host`` gets a random token (printed), unless ``no_auth``."""
    from .app import create_app

    config = config or ServiceConfig.from_env()
    required = required_token(host, token, no_auth)
    _announce(host, token, required)
    kw = {"host": host, "port": port, "log_level": log_level, "access_log": access_log}
    if workers == 1:
        _run(create_app(config, renderer_factory, token=required,
                        allowed_hosts=allowed_hosts(host)), kw)
    else:
        _serve_workers(workers, config, kw, required)


def main(args: argparse.Namespace) -> int:
    given = {f.name: getattr(args, f.name) for f in fields(ServiceConfig)
             if getattr(args, f.name) is not None}
    config = replace(ServiceConfig.from_env(), **given)
    token = None if args.no_auth else args.token or os.environ.get(TOKEN_ENV) or None
    if args.ray:
        from .ray_serve import serve_ray

        required = required_token(args.host, token, args.no_auth)
        _announce(args.host, token, required)
        serve_ray(args.host, args.port, args.replicas, config, required, args.ray_address,
                  args.gpus_per_replica, args.router_resource)
        return 0
    serve(args.host, args.port, args.workers, config, args.log_level, args.access_log,
          token=token, no_auth=args.no_auth)
    return 0
