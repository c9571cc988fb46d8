"""Each formula of the lecture on a scene simple enough to check by hand: an orthographic 16×16
view of the quad z = 0 (normal +z) from z = 5, so pixel (r, c) sees the point
x = (c + ½)/8 − 1, y = 1 − (r + ½)/8.  The expected values are written out here from the slides,
independently of both renderers; the float output must match to 1e-5 and the 8-bit output to
the LSB."""

from __future__ import annotations

import math

import numpy as np
import pytest

from wgpu_shade.assets.geometry import vertex_normals

N = 16
yy, xx = np.mgrid[0:N, 0:N]
X = (xx + 0.5) / (N / 2) - 1
Y = 1 - (yy + 0.5) / (N / 2)
EYE_DIST = 5.0


def quad_scene(lights, material, **extra) -> dict:
    s = {
        "camera": {"projection": "orthographic", "eye": [0, 0, EYE_DIST], "height": 2,
                   "near": 1, "far": 10},
        "render": {"width": N, "height": N, "output": "linear", "hdr": True,
                   "background": [0, 0, 0, 1]},
        "light_model": {"ambient": [0, 0, 0, 1], "local_viewer": False},
        "lights": lights,
        "meshes": [{"primitive": "plane", "size": 4, "material": material}],
    }
    s.update(extra)
    return s


def check(renderer, scene, expected_rgb):
    """GPU float output = formula to 1e-5; 8-bit output = round(255·I) to the LSB."""
    img = renderer.render(scene)
    expected = np.broadcast_to(np.asarray(expected_rgb, float), (N, N, 3))
    assert np.abs(img.hdr[..., :3] - expected).max() < 1e-5
    lsb = np.floor(np.clip(expected, 0, 1) * 255 + 0.5)
    scene8 = {**scene, "render": {**scene["render"], "hdr": False}}
    img8 = renderer.render(scene8)
    assert np.abs(img8.color[..., :3].astype(int) - lsb).max() <= 1
    assert img8.color[..., :3].max() > 0  # never a black image
    return img


def test_ambient(renderer):
    """I = I_a k_a, global and per light, independent of light position."""
    ka = [0.5, 0.6, 0.7]
    scene = quad_scene([{"position": [0, 0, -1, 0], "ambient": [0.2, 0.4, 0.1],
                         "diffuse": [1, 1, 1]}],
                       {"ambient": ka, "diffuse": [0, 0, 0]},
                       light_model={"ambient": [0.3, 0.2, 0.1, 1]})
    check(renderer, scene, np.multiply(ka, [0.3 + 0.2, 0.2 + 0.4, 0.1 + 0.1]))


def test_lambert_rgb(renderer):
    """I_λ = I_aλ k_aλ + I_pλ k_dλ (N·L) per RGB channel; N·L = cos 60° = ½."""
    ka, kd, ip, ia = [0.2, 0.3, 0.1], [0.8, 0.5, 0.2], [1.0, 0.6, 0.9], [0.1, 0.2, 0.3]
    t = math.radians(60)
    scene = quad_scene([{"position": [math.sin(t), 0, math.cos(t), 0], "diffuse": ip}],
                       {"ambient": ka, "diffuse": kd}, light_model={"ambient": ia})
    check(renderer, scene, np.multiply(ia, ka) + np.multiply(ip, kd) * 0.5)


@pytest.mark.parametrize("form", ["gl", "clamped", "inverse_square", "range_window"])
def test_attenuation(renderer, form):
    """I = f_att I_p k_d (N·L) under a point light 1.5 above the origin:
    f_att = 1/(c1 + c2 d + c3 d²), its min(·, 1), 1/d², or glTF's range window
    max(min(1 − (d/range)⁴, 1), 0)/d² with range 1.9 (the corners, d ≈ 2.1, get nothing)."""
    h, c1, c2, c3, rng = 1.5, 0.2, 0.3, 0.15, 1.9
    d = np.sqrt(X**2 + Y**2 + h**2)
    n_dot_l = h / d
    f = {"gl": 1 / (c1 + c2 * d + c3 * d**2),
         "clamped": np.minimum(1 / (c1 + c2 * d + c3 * d**2), 1),
         "inverse_square": 1 / d**2,
         "range_window": np.maximum(np.minimum(1 - (d / rng) ** 4, 1), 0) / d**2}[form]
    kd = np.array([0.5, 0.4, 0.3])
    light = {"position": [0, 0, h, 1], "attenuation": form}
    if form == "range_window":
        light["range"] = rng
    else:
        light.update(constant_attenuation=c1, linear_attenuation=c2, quadratic_attenuation=c3)
    scene = quad_scene([light], {"ambient": [0, 0, 0], "diffuse": kd})
    if form == "clamped":
        assert (f == 1).any() and (f < 1).any()  # the clamp is exercised
    if form == "range_window":
        assert (f == 0).any() and (f > 0.1).any()  # the window cuts off inside the frame
    check(renderer, scene, (f * n_dot_l)[..., None] * kd)


