"""The device worker: the process's one Renderer, used only from its own thread, fed by a
bounded queue of jobs."""

from __future__ import annotations

import collections
import concurrent.futures
import gc
import logging
import math
import threading
import time
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import TYPE_CHECKING

from ..api import DeviceError, RenderTimeout
from ..scene import Scene, SceneError

if TYPE_CHECKING:
    from ..api import Image, Renderer
    from .metrics import Metrics

log = logging.getLogger("wgpu_shade.service")


class RenderFailed(RuntimeError):
    """The device failed during a render (wgpu error, device lost)."""


class DeviceUnavailable(RuntimeError):
    """No Renderer could be made."""


class QueueFull(Exception):
    pass


@dataclass(eq=False)
class Job:
    make_scene: Callable[[], Scene]  # validation: runs on the device thread, see RenderWorker
    future: concurrent.futures.Future = field(default_factory=concurrent.futures.Future)
    deadline: float = math.inf  # time.perf_counter(): past it the render stops (504)
    submitted: float = field(default_factory=time.perf_counter)
    started: float = 0.0
    render_s: float = 0.0
    scene: Scene | None = None
    cancel: threading.Event = field(default_factory=threading.Event)  # no one waits any more


class RenderWorker:
    """The process's one Renderer, used only from this worker's thread, fed by a bounded queue.

    A job validates its scene here, just before rendering it, rather than on a request thread:
    the schema's validation is GIL-bound, and run beside a render it stalls the render thread
    at its wgpu calls (measured: renders 2.5× slower at 4 concurrent requests on 2 cores).
    Serialised here, a job costs what ``Renderer.render(dict)`` costs in-process, and the
    request threads do only I/O, JSON, base64 and encoding.  The queue depth, the busy flag,
    device readiness and resets go to ``metrics`` as they change."""

    def __init__(self, factory: Callable[[], Renderer], queue_size: int,
                 metrics: Metrics, chunk_s: float = 0.25) -> None:
        self._factory = factory
        self._chunk_s = chunk_s  # what a stoppable render's submits aim at (Renderer.stopping)
        self._size = queue_size
        self._metrics = metrics
        self._jobs: collections.deque[Job] = collections.deque()
        self._cv = threading.Condition()
        self._closed = False
        self._thread = threading.Thread(target=self._run, name="wgpu-shade-device", daemon=True)
        self.renderer: Renderer | None = None
        self.error: str | None = None  # why there is no renderer
        self.busy = False
        self.resets = 0
        self.mean_job_s = 0.05  # running mean, for Retry-After

    @property
    def depth(self) -> int:
        return len(self._jobs)

    @property
    def ready(self) -> bool:
        return self.renderer is not None

    def start(self) -> None:
        self._thread.start()

    def stop(self, timeout: float = 10.0) -> None:
        with self._cv:
            self._closed = True
            for job in self._jobs:
                job.future.cancel()
            self._jobs.clear()
            self._metrics.set_queue_depth(0)
            self._cv.notify_all()
        self._thread.join(timeout)

    def submit(self, make_scene: Callable[[], Scene], deadline: float = math.inf) -> Job:
        job = Job(make_scene, deadline=deadline)
        with self._cv:
            if len(self._jobs) >= self._size:
                raise QueueFull
            self._jobs.append(job)
            self._metrics.set_queue_depth(len(self._jobs))
            self._cv.notify()
        return job

    def discard(self, job: Job) -> None:
        """Drop a job no one waits for: one that has not started leaves the queue (its future
        is cancelled, so it would be skipped anyway; removing it frees its queue slot now); a
        running one stops at its next submit (RenderTimeout)."""
        job.cancel.set()
        if job.future.cancel():
            with self._cv:
                try:
                    self._jobs.remove(job)
                except ValueError:
                    pass
                self._metrics.set_queue_depth(len(self._jobs))

    def _take(self) -> Job | None:
        with self._cv:
            while not self._jobs and not self._closed:
                self._cv.wait()
            if self._closed:
                return None
            job = self._jobs.popleft()
            self._metrics.set_queue_depth(len(self._jobs))
            return job

    def _set_busy(self, busy: bool) -> None:
        self.busy = busy
        self._metrics.set_in_progress(busy)

    def _reset(self) -> None:
        old, self.renderer = self.renderer, None
        del old  # drop the failed device before making a new one
        self._metrics.set_device_ready(False)
        try:
            self.renderer = self._factory()
            self.error = None
        except Exception as e:  # NoAdapterError, or wgpu failing to make a device
            self.error = f"{type(e).__name__}: {e}"
            log.error("no renderer: %s", self.error)
        self._metrics.set_device_ready(self.renderer is not None)

    def _run(self) -> None:
        self._reset()
        # The start-up objects (app, device, pipelines) stay for good: freezing them keeps the
        # full collections that scene validation's many small objects trigger from scanning them
        # (in the benchmark: p99 57 -> 24 ms, throughput +20 %).
        gc.collect()
        gc.freeze()
        while (job := self._take()) is not None:
            if not job.future.set_running_or_notify_cancel():
                continue  # cancelled while queued
            self._set_busy(True)
            try:
                self._do(job)
            finally:
                self._set_busy(False)

    def _do(self, job: Job) -> None:
        """Validates and renders one job, setting its future's result or exception."""
        job.started = time.perf_counter()
        try:
            job.scene = job.make_scene()
        except Exception as e:  # ApiError: invalid, or over a limit
            job.future.set_exception(e)
            return
        try:
            img = self._render(job)
        except (SceneError, DeviceUnavailable, RenderTimeout) as e:
            job.future.set_exception(e)  # a stopped render leaves the device as it was
        except DeviceError as e:  # the device failing: the only kind that resets it
            log.exception("render failed; making a new device")
            self.resets += 1
            self._metrics.device_reset()
            self._reset()  # before replying: the next request finds the new device
            job.future.set_exception(RenderFailed(f"{type(e).__name__}: {e}"))
        except Exception as e:  # a bug, not the device: a 500 internal_error, no reset
            log.exception("render failed (not the device)")
            job.future.set_exception(e)
        else:
            self.mean_job_s += 0.1 * (time.perf_counter() - job.started - self.mean_job_s)
            job.future.set_result(img)

    def _render(self, job: Job) -> Image:
        if self.renderer is None:
            self._reset()
        if self.renderer is None:
            raise DeviceUnavailable(self.error)
        t = time.perf_counter()
        if job.cancel.is_set() or t >= job.deadline:
            raise RenderTimeout("the request's time ran out before its render began")
        timeout_s = None if job.deadline == math.inf else job.deadline - t
        with self.renderer.stopping(timeout_s, job.cancel, self._chunk_s):
            img = self.renderer.render(job.scene)
        job.render_s = time.perf_counter() - t
        return img
