"""The lighting equation in float64: OpenGL 2.1 §2.14.1 (eq. 2.1), written from the
specification, plus KHR_lights_punctual's range window and smooth cone and photometric
intensity diagrams.

Each light's incident part (:func:`incident`: the direction towards it and the scale its
attenuation form, spot cone and intensity distribution give) is kept apart from the reflection
model (:func:`reflect`: Phong or Blinn–Phong, diffuse and specular returned separately), as
three.js does with getPointLightInfo / RE_Direct_BlinnPhong.  :func:`light_points` sums them.

The arithmetic is written in a fixed order on purpose: the images are compared bit for bit
across refactors, and re-associating a product or a sum changes bits."""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from ..assets import Prepared, Spectra, photometry
from ..scene import Material, Mesh, Scene
from . import shadows

ON_SURFACE, SPECULAR_GATE = 1e-6, 1e-5  # see wgsl/lighting.wgsl


def unit(v: np.ndarray) -> np.ndarray:
    """Rows of ``v`` normalised; zero rows stay zero."""
    n = np.linalg.norm(v, axis=-1, keepdims=True)
    return np.divide(v, n, out=np.zeros_like(v), where=n > 0)


@dataclass
class EyeLights:
    """Eye-space light parameters, one row per light (colours: RGB, or spectra per bin)."""

    pos: np.ndarray
    ambient: np.ndarray
    diffuse: np.ndarray
    specular: np.ndarray
    spot_dir: np.ndarray
    spot_exp: np.ndarray
    spot_cutoff: np.ndarray
    k: np.ndarray
    form: list
    light: list  # the scene's Light of each row
    distribution: list  # per light: photometry table or None
    spectra: Spectra | None  # render.color = spectral:N: the scene's colours per bin
    occluders: np.ndarray | None = None  # some light has a shadow: what casts (shadows.py)


def eye_lights(prepared: Prepared, view: np.ndarray) -> EyeLights:
    """The scene's lights in eye space (``space = "world"`` ones moved by ``view``)."""
    scene, rows = prepared.scene, []
    for i, lt in enumerate(scene.lights):
        m = view if lt.space == "world" else np.eye(4)
        sd = m[:3, :3] @ np.asarray(lt.spot_direction, float)
        rows.append((m @ np.asarray(lt.position, float), lt.ambient[:3],
                     scene.light_diffuse(i)[:3], scene.light_specular(i)[:3], unit(sd),
                     lt.spot_exponent, lt.spot_cutoff,
                     (lt.constant_attenuation, lt.linear_attenuation, lt.quadratic_attenuation),
                     lt.attenuation))
    cols = list(zip(*rows, strict=True)) if rows else [[]] * 9
    arr = [np.asarray(c, float) for c in cols[:8]]
    sp = prepared.spectra
    if sp is not None and rows:  # spectral: the colours are per-bin spectra
        terms = np.stack(sp.lights)
        arr[1:4] = terms[:, 0], terms[:, 1], terms[:, 2]
    tris = shadows.occluders(prepared, view) if scene.has_shadows else None
    return EyeLights(*arr, list(cols[8]), list(scene.lights), prepared.distributions, sp, tris)


def seen(lights: EyeLights, i: int, p: np.ndarray) -> np.ndarray | None:
    """Light i's visibility at points p (shadows.visible), None for a light without shadow."""
    if lights.occluders is None or lights.light[i].shadow is None:
        return None
    lp = lights.pos[i]
    directional = lp[3] == 0
    to_light = (np.broadcast_to(unit(lp[:3]), p.shape) if directional
                else lp[:3] / lp[3] - p)
    return shadows.visible(lights.occluders, p, to_light, directional)


# --- the incident part: where the light comes from and how much of it arrives --------------

@dataclass
class Incident:
    """One light at k points: unit ``direction`` towards it (zero where the light lies on the
    surface) and the ``scale`` of its colours (attenuation × spot × distribution)."""

    direction: np.ndarray  # (k, 3)
    scale: np.ndarray  # (k,)


