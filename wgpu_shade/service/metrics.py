"""Prometheus metrics by ``prometheus_client``.

One worker process (the default, and every app the tests make): the metrics live in the app's
own :class:`~prometheus_client.CollectorRegistry`, so many apps in one process do not collide.
Several (``serve --workers N``): ``serve`` points ``PROMETHEUS_MULTIPROC_DIR`` at a fresh
directory before uvicorn starts the workers; each worker writes its values there and a scrape,
whichever worker answers it, adds up every worker's files (counters and histograms summed, the
queue depth and renders in progress summed over live workers, ``device_ready`` the least of
the live workers').  A worker's live gauges are dropped when it exits (:meth:`Metrics.close`)."""

from __future__ import annotations

import os
from collections.abc import Callable
from typing import Any

from prometheus_client import CollectorRegistry, Counter, Gauge, Histogram, generate_latest
from prometheus_client import multiprocess as mp

from .config import MULTIPROC_ENV
from .errors import FAILURE_KINDS

MEDIA_TYPE = "text/plain; version=0.0.4; charset=utf-8"
BUCKETS = (0.005, 0.01, 0.025, 0.05, 0.1, 0.25, 0.5, 1.0, 2.5, 5.0, 10.0, 30.0)
P = "wgpu_shade"


def multiprocess() -> bool:
    """Whether this process shares its metrics with sibling workers (the variable is read by
    prometheus_client when it is first imported)."""
    return bool(os.environ.get(MULTIPROC_ENV))


class Metrics:
    """The service's metrics; thread-safe (the event loop and the device thread update them)."""

    def __init__(self) -> None:
        self.shared = multiprocess()
        self.registry = CollectorRegistry()
        if self.shared:
            mp.MultiProcessCollector(self.registry)
        own = None if self.shared else self.registry  # shared: values go to the files

        self.renders = Counter(f"{P}_renders", "Renders that returned an image.",
                               registry=own)
        self.failures = Counter(f"{P}_failures", "Failed /render requests by kind.", ["kind"],
                                registry=own)
        for kind in FAILURE_KINDS:
            self.failures.labels(kind=kind)  # every kind shows, at 0
        self.queue_depth = Gauge(f"{P}_queue_depth", "Renders waiting for the device.",
                                 registry=own, multiprocess_mode="livesum")
        self.in_progress = Gauge(f"{P}_renders_in_progress",
                                 "Renders on the device now (0 or 1 a worker process).",
                                 registry=own, multiprocess_mode="livesum")
        self.device_ready = Gauge(f"{P}_device_ready", "Whether the device is ready (every "
                                  "worker process's).", registry=own, multiprocess_mode="livemin")
        self.device_resets = Counter(f"{P}_device_resets",
                                     "Devices recreated after a render failed.", registry=own)
        self.latency = Histogram(f"{P}_request_seconds", "/render latency of successful renders.",
                                 buckets=BUCKETS, registry=own)
        self.render = Histogram(f"{P}_render_seconds", "Device time of successful renders.",
                                buckets=BUCKETS, registry=own)
        self.cache_bytes = Gauge(f"{P}_cache_bytes", "Bytes held by each cache (summed over "
                                 "worker processes).", ["cache"], registry=own,
                                 multiprocess_mode="livesum")
        self.cache_entries = Gauge(f"{P}_cache_entries", "Entries of each cache (summed over "
                                   "worker processes).", ["cache"], registry=own,
                                   multiprocess_mode="livesum")
        self.cache_budget = Gauge(f"{P}_cache_budget_bytes", "Byte budget of each cache (a "
                                  "worker process's; 0: entries only).", ["cache"],
                                  registry=own, multiprocess_mode="livemax")
        self.cache_evictions = Gauge(f"{P}_cache_evictions", "Entries each cache evicted so "
                                     "far (renderer_memory: the Renderer's memory budget's, "
                                     "across its caches; summed over worker processes).",
                                     ["cache"], registry=own, multiprocess_mode="livesum")
        self._renderer: Callable[[], Any] = lambda: None
        # Ray Serve: where every replica's registry is added up (ray_serve.HubClient); None
        # elsewhere.  Then /metrics is the hub's sum and each request's counts are pushed to
        # it before its reply goes out.
        self.hub: Any = None

    # -- the caches' sizes, refreshed on each request and scrape
    def watch_caches(self, renderer: Callable[[], Any]) -> None:
        """``renderer()``: the Renderer (or None) whose ``cache_stats()`` the gauges show."""
        self._renderer = renderer
        self.refresh_caches()

    def refresh_caches(self) -> None:
        r = self._renderer()
        stats = getattr(r, "cache_stats", None)
        for name, s in (stats() if stats else {}).items():
            self.cache_bytes.labels(cache=name).set(s["bytes"])
            self.cache_entries.labels(cache=name).set(s["entries"])
            self.cache_budget.labels(cache=name).set(s["max_bytes"] or 0)
            self.cache_evictions.labels(cache=name).set(s["evictions"])

    # -- the worker's state, as it changes
    def set_queue_depth(self, n: int) -> None:
        self.queue_depth.set(n)

    def set_in_progress(self, busy: bool) -> None:
        self.in_progress.set(int(busy))

    def set_device_ready(self, ready: bool) -> None:
        self.device_ready.set(int(ready))

    def device_reset(self) -> None:
        self.device_resets.inc()

    # -- requests
    def rendered(self, request_s: float, render_s: float) -> None:
        self.renders.inc()
        self.latency.observe(request_s)
        self.render.observe(render_s)
        self.refresh_caches()

    def failed(self, kind: str) -> None:
        self.failures.labels(kind=kind).inc()
        self.refresh_caches()

    def own_text(self) -> bytes:
        """This process's registry as Prometheus text (of every worker process when shared)."""
        self.refresh_caches()
        return generate_latest(self.registry)

    def text(self) -> bytes:
        """The Prometheus text format (0.0.4): this process's (every worker process's when
        shared), or under Ray Serve every replica's, added up by the hub (a blocking call)."""
        return self.own_text() if self.hub is None else self.hub.merged()

    async def publish(self) -> None:
        """Under Ray Serve: this replica's registry to the hub (awaited, so a scrape after a
        reply counts it)."""
        if self.hub is not None:
            await self.hub.push(self.own_text())

    def close(self) -> None:
        """This worker is exiting: its live gauges no longer count."""
        if self.shared:
            mp.mark_process_dead(os.getpid())


