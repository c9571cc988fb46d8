"""Stopping a frame: a render given ``timeout_s`` (or a ``cancel`` event) whose opaque pass is
estimated over ``chunk_s`` draws that pass in rectangles of 64×64-pixel tiles, each rectangle
its own submit, waited for, with the stop checked before each one.  lavapipe runs a submit on
its CPU threads and cannot be interrupted inside one, so a chunk's length bounds how long a
stopped frame keeps the device: chunks aim at ``chunk_s`` (or at twice what every chunk pays
whatever its size, its triangles' setup, where that is more).

The tiles go in rows, top to bottom; a chunk is a run of tiles within a row of tiles, or whole
rows.  The first chunk's size comes from the plan's cost estimate (plan.cost, every pixel taken
as covered); then a chunk that took longer than aimed at shrinks the next ones, one that took
less lets them grow, by at most 1.5× a chunk and to at most twice the estimate's size.  Each
chunk draws every mesh in order, scissored to its rectangle, over what the chunks before it
left (the first one clears), and only the last one resolves MSAA: chunks change no pixel."""

from __future__ import annotations

import math
import threading
import time
from dataclasses import dataclass

from ..plan.cost import Cost

TILE = 64  # pixels: llvmpipe's tile size, so chunk edges lie on its tiles
CHUNK_S = 0.25  # default: what a chunk aims to take
MAX_CHUNKS = 4096  # however cheap the estimate says a tile is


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


class Chunks:
    """The rectangles (x, y, w, h) of one pass, chunk by chunk:
    ``for rect in chunks: ...; chunks.took(seconds)``."""

    def __init__(self, cost: Cost, chunk_s: float) -> None:
        self.width, self.height = cost.width, cost.height
        self.cols, self.rows = -(-cost.width // TILE), -(-cost.height // TILE)
        n = self.cols * self.rows
        tile_s = cost.per_pixel_s * TILE * TILE
        # every chunk pays the pass's fixed part too: aim at chunk_s, or twice the fixed part
        self.aim = max(chunk_s, 2 * cost.per_pass_s)
        est = math.floor((self.aim - cost.per_pass_s) / tile_s) if tile_s > 0 else n
        self.tiles = max(1, min(n, est), math.ceil(n / MAX_CHUNKS))  # tiles a chunk
        self.cap = max(1, 2 * self.tiles)
        self.count = 0  # chunks drawn
        self._full = False  # whether the last chunk had its full size

    @property
    def single(self) -> bool:
        return self.tiles >= self.cols * self.rows

    def __iter__(self):
        t, n = 0, self.cols * self.rows
        while t < n:
            row, col = divmod(t, self.cols)
            if col == 0 and self.tiles >= self.cols:  # whole rows of tiles
                k = min(self.tiles // self.cols, self.rows - row)
                rect, used = (0, row * TILE, self.width, k * TILE), k * self.cols
            else:
                k = min(self.tiles, self.cols - col)
                rect, used = (col * TILE, row * TILE, k * TILE, TILE), k
            self._full = used == self.tiles
            self.count += 1
            yield _clip(rect, self.width, self.height)
            t += used

    def took(self, seconds: float) -> None:
        """The chunk just drawn took ``seconds``: size the next one."""
        if not self._full:
            return  # cut short by the end of a row: says less
        if seconds > 1.25 * self.aim:
            self.tiles = max(1, math.floor(self.tiles * self.aim / seconds))
        elif seconds < 0.5 * self.aim:
            self.tiles = min(self.cap, max(self.tiles + 1, math.floor(self.tiles * 1.5)))


def _clip(rect: tuple[int, int, int, int], width: int, height: int) -> tuple[int, int, int, int]:
    x, y, w, h = rect
    return x, y, min(w, width - x), min(h, height - y)
