"""The end of a frame: copy the colour (and depth) into mappable buffers, then read them into
numpy arrays."""

from __future__ import annotations

import numpy as np
import wgpu

from ..image import to_8bit
from .frame import Frame

FLOAT_FORMATS = {"rgba32float": np.float32, "rgba16float": np.float16}


def copy_out(enc, frame: Frame) -> None:
    tgt, dtgt = frame.target, frame.depth_target
    r = frame.scene.render
    h, w = r.height, r.width
    enc.copy_texture_to_buffer(
        {"texture": tgt.color},
        {"buffer": tgt.read, "bytes_per_row": tgt.row, "rows_per_image": h}, (w, h, 1))
    if r.depth:
        enc.copy_texture_to_buffer(
            {"texture": dtgt.depth, "aspect": "depth-only"},
            {"buffer": dtgt.depth_read, "bytes_per_row": dtgt.depth_row,
             "rows_per_image": h}, (w, h, 1))


def read(buf, row: int, h: int, used: int) -> np.ndarray:
    buf.map_sync(wgpu.MapMode.READ)
    try:
        data = np.frombuffer(buf.read_mapped(copy=False), np.uint8).reshape(h, row)
        out = data[:, :used].copy()  # a copy: the mapping is reused by the next frame
    finally:
        buf.unmap()
    return out


def arrays(frame: Frame) -> tuple[np.ndarray, np.ndarray | None, np.ndarray | None]:
    """The frame's (8-bit colour, float colour or None, depth or None)."""
    scene, tgt = frame.scene, frame.target
    h, w = scene.render.height, scene.render.width
    raw = read(tgt.read, tgt.row, h, w * tgt.bpp)
    hdr = depth = None
    if frame.fmt in FLOAT_FORMATS:
        hdr = raw.view(FLOAT_FORMATS[frame.fmt]).reshape(h, w, 4).astype(np.float32)
        color = to_8bit(hdr, scene.output)
    else:
        color = raw.reshape(h, w, 4)
    if scene.render.depth:
        dtgt = frame.depth_target
        depth = read(dtgt.depth_read, dtgt.depth_row, h, w * 4).view(np.float32).reshape(h, w)
        if scene.reversed_z:
            depth = 1.0 - depth  # report OpenGL's window depth either way
    return color, hdr, depth
