"""Diffuse textures: one RGBA image per material, its mip chain, and the sampling rule both
renderers follow.

* A material's ``diffuse_texture`` gives rgb and alpha, its ``alpha_texture`` (MTL ``map_d``)
  one more alpha factor: its alpha channel if it has one, else its first (grey) channel,
  resampled (bilinear, PIL) to the diffuse texture's size.  The two become one RGBA image.
* Colour is sRGB-encoded (8-bit PNG/JPEG convention) and decoded to linear light before any
  filtering; alpha is linear.  The mip chain is made here, in float64 linear light, by 2×2
  box filtering (odd sizes: the last row / column repeated), each level re-encoded to 8-bit
  sRGB; the float64 values flow through the levels a band of rows at a time, so only the
  8-bit levels are ever held whole.  The GPU gets these 8-bit levels in an rgba8unorm-srgb
  texture; the reference decodes the very same levels, so both filter the same data.
* Rows are stored bottom row first, so texture coordinate (u, v) = (0, 0) is the image's
  lower-left corner, as in OBJ and OpenGL (glTF's top-left origin is flipped by the loader).
* Sampling is trilinear with repeat wrapping, as the GPU's sampler: λ = log2 ρ with
  ρ = max(|∂(u·W, v·H)/∂x|, |∂(u·W, v·H)/∂y|) from window-space derivatives, clamped to
  [0, levels − 1]; bilinear on levels ⌊λ⌋ and ⌊λ⌋ + 1, mixed by λ − ⌊λ⌋ (λ <= 0: level 0,
  bilinear, the magnification filter).

A reference ``"<file>.glb#<n>"`` names image n embedded in a glTF file (see gltf.py).

Bounds: an image's size is read from its header and checked (MAX_TEXTURE_SIDE, and a render's
``max_texels``, images.py) before it is decoded; it is converted to RGBA a band of rows at a
time; decoded textures are cached within a byte and an entry budget (:data:`CACHE`).
"""

from __future__ import annotations

import functools
import hashlib
import re

import numpy as np

from ..colorimetry import srgb_decode
from ..image import srgb_encode
from ..memory import LruCache, MiB
from ..scene import Material, Mesh, SceneError
from ..scene.paths import resolve, scrub, shown
from .cache import register
from .gltf import embedded_image
from .images import (
    MAX_TEXTURE_SIDE,
    TexelBudgetError,
    check_size,
    render_memo,
    reopened,
    texel_budget,
)

__all__ = ["CACHE", "MAX_TEXTURE_SIDE", "Texture", "TexelBudgetError", "check_size", "load",
           "lod", "mip_chain", "sample", "texel_budget"]
# decoded textures (their 8-bit mip chains), by file stamps: bytes of the levels, then entries
CACHE = register(LruCache("textures", 256 * MiB, 32, lambda t: t.nbytes))


class Texture:
    """``levels``: (h, w, 4) uint8 mip levels, sRGB colour + linear alpha, bottom row first;
    ``key``: their content hash (GPU textures are shared by it)."""

    def __init__(self, key: str, levels: list[np.ndarray]):
        self.key, self.levels = key, levels
        self.min_alpha = float(levels[0][..., 3].min()) / 255.0
        self.nbytes = sum(lv.nbytes for lv in levels)
        h, w = levels[0].shape[:2]
        self.size = (w, h)  # (plain attributes: the GPU side reads them, calling nothing)

    @functools.cached_property
    def linear(self) -> list[np.ndarray]:
        """The same levels decoded to float64 (the reference samples these)."""
        return [_decoded(lv) for lv in self.levels]


def _level_shapes(h: int, w: int) -> list[tuple[int, int]]:
    out = [(h, w)]
    while h > 1 or w > 1:  # an odd side > 1 is padded (last row / column repeated), halved
        h, w = (h + 1) // 2 if h > 1 else 1, (w + 1) // 2 if w > 1 else 1
        out.append((h, w))
    return out


