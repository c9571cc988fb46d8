"""``wgpu-shade serve --ray --replicas N``: the same FastAPI app (:func:`.app.create_app`, so the
same endpoints, limits, errors and token) on N Ray Serve replicas, each a Ray actor that builds
its own app and so owns its own device (``--gpus-per-replica`` asks Ray for a GPU each).

Ray Serve's proxy listens on ``--host``/``--port`` and hands each request to the ``router``
deployment (:class:`Router`), which reads the body (the app's ``max_body_bytes`` and
``body_timeout_s``) and passes it to one of the ``render`` replicas (:class:`Replica`: its app
called in process) through a deployment handle.  A request whose replica is lost on the way
(its process or node gone: Ray's ActorDiedError) is sent once more, to another replica, as
rendering is a pure function of the request; a second loss answers a JSON 503 with
Retry-After.  (Without the router, Serve's proxy answers such a request with its own 500.)  A
replica's queue full is its 503, as with uvicorn.

/metrics, whichever replica answers, is every replica's added up: a hub actor
(:class:`MetricsHub`, one per deployment, on the driver's node) holds each replica's last
registry, pushed before each reply goes out and every few seconds; counters and histograms sum
over every replica that ever pushed, gauges over those heard from within ``LIVE_S``.  Ray (the
``ray`` extra) is imported only here."""

from __future__ import annotations

import logging
import signal
import sys
import threading
import time
from typing import Any

from .config import ServiceConfig
from .errors import ApiError
from .intake import read_body
from .metrics import merge_exposition

log = logging.getLogger("wgpu_shade.service")

MAX_REPLICAS = 256
# requests the proxy hands one replica at once: the app's own queue (and its 503) bounds the
# rest, so this lets the queue fill rather than hold requests back in the proxy
ONGOING_OVER_QUEUE = 2


RETRIES = 1  # a request whose replica was lost is sent again this often, then answered 503
# what a hop does not pass on: the connection's own headers, and the length (recomputed)
_HOP_HEADERS = frozenset({"connection", "keep-alive", "transfer-encoding", "content-length",
                          "te", "trailer", "upgrade", "proxy-connection"})

HUB_NAME, HUB_NAMESPACE = "wgpu-shade-metrics", "wgpu-shade"
LIVE_S = 30.0  # a replica's gauges count while it pushed within this (it beats every 5 s)
# a replica silent this long is gone (Serve replaces one that fails its health checks for 30 s,
# under a new actor id): its counters and histograms are folded into one retired sum
RETIRE_S = 300.0
MAX_SNAPSHOT_BYTES = 256 << 10  # one replica's registry text (about 5 kB here)
RECENT_IDS = 1024


class MetricsHub:
    """Every live replica's last registry and one sum of the retired ones' counters and
    histograms (made a Ray actor by :func:`_start_hub`): what it holds is at most
    ``MAX_SNAPSHOT_BYTES`` a replica heard from within ``RETIRE_S``, plus the retired sum,
    whatever the replicas' turnover."""

    def __init__(self, clock: Any = time.monotonic) -> None:
        self.clock = clock
        self.snapshots: dict[str, tuple[float, bytes]] = {}
        self.retired = b""  # merge_exposition of the retired replicas' last registries
        self.retired_count = 0
        self.recent_retired: dict[str, None] = {}  # the last RECENT_IDS retired, for a warning

    def push(self, replica: str, text: bytes) -> None:
        if len(text) > MAX_SNAPSHOT_BYTES:
            raise ValueError(f"replica {replica}: its metrics are {len(text)} bytes "
                             f"(allowed up to MAX_SNAPSHOT_BYTES, {MAX_SNAPSHOT_BYTES})")
        if replica in self.recent_retired:  # (not while Serve replaces silent ones)
            log.warning("metrics: replica %s pushed after it was retired: counted twice",
                        replica)
        self.snapshots[replica] = (self.clock(), text)
        self._retire()

    def _retire(self) -> None:
        now = self.clock()
        gone = [r for r, (at, _) in self.snapshots.items() if now - at > RETIRE_S]
        if gone:
            self.retired = merge_exposition(
                [(self.retired, False)] + [(self.snapshots.pop(r)[1], False) for r in gone])
            self.retired_count += len(gone)
            self.recent_retired.update(dict.fromkeys(gone))
            for r in list(self.recent_retired)[:max(0, len(self.recent_retired) - RECENT_IDS)]:
                del self.recent_retired[r]

    @property
    def nbytes(self) -> int:
        """The registry text held (snapshots and the retired sum)."""
        return len(self.retired) + sum(len(t) for _, t in self.snapshots.values())

    def merged(self) -> bytes:
        self._retire()
        now = self.clock()
        live = [now - at < LIVE_S for at, _ in self.snapshots.values()]
        texts = [(text, ok) for (_, text), ok in zip(self.snapshots.values(), live, strict=True)]
        return merge_exposition([(self.retired, False), *texts]) + (
            f"# HELP wgpu_shade_replicas Replicas whose metrics are added up (live: heard "
            f"from within {LIVE_S:g} s; retired: silent {RETIRE_S:g} s, their counts "
            f"kept).\n# TYPE wgpu_shade_replicas gauge\n"
            f'wgpu_shade_replicas{{state="live"}} {sum(live)}.0\n'
            f'wgpu_shade_replicas{{state="all"}} {len(live) + self.retired_count}.0\n'
            f'wgpu_shade_replicas{{state="retired"}} {self.retired_count}.0\n').encode()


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
    """The deployment's metrics hub, owned by this (the driver's) process and kept on its node
    (a lost worker node does not take the sums with it)."""
    from ray.util.scheduling_strategies import NodeAffinitySchedulingStrategy

    here = NodeAffinitySchedulingStrategy(ray.get_runtime_context().get_node_id(), soft=True)
    return ray.remote(MetricsHub).options(name=HUB_NAME, namespace=HUB_NAMESPACE,
                                          get_if_exists=True, num_cpus=0,
                                          scheduling_strategy=here).remote()


