"""Colour as a function of wavelength: the CIE 1931 2° observer, D65, N-bin quadrature, the
reduction of spectra to linear sRGB (D65), RGB -> spectrum (Jakob & Hanika 2019) and CIEDE2000.

Quadrature: ``spectral:N`` splits 377.5–782.5 nm into N equal bins (N = 81: the CIE tables'
5 nm samples, each the centre of its bin; N = 405: 1 nm bins, five to each of those).  A
spectrum's value in a bin is its average there (the 5 nm tables linearly interpolated, held at
the ends), and the lighting multiplies those averages: a light times a reflectance is exact in
a bin only where one of them is flat across it.  So narrow features need narrow bins: a
reflectance notched at 589 nm (95 %, 20 nm FWHM) under a 589 nm line (20 nm FWHM) is 3–4 % off
a 1 nm integral in XYZ at 81 bins, 1 % at 162, 0.3 % at 405 (tests/reference/test_spectral.py).

Linear sRGB of a spectral power distribution s (relative, per bin) is ``rgb = Σ_b W[b] s[b]``;
W[b] = M · CMF[b] · Δλ, scaled per channel so that D65 gives exactly (1, 1, 1) at every N (at
N = 81 that scale differs from 1 by about 1e-4): white light is D65 and a white light on a white
surface stays white.

Only numpy: colour-science checks these numbers in the tests but is no dependency.
"""

from __future__ import annotations

import functools
from dataclasses import dataclass
from importlib import resources

import numpy as np

LAMBDA_MIN, LAMBDA_MAX, LAMBDA_STEP = 380.0, 780.0, 5.0
MAX_BINS = 405  # 1 nm bins; the shaders loop over the bins, nothing on the GPU is sized by N
FINE_STEP = 0.25  # nm: bins average spectra sampled this finely (midpoint rule)

# IEC 61966-2-1 (sRGB), XYZ -> linear RGB, primaries and white D65 (the standard's 4 decimals)
XYZ_TO_SRGB = np.array([[3.2406, -1.5372, -0.4986],
                        [-0.9689, 1.8758, 0.0415],
                        [0.0557, -0.2040, 1.0570]])
SRGB_TO_XYZ = np.linalg.inv(XYZ_TO_SRGB)
D65_XY = (0.3127, 0.3290)
D65_WHITE_XYZ = np.array([D65_XY[0] / D65_XY[1], 1.0, (1 - sum(D65_XY)) / D65_XY[1]])
LUMINANCE = np.array([0.2126, 0.7152, 0.0722])  # Y of linear sRGB


