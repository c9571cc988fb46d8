"""Rendering the truth: Mitsuba 3 on its scalar variants (``scalar_rgb``; the ``llvm_*``
variants are tried first where asked and fall back when their JIT cannot start), two seeds so
that the Monte Carlo noise is measured, and the time each took."""

from __future__ import annotations

import tempfile
import time
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from .. import assets
from ..scene import Scene
from . import bsdf
from .convert import Conversion, to_mitsuba

INTEGRATORS = ("direct", "path")
DEFAULT_SPP = 16
MAX_SPP = 65536  # samples a pixel (a named limit)


@dataclass
class TruthImage:
    """``hdr``: (H, W, 3) float32 linear radiance, row 0 at the top (the mean of both seeds'
    images); ``noise_rmse``: half the RMSE between the two seeds' images, the standard error of
    their mean per channel (in the image's units); ``conversions``: what was converted by a
    stated rule; ``seconds`` and ``variant``."""

    hdr: np.ndarray
    noise_rmse: float
    conversions: list[Conversion] = field(default_factory=list)
    seconds: float = 0.0
    variant: str = ""
    integrator: str = "direct"
    spp: int = DEFAULT_SPP
    seeds: tuple[np.ndarray, ...] = ()  # each seed's image (the noise is measured between them)


def _variant(preferred: str) -> str:
    import mitsuba as mi

    for name in (preferred, "scalar_rgb"):
        if name in mi.variants():
            try:
                mi.set_variant(name)
                return name
            except Exception:  # noqa: BLE001 - an llvm variant whose JIT cannot start here
                continue
    raise RuntimeError(f"no usable Mitsuba variant (tried {preferred}, scalar_rgb)")


def render_truth(scene: Scene | dict | str | Path, *, integrator: str = "direct",
                 spp: int = DEFAULT_SPP, seeds: tuple[int, int] = (0, 1),
                 strict: bool = False, variant: str = "scalar_rgb") -> TruthImage:
    """The physical reference of ``scene`` (see the package docstring)."""
    if integrator not in INTEGRATORS:
        raise ValueError(f"integrator {integrator!r}: one of {', '.join(INTEGRATORS)}")
    if not isinstance(spp, int) or not 1 <= spp <= MAX_SPP:
        raise ValueError(f"spp: an integer in 1..{MAX_SPP} (got {spp!r})")
    try:
        import mitsuba as mi
    except ImportError:
        raise RuntimeError("the truth needs Mitsuba 3: pip install 'wgpu-shade[truth]'") from None
    t0 = time.perf_counter()
    used = _variant(variant)
    bsdf.register()
    prepared = assets.prepare(scene)
    with tempfile.TemporaryDirectory() as tmp:
        desc, notes = to_mitsuba(prepared, Path(tmp), spp=spp, integrator=integrator,
                                 strict=strict)
        loaded = mi.load_dict(desc)
        images = [np.array(mi.render(loaded, seed=s), np.float32)[..., :3] for s in seeds]
    mean = (images[0] + images[1]) / 2
    noise = float(np.sqrt(np.mean((images[0] - images[1]) ** 2)) / 2)  # of the mean
    return TruthImage(mean, noise, notes, time.perf_counter() - t0, used, integrator, spp,
                      tuple(images))
