"""The lecture's three "real world" slides, rendered for docs/guides/truth.md:

- ``truth_real_vs_opengl.png``: the Cornell box in the classic model, path-traced (Mitsuba 3),
  and |difference|;
- ``truth_global_illumination.png``: Mitsuba direct against path, the ceiling beside each
  coloured wall marked (its colour measured is in the page's caption: ``--write`` prints it);
- ``truth_brdf_lobes.png``: the normalised Phong and Blinn lobes against GGX with Schlick's
  Fresnel and Smith's shadowing, as polar plots in the plane of incidence.

    python docs/gen/truth_figures.py --write   # writes examples/gallery/figures/truth_*.png
"""

from __future__ import annotations

import math
import sys
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[2]
FIGURES = ROOT / "examples" / "gallery" / "figures"  # shipped with the gallery; the docs copy them
SIZE = 128
LEFT, RIGHT, TOP = slice(int(SIZE * 0.1), int(SIZE * 0.28)), slice(int(SIZE * 0.72),
                                                                  int(SIZE * 0.9)), slice(3, 12)


def _srgb(hdr: np.ndarray, scale: float) -> np.ndarray:
    from wgpu_shade.image import to_8bit

    x = np.clip(hdr[..., :3] * scale, 0, None)
    return to_8bit(np.concatenate([x, np.ones_like(x[..., :1])], -1), "srgb")[..., :3]


def cornell() -> dict:
    from wgpu_shade import Scene
    from wgpu_shade.api import render_reference, render_truth

    s = Scene.parse(ROOT / "examples" / "gallery" / "mesh_cornell.json").update(
        {"render.width": SIZE, "render.height": SIZE, "render.hdr": True})
    return {"classic": render_reference(s).hdr[..., :3],
            "direct": render_truth(s, integrator="direct", spp=64),
            "path": render_truth(s, integrator="path", spp=256)}


def _strip(images: list[np.ndarray], gap: int = 4) -> np.ndarray:
    h = max(i.shape[0] for i in images)
    parts = []
    for i in images:
        parts += [i, np.full((h, gap, 3), 255, np.uint8)]
    return np.concatenate(parts[:-1], 1)


def _mark(img: np.ndarray, rows: slice, cols: slice, colour) -> np.ndarray:
    out = img.copy()
    for r in (rows.start, rows.stop - 1):
        out[r, cols] = colour
    for c in (cols.start, cols.stop - 1):
        out[rows, c] = colour
    return out


def ceiling(img: np.ndarray, cols: slice) -> np.ndarray:
    return img[TOP, cols].reshape(-1, 3).mean(0)


def real_vs_opengl(c: dict) -> tuple[np.ndarray, dict]:
    classic, path = c["classic"], c["path"].hdr
    diff = np.abs(classic - path).sum(-1, keepdims=True).repeat(3, -1)
    scale = 1 / max(np.percentile(path, 99), 1e-6)
    img = _strip([_srgb(classic, scale), _srgb(path, scale), _srgb(diff, 0.5 * scale)])
    return img, {"rmse": float(np.sqrt(np.mean((classic - path) ** 2))),
                 "noise": c["path"].noise_rmse}


def global_illumination(c: dict) -> tuple[np.ndarray, dict]:
    direct, path = c["direct"].hdr, c["path"].hdr
    scale = 1 / max(np.percentile(path, 99), 1e-6)
    shown = []
    for img in (direct, path):
        x = _mark(_srgb(img, scale), TOP, LEFT, (255, 255, 0))
        shown.append(_mark(x, TOP, RIGHT, (0, 255, 255)))
    nums = {f"{k}_{side}": ceiling(v, cols).round(3).tolist()
            for k, v in (("direct", direct), ("path", path))
            for side, cols in (("left", LEFT), ("right", RIGHT))}
    return _strip(shown), nums


def lobes() -> bytes:
    import io

    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    sys.path.insert(0, str(ROOT))
    from wgpu_shade.truth.bsdf import blinn_factor, phong_factor

    inc = math.radians(45)
    wi = np.array([-math.sin(inc), math.cos(inc)])  # towards the viewer, in the x–z plane
    t = np.linspace(-math.pi / 2, math.pi / 2, 721)
    wo = np.stack([np.sin(t), np.cos(t)], -1)
    fig, axes = plt.subplots(1, 3, subplot_kw={"projection": "polar"}, figsize=(11, 3.8))
    for ax, n in zip(axes, (10, 40, 160), strict=True):
        r = np.array([wi[0] * -1, wi[1]])  # the mirror direction
        phong = phong_factor(n) * np.maximum(wo @ r, 0) ** n
        h = wo + wi
        h /= np.linalg.norm(h, axis=1, keepdims=True)
        blinn = blinn_factor(n) * np.maximum(h[:, 1], 0) ** n
        a = math.sqrt(2 / (n + 2))  # GGX roughness of the same lobe width (Walter et al. 2007)
        d = a * a / (math.pi * ((h[:, 1] ** 2) * (a * a - 1) + 1) ** 2)
        f = 0.04 + 0.96 * (1 - np.clip(h @ wi, 0, 1)) ** 5

        def g1(cos, a=a):  # Smith's masking for GGX
            return 2 * cos / (cos + np.sqrt(a * a + (1 - a * a) * cos ** 2))

        cos_o, cos_i = np.clip(wo[:, 1], 1e-6, 1), wi[1]
        ggx = d * f * g1(cos_o) * g1(cos_i) / (4 * cos_o * cos_i) / 0.04  # F0 divided out
        for y, label in ((phong, "Phong (n+2)/2π"), (blinn, "Blinn exact"),
                         (ggx, "GGX·Schlick/F0")):
            ax.plot(t, y * cos_o, label=label)
        ax.set_theta_zero_location("N")
        ax.set_thetamin(-90)
        ax.set_thetamax(90)
        ax.set_title(f"n = {n} (GGX α = {a:.2f}), incidence 45°", fontsize=9)
        ax.set_yticklabels([])
    axes[0].legend(loc="lower left", fontsize=8, bbox_to_anchor=(-0.15, -0.2))
    buf = io.BytesIO()
    fig.savefig(buf, format="png", dpi=90, bbox_inches="tight")
    return buf.getvalue()


def write() -> dict:
    from PIL import Image

    c = cornell()
    img, n1 = real_vs_opengl(c)
    Image.fromarray(img).save(FIGURES / "truth_real_vs_opengl.png")
    img, n2 = global_illumination(c)
    Image.fromarray(img).save(FIGURES / "truth_global_illumination.png")
    (FIGURES / "truth_brdf_lobes.png").write_bytes(lobes())
    return {**n1, **n2}


if __name__ == "__main__":
    if sys.argv[1:] != ["--write"]:
        sys.exit("usage: python docs/gen/truth_figures.py --write")
    print(write())
