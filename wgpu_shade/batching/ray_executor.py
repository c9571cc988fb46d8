"""The Ray executor: Ray actors, each holding one Renderer, fed by the driver with at most
``Limits.in_flight_per_worker`` tasks each.  Ray restarts an actor whose process dies (up to
``MAX_RESTARTS``) and retries the tasks it held (``max_task_retries``), so a SIGKILL costs a
retry, not an image; the driver sees a retry as a result from another process than the actor
had when the task was sent (each result names its process), and counts it in the row's
attempts.  A task Ray gives up on is sent again by the driver, up to ``Limits.max_attempts``.
Results (the encoded files) come back to the driver, which writes them; what is sent and not yet
written is bounded in bytes too (``Limits.max_in_flight_bytes``: the inputs and the files at
most).  Ray (the ``ray`` extra) is imported only when a batch uses it."""

from __future__ import annotations

import os
import time
from collections.abc import Iterable, Iterator
from typing import Any

from ..api import NoAdapterError
from .executor import Limits, Outcome, Retries
from .inputs import UsageError
from .work import Task, render_task, worker_id

DEFAULT_ACTORS = 2
MAX_RESTARTS = 16  # of one actor, by Ray


class RenderActor:
    """One device in the cluster (made a Ray actor class by :func:`_actor_class`)."""

    def __init__(self, adapter: str = "auto", memory_bytes: int | None = None):
        from ..api import Renderer

        self.adapter, self.memory_bytes = adapter, memory_bytes
        self.renderer = Renderer(adapter, memory_bytes=memory_bytes)

    def pid(self) -> int:
        return os.getpid()

    def render(self, task: Task):
        result = render_task(self.renderer, task)
        if result.internal:
            from ..api import Renderer

            self.renderer = Renderer(self.adapter, memory_bytes=self.memory_bytes)
        return result


def import_ray() -> Any:
    try:
        import ray
    except ImportError:
        raise UsageError("--executor ray needs Ray: pip install 'wgpu-shade[ray]'") from None
    return ray


def connect(address: str | None, num_cpus: int | None = None) -> Any:
    """Ray, connected: to ``address`` ("auto": the cluster this machine belongs to), or a
    local cluster started here when None (and Ray is not initialised yet)."""
    ray = import_ray()
    if not ray.is_initialized():
        kw: dict[str, Any] = {"include_dashboard": False, "log_to_driver": False}
        if address is None:
            kw["num_cpus"] = num_cpus
        ray.init(address=address, **kw)
    return ray


class RayExecutor:
    def __init__(self, workers: int = DEFAULT_ACTORS, limits: Limits | None = None,
                 address: str | None = None, gpus_per_worker: float = 0.0,
                 cpus_per_worker: float = 1.0, adapter: str = "auto"):
        if workers < 1:
            raise ValueError(f"workers: {workers} (allowed range >= 1)")
        if gpus_per_worker < 0 or cpus_per_worker < 0:
            raise ValueError("gpus_per_worker / cpus_per_worker: allowed range >= 0")
        self.workers, self.limits = workers, limits or Limits()
        self.address, self.adapter = address, adapter
        self.gpus, self.cpus = gpus_per_worker, cpus_per_worker
        self.in_flight = workers * self.limits.in_flight_per_worker
        self.max_seen_in_flight = self.max_seen_in_flight_bytes = 0
        self.actors: list[Any] = []
        self._pids: list[int] = []  # each actor's process, as its last result named it
        self.driver = worker_id()

    def pids(self) -> list[int]:
        """The actors' process ids, asked of them at start (the fault test kills one)."""
        return list(self._pids)

    def start(self) -> None:
        """Connects to Ray and starts the actors (each makes its device); ``run`` does it when
        it has not been done."""
        if self.actors:
            return
        ray = connect(self.address, None)
        cls = ray.remote(max_restarts=MAX_RESTARTS,
                         max_task_retries=self.limits.max_attempts - 1)(RenderActor)
        # spread over the nodes: a device a node first, and a lost node takes the fewest
        self.actors = [cls.options(num_cpus=self.cpus, num_gpus=self.gpus,
                                   scheduling_strategy="SPREAD").remote(
                                       self.adapter, self.limits.memory_bytes)
                       for _ in range(self.workers)]
        try:
            self._pids = ray.get([a.pid.remote() for a in self.actors],
                                 timeout=self.limits.worker_start_s)
        except ray.exceptions.GetTimeoutError:
            raise RuntimeError(f"Ray actors not ready within {self.limits.worker_start_s} s "
                               "(does the cluster have the CPUs / GPUs asked for?)") from None
        except ray.exceptions.RayActorError as e:
            raise NoAdapterError(f"a Ray actor could not make its device: {e}") from None

    def run(self, tasks: Iterable[Task]) -> Iterator[Outcome]:
        ray = import_ray()
        self.start()
        queue = Retries(tasks, self.limits.max_attempts, self.limits.max_in_flight_bytes)
        try:
            yield from self._loop(ray, queue)
        finally:
            self.max_seen_in_flight_bytes = queue.max_seen_bytes
            for a in self.actors:
                ray.kill(a)
            self.actors = []

    def _loop(self, ray: Any, queue: Retries) -> Iterator[Outcome]:
        pending: dict[Any, tuple[int, Task, float, int]] = {}  # ref -> (actor, task, deadline,
        # the actor's process when sent)
        load = [0] * len(self.actors)
        per = self.limits.in_flight_per_worker
        while True:
            for i, actor in enumerate(self.actors):
                while load[i] < per and (task := queue.admit()) is not None:
                    deadline = time.monotonic() + self.limits.hard_deadline_s(load[i] + 1)
                    pending[actor.render.remote(task)] = (i, task, deadline, self._pids[i])
                    load[i] += 1
            self.max_seen_in_flight = max(self.max_seen_in_flight, len(pending))
            if not pending:
                return
            soonest = min(p[2] for p in pending.values())
            ready, _ = ray.wait(list(pending), num_returns=1,
                                timeout=max(0.0, soonest - time.monotonic()))
            for ref in ready:
                i, task, _, pid = pending.pop(ref)
                load[i] -= 1
                out = self._get(ray, ref, task, queue)
                if out is not None and out.result.worker != "-":
                    now = int(out.result.worker.rsplit(":", 1)[1])
                    out.attempts += now != pid  # Ray ran it again on the restarted actor
                    self._pids[i] = now
                if out is not None:
                    yield out
            yield from self._overdue(ray, pending, load, queue)

    def _get(self, ray: Any, ref: Any, task: Task, queue: Retries) -> Outcome | None:
        try:
            return queue.outcome(task, ray.get(ref))
        except (ray.exceptions.RayActorError, ray.exceptions.ActorUnavailableError) as e:
            return queue.failed(task, f"the Ray actor died ({type(e).__name__})")

    def _overdue(self, ray: Any, pending: dict, load: list[int],
                 queue: Retries) -> Iterator[Outcome]:
        """A task past its hard deadline: its actor is killed (Ray restarts it) and every task
        it held is resubmitted (or failed, out of attempts)."""
        now = time.monotonic()
        hung = {p[0] for p in pending.values() if p[2] < now}
        for i in hung:
            ray.kill(self.actors[i], no_restart=False)
        for ref in [r for r, p in pending.items() if p[0] in hung]:
            i, task, _, _ = pending.pop(ref)
            load[i] -= 1
            out = queue.failed(task, "no answer within the hard deadline")
            if out is not None:
                yield out
