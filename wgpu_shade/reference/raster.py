"""The rasteriser: near/far clipping in homogeneous coordinates, window mapping, coverage by
edge functions at Vulkan's sample positions (vertices snapped to lavapipe's 8-bit sub-pixel
grid, a shared-edge tie rule), perspective-correct barycentrics and the depth test in draw
order.

``render.interpolation = screen`` (WGSL ``@interpolate(linear)``'s rule): the barycentrics are
the window's own, which is the perspective-correct rule with every 1/w taken as 1
(:func:`interpolation_w`); a vertex made by clipping gets its attributes at the point's
window-space position along the edge, t·w_b / w (Vulkan's rule for NoPerspective outputs), so
inside the clipped polygon the values are linear in the window between its corners.  That holds
for a triangle with a corner behind the eye too, and the GPU keeps the same rule on every
clipper (gpu/shaders.py: varyings times w, and w, perspective-correct)"""

from __future__ import annotations

import math
from collections.abc import Callable

import numpy as np

# Vulkan's standard sample positions (pixel-relative): 1 sample at the centre, 4 in a rotated grid
SAMPLES = {1: [(0.5, 0.5)], 4: [(0.375, 0.125), (0.875, 0.375), (0.125, 0.625), (0.625, 0.875)]}
SUBPIXEL = 256
_CMP = {
    "less": np.less, "less-equal": np.less_equal, "greater": np.greater,
    "greater-equal": np.greater_equal, "equal": np.equal, "not-equal": np.not_equal,
    "always": lambda a, b: np.ones(np.broadcast(a, b).shape, bool),
    "never": lambda a, b: np.zeros(np.broadcast(a, b).shape, bool),
}

# keep(tid, rows, cols, bary): which pixel-centre fragments survive the fragment shader
Keep = Callable[[int, np.ndarray, np.ndarray, np.ndarray], np.ndarray]


def interpolation_w(inv_w: np.ndarray, interpolation: str) -> np.ndarray:
    """The corners' 1/w as interpolation uses them: as they are (perspective), or ones
    (screen: barycentrics linear in the window)."""
    return inv_w if interpolation == "perspective" else np.ones_like(inv_w)


def clip_polygon(verts: np.ndarray, interpolation: str = "perspective") -> list[np.ndarray]:
    """Clip a triangle (rows: clip-space x, y, z, w then attributes) to 0 <= z <= w.  A new
    vertex's attributes: at its clip-space parameter t along the edge (perspective), or at its
    window-space one, t·w_b / w (screen)."""
    poly = list(verts)
    for plane in (lambda v: v[2], lambda v: v[3] - v[2]):
        out = []
        for j in range(len(poly)):
            a, b = poly[j], poly[(j + 1) % len(poly)]
            da, db = plane(a), plane(b)
            if da >= 0:
                out.append(a)
            if (da >= 0) != (db >= 0):
                t = da / (da - db)
                p = a + (b - a) * t
                if interpolation == "screen":
                    p[4:] = a[4:] + (b[4:] - a[4:]) * (t * b[3] / p[3])
                out.append(p)
        poly = out
        if len(poly) < 3:
            return []
    return [np.stack([poly[0], poly[j], poly[j + 1]]) for j in range(1, len(poly) - 1)]


def to_window(piece: np.ndarray, w: int, h: int) -> tuple[np.ndarray, np.ndarray, float]:
    """A clipped triangle's window coordinates (x right, y down, z depth), its corners' 1/w
    and its signed area in NDC (positive: counter-clockwise)."""
    wv = piece[:, 3]
    ndc = piece[:, :3] / wv[:, None]
    win = np.c_[(ndc[:, 0] + 1) * 0.5 * w, (1 - ndc[:, 1]) * 0.5 * h, ndc[:, 2]]
    sa = ((ndc[1, 0] - ndc[0, 0]) * (ndc[2, 1] - ndc[0, 1])
          - (ndc[2, 0] - ndc[0, 0]) * (ndc[1, 1] - ndc[0, 1]))
    return win, 1.0 / wv, sa