def _encode8(lin: np.ndarray) -> np.ndarray:
    enc = lin.copy()
    enc[..., :3] = srgb_encode(enc[..., :3])
    return np.floor(enc * 255.0 + 0.5).astype(np.uint8)


def _halve(rows: np.ndarray, in_h: int, in_w: int) -> np.ndarray:
    """2×2 box filter of an even band of rows of a level (in_h × in_w; in_h = 1: rows kept)."""
    if in_w % 2 and in_w > 1:
        rows = np.concatenate([rows, rows[:, -1:]], 1)
    h = max(rows.shape[0] // 2, 1) if in_h > 1 else rows.shape[0]
    w = max(rows.shape[1] // 2, 1)
    return rows.reshape(h, rows.shape[0] // h, w, rows.shape[1] // w, 4).mean((1, 3))


MIP_BAND_TEXELS = 1 << 18  # level-0 texels a band of the mip chain reads at once


def mip_chain(rgba8: np.ndarray, band_texels: int = MIP_BAND_TEXELS) -> list[np.ndarray]:
    """8-bit levels down to 1×1 from an 8-bit (h, w, 4) image (see the module docstring).

    The float64 linear values are never held for a whole level: level 0 is decoded a band of
    rows at a time (about ``band_texels`` texels) and each level's rows flow to the next as
    they are made, each level keeping at most one row back for its next pair, so the memory
    beyond the 8-bit levels is a few bands, whatever the image's size.  The arithmetic is the
    whole-image chain's, element for element (the same sums in the same order), so the levels
    are the same bytes."""
    shapes = _level_shapes(*rgba8.shape[:2])
    levels = [rgba8] + [np.empty((h, w, 4), np.uint8) for h, w in shapes[1:]]
    held: list[np.ndarray | None] = [None] * len(shapes)  # a row kept back for the next pair
    done = [0] * len(shapes)  # rows of each level made so far
    band = max(2, 2 * (band_texels // (2 * rgba8.shape[1])))
    for y in range(0, rgba8.shape[0], band):
        lin = rgba8[y:y + band].astype(np.float64) / 255.0
        lin[..., :3] = srgb_decode(lin[..., :3])
        _flow(lin, shapes, levels, held, done)
    return levels


def _flow(rows: np.ndarray, shapes: list, levels: list, held: list, done: list) -> None:
    """Linear rows of level 0, in order, through the levels below it (a loop, not a recursive
    closure: that would be a reference cycle holding the levels until the collector ran)."""
    k = 0
    while True:
        if k:
            levels[k][done[k]:done[k] + len(rows)] = _encode8(rows)
        done[k] += len(rows)
        if k + 1 == len(shapes):
            return
        in_h, in_w = shapes[k]
        if held[k] is not None:
            rows, held[k] = np.concatenate([held[k], rows], 0), None
        if in_h > 1 and len(rows) % 2:
            if done[k] == in_h:  # the level's last row, odd: repeated
                rows = np.concatenate([rows, rows[-1:]], 0)
            else:
                held[k], rows = rows[-1:], rows[:-1]
        if not len(rows):
            return
        rows, k = _halve(rows, in_h, in_w), k + 1


def _decoded(level: np.ndarray) -> np.ndarray:
    out = level.astype(np.float64) / 255.0
    out[..., :3] = srgb_decode(out[..., :3])
    return out


_EMBEDDED = re.compile(r"(.*?\.(?:glb|gltf))#(.*)", re.I | re.S)


def _split(ref: str) -> tuple[str, str]:
    """(file, embedded geometry name or "")."""
    m = _EMBEDDED.fullmatch(ref)
    return (m.group(1), m.group(2)) if m else (ref, "")


def _pil_of(ref: str, base_dir: str | None, where: str):
    """The PIL image a texture reference names (a file, or an image inside a glTF file),
    opened, its size checked from the header; not decoded yet."""
    from PIL import Image as PILImage

    name, index = _split(ref)
    p = resolve(name, base_dir, where)
    if not p.is_file():
        raise SceneError(f"{where}: texture file not found: {shown(ref, base_dir)}")
    try:  # an embedded image too: trimesh hands it over undecoded
        img = reopened(embedded_image(p, index, where)) if index else PILImage.open(p)
    except SceneError:
        raise
    except Exception as e:  # PIL raises many kinds
        raise SceneError(f"{where}: cannot read texture {shown(ref, base_dir)}: "
                         f"{scrub(str(e), base_dir)}") from None
    check_size(img, where)  # from the header, before decoding (no decompression bombs)
    return img


def _stamp(ref: str | None, base_dir: str | None):
    if ref is None:
        return None
    p = resolve(_split(ref)[0], base_dir, "texture")
    try:
        st = p.stat()
    except OSError:
        return (str(p), ref)
    return (str(p.resolve()), ref, st.st_mtime_ns, st.st_size)


DECODE_BAND_BYTES = 4 << 20  # rows of the image converted to RGBA at once


def decode_rgba(img, where: str, name: str = "", base_dir: str | None = None) -> np.ndarray:
    """(h, w, 4) uint8 RGBA of an opened image, bottom row first, converted a band of rows at a
    time (the decoded image in its own mode, and this array, are all it holds)."""
    try:
        img.load()
    except Exception as e:  # PIL raises many kinds
        raise SceneError(f"{where}: cannot read texture {shown(name, base_dir)}: "
                         f"{scrub(str(e), base_dir)}") from None
    w, h = img.size
    out = np.empty((h, w, 4), np.uint8)
    step = max(1, DECODE_BAND_BYTES // (4 * w))
    for y in range(0, h, step):
        y1 = min(y + step, h)
        band = img.crop((0, y, w, y1))
        band = np.asarray(band if band.mode == "RGBA" else band.convert("RGBA"), np.uint8)
        out[h - y1:h - y] = band[::-1]
    return out


def _alpha_band(material: Material, base_dir: str | None, where: str, size: tuple[int, int]
                | None) -> np.ndarray:
    """The alpha texture's factor, (h, w) uint16, bottom row first, at ``size`` (w, h; None:
    its own)."""
    from PIL import Image as PILImage

    img = _pil_of(material.alpha_texture, base_dir, where)
    try:
        img.load()
    except Exception as e:  # PIL raises many kinds
        raise SceneError(f"{where}: cannot read texture {shown(material.alpha_texture, base_dir)}"
                         f": {scrub(str(e), base_dir)}") from None
    band = img.getchannel("A") if "A" in img.getbands() else img.convert("RGB").getchannel(0)
    del img
    if size is not None and band.size != size:
        band = band.resize(size, PILImage.Resampling.BILINEAR)
    return np.asarray(band, np.uint16)[::-1]


def _digest(rgba: np.ndarray) -> str:
    digest = hashlib.blake2b(memoryview(rgba).cast("B"), digest_size=12)
    digest.update(repr(rgba.shape).encode())
    return digest.hexdigest()


def load(material: Material, base_dir: str | None, where: str = "material") -> Texture:
    """The material's texture (a 1×1 white one when it names none), cached by file stamps (and
    within a render, whatever the cache keeps, in the render's memo)."""
    key = (_stamp(material.diffuse_texture, base_dir), _stamp(material.alpha_texture, base_dir))
    memo = render_memo()
    hit = memo.get(key) if memo is not None else None
    if hit is None:
        hit = CACHE.get(key)
    if hit is not None:
        if memo is not None:
            memo[key] = hit
        return hit
    if material.diffuse_texture is not None:
        where_d = f"{where}.diffuse_texture"
        rgba = decode_rgba(_pil_of(material.diffuse_texture, base_dir, where_d), where_d,
                           material.diffuse_texture, base_dir)
    else:
        rgba = np.full((1, 1, 4), 255, np.uint8)
    if material.alpha_texture is not None:
        size = None if material.diffuse_texture is None else (rgba.shape[1], rgba.shape[0])
        a = _alpha_band(material, base_dir, f"{where}.alpha_texture", size)
        if material.diffuse_texture is None:
            rgba = np.full((*a.shape, 4), 255, np.uint8)
        rgba[..., 3] = (rgba[..., 3].astype(np.uint16) * a + 127) // 255
    digest = _digest(rgba)
    tex = next((t for t in CACHE.values() if t.key == digest), None)
    if tex is None:  # same pixels under another name (glTF files repeat their images)
        tex = Texture(digest, mip_chain(rgba))
    if memo is not None:
        memo[key] = tex
    return CACHE.put(key, tex)


# -- which meshes need it ----------------------------------------------------------------------

def uses_map(material: Material) -> bool:
    """Drawn with the texture shaders: a texture, or alpha_mode mask (a per-fragment test)."""
    return (material.diffuse_texture is not None or material.alpha_texture is not None
            or material.alpha_mode == "mask")


def material_path(mesh: Mesh, index: int) -> str:
    """Where an error about mesh ``index``'s (front) material points: the ``materials`` entry
    it names, or the mesh's inline material."""
    if isinstance(mesh.material, str):
        return f"materials.{mesh.material}"
    return f"meshes.{index}.material"


def pair_material(front: Material, back: Material, mesh: int) -> Material | None:
    """The material whose texture mesh ``mesh``, with these front and back materials, samples
    (the front; a back material must agree), or None when it uses no texture shaders."""
    if not (uses_map(front) or (back is not front and uses_map(back))):
        return None
    if (front.diffuse_texture, front.alpha_texture) != (back.diffuse_texture, back.alpha_texture):
        raise SceneError(f"meshes.{mesh}.back_material: its texture must be the front material's "
                         f"(one texture a mesh; got {back.diffuse_texture!r} and "
                         f"{front.diffuse_texture!r})")
    return front


# -- the reference's sampler -------------------------------------------------------------------

def _bilinear(level: np.ndarray, uv: np.ndarray) -> np.ndarray:
    h, w = level.shape[:2]
    x, y = uv[:, 0] * w - 0.5, uv[:, 1] * h - 0.5
    x0, y0 = np.floor(x), np.floor(y)
    fx, fy = (x - x0)[:, None], (y - y0)[:, None]
    i0, j0 = x0.astype(np.int64) % w, y0.astype(np.int64) % h
    i1, j1 = (i0 + 1) % w, (j0 + 1) % h
    top = level[j0, i0] * (1 - fx) + level[j0, i1] * fx
    bot = level[j1, i0] * (1 - fx) + level[j1, i1] * fx
    return top * (1 - fy) + bot * fy


def lod(tex: Texture, duv_dx: np.ndarray, duv_dy: np.ndarray) -> np.ndarray:
    """λ from window-space derivatives of (u, v), (k, 2) each."""
    size = np.array(tex.size, np.float64)
    rho = np.maximum(np.linalg.norm(duv_dx * size, axis=1), np.linalg.norm(duv_dy * size, axis=1))
    with np.errstate(divide="ignore"):
        return np.log2(rho)


def sample(tex: Texture, uv: np.ndarray, lam: np.ndarray) -> np.ndarray:
    """Trilinear, repeat-wrapped RGBA (linear colour) at (k, 2) uv and (k,) λ."""
    lam = np.clip(np.nan_to_num(lam, nan=0.0, neginf=0.0), 0.0, len(tex.linear) - 1)
    lo = np.floor(lam).astype(np.int64)
    f = (lam - lo)[:, None]
    out = np.zeros((len(uv), 4))
    for k in np.unique(lo):
        sel = lo == k
        a = _bilinear(tex.linear[k], uv[sel])
        if k + 1 < len(tex.linear):
            a = a * (1 - f[sel]) + _bilinear(tex.linear[k + 1], uv[sel]) * f[sel]
        out[sel] = a
    return out
