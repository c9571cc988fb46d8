"""Texturing: texture coordinates anywhere in the window (as the GPU's 2×2 quads and helper
invocations see them), the LOD from their derivatives, and mesh.wgsl's apply_texture."""

from __future__ import annotations

import numpy as np

from ..assets import textures
from ..scene import Material


class Texturing:
    """Per triangle (global id): window corners, 1/w and corner texture coordinates, so the
    texture coordinates can be evaluated anywhere in the window, as the GPU's 2×2 quads do."""

    def __init__(self, lod: str = "quad"):
        self.win, self.inv_w, self.uv, self.cw = [], [], [], []
        self.analytic = lod == "analytic"

    def add(self, win, inv_w, uv, cw) -> None:
        self.win.append(win[:, :2])
        self.inv_w.append(inv_w)
        self.uv.append(np.zeros((3, 2)) if uv is None else uv)
        self.cw.append(cw)

    def freeze(self) -> None:
        """Lists to arrays, once every triangle is in."""
        if isinstance(self.win, list):
            n = len(self.win)
            self.win = np.asarray(self.win).reshape(n, 3, 2)
            self.inv_w = np.asarray(self.inv_w).reshape(n, 3)
            self.uv = np.asarray(self.uv).reshape(n, 3, 2)
            self.cw = np.asarray(self.cw).reshape(n, 3, 3)

    def _get(self, tids: np.ndarray):
        """(window xy, 1/w, corner uv, corner weights) rows for ``tids``: from the lists while
        triangles are still being added (one triangle: the mask test), then from arrays."""
        if isinstance(self.win, list):
            if len(tids) and (tids == tids[0]).all():
                t = int(tids[0])
                return tuple(np.broadcast_to(a[t], (len(tids), *np.shape(a[t])))
                             for a in (self.win, self.inv_w, self.uv, self.cw))
            self.freeze()
        return self.win[tids], self.inv_w[tids], self.uv[tids], self.cw[tids]

    def uv_at(self, tids: np.ndarray, qx: np.ndarray, qy: np.ndarray) -> np.ndarray:
        """Perspective-correct (u, v) of triangles ``tids`` at window points (extrapolated
        outside the triangle, as helper invocations are)."""
        win, inv_w, uv, cw = self._get(tids)
        x, y = win[:, :, 0], win[:, :, 1]
        b = np.stack([(x[:, (i + 2) % 3] - x[:, (i + 1) % 3]) * (qy - y[:, (i + 1) % 3])
                      - (y[:, (i + 2) % 3] - y[:, (i + 1) % 3]) * (qx - x[:, (i + 1) % 3])
                      for i in range(3)], 1) * inv_w
        b /= b.sum(1, keepdims=True)
        wts = np.einsum("kp,kpo->ko", b, cw)
        return np.einsum("ko,koc->kc", wts, uv)

    def texel(self, tex, tids, rows, cols, bary) -> np.ndarray:
        """The texture at the fragments: λ from the differences across each pixel's 2×2 quad
        (coarse derivatives: the quad's top-left pixel and its right / lower neighbours, as
        lavapipe), or with ``lod="analytic"`` the exact derivatives at the pixel centre."""
        _, _, uvc, cw = self._get(tids)
        wts = np.einsum("kp,kpo->ko", bary, cw)
        uv = np.einsum("ko,koc->kc", wts, uvc)
        if self.analytic:  # central differences of the exact plane equation, h = 1/64 px
            qx, qy, h = cols + 0.5, rows + 0.5, 1 / 64
            dx = (self.uv_at(tids, qx + h, qy) - self.uv_at(tids, qx - h, qy)) / (2 * h)
            dy = (self.uv_at(tids, qx, qy + h) - self.uv_at(tids, qx, qy - h)) / (2 * h)
            return textures.sample(tex, uv, textures.lod(tex, dx, dy))
        qx, qy = (cols & ~1) + 0.5, (rows & ~1) + 0.5
        base = self.uv_at(tids, qx, qy)
        lam = textures.lod(tex, self.uv_at(tids, qx + 1, qy) - base,
                           self.uv_at(tids, qx, qy + 1) - base)
        return textures.sample(tex, uv, lam)


def apply_texture(res: np.ndarray, texel: np.ndarray, fr: np.ndarray, front_m: Material,
                  back_m: Material, clamp: bool) -> np.ndarray:
    """mesh.wgsl apply_texture: lit (k, 7) rows (RGBA, then the part a texture scales) and the
    texel (k, 4) to RGBA; alpha is the lit alpha times the texel's where the facing's
    material blends, else 1."""
    rgb = res[:, :3] + (texel[:, :3] - 1) * res[:, 4:7]
    if clamp:
        rgb = np.clip(rgb, 0.0, 1.0)
    modes = np.where(fr, front_m.alpha_mode, back_m.alpha_mode)
    alpha = np.where(modes == "blend", res[:, 3] * texel[:, 3], 1.0)
    return np.c_[rgb, alpha]