def _area(x: np.ndarray, y: np.ndarray) -> float:
    return (x[1] - x[0]) * (y[2] - y[0]) - (x[2] - x[0]) * (y[1] - y[0])


def _owned_edges(x: np.ndarray, y: np.ndarray, area: float) -> np.ndarray:
    """Which edges (edge i is opposite vertex i) own the pixel centres lying exactly on them: a
    tie rule under which an edge shared by two triangles belongs to exactly one of them (each
    walks it the other way), as the GPU's top-left rule does."""
    sign = 1.0 if area > 0 else -1.0
    owned = []
    for i in range(3):
        dx = (x[(i + 2) % 3] - x[(i + 1) % 3]) * sign
        dy = (y[(i + 2) % 3] - y[(i + 1) % 3]) * sign
        owned.append(dy > 0 or (dy == 0 and dx < 0))
    return np.array(owned)


def edges(x, y, qx, qy) -> np.ndarray:
    """Barycentric coordinates of points (qx, qy) in triangle (x, y), stacked last."""
    area = _area(x, y)
    return np.stack([((x[(i + 2) % 3] - x[(i + 1) % 3]) * (qy - y[(i + 1) % 3])
                      - (y[(i + 2) % 3] - y[(i + 1) % 3]) * (qx - x[(i + 1) % 3])) / area
                     for i in range(3)], -1)


def covered(x, y, qx, qy) -> np.ndarray:
    """Coverage of points (qx, qy): edge functions on vertices snapped to the rasteriser's
    sub-pixel grid (8 bits, as lavapipe's), with the shared-edge tie rule.  Interpolation
    uses the unsnapped vertices, as the GPU's plane equations do."""
    xs, ys = np.round(x * SUBPIXEL) / SUBPIXEL, np.round(y * SUBPIXEL) / SUBPIXEL
    area = _area(xs, ys)
    if area == 0:
        return np.zeros(np.shape(qx), bool)
    b = edges(xs, ys, qx, qy)
    return ((b > 0) | ((b == 0) & _owned_edges(xs, ys, area))).all(-1)


def _edge_lengths(x: np.ndarray, y: np.ndarray) -> np.ndarray:
    return np.array([math.hypot(x[(i + 2) % 3] - x[(i + 1) % 3],
                                y[(i + 2) % 3] - y[(i + 1) % 3]) for i in range(3)])


def _bounds(x: np.ndarray, y: np.ndarray, pad: float, w: int, h: int) -> tuple | None:
    """Inclusive pixel bounds (x0, x1, y0, y1) of the triangle widened by ``pad``, clipped to
    the window; None when nothing is left."""
    x0 = max(int(math.floor(x.min() - pad)), 0)
    x1 = min(int(math.ceil(x.max() + pad)), w - 1)
    y0 = max(int(math.floor(y.min() - pad)), 0)
    y1 = min(int(math.ceil(y.max() + pad)), h - 1)
    return None if x0 > x1 or y0 > y1 else (x0, x1, y0, y1)


