"""``wgpu-shade serve --ray --replicas N``: the same FastAPI app (:func:`.app.create_app`, so the
same endpoints, limits, errors and token) as a Ray Serve deployment of N replicas, each a Ray
actor that builds its own app and so owns its own device (``--gpus-per-replica`` asks Ray for a
GPU each).  Ray Serve's proxy listens on ``--host``/``--port`` and spreads requests over the
replicas; a replica's queue full is its 503, as with uvicorn.  /metrics, whichever replica
answers, is every replica's added up: a hub actor (:class:`MetricsHub`, one per deployment,
on the driver's node) holds each replica's last registry, pushed before each reply goes out and
every few seconds; counters and histograms sum over every replica that ever pushed, gauges over
those heard from within ``LIVE_S``.  Ray (the ``ray`` extra) is imported only here."""

from __future__ import annotations

import signal
import sys
import threading
import time
from typing import Any

from .config import ServiceConfig
from .metrics import merge_exposition

MAX_REPLICAS = 256
# requests the proxy hands one replica at once: the app's own queue (and its 503) bounds the
# rest, so this lets the queue fill rather than hold requests back in the proxy
ONGOING_OVER_QUEUE = 2


HUB_NAME, HUB_NAMESPACE = "wgpu-shade-metrics", "wgpu-shade"
LIVE_S = 30.0  # a replica's gauges count while it pushed within this (it beats every 5 s)


class MetricsHub:
    """Every replica's last registry (made a Ray actor by :func:`_start_hub`)."""

    def __init__(self) -> None:
        self.snapshots: dict[str, tuple[float, bytes]] = {}

    def push(self, replica: str, text: bytes) -> None:
        self.snapshots[replica] = (time.monotonic(), text)

    def merged(self) -> bytes:
        now = time.monotonic()
        live = [now - at < LIVE_S for at, _ in self.snapshots.values()]
        return merge_exposition([(text, ok) for (_, text), ok in
                                 zip(self.snapshots.values(), live, strict=True)]) + (
            f"# HELP wgpu_shade_replicas Replicas whose metrics are added up (live: heard "
            f"from within {LIVE_S:g} s).\n# TYPE wgpu_shade_replicas gauge\n"
            f'wgpu_shade_replicas{{state="live"}} {sum(live)}.0\n'
            f'wgpu_shade_replicas{{state="all"}} {len(live)}.0\n').encode()


class HubClient:
    """What a replica's Metrics calls (metrics.Metrics.hub): its pushes and the sum."""

    def __init__(self) -> None:
        import ray

        self.ray = ray
        self.hub = ray.get_actor(HUB_NAME, namespace=HUB_NAMESPACE)
        self.replica = ray.get_runtime_context().get_actor_id() or "driver"

    async def push(self, text: bytes) -> None:
        await self.hub.push.remote(self.replica, text)

    def merged(self) -> bytes:
        return self.ray.get(self.hub.merged.remote())


def _start_hub(ray: Any) -> Any:
    """The deployment's metrics hub, owned by this (the driver's) process."""
    return ray.remote(MetricsHub).options(name=HUB_NAME, namespace=HUB_NAMESPACE,
                                          get_if_exists=True, num_cpus=0).remote()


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

        return create_app(config, token=token or "", metrics_hub=HubClient())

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
    hub = _start_hub(ray)
    ray.get(hub.merged.remote())  # up before the replicas look for it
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
