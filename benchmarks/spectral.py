"""Spectral colour benchmark: what the RGB restriction costs in colour, and what spectral:N costs in
time, on a scene built to show it (examples/gallery/spectral_metamers.json).

The scene: three metameric pairs of spheres under a sodium-like lamp (a Gaussian band at 589 nm,
20 nm FWHM).  Each pair is one RGB colour under D65 — top row its smooth Jakob–Hanika spectrum,
bottom row the same colour with a 95 % notch at 589 nm (30 nm wide), re-balanced elsewhere so
that it still matches under D65 (to 1e-4).  In ``rgb`` both members of a pair are the same RGB,
lit by the lamp's RGB; the notched ones are nearly black in the lamp's light.

Per colour mode (``rgb``, ``spectral:N`` for N = 4, 8, 16, 32, 81, 405): mean CIEDE2000 over the
covered pixels of the GPU's linear float image (``hdr``, clipped to [0, 1] as displayed) against
``spectral:81``, and the median wall time of ``Renderer.render`` (one Renderer, the modes
interleaved frame by frame).  ``spectral:81`` against the float64 reference's is listed too.

The binning table (numpy, no render) measures the quadrature itself: a bin holds a spectrum's
average and the lighting multiplies averages, so per N it lists the XYZ error (/ Y) and CIEDE2000
of a reflectance notched at 589 nm (95 %, 20 nm FWHM, tabulated at 1 nm) under the lamp against
a 1 nm sum of the same spectra with the same CIE tables.

    PYTHONPATH=. python benchmarks/spectral.py                 # full run, writes docs/benchmarks/
    PYTHONPATH=. python benchmarks/spectral.py --quick         # smoke run, writes nothing
    PYTHONPATH=. python benchmarks/spectral.py --write-scenes  # regenerate the scene JSON
    PYTHONPATH=. python benchmarks/spectral.py --binning       # the binning table only
"""

from __future__ import annotations

import argparse
import json
import statistics
import sys
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parent.parent
if str(ROOT) not in sys.path:
    sys.path.insert(0, str(ROOT))

from benchmarks.common import run_header  # noqa: E402
from wgpu_shade import Renderer  # noqa: E402
from wgpu_shade import colorimetry as cm  # noqa: E402
from wgpu_shade.reference import render_reference  # noqa: E402

SCENE = ROOT / "examples" / "gallery" / "spectral_metamers.json"
MODES = ("rgb", "spectral:4", "spectral:8", "spectral:16", "spectral:32", "spectral:81",
         "spectral:405")
REFERENCE_MODE = "spectral:81"
SIZE = 256
LAMP_NM, LAMP_FWHM = 589.0, 20.0
NOTCH_DEPTH, NOTCH_FWHM = 0.95, 30.0
PAIR_RGB = ((0.7, 0.45, 0.15), (0.45, 0.6, 0.25), (0.6, 0.55, 0.5))
BINNING_N = (4, 8, 16, 32, 81, 162, 405)
BINNING_NOTCH_FWHM = 20.0  # the binning table's notch (tests/reference/test_spectral.py's)


# -- the scene --------------------------------------------------------------------------------
def metamer(rgb: tuple[float, float, float]) -> tuple[np.ndarray, np.ndarray]:
    """(smooth, notched) reflectances at the 81 CIE wavelengths, both ``rgb`` under D65."""
    wl = cm.wavelengths()
    b = cm.bins(81)
    a = (b.weights * b.d65[:, None]).T
    smooth = cm.rgb_to_reflectance(rgb, 81)
    sigma = NOTCH_FWHM / 2.3548
    notched = smooth * (1 - NOTCH_DEPTH * np.exp(-0.5 * ((wl - LAMP_NM) / sigma) ** 2))
    free = np.abs(wl - LAMP_NM) > 0.75 * NOTCH_FWHM  # rebalance away from the notch only
    for _ in range(100):
        r = a @ notched - np.asarray(rgb)
        notched[free] -= a[:, free].T @ np.linalg.solve(a[:, free] @ a[:, free].T, r)
        notched = np.clip(notched, 0, 1)
    return smooth, notched


def metamer_scene(size: int = SIZE, color: str = "rgb") -> dict:
    mats, meshes = {}, []
    for j, rgb in enumerate(PAIR_RGB):
        for row, spec in enumerate(metamer(rgb)):
            name = f"pair{j}_{'smooth' if row == 0 else 'notched'}"
            mats[name] = {"diffuse": [*rgb, 1], "ambient": [0, 0, 0],
                          "diffuse_spectrum": [round(float(v), 4) for v in spec]}
            meshes.append({"primitive": "sphere", "subdivisions": 4, "radius": 0.8,
                           "material": name,
                           "transform": {"translate": [1.9 * (j - 1), 0.95 - 1.9 * row, 0]}})
    return {
        "camera": {"eye": [0, 0, 8], "center": [0, 0, 0], "fovy": 36},
        "render": {"width": size, "height": round(size * 2 / 3), "color": color,
                   "background": [0.02, 0.02, 0.02, 1]},
        "light_model": {"ambient": [0, 0, 0]},
        "lights": [{"position": [2, 3, 6, 1], "diffuse": [0.45, 0.45, 0.45],
                    "specular": [0, 0, 0],
                    "spectrum": {"peak_nm": LAMP_NM, "fwhm_nm": LAMP_FWHM}}],
        "materials": mats,
        "meshes": meshes,
    }


