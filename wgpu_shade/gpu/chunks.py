"""Stopping a frame: a render given ``timeout_s`` (or a ``cancel`` event) whose opaque pass is
estimated over ``chunk_s`` submits that pass in chunks, each its own submit, waited for, with
the stop checked before each one.  lavapipe runs a submit on its CPU threads and cannot be
interrupted inside one, so a chunk's length bounds how long a stopped frame keeps the device:
chunks aim at ``chunk_s``.

The pass's draws keep their order.  A chunk holds consecutive triangle ranges of them (a fine
mesh is split into ranges of its triangles, small meshes go together), drawn over the whole
screen; a mesh whose single triangles may cost a good part of a chunk (a few large triangles,
heavy shading) is drawn alone, once for each rectangle of 64×64-pixel tiles (llvmpipe's) of its
screen rectangle, scissored to it.  What goes in a chunk comes from the plan's cost estimate
(plan.cost), scaled by how long the chunks so far took against their estimate.  The first chunk
clears; the others load what the ones before them drew; MSAA is resolved after the last: the
chunks change no pixel (each pixel sees the same fragments in the same order)."""

from __future__ import annotations

import math
import threading
import time
from collections.abc import Iterator
from dataclasses import dataclass, field

TILE = 64  # pixels: llvmpipe's tile size, so rectangles lie on its tiles
CHUNK_S = 0.25  # default: what a chunk aims to take
BIG = 0.25  # a triangle estimated over this share of a chunk: its mesh goes by rectangles

Rect = tuple[int, int, int, int]  # x, y, width, height


class RenderTimeout(TimeoutError):
    """The render was stopped between two submits: ``timeout_s`` passed or ``cancel`` was set.
    The Renderer stays usable; its next frame starts afresh."""


@dataclass
class Stop:
    """When a frame must stop: ``timeout_s`` after ``started`` (``time.perf_counter()``), or
    once ``cancel`` is set; ``chunk_s``: what a chunk aims to take."""

    timeout_s: float | None = None
    cancel: threading.Event | None = None
    chunk_s: float = CHUNK_S
    started: float = 0.0

    def __post_init__(self) -> None:
        self.started = self.started or time.perf_counter()
        if self.timeout_s is not None and not self.timeout_s > 0:
            raise ValueError(f"timeout_s must be > 0 (got {self.timeout_s})")
        if not self.chunk_s > 0:
            raise ValueError(f"chunk_s must be > 0 (got {self.chunk_s})")

    @property
    def active(self) -> bool:
        return self.timeout_s is not None or self.cancel is not None

    def check(self) -> None:
        if self.cancel is not None and self.cancel.is_set():
            raise RenderTimeout("render cancelled")
        if self.timeout_s is not None:
            spent = time.perf_counter() - self.started
            if spent > self.timeout_s:
                raise RenderTimeout(f"render stopped after {spent:.2f} s: over timeout_s = "
                                    f"{self.timeout_s:g} s")


@dataclass(frozen=True)
class Draw:
    """One draw of the pass, in order: its mesh, triangles, screen rectangle, estimate."""

    mesh: int
    triangles: int
    rect: Rect
    cost_s: float


@dataclass
class Chunk:
    """One submit: ``ranges`` (mesh -> first triangle, count) drawn, scissored to ``rect``
    (None: the whole target); ``first``: it clears the target."""

    ranges: dict[int, tuple[int, int]] = field(default_factory=dict)
    rect: Rect | None = None
    first: bool = False
    cost_s: float = 0.0


