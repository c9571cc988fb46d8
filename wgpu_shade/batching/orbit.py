"""``--orbit N``: a turntable.  Each scene is rendered from N camera azimuths, the eye turned
about the camera's up axis through the point it looks at (360°/N apart; a scene without a
camera gets its fitted one first), as frames ``NAME_orbit-000`` ...; after the run the frames
of each scene become an animated WebP and GIF (Pillow), and an MP4 where ``imageio-ffmpeg`` is
installed."""

from __future__ import annotations

import math
import re
from pathlib import Path
from typing import Any

import numpy as np

from ..api import resolved
from ..scene import Scene

FRAME_MS = 80  # each frame's time in the animations (12.5 frames a second)
FRAME = re.compile(r"(?P<base>.*)_orbit-(?P<k>\d{3})$")
ANIMATED = (".png", ".jpg", ".webp")  # frame formats Pillow reads back as pictures


def frame_name(name: str, k: int) -> str:
    return f"{name}_orbit-{k:03d}"


def orbit_camera(scene: Scene, degrees: float) -> Scene:
    """``scene`` seen from its camera turned by ``degrees`` about the camera's up axis through
    its centre (Rodrigues' rotation of eye - centre)."""
    s = resolved(scene)  # the fitted camera of a scene that names none
    cam = s.camera
    c, e = np.asarray(cam.center, np.float64), np.asarray(cam.eye, np.float64)
    u = np.asarray(cam.up, np.float64)
    u /= np.linalg.norm(u)
    v, t = e - c, math.radians(degrees)
    turned = v * math.cos(t) + np.cross(u, v) * math.sin(t) + u * (u @ v) * (1 - math.cos(t))
    return s.set("camera.eye", (c + turned).tolist())


def write_animations(out_dir: Path, rows: list[dict[str, Any]]) -> list[Path]:
    """For each scene whose orbit frames all rendered: ``NAME_orbit.webp`` and ``.gif`` (and
    ``.mp4`` with imageio-ffmpeg); returns the files written."""
    from PIL import Image as PILImage

    groups: dict[str, list[tuple[int, dict]]] = {}
    for r in rows:
        m = FRAME.match(r["name"])
        if m:
            groups.setdefault(m["base"], []).append((int(m["k"]), r))
    written = []
    for base, frames in groups.items():
        frames.sort(key=lambda kr: kr[0])
        if any(r["status"] != "ok" or Path(r["output"]).suffix not in ANIMATED
               for _, r in frames):
            continue
        images = [PILImage.open(out_dir / r["output"]).convert("RGBA") for _, r in frames]
        for suffix, extra in ((".webp", {"lossless": True}), (".gif", {"disposal": 2})):
            path = out_dir / f"{base}_orbit{suffix}"
            images[0].save(path, save_all=True, append_images=images[1:], duration=FRAME_MS,
                           loop=0, **extra)
            written.append(path)
        mp4 = _mp4(out_dir / f"{base}_orbit.mp4", images)
        if mp4 is not None:
            written.append(mp4)
    return written


def _mp4(path: Path, images: list) -> Path | None:
    try:
        import imageio.v2 as imageio
        import imageio_ffmpeg  # noqa: F401 - imageio's ffmpeg plugin needs it
    except ImportError:
        return None
    rgb = [np.asarray(im.convert("RGB")) for im in images]
    even = [f[: f.shape[0] // 2 * 2, : f.shape[1] // 2 * 2] for f in rgb]  # yuv420 wants even
    imageio.mimwrite(path, even, fps=1000 / FRAME_MS, macro_block_size=1)
    return path