def write_scenes() -> None:
    SCENE.write_text(json.dumps(metamer_scene(240), indent=1) + "\n")
    print("wrote", SCENE)


def scene_in(mode: str, size: int) -> dict:
    s = json.loads(SCENE.read_text())
    s["render"].update(color=mode, width=size, height=round(size * 2 / 3), hdr=True)
    return s


# -- measurement ------------------------------------------------------------------------------
def binning_errors() -> list[dict]:
    """Per N: the notched reflectance under the lamp, binned (as assets.spectra bins it: averages
    multiplied), against the 1 nm sum; errors in XYZ relative to Y, and CIEDE2000."""
    from wgpu_shade.scene import Spectrum

    wl1 = np.arange(380.0, 781.0)
    sigma = BINNING_NOTCH_FWHM / 2.3548
    rho = 0.6 * (1 - NOTCH_DEPTH * np.exp(-0.5 * ((wl1 - LAMP_NM) / sigma) ** 2))
    lamp = Spectrum(peak_nm=LAMP_NM, fwhm_nm=LAMP_FWHM).sampled()
    wl, cmf, _ = cm.tables()
    cmf1 = np.stack([np.interp(wl1, wl, cmf[:, j]) for j in range(3)], 1)
    line = np.interp(wl1, *lamp)
    truth = (line * rho) @ cmf1 / (line @ cmf1[:, 1])  # a white surface: Y = 1
    lum = cm.luminance(cm.bins(cm.REFERENCE_BINS).average(*lamp))  # as assets.spectra does
    rows = []
    for n in BINNING_N:
        b = cm.bins(n)
        xyz = cm.SRGB_TO_XYZ @ ((b.average(*lamp) / lum * b.average(wl1, rho)) @ b.weights)
        err = (xyz - truth) / truth[1]
        de = cm.delta_e_2000(cm.xyz_to_lab(xyz), cm.xyz_to_lab(truth))
        rows.append({"bins": n, "width_nm": b.width, "dx": float(err[0]), "dy": float(err[1]),
                     "dz": float(err[2]), "delta_e": float(de)})
    return rows


def binning_markdown(rows: list[dict]) -> list[str]:
    lines = ["", f"Binning alone: a reflectance notched at {LAMP_NM:.0f} nm "
             f"({100 * NOTCH_DEPTH:.0f} %, {BINNING_NOTCH_FWHM:.0f} nm FWHM, tabulated at 1 nm) "
             "under the "
             "lamp, N bins against a 1 nm sum of the same spectra (XYZ error / Y; ΔE2000).", "",
             "| N | bin width nm | ΔX / Y | ΔY / Y | ΔZ / Y | ΔE2000 |",
             "|---:|---:|---:|---:|---:|---:|"]
    for r in rows:
        lines.append(f"| {r['bins']} | {r['width_nm']:.2f} | {100 * r['dx']:+.2f} % | "
                     f"{100 * r['dy']:+.2f} % | {100 * r['dz']:+.3f} % | {r['delta_e']:.2f} |")
    return lines


def mean_delta_e(img: np.ndarray, ref: np.ndarray, mask: np.ndarray) -> float:
    return float(cm.delta_e_images(img, ref)[mask].mean())


def run(size: int, frames: int, warmup: int) -> tuple[list[dict], dict]:
    renderer = Renderer(adapter="lavapipe")
    scenes = {m: scene_in(m, size) for m in MODES}
    images = {m: renderer.render(scenes[m]) for m in MODES}
    for _ in range(warmup):
        for m in MODES:
            renderer.render(scenes[m])
    times: dict[str, list[float]] = {m: [] for m in MODES}
    for k in range(frames):  # interleaved, order reversed every other round
        for m in (MODES if k % 2 == 0 else MODES[::-1]):
            t = time.perf_counter()
            renderer.render(scenes[m])
            times[m].append(1e3 * (time.perf_counter() - t))
    ref_scene = dict(scenes[REFERENCE_MODE])
    ref = render_reference(ref_scene)
    mask = ref.info["mesh_id"] >= 0
    truth = images[REFERENCE_MODE].hdr
    rows = []
    for m in MODES:
        rows.append({"mode": m, "bins": 0 if m == "rgb" else int(m.split(":")[1]),
                     "delta_e": mean_delta_e(images[m].hdr, truth, mask),
                     "delta_e_p95": float(np.percentile(
                         cm.delta_e_images(images[m].hdr, truth)[mask], 95)),
                     "ms": statistics.median(times[m]),
                     "ms_p10": float(np.percentile(times[m], 10)),
                     "ms_p90": float(np.percentile(times[m], 90))})
    extra = {"gpu_vs_reference_delta_e": mean_delta_e(truth, ref.hdr, mask),
             "covered": int(mask.sum()), "adapter": renderer.info.get("device", "?"),
             "description": renderer.info.get("description", "")}
    return rows, extra


