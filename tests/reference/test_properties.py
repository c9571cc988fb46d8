"""Property tests: random valid scenes never give NaN or inf, and the GPU stays within 1/255 of
the float64 reference on the pixels both see the same surface (see conftest.compare)."""

from __future__ import annotations

import numpy as np
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from ..conftest import compare

unit = st.floats(0, 1, allow_nan=False)
colour = st.tuples(unit, unit, unit)
coord = st.floats(-3, 3, allow_nan=False)


@st.composite
def lights(draw):
    kind = draw(st.sampled_from(["directional", "point", "spot"]))
    pos = [draw(coord), draw(st.floats(0.5, 3)), draw(st.floats(0.5, 3))]
    light = {"diffuse": draw(colour), "specular": draw(colour), "ambient": draw(colour),
             "space": draw(st.sampled_from(["world", "camera"])),
             "position": [*pos, 0 if kind == "directional" else 1]}
    if kind != "directional":
        light.update(constant_attenuation=draw(st.floats(0.1, 2)),
                     linear_attenuation=draw(st.floats(0, 1)),
                     quadratic_attenuation=draw(st.floats(0, 1)),
                     attenuation=draw(st.sampled_from(["gl", "clamped", "inverse_square"])))
    if kind == "spot":
        light.update(spot_direction=[-v for v in pos], spot_cutoff=draw(st.floats(5, 90)),
                     spot_exponent=draw(st.floats(0, 64)))
    return light


@st.composite
def scenes(draw):
    material = {"ambient": draw(colour), "diffuse": draw(colour), "specular": draw(colour),
                "emission": draw(st.tuples(*[st.floats(0, 0.3)] * 3)),
                "shininess": draw(st.sampled_from([0, 1, 8, 32, 128, 1000]))}
    mesh = draw(st.sampled_from([
        {"primitive": "sphere", "subdivisions": 2},
        {"primitive": "torus", "subdivisions": 2},
        {"primitive": "cube", "size": 1.5},
    ]))
    mesh = {**mesh, "material": material,
            "transform": {"rotate": [draw(st.floats(0, 360)), 0.3, 1, 0.2]}}
    scene = {
        "camera": {"eye": [draw(coord), draw(coord), draw(st.floats(3.5, 6))], "near": 0.5,
                   "far": 20},
        "render": {"width": 40, "height": 40, "hdr": True,
                   "shading": draw(st.sampled_from(["flat", "gouraud", "phong"])),
                   "specular": draw(st.sampled_from(["phong", "blinn"])),
                   "profile": draw(st.sampled_from(["standard", "gl"]))},
        "light_model": {"ambient": draw(colour), "local_viewer": draw(st.booleans()),
                        "two_side": draw(st.booleans())},
        "lights": draw(st.lists(lights(), min_size=0, max_size=4)),
        "meshes": [mesh],
    }
    if draw(st.booleans()):
        scene["fog"] = {"mode": draw(st.sampled_from(["linear", "exp", "exp2", "depth_cue"])),
                        "color": draw(colour), "start": 2, "end": 9, "density": 0.15,
                        "z_f": 3, "z_b": 8}
    return scene


@settings(max_examples=30, deadline=None, suppress_health_check=[HealthCheck.too_slow],
          derandomize=True)
@given(scenes())
def test_random_scenes_are_finite_and_match_the_reference(renderer, scene):
    img = renderer.render(scene)
    assert np.isfinite(img.hdr).all()
    flat = scene["render"]["shading"] == "flat"
    c = compare(renderer, scene, edge_px=1 / 256 if flat else 0.0)
    assert c.max_lsb <= 1, c
    # flat: pixel centres within 1/256 px of an edge are left out; axis-aligned cube edges at
    # 40 px can put a whole row of centres there
    assert c.excluded_share < (0.05 if flat else 0.02), c
