"""``wgpu-shade serve --ray --replicas N``: the same FastAPI app (:func:`.app.create_app`, so the
same endpoints, limits, errors and token) as a Ray Serve deployment of N replicas, each a Ray
actor that builds its own app and so owns its own device (``--gpus-per-replica`` asks Ray for a
GPU each).  Ray Serve's proxy listens on ``--host``/``--port`` and spreads requests over the
replicas; a replica's queue full is its 503, as with uvicorn.  /metrics is the replica's that
answers (each keeps its own registry).  Ray (the ``ray`` extra) is imported only here."""

from __future__ import annotations

import signal
import sys
import threading
from typing import Any

from .config import ServiceConfig

MAX_REPLICAS = 256
# requests the proxy hands one replica at once: the app's own queue (and its 503) bounds the
# rest, so this lets the queue fill rather than hold requests back in the proxy
ONGOING_OVER_QUEUE = 2


def _import_ray() -> tuple[Any, Any]:
    try:
        import ray
        from ray import serve
    except ImportError:
        raise SystemExit("wgpu-shade serve --ray needs Ray Serve: pip install "
                         "'wgpu-shade[ray]'") from None
    return ray, serve


def application(config: ServiceConfig, replicas: int, token: str | None,
                gpus_per_replica: float = 0.0, cpus_per_replica: float = 1.0) -> Any:
    """The bound Serve application: ``replicas`` copies of the service app."""
    _, serve = _import_ray()
    if not 1 <= replicas <= MAX_REPLICAS:
        raise ValueError(f"--replicas: {replicas} (allowed range 1..{MAX_REPLICAS})")

    def build() -> Any:  # on each replica: its own app, device worker and metrics
        from .app import create_app

        return create_app(config, token=token or "")

    class WgpuShade:
        """One replica of the rendering service."""

    cls = serve.ingress(build)(WgpuShade)
    deployment = serve.deployment(
        name="wgpu-shade", num_replicas=replicas,
        max_ongoing_requests=config.queue_size + ONGOING_OVER_QUEUE,
        ray_actor_options={"num_cpus": cpus_per_replica, "num_gpus": gpus_per_replica})(cls)
    return deployment.bind()


def serve_ray(host: str, port: int, replicas: int, config: ServiceConfig,
              token: str | None, address: str | None = None,
              gpus_per_replica: float = 0.0) -> None:
    """Starts Serve on ``address`` (None: a local cluster), runs until SIGINT/SIGTERM, then
    shuts the deployment down."""
    ray, serve = _import_ray()
    app = application(config, replicas, token, gpus_per_replica)
    own_cluster = address is None and not ray.is_initialized()
    if not ray.is_initialized():
        ray.init(address=address, include_dashboard=False, log_to_driver=False)
    serve.start(http_options={"host": host, "port": port})
    stop = threading.Event()
    for sig in (signal.SIGINT, signal.SIGTERM):
        signal.signal(sig, lambda *_: stop.set())
    try:
        serve.run(app, name="wgpu-shade", route_prefix="/", blocking=False)
        print(f"wgpu-shade serve --ray: {replicas} replicas on http://{host}:{port}",
              file=sys.stderr, flush=True)
        stop.wait()
    finally:  # a cluster of our own goes with its deployment (Serve's own shutdown can wait
        if not own_cluster:  # 30 s for its controller); on a shared one only the app goes
            serve.delete("wgpu-shade")
        ray.shutdown()
