"""The rendered image and its encodings."""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path

import numpy as np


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

    def save(self, path: str | Path) -> Path:
        """PNG (RGBA 8-bit) of ``color``; ``.npy`` saves the float colour if there is one."""
        path = Path(path)
        if path.suffix == ".npy":
            np.save(path, self.hdr if self.hdr is not None else self.color)
            return path
        from PIL import Image as PILImage

        PILImage.fromarray(self.color, "RGBA").save(path)
        return path
