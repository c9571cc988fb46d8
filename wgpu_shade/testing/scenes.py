"""Random scenes over the whole schema, for differential testing (testing.differential): lights
of every kind and attenuation form, materials (translucent, masked, textured, spectral),
primitives and inline triangles that cross each clip plane or reach behind the eye, transforms,
and every render option.  Images are small and triangle counts capped, so that rendering a
scene twice (a long-lived renderer, a fresh one) and through the float64 reference stays cheap.
A scene is a plain dict: JSON, as a user or the service would send it."""

from __future__ import annotations

import random
from pathlib import Path

import numpy as np

from ..scene import ATTENUATION_FORMS, TRANSPARENCY_MODES
from ..scene.transforms import look_at

MAX_SIDE = 64  # image width / height
PRIMITIVES = {"sphere": (0, 2), "torus": (1, 2), "cube": (0, 1), "plane": (0, 2)}  # subdivisions
TEXTURE = Path(__file__).resolve().parents[2] / "examples" / "meshes" / "checker.png"
# clip planes a big triangle is placed across: the frame's four sides, near, far, and the eye
CLIP_PLANES = ("left", "right", "bottom", "top", "near", "far", "eye")


def _unit(rng: random.Random) -> float:
    return round(rng.random(), 3)


def colour(rng: random.Random, alpha: float = 1.0) -> list[float]:
    return [_unit(rng), _unit(rng), _unit(rng), alpha]


def light(rng: random.Random) -> dict:
    kind = rng.choice(["directional", "point", "spot"])
    pos = [round(rng.uniform(-3, 3), 2), round(rng.uniform(-1, 3), 2),
           round(rng.uniform(-1, 4), 2)]
    out: dict = {"diffuse": colour(rng), "specular": colour(rng),
                 "ambient": [round(0.3 * _unit(rng), 3) for _ in range(3)] + [1.0],
                 "space": rng.choice(["world", "world", "camera"]),
                 "position": [*pos, 0.0 if kind == "directional" else 1.0]}
    if kind == "directional":
        return out
    form = rng.choice(ATTENUATION_FORMS)
    out.update(attenuation=form, constant_attenuation=round(rng.uniform(0.2, 2), 2),
               linear_attenuation=round(rng.uniform(0, 0.5), 2),
               quadratic_attenuation=round(rng.uniform(0, 0.3), 2))
    if form == "range_window":
        out["range"] = round(rng.uniform(2, 12), 2)
    if rng.random() < 0.15:  # a light touching the surface (at the origin-ish object)
        out["position"] = [0.0, 0.0, round(rng.uniform(0.9, 1.1), 3), 1.0]
    if kind == "spot":
        out.update(spot_direction=[-v for v in pos], spot_exponent=rng.choice([0, 2, 16, 100]))
        if rng.random() < 0.5:
            out["spot_cutoff"] = round(rng.uniform(5, 90), 1)
        else:
            outer = round(rng.uniform(10, 60), 1)
            out.update(spot_outer_angle=outer, spot_inner_angle=round(outer * _unit(rng), 1))
    return out


def material(rng: random.Random, translucent: bool, textured: bool, spectral: bool) -> dict:
    alpha = round(rng.uniform(0.2, 0.9), 2) if translucent else 1.0
    out: dict = {"ambient": colour(rng), "diffuse": colour(rng, alpha),
                 "specular": colour(rng), "emission": [round(0.2 * _unit(rng), 3)] * 3 + [1],
                 "shininess": rng.choice([0, 1, 8, 32, 128, 1000, 1e5])}
    if translucent and not spectral and rng.random() < 0.3:  # (mask: the texture shaders)
        out.update(alpha_mode="mask", alpha_cutoff=round(rng.uniform(0.1, 0.9), 2))
    if textured:
        out["diffuse_texture"] = TEXTURE.name
    if spectral and rng.random() < 0.5:
        out["diffuse_spectrum"] = {"peak_nm": round(rng.uniform(420, 680)), "fwhm_nm": 60}
    return out


