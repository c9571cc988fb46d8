"""The image file formats, in one place: ``Image.save``, ``wgpu-shade render -o`` and the
service's ``/render?format=`` all encode through :func:`encode`, so each can write every format.

PNG: 8-bit files by Pillow; 16-bit (Pillow cannot write 16-bit colour) and the service's
replies by pypng, from rows filtered here; ``.npy`` by numpy; JPEG and WebP (previews: RGB, the
alpha composited over the scene's background) by Pillow; OpenEXR (linear RGBA in half or float,
and a ``Z`` channel of eye-space depth when depth was rendered) by the ``openexr`` package (the
``exr`` extra).  A format needs what it encodes: ``png16``, ``hdr`` and the EXRs the float colour
(``render.hdr``), ``depth`` and ``eye_depth`` the depth image (``render.depth``); ``eye_depth``
and an EXR's ``Z`` also the camera (an image knows the scene it was rendered from)."""

from __future__ import annotations

import io
import zlib
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Protocol

import numpy as np


class Encodable(Protocol):
    """What is encoded: :class:`wgpu_shade.image.Image` (named structurally, since image.py
    imports this module for ``Image.save``).  ``scene``: the (prepared) scene it was rendered
    from, or None: its ``camera`` turns window depth into eye depth, its ``background`` is what
    JPEG and WebP composite the alpha over."""

    color: np.ndarray
    hdr: np.ndarray | None
    depth: np.ndarray | None
    scene: Any


@dataclass(frozen=True)
class Format:
    media_type: str
    suffix: str
    doc: str
    aliases: tuple[str, ...] = ()  # other suffixes it writes (.jpeg)

    @property
    def suffixes(self) -> tuple[str, ...]:
        return (self.suffix, *self.aliases)


FORMATS: dict[str, Format] = {
    "png": Format("image/png", ".png", "8-bit RGBA"),
    "png16": Format("image/png", ".png", "16-bit RGBA from the float colour"),
    "hdr": Format("application/x-npy", ".npy", "float32 RGBA .npy, linear, unclamped"),
    "depth": Format("application/x-npy", ".npy", "float32 .npy, window depth in [0, 1]"),
    "rgba8": Format("application/x-npy", ".npy", "uint8 RGBA .npy, the 8-bit colour"),
    "eye_depth": Format("application/x-npy", ".npy", "float32 .npy, linear eye-space depth "
                        "(distance in front of the camera, scene units; inf where nothing was "
                        "drawn)"),
    "exr": Format("image/x-exr", ".exr", "OpenEXR, linear RGBA half floats, unclamped (+ Z: "
                  "eye-space depth, float, when depth was rendered)"),
    "exr32": Format("image/x-exr", ".exr", "OpenEXR as exr, RGBA in 32-bit floats"),
    "jpeg": Format("image/jpeg", ".jpg", "8-bit RGB JPEG (quality 90), alpha composited over "
                   "the background: previews", (".jpeg",)),
    "webp": Format("image/webp", ".webp", "8-bit RGB WebP (lossless), alpha composited over "
                   "the background: previews"),
}
# what a file name means (.npy: the float colour when the image has it, else rgba8); the longer
# names first: x.depth.npy is depth, x.eye_depth.npy eye depth
BY_SUFFIX = {".eye_depth.npy": "eye_depth", ".depth.npy": "depth", ".png": "png", ".npy": "hdr",
             ".exr": "exr", ".jpg": "jpeg", ".jpeg": "jpeg", ".webp": "webp"}
JPEG_QUALITY = 90


class FormatError(ValueError):
    """An unknown format or file suffix, or a format the image lacks the data for."""


def _allowed() -> str:
    return ", ".join(f"{name} ({'/'.join(f.suffixes)})" for name, f in FORMATS.items())


def _by_name(name: str) -> str | None:
    lower = name.lower()
    return next((fmt for end, fmt in BY_SUFFIX.items() if lower.endswith(end)), None)


def format_for(path: str | Path, fmt: str | None = None, has_hdr: bool = True) -> str:
    """The format to write ``path`` in: ``fmt`` if given (checked against the suffix), else the
    name's (``.png`` -> png; ``.depth.npy`` -> depth; ``.eye_depth.npy`` -> eye_depth; ``.npy``
    -> hdr, or rgba8 when ``has_hdr`` is false; ``.exr``, ``.jpg``, ``.webp``)."""
    name = Path(path).name
    suffix = Path(path).suffix.lower()
    if fmt is not None:
        if fmt not in FORMATS:
            raise FormatError(f"unknown format {fmt!r}: use one of {_allowed()}")
        if suffix not in FORMATS[fmt].suffixes:
            raise FormatError(f"format {fmt} writes {'/'.join(FORMATS[fmt].suffixes)} files, "
                              f"not {name!r}")
        return fmt
    fmt = _by_name(name)
    if fmt is None:
        ends = sorted({e for e in BY_SUFFIX if e.count(".") == 1})
        raise FormatError(f"cannot tell the format of {name!r}: name a {', '.join(ends)} file "
                          f"(formats: {_allowed()})")
    return fmt if fmt != "hdr" or has_hdr else "rgba8"