# -- Ray Serve: every replica's registry, added up (the hub: service/ray_serve.py) ---------------
# gauges combined as the multiprocess mode combines them; counters, histograms and the rest summed
_GAUGE_MODES = {f"{P}_device_ready": min, f"{P}_cache_budget_bytes": max}


def merge_exposition(snapshots: list[tuple[bytes, bool]]) -> bytes:
    """One Prometheus text (0.0.4) from several registries' texts: each ``(text, live)``.
    Counters, histograms and summaries are summed over every snapshot (a replica that is gone
    keeps what it counted); gauges over the live ones only, summed, but ``device_ready`` the
    least and ``cache_budget_bytes`` the largest; ``*_created`` times the earliest."""
    from prometheus_client.parser import text_string_to_metric_families

    families: dict[str, tuple[str, str]] = {}  # name -> (type, help), in first-seen order
    values: dict[tuple, list[float]] = {}  # (family, sample name, labels) -> values
    for text, live in snapshots:
        for fam in text_string_to_metric_families(text.decode()):
            families.setdefault(fam.name, (fam.type, fam.documentation))
            if fam.type == "gauge" and not live:
                continue
            for s in fam.samples:
                key = (fam.name, s.name, tuple(sorted(s.labels.items())))
                values.setdefault(key, []).append(s.value)
    out = []
    for name, (kind, doc) in families.items():
        # (a counter's header names its sample, ``_total``, as prometheus_client writes it:
        # the parser drops the suffix, and Prometheus ties a TYPE line to the exact name)
        head = f"{name}_total" if kind == "counter" else name
        out.append(f"# HELP {head} {_escape(doc)}\n# TYPE {head} {kind}\n")
        for (fam, sample, labels), vs in values.items():
            if fam != name:
                continue
            combine = (min if sample.endswith("_created") else
                       _GAUGE_MODES.get(name, sum) if kind == "gauge" else sum)
            lab = ",".join(f'{k}="{_escape(v)}"' for k, v in labels)
            out.append(f"{sample}{{{lab}}} {_number(combine(vs))}\n" if lab
                       else f"{sample} {_number(combine(vs))}\n")
    return "".join(out).encode()


def _escape(text: str) -> str:
    return text.replace("\\", r"\\").replace("\n", r"\n").replace('"', r"\"")


def _number(v: float) -> str:
    return repr(float(v)) if v != int(v) or abs(v) >= 1e16 else f"{int(v)}.0"
