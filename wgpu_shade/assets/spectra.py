"""A scene's colours per wavelength bin (render.color = spectral:N), or its spectra reduced to RGB
(render.color = rgb), for the renderer and the reference alike.

Spectral mode, N bins (colorimetry.py):

* a light term (ambient, diffuse, specular) is the light's spectrum S — D65 by default, else its
  ``spectrum`` normalised to D65's luminance — filtered by the term's colour: S · ρ(rgb), where
  ρ(rgb) is the Jakob–Hanika reflectance of rgb fitted against the same N bins (a white colour is
  a flat 1: the spectrum itself);
* a material's ambient / diffuse / specular reflectance is its ``*_spectrum`` or ρ(rgb); its
  emission (and the global ambient light) is coloured like a light term.

So an RGB-only scene under white lights renders the same in both modes (the fit round-trips
exactly); products of two coloured RGB spectra (a coloured light on a coloured surface) differ
from the product of the RGBs, as real spectra do.

RGB mode reduces every spectrum to RGB once, at 81 bins: a reflectance to its colour under D65
(flat 1 -> white), a light's spectrum to its colour (D65 -> white), multiplying the term's RGB.
That is the RGB restriction; the spectral benchmark measures what it costs.
"""

from __future__ import annotations

import functools
from itertools import chain
from operator import attrgetter

import numpy as np

from .. import colorimetry as cm
from ..scene import Light, Material, RenderSettings, Scene, SceneError, Spectrum
from ..scene.paths import resolve
from . import photometry

REFLECTANCE_TERMS = ("ambient", "diffuse", "specular")
MATERIAL_TERMS = (*REFLECTANCE_TERMS, "emission")  # rows of a material in the tables


@functools.lru_cache(maxsize=256)  # scenes bring their own spectra: bounded
def binned(spectrum: Spectrum, n: int) -> np.ndarray:
    return cm.bins(n).average(*spectrum.sampled())


@functools.lru_cache(maxsize=256)
def light_power(spectrum: Spectrum | None, n: int, where: str = "spectrum") -> np.ndarray:
    """Per-bin relative power of a light (or emission) spectrum, D65's luminance; None: D65."""
    if spectrum is None:
        return cm.bins(n).d65
    lum = cm.luminance(binned(spectrum, cm.REFERENCE_BINS))
    if not lum > 0:
        raise SceneError(f"{where}: the spectrum has no visible light (luminance 0 over "
                         f"{cm.LAMBDA_MIN:.0f}..{cm.LAMBDA_MAX:.0f} nm)")
    return binned(spectrum, n) / lum


def light_terms(scene: Scene, i: int, n: int) -> np.ndarray:
    """(3, n): light i's ambient, diffuse and specular spectral power."""
    light = scene.lights[i]
    s = light_power(light.spectrum, n, f"lights.{i}.spectrum")
    colours = (light.ambient, scene.light_diffuse(i), scene.light_specular(i))
    return np.stack([s * cm.rgb_to_reflectance(c, n) for c in colours])


def material_terms(m: Material, n: int, where: str = "materials") -> np.ndarray:
    """(4, n): ambient, diffuse, specular reflectance and emission power."""
    rows = []
    for t in REFLECTANCE_TERMS:
        spec = getattr(m, f"{t}_spectrum")
        rows.append(binned(spec, n) if spec is not None
                    else cm.rgb_to_reflectance(getattr(m, t), n))
    e = light_power(m.emission_spectrum, n, f"{where}.emission_spectrum")
    rows.append(e * cm.rgb_to_reflectance(m.emission, n))
    return np.stack(rows)


def global_ambient(scene: Scene, n: int) -> np.ndarray:
    return cm.rgb_to_emission(scene.light_model.ambient, n)


def weights(n: int) -> np.ndarray:
    """(n, 3): per-bin spectral power -> linear sRGB."""
    return cm.bins(n).weights