@pytest.mark.parametrize("model", ["phong", "blinn"])
@pytest.mark.parametrize("local", [False, True])
def test_specular(renderer, model, local):
    """k_s O_s (R·V)^n with R = 2N(N·L) − L, or (N·H)^n with H = (L+V)/|L+V|; V = (0,0,1) for an
    infinite viewer, towards the eye for a local one.  O_s is the specular colour."""
    t, n = math.radians(30), 12.0
    L = np.array([math.sin(t), 0.0, math.cos(t)])
    P = np.stack([X, Y, np.zeros_like(X)], -1)
    V = np.broadcast_to([0, 0, 1.0], P.shape)
    if local:
        V = np.array([0, 0, EYE_DIST]) - P
        V = V / np.linalg.norm(V, axis=-1, keepdims=True)
    Nrm = np.array([0, 0, 1.0])
    if model == "phong":
        R = 2 * Nrm * (Nrm @ L) - L
        s = (V * R).sum(-1)
    else:
        H = L + V
        s = H[..., 2] / np.linalg.norm(H, axis=-1)
    ks = np.array([0.9, 0.7, 0.3])
    kd = np.array([0.1, 0.2, 0.3])
    expected = kd * math.cos(t) + (np.maximum(s, 0) ** n)[..., None] * ks
    scene = quad_scene([{"position": [*L, 0], "specular": [1, 1, 1]}],
                       {"ambient": [0, 0, 0], "diffuse": kd, "specular": ks, "shininess": n},
                       light_model={"ambient": [0, 0, 0, 1], "local_viewer": local},
                       render={"width": N, "height": N, "output": "linear", "hdr": True,
                               "specular": model})
    check(renderer, scene, expected)


def test_multiple_lights_sum(renderer):
    """I = I_a k_a + Σ_i f_att,i I_p,i [k_d (N·L_i) + k_s (N·H_i)^n]: two directional lights."""
    kd, ks, n = np.array([0.3, 0.3, 0.3]), np.array([0.5, 0.5, 0.5]), 4.0
    lights, expected = [], 0.0
    for ang, col in ((20, [1, 0, 0]), (-40, [0, 0.5, 1])):
        L = np.array([math.sin(math.radians(ang)), 0, math.cos(math.radians(ang))])
        H = (L + [0, 0, 1]) / np.linalg.norm(L + [0, 0, 1])
        expected = expected + np.multiply(col, kd * L[2] + ks * H[2] ** n)
        lights.append({"position": [*L, 0], "diffuse": col, "specular": col})
    scene = quad_scene(lights, {"ambient": [0, 0, 0], "diffuse": kd, "specular": ks,
                                "shininess": n})
    check(renderer, scene, expected)


def test_spot_falloff(renderer):
    """Spot light: I_L' (−L·L')^p inside the cutoff cone, 0 outside (OpenGL's rule)."""
    h, p, cutoff = 1.2, 5.0, 35.0
    d = np.sqrt(X**2 + Y**2 + h**2)
    cos_a = h / d  # −L·L' with L' = (0, 0, −1)
    inside = cos_a >= math.cos(math.radians(cutoff))
    kd = np.array([0.7, 0.7, 0.7])
    expected = (np.where(inside, cos_a**p, 0) * (h / d))[..., None] * kd
    scene = quad_scene([{"position": [0, 0, h, 1], "spot_direction": [0, 0, -1],
                         "spot_cutoff": cutoff, "spot_exponent": p}],
                       {"ambient": [0, 0, 0], "diffuse": kd})
    img = renderer.render(scene)
    boundary = np.abs(cos_a - math.cos(math.radians(cutoff))) < 1e-5  # f32 vs f64 at the rim
    assert inside.any() and (~inside).any()
    assert not boundary.any()
    assert np.abs(img.hdr[..., :3] - expected).max() < 1e-5


