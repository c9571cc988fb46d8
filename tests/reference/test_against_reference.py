"""GPU images against the float64 reference within 1/255 on every compared pixel, for every
light type, attenuation form, specular model, fog mode, two-sided lighting and headlight, in all
three shading modes (each against the reference's own flat / Gouraud / Phong)."""

from __future__ import annotations

import copy

import pytest

from ..conftest import compare

SIZE = 112
RED = {"ambient": [0.25, 0.05, 0.05], "diffuse": [0.8, 0.15, 0.1], "specular": [0.6, 0.6, 0.6],
       "shininess": 30}
BLUE = {"ambient": [0.05, 0.05, 0.2], "diffuse": [0.2, 0.3, 0.85], "specular": [0.9, 0.9, 0.9],
        "shininess": 90}
DULL = {"ambient": [0.2, 0.2, 0.2], "diffuse": [0.6, 0.6, 0.6], "shininess": 0}


def base(**render) -> dict:
    return {
        "camera": {"eye": [0.3, 0.8, 4.5], "center": [0, 0, 0], "fovy": 45, "near": 0.5,
                   "far": 20},
        "render": {"width": SIZE, "height": SIZE, **render},
        "materials": {"red": RED, "blue": BLUE, "dull": DULL},
        "meshes": [
            {"primitive": "sphere", "subdivisions": 3, "material": "red",
             "transform": {"translate": [-0.6, 0, 0]}},
            {"primitive": "torus", "subdivisions": 3, "radius": 0.55, "tube_radius": 0.22,
             "material": "blue", "transform": {"translate": [0.9, 0.2, -0.5],
                                               "rotate": [50, 1, 0.3, 0]}},
            {"primitive": "plane", "size": 5, "subdivisions": 2, "material": "dull",
             "transform": {"translate": [0, -1.05, 0], "rotate": [-90, 1, 0, 0]}},
        ],
    }


def with_(scene: dict, **parts) -> dict:
    s = copy.deepcopy(scene)
    s.update(parts)
    return s


SCENES = {
    "directional_blinn": with_(base(specular="blinn"), lights=[
        {"position": [1, 2, 2, 0], "diffuse": [1, 1, 1], "specular": [1, 1, 1]}]),
    "directional_phong_gl": with_(base(specular="phong", profile="gl"), lights=[
        {"position": [-1, 1, 1.5, 0]}]),
    "point_gl_attenuation": with_(base(), lights=[
        {"position": [0.5, 1.5, 1.5, 1], "constant_attenuation": 0.3, "linear_attenuation": 0.2,
         "quadratic_attenuation": 0.1, "diffuse": [1, 0.9, 0.8]}]),
    "point_clamped": with_(base(), lights=[
        {"position": [-0.5, 1.2, 1.2, 1], "constant_attenuation": 0.1,
         "quadratic_attenuation": 0.3, "attenuation": "clamped"}]),
    "point_inverse_square": with_(base(), lights=[
        {"position": [0.2, 1.0, 1.6, 1], "attenuation": "inverse_square",
         "diffuse": [3, 3, 3], "specular": [2, 2, 2]}]),
    "spot": with_(base(), lights=[
        {"position": [0, 3, 1, 1], "spot_direction": [0, -1, -0.3], "spot_cutoff": 35,
         "spot_exponent": 6, "diffuse": [1.2, 1.2, 1.2]},
        {"position": [0, 0, 1, 0], "diffuse": [0.1, 0.1, 0.1], "specular": [0, 0, 0]}]),
    "many_coloured_lights": with_(base(), lights=[
        {"position": [2, 1, 1, 1], "diffuse": [1, 0, 0], "specular": [1, 0.3, 0.3]},
        {"position": [-2, 1, 1, 1], "diffuse": [0, 1, 0], "specular": [0.3, 1, 0.3]},
        {"position": [0, 2, -1, 1], "diffuse": [0, 0, 1], "specular": [0.3, 0.3, 1]},
        {"position": [0, -0.5, 3, 0], "diffuse": [0.3, 0.3, 0.3], "ambient": [0.1, 0.1, 0.1]},
        {"position": [1, 3, 2, 1], "spot_direction": [-0.3, -1, -0.6], "spot_cutoff": 25,
         "spot_exponent": 2, "quadratic_attenuation": 0.05}]),
    "headlight_local_viewer": with_(base(), light_model={"local_viewer": True}, lights=[
        {"position": [0, 0, 0, 1], "space": "camera", "linear_attenuation": 0.1},
        {"position": [0.3, 0.2, 0, 1], "space": "camera", "spot_direction": [0, 0, -1],
         "spot_cutoff": 12, "spot_exponent": 3, "diffuse": [0.5, 0.5, 0]}]),
    "fog_linear_gl": with_(base(profile="gl"), fog={"mode": "linear", "color": [0.5, 0.6, 0.7],
                                                     "start": 3.5, "end": 6.5},
                           lights=[{"position": [1, 1, 1, 0]}]),
    "fog_exp": with_(base(), fog={"mode": "exp", "color": [0.7, 0.7, 0.7], "density": 0.25},
                     lights=[{"position": [1, 1, 1, 0]}]),
    "fog_exp2": with_(base(), fog={"mode": "exp2", "color": [0.2, 0.3, 0.2], "density": 0.2},
                      lights=[{"position": [1, 1, 1, 0]}]),
    "depth_cue": with_(base(), fog={"mode": "depth_cue", "color": [1, 1, 1], "s_f": 0.9,
                                    "s_b": 0.2, "z_f": 3.5, "z_b": 6.0},
                       lights=[{"position": [-1, 1, 1, 0]}]),
    "two_sided": with_(
        base(), light_model={"two_side": True},
        lights=[{"position": [0.3, 1, 0.5, 0]}, {"position": [0, -1, 1, 0], "diffuse": [0.3] * 3}],
    ),
    "orthographic_emission_vertex_colors": {
        "camera": {"projection": "orthographic", "eye": [0, 0, 5], "height": 3, "near": 1,
                   "far": 10},
        "render": {"width": SIZE, "height": SIZE},
        "lights": [{"position": [1, 1, 2, 0], "specular": [1, 1, 1]}],
        "meshes": [
            {"vertices": [[-1.2, -1, 0], [1, -1.1, 0.3], [0.9, 1.2, -0.2], [-1, 0.9, 0.1]],
             "faces": [[0, 1, 2], [0, 2, 3]],
             "colors": [[1, 0, 0, 1], [0, 1, 0, 1], [0, 0, 1, 1], [1, 1, 0, 1]]},
            {"primitive": "sphere", "subdivisions": 2, "radius": 0.4,
             "material": {"emission": [0.3, 0.1, 0], "diffuse": [0.3, 0.3, 0.3],
                          "specular": [1, 1, 1], "shininess": 10},
             "transform": {"translate": [0.4, 0.3, 1]}},
        ],
    },
}
# the plane turned over: seen from above, the camera and the lights see its back face
SCENES["two_sided"]["meshes"][2]["transform"]["rotate"] = [90, 1, 0, 0]
SCENES["two_sided"]["meshes"][2]["back_material"] = "blue"


