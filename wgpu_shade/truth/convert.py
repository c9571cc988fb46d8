"""A prepared scene as a Mitsuba 3 scene dict, and the list of conversions it took.

What maps one to one: meshes (the prepared geometry, world space, vertex normals), the camera
(gluLookAt + gluPerspective as Mitsuba's perspective sensor, fov on the y axis, the same image
size), Lambert diffuse (k_d as the ``diffuse`` BSDF's reflectance: classic k_d·I_d·(N·L) is
(k_d/π)·E with E = π·I_d·(N·L)), point and directional lights, emission (an area emitter of
radiance ``emission``).

What has no physical meaning is converted by a stated rule, each a :class:`Conversion` (field,
rule) in the result, never dropped silently; ``strict`` refuses the first instead, naming the
field (:class:`StrictError`):

- light ambient and the global ambient: left out (the classic model's stand-in for indirect
  light, which ``path`` computes);
- GL attenuation 1/(c1 + c2·d + c3·d²): read as 1/d², the intensity matched at the reference
  distance d_ref (the light's distance to the centre of the meshes' box):
  I = π·I_d·att(d_ref)·d_ref² (exact for c1 = c2 = 0, c3 = 1);
- a specular term: the classic lobe, energy-normalised (bsdf.py: Phong by (n + 2)/2π, Blinn by
  the exact (n + 2)(n + 4)/(8π(2^(−n/2) + n))), lit by the light's diffuse colour (a light has
  one colour in the truth; a different specular colour is a stated conversion);
- fog: left out;
- spot lights: Mitsuba's ``spot`` with the cutoff as its cutoff angle and the exponent's
  half-power angle as its beam width."""

from __future__ import annotations

import math
import os
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from ..assets import Prepared
from ..scene import transforms
from . import bsdf

FIELD_OF_VIEW_AXIS = "y"  # gluPerspective's fovy


@dataclass(frozen=True)
class Conversion:
    """One rule applied to a field with no direct physical counterpart."""

    field: str
    rule: str


class StrictError(ValueError):
    """``strict``: the scene needs a conversion; the message names the field."""


class _Notes:
    def __init__(self, strict: bool) -> None:
        self.strict, self.items = strict, []

    def add(self, field: str, rule: str) -> None:
        if self.strict:
            raise StrictError(f"{field}: {rule} (strict: no conversion allowed)")
        if not any(c.field == field for c in self.items):
            self.items.append(Conversion(field, rule))


def _rgb(c) -> dict:
    return {"type": "rgb", "value": [float(x) for x in c[:3]]}


def write_ply(path: Path, positions: np.ndarray, normals: np.ndarray, faces: np.ndarray) -> None:
    """A binary PLY with vertex normals, as Mitsuba's ``ply`` shape reads it."""
    from plyfile import PlyData, PlyElement

    v = np.empty(len(positions), [(k, "f4") for k in ("x", "y", "z", "nx", "ny", "nz")])
    for k, col in zip(("x", "y", "z"), positions.T, strict=True):
        v[k] = col
    for k, col in zip(("nx", "ny", "nz"), normals.T, strict=True):
        v[k] = col
    f = np.empty(len(faces), [("vertex_indices", "i4", (3,))])
    f["vertex_indices"] = faces
    PlyData([PlyElement.describe(v, "vertex"), PlyElement.describe(f, "face")]).write(str(path))


def _world(model: np.ndarray, data) -> tuple[np.ndarray, np.ndarray]:
    p = data.positions @ model[:3, :3].T + model[:3, 3]
    nm = np.linalg.inv(model[:3, :3]).T
    n = data.normals @ nm.T
    length = np.linalg.norm(n, axis=1, keepdims=True)
    return p, np.divide(n, length, out=np.zeros_like(n), where=length > 0)


def _box_centre(prepared: Prepared) -> np.ndarray:
    pts = [_world(m.transform.to_matrix(), g.data)[0]
           for m, g in zip(prepared.scene.meshes, prepared.geometry, strict=True)]
    allp = np.concatenate(pts) if pts else np.zeros((1, 3))
    return (allp.min(0) + allp.max(0)) / 2


def _bsdf(scene, i: int, notes: _Notes) -> dict:
    mesh = scene.meshes[i]
    m = scene.material_of(mesh.material)
    if max(m.specular[:3]) == 0:
        return {"type": "diffuse", "reflectance": _rgb(m.diffuse)}
    blinn = scene.render.specular == "blinn"
    spec = np.asarray(scene.light_specular(0)[:3], np.float64) if scene.lights else np.ones(3)
    diff = np.asarray(scene.light_diffuse(0)[:3], np.float64) if scene.lights else np.ones(3)
    if len(scene.lights) and not np.allclose(spec, diff):
        notes.add(f"meshes.{i}.material.specular",
                  "a light's specular colour differs from its diffuse one: the truth's lights "
                  "have one colour (the diffuse), the lobe keeps the material's k_s")
    return {"type": bsdf.NAME, "n": float(m.shininess), "blinn": blinn,
            **{f"kd_{c}": float(v) for c, v in zip("rgb", m.diffuse[:3], strict=True)},
            **{f"ks_{c}": float(v) for c, v in zip("rgb", m.specular[:3], strict=True)}}