def clip_triangle(rng: random.Random, plane: str, near: float, far: float) -> dict:
    """An inline triangle (eye space, camera at the origin looking down -z: the mesh's
    transform is the camera's inverse, set by the caller) across one clip plane."""
    z = -rng.uniform(max(near * 4, 1.5), max(min(far / 4, 4), near * 5))
    s = abs(z) * rng.uniform(0.3, 0.5)  # inside the frame at depth z for fovy >= 45
    big = abs(z) * rng.uniform(3, 8)  # well outside it
    corners = {
        "left": [[-big, -s, z], [s, -s, z], [0.0, s, z]],
        "right": [[big, -s, z], [0.0, s, z], [-s, -s, z]],
        "bottom": [[-s, -big, z], [s, 0.0, z], [-s, s, z]],
        "top": [[-s, big, z], [-s, -s, z], [s, 0.0, z]],
        "near": [[-s, -s, -near * 0.3], [s, -s, z], [0.0, s, z]],
        "far": [[-s, -s, z], [s, -s, z], [0.0, 0.0, -far * 1.5]],
        "eye": [[0.2 * s, -s, 0.5 * abs(z)], [s, s, z], [-s, 0.5 * s, z]],
    }[plane]
    return {"vertices": [[round(c, 4) for c in v] for v in corners], "faces": [[0, 1, 2]],
            "uvs": [[0.0, 0.0], [1.0, 0.0], [0.0, 1.0]],
            "colors": [colour(rng) for _ in range(3)] if rng.random() < 0.5 else None}


def mesh(rng: random.Random, materials: list[str]) -> dict:
    prim = rng.choice(list(PRIMITIVES))
    lo, hi = PRIMITIVES[prim]
    out: dict = {"primitive": prim, "subdivisions": rng.randint(lo, hi),
                 "material": rng.choice(materials),
                 "transform": {"translate": [round(rng.uniform(-1.5, 1.5), 2) for _ in range(3)],
                               "rotate": [round(rng.uniform(0, 360), 1), _unit(rng) + 0.1,
                                          _unit(rng), _unit(rng)],
                               "scale": round(rng.uniform(0.4, 1.3), 2)}}
    if rng.random() < 0.2:
        out["cull"] = rng.choice(["none", "back", "front"])
    if rng.random() < 0.15:
        out["back_material"] = rng.choice(materials)
    return out


