"""What the executors share: an outcome per item, the retry bookkeeping, and the limits."""

from __future__ import annotations

from collections import deque
from collections.abc import Iterable, Iterator
from dataclasses import dataclass
from typing import Protocol

from ..memory import RENDERER_MEMORY_BYTES
from .work import Result, Task, task_bytes


@dataclass(frozen=True)
class Limits:
    """Every bound of a batch, by name.  ``item_timeout_s``: one render's time limit (the
    Renderer stops it; the executor kills a worker that does not answer by ``item_timeout_s +
    kill_grace_s``); ``max_attempts``: tries of an item whose worker died; ``in_flight_per_worker``:
    items queued on one Ray actor (the local executor sends one at a time), so the driver holds
    at most workers x this many; ``max_in_flight_bytes``: what the items sent and not yet
    written may hold together (work.task_bytes: their inputs and their files at most), however
    many workers there are (one item goes whatever its size); ``worker_start_s``: a worker's
    (or actor's) time to make its device; ``memory_bytes``: each worker's Renderer's device
    caches together."""

    item_timeout_s: float | None = 300.0
    kill_grace_s: float = 30.0
    max_attempts: int = 3
    in_flight_per_worker: int = 2
    max_in_flight_bytes: int = 1 << 30
    worker_start_s: float = 120.0
    memory_bytes: int | None = RENDERER_MEMORY_BYTES  # each worker's Renderer's

    def __post_init__(self) -> None:
        if self.max_attempts < 1:
            raise ValueError(f"max_attempts: {self.max_attempts} (allowed range >= 1)")
        if self.in_flight_per_worker < 1:
            raise ValueError(f"in_flight_per_worker: {self.in_flight_per_worker} "
                             "(allowed range >= 1)")
        if self.max_in_flight_bytes < 1:
            raise ValueError(f"max_in_flight_bytes: {self.max_in_flight_bytes} (allowed range "
                             ">= 1)")
        if self.item_timeout_s is not None and self.item_timeout_s <= 0:
            raise ValueError(f"item_timeout_s: {self.item_timeout_s} (allowed range > 0)")

    def hard_deadline_s(self, queued: int = 1) -> float:
        """How long the driver waits for an item before it counts its worker as hung."""
        per = (self.item_timeout_s or 3600.0) + self.kill_grace_s
        return per * queued


@dataclass
class Outcome:
    task: Task
    result: Result
    attempts: int


class Executor(Protocol):
    """Renders tasks, yielding one Outcome each (in any order), with at most ``in_flight``
    tasks taken from ``tasks`` and not yet yielded, holding at most ``max_in_flight_bytes``
    (work.task_bytes; one task whatever its size)."""

    in_flight: int
    max_seen_in_flight: int
    max_seen_in_flight_bytes: int

    def run(self, tasks: Iterable[Task]) -> Iterator[Outcome]: ...


class Retries:
    """The tasks waiting (retries first), each task's attempts so far, and the bytes the tasks
    sent and not yet answered hold (``admit`` / ``answered``, within ``max_bytes``)."""

    def __init__(self, tasks: Iterable[Task], max_attempts: int, max_bytes: int = 1 << 62):
        self._tasks = iter(tasks)
        self._again: deque[Task] = deque()
        self.attempts: dict[int, int] = {}
        self.max_attempts = max_attempts
        self._exhausted = False
        self.max_bytes, self.bytes, self.max_seen_bytes = max_bytes, 0, 0
        self._held: Task | None = None  # taken, waiting for room in the budget
        self._sizes: dict[int, int] = {}  # task key -> its bytes, while sent

    def admit(self) -> Task | None:
        """The next task if the budget has room for it (or nothing is in flight), counted in
        ``bytes`` until :meth:`answered`; None when there is none or no room."""
        task = self._held or self.next()
        if task is None:
            return None
        size = task_bytes(task)
        if self._sizes and self.bytes + size > self.max_bytes:
            self._held = task
            return None
        self._held = None
        self._sizes[task.key] = size
        self.bytes += size
        self.max_seen_bytes = max(self.max_seen_bytes, self.bytes)
        return task

    def answered(self, task: Task) -> None:
        """``task`` is no longer in flight: its result was written, or it failed."""
        self.bytes -= self._sizes.pop(task.key, 0)

    def next(self) -> Task | None:
        if self._again:
            task = self._again.popleft()
        else:
            task = None if self._exhausted else next(self._tasks, None)
            self._exhausted = task is None
            if task is None:
                return None
        self.attempts[task.key] = self.attempts.get(task.key, 0) + 1
        return task

    @property
    def done(self) -> bool:
        return self._exhausted and not self._again and self._held is None

    def failed(self, task: Task, why: str) -> Outcome | None:
        """The task's worker died: queued again, or (out of attempts) its error outcome."""
        self.answered(task)
        n = self.attempts[task.key]
        if n < self.max_attempts:
            self._again.append(task)
            return None
        return Outcome(task, Result(task.key, error=f"{why} ({n} attempts)", worker="-"), n)

    def outcome(self, task: Task, result: Result) -> Outcome:
        self.answered(task)
        return Outcome(task, result, self.attempts[task.key])
