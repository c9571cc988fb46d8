"""Memory a long-lived process keeps in check: bounded least-recently-used caches (by bytes and
entries), keys that hold their object, and giving freed heap back to the system.  A leaf: the
assets' process-wide caches and the GPU renderer's device caches are all LruCaches."""

from __future__ import annotations

import ctypes
import ctypes.util
import functools
import itertools
import threading
from collections import OrderedDict
from collections.abc import Callable, Hashable
from typing import Any

import numpy as np

MiB = 1 << 20
# a Renderer's device caches together, by default (Renderer(memory_bytes=), the service's and a
# batch's): with the process's own ~150 MiB (Python, numpy, wgpu-native, lavapipe) a worker's
# RSS steadies under 512 MiB (benchmarks/memory_soak.py, docs/benchmarks/memory_soak.md)
RENDERER_MEMORY_BYTES = 240 * MiB


class MemoryBudget:
    """One byte budget over several LruCaches (a Renderer's device caches): one least-recently-
    used order across them.  When their entries weigh more than ``max_bytes`` together, the
    entry used longest ago goes, whichever cache holds it; but not an entry used since
    :meth:`begin_frame` (what the frame in progress draws with) until :meth:`end_frame`."""

    def __init__(self, name: str, max_bytes: int | None) -> None:
        self.name, self.max_bytes = name, max_bytes
        self.caches: list[LruCache] = []
        self._clock = itertools.count(1)
        self._lock = threading.RLock()
        self._floor = None  # entries used at or after this tick are the frame's: kept
        self.evictions = 0

    def track(self, *caches: LruCache) -> None:
        for c in caches:
            c.budget = self
            self.caches.append(c)

    @property
    def nbytes(self) -> int:
        return sum(c.nbytes for c in self.caches)

    def tick(self) -> int:
        return next(self._clock)

    def begin_frame(self) -> None:
        self._floor = self.tick()

    def end_frame(self) -> None:
        self._floor = None
        self.enforce()

    def enforce(self) -> None:
        """Evict, oldest use first across the caches, until the budget holds (or only the
        frame's entries are left)."""
        if self.max_bytes is None:
            return
        with self._lock:
            while self.nbytes > self.max_bytes:
                oldest = [(t, c) for c in self.caches
                          if (t := c.oldest_tick()) is not None
                          and (self._floor is None or t < self._floor)]
                if not oldest:
                    return
                _, cache = min(oldest, key=lambda tc: tc[0])
                cache.evict_oldest()
                self.evictions += 1

    def describe(self) -> dict[str, int | None]:
        return {"bytes": self.nbytes, "entries": sum(len(c) for c in self.caches),
                "max_bytes": self.max_bytes, "max_entries": None, "evictions": self.evictions}