def _import_ray() -> tuple[Any, Any]:
    try:
        import ray
        from ray import serve
    except ImportError:
        raise SystemExit("wgpu-shade serve --ray needs Ray Serve: pip install "
                         "'wgpu-shade[ray]'") from None
    return ray, serve


class Replica:
    """One ``render`` replica: the service app, its lifespan (the device worker, the metrics
    heartbeat) run for the replica's life, and the requests the router hands it, answered by
    calling the app in process."""

    async def __init__(self, config: ServiceConfig, token: str | None) -> None:
        import httpx

        from .app import create_app

        self.app = create_app(config, token=token or "", metrics_hub=HubClient())
        self.lifespan = self.app.router.lifespan_context(self.app)
        await self.lifespan.__aenter__()
        self.client = httpx.AsyncClient(
            transport=httpx.ASGITransport(app=self.app, raise_app_exceptions=False),
            base_url="http://replica", timeout=None)

    async def __call__(self, method: str, target: str, headers: list[tuple[str, str]],
                       body: bytes) -> tuple[int, list[tuple[str, str]], bytes]:
        r = await self.client.request(method, target, headers=headers, content=body)
        return r.status_code, r.headers.multi_items(), r.content

    async def __del__(self) -> None:  # (Serve awaits it when the replica is stopped)
        await self.client.aclose()
        await self.lifespan.__aexit__(None, None, None)


class Router:
    """The ``router`` deployment: each HTTP request to a ``render`` replica (see the module's
    docstring)."""

    def __init__(self, replicas: Any, config: ServiceConfig) -> None:
        self.replicas, self.config = replicas, config

    async def __call__(self, request: Any) -> Any:
        from starlette.responses import JSONResponse

        cfg = self.config
        try:
            body = await read_body(request, cfg.max_body_bytes, cfg.body_timeout_s)
        except ApiError as e:
            return JSONResponse(e.body(), e.status, e.headers)
        target = request.url.path + (f"?{request.url.query}" if request.url.query else "")
        headers = [(k, v) for k, v in request.headers.items() if k not in _HOP_HEADERS]
        return await forward(self.replicas.remote, request.method, target, headers, body)


async def forward(call: Any, method: str, target: str, headers: list[tuple[str, str]],
                  body: bytes, retries: int = RETRIES) -> Any:
    """``call(method, target, headers, body)`` (a replica's answer) as a Starlette Response;
    sent again up to ``retries`` times when the replica it reached was lost, then a 503."""
    from ray.exceptions import ActorUnavailableError, RayActorError
    from starlette.responses import JSONResponse, Response

    for attempt in range(retries + 1):
        try:
            status, reply_headers, content = await call(method, target, headers, body)
        except (RayActorError, ActorUnavailableError) as e:
            log.warning("%s %s: replica lost (attempt %d of %d): %s", method, target,
                        attempt + 1, retries + 1, type(e).__name__)
            continue
        response = Response(content, status)
        for k, v in reply_headers:
            if k.lower() not in _HOP_HEADERS:
                response.headers.append(k, v)
        if attempt:
            response.headers["x-retries"] = str(attempt)  # (its replica was lost this often)
        return response
    e = ApiError(503, "unavailable", f"the replica rendering this request was lost "
                 f"{retries + 1} times (a process or node gone); send it again",
                 {"Retry-After": "2"})
    return JSONResponse(e.body(), e.status, e.headers)


ROUTER_RESOURCE_SHARE = 0.001  # of --router-resource: any number of routers fit on its node


def application(config: ServiceConfig, replicas: int, token: str | None,
                gpus_per_replica: float = 0.0, cpus_per_replica: float = 1.0,
                router_resource: str | None = None) -> Any:
    """The bound Serve application: the router in front of ``replicas`` copies of the
    service app; ``router_resource``: a custom resource the router asks for (so it runs on
    the nodes that have it, the head, say)."""
    _, serve = _import_ray()
    if not 1 <= replicas <= MAX_REPLICAS:
        raise ValueError(f"--replicas: {replicas} (allowed range 1..{MAX_REPLICAS})")
    render = serve.deployment(
        name="render", num_replicas=replicas,
        max_ongoing_requests=config.queue_size + ONGOING_OVER_QUEUE,
        ray_actor_options={"num_cpus": cpus_per_replica, "num_gpus": gpus_per_replica},
    )(Replica)
    # the router holds a request while a replica renders it: room for every replica's share
    router = serve.deployment(
        name="router", max_ongoing_requests=replicas * (config.queue_size + ONGOING_OVER_QUEUE),
        ray_actor_options={"num_cpus": 0, **({"resources": {
            router_resource: ROUTER_RESOURCE_SHARE}} if router_resource else {})})(Router)
    return router.bind(render.bind(config, token), config)


def serve_ray(host: str, port: int, replicas: int, config: ServiceConfig,
              token: str | None, address: str | None = None,
              gpus_per_replica: float = 0.0, router_resource: str | None = None) -> None:
    """Starts Serve on ``address`` (None: a local cluster), runs until SIGINT/SIGTERM, then
    shuts the deployment down."""
    ray, serve = _import_ray()
    app = application(config, replicas, token, gpus_per_replica,
                      router_resource=router_resource)
    own_cluster = address is None and not ray.is_initialized()
    if not ray.is_initialized():
        own = {"resources": {router_resource: 1}} if router_resource and address is None else {}
        ray.init(address=address, include_dashboard=False, log_to_driver=False, **own)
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
