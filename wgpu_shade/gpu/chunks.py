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
chunks change no pixel (each pixel sees the same fragments in the same order).  The
transparency passes are cut the same way, into :class:`PassParts` (rectangles, and a peel's
layers in runs)."""

from __future__ import annotations

import math
import threading
import time
from collections.abc import Iterator
from dataclasses import dataclass, field

import numpy as np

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
MIN_SCALE = 0.25  # see PassParts.took
PART_SHARE = 0.5  # a part aims at this share of chunk_s: its estimate is coarser than a chunk's
SIDES = (64, 32, 16, 8, 4, 2, 1)  # tile sides a transparency pass may be cut into


class PassParts:
    """The parts of a transparency pass over ``rect``: ``steps`` sequential steps (each draws
    every transparent mesh once: ``fixed_s`` of vertices and setup wherever it is scissored, and
    each mesh's ``(rect, area_s)``: the cost of its points, spread over its own screen
    rectangle).  Each pixel's result depends only on its own fragments, in draw order, so the
    pass is cut into rectangles: runs of 64-pixel tiles (whole rows of them where they fit),
    a tile too costly alone into smaller squares of it, and a square too costly alone into runs
    of its steps (done before the next square starts); the image is that of one submit.
    ``for part in parts: ...; parts.took(seconds)``, as :class:`Chunks`."""

    def __init__(self, rect: Rect, steps: int, fixed_s: float,
                 meshes: list[tuple[Rect, float]], chunk_s: float) -> None:
        self.rect, self.steps, self.fixed_s = rect, steps, fixed_s
        self.chunk_s, self.scale, self.count = PART_SHARE * chunk_s, 1.0, 0
        self._cost = 0.0
        self.grid = _tile_costs(rect, meshes)  # each 64-pixel tile's points, one step

    @property
    def cost_s(self) -> float:
        return self.steps * (self.fixed_s + float(self.grid.sum()))

    @property
    def single(self) -> bool:
        return self.cost_s <= self.chunk_s

    def took(self, seconds: float) -> None:
        """The part just drawn took ``seconds``: scale the estimate of the next ones (never
        below MIN_SCALE: parts over-estimated so far, an empty corner of a mesh's rectangle,
        make the next ones at most 1/MIN_SCALE times larger)."""
        if self._cost > 0:
            ratio = min(max(seconds / self._cost, MIN_SCALE), 1e3)
            # up at once (the next part is in as dense a region), down by halves in log
            up = self.count == 1 or ratio > self.scale
            self.scale = ratio if up else math.sqrt(self.scale * ratio)

    def _room(self) -> float:
        """What the points of one step of the next part may cost (at least the fixed cost:
        when that alone fills a chunk, cutting the points finer gains nothing)."""
        budget = self.chunk_s / self.scale
        return max(budget - self.fixed_s, self.fixed_s)

    def __iter__(self) -> Iterator[Part]:
        g, (rows, cols) = self.grid, self.grid.shape
        x, y = self.rect[:2]
        r = 0
        while r < rows:
            n, acc = 0, 0.0
            while r + n < rows and acc + g[r + n].sum() <= self._room():
                acc += float(g[r + n].sum())
                n += 1
            if n:  # whole rows of tiles
                yield from self._runs((x, y + r * TILE, cols * TILE, n * TILE), acc,
                                      r + n == rows)
                r += n
                continue
            c = 0
            while c < cols:
                n, acc = 0, 0.0
                while c + n < cols and acc + g[r, c + n] <= self._room():
                    acc += float(g[r, c + n])
                    n += 1
                tile = (x + c * TILE, y + r * TILE, max(n, 1) * TILE, TILE)
                end = r == rows - 1 and c + max(n, 1) == cols
                if n:
                    yield from self._runs(tile, acc, end)
                else:
                    yield from self._squares(tile, float(g[r, c]), end)
                c += max(n, 1)
            r += 1

    def _squares(self, tile: Rect, cost: float, last: bool) -> Iterator[Part]:
        """A rectangle too costly for one step alone (its cost spread evenly): squares of it,
        each cut again while it is still too costly at its moment, down to a pixel."""
        x, y, w, h = _clip(tile, self.rect)
        per_pixel = cost / max(w * h, 1)
        side = next((s for s in SIDES if s < max(w, h) and per_pixel * s * s <= self._room()),
                    1)
        for j in range(0, h, side):
            for i in range(0, w, side):
                sq = (x + i, y + j, min(side, w - i), min(side, h - j))
                end = last and j + side >= h and i + side >= w
                sq_cost = per_pixel * sq[2] * sq[3]
                if sq_cost <= self._room() or sq[2] * sq[3] <= 1:
                    yield from self._runs(sq, sq_cost, end)
                else:
                    yield from self._squares(sq, sq_cost, end)

    def _runs(self, rect: Rect, cost: float, last: bool) -> Iterator[Part]:
        """``rect``'s steps, as many a part as the budget of its moment holds; all of them
        before the next rectangle starts (a peel layer reads the one before it)."""
        k = 0
        while k < self.steps:
            step = self.fixed_s + cost
            n = self.steps if step <= 0 else max(1, math.floor(self.chunk_s / self.scale / step))
            stop = min(k + n, self.steps)
            self._cost = (stop - k) * (self.fixed_s + cost)
            whole = k == 0 and stop == self.steps
            yield self._part(rect, None if whole else (k, stop), last and stop == self.steps)
            k = stop

    def _part(self, rect: Rect, steps: tuple[int, int] | None, last: bool) -> Part:
        first = self.count == 0
        self.count += 1
        return Part(_clip(rect, self.rect), steps, first, last)


def _tile_costs(rect: Rect, meshes: list[tuple[Rect, float]]):
    """(rows, cols) of the 64-pixel tiles over ``rect``: each tile's share of the meshes'
    point costs, each mesh's spread evenly over its own rectangle."""
    x, y, w, h = rect
    cols, rows = max(-(-w // TILE), 1), max(-(-h // TILE), 1)
    tx = x + TILE * np.arange(cols)
    ty = y + TILE * np.arange(rows)
    grid = np.zeros((rows, cols))
    for (mx, my, mw, mh), cost in meshes:
        if mw <= 0 or mh <= 0 or cost <= 0:
            continue
        ox = np.clip(np.minimum(tx + TILE, min(mx + mw, x + w)) - np.maximum(tx, mx), 0, None)
        oy = np.clip(np.minimum(ty + TILE, min(my + mh, y + h)) - np.maximum(ty, my), 0, None)
        grid += np.outer(oy, ox) * (cost / (mw * mh))
    return grid