class LruCache:
    """``max_bytes`` (None: no byte budget) and ``max_entries`` (None: no entry budget) bound
    it; ``sizeof(value)`` is an entry's size in bytes.  ``on_evict(key, value)`` is told of each
    entry that leaves (evicted, replaced by another value or cleared), after the cache let go of
    it: what was built from a value goes with it.  A :class:`MemoryBudget` that tracks it bounds
    it together with other caches.  Thread-safe."""

    def __init__(self, name: str, max_bytes: int | None, max_entries: int | None,
                 sizeof: Callable[[Any], int] = lambda v: 0,
                 on_evict: Callable[[Hashable, Any], None] | None = None) -> None:
        self.name, self.sizeof, self.on_evict = name, sizeof, on_evict
        self.max_bytes, self.max_entries = max_bytes, max_entries
        # key -> (value, bytes, tick of its last use), least recent first
        self._items: OrderedDict = OrderedDict()
        self._lock = threading.Lock()
        self.nbytes = 0
        self.evictions = 0
        self.budget: MemoryBudget | None = None

    def __len__(self) -> int:
        return len(self._items)

    def _tick(self) -> int:
        return 0 if self.budget is None else self.budget.tick()

    def get(self, key: Hashable, default: Any = None) -> Any:
        with self._lock:
            hit = self._items.get(key)
            if hit is None:
                return default
            self._items[key] = (hit[0], hit[1], self._tick())
            self._items.move_to_end(key)
            return hit[0]

    def put(self, key: Hashable, value: Any, nbytes: int | None = None) -> Any:
        """Keep ``value`` (``nbytes``: its size, when the caller knows it; else ``sizeof``);
        returns it."""
        size = int(self.sizeof(value) if nbytes is None else nbytes)
        with self._lock:
            old = self._items.pop(key, None)
            gone = [] if old is None or old[0] is value else [(key, old[0])]
            if old is not None:
                self.nbytes -= old[1]
            if self.max_bytes is None or size <= self.max_bytes:  # (else never kept)
                self._items[key] = (value, size, self._tick())
                self.nbytes += size
                gone += self._evict()
        self._gone(gone)
        if self.budget is not None:
            self.budget.enforce()
        return value

    def oldest_tick(self) -> int | None:
        """The last use of the entry used longest ago (None: empty)."""
        with self._lock:
            return next((t for _, _, t in self._items.values()), None)

    def evict_oldest(self) -> None:
        """Evict the entry used longest ago (the budget's call)."""
        with self._lock:
            if not self._items:
                return
            key, (value, size, _) = self._items.popitem(last=False)
            self.nbytes -= size
            self.evictions += 1
        self._gone([(key, value)])

    def values(self) -> list:
        with self._lock:
            return [v for v, _, _ in self._items.values()]

    def pop(self, key: Hashable) -> Any:
        """Remove ``key``'s entry (on_evict is not told: the caller knows); its value or None."""
        with self._lock:
            hit = self._items.pop(key, None)
            if hit is None:
                return None
            self.nbytes -= hit[1]
            return hit[0]

    def clear(self) -> None:
        with self._lock:
            gone = [(k, v) for k, (v, _, _) in self._items.items()]
            self._items.clear()
            self.nbytes = 0
        self._gone(gone)

    def set_limits(self, max_bytes: int | None = None, max_entries: int | None = None) -> None:
        with self._lock:
            self.max_bytes, self.max_entries = max_bytes, max_entries
            gone = self._evict()
        self._gone(gone)

    def _over(self) -> bool:
        return ((self.max_bytes is not None and self.nbytes > self.max_bytes)
                or (self.max_entries is not None and len(self._items) > self.max_entries))

    def _evict(self) -> list[tuple[Hashable, Any]]:
        gone = []
        while self._items and self._over():
            key, (value, size, _) = self._items.popitem(last=False)
            self.nbytes -= size
            self.evictions += 1
            gone.append((key, value))
        return gone

    def _gone(self, gone: list[tuple[Hashable, Any]]) -> None:
        if self.on_evict is not None:
            for key, value in gone:
                self.on_evict(key, value)


class Held:
    """A cache key by an object's identity that holds the object: its id cannot be reused by
    another while the key lives (a bare id() could, once the object is gone)."""

    __slots__ = ("obj",)

    def __init__(self, obj: object) -> None:
        self.obj = obj

    def __hash__(self) -> int:
        return id(self.obj)

    def __eq__(self, other: object) -> bool:
        return isinstance(other, Held) and other.obj is self.obj


def array_bytes(*objs: Any) -> int:
    """Bytes of the numpy arrays in ``objs`` (nested lists, tuples, dicts and objects with
    ``__dict__``, as far as numpy arrays go; each array counted once)."""
    seen: set[int] = set()
    total, stack = 0, list(objs)
    while stack:
        o = stack.pop()
        if id(o) in seen:
            continue
        seen.add(id(o))
        if isinstance(o, np.ndarray):
            total += o.nbytes
        elif isinstance(o, (list, tuple)):
            stack.extend(o)
        elif isinstance(o, dict):
            stack.extend(o.values())
        elif hasattr(o, "__dict__") and not isinstance(o, type):
            stack.extend(vars(o).values())
    return total


@functools.cache
def _malloc_trim():
    name = ctypes.util.find_library("c")
    libc = ctypes.CDLL(name) if name else None
    return getattr(libc, "malloc_trim", None)


def trim_heap() -> None:
    """Give the heap's free memory back to the system (glibc's ``malloc_trim``; elsewhere
    nothing).  Once a large block has been freed, glibc serves the next ones of that size from
    its heap rather than from fresh mappings, and keeps what they leave: measured, 20 distinct
    2048² textures left 230 MiB of free heap resident that this returns."""
    trim = _malloc_trim()
    if trim is not None:
        trim(0)