# -- rgb mode ---------------------------------------------------------------------------------
def _reduce_material(m: Material) -> Material:
    b = cm.bins(cm.REFERENCE_BINS)
    upd: dict = {}
    for t in REFLECTANCE_TERMS:
        spec = getattr(m, f"{t}_spectrum")
        if spec is not None:
            rgb = b.reflectance_rgb(binned(spec, cm.REFERENCE_BINS))
            upd[t] = (*rgb.tolist(), getattr(m, t)[3])
            upd[f"{t}_spectrum"] = None
    if m.emission_spectrum is not None:
        rgb = b.rgb(light_power(m.emission_spectrum, cm.REFERENCE_BINS))
        upd["emission"] = (*(np.asarray(m.emission[:3]) * rgb).tolist(), m.emission[3])
        upd["emission_spectrum"] = None
    return m.model_copy(update=upd) if upd else m


def _reduce_light(scene: Scene, i: int) -> Light:
    light = scene.lights[i]
    if light.spectrum is None:
        return light
    rgb = cm.bins(cm.REFERENCE_BINS).rgb(light_power(light.spectrum, cm.REFERENCE_BINS,
                                                     f"lights.{i}.spectrum"))

    def f(c):
        return (*(np.asarray(c[:3]) * rgb).tolist(), c[3])

    return light.model_copy(update={"ambient": f(light.ambient),
                                    "diffuse": f(scene.light_diffuse(i)),
                                    "specular": f(scene.light_specular(i)), "spectrum": None})


def has_spectra(scene: Scene) -> bool:
    """Some light or material (named or inline) gives a spectrum."""
    if any(light.spectrum is not None for light in scene.lights):
        return True
    none, spectra = (None,) * len(MATERIAL_TERMS), _MATERIAL_SPECTRA
    refs = chain(scene.materials.values(),
                 chain.from_iterable(map(_MESH_REFS, scene.meshes)))
    # (a reference is a name, an inline Material or None: isinstance of str is the quick test)
    return any(spectra(m) != none for m in refs if m is not None and not isinstance(m, str))


_MATERIAL_SPECTRA = attrgetter(*(f"{t}_spectrum" for t in MATERIAL_TERMS))
_MESH_REFS = attrgetter("material", "back_material")


def check_rgb_only(render: RenderSettings, where: str, textured: bool) -> None:
    """Textures are RGB only: with spectral colour, an error at ``where`` (texels are not
    upsampled to spectra; per-vertex colours are, see colorimetry.vertex_color_basis)."""
    if render.spectral_bins and textured:
        raise SceneError(f"{where}: textures and alpha_mode 'mask' need render.color 'rgb' "
                         f"(got {render.color!r}; the texture shaders, which also run the mask "
                         f"test, are RGB only)")


def to_rgb(scene: Scene) -> Scene:
    """The scene as the renderers take it: in rgb mode with its spectra reduced to RGB; in
    spectral mode checked (per-vertex colours are RGB only)."""
    if scene.render.spectral_bins:
        return scene
    if not has_spectra(scene):
        return scene
    meshes = [mesh.model_copy(update={k: _reduce_material(getattr(mesh, k))
                                      for k in ("material", "back_material")
                                      if isinstance(getattr(mesh, k), Material)})
              for mesh in scene.meshes]
    return scene.model_copy(update={
        "lights": [_reduce_light(scene, i) for i in range(len(scene.lights))],
        "materials": {k: _reduce_material(m) for k, m in scene.materials.items()},
        "meshes": meshes})


# -- intensity diagrams -----------------------------------------------------------------------
def distribution_table(scene: Scene, i: int) -> np.ndarray | None:
    """Light i's intensity diagram resampled (photometry.py), or None."""
    d = scene.lights[i].distribution
    if d is None:
        return None
    if d.ies is None:
        return photometry.resample(d.angles_deg, d.intensity)
    where = f"lights.{i}.distribution.ies"
    p = resolve(d.ies, scene.base_dir, where)
    try:
        return photometry.ies_table(p)
    except OSError as e:  # named as the scene gives it, never by its server path
        raise SceneError(f"{where}: cannot read {d.ies!r}: {e.strerror}") from None
    except (ValueError, OverflowError) as e:  # PhotometryError, or nan / inf counts
        raise SceneError(f"{where}: {d.ies!r}: {e}") from None