def attenuation(lights: EyeLights, i: int, d: np.ndarray) -> np.ndarray:
    """Light i's attenuation at distances d, by its form."""
    form = lights.form[i]
    if form == "inverse_square":
        return 1.0 / np.maximum(d * d, 1e-30)
    if form == "range_window":  # KHR_lights_punctual
        window = np.clip(1.0 - (d / lights.light[i].range) ** 4, 0.0, 1.0)
        return window / np.maximum(d * d, 1e-30)
    c1, c2, c3 = lights.k[i]
    scale = 1.0 / np.maximum(c1 + c2 * d + c3 * d * d, 1e-30)
    return np.minimum(scale, 1.0) if form == "clamped" else scale


def spot(lights: EyeLights, i: int, l_dir: np.ndarray, scale: np.ndarray) -> np.ndarray:
    """``scale`` times light i's spot cone: KHR's smooth cone, GL's cutoff and exponent, or
    nothing for a light that is no spot."""
    lt = lights.light[i]
    if lt.smooth_cone:  # KHR_lights_punctual's text, 0.001 included
        cos_a = (-l_dir) @ lights.spot_dir[i]
        cos_out = math.cos(math.radians(lt.spot_outer_angle))
        cos_in = math.cos(math.radians(lt.spot_inner_angle))
        t = np.clip((cos_a - cos_out) / max(0.001, cos_in - cos_out), 0.0, 1.0)
        return scale * t * t
    if lights.spot_cutoff[i] != 180:
        cos_a = (-l_dir) @ lights.spot_dir[i]
        inside = cos_a >= math.cos(math.radians(lights.spot_cutoff[i]))
        return scale * np.where(inside, np.maximum(cos_a, 0.0) ** lights.spot_exp[i], 0.0)
    return scale


def incident(lights: EyeLights, i: int, p: np.ndarray) -> Incident:
    """Light i as it arrives at eye-space points p."""
    lp = lights.pos[i]
    if lp[3] != 0:
        vp = lp[:3] / lp[3] - p  # homogeneous position: the point xyz / w
        d = np.linalg.norm(vp, axis=1)
        # the shaders' f32 tolerances, as rules: a light within 1e-6 of the point's eye
        # distance is on the surface (no direction), specular needs N·L > 1e-5
        on_surface = d <= ON_SURFACE * np.linalg.norm(p, axis=1)
        l_dir = np.where(on_surface[:, None], 0.0, unit(vp))
        scale = attenuation(lights, i, d)
    else:  # directional
        l_dir = np.broadcast_to(unit(lp[:3]), (len(p), 3))
        scale = np.ones(len(p))
    scale = spot(lights, i, l_dir, scale)
    if lights.distribution[i] is not None:
        scale = scale * photometry.lookup(lights.distribution[i], (-l_dir) @ lights.spot_dir[i])
    return Incident(l_dir, scale)


# --- the reflection model -----------------------------------------------------------------

@dataclass
class Surface:
    """Material terms at k points: ambient, diffuse (k, c), specular, emission (c,), alpha
    (k,), the global ambient light (c,) and the shininess; c = 3 (RGB) or spectral bins."""

    ka: np.ndarray
    kd: np.ndarray
    ks: np.ndarray
    ke: np.ndarray
    alpha: np.ndarray
    global_ambient: np.ndarray
    shininess: float


def surface(scene: Scene, lights: EyeLights, mat: Material, vcolor: np.ndarray | None,
            k: int) -> Surface:
    """The terms of ``mat`` at k points; vertex colours, when given, replace ambient and
    diffuse (GL's colour material) and give alpha."""
    ka = np.broadcast_to(np.asarray(mat.ambient[:3]), (k, 3))
    kd = np.broadcast_to(np.asarray(mat.diffuse[:3]), (k, 3))
    alpha = np.full(k, mat.opacity)
    if vcolor is not None:
        ka = kd = vcolor[:, :3]
        alpha = vcolor[:, 3]
    ks, ke = np.asarray(mat.specular[:3]), np.asarray(mat.emission[:3])
    global_ambient = np.asarray(scene.light_model.ambient[:3])
    sp, nb = lights.spectra, scene.render.spectral_bins
    if sp is not None:  # the same equation per wavelength bin, integrated to linear sRGB
        ka, kd, ks, ke = sp.materials[mat]
        ka, kd = np.broadcast_to(ka, (k, nb)), np.broadcast_to(kd, (k, nb))
        if vcolor is not None:  # the colour's spectrum: a combination of the primaries'
            ka = kd = vcolor[:, :3] @ sp.vertex_basis
        global_ambient = sp.global_ambient
    return Surface(ka, kd, ks, ke, alpha, global_ambient, mat.shininess)


