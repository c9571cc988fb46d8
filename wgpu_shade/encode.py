"""The image file formats, in one place: ``Image.save``, ``wgpu-shade render -o`` and the
service's ``/render?format=`` all encode through :func:`encode`, so each can write every format.
Each format is one :class:`Format` of :data:`FORMATS` (suffixes, media type, doc, encoder and
decoder); the CLI, the service and the client read that registry, so :func:`register_format`
is all a new format takes.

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
from collections.abc import Callable
from dataclasses import dataclass
from functools import partial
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


# (image, the format's name for its messages, the scene's output "srgb" / "linear", zlib's
# level: None for files, a level for the service's replies) -> the file's bytes
Encoder = Callable[[Encodable, str, str, int | None], bytes]
Decoder = Callable[[bytes], dict[str, np.ndarray]]  # a file's bytes -> Image fields by name


@dataclass(frozen=True)
class Format:
    """An output format, the one record every front end reads: ``Image.save`` and ``render -o``
    (``suffixes``, ``picks``), ``render --format`` (``doc``), the service's ``?format=`` and
    media types (``served``, ``media_type``), the client's :func:`decode` (``decoder``)."""

    name: str
    suffixes: tuple[str, ...]  # the file names it writes; the first is the default
    media_type: str
    doc: str
    encoder: Encoder
    decoder: Decoder
    picks: tuple[str, ...] = ()  # the name endings that choose it when no format is named
    needs: frozenset[str] = frozenset()  # what a render must also return: "hdr", "depth"
    served: bool = True  # offered by the service (and so the client)
    bytes_per_pixel: float = 20.0  # the encoded file at most (uncompressed; a batch's budget)

    def max_bytes(self, width: int, height: int) -> int:
        """What a file of this format of a ``width`` x ``height`` image takes at most (the
        batch driver's in-flight budget counts it before the item is rendered)."""
        return int(width * height * self.bytes_per_pixel) + HEADER_BYTES

    @property
    def suffix(self) -> str:
        return self.suffixes[0]


# THE registry: name -> Format, in the order every listing shows (filled at the end of this
# module).  Change it through register_format / unregister_format.
FORMATS: dict[str, Format] = {}
HEADER_BYTES = 1 << 16  # headers, metadata and a compressor's worst case over the raw pixels
JPEG_QUALITY = 90


class FormatError(ValueError):
    """An unknown format or file suffix, or a format the image lacks the data for."""


def _allowed() -> str:
    return ", ".join(f"{name} ({'/'.join(f.suffixes)})" for name, f in FORMATS.items())


def register_format(name: str, suffixes: tuple[str, ...], media_type: str, doc: str,
                    encoder: Encoder, decoder: Decoder, *, picks: tuple[str, ...] | None = None,
                    needs: frozenset[str] | set[str] = frozenset(), served: bool = True,
                    bytes_per_pixel: float = 20.0) -> Format:
    """Adds an output format to :data:`FORMATS`: every front end offers it from then on (the
    service and the CLI's parser: those made afterwards).  ``picks``: the name endings that choose
    it when no format is named (default: its ``suffixes``; where two formats pick one, the first
    registered wins, so ``.png`` stays png's); ``bytes_per_pixel``: what its file takes a pixel
    at most."""
    if name in FORMATS:
        raise ValueError(f"format {name!r} is registered already")
    ends = (*suffixes, *(picks or ()))
    if not suffixes or not all(e.startswith(".") and e == e.lower() for e in ends):
        raise ValueError(f"format {name!r}: suffixes are lower-case and start with a dot")
    fmt = Format(name, tuple(suffixes), media_type, doc, encoder, decoder,
                 tuple(suffixes if picks is None else picks), frozenset(needs), served,
                 bytes_per_pixel)
    FORMATS[name] = fmt
    return fmt


def unregister_format(name: str) -> Format:
    """Removes a format :func:`register_format` added (KeyError if there is none)."""
    return FORMATS.pop(name)