@functools.cache
def tables() -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(wavelengths (81,), CMFs x̄ ȳ z̄ (81, 3), D65 (81,)) from the packaged CIE table."""
    text = (resources.files("wgpu_shade") / "data" / "cie1931_2deg_d65_5nm.csv").read_text()
    rows = np.array([[float(v) for v in line.split(",")] for line in text.splitlines()
                     if line and line[0].isdigit()])
    return rows[:, 0], rows[:, 1:4], rows[:, 4]


def wavelengths() -> np.ndarray:
    return tables()[0]


@dataclass(frozen=True)
class Bins:
    """The N-bin quadrature: bin centres, width, bin-averaged CMFs and D65, and the weights W
    (N, 3) taking a per-bin spectral power distribution to linear sRGB."""

    n: int
    centers: np.ndarray
    width: float
    cmf: np.ndarray
    d65: np.ndarray
    weights: np.ndarray

    def average(self, wl: np.ndarray, values: np.ndarray) -> np.ndarray:
        """Bin averages of the function sampled at ``wl`` (linear between, held at the ends)."""
        fine = _fine_grid(self.n)
        return np.interp(fine, wl, values).reshape(self.n, -1).mean(1)

    def rgb(self, spd: np.ndarray) -> np.ndarray:
        """Linear sRGB of per-bin spectral power (last axis: bins)."""
        return np.asarray(spd) @ self.weights

    def reflectance_rgb(self, rho: np.ndarray) -> np.ndarray:
        """Linear sRGB of a reflectance under D65 (a flat 1 is white)."""
        return (np.asarray(rho) * self.d65) @ self.weights


def _fine_grid(n: int) -> np.ndarray:
    lo, hi = LAMBDA_MIN - LAMBDA_STEP / 2, LAMBDA_MAX + LAMBDA_STEP / 2
    k = int(np.ceil((hi - lo) / n / FINE_STEP))
    step = (hi - lo) / (n * k)
    return lo + step * (np.arange(n * k) + 0.5)


@functools.cache
def bins(n: int) -> Bins:
    if not 1 <= n <= MAX_BINS:
        raise ValueError(f"bins: N must be in 1..{MAX_BINS} (got {n})")
    wl, cmf, d65 = tables()
    lo, hi = LAMBDA_MIN - LAMBDA_STEP / 2, LAMBDA_MAX + LAMBDA_STEP / 2
    width = (hi - lo) / n
    centers = lo + width * (np.arange(n) + 0.5)
    fine = _fine_grid(n)
    cmf_b = np.stack([np.interp(fine, wl, cmf[:, j]).reshape(n, -1).mean(1) for j in range(3)],
                     1)
    d65_b = np.interp(fine, wl, d65).reshape(n, -1).mean(1)
    raw = cmf_b @ XYZ_TO_SRGB.T * width
    white = d65_b @ raw
    weights = raw / white  # D65 -> exactly (1, 1, 1)
    for a in (centers, cmf_b, d65_b, weights):
        a.flags.writeable = False
    return Bins(n, centers, width, cmf_b, d65_b, weights)


# spectra reduce to RGB (render.color = rgb) and lights normalise to D65's luminance at this
# resolution, whatever N renders: a single spectrum against the smooth CMFs needs no finer bins
REFERENCE_BINS = 81


def luminance(spd_fine: np.ndarray) -> float:
    """Relative luminance of an 81-bin spectral power distribution (D65 -> 1)."""
    return float(LUMINANCE @ bins(REFERENCE_BINS).rgb(spd_fine))


# -- RGB -> spectrum: Jakob & Hanika 2019 -----------------------------------------------------
def sigmoid(x: np.ndarray) -> np.ndarray:
    """Jakob & Hanika's S(x) = 1/2 + x / (2 sqrt(1 + x²)), into (0, 1)."""
    return 0.5 + x / (2.0 * np.sqrt(1.0 + x * x))


def _basis(n: int) -> np.ndarray:
    t = (bins(n).centers - LAMBDA_MIN) / (LAMBDA_MAX - LAMBDA_MIN)
    return np.stack([t * t, t, np.ones_like(t)], 1)  # c0 t² + c1 t + c2


@functools.cache
def _fit(rgb: tuple[float, float, float], n: int) -> tuple[float, ...]:
    b = bins(n)
    a = (b.weights * b.d65[:, None]).T  # (3, N): reflectance -> linear sRGB under D65
    target = np.asarray(rgb)
    if np.ptp(target) == 0:  # a grey: flat, exactly
        return tuple(np.full(n, target[0]))
    basis = _basis(n)
    c = np.array([0.0, 0.0, 0.0])
    err = a @ sigmoid(basis @ c) - target
    lam = 1e-3
    for _ in range(200):  # Levenberg–Marquardt on the three coefficients
        x = basis @ c
        ds = 1.0 / (2.0 * (1.0 + x * x) ** 1.5)
        jac = a @ (ds[:, None] * basis)
        step = np.linalg.solve(jac.T @ jac + lam * np.eye(3), -jac.T @ err)
        c_new = c + step
        err_new = a @ sigmoid(basis @ c_new) - target
        if err_new @ err_new < err @ err:
            c, err, lam = c_new, err_new, max(lam / 3, 1e-12)
        else:
            lam *= 4
        if err @ err < 1e-26 or lam > 1e12:
            break
    rho = sigmoid(basis @ c)
    # what the smooth fit cannot reach (saturated colours at coarse N) is added as the
    # least-norm correction, so the round trip through the quadrature is exact for every N
    rho = rho - a.T @ np.linalg.solve(a @ a.T, a @ rho - target)
    return tuple(rho)


def vertex_color_basis(n: int) -> np.ndarray:
    """(3, n): the reflectances of the three sRGB primaries (rgb_to_reflectance); a per-vertex
    colour's spectrum is their combination r·R + g·G + b·B, linear so the shaders can form it
    per vertex or fragment, and exact in colour under D65 as each primary is."""
    return np.stack([rgb_to_reflectance(e, n) for e in np.eye(3)])


def rgb_to_reflectance(rgb, n: int) -> np.ndarray:
    """A reflectance spectrum (N bins) whose colour under D65 in the N-bin quadrature is ``rgb``
    (linear sRGB, >= 0): Jakob & Hanika's sigmoid of a quadratic in λ, fitted against the very
    quadrature that renders; colours above 1 are fitted at rgb / max and scaled back."""
    rgb = np.asarray(rgb, float)[:3]
    peak = float(rgb.max())
    if peak <= 0:
        return np.zeros(n)
    scale = peak if peak > 1 else 1.0
    return scale * np.array(_fit(tuple(float(v) for v in rgb / scale), n))