def _light(scene, i: int, centre: np.ndarray, notes: _Notes) -> dict:
    light = scene.lights[i]
    p = np.asarray(light.position, np.float64)
    spot_dir = np.asarray(light.spot_direction, np.float64)
    if light.space == "camera":  # a headlight: where the camera puts it, in the world
        to_world = np.linalg.inv(transforms.view_matrix(scene.camera))
        p = to_world @ p
        spot_dir = to_world[:3, :3] @ spot_dir
    diffuse = np.asarray(scene.light_diffuse(i)[:3], np.float64)
    if max(light.ambient[:3]) > 0:
        notes.add(f"lights.{i}.ambient", "left out: the classic stand-in for indirect light")
    if p[3] == 0:
        d = p[:3] / np.linalg.norm(p[:3])
        return {"type": "directional", "direction": (-d).tolist(),
                "irradiance": _rgb(math.pi * diffuse)}
    pos = p[:3] / p[3]
    d_ref = max(float(np.linalg.norm(centre - pos)), 1e-6)
    att = _attenuation(light, d_ref)
    if att is None:  # 1/d² itself: no conversion
        att = 1.0 / d_ref ** 2
    else:
        c = (light.constant_attenuation, light.linear_attenuation, light.quadratic_attenuation)
        law = {"gl": "1/({:g} + {:g}·d + {:g}·d²)",
               "clamped": "min(1/({:g} + {:g}·d + {:g}·d²), 1)",
               "range_window": "glTF's range window"}[light.attenuation].format(*c)
        notes.add(f"lights.{i}.attenuation",
                  f"{light.attenuation} attenuation {law} read as 1/d², matched at "
                  f"d_ref = {d_ref:.3g} (the light to the meshes' centre)")
    intensity = math.pi * diffuse * att * d_ref ** 2
    if light.spot_cutoff != 180:
        notes.add(f"lights.{i}.spot_exponent",
                  "Mitsuba's spot: cutoff as cutoff_angle, the exponent's half-power angle as "
                  "beam_width")
        beam = (math.degrees(math.acos(0.5 ** (1 / light.spot_exponent)))
                if light.spot_exponent > 0 else light.spot_cutoff)
        return {"type": "spot", "intensity": _rgb(intensity),
                "cutoff_angle": float(light.spot_cutoff),
                "beam_width": float(min(beam, light.spot_cutoff)),
                "to_world": _look_at(pos, pos + spot_dir, None)}
    return {"type": "point", "position": pos.tolist(), "intensity": _rgb(intensity)}


def _attenuation(light, d: float) -> float | None:
    """The classic attenuation at distance ``d``; None where it is 1/d² exactly."""
    c1, c2, c3 = light.constant_attenuation, light.linear_attenuation, light.quadratic_attenuation
    form = light.attenuation
    if form == "inverse_square" or (form == "gl" and (c1, c2, c3) == (0, 0, 1)):
        return None
    if form == "range_window":
        return max(min(1 - (d / light.range) ** 4, 1.0), 0.0) / d ** 2
    att = 1.0 / (c1 + c2 * d + c3 * d ** 2)
    return min(att, 1.0) if form == "clamped" else att


def _look_at(eye, target, up):
    import mitsuba as mi

    ahead = np.asarray(target, np.float64) - np.asarray(eye, np.float64)
    if up is None:  # any up not parallel to the direction
        up = [0, 1, 0] if abs(ahead[1]) < 0.9 * np.linalg.norm(ahead) else [1, 0, 0]
    return mi.ScalarTransform4f().look_at(origin=list(map(float, eye)),
                                          target=list(map(float, target)),
                                          up=list(map(float, up)))


def to_mitsuba(prepared: Prepared, folder: Path, *, spp: int, integrator: str,
               strict: bool = False, max_depth: int = 8) -> tuple[dict, list[Conversion]]:
    """The Mitsuba scene dict of ``prepared`` (its meshes written as PLY files into
    ``folder``), and the conversions it took (see the module docstring)."""
    s = prepared.scene
    notes = _Notes(strict)
    cam = s.camera
    if cam.projection != "perspective":
        raise ValueError("camera.projection: only perspective cameras are converted yet")
    r = s.render
    if max(s.light_model.ambient[:3]) > 0:
        notes.add("light_model.ambient", "left out: the classic stand-in for indirect light")
    if s.fog is not None and s.fog.mode != "none":
        notes.add("fog", "left out (no participating medium)")
    out: dict[str, Any] = {
        "type": "scene",
        "integrator": ({"type": "direct"} if integrator == "direct"
                       else {"type": "path", "max_depth": max_depth}),
        "sensor": {"type": "perspective", "fov": float(cam.fovy),
                   "fov_axis": FIELD_OF_VIEW_AXIS, "near_clip": float(cam.near),
                   "far_clip": float(cam.far),
                   "to_world": _look_at(cam.eye, cam.center, cam.up),
                   "sampler": {"type": "independent", "sample_count": int(spp)},
                   "film": {"type": "hdrfilm", "width": r.width, "height": r.height,
                            "rfilter": {"type": "box"}, "pixel_format": "rgb"}},
    }
    centre = _box_centre(prepared)
    for i, (mesh, g) in enumerate(zip(s.meshes, prepared.geometry, strict=True)):
        p, n = _world(mesh.transform.to_matrix(), g.data)
        path = folder / f"mesh{i}.ply"
        write_ply(path, p, n, g.data.faces)
        shape = {"type": "ply", "filename": os.fspath(path), "face_normals": False,
                 "bsdf": _bsdf(s, i, notes)}
        emission = s.material_of(mesh.material).emission
        if max(emission[:3]) > 0:
            shape["emitter"] = {"type": "area", "radiance": _rgb(emission)}
        out[f"mesh{i}"] = shape
    for i in range(len(s.lights)):
        out[f"light{i}"] = _light(s, i, centre, notes)
    return out, notes.items
