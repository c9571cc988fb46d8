"""Render targets, one per image size / format / sample count, kept across frames (the least
recently used go first, and with them what the passes kept for them: Target.state)."""

from __future__ import annotations

from collections import OrderedDict

import wgpu

from .frame import Target

MAX_TARGETS = 8  # image size / format / sample count combinations kept
_U = wgpu.BufferUsage
_T = wgpu.TextureUsage


def _row(width: int, bpp: int) -> int:
    return -(-width * bpp // 256) * 256  # copies to buffers want 256-byte rows


class Targets:
    def __init__(self, device) -> None:
        self.device = device
        self._targets: OrderedDict = OrderedDict()  # least recently used first

    def get(self, w: int, h: int, fmt: str, samples: int, want_depth: bool) -> Target:
        key = (w, h, fmt, samples)
        t = self._targets.get(key)
        if t is not None:
            self._targets.move_to_end(key)
        else:
            if len(self._targets) >= MAX_TARGETS:
                self._targets.popitem(last=False)
            t = self._targets[key] = self._make(key)
        if want_depth and t.depth_read is None:
            t.depth_row = _row(w, 4)
            t.depth_read = self.device.create_buffer(size=t.depth_row * h,
                                                     usage=_U.COPY_DST | _U.MAP_READ)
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