def by_suffix() -> dict[str, str]:
    """File-name ending -> the format it picks, longest first (``x.depth.npy`` is depth, not
    the ``.npy`` of hdr); an ending two formats pick is the first registered's."""
    table: dict[str, str] = {}
    for name, fmt in FORMATS.items():
        for end in fmt.picks:
            table.setdefault(end, name)
    return dict(sorted(table.items(), key=lambda item: -len(item[0])))


def served() -> tuple[str, ...]:
    """The formats the service offers (and the client asks for), now."""
    return tuple(name for name, fmt in FORMATS.items() if fmt.served)


def _by_name(name: str) -> str | None:
    lower = name.lower()
    return next((fmt for end, fmt in by_suffix().items() if lower.endswith(end)), None)


def _writes(name: str, fmt: Format) -> bool:
    """``name`` ends in one of the suffixes ``fmt`` writes (and is more than that suffix)."""
    lower = name.lower()
    return any(lower.endswith(s) and len(lower) > len(s) for s in fmt.suffixes)


def format_for(path: str | Path, fmt: str | None = None, has_hdr: bool = True) -> str:
    """The format to write ``path`` in: ``fmt`` if given (checked against the suffix), else the
    name's (``.png`` -> png; ``.depth.npy`` -> depth; ``.eye_depth.npy`` -> eye_depth; ``.npy``
    -> hdr, or rgba8 when ``has_hdr`` is false; ``.exr``, ``.jpg``, ``.webp``)."""
    name = Path(path).name
    if fmt is not None:
        if fmt not in FORMATS:
            raise FormatError(f"unknown format {fmt!r}: use one of {_allowed()}")
        if not _writes(name, FORMATS[fmt]):
            raise FormatError(f"format {fmt} writes {'/'.join(FORMATS[fmt].suffixes)} files, "
                              f"not {name!r}")
        return fmt
    fmt = _by_name(name)
    if fmt is None:
        ends = sorted({e for e in by_suffix() if e.count(".") == 1})
        raise FormatError(f"cannot tell the format of {name!r}: name a {', '.join(ends)} file "
                          f"(formats: {_allowed()})")
    return fmt if fmt != "hdr" or has_hdr else "rgba8"


def needs(fmt: str) -> set[str]:
    """What a render must also return for ``fmt``: {"hdr"}, {"depth"} or nothing."""
    return set(FORMATS[fmt].needs) if fmt in FORMATS else set()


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
    """An 8-bit RGBA PNG by Pillow: the bytes goldens and saved images are compared by (the
    same pixels always give the same file)."""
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
    if fmt not in FORMATS:
        raise FormatError(f"unknown format {fmt!r}: use one of {_allowed()}")
    return FORMATS[fmt].encoder(img, fmt, output, compress_level)


def decode(content: bytes, fmt: str) -> dict[str, np.ndarray]:
    """A ``fmt`` file's arrays, as Image fields: ``color`` (png, jpeg, webp), ``png16``,
    ``hdr`` (and ``eye_depth`` from an EXR's Z), ``depth``, ``eye_depth``, ``rgba8``.
    ``ValueError`` when ``content`` is not a ``fmt`` file (ImportError when the library that
    reads it is missing; FormatError, a ValueError, for an unknown format)."""
    if fmt not in FORMATS:
        raise FormatError(f"unknown format {fmt!r}: use one of {_allowed()}")
    try:
        return FORMATS[fmt].decoder(content)
    except ImportError:
        raise
    except Exception as e:  # PIL, pypng, OpenEXR and numpy each raise their own kinds
        raise ValueError(f"{len(content)} bytes could not be decoded as {fmt}") from e


# -- the encoders and decoders of the formats below ---------------------------------------------

def _png8(img: Encodable, fmt: str, output: str, level: int | None) -> bytes:
    if level is None:
        return png8_pillow(img.color)
    return png(np.asarray(img.color, np.uint8), level)


def _png16(img: Encodable, fmt: str, output: str, level: int | None) -> bytes:
    return png(to_16bit(_needs(img.hdr, fmt, "hdr"), output), 6 if level is None else level)


def _npy_of(field: str) -> Encoder:
    """The .npy of the image's ``field`` (hdr, depth), which the render must have returned."""
    return lambda img, fmt, output, level: npy(_needs(getattr(img, field), fmt, field))


