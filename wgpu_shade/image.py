"""The rendered image and its encodings."""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

# the transfer functions live with the encoders; the renderers and assets import them from here
from .encode import encode, format_for, srgb_encode, to_8bit, to_16bit

__all__ = ["Image", "srgb_encode", "to_8bit", "to_16bit"]


@dataclass
class Image:
    """``color``: (H, W, 4) uint8, row 0 at the top, encoded as the scene's ``output`` says.
    ``hdr``: (H, W, 4) float linear colour, unclamped (when asked for, always from the reference).
    ``depth``: (H, W) window depth in [0, 1], 1 where nothing was drawn (when asked for).
    ``info``: adapter, shader variant, timings in ms."""

    color: np.ndarray
    hdr: np.ndarray | None = None
    depth: np.ndarray | None = None
    info: dict = field(default_factory=dict)

    @property
    def height(self) -> int:
        return self.color.shape[0]

    @property
    def width(self) -> int:
        return self.color.shape[1]

    def save(self, path: str | Path, format: str | None = None, output: str = "srgb") -> Path:
        """Writes the image in ``format`` (a name in :data:`wgpu_shade.encode.FORMATS`), by
        default the suffix's: ``.png`` an 8-bit RGBA PNG of ``color``, ``.npy`` the float colour
        if there is one, else ``color`` (rgba8).  ``output`` (the scene's) is how ``png16``
        encodes the float colour.  Raises :class:`~wgpu_shade.encode.FormatError` for an
        unknown format or suffix, or a format whose data the image lacks."""
        path = Path(path)
        data = encode(self, format_for(path, format, self.hdr is not None), output)
        path.write_bytes(data)
        return path