def rgb_to_emission(rgb, n: int) -> np.ndarray:
    """A light's spectral power (N bins) of colour ``rgb``: D65 times the reflectance of rgb."""
    return bins(n).d65 * rgb_to_reflectance(rgb, n)


# -- colour difference ------------------------------------------------------------------------
def srgb_decode(c: np.ndarray) -> np.ndarray:
    """IEC 61966-2-1 sRGB (0..1) -> linear."""
    c = np.asarray(c, float)
    return np.where(c <= 0.04045, c / 12.92, ((c + 0.055) / 1.055) ** 2.4)


def xyz_to_lab(xyz: np.ndarray, white: np.ndarray = D65_WHITE_XYZ) -> np.ndarray:
    t = np.asarray(xyz, float) / white
    d = 6 / 29
    f = np.where(t > d**3, np.cbrt(t), t / (3 * d * d) + 4 / 29)
    return np.stack([116 * f[..., 1] - 16, 500 * (f[..., 0] - f[..., 1]),
                     200 * (f[..., 1] - f[..., 2])], -1)


def linear_srgb_to_lab(rgb: np.ndarray) -> np.ndarray:
    return xyz_to_lab(np.asarray(rgb, float)[..., :3] @ SRGB_TO_XYZ.T)


def delta_e_2000(lab1: np.ndarray, lab2: np.ndarray) -> np.ndarray:
    """CIEDE2000 (Sharma, Wu & Dalal 2005), k_L = k_C = k_H = 1."""
    l1, a1, b1 = np.moveaxis(np.asarray(lab1, float), -1, 0)
    l2, a2, b2 = np.moveaxis(np.asarray(lab2, float), -1, 0)
    c_bar = (np.hypot(a1, b1) + np.hypot(a2, b2)) / 2
    g = 0.5 * (1 - np.sqrt(c_bar**7 / (c_bar**7 + 25.0**7)))
    a1p, a2p = (1 + g) * a1, (1 + g) * a2
    c1p, c2p = np.hypot(a1p, b1), np.hypot(a2p, b2)
    h1p = np.degrees(np.arctan2(b1, a1p)) % 360
    h2p = np.degrees(np.arctan2(b2, a2p)) % 360
    dl, dc = l2 - l1, c2p - c1p
    dh = h2p - h1p
    dh = np.where(dh > 180, dh - 360, np.where(dh < -180, dh + 360, dh))
    dh = np.where(c1p * c2p == 0, 0.0, dh)
    dhh = 2 * np.sqrt(c1p * c2p) * np.sin(np.radians(dh / 2))
    lp, cp = (l1 + l2) / 2, (c1p + c2p) / 2
    hs = h1p + h2p
    hp = np.where(np.abs(h1p - h2p) <= 180, hs / 2, np.where(hs < 360, hs / 2 + 180, hs / 2 - 180))
    hp = np.where(c1p * c2p == 0, hs, hp)
    t = (1 - 0.17 * np.cos(np.radians(hp - 30)) + 0.24 * np.cos(np.radians(2 * hp))
         + 0.32 * np.cos(np.radians(3 * hp + 6)) - 0.20 * np.cos(np.radians(4 * hp - 63)))
    d_theta = 30 * np.exp(-(((hp - 275) / 25) ** 2))
    rc = 2 * np.sqrt(cp**7 / (cp**7 + 25.0**7))
    sl = 1 + 0.015 * (lp - 50) ** 2 / np.sqrt(20 + (lp - 50) ** 2)
    sc = 1 + 0.045 * cp
    sh = 1 + 0.015 * cp * t
    rt = -np.sin(np.radians(2 * d_theta)) * rc
    return np.sqrt((dl / sl) ** 2 + (dc / sc) ** 2 + (dhh / sh) ** 2
                   + rt * (dc / sc) * (dhh / sh))


def delta_e_images(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Per-pixel CIEDE2000 between two linear-sRGB images (values clipped to [0, 1], as
    displayed)."""
    la = linear_srgb_to_lab(np.clip(a[..., :3], 0, 1))
    lb = linear_srgb_to_lab(np.clip(b[..., :3], 0, 1))
    return delta_e_2000(la, lb)