@pytest.mark.parametrize("shading", ["phong", "gouraud", "flat"])
@pytest.mark.parametrize("name", sorted(SCENES))
def test_matches_reference(renderer, name, shading):
    scene = copy.deepcopy(SCENES[name])
    scene["render"]["shading"] = shading
    # flat: colour jumps at every edge, and the GPU snaps vertices to 1/256 pixel
    c = compare(renderer, scene, edge_px=1 / 256 if shading == "flat" else 0.0)
    assert c.compared > 0.2 * SIZE * SIZE, f"too little compared: {c}"
    assert c.excluded_share < 0.01, c
    assert c.max_lsb <= 1, c


@pytest.mark.parametrize("name", ["directional_blinn", "spot"])
def test_msaa_matches_reference(renderer, name):
    """MSAA 4: Vulkan's standard sample positions and centre shading in both, silhouettes
    included.  A sample lying exactly on an edge may go to the other triangle (tie rule, vertex
    snapping), so up to 0.1% of pixels may be off by more than 1 LSB (measured: 2 of 7,843)."""
    scene = copy.deepcopy(SCENES[name])
    scene["render"]["msaa"] = 4
    c = compare(renderer, scene)
    assert c.excluded_share < 0.01, c
    assert (c.diff > 1).sum() <= 0.001 * c.compared, c


@pytest.mark.parametrize("shading", ["flat", "phong"])
def test_msaa_resolves_clamped_samples(renderer, shading):
    """An 8-bit MSAA target stores each sample clamped to [0, 1] before the resolve averages
    them, so a pixel shared by a highlight (> 1) and a dark face is not the clamped average of
    the unclamped samples.  The reference models that; without it 214 of 13,962 pixels of this
    spot.obj were off by up to 28 LSB.  With hdr the samples stay unclamped in both."""
    from pathlib import Path

    import numpy as np

    from wgpu_shade.reference import render_reference

    mesh = Path(__file__).resolve().parents[2] / "examples" / "meshes" / "spot.obj"
    scene = {"camera": {"eye": [0, 0.3, 2.6], "center": [0, 0.2, 0], "fovy": 45},
             "render": {"width": 128, "height": 128, "shading": shading, "msaa": 4,
                        "output": "linear"},
             "lights": [{"position": [1, 2, 3, 0], "diffuse": [0.9, 0.8, 0.7],
                         "specular": [2.5, 2.5, 2.5]},
                        {"position": [-2, 0.5, 1, 0], "diffuse": [0.3, 0.3, 0.5]}],
             "meshes": [{"file": str(mesh), "material": {
                 "diffuse": [0.7, 0.6, 0.5], "specular": [0.8, 0.8, 0.8], "shininess": 12}}]}
    hdr = render_reference({**scene, "render": {**scene["render"], "hdr": True}}).hdr
    assert (hdr[..., :3] > 1).mean() > 0.01  # highlights beyond the 8-bit range
    c = compare(renderer, scene)
    assert c.excluded_share < 0.01, c
    assert (c.diff > 1).sum() <= 0.001 * c.compared, c
    gpu = renderer.render({**scene, "render": {**scene["render"], "hdr": True}}).hdr
    covered = render_reference(scene).info["mesh_id"] >= 0
    err = np.abs(gpu[..., :3] - hdr[..., :3]).max(-1)[covered]
    assert (err > 2e-3 * np.maximum(hdr[..., :3].max(-1)[covered], 1)).mean() < 0.002


def test_reference_images_are_not_blank(renderer):
    """Guard against comparing two black images: the scenes have real contrast."""
    from wgpu_shade.reference import render_reference

    for name in ("directional_blinn", "spot", "depth_cue"):
        img = render_reference(SCENES[name]).color[..., :3].astype(float)
        assert img.std() > 20 and img.max() > 150, name