def plot(rows: list[dict], path: Path) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    spec = [r for r in rows if r["bins"]]
    rgb = next(r for r in rows if not r["bins"])
    err = [r for r in spec if r["mode"] != REFERENCE_MODE]
    fig, (ax1, ax2) = plt.subplots(1, 2, figsize=(10, 4))
    ns, ne = [r["bins"] for r in spec], [r["bins"] for r in err]
    ax1.plot(ne, [r["delta_e"] for r in err], "o-", label="spectral:N")
    ax1.axhline(rgb["delta_e"], color="C3", ls="--", label=f"rgb ({rgb['delta_e']:.1f})")
    ax1.set_xscale("log", base=2)
    ax1.set_xticks(ne, [str(n) for n in ne])
    ax1.set_xlabel("wavelength bins N")
    ax1.set_ylabel("mean CIEDE2000 vs spectral:81")
    ax1.set_title("colour error, metamers under a 589 nm lamp")
    ax1.legend()
    ax1.grid(alpha=0.3)
    ax2.plot(ns, [r["ms"] for r in spec], "o-", label="spectral:N")
    ax2.axhline(rgb["ms"], color="C3", ls="--", label=f"rgb ({rgb['ms']:.1f} ms)")
    ax2.set_xscale("log", base=2)
    ax2.set_xticks(ns, [str(n) for n in ns])
    ax2.set_xlabel("wavelength bins N")
    ax2.set_ylabel("ms per frame (median)")
    ax2.set_title("time per frame (lavapipe)")
    ax2.legend()
    ax2.grid(alpha=0.3)
    fig.tight_layout()
    fig.savefig(path, dpi=110)


def markdown(rows: list[dict], extra: dict, meta: dict, binning: list[dict]) -> str:
    lines = ["# Spectral colour benchmark: the RGB restriction's error, spectral:N's cost", ""]
    lines += [f"- {k}: {v}" for k, v in meta.items()]
    lines += ["", f"Scene: `examples/gallery/spectral_metamers.json` at {meta['size']} "
              f"(three metameric pairs under a {LAMP_NM:.0f} nm, {LAMP_FWHM:.0f} nm FWHM lamp; "
              "see the benchmark's docstring). ΔE: CIEDE2000 per covered pixel "
              f"({extra['covered']} pixels) of the GPU's linear float image, clipped to [0, 1], "
              "against the GPU's `spectral:81`; ms: median wall time of `Renderer.render` "
              "(p10–p90 beside it), the modes interleaved frame by frame.", "",
              "| color | mean ΔE2000 | p95 ΔE2000 | ms per frame | p10–p90 |",
              "|---|---:|---:|---:|---:|"]
    for r in rows:
        lines.append(f"| `{r['mode']}` | {r['delta_e']:.2f} | {r['delta_e_p95']:.2f} | "
                     f"{r['ms']:.2f} | {r['ms_p10']:.1f}–{r['ms_p90']:.1f} |")
    lines += ["", f"GPU `spectral:81` against the float64 reference's `spectral:81`: mean ΔE2000 "
              f"{extra['gpu_vs_reference_delta_e']:.1e}.", "",
              "![colour error and time against N](spectral.png)"]
    return "\n".join([*lines, *binning_markdown(binning), ""])


def main(argv: list[str] | None = None) -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--frames", type=int, default=20)
    ap.add_argument("--warmup", type=int, default=3)
    ap.add_argument("--size", type=int, default=SIZE)
    ap.add_argument("--quick", action="store_true", help="a few small frames, writes nothing")
    ap.add_argument("--write-scenes", action="store_true", help="regenerate the scene JSON")
    ap.add_argument("--binning", action="store_true", help="the binning table only (no render)")
    ap.add_argument("--out", type=Path, default=ROOT / "docs" / "benchmarks")
    a = ap.parse_args(argv)
    if a.write_scenes:
        write_scenes()
        return
    binning = binning_errors()
    print("\n".join(binning_markdown(binning)))
    if a.binning:
        return
    if a.quick:
        a.frames, a.warmup, a.size = 2, 1, 64
    t0 = time.time()
    rows, extra = run(a.size, a.frames, a.warmup)
    for r in rows:
        print(f"{r['mode']:>12}  ΔE {r['delta_e']:6.2f}  {r['ms']:7.2f} ms")
    print(f"gpu vs reference (spectral:81): ΔE {extra['gpu_vs_reference_delta_e']:.4f}")
    if a.quick:
        return
    meta = run_header(f"{extra['adapter']} ({extra['description']})",
                      size=f"{a.size}×{round(a.size * 2 / 3)}",
                      frames=f"{a.frames} timed + {a.warmup} warm-up per mode",
                      **{"run time": f"{time.time() - t0:.0f} s"})
    a.out.mkdir(parents=True, exist_ok=True)
    plot(rows, a.out / "spectral.png")
    (a.out / "spectral.md").write_text(markdown(rows, extra, meta, binning))
    print("wrote", a.out / "spectral.md", a.out / "spectral.png")


if __name__ == "__main__":
    main()
