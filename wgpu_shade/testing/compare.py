"""Image against golden, in 8-bit units (LSB): the figures a failure states and the heat map of
|difference| it writes.  Pure numpy: no renderer, no pytest."""

from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path

import numpy as np
from PIL import Image as PILImage

from ..api import Image


@dataclass(frozen=True)
class Tolerance:
    """A result passes when at most ``max_share`` of its pixels differ from the golden by more
    than ``max_lsb`` in some channel, or (with ``min_psnr``) when its PSNR reaches that."""

    max_lsb: int = 2
    min_psnr: float | None = None
    max_share: float = 0.0

    def __post_init__(self) -> None:
        if isinstance(self.max_lsb, bool) or not isinstance(self.max_lsb, int) \
                or not 0 <= self.max_lsb <= 255:
            raise ValueError(f"max_lsb must be an integer in 0..255 (got {self.max_lsb!r})")
        if self.min_psnr is not None and not (isinstance(self.min_psnr, int | float)
                                              and 0 < self.min_psnr < math.inf):
            raise ValueError(f"min_psnr must be None or a number of dB > 0 "
                             f"(got {self.min_psnr!r})")
        if not (isinstance(self.max_share, int | float) and 0.0 <= self.max_share <= 1.0):
            raise ValueError(f"max_share must be a share of pixels in 0..1 "
                             f"(got {self.max_share!r})")


@dataclass(frozen=True)
class Comparison:
    """``diff``: (H, W) int, the largest |difference| over the channels of each pixel."""

    max_lsb: int
    rmse: float  # over every channel value, in LSB
    psnr: float  # dB; inf when identical
    diff: np.ndarray

    def share_over(self, lsb: int) -> float:
        """The share of pixels that differ by more than ``lsb`` in some channel."""
        return float(np.mean(self.diff > lsb))

    def passes(self, tol: Tolerance) -> bool:
        if self.share_over(tol.max_lsb) <= tol.max_share:
            return True
        return tol.min_psnr is not None and self.psnr >= tol.min_psnr

    def describe(self, tol: Tolerance) -> str:
        psnr = "inf" if math.isinf(self.psnr) else f"{self.psnr:.2f}"
        need = "" if tol.min_psnr is None else f" (passes at >= {tol.min_psnr:g} dB)"
        return (f"max {self.max_lsb} LSB, RMSE {self.rmse:.3f} LSB, PSNR {psnr} dB{need}, "
                f"{100 * self.share_over(tol.max_lsb):.3f}% of pixels over {tol.max_lsb} LSB "
                f"(allowed {100 * tol.max_share:.3f}%)")


def as_array(img: Image | np.ndarray | str | Path) -> np.ndarray:
    """A rendered Image's colour, an (H, W[, C]) uint8 array, or a PNG file, as uint8 (H, W, C)."""
    if isinstance(img, Image):
        arr = img.color
    elif isinstance(img, str | Path):
        arr = np.asarray(PILImage.open(img))
    elif isinstance(img, np.ndarray):
        arr = img
    else:
        raise TypeError(f"img must be a wgpu_shade Image, a uint8 array or a PNG path "
                        f"(got {type(img).__name__})")
    if arr.dtype != np.uint8 or arr.ndim not in (2, 3) or (arr.ndim == 3
                                                          and arr.shape[2] not in (1, 3, 4)):
        raise ValueError(f"img must be uint8 (H, W) or (H, W, 1|3|4) (got {arr.dtype} "
                         f"{arr.shape})")
    return arr if arr.ndim == 3 else arr[:, :, None]


def compare(actual: np.ndarray, golden: np.ndarray) -> Comparison:
    """Both (H, W, C) uint8 of the same shape."""
    d = np.abs(actual.astype(np.int16) - golden.astype(np.int16))
    per_pixel = d.max(axis=2)
    rmse = float(np.sqrt(np.mean(d.astype(np.float64) ** 2)))
    psnr = math.inf if rmse == 0 else 20 * math.log10(255.0 / rmse)
    return Comparison(int(per_pixel.max(initial=0)), rmse, psnr, per_pixel)


def heat_map(diff: np.ndarray) -> np.ndarray:
    """(H, W) |difference| as RGB: black 0, through red and yellow to white at its maximum (so
    a single LSB still shows when nothing differs more)."""
    t = diff.astype(np.float64) / max(int(diff.max(initial=0)), 1)
    rgb = np.stack([3 * t, 3 * t - 1, 3 * t - 2], axis=-1)
    return (np.clip(rgb, 0, 1) * 255 + 0.5).astype(np.uint8)


def write_png(arr: np.ndarray, path: Path) -> Path:
    path.parent.mkdir(parents=True, exist_ok=True)
    PILImage.fromarray(arr[:, :, 0] if arr.ndim == 3 and arr.shape[2] == 1 else arr).save(path)
    return path


def read_png(path: Path) -> np.ndarray:
    return as_array(path)
