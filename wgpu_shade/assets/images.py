"""Images before they are decoded: the side limit and the texel budget of a render, both
checked from an image's header (PIL opens lazily), so a decompression bomb is refused before
its pixels exist.  textures.py (diffuse and alpha textures) and gltf.py (metallic-roughness
textures) decode nothing without :func:`check_size`."""

from __future__ import annotations

import contextlib
import contextvars
import io

from ..scene import SceneError

MAX_TEXTURE_SIDE = 8192


def check_size(img, where: str) -> None:
    """A side limit from the image's header (``img`` opened, not decoded), and the texel
    budget of the render (see :func:`texel_budget`)."""
    w, h = img.size
    if not (1 <= w <= MAX_TEXTURE_SIDE and 1 <= h <= MAX_TEXTURE_SIDE):
        raise SceneError(f"{where}: texture is {w}x{h} (allowed 1..{MAX_TEXTURE_SIDE} a side)")
    charge_texels(w * h, where)


class TexelBudgetError(SceneError):
    """The images a render decodes hold more texels than its ``max_texels``."""

    def __init__(self, where: str, texels: int, total: int, limit: int) -> None:
        super().__init__(f"{where}: decoding this texture ({texels} texels) would make the "
                         f"render's decoded texels {total}, over max_texels ({limit}; "
                         f"allowed 1..{limit} texels a render)")
        self.limit_name, self.value, self.limit = "max_texels", total, limit


class Scope:
    """One render's texel budget, what it has decoded, and its memo."""

    def __init__(self, max_texels: int | None) -> None:
        self.max_texels, self.used = max_texels, 0
        self.memo: dict = {}  # what this render has made (textures.load), whatever the caches


_SCOPE: contextvars.ContextVar[Scope | None] = contextvars.ContextVar("render_scope",
                                                                      default=None)


@contextlib.contextmanager
def texel_budget(max_texels: int | None):
    """One render's scope: within it, the images decoded (diffuse, alpha and metallic-roughness
    textures) may hold ``max_texels`` texels in all (None: no budget; the check is made from each
    image's header, before it is decoded, and raises :class:`TexelBudgetError`), and a texture
    is decoded once however often the render asks for it (:func:`render_memo`)."""
    scope = Scope(None if max_texels is None else int(max_texels))
    token = _SCOPE.set(scope)
    try:
        yield scope
    finally:
        _SCOPE.reset(token)


def render_memo() -> dict | None:
    """The current render's own memo of textures (None outside :func:`texel_budget`)."""
    scope = _SCOPE.get()
    return None if scope is None else scope.memo


@contextlib.contextmanager
def measured():
    """Counts the texels decoded inside it (``[n]`` once it ends), in the current render's scope
    or, outside any, in a scope of its own: what a cached expansion decoded is charged again on
    every hit (:func:`charge_texels`), so a cache filled by the service's checks or an earlier
    render does not make a render's budget forget the images behind it."""
    scope, out = _SCOPE.get(), [0]
    if scope is None:
        with texel_budget(None) as own:
            yield out
            out[0] = own.used
    else:
        start = scope.used
        yield out
        out[0] = scope.used - start


def charge_texels(n: int, where: str) -> None:
    scope = _SCOPE.get()
    if scope is None:
        return
    if scope.max_texels is not None and scope.used + n > scope.max_texels:
        raise TexelBudgetError(where, n, scope.used + n, scope.max_texels)
    scope.used += n


TRIM_AFTER_TEXELS = 1 << 22  # a render that decoded this many texels gives freed memory back


def reopened(img):
    """A fresh, undecoded copy of an opened image whose bytes are in memory (trimesh's images
    of a glTF file): decoding it leaves the cached file's image undecoded, so the pixels go
    when the texture is made."""
    from PIL import Image as PILImage

    fp = getattr(img, "fp", None)
    if hasattr(fp, "getvalue"):  # the encoded bytes, not the pixels: a cheap copy
        return PILImage.open(io.BytesIO(fp.getvalue()))
    return img
