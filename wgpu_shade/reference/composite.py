"""Exact compositing of transparent fragments: every fragment at every pixel, sorted, blended
front to back over the opaque image (no approximation, the oracle of the transparency modes)."""

from __future__ import annotations

import numpy as np

from .raster import Raster

_KEYS = ("row", "col", "depth", "draw", "primitive", "tid", "bary")


def collect_fragments(raster: Raster, pending: list, corners: list) -> dict:
    """The fragments of the transparent triangles ``pending`` ((tid, window coords, 1/w), in
    draw order) that pass the depth test against the opaque image, as flat arrays: row, col,
    depth, draw (mesh), primitive (face), tid and perspective-correct bary."""
    frags: dict = {k: [] for k in _KEYS}
    for tid, win, inv_w in pending:
        rows, cols, zs, bc = raster.fragments(win, inv_w)
        for key, val in (("row", rows), ("col", cols), ("depth", zs), ("bary", bc),
                         ("tid", np.full(len(zs), tid)),
                         ("draw", np.full(len(zs), corners[tid][0])),
                         ("primitive", np.full(len(zs), corners[tid][1]))):
            frags[key].append(val)
    return {k: np.concatenate(v) for k, v in frags.items()}


def depth_complexity(fragments: dict, h: int, w: int) -> np.ndarray:
    """Transparent fragments per pixel, (h, w)."""
    layers = np.zeros((h, w), np.int64)
    np.add.at(layers, (fragments["row"], fragments["col"]), 1)
    return layers


def composite_exact(fragments: dict, under: np.ndarray) -> np.ndarray:
    """The lecture's I = Σ α_i I_i Π_{b<i}(1 − α_b) + Π(1 − α_b)·I_under per pixel, fragments
    sorted by (depth, draw, primitive); ``under`` is the opaque image (H, W, 4)."""
    h, w = under.shape[:2]
    pix = fragments["row"] * w + fragments["col"]
    order = np.lexsort((fragments["primitive"], fragments["draw"], fragments["depth"], pix))
    pix, rgba = pix[order], fragments["rgba"][order]
    first = np.r_[0, np.flatnonzero(np.diff(pix)) + 1]
    rank = np.arange(len(pix)) - np.repeat(first, np.diff(np.r_[first, len(pix)]))
    acc = np.zeros((h * w, 4))
    trans = np.ones(h * w)
    for k in range(int(rank.max()) + 1 if len(rank) else 0):
        sel = rank == k
        p, c = pix[sel], rgba[sel]
        a = c[:, 3]
        acc[p, :3] += (trans[p] * a)[:, None] * c[:, :3]
        acc[p, 3] += trans[p] * a
        trans[p] *= 1 - a
    return (acc + trans[:, None] * under.reshape(-1, 4)).reshape(h, w, 4)