def _eye_depth(img: Encodable, fmt: str, output: str, level: int | None) -> bytes:
    return npy(eye_depth(_needs(img.depth, fmt, "depth"), _camera(img, fmt)))


def _preview(img: Encodable, fmt: str, output: str, level: int | None) -> bytes:
    return pillow_rgb(composite_rgb(img, output), fmt)


def _read_pillow(content: bytes) -> dict[str, np.ndarray]:
    from PIL import Image as PILImage

    return {"color": np.asarray(PILImage.open(io.BytesIO(content)).convert("RGBA"))}


def _read_png16(content: bytes) -> dict[str, np.ndarray]:
    import png as pypng

    w, h, rows, _ = pypng.Reader(bytes=content).asDirect()
    return {"png16": np.vstack([np.asarray(r, np.uint16) for r in rows]).reshape(h, w, 4)}


def _read_exr(content: bytes) -> dict[str, np.ndarray]:
    import tempfile

    import OpenEXR

    with tempfile.NamedTemporaryFile(suffix=".exr") as f:  # OpenEXR.File reads a path
        f.write(content)
        f.flush()
        channels = OpenEXR.File(f.name).channels()
    out = {"hdr": np.asarray(channels["RGBA"].pixels, np.float32)}
    if "Z" in channels:
        out["eye_depth"] = np.asarray(channels["Z"].pixels, np.float32)
    return out


def _read_npy(content: bytes, field: str) -> dict[str, np.ndarray]:
    return {field: np.load(io.BytesIO(content), allow_pickle=False)}


# the built-in formats, in the order every listing shows them
_NPY = "application/x-npy"
register_format("png", (".png",), "image/png", "8-bit RGBA", _png8, _read_pillow,
                bytes_per_pixel=4)
register_format("png16", (".png",), "image/png", "16-bit RGBA from the float colour", _png16,
                _read_png16, picks=(), needs={"hdr"}, bytes_per_pixel=8)
register_format("hdr", (".npy",), _NPY, "float32 RGBA .npy, linear, unclamped", _npy_of("hdr"),
                partial(_read_npy, field="hdr"), needs={"hdr"}, bytes_per_pixel=16)
register_format("depth", (".npy",), _NPY, "float32 .npy, window depth in [0, 1]",
                _npy_of("depth"), partial(_read_npy, field="depth"), picks=(".depth.npy",),
                needs={"depth"}, bytes_per_pixel=4)
# what a .npy name means for an image without the float colour (format_for); not served
register_format("rgba8", (".npy",), _NPY, "uint8 RGBA .npy, the 8-bit colour",
                lambda img, fmt, output, level: npy(img.color),
                partial(_read_npy, field="rgba8"), picks=(), served=False, bytes_per_pixel=4)
register_format("eye_depth", (".npy",), _NPY, "float32 .npy, linear eye-space depth (distance "
                "in front of the camera, scene units; inf where nothing was drawn)", _eye_depth,
                partial(_read_npy, field="eye_depth"), picks=(".eye_depth.npy",),
                needs={"depth"}, bytes_per_pixel=4)
register_format("exr", (".exr",), "image/x-exr", "OpenEXR, linear RGBA half floats, unclamped "
                "(+ Z: eye-space depth, float, when depth was rendered)",
                lambda img, fmt, output, level: exr(img, fmt), _read_exr, needs={"hdr"},
                bytes_per_pixel=12)  # half RGBA, float Z
register_format("exr32", (".exr",), "image/x-exr", "OpenEXR as exr, RGBA in 32-bit floats",
                lambda img, fmt, output, level: exr(img, fmt), _read_exr, picks=(),
                needs={"hdr"}, bytes_per_pixel=20)
register_format("jpeg", (".jpg", ".jpeg"), "image/jpeg", "8-bit RGB JPEG (quality 90), alpha "
                "composited over the background: previews", _preview, _read_pillow,
                bytes_per_pixel=3)
register_format("webp", (".webp",), "image/webp", "8-bit RGB WebP (lossless), alpha composited "
                "over the background: previews", _preview, _read_pillow, bytes_per_pixel=4)
