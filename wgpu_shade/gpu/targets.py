"""Render targets, one per image size / format / sample count, kept across frames within an
entry and a byte budget (the least recently used go first, and with them what the passes kept
for them: Target.state; the bytes are the colour, MSAA, depth and readback memory, the passes'
own textures not counted)."""

from __future__ import annotations

import wgpu

from ..memory import LruCache, MiB
from .frame import Target

MAX_TARGETS = 8  # image size / format / sample count combinations kept
TARGET_BYTES = 512 * MiB
_U = wgpu.BufferUsage
_T = wgpu.TextureUsage


def _row(width: int, bpp: int) -> int:
    return -(-width * bpp // 256) * 256  # copies to buffers want 256-byte rows


def target_bytes(t: Target) -> int:
    samples = t.key[3]
    return (t.width * t.height * (t.bpp * (1 + (samples if samples > 1 else 0)) + 4 * samples)
            + t.row * t.height + t.depth_row * t.height)


class Targets:
    def __init__(self, device, max_targets: int | None = MAX_TARGETS,
                 max_bytes: int | None = TARGET_BYTES) -> None:
        self.device = device
        self.cache = LruCache("targets", max_bytes, max_targets)

    def get(self, w: int, h: int, fmt: str, samples: int, want_depth: bool) -> Target:
        """The target (a frame holds it while it renders, whether the cache keeps it or not)."""
        key = (w, h, fmt, samples)
        t = self.cache.get(key)
        if t is None:
            t = self._make(key)
            self.cache.put(key, t, target_bytes(t))
        if want_depth and t.depth_read is None:
            t.depth_row = _row(w, 4)
            t.depth_read = self.device.create_buffer(size=t.depth_row * h,
                                                     usage=_U.COPY_DST | _U.MAP_READ)
            self.cache.put(key, t, target_bytes(t))  # it grew (re-put; kept if it fits)
        return t

    def _make(self, key: tuple) -> Target:
        w, h, fmt, samples = key
        dev = self.device
        size = (w, h, 1)
        color = dev.create_texture(size=size, format=fmt, usage=_T.RENDER_ATTACHMENT | _T.COPY_SRC)
        msaa = None
        if samples > 1:
            msaa = dev.create_texture(size=size, format=fmt, usage=_T.RENDER_ATTACHMENT,
                                      sample_count=samples)
        depth = dev.create_texture(
            size=size, format="depth32float", sample_count=samples,
            usage=_T.RENDER_ATTACHMENT | _T.COPY_SRC | _T.TEXTURE_BINDING)
        bpp = 16 if fmt == "rgba32float" else 8 if fmt == "rgba16float" else 4
        row = _row(w, bpp)
        read = dev.create_buffer(size=row * h, usage=_U.COPY_DST | _U.MAP_READ)
        return Target(key, w, h, color, msaa, depth, bpp, row, read, color.create_view(),
                      msaa.create_view() if msaa else None, depth.create_view())
