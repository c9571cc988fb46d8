"""Stability at the extremes: every case renders finite float output that matches the float64
reference (or a closed form) within the stated tolerance, or raises a documented error."""

from __future__ import annotations

import copy
import math

import numpy as np
import pytest

from wgpu_shade import Scene, SceneError
from wgpu_shade.reference import render_reference

from ..conftest import compare

SIZE = 48


def scene(**parts) -> dict:
    s = {
        "camera": {"eye": [0.4, 1.2, 4], "center": [0, 0, 0], "fovy": 45, "near": 0.5,
                   "far": 20},
        "render": {"width": SIZE, "height": SIZE, "hdr": True, "output": "linear"},
        "lights": [{"position": [1, 2, 1.5, 0], "specular": [1, 1, 1]}],
        "meshes": [
            {"primitive": "sphere", "subdivisions": 2,
             "material": {"diffuse": [0.7, 0.3, 0.2], "specular": [0.8, 0.8, 0.8],
                          "shininess": 30}},
            {"primitive": "plane", "size": 5, "subdivisions": 3,
             "transform": {"rotate": [-90, 1, 0, 0], "translate": [0, -1, 0]},
             "material": {"diffuse": [0.5, 0.5, 0.5], "specular": [0.3, 0.3, 0.3],
                          "shininess": 5}},
        ],
    }
    for k, v in parts.items():
        if isinstance(v, dict) and isinstance(s.get(k), dict):
            s[k] = {**s[k], **v}
        else:
            s[k] = v
    return s


def check(renderer, s: dict, lsb: int = 1, shading=("phong", "gouraud", "flat")):
    """Finite float output, and 8-bit within ``lsb`` of the reference, in every shading mode."""
    for sh in shading:
        s = copy.deepcopy(s)
        s["render"]["shading"] = sh
        img = renderer.render(s)
        assert np.isfinite(img.hdr).all(), sh
        c = compare(renderer, s, edge_px=1 / 256 if sh == "flat" else 0.0)
        assert c.max_lsb <= lsb and c.excluded_share < 0.02, (sh, c)


@pytest.mark.parametrize("n", [0, 1e-3, 128, 1e4, 1e6])
def test_shininess(renderer, n):
    s = scene()
    for m in s["meshes"]:
        m["material"]["shininess"] = n
    check(renderer, s)


@pytest.mark.parametrize("form", ["gl", "clamped", "inverse_square"])
@pytest.mark.parametrize("height", [0.0, 1e-6, 1e7])
def test_light_on_and_far_from_the_surface(renderer, form, height):
    """A point light exactly on the plane (d = 0 at the vertex below it), 1e-6 above, 1e7
    away.  At d = 0 the direction to the light is undefined: N·L counts as 0 (no diffuse or
    specular), the attenuation as 1/c1 (1/max(d², 1e-30) for inverse_square)."""
    light = {"position": [0.625, -1 + height, 0.625, 1], "attenuation": form,
             "constant_attenuation": 0.5, "linear_attenuation": 0.2, "diffuse": [1, 1, 1],
             "specular": [1, 1, 1]}
    check(renderer, scene(lights=[light]), shading=("phong", "gouraud"))


@pytest.mark.parametrize("sign", [1, -1])
def test_grazing_light(renderer, sign):
    """N·L = ±1e-7 on the plane: diffuse ≈ 0 either way; the specular gate (N·L > 0) may fall
    on either side in f32, so the light is given a specular colour of 0 here and a separate
    case checks the gate away from the tie."""
    t = math.asin(sign * 1e-7)
    light = {"position": [math.cos(t), math.sin(t), 0, 0], "specular": [0, 0, 0]}
    check(renderer, scene(lights=[light]), shading=("phong",))


def test_unnormalised_and_zero_normals(renderer):
    verts = [[-1, -1, 0], [1, -1, 0], [1, 1, 0], [-1, 1, 0], [0, 0, 0.5]]
    normals = [[0, 0, 7], [0, 0, 0], [0, 0, 1e-30], [1e20, 0, 1e20], [0, 0, 1]]
    s = scene(meshes=[{"vertices": verts, "faces": [[0, 1, 4], [1, 2, 4], [2, 3, 4], [3, 0, 4],
                                                      [0, 0, 1]], "normals": normals,
                       "material": {"specular": [1, 1, 1], "shininess": 10}}],
              camera={"eye": [0.13, 0.07, 4]})  # off-axis: no edge through pixel centres
    check(renderer, s)