def test_smooth_spot_cone(renderer):
    """KHR_lights_punctual's spot: t² with t = clamp((−L·L' − cos θ_o)/(cos θ_i − cos θ_o), 0, 1),
    1 inside the inner cone, 0 outside the outer one, smooth in between."""
    h, inner, outer = 1.2, 15.0, 40.0
    d = np.sqrt(X**2 + Y**2 + h**2)
    cos_a = h / d
    cos_i, cos_o = math.cos(math.radians(inner)), math.cos(math.radians(outer))
    t = np.clip((cos_a - cos_o) / (cos_i - cos_o), 0, 1)
    kd = np.array([0.7, 0.6, 0.5])
    scene = quad_scene([{"position": [0, 0, h, 1], "spot_direction": [0, 0, -1],
                         "spot_inner_angle": inner, "spot_outer_angle": outer,
                         "attenuation": "inverse_square"}],
                       {"ambient": [0, 0, 0], "diffuse": kd})
    assert (t == 1).any() and (t == 0).any() and ((t > 0.2) & (t < 0.8)).any()
    check(renderer, scene, (t**2 / d**2 * (h / d))[..., None] * kd)


@pytest.mark.parametrize("fog,s", [
    # the lecture's depth cue: s = s_b + (z − z_b)(s_f − s_b)/(z_f − z_b) at z = 5
    ({"mode": "depth_cue", "s_b": 0.1, "s_f": 0.9, "z_b": 10, "z_f": 2}, 0.1 + (5 - 10) * 0.8 / -8),
    ({"mode": "linear", "start": 1, "end": 9}, (9 - 5) / 8),  # OpenGL: (end − z)/(end − start)
    ({"mode": "exp", "density": 0.2}, math.exp(-0.2 * 5)),
    ({"mode": "exp2", "density": 0.2}, math.exp(-((0.2 * 5) ** 2))),
])
def test_fog(renderer, fog, s):
    """I = s I + (1 − s) I_dc."""
    kd, dc = np.array([0.8, 0.4, 0.2]), np.array([0.2, 0.5, 0.9])
    scene = quad_scene([{"position": [0, 0, 1, 0]}], {"ambient": [0, 0, 0], "diffuse": kd},
                       fog={**fog, "color": [*dc, 1]})
    check(renderer, scene, s * kd + (1 - s) * dc)


def test_headlight_rides_with_camera(renderer):
    """A directional light (0, 0, 1) in camera space always lights along the view axis: seen
    from 50° off the quad's normal, N·L = cos 50°; the same light in world space gives N·L = 1."""
    t = math.radians(50)
    kd = np.array([0.6, 0.6, 0.6])
    for space, n_dot_l in (("camera", math.cos(t)), ("world", 1.0)):
        scene = quad_scene([{"position": [0, 0, 1, 0], "space": space}],
                           {"ambient": [0, 0, 0], "diffuse": kd})
        scene["camera"].update(eye=[5 * math.sin(t), 0, 5 * math.cos(t)], height=1)
        img = renderer.render(scene)
        assert np.abs(img.hdr[..., :3] - kd * n_dot_l).max() < 1e-5, space


def test_gouraud_is_the_scanline_interpolation(renderer):
    """Gouraud: lighting at the vertices, then I_a, I_b along the edges and I_p along the scan
    line exactly as on the slide (affine in screen space for an orthographic view)."""
    v = np.array([[-0.9, 0.8, 0], [-0.7, -0.9, 0], [0.9, -0.2, 0]])
    nrm = np.array([[0.6, 0, 0.8], [0, -0.6, 0.8], [0.3, 0.3, 0.9]])
    nrm /= np.linalg.norm(nrm, axis=1, keepdims=True)
    L = np.array([0.0, 0.0, 1.0])
    inten = 0.9 * (nrm @ L)  # k_d I_p (N·L) at each vertex
    scene = quad_scene([{"position": [*L, 0]}], {"ambient": [0, 0, 0], "diffuse": [0.9] * 3},
                       render={"width": N, "height": N, "output": "linear", "hdr": True,
                               "shading": "gouraud"})
    scene["meshes"][0].update(primitive=None, vertices=v, faces=[[0, 1, 2]], normals=nrm)
    img = renderer.render(scene)
    # pixel (row 8, column 6): x_p = -0.1875, y_s = -0.0625; vertex 1 is the top one
    (x1, y1), (x2, y2), (x3, y3) = v[0, :2], v[1, :2], v[2, :2]
    i1, i2, i3 = inten
    ys, xp = Y[8, 6], X[8, 6]
    ia = i1 - (i1 - i2) * (y1 - ys) / (y1 - y2)
    ib = i1 - (i1 - i3) * (y1 - ys) / (y1 - y3)
    xa = x1 - (x1 - x2) * (y1 - ys) / (y1 - y2)
    xb = x1 - (x1 - x3) * (y1 - ys) / (y1 - y3)
    ip = ib - (ib - ia) * (xb - xp) / (xb - xa)
    assert abs(img.hdr[8, 6, 0] - ip) < 1e-5


