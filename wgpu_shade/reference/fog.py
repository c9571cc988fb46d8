"""Fog (OpenGL 2.1 §3.10, and the depth-cue form): I = s·I + (1 − s)·I_fog at eye depth z."""

from __future__ import annotations

import numpy as np

from ..scene import Scene


def fog_factor(scene: Scene, z: np.ndarray) -> np.ndarray:
    """s in I = s·I + (1 - s)·I_dc at eye depth z."""
    f = scene.fog
    if f.mode in ("linear", "depth_cue"):
        zb, zf, sb, sf = (f.z_b, f.z_f, f.s_b, f.s_f) if f.mode == "depth_cue" else (
            f.end, f.start, 0.0, 1.0)
        if zf == zb:
            t = (z <= zf).astype(float)
        else:
            t = np.clip((z - zb) / (zf - zb), 0.0, 1.0)
        return sb + t * (sf - sb)
    if f.mode == "exp":
        return np.clip(np.exp(-f.density * z), 0, 1)
    return np.clip(np.exp(-((f.density * z) ** 2)), 0, 1)


def apply_fog(scene: Scene, rgba: np.ndarray, eye_z: np.ndarray) -> None:
    """Fog the (k, 4) fragments ``rgba`` at eye depths ``eye_z`` in place (alpha untouched)."""
    if scene.fog is None or scene.fog.mode == "none":
        return
    s = fog_factor(scene, eye_z)[:, None]
    rgba[:, :3] = s * rgba[:, :3] + (1 - s) * np.asarray(scene.fog.color[:3])