@pytest.mark.parametrize("offset", [1e6, 1e7])
def test_far_from_the_origin(renderer, offset):
    """Geometry and camera 1e6 / 1e7 from the origin render like at the origin: eye space is
    computed in float64 and meshes are uploaded relative to their centre."""
    near = scene()
    far = scene()
    o = np.array([offset, -offset / 3, offset / 2])
    far["camera"]["eye"] = (np.add(near["camera"]["eye"], o)).tolist()
    far["camera"]["center"] = o.tolist()
    for m in far["meshes"]:
        m["transform"] = {**m.get("transform", {}),
                          "translate": (np.add(m.get("transform", {}).get("translate",
                                                                           [0, 0, 0]), o)).tolist()}
    a = renderer.render(near).color.astype(int)
    b = renderer.render(far).color.astype(int)
    assert np.abs(a - b).max() <= 1
    check(renderer, far, shading=("phong",))


def test_fog_with_equal_planes(renderer):
    """z_f = z_b: the depth cue becomes a step, s = s_f in front of the plane, s_b behind."""
    s = scene(fog={"mode": "depth_cue", "z_f": 4.2, "z_b": 4.2, "s_f": 1, "s_b": 0.2,
                   "color": [0.2, 0.4, 0.9]})
    check(renderer, s)
    img = renderer.render(s).hdr
    assert len(np.unique(img[..., 2].round(3))) > 3


@pytest.mark.parametrize("cutoff", [0, 90])
@pytest.mark.parametrize("exponent", [0, 1e4])
def test_spot_extremes(renderer, cutoff, exponent):
    light = {"position": [0, 2, 0, 1], "spot_direction": [0, -1, 0], "spot_cutoff": cutoff,
             "spot_exponent": exponent, "diffuse": [1, 1, 1]}
    check(renderer, scene(lights=[light]))


@pytest.mark.parametrize("alpha", [0.0, 1e-6, 1 - 1e-6, 1.0])
def test_alpha_extremes(renderer, alpha):
    s = scene()
    s["meshes"][0]["material"]["alpha"] = alpha
    s["render"]["transparency"] = "exact"
    for sh in ("phong", "gouraud"):
        s["render"]["shading"] = sh
        img = renderer.render(s)
        ref = render_reference(s)
        assert np.isfinite(img.hdr).all()
        assert np.abs(img.color.astype(int) - ref.color.astype(int)).max() <= 1


@pytest.mark.parametrize("n", [1, 256])
def test_light_counts(renderer, n):
    rng = np.random.default_rng(n)
    lights = [{"position": [*rng.uniform(-3, 3, 2), rng.uniform(0.5, 3), 1],
               "diffuse": (rng.uniform(0, 1, 3) * 2 / n).tolist(),
               "specular": (rng.uniform(0, 1, 3) * 2 / n).tolist()} for _ in range(n)]
    check(renderer, scene(lights=lights), shading=("phong",))


def test_hdr_intensities(renderer):
    """A light of 1e4: float output keeps the value (relative 1e-4), 8-bit saturates to 255."""
    s = scene(lights=[{"position": [1, 2, 1.5, 0], "diffuse": [1e4] * 3, "specular": [1e4] * 3}])
    img = renderer.render(s)
    ref = render_reference(s)
    covered = ref.info["mesh_id"] >= 0
    assert np.isfinite(img.hdr).all() and img.hdr.max() > 1e3
    rel = np.abs(img.hdr - ref.hdr)[covered] / np.maximum(np.abs(ref.hdr[covered]), 1)
    assert rel.max() < 1e-4  # f32: pow with shininess 30 amplifies the error of N·H 30-fold
    assert (img.color[covered][:, :3] == 255).mean() > 0.5
    assert np.abs(img.color.astype(int) - ref.color.astype(int)).max() <= 1


@pytest.mark.parametrize("size", [1, 4096])
def test_image_size_extremes(renderer, size):
    """1×1 and 4096×4096: an orthographic quad under a directional light, against the closed
    form I = k_a I_a + k_d (N·L) at every pixel."""
    kd, ka, ga = 0.6, 0.3, 0.2
    s = {"camera": {"projection": "orthographic", "eye": [0, 0, 5], "height": 2, "near": 1,
                    "far": 10},
         "render": {"width": size, "height": size, "hdr": True, "output": "linear"},
         "light_model": {"ambient": [ga] * 3},
         "lights": [{"position": [0.6, 0, 0.8, 0]}],
         "meshes": [{"primitive": "plane", "size": 4,
                     "material": {"ambient": [ka] * 3, "diffuse": [kd] * 3}}]}
    img = renderer.render(s)
    assert img.color.shape == (size, size, 4)
    expected = ka * ga + kd * 0.8
    assert np.abs(img.hdr[..., :3] - expected).max() < 1e-6
    assert (img.color[..., :3] == round(expected * 255)).all()


def test_degenerate_inputs_are_errors():
    for bad, where in (({"materials": {"m": {"shininess": float("inf")}}}, "shininess"),
                       ({"lights": [{"spot_exponent": -1}]}, "spot_exponent"),
                       ({"camera": {"near": 1e-4, "far": 1e-4}}, "near")):
        with pytest.raises(SceneError, match=where):
            Scene.parse(bad)