def copies(rng: random.Random, materials: list[str], n: int, many: bool = False) -> list[dict]:
    """``n`` copies of one primitive in a row (drawn as one instanced draw, each instance with
    its own transform and materials); ``many``: small cubes, each with an inline front and back
    material of its own, so the scene has more materials than a uniform array holds (the
    storage array, each instance fetching its front material)."""
    prim = "cube" if many else rng.choice(list(PRIMITIVES))
    lo, hi = PRIMITIVES[prim]
    sub = rng.randint(lo, hi)
    side = max(1, int(np.ceil(np.sqrt(n))))
    out = []
    for k in range(n):
        x, y = (k % side) / side * 3 - 1.5, (k // side) / side * 3 - 1.5
        m: dict = {"primitive": prim, "subdivisions": sub, "size": 2.4 / side,
                   "radius": 1.2 / side, "tube_radius": 0.4 / side,
                   "transform": {"translate": [round(x, 3), round(y, 3), 0.0],
                                 "rotate": [round(rng.uniform(0, 90), 1), 1, 1, 0]}}
        if many or rng.random() < 0.5:
            m["material"] = {"ambient": colour(rng), "diffuse": colour(rng),
                             "specular": colour(rng), "shininess": 16}
            if many:
                m["back_material"] = {"diffuse": colour(rng), "shininess": 4}
        else:
            m["material"] = rng.choice(materials)
        out.append(m)
    return out


def render_settings(rng: random.Random) -> dict:
    mode = rng.choice(TRANSPARENCY_MODES)
    transparency = f"peel:{rng.choice([1, 2, 4, 8])}" if mode == "peel" else mode
    out = {"width": rng.randint(16, MAX_SIDE), "height": rng.randint(16, MAX_SIDE),
           "shading": rng.choice(["flat", "gouraud", "phong"]),
           "interpolation": rng.choice(["perspective", "screen"]),
           "specular": rng.choice(["phong", "blinn"]),
           "msaa": rng.choice([1, 1, 4]) if transparency in ("none", "sorted") else 1,
           "output": rng.choice(["linear", "srgb"]),
           "profile": rng.choice(["standard", "standard", "gl"]),
           "cull": rng.choice(["none", "none", "back", "front"]),
           "front_face": rng.choice(["ccw", "ccw", "cw"]),
           "specialize": rng.choice([True, False, "values", "values"]),
           "precision": rng.choice(["f32", "f32", "f32", "f16", "f64"]),
           "transparency": transparency,
           "color": rng.choice(["rgb", "rgb", "rgb", f"spectral:{rng.choice([4, 8, 16])}"]),
           "hdr": rng.random() < 0.3, "depth": rng.random() < 0.3}
    if rng.random() < 0.3:
        out["reversed_z"] = rng.random() < 0.5
    if mode == "weighted":
        out["oit_weight"] = rng.choice(["alpha", "eq7", "eq8", "eq9", "eq10"])
        out["oit_precision"] = rng.choice(["f16", "f32"])
    return out


def random_scene(rng: random.Random, runs: str | None = None) -> dict:
    """A random valid scene (a dict), with its ``base_dir`` where the texture lies; ``runs``
    ("copies" or "many") makes it have a run of copies (:func:`copies`), as it has now and
    then."""
    r = render_settings(rng)
    spectral = r["color"] != "rgb"
    near = rng.choice([0.01, 0.1, 0.5, 1.0])
    far = near * rng.choice([20, 1000, 1e6])
    ortho = rng.random() < 0.15
    cam: dict = {"eye": [round(rng.uniform(-3, 3), 2), round(rng.uniform(-2, 3), 2),
                         round(rng.uniform(3, 6), 2)], "near": near, "far": far}
    if ortho:
        cam.update(projection="orthographic", height=round(rng.uniform(2, 5), 2))
    else:
        cam["fovy"] = rng.choice([20, 45, 60, 90])
    names = [f"m{k}" for k in range(rng.randint(1, 3))]
    textured = not spectral and rng.random() < 0.15
    mats = {n: material(rng, rng.random() < 0.4, textured and k == 0, spectral)
            for k, n in enumerate(names)}
    meshes = [mesh(rng, names) for _ in range(rng.randint(1, 3))]
    if runs is not None or rng.random() < 0.3:  # instanced runs; past the uniform array's
        many = runs == "many" or (runs is None and rng.random() < 0.2)  # materials now and then
        meshes[rng.randrange(len(meshes) + 1):0] = copies(rng, names, 130 if many
                                                           else rng.randint(2, 6), many)
    if rng.random() < 0.5:  # geometry across a clip plane, fixed to the camera
        plane = rng.choice(CLIP_PLANES)
        tri = {k: v for k, v in clip_triangle(rng, plane, near, far).items() if v is not None}
        meshes.append({**tri, "material": rng.choice(names),
                       "transform": {"matrix": camera_to_world(cam["eye"])}})
    scene: dict = {"camera": cam, "render": r, "lights": [light(rng) for _ in
                                                         range(rng.randint(0, 4))],
                   "materials": mats, "meshes": meshes, "base_dir": str(TEXTURE.parent),
                   "light_model": {"ambient": colour(rng), "local_viewer": rng.random() < 0.5,
                                   "two_side": rng.random() < 0.3}}
    if rng.random() < 0.25:
        scene["fog"] = {"mode": rng.choice(["linear", "exp", "exp2", "depth_cue"]),
                        "color": colour(rng), "start": 1, "end": 9, "density": 0.15,
                        "z_f": 2, "z_b": 9}
    return scene


def camera_to_world(eye: list[float], center: tuple = (0.0, 0.0, 0.0),
                    up: tuple = (0.0, 1.0, 0.0)) -> list[list[float]]:
    """The inverse of the look-at view matrix: a mesh with this transform, written in eye
    coordinates, stays where it was written relative to the camera."""
    return np.linalg.inv(look_at(eye, center, up)).round(12).tolist()