class Raster:
    """Per-sample visibility: depth, global triangle id, barycentrics at the pixel centre."""

    def __init__(self, w: int, h: int, samples: int, compare: str, depth_write: bool):
        self.w, self.h = w, h
        # with MSAA a last, extra sample at the centre feeds the bookkeeping (depth, mesh id)
        self.n_color = samples
        self.offsets = SAMPLES[samples] + ([(0.5, 0.5)] if samples > 1 else [])
        s = len(self.offsets)
        self.depth = np.ones((s, h, w))
        self.tri = np.full((s, h, w), -1, np.int64)
        self.bary = np.zeros((s, h, w, 3))
        self.edge = np.full((s, h, w), np.inf)
        self.transparent_edge = np.full((h, w), np.inf)  # nearest edge of any transparent tri
        self.cmp = _CMP[compare]
        self.write = depth_write

    def _kept(self, x, y, px, py, pc, tid: int, keep: Keep) -> np.ndarray:
        """Where the fragment shader keeps the pixel's fragment: evaluated at the centre of
        every pixel any sample of which the triangle covers, as the GPU does."""
        inside = covered(x, y, px, py)
        for s_off in self.offsets:
            inside |= covered(x, y, px - 0.5 + s_off[0], py - 0.5 + s_off[1])
        kept = np.zeros(px.shape, bool)
        kept[inside] = keep(tid, (py[inside] - 0.5).astype(np.int64),
                            (px[inside] - 0.5).astype(np.int64), pc[inside])
        return kept

    def triangle(self, win: np.ndarray, inv_w: np.ndarray, tid: int,
                 keep: Keep | None = None) -> None:
        """Rasterise one triangle given in window coordinates (x right, y down, z depth).
        ``keep(tid, rows, cols, bary)``: which pixel-centre fragments survive the fragment
        shader (alpha_mode mask discards), evaluated at the centre as the GPU does."""
        x, y, z = win[:, 0], win[:, 1], win[:, 2]
        area = _area(x, y)
        if area == 0 or not np.isfinite(area):
            return
        box = _bounds(x, y, 0.5, self.w, self.h)
        if box is None:
            return
        x0, x1, y0, y1 = box
        px, py = np.meshgrid(np.arange(x0, x1 + 1) + 0.5, np.arange(y0, y1 + 1) + 0.5)
        edge_len = _edge_lengths(x, y)

        bc = edges(x, y, px, py)  # screen-space barycentrics at pixel centres
        pc = bc * inv_w
        with np.errstate(divide="ignore", invalid="ignore"):  # far outside: never used
            pc /= pc.sum(-1, keepdims=True)  # perspective-correct (1/w all 1: screen)
        dist = np.min(np.abs(bc) * abs(area) / edge_len, axis=-1)
        kept = None if keep is None else self._kept(x, y, px, py, pc, tid, keep)
        for s, (ox, oy) in enumerate(self.offsets):
            qx, qy = px - 0.5 + ox, py - 0.5 + oy
            b = bc if (ox, oy) == (0.5, 0.5) else edges(x, y, qx, qy)
            inside = covered(x, y, qx, qy)
            zs = b @ z
            tile = (s, slice(y0, y1 + 1), slice(x0, x1 + 1))
            ok = inside & (zs >= 0) & (zs <= 1) & self.cmp(zs, self.depth[tile])
            if kept is not None:
                ok &= kept
            if not ok.any():
                continue
            if self.write:
                self.depth[tile][ok] = zs[ok]
            self.tri[tile][ok] = tid
            self.bary[tile][ok] = pc[ok]
            self.edge[tile][ok] = dist[ok]

    def fragments(self, win: np.ndarray, inv_w: np.ndarray):
        """Transparent fragments of one triangle at pixel centres that pass the depth test
        against the opaque depth: (rows, cols, depth, perspective-correct barycentrics)."""
        x, y, z = win[:, 0], win[:, 1], win[:, 2]
        area = _area(x, y)
        empty = (np.zeros(0, int), np.zeros(0, int), np.zeros(0), np.zeros((0, 3)))
        if area == 0 or not np.isfinite(area):
            return empty
        box = _bounds(x, y, 0.0, self.w, self.h)
        if box is None:
            return empty
        x0, x1, y0, y1 = box
        py, px = np.mgrid[y0:y1 + 1, x0:x1 + 1]
        qx, qy = px + 0.5, py + 0.5
        b = edges(x, y, qx, qy)
        zs = b @ z
        dist = b * abs(area) / _edge_lengths(x, y)  # signed, in pixels
        tile = self.transparent_edge[y0:y1 + 1, x0:x1 + 1]
        np.minimum(tile, np.where((dist >= -1).all(-1), np.abs(dist).min(-1), np.inf), out=tile)
        ok = covered(x, y, qx, qy) & (zs >= 0) & (zs <= 1)
        ok &= self.cmp(zs, self.depth[-1, y0:y1 + 1, x0:x1 + 1])
        pc = b[ok] * inv_w
        return py[ok], px[ok], zs[ok], pc / pc.sum(-1, keepdims=True)