def specular_base(n: np.ndarray, l_dir: np.ndarray, v: np.ndarray, ndl: np.ndarray,
                  blinn: bool) -> np.ndarray:
    """The clamped cosine raised to the shininess: N·H (Blinn) or R·V (Phong)."""
    if blinn:
        return np.maximum((n * unit(l_dir + v)).sum(1), 0.0)
    return np.maximum(((2 * ndl[:, None] * n - l_dir) * v).sum(1), 0.0)


def reflect(n: np.ndarray, l_dir: np.ndarray, v: np.ndarray, surf: Surface,
            diffuse: np.ndarray, specular: np.ndarray,
            blinn: bool) -> tuple[np.ndarray, np.ndarray]:
    """A light of colours ``diffuse`` and ``specular`` from unit directions l_dir, reflected
    at unit normals n towards the viewer v: its (diffuse, specular) parts, unscaled."""
    ndl = (n * l_dir).sum(1)
    reflected_diffuse = np.maximum(ndl, 0)[:, None] * surf.kd * diffuse
    s = specular_base(n, l_dir, v, ndl, blinn)
    spec = np.where(ndl > SPECULAR_GATE, s**surf.shininess, 0.0)  # numpy: 0**0 == 1 (GL)
    return reflected_diffuse, spec[:, None] * surf.ks * specular


# --- the equation -------------------------------------------------------------------------

def light_points(scene: Scene, lights: EyeLights, p: np.ndarray, n: np.ndarray,
                 mat: Material, vcolor: np.ndarray | None,
                 modulated: bool = False) -> np.ndarray | tuple[np.ndarray, np.ndarray]:
    """OpenGL 2.1 eq. 2.1 at eye-space points p with normals n (any length): (k, 4) RGBA;
    with ``modulated`` also the (k, 3) part a diffuse texture scales (see lighting.wgsl)."""
    k = len(p)
    surf = surface(scene, lights, mat, vcolor, k)
    n = unit(n)
    v = unit(-p) if scene.local_viewer else np.broadcast_to([0.0, 0.0, 1.0], (k, 3))
    c = surf.ke + surf.ka * surf.global_ambient
    mod = surf.ka * surf.global_ambient  # the part a texture scales (RGB only)
    blinn = scene.render.specular == "blinn"
    for i in range(len(lights.pos)):
        light = incident(lights, i, p)
        diffuse, specular = reflect(n, light.direction, v, surf, lights.diffuse[i],
                                    lights.specular[i], blinn)
        vis = seen(lights, i, p)
        if vis is not None:  # (the ambient term is never shadowed: lighting.wgsl's shadowed)
            diffuse, specular = diffuse * vis[:, None], specular * vis[:, None]
        term = surf.ka * lights.ambient[i] + diffuse
        mod = mod + light.scale[:, None] * term
        term = term + specular
        c = c + light.scale[:, None] * term
    if lights.spectra is not None:
        w = lights.spectra.weights
        c, mod = c @ w, mod @ w
    if scene.clamp_color:
        c = np.clip(c, 0.0, 1.0)
    rgba = np.concatenate([c, surf.alpha[:, None]], 1)
    return (rgba, mod) if modulated else rgba


def lit_rows(scene: Scene, lights: EyeLights, p: np.ndarray, n: np.ndarray,
             vcolor: np.ndarray | None, mat: Material) -> np.ndarray:
    """(k, 7) rows: the lit RGBA, then the part a texture scales."""
    return np.concatenate(light_points(scene, lights, p, n, mat, vcolor, modulated=True), 1)


def lit_both(scene: Scene, lights: EyeLights, p: np.ndarray, n: np.ndarray,
             vcolor: np.ndarray | None, front_m: Material, back_m: Material,
             mesh: Mesh) -> tuple[np.ndarray, np.ndarray]:
    """Front and back (k, 7) rows (the back lit with the reversed normal when two-sided)."""
    front = lit_rows(scene, lights, p, n, vcolor, front_m)
    if not scene.mesh_two_side(mesh):
        return front, front
    return front, lit_rows(scene, lights, p, -n, vcolor, back_m)
