"""``wgpu-shade truth SCENE --report DIR``: how far the classic model is from the path-traced
image, split into its parts, each with RMSE (linear radiance), mean FLIP (sRGB, where
flip-evaluator is installed) and a difference image, the Monte Carlo noise beside every figure.

The chain, each step one change (images are linear HDR at the scene's size):

1. ``classic``: the float64 reference as written (ambient terms, GL attenuation, fog included);
2. ``classic, no ambient or fog``: the same without the ambient terms and fog, the classic
   model's stand-ins for indirect light and a medium (what the truth leaves out);
3. ``direct``: Mitsuba's direct illumination: the normalised BRDF, 1/d² lights and shadows;
4. ``path``: full global illumination.

Parts: ambient and fog (1 → 2), BRDF, normalisation and shadows (2 → 3), indirect light
(3 → 4), and the whole distance (1 → 4).  Then the fitted ambient (the cheapest step toward
the real world): the global ambient a, per channel, that brings ``direct`` + a·k_a closest to
``path`` in least squares (closed form: the ambient term is linear in a; k_a per pixel is the
classic render with the lights off and a unit ambient), and how much of the indirect part
(3 → 4) it removes."""

from __future__ import annotations

import json
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from .api import fitted_ambient, render_reference, render_truth
from .image import Image, to_8bit
from .scene import Scene

try:  # mean FLIP of the sRGB-encoded images (the bench extra)
    import flip_evaluator
except ImportError:  # pragma: no cover - depends on the extras installed
    flip_evaluator = None


@dataclass
class Part:
    name: str
    rmse: float
    flip: float | None
    image: str  # the difference image's file name


def _hdr(img: Image) -> np.ndarray:
    return np.asarray(img.hdr[..., :3], np.float64)


def _flip(a: np.ndarray, b: np.ndarray) -> float | None:
    if flip_evaluator is None:
        return None
    enc = [to_8bit(np.concatenate([x, np.ones_like(x[..., :1])], -1), "srgb")[..., :3] / 255.0
           for x in (a, b)]
    _, mean, _ = flip_evaluator.evaluate(enc[1].astype(np.float32), enc[0].astype(np.float32),
                                         "LDR", applyMagma=False)
    return float(mean)


def _difference(a: np.ndarray, b: np.ndarray, path: Path) -> None:
    """|a − b| summed over RGB, scaled to its 99th percentile, as a grey PNG."""
    d = np.abs(a - b).sum(-1)
    top = float(np.percentile(d, 99)) or 1.0
    g = np.clip(d / top, 0, 1)
    Image(to_8bit(np.dstack([g, g, g, np.ones_like(g)]), "linear")).save(path)


def _no_ambient(scene: Scene) -> Scene:
    changes = {"light_model.ambient": [0, 0, 0, 1], "fog": None}
    for i in range(len(scene.lights)):
        changes[f"lights.{i}.ambient"] = [0, 0, 0, 1]
    return scene.update(changes)


def _ambient_only(scene: Scene) -> Scene:
    """Lights off, global ambient 1: each pixel's k_a (what a unit ambient adds)."""
    return scene.update({"lights": [], "light_model.ambient": [1, 1, 1, 1], "fog": None})


def report(scene: Scene | dict | str | Path, out_dir: str | Path, *, spp: int = 16,
           path_spp: int | None = None) -> dict:
    """Writes ``out_dir/report.json``, ``report.md`` and the images; returns the report."""
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    s = Scene.parse(scene).update({"render.hdr": True})
    classic = _hdr(render_reference(s))
    plain = _hdr(render_reference(_no_ambient(s)))
    ka = _hdr(render_reference(_ambient_only(s)))
    direct = render_truth(s, integrator="direct", spp=spp)
    path = render_truth(s, integrator="path", spp=path_spp or 2 * spp)
    steps = [("ambient and fog (classic → classic, no ambient or fog)", classic, plain),
             ("BRDF, normalisation and shadows (→ direct)", plain, direct.hdr),
             ("indirect light (direct → path)", direct.hdr, path.hdr),
             ("the whole distance (classic → path)", classic, path.hdr)]
    parts = []
    for k, (name, a, b) in enumerate(steps):
        file = f"diff_{k}.png"
        _difference(a, b, out / file)
        parts.append(Part(name, float(np.sqrt(np.mean((a - b) ** 2))), _flip(a, b), file))
    a = fitted_ambient(direct.hdr, ka, path.hdr)  # on top of the physical direct light
    fitted = direct.hdr + a * ka
    before = float(np.sqrt(np.mean((direct.hdr - path.hdr) ** 2)))
    after = float(np.sqrt(np.mean((fitted - path.hdr) ** 2)))
    for name, img in (("classic", classic), ("direct", direct.hdr), ("path", path.hdr),
                      ("fitted_ambient", fitted)):
        Image(to_8bit(np.concatenate([img, np.ones_like(img[..., :1])], -1), "srgb"),
              hdr=None).save(out / f"{name}.png")
    result = {
        "scene": str(scene) if isinstance(scene, str | Path) else "<scene>",
        "size": [s.render.width, s.render.height],
        "noise_rmse": {"direct": direct.noise_rmse, "path": path.noise_rmse},
        "spp": {"direct": direct.spp, "path": path.spp},
        "seconds": {"direct": round(direct.seconds, 2), "path": round(path.seconds, 2)},
        "parts": [vars(p) for p in parts],
        "conversions": [vars(c) for c in direct.conversions],
        "fitted_ambient": {"ambient": a.tolist(), "rmse_to_path_before": before,
                           "rmse_to_path_after": after,
                           "removed": 1 - after / before if before > 0 else 0.0},
    }
    (out / "report.json").write_text(json.dumps(result, indent=1))
    (out / "report.md").write_text(markdown(result))
    return result


def markdown(r: dict) -> str:
    noise = r["noise_rmse"]
    lines = [f"# The classic model against light transport: {r['scene']}", "",
             f"{r['size'][0]}×{r['size'][1]}; Mitsuba direct {r['spp']['direct']} spp, path "
             f"{r['spp']['path']} spp, two seeds each; Monte Carlo noise (standard error, "
             f"linear) direct {noise['direct']:.3g}, path {noise['path']:.3g}.", "",
             "| part | RMSE (linear) | mean FLIP | difference |", "|---|---:|---:|---|"]
    for p in r["parts"]:
        flip = "—" if p["flip"] is None else f"{p['flip']:.4f}"
        lines.append(f"| {p['name']} | {p['rmse']:.4g} | {flip} | ![]({p['image']}) |")
    f = r["fitted_ambient"]
    lines += ["", f"Fitted global ambient {[round(x, 4) for x in f['ambient']]} on top of "
              f"direct: RMSE to path {f['rmse_to_path_before']:.4g} → "
              f"{f['rmse_to_path_after']:.4g} ({100 * f['removed']:.0f} % of the indirect part "
              "removed).", "", "Conversions:", ""]
    lines += [f"- `{c['field']}`: {c['rule']}" for c in r["conversions"]] or ["- none"]
    return "\n".join(lines) + "\n"
