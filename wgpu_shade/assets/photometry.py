"""Intensity diagrams (goniometric distributions) of light sources: IES LM-63 files or tables of
intensity against the angle from the light's axis, resampled to one uniform table.

A distribution is axially symmetric about the light's ``spot_direction`` (photometric type C:
vertical angle 0 = the axis, the nadir of a downlight).  Its value multiplies the light like the
spot term does: relative intensity I(θ) / max I, so the brightest direction keeps the light's
colours.  It is resampled to ``DISTRIBUTION_SAMPLES`` values, θ = 0..180° in 0.5° steps (these
hit every grid point of 0.5°, 2.5°, 5°, 10°, 22.5° tables), linearly interpolated between; the
shader and the reference interpolate this same table linearly in θ.  Angles outside the given
range get 0 (a 0–90° file sends no light upwards).

LM-63 files with several horizontal planes are averaged over the azimuth (trapezoid rule over
the horizontal angles given, which for LM-63's symmetric layouts — one plane, 0–90°, 0–180°,
0–360° — is the mean over the full circle): an axially symmetric approximation.
"""

from __future__ import annotations

import functools
from pathlib import Path

import numpy as np

DISTRIBUTION_SAMPLES = 361  # wgsl/structs.wgsl declares the same (a test checks)
STEP_DEG = 180.0 / (DISTRIBUTION_SAMPLES - 1)


class PhotometryError(ValueError):
    pass


def parse_ies(text: str) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """LM-63 (1995/2002) photometric data: (vertical angles, horizontal angles, candela
    (n_horizontal, n_vertical)), candela multiplied by the file's candela multiplier.  Only
    TILT=NONE."""
    lines = text.replace("\r", "").split("\n")
    tilt = next((i for i, line in enumerate(lines)
                 if line.strip().upper().startswith("TILT")), None)
    if tilt is None:
        raise PhotometryError("no TILT= line: not an IES LM-63 file")
    if lines[tilt].split("=", 1)[-1].strip().upper() != "NONE":
        raise PhotometryError(f"only TILT=NONE is supported (got {lines[tilt].strip()!r})")
    try:
        nums = [float(v) for v in " ".join(lines[tilt + 1:]).replace(",", " ").split()]
    except ValueError as e:
        raise PhotometryError(f"non-numeric photometric data: {e}") from None
    if len(nums) < 13:
        raise PhotometryError("photometric data too short")
    if not np.isfinite(nums).all():
        raise PhotometryError("photometric data must be finite numbers (no nan or inf)")
    multiplier, n_v, n_h = nums[2], int(nums[3]), int(nums[4])
    # lamps, lumens, multiplier, n_v, n_h, type, units, w, l, h; ballast, future, watts
    data = nums[13:]
    if n_v < 2 or n_h < 1 or len(data) < n_v + n_h + n_v * n_h:
        raise PhotometryError(f"expected {n_v} vertical, {n_h} horizontal angles and "
                              f"{n_v * n_h} candela values, got {len(data)} numbers")
    v = np.array(data[:n_v])
    h = np.array(data[n_v:n_v + n_h])
    cd = np.array(data[n_v + n_h:n_v + n_h + n_v * n_h]).reshape(n_h, n_v) * multiplier
    if np.any(np.diff(v) <= 0) or v[0] < 0 or v[-1] > 180:
        raise PhotometryError("vertical angles must increase within 0..180")
    if int(nums[5]) != 1:
        raise PhotometryError(f"only photometric type C (1) is supported (got {int(nums[5])})")
    return v, h, cd


def azimuth_mean(h: np.ndarray, cd: np.ndarray) -> np.ndarray:
    """Mean over the horizontal planes, trapezoid-weighted by horizontal angle."""
    if len(h) == 1:
        return cd[0]
    w = np.zeros(len(h))
    dh = np.diff(h)
    w[:-1] += dh / 2
    w[1:] += dh / 2
    return (w[:, None] * cd).sum(0) / w.sum()


def resample(angles_deg, intensity) -> np.ndarray:
    """The uniform table (DISTRIBUTION_SAMPLES values over 0..180°), relative to its maximum."""
    a = np.asarray(angles_deg, float)
    i = np.asarray(intensity, float)
    theta = np.linspace(0.0, 180.0, DISTRIBUTION_SAMPLES)
    inside = (theta >= a[0]) & (theta <= a[-1])
    table = np.where(inside, np.interp(theta, a, i), 0.0)
    peak = table.max()
    if peak <= 0:
        raise PhotometryError("the distribution is zero everywhere")
    return table / peak


@functools.lru_cache(maxsize=32)  # by path and time: each service request's uploads are new
def _ies_table(path: str, mtime: int) -> np.ndarray:
    v, h, cd = parse_ies(Path(path).read_text(errors="replace"))
    return resample(v, azimuth_mean(h, cd))


def ies_table(path: Path) -> np.ndarray:
    return _ies_table(str(path), path.stat().st_mtime_ns)


def lookup(table: np.ndarray, cos_angle: np.ndarray) -> np.ndarray:
    """The table at the angles whose cosines are given, linear in θ (as the shader does)."""
    theta = np.degrees(np.arccos(np.clip(cos_angle, -1.0, 1.0)))
    x = theta / STEP_DEG
    i0 = np.clip(np.floor(x).astype(int), 0, DISTRIBUTION_SAMPLES - 2)
    t = x - i0
    return table[i0] * (1 - t) + table[i0 + 1] * t