def z_fight_scene(reversed_z: bool) -> dict:
    """A red quad 2e-3 in front of a larger blue one, 10 away, with near 1e-4 and far 1e7."""
    def quad(z, size, color):
        h = size / 2
        return {"vertices": [[-h, -h, z], [h, -h, z], [h, h, z], [-h, h, z]],
                "faces": [[0, 1, 2], [0, 2, 3]],
                "material": {"emission": color, "ambient": [0, 0, 0], "diffuse": [0, 0, 0]}}
    return {"camera": {"eye": [0.3, 0.2, 10], "center": [0, 0, 0], "fovy": 30, "near": 1e-4,
                       "far": 1e7},
            "render": {"width": 64, "height": 64, "output": "linear", "reversed_z": reversed_z},
            "lights": [],
            "meshes": [quad(-0.002, 8, [0, 0, 1]), quad(0.0, 3, [1, 0, 0])]}


def test_huge_far_near_ratio_needs_reversed_z(renderer):
    """near / far = 1e-4 / 1e7: with OpenGL's depth mapping, f32 depth near 1 cannot separate
    surfaces 2e-3 apart at distance 10 (the depths differ by 2e-12, the f32 spacing there is
    6e-8) and the back quad shows through; reversed-Z keeps the precision: not one pixel."""
    ref = render_reference(z_fight_scene(True)).color
    red = ref[..., 0] > 128
    assert red.mean() > 0.3
    for reversed_z, expect_clean in ((True, True), (False, False)):
        img = renderer.render(z_fight_scene(reversed_z)).color
        wrong = (img[..., 0] < 128) & red
        if expect_clean:
            assert not wrong.any()
            assert np.array_equal(img, ref)
        else:
            assert wrong.mean() > 0.05  # measured: most of the red quad is lost


@pytest.mark.parametrize("height", [0.0, 1e-6, 1.0])
@pytest.mark.parametrize("rng", [1e-6, 1.5, 1e30])
def test_range_window_extremes(renderer, height, rng):
    """glTF's range window max(min(1 − (d/range)⁴, 1), 0)/d² with the light on the plane, just
    above it or 1 above, and a range that reaches nothing, part of the plane, or everything
    (1e30: (d/range)⁴ underflows, the plain 1/d²)."""
    light = {"position": [0.625, -1 + height, 0.625, 1], "attenuation": "range_window",
             "range": rng, "diffuse": [1, 1, 1], "specular": [1, 1, 1]}
    check(renderer, scene(lights=[light]), shading=("phong", "gouraud"))


@pytest.mark.parametrize("inner,outer", [(0.0, 1e-9), (30.0, 30.0 + 1e-9), (0.0, 90.0),
                                         (89.999, 90.0)])
def test_smooth_cone_extremes(renderer, inner, outer):
    """KHR_lights_punctual's smooth cone at zero width (the extension's 0.001 floor on
    cos θ_i − cos θ_o keeps it finite: a hard edge), at full width, and as a sliver at 90°."""
    light = {"position": [0, 2.5, 0, 1], "spot_direction": [0, -1, 0], "spot_inner_angle": inner,
             "spot_outer_angle": outer, "attenuation": "inverse_square",
             "diffuse": [4, 4, 4], "specular": [1, 1, 1]}
    s = scene(lights=[light])
    img = renderer.render(s)
    assert np.isfinite(img.hdr).all()
    c = compare(renderer, s)
    # a hard cone edge is a step: pixels right at it may fall either side in f32
    assert (c.diff > 1).mean() < 0.005 and c.excluded_share < 0.02, c


@pytest.mark.parametrize("bins", [4, 81])
def test_spectral_extremes(renderer, bins):
    """Spectral colour with a spike of one sample (a laser line at 580 nm), a reflectance of 1
    and a black one: finite and matching the reference; a light spectrum with no visible power
    is an error naming it (it cannot be scaled to D65's luminance)."""
    s = scene(render={"color": f"spectral:{bins}"},
              lights=[{"position": [-1, 2, 1.5, 0], "spectrum": [0.0] * 40 + [50.0] + [0.0] * 40},
                      {"position": [0, 1, 2, 0], "specular": [1, 1, 1]}])
    s["meshes"][0]["material"]["diffuse_spectrum"] = [1.0] * 81
    s["meshes"][1]["material"]["diffuse_spectrum"] = [0.0] * 81
    check(renderer, s, shading=("phong",))
    dark = copy.deepcopy(s)
    dark["lights"][0]["spectrum"] = [0.0] * 81
    with pytest.raises(SceneError, match=r"lights\.0\.spectrum: .*no visible light"):
        renderer.render(dark)
