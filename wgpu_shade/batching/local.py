"""The local executor: N worker processes (spawned, never forked: a forked child cannot use its
parent's device), each keeping one warm Renderer, each sent one task at a time through its own
pipe.  A worker that dies (a crash, a kill, or no answer by the hard deadline) is replaced and
its task retried, up to ``Limits.max_attempts``.  ``workers=0`` renders in this process."""

from __future__ import annotations

import multiprocessing
import os
import time
from collections.abc import Iterable, Iterator
from dataclasses import dataclass
from multiprocessing.connection import Connection, wait
from typing import Any

from ..api import NoAdapterError
from .executor import Limits, Outcome, Retries
from .work import Task, render_task, task_bytes

DEFAULT_WORKERS = 1  # measured on 2 cores (docs/guides/batch.md): lavapipe already uses both
MAX_WORKERS = 256
MAX_START_FAILURES = 3  # workers in a row that die before their device is ready


def _serve(conn: Connection, adapter: str, memory_bytes: int | None = None) -> None:
    """A worker's life: make the device, then render what comes until None (or EOF)."""
    from ..api import Renderer

    try:
        renderer = Renderer(adapter, memory_bytes=memory_bytes)
    except Exception as e:
        conn.send(("fatal", f"{type(e).__name__}: {e}"))
        return
    conn.send(("ready", os.getpid()))
    while True:
        try:
            task = conn.recv()
        except EOFError:
            return
        if task is None:
            return
        result = render_task(renderer, task)
        conn.send(("result", result))
        if result.internal:
            renderer = Renderer(adapter, memory_bytes=memory_bytes)


@dataclass
class _Slot:
    process: Any
    conn: Connection
    ready: bool = False
    task: Task | None = None
    deadline: float = 0.0


class LocalExecutor:
    def __init__(self, workers: int = DEFAULT_WORKERS, limits: Limits | None = None,
                 adapter: str = "auto"):
        if not 0 <= workers <= MAX_WORKERS:
            raise ValueError(f"workers: {workers} (allowed range 0..{MAX_WORKERS})")
        self.workers, self.limits, self.adapter = workers, limits or Limits(), adapter
        self.in_flight = max(workers, 1)
        self.max_seen_in_flight = self.max_seen_in_flight_bytes = 0
        self._slots: list[_Slot] = []
        self._start_failures = 0
        self.replaced = 0  # workers that died and were replaced

    def pids(self) -> list[int]:
        """The live workers' process ids (the fault tests kill one)."""
        return [s.process.pid for s in self._slots if s.process.is_alive()]

    def run(self, tasks: Iterable[Task]) -> Iterator[Outcome]:
        if self.workers == 0:
            yield from self._inline(tasks)
            return
        ctx = multiprocessing.get_context("spawn")
        self._slots = [self._spawn(ctx) for _ in range(self.workers)]
        queue = Retries(tasks, self.limits.max_attempts, self.limits.max_in_flight_bytes)
        try:
            yield from self._loop(ctx, queue)
        finally:
            self.max_seen_in_flight_bytes = queue.max_seen_bytes
            self._stop()

    def _inline(self, tasks: Iterable[Task]) -> Iterator[Outcome]:
        from ..api import Renderer

        renderer = Renderer(self.adapter, memory_bytes=self.limits.memory_bytes)
        self.max_seen_in_flight = 1
        for task in tasks:
            self.max_seen_in_flight_bytes = max(self.max_seen_in_flight_bytes, task_bytes(task))
            result = render_task(renderer, task)
            yield Outcome(task, result, 1)
            if result.internal:
                renderer = Renderer(self.adapter, memory_bytes=self.limits.memory_bytes)

    def _spawn(self, ctx: Any) -> _Slot:
        mine, theirs = ctx.Pipe()
        p = ctx.Process(target=_serve, args=(theirs, self.adapter, self.limits.memory_bytes),
                        daemon=True,
                        name="wgpu-shade-batch-worker")
        p.start()
        theirs.close()
        return _Slot(p, mine)

    def _assign(self, ctx: Any, queue: Retries) -> None:
        now = time.monotonic()
        for i, s in enumerate(self._slots):
            if s.task is not None:
                continue
            if s.conn.closed or not s.process.is_alive():  # died idle: no task lost
                self._replace(ctx, i, queue)
                s = self._slots[i]
            if (task := queue.admit()) is not None:
                s.task = task
                s.deadline = now + self.limits.hard_deadline_s() + (
                    0 if s.ready else self.limits.worker_start_s)
                try:
                    s.conn.send(task)
                except OSError:  # it died just now: its sentinel fires, the task is retried
                    pass
        busy = sum(s.task is not None for s in self._slots)
        self.max_seen_in_flight = max(self.max_seen_in_flight, busy)

    def _loop(self, ctx: Any, queue: Retries) -> Iterator[Outcome]:
        while True:
            self._assign(ctx, queue)
            busy = [s for s in self._slots if s.task is not None]
            if not busy:
                return
            timeout = max(0.0, min(s.deadline for s in busy) - time.monotonic())
            ready = set(wait([s.conn for s in busy] + [s.process.sentinel for s in busy],
                             timeout))
            for i, s in enumerate(self._slots):
                if s.task is None:
                    continue
                if s.conn in ready:
                    out = self._drain(s)
                    if out is not None:
                        yield queue.outcome(*out)
                        continue
                gone = s.conn.closed or not s.process.is_alive()
                if gone or time.monotonic() > s.deadline:
                    if (o := self._replace(ctx, i, queue)) is not None:
                        yield o

    def _drain(self, s: _Slot) -> tuple[Task, Any] | None:
        """The worker's messages that have arrived: 'ready', then perhaps its result."""
        while not s.conn.closed and s.conn.poll():
            try:
                kind, value = s.conn.recv()
            except (EOFError, OSError):  # the worker is gone; the caller replaces it
                s.conn.close()
                return None
            if kind == "fatal":
                raise NoAdapterError(f"a batch worker could not make its device: {value}")
            if kind == "ready":
                s.ready = True
                self._start_failures = 0
                continue
            task, s.task = s.task, None
            return task, value
        return None

    def _replace(self, ctx: Any, i: int, queue: Retries) -> Outcome | None:
        s = self._slots[i]
        hung = s.process.is_alive()
        if hung:
            s.process.kill()
        s.process.join(5)
        code = s.process.exitcode
        if not s.ready:
            self._start_failures += 1
            if self._start_failures >= MAX_START_FAILURES:
                raise RuntimeError(f"{MAX_START_FAILURES} batch workers in a row died before "
                                   f"their device was ready (last exit code {code})")
        s.conn.close()
        self._slots[i] = self._spawn(ctx)
        self.replaced += 1
        if s.task is None:
            return None
        why = ("no answer within the hard deadline" if hung
               else f"the worker died (exit code {code})")
        return queue.failed(s.task, why)

    def _stop(self) -> None:
        for s in self._slots:
            try:
                s.conn.send(None)
            except (OSError, ValueError):
                pass
        deadline = time.monotonic() + 10
        for s in self._slots:
            s.process.join(max(0.0, deadline - time.monotonic()))
            if s.process.is_alive():
                s.process.kill()
                s.process.join(5)
            s.conn.close()
        self._slots = []
