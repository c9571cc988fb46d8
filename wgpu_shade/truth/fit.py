"""The cheapest step toward the real world: the classic model's global ambient fitted, in
closed form, to a physical image (the lecture's ambient term stands for indirect light)."""

from __future__ import annotations

import numpy as np


def fitted_ambient(base: np.ndarray, ka: np.ndarray, target: np.ndarray) -> np.ndarray:
    """The global ambient a (per channel) minimising ‖base + a·ka − target‖² (a ≥ 0): ``base``
    the image without global ambient, ``ka`` what a unit global ambient adds (each pixel's
    k_a), ``target`` the physical image, all linear (H, W, 3)."""
    num = (ka * (target - base)).reshape(-1, 3).sum(0)
    den = (ka * ka).reshape(-1, 3).sum(0)
    return np.maximum(np.divide(num, den, out=np.zeros(3), where=den > 0), 0.0)
