"""The image file formats, in one place: ``Image.save``, ``wgpu-shade render -o`` and the
service's ``/render?format=`` all encode through :func:`encode`, so each can write every format.

PNG: 8-bit files by Pillow; 16-bit (Pillow cannot write 16-bit colour) and the service's
replies by pypng, from rows filtered here; ``.npy`` by numpy.  A format needs what it encodes:
``png16`` and ``hdr`` the float colour (``render.hdr``), ``depth`` the depth image
(``render.depth``)."""

from __future__ import annotations

import io
import zlib
from dataclasses import dataclass
from pathlib import Path
from typing import Protocol

import numpy as np


class Encodable(Protocol):
    """What is encoded: :class:`wgpu_shade.image.Image` (named structurally, since image.py
    imports this module for ``Image.save``)."""

    color: np.ndarray
    hdr: np.ndarray | None
    depth: np.ndarray | None


@dataclass(frozen=True)
class Format:
    media_type: str
    suffix: str
    doc: str


FORMATS: dict[str, Format] = {
    "png": Format("image/png", ".png", "8-bit RGBA"),
    "png16": Format("image/png", ".png", "16-bit RGBA from the float colour"),
    "hdr": Format("application/x-npy", ".npy", "float32 RGBA .npy, linear, unclamped"),
    "depth": Format("application/x-npy", ".npy", "float32 .npy, window depth in [0, 1]"),
    "rgba8": Format("application/x-npy", ".npy", "uint8 RGBA .npy, the 8-bit colour"),
}
# what a bare suffix means (.npy: the float colour when the image has it, else rgba8)
BY_SUFFIX = {".png": "png", ".npy": "hdr"}


class FormatError(ValueError):
    """An unknown format or file suffix, or a format the image lacks the data for."""


def _allowed() -> str:
    return ", ".join(f"{name} ({f.suffix})" for name, f in FORMATS.items())


def format_for(path: str | Path, fmt: str | None = None, has_hdr: bool = True) -> str:
    """The format to write ``path`` in: ``fmt`` if given (checked against the suffix), else the
    suffix's (``.png`` -> png; ``.npy`` -> hdr, or rgba8 when ``has_hdr`` is false)."""
    suffix = Path(path).suffix.lower()
    if fmt is not None:
        if fmt not in FORMATS:
            raise FormatError(f"unknown format {fmt!r}: use one of {_allowed()}")
        if suffix != FORMATS[fmt].suffix:
            raise FormatError(f"format {fmt} writes {FORMATS[fmt].suffix} files, not "
                              f"{Path(path).name!r}")
        return fmt
    if suffix not in BY_SUFFIX:
        raise FormatError(f"cannot tell the format of {Path(path).name!r}: name a .png or .npy "
                          f"file (formats: {_allowed()})")
    fmt = BY_SUFFIX[suffix]
    return fmt if fmt != "hdr" or has_hdr else "rgba8"


def srgb_encode(linear: np.ndarray) -> np.ndarray:
    """IEC 61966-2-1 transfer function on values clamped to [0, 1]."""
    c = np.clip(linear, 0.0, 1.0)
    return np.where(c <= 0.0031308, 12.92 * c, 1.055 * np.power(c, 1 / 2.4) - 0.055)


def to_8bit(rgba: np.ndarray, output: str) -> np.ndarray:
    """Linear float RGBA -> 8-bit, sRGB-encoding the colour (not alpha) when output is 'srgb'."""
    out = np.clip(np.asarray(rgba, np.float64), 0.0, 1.0)
    if output == "srgb":
        out[..., :3] = srgb_encode(out[..., :3])
    return np.floor(out * 255.0 + 0.5).astype(np.uint8)


def to_16bit(rgba: np.ndarray, output: str) -> np.ndarray:
    """Linear float colour -> uint16, sRGB-encoded (not alpha) for output 'srgb'."""
    c = np.clip(np.asarray(rgba, np.float64), 0.0, 1.0)
    if output == "srgb":
        c[..., :3] = srgb_encode(c[..., :3])
    return np.floor(c * 65535 + 0.5).astype(np.uint16)


def _needs(array: np.ndarray | None, fmt: str, field: str) -> np.ndarray:
    if array is None:
        raise FormatError(f"format {fmt} needs the image's {field}: render with "
                          f"render.{field} = true")
    return array


def png(rgba: np.ndarray, compress_level: int = 6) -> bytes:
    """An RGBA PNG of (H, W, 4) uint8 (8-bit) or uint16 (16-bit) samples.  pypng writes the
    file (signature, IHDR, chunks, CRCs); the rows are filtered here, with PNG's "sub" filter
    on every row, in numpy: Pillow picks a filter per row (about twice as slow, and the service's
    replies promise sub rows) and pypng filters none (larger, and slow per sample)."""
    import png as pypng

    h, w, _ = rgba.shape
    size = rgba.dtype.itemsize
    data = np.ascontiguousarray(rgba, f">u{size}").view(np.uint8).reshape(h, -1)
    bpp = 4 * size
    rows = np.empty((h, 1 + data.shape[1]), np.uint8)
    rows[:, 0] = 1  # sub: each byte minus the same byte of the pixel to its left, modulo 256
    rows[:, 1:1 + bpp] = data[:, :bpp]
    np.subtract(data[:, bpp:], data[:, :-bpp], out=rows[:, 1 + bpp:])
    buf = io.BytesIO()
    pypng.Writer(w, h, bitdepth=8 * size, greyscale=False, alpha=True).write_preamble(buf)
    pypng.write_chunk(buf, b"IDAT", zlib.compress(rows.tobytes(), compress_level))
    pypng.write_chunk(buf, b"IEND")
    return buf.getvalue()


def npy(array: np.ndarray) -> bytes:
    buf = io.BytesIO()
    np.save(buf, array, allow_pickle=False)
    return buf.getvalue()


def png8_pillow(rgba: np.ndarray) -> bytes:
    """An 8-bit RGBA PNG by Pillow, as files have always been written (so goldens and other
    saved images regenerate byte for byte)."""
    from PIL import Image as PILImage

    buf = io.BytesIO()
    PILImage.fromarray(np.asarray(rgba, np.uint8), "RGBA").save(buf, format="PNG")
    return buf.getvalue()


def encode(img: Encodable, fmt: str, output: str = "srgb",
           compress_level: int | None = None) -> bytes:
    """``img`` as a file in format ``fmt`` (a :data:`FORMATS` name).  ``output`` is the scene's
    (``srgb`` or ``linear``): how png16 encodes the float colour (the 8-bit colour is already
    encoded).  ``compress_level``: zlib's, for the PNG formats; None (files): 8-bit by Pillow,
    16-bit at level 6; a level (the service's replies): :func:`png`'s sub-filtered rows."""
    if fmt == "png":
        if compress_level is None:
            return png8_pillow(img.color)
        return png(np.asarray(img.color, np.uint8), compress_level)
    if fmt == "png16":
        level = 6 if compress_level is None else compress_level
        return png(to_16bit(_needs(img.hdr, fmt, "hdr"), output), level)
    if fmt == "hdr":
        return npy(_needs(img.hdr, fmt, "hdr"))
    if fmt == "depth":
        return npy(_needs(img.depth, fmt, "depth"))
    if fmt == "rgba8":
        return npy(img.color)
    raise FormatError(f"unknown format {fmt!r}: use one of {_allowed()}")