def test_phong_shading_normalises_the_interpolated_normal(renderer):
    """Phong shading: N = normalise(Σ b_i N_i) at the pixel, then the lighting model."""
    v = np.array([[-1.5, -1.5, 0], [1.5, -1.5, 0], [0, 1.5, 0]])
    nrm = np.array([[-0.8, 0, 0.6], [0.8, 0, 0.6], [0, 0, 1.0]])
    scene = quad_scene([{"position": [0, 0, 1, 0]}], {"ambient": [0, 0, 0], "diffuse": [1] * 3},
                       render={"width": N, "height": N, "output": "linear", "hdr": True,
                               "shading": "phong"})
    scene["meshes"][0].update(primitive=None, vertices=v, faces=[[0, 1, 2]], normals=nrm)
    img = renderer.render(scene)
    r, c = 10, 8
    # barycentrics of the pixel centre
    T = np.array([[v[0, 0] - v[2, 0], v[1, 0] - v[2, 0]], [v[0, 1] - v[2, 1], v[1, 1] - v[2, 1]]])
    b0, b1 = np.linalg.solve(T, [X[r, c] - v[2, 0], Y[r, c] - v[2, 1]])
    n = b0 * nrm[0] + b1 * nrm[1] + (1 - b0 - b1) * nrm[2]
    assert abs(img.hdr[r, c, 0] - n[2] / np.linalg.norm(n)) < 1e-5
    gouraud = b0 * 0.6 + b1 * 0.6 + (1 - b0 - b1) * 1.0
    assert abs(gouraud - n[2] / np.linalg.norm(n)) > 0.01  # the two models differ here


def test_vertex_normal_is_normalised_face_sum():
    """N_v = Σ N_i / |Σ N_i| over the adjacent faces (a tent: two faces at ±45°)."""
    pos = np.array([[0, 0, 0], [1, 0, -1], [-1, 0, -1], [0, 1, 0], [0, -1, 0]], float)
    faces = np.array([[0, 4, 1], [0, 1, 3], [0, 3, 2], [0, 2, 4]])
    n = vertex_normals(pos, faces, "face_sum")
    np.testing.assert_allclose(n[0], [0, 0, 1], atol=1e-12)
    # vertex 1 touches the two faces on the +x side, both with normal (1, 0, 1)/√2
    np.testing.assert_allclose(n[1], [1 / math.sqrt(2), 0, 1 / math.sqrt(2)], atol=1e-12)
    area = vertex_normals(pos * [1, 2, 1], faces, "area")
    assert np.isfinite(area).all() and np.allclose(np.linalg.norm(area, axis=1), 1)


def test_no_specular_from_behind(renderer):
    """OpenGL: f_i = 0 when N·L <= 0, so a light behind the surface adds only its ambient term,
    whatever the shininess (even 0, where (N·H)^0 would otherwise be 1)."""
    scene = quad_scene([{"position": [0, 0.3, -1, 0], "ambient": [0.25] * 3,
                         "specular": [1, 1, 1]}],
                       {"ambient": [0.8] * 3, "diffuse": [1] * 3, "specular": [1] * 3,
                        "shininess": 0})
    check(renderer, scene, [0.2, 0.2, 0.2])


@pytest.mark.parametrize("profile,expected", [("gl", [0, 0, 1]), ("standard", [1 / 3] * 3)])
def test_flat_shading_colour_source(renderer, profile, expected):
    """Flat: OpenGL takes the provoking (last) vertex's colour; the standard profile one
    evaluation at the face centroid (colour: the corners' mean)."""
    scene = quad_scene([], {}, render={"width": N, "height": N, "output": "linear",
                                       "hdr": True, "shading": "flat", "profile": profile})
    scene["light_model"] = {"ambient": [1, 1, 1, 1]}
    scene["meshes"] = [{"vertices": [[-3, -3, 0], [3, -3, 0], [0, 3, 0]], "faces": [[0, 1, 2]],
                        "colors": [[1, 0, 0], [0, 1, 0], [0, 0, 1]]}]
    img = renderer.render(scene)
    assert np.abs(img.hdr[..., :3] - expected).max() < 1e-6


def test_emission(renderer):
    scene = quad_scene([], {"emission": [0.1, 0.2, 0.3], "ambient": [0, 0, 0]})
    check(renderer, scene, [0.1, 0.2, 0.3])