class Chunks:
    """The chunks of one pass: ``for chunk in chunks: ...; chunks.took(seconds)``."""

    def __init__(self, draws: list[Draw], chunk_s: float) -> None:
        self.draws = draws
        self.chunk_s = chunk_s
        self.scale = 1.0  # measured / estimated, so far
        self.count = 0  # chunks drawn
        self._chunk: Chunk | None = None

    @property
    def cost_s(self) -> float:
        return sum(d.cost_s for d in self.draws)

    @property
    def single(self) -> bool:
        return self.cost_s <= self.chunk_s

    @property
    def budget(self) -> float:
        """What the next chunk may be estimated at."""
        return self.chunk_s / self.scale

    def took(self, seconds: float) -> None:
        """The chunk just drawn took ``seconds``: scale the estimate of the next ones."""
        c = self._chunk
        if c is not None and c.cost_s > 0:
            ratio = min(max(seconds / c.cost_s, 1e-3), 1e3)
            self.scale = ratio if self.count == 1 else math.sqrt(self.scale * ratio)

    def __iter__(self) -> Iterator[Chunk]:
        for chunk in self._chunks():
            chunk.first = self.count == 0
            self.count += 1
            self._chunk = chunk
            yield chunk

    def _chunks(self) -> Iterator[Chunk]:
        pending = Chunk()
        for d in self.draws:
            per = d.cost_s / max(d.triangles, 1)
            if d.cost_s > self.budget and per > BIG * self.budget and d.rect[2] * d.rect[3]:
                if pending.ranges:
                    yield pending
                    pending = Chunk()
                yield from self._rects(d)
                continue
            start = 0
            while start < d.triangles:
                room = self.budget - pending.cost_s
                if room < per and pending.ranges:
                    yield pending
                    pending = Chunk()
                    continue
                n = min(d.triangles - start, max(1, math.floor(room / per)) if per > 0
                        else d.triangles)
                pending.ranges[d.mesh] = (start, n)
                pending.cost_s += n * per
                start += n
                if start < d.triangles:
                    yield pending
                    pending = Chunk()
        if pending.ranges or self.count == 0:
            yield pending

    def _rects(self, d: Draw) -> Iterator[Chunk]:
        """Draw ``d`` alone, over rectangles of tiles of its screen rectangle."""
        x, y, w, h = d.rect
        x0, y0 = x // TILE * TILE, y // TILE * TILE
        cols, rows = -(-(x + w - x0) // TILE), -(-(y + h - y0) // TILE)
        tile_s = d.cost_s / (cols * rows)
        t = 0
        while t < cols * rows:
            row, col = divmod(t, cols)
            k = max(1, math.floor(self.budget / tile_s))
            if col == 0 and k >= cols:  # whole rows of tiles
                n = min(k // cols, rows - row)
                r, used = (x0, y0 + row * TILE, cols * TILE, n * TILE), n * cols
            else:
                n = min(k, cols - col)
                r, used = (x0 + col * TILE, y0 + row * TILE, n * TILE, TILE), n
            yield Chunk({d.mesh: (0, d.triangles)}, _clip(r, d.rect), cost_s=used * tile_s)
            t += used


def _clip(r: Rect, to: Rect) -> Rect:
    x, y = max(r[0], to[0]), max(r[1], to[1])
    return x, y, min(r[0] + r[2], to[0] + to[2]) - x, min(r[1] + r[3], to[1] + to[3]) - y


@dataclass(frozen=True)
class Part:
    """One submit of a transparency pass: its draws scissored to ``rect`` (None: the whole
    target), steps ``steps`` (first, end) of the pass's sequential ones (a peel's layers; None:
    all); ``first`` clears what the pass accumulates, ``last`` composites it."""

    rect: Rect | None = None
    steps: tuple[int, int] | None = None
    first: bool = True
    last: bool = True


WHOLE = Part()
SIDES = (64, 32, 16, 8, 4, 2, 1)  # tile sides a transparency pass may be cut into


class PassParts:
    """The parts of a transparency pass over ``rect``: ``steps`` sequential steps (each draws
    every transparent mesh once: ``fixed_s`` of vertices and setup wherever it is scissored,
    and ``area_s`` spread over the rectangle).  Each pixel's result depends only on its own
    fragments, in draw order, so the pass is cut into rectangles of tiles (one tile's steps
    may be cut too, done before the next tile starts) and the image is that of one submit.
    ``for part in parts: ...; parts.took(seconds)``, as :class:`Chunks`."""

    def __init__(self, rect: Rect, steps: int, fixed_s: float, area_s: float,
                 chunk_s: float) -> None:
        self.rect, self.steps, self.fixed_s, self.area_s = rect, steps, fixed_s, area_s
        self.chunk_s, self.scale, self.count = chunk_s, 1.0, 0
        self._cost = 0.0
        pixels = max(rect[2] * rect[3], 1)
        self.side = next((s for s in SIDES if fixed_s + area_s * s * s / pixels
                          <= chunk_s), 1)
        self._tile_s = area_s * self.side ** 2 / pixels  # one tile, one step

    @property
    def cost_s(self) -> float:
        return self.steps * (self.fixed_s + self.area_s)

    @property
    def single(self) -> bool:
        return self.cost_s <= self.chunk_s

    def took(self, seconds: float) -> None:
        if self._cost > 0:
            ratio = min(max(seconds / self._cost, 1e-3), 1e3)
            self.scale = ratio if self.count == 1 else math.sqrt(self.scale * ratio)

    def __iter__(self) -> Iterator[Part]:
        x, y, w, h = self.rect
        s = self.side
        cols, rows = -(-w // s), -(-h // s)
        t, total = 0, cols * rows
        while t < total:
            budget = self.chunk_s / self.scale
            row, col = divmod(t, cols)
            per_tile = self.steps * self._tile_s
            k = max(1, math.floor((budget / self.steps - self.fixed_s) / self._tile_s)
                    if self._tile_s > 0 else total)
            if self.steps > 1 and self.steps * (self.fixed_s + self._tile_s) > budget:
                t += 1
                yield from self._steps((x + col * s, y + row * s, s, s), budget, t >= total)
                continue
            if col == 0 and k >= cols:  # whole rows of tiles
                n = min(k // cols, rows - row)
                r, used = (x, y + row * s, cols * s, n * s), n * cols
            else:
                n = min(k, cols - col)
                r, used = (x + col * s, y + row * s, n * s, s), n
            self._cost = self.steps * self.fixed_s + used * per_tile
            t += used
            yield self._part(_clip(r, self.rect), None, t >= total)

    def _steps(self, tile: Rect, budget: float, last_tile: bool) -> Iterator[Part]:
        """One tile, its steps cut into runs within ``budget``."""
        j = 0
        while j < self.steps:
            n = max(1, math.floor(budget / (self.fixed_s + self._tile_s)))
            end = min(j + n, self.steps)
            self._cost = (end - j) * (self.fixed_s + self._tile_s)
            yield self._part(_clip(tile, self.rect), (j, end), last_tile and end == self.steps)
            j, budget = end, self.chunk_s / self.scale

    def _part(self, rect: Rect, steps: tuple[int, int] | None, last: bool) -> Part:
        first = self.count == 0
        self.count += 1
        return Part(rect, steps, first, last)