def needs(fmt: str) -> set[str]:
    """What a render must also return for ``fmt``: {"hdr"}, {"depth"} or nothing."""
    if fmt in ("png16", "hdr", "exr", "exr32"):
        return {"hdr"}
    return {"depth"} if fmt in ("depth", "eye_depth") else set()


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


def eye_depth(depth: np.ndarray, camera: Any) -> np.ndarray:
    """Window depth (OpenGL's, 0 at near, 1 at far) -> the eye-space distance in front of the
    camera (float32, scene units), inf where nothing was drawn (depth 1).  Perspective: window
    depth is f(z − n) / (z (f − n)), so z = f n / (f − d (f − n)); orthographic: linear."""
    d = np.asarray(depth, np.float64)
    n, f = float(camera.near), float(camera.far)
    if camera.projection == "orthographic":
        z = n + d * (f - n)
    else:
        with np.errstate(divide="ignore"):
            z = f * n / (f - d * (f - n))
    return np.where(d >= 1.0, np.inf, z).astype(np.float32)


def _camera(img: Encodable, fmt: str) -> Any:
    scene = getattr(img, "scene", None)
    if scene is None:
        raise FormatError(f"format {fmt} needs the camera the image was rendered with (an "
                          f"image from Renderer.render or render_reference has it)")
    return scene.camera


def _background_8bit(img: Encodable, output: str) -> np.ndarray:
    """The scene's background colour, encoded as the 8-bit colour is (opaque black without a
    scene: the standard profile's)."""
    scene = getattr(img, "scene", None)
    bg = (0.0, 0.0, 0.0, 1.0) if scene is None else scene.background
    return to_8bit(np.asarray(bg, np.float64), output)


def composite_rgb(img: Encodable, output: str = "srgb") -> np.ndarray:
    """(H, W, 3) uint8: the 8-bit colour over the background by its alpha (straight alpha,
    in the stored encoding, as a viewer shows a PNG over a page)."""
    c = np.asarray(img.color, np.float64)
    a = c[..., 3:] / 255.0
    bg = _background_8bit(img, output)[:3].astype(np.float64)
    return np.floor(c[..., :3] * a + bg * (1.0 - a) + 0.5).astype(np.uint8)


def pillow_rgb(rgb: np.ndarray, fmt: str) -> bytes:
    from PIL import Image as PILImage

    buf = io.BytesIO()
    pil = PILImage.fromarray(np.asarray(rgb, np.uint8), "RGB")
    if fmt == "jpeg":
        pil.save(buf, format="JPEG", quality=JPEG_QUALITY)
    else:
        pil.save(buf, format="WEBP", lossless=True)
    return buf.getvalue()


def exr(img: Encodable, fmt: str) -> bytes:
    """An OpenEXR file (ZIP-compressed scanlines): RGBA linear, half (exr) or float (exr32);
    Z (float) the eye-space depth when the image has depth."""
    try:
        import OpenEXR
    except ImportError:
        raise FormatError("EXR files need the openexr package: pip install "
                          "'wgpu-shade[exr]'") from None
    dtype = np.float16 if fmt == "exr" else np.float32
    channels = {"RGBA": np.ascontiguousarray(_needs(img.hdr, fmt, "hdr"), dtype)}
    if img.depth is not None:
        channels["Z"] = eye_depth(img.depth, _camera(img, fmt))
    header = {"compression": OpenEXR.ZIP_COMPRESSION, "type": OpenEXR.scanlineimage}
    buf = io.BytesIO()
    OpenEXR.File(header, channels).write(buf)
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
    if fmt == "eye_depth":
        return npy(eye_depth(_needs(img.depth, fmt, "depth"), _camera(img, fmt)))
    if fmt in ("exr", "exr32"):
        return exr(img, fmt)
    if fmt in ("jpeg", "webp"):
        return pillow_rgb(composite_rgb(img, output), fmt)
    raise FormatError(f"unknown format {fmt!r}: use one of {_allowed()}")
