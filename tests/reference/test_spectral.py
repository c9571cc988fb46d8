"""Spectral colour (render.color = spectral:N) and intensity diagrams.

* colorimetry against colour-science (a test dependency only): CIE 1931 2° CMFs and D65, the
  XYZ -> linear sRGB matrix, CIELAB and CIEDE2000;
* RGB -> spectrum round-trips exactly through every N-bin quadrature, so an RGB-only scene under
  white lights renders within 1/255 in rgb and in spectral:N (GPU), and spectral:N on the GPU
  is within 1/255 of the float64 reference;
* the artifact scene (examples/gallery/spectral_metamers.json: metameric pairs under a 589 nm
  lamp), GPU at 96x64, mean CIEDE2000 against spectral:81 over the covered pixels, measured on
  lavapipe: rgb 11.7; spectral:4 12.1, :8 10.3, :16 4.1, :32 1.0 (ARTIFACT_MIN_RGB and the
  strictly falling sequence are what is asserted);
* IES LM-63 and tabulated intensity diagrams against the reference within 1/255.
"""

from __future__ import annotations

import copy
import json
from pathlib import Path

import colour
import numpy as np
import pytest

from wgpu_shade import Scene, SceneError
from wgpu_shade import colorimetry as cm
from wgpu_shade.assets import photometry
from wgpu_shade.plan.structs import wgsl_constants
from wgpu_shade.reference import render_reference

from ..conftest import compare

ROOT = Path(__file__).resolve().parents[2]
IES = Path(__file__).resolve().parents[1] / "data" / "downlight.ies"
METAMERS = ROOT / "examples" / "gallery" / "spectral_metamers.json"
ARTIFACT_MIN_RGB = 5.0
BINS = (4, 8, 16, 32)


# -- colorimetry ------------------------------------------------------------------------------
def test_cmfs_and_d65_match_colour_science():
    wl, cmf, d65 = cm.tables()
    assert wl[0] == 380 and wl[-1] == 780 and len(wl) == 81
    ref = colour.MSDS_CMFS["CIE 1931 2 Degree Standard Observer"][wl]
    np.testing.assert_allclose(cmf, ref, rtol=1e-5, atol=1e-9)
    np.testing.assert_allclose(d65, colour.SDS_ILLUMINANTS["D65"][wl], rtol=1e-5)


def test_xyz_to_srgb_matrix_matches_colour_science():
    srgb = colour.RGB_COLOURSPACES["sRGB"]
    np.testing.assert_allclose(cm.XYZ_TO_SRGB, srgb.matrix_XYZ_to_RGB, atol=1e-12)
    np.testing.assert_allclose(cm.D65_XY, srgb.whitepoint, atol=1e-12)
    xyz = np.random.default_rng(3).uniform(0, 1, (50, 3))
    want = colour.XYZ_to_RGB(xyz, "sRGB", apply_cctf_encoding=False)
    np.testing.assert_allclose(xyz @ cm.XYZ_TO_SRGB.T, want, atol=1e-9)


def test_lab_and_delta_e_2000_match_colour_science():
    rng = np.random.default_rng(7)
    xyz = rng.uniform(0, 1.1, (200, 3))
    np.testing.assert_allclose(cm.xyz_to_lab(xyz),
                               colour.XYZ_to_Lab(xyz, np.array(cm.D65_XY)), atol=1e-9)
    lab1 = rng.uniform([0, -100, -100], [100, 100, 100], (2000, 3))
    lab2 = lab1 + rng.normal(0, 6, lab1.shape)
    lab2[:50, 1:] = lab1[:50, 1:] = 0  # achromatic pairs: the hue special case
    np.testing.assert_allclose(cm.delta_e_2000(lab1, lab2),
                               colour.delta_E(lab1, lab2, method="CIE 2000"), atol=1e-9)


def test_81_bin_colour_of_a_spectrum_matches_colour_science():
    """A smooth reflectance under D65, integrated at 81 bins, is colour-science's sRGB (bins are
    5 nm averages: within 3e-3, under 1/255)."""
    wl = cm.wavelengths()
    rho = 0.2 + 0.6 * np.exp(-0.5 * ((wl - 600) / 40) ** 2)
    b = cm.bins(81)
    got = b.reflectance_rgb(b.average(wl, rho))
    sd = colour.SpectralDistribution(dict(zip(wl, rho, strict=True)))
    shape = colour.SpectralShape(380, 780, 5)
    cmfs = colour.MSDS_CMFS["CIE 1931 2 Degree Standard Observer"].copy().align(shape)
    d65 = colour.SDS_ILLUMINANTS["D65"].copy().align(shape)  # aligned: no shape warning
    xyz = colour.sd_to_XYZ(sd, cmfs, d65, method="Integration", shape=shape) / 100
    want = colour.XYZ_to_RGB(xyz, "sRGB", apply_cctf_encoding=False)
    np.testing.assert_allclose(got, want, atol=3e-3)
    np.testing.assert_allclose(b.rgb(b.d65), 1.0, atol=1e-12)  # D65 is white, exactly


@pytest.mark.parametrize("n", [4, 8, 16, 32, 81])
def test_rgb_to_spectrum_round_trips(n):
    b = cm.bins(n)
    for rgb in [(1, 0, 0), (0, 1, 0), (0, 0, 1), (0.8, 0.3, 0.1), (0.05, 0.5, 0.9), (1, 1, 0),
                (0.5, 0.5, 0.5), (2.0, 1.0, 0.5), (0, 0, 0)]:
        rho = cm.rgb_to_reflectance(rgb, n)
        np.testing.assert_allclose(b.reflectance_rgb(rho), rgb, atol=1e-9, err_msg=str(rgb))
        if n >= 32 and max(rgb) <= 1:  # fine bins: a true reflectance
            assert rho.min() >= 0 and rho.max() <= 1, (rgb, rho.min(), rho.max())
    smooth = cm.rgb_to_reflectance((0.8, 0.3, 0.1), n)  # a sigmoid: at most one turn
    assert np.count_nonzero(np.diff(np.sign(np.diff(smooth)))) <= 1


# -- rendering --------------------------------------------------------------------------------
def rgb_scene(color: str, shading: str) -> dict:
    """RGB only, white lights (point with attenuation, spot, headlight), coloured materials with
    specular and emission, grey global ambient: the same in rgb and spectral:N."""
    return {
        "camera": {"eye": [0.3, 0.8, 4.5], "center": [0, 0, 0], "fovy": 45},
        "render": {"width": 72, "height": 72, "shading": shading, "color": color},
        "light_model": {"ambient": [0.15, 0.15, 0.15]},
        "lights": [
            {"position": [0.5, 1.5, 1.5, 1], "constant_attenuation": 0.5,
             "quadratic_attenuation": 0.1, "diffuse": [0.9, 0.9, 0.9]},
            {"position": [0, 3, 1, 1], "spot_direction": [0, -1, -0.3], "spot_cutoff": 35,
             "spot_exponent": 8},
            {"position": [0, 0, 1, 0], "diffuse": [0.2, 0.2, 0.2], "space": "camera"},
        ],
        "materials": {
            "red": {"ambient": [0.25, 0.05, 0.05], "diffuse": [0.8, 0.15, 0.1],
                    "specular": [0.6, 0.6, 0.6], "shininess": 30},
            "jade": {"ambient": [0.1, 0.3, 0.2], "diffuse": [0.3, 0.75, 0.5],
                     "specular": [0.3, 0.5, 0.4], "shininess": 12, "emission": [0, 0.05, 0.1]},
        },
        "meshes": [
            {"primitive": "sphere", "subdivisions": 3, "material": "red",
             "transform": {"translate": [-0.6, 0, 0]}},
            {"primitive": "torus", "subdivisions": 3, "radius": 0.55, "tube_radius": 0.22,
             "material": "jade", "transform": {"translate": [0.9, 0.2, -0.5],
                                               "rotate": [50, 1, 0.3, 0]}},
        ],
    }


@pytest.mark.parametrize("shading", ["flat", "gouraud", "phong"])
@pytest.mark.parametrize("n", [4, 16, 81])
def test_rgb_scene_same_in_rgb_and_spectral(renderer, shading, n):
    a = renderer.render(rgb_scene("rgb", shading))
    b = renderer.render(rgb_scene(f"spectral:{n}", shading))
    assert a.color[..., :3].std() > 20, "blank"
    d = np.abs(a.color.astype(int) - b.color.astype(int)).max()
    assert d <= 1, f"spectral:{n} differs from rgb by {d} LSB"


def vertex_colored(color: str, shading: str) -> dict:
    """rgb_scene with the sphere given inline, coloured per vertex (every hue, saturated ones
    included: 0.5 + 0.5·position on the unit sphere, some channels at 0 and 1)."""
    import trimesh

    ball = trimesh.creation.icosphere(3)
    colors = np.clip(0.5 + 0.5 * ball.vertices * np.array([1.0, 1.2, -1.1]), 0, 1)
    s = rgb_scene(color, shading)
    s["meshes"][0] = {"vertices": ball.vertices * 0.9, "faces": ball.faces, "colors": colors,
                      "normals": ball.vertex_normals, "material": "red",
                      "transform": {"translate": [-0.6, 0, 0]}}
    return s


@pytest.mark.parametrize("shading", ["flat", "gouraud", "phong"])
@pytest.mark.parametrize("n", [4, 16, 81])
def test_vertex_colors_same_in_rgb_and_spectral(renderer, shading, n):
    """Per-vertex colours become spectra as the primaries' reflectances combined, r·R + g·G +
    b·B (linear, so per vertex or per fragment alike, and exact in colour under D65): under
    white lights the image is the rgb one within 1 LSB."""
    a = renderer.render(vertex_colored("rgb", shading)).color.astype(int)
    b = renderer.render(vertex_colored(f"spectral:{n}", shading)).color.astype(int)
    assert a[..., :3].std() > 20 and len(np.unique(a.reshape(-1, 4), axis=0)) > 500
    assert np.abs(a - b).max() <= 1


@pytest.mark.parametrize("shading", ["flat", "gouraud", "phong"])
def test_vertex_colors_spectral_against_reference(renderer, shading):
    s = vertex_colored("spectral:16", shading)
    s["lights"][0]["spectrum"] = {"peak_nm": 560, "fwhm_nm": 60}  # a coloured lamp: products
    c = compare(renderer, s, edge_px=1 / 256 if shading == "flat" else 0.0)
    # flat leaves out pixel centres within 1/256 px of an edge (about 1 % at this size)
    assert c.compared > 1000 and c.max_lsb <= 1 and c.excluded_share < 0.02, str(c)


@pytest.mark.parametrize("shading", ["flat", "gouraud", "phong"])
def test_spectral_against_reference(renderer, shading):
    s = json.loads(METAMERS.read_text())
    s["render"].update(width=96, height=64, shading=shading, color="spectral:16")
    c = compare(renderer, s)
    assert c.compared > 1500 and c.max_lsb <= 1, str(c)


def test_transparent_spectral_against_reference(renderer):
    s = rgb_scene("spectral:8", "phong")
    s["materials"]["jade"]["alpha"] = 0.5
    c = compare(renderer, s)
    assert c.compared > 1000 and c.max_lsb <= 1, str(c)


def metamer_images(renderer, modes) -> dict:
    out = {}
    for m in modes:
        s = json.loads(METAMERS.read_text())
        s["render"].update(width=96, height=64, color=m, hdr=True)
        out[m] = renderer.render(s)
    return out


def test_metamers_rgb_artifact_and_convergence(renderer):
    """Mean CIEDE2000 against spectral:81 (values measured: module docstring, README)."""
    modes = ["rgb", *(f"spectral:{n}" for n in BINS), "spectral:81"]
    imgs = metamer_images(renderer, modes)
    s = json.loads(METAMERS.read_text())
    s["render"].update(width=96, height=64, color="spectral:81")
    mesh_id = render_reference(s).info["mesh_id"]
    mask = mesh_id >= 0
    truth = imgs["spectral:81"].hdr
    de = {m: float(cm.delta_e_images(imgs[m].hdr, truth)[mask].mean()) for m in modes}
    print({m: round(v, 2) for m, v in de.items()})
    assert de["rgb"] > ARTIFACT_MIN_RGB, de
    seq = [de[f"spectral:{n}"] for n in BINS]
    assert all(a > b for a, b in zip(seq, seq[1:], strict=False)), de
    assert seq[-1] < 2.0, de
    # the artifact itself: a metameric pair (meshes 2j: smooth, 2j + 1: notched) is one RGB
    # colour; spectrally the notched sphere is far darker under the lamp
    for j in range(3):
        ratio = {}
        for m in ("rgb", "spectral:81"):
            lum = imgs[m].hdr[..., :3] @ cm.LUMINANCE
            ratio[m] = lum[mesh_id == 2 * j + 1].mean() / lum[mesh_id == 2 * j].mean()
        assert ratio["spectral:81"] < 0.5 * ratio["rgb"], (j, ratio)


def test_rgb_mode_reduces_spectra(renderer):
    """rgb: a D65 light spectrum is white and a flat reflectance spectrum is its grey."""
    plain = rgb_scene("rgb", "phong")
    spec = copy.deepcopy(plain)
    spec["lights"][0]["spectrum"] = "D65"
    spec["materials"]["red"] = {**spec["materials"]["red"], "diffuse": [0.5, 0.5, 0.5, 1],
                                "diffuse_spectrum": [0.5, 0.5]}
    plain["materials"]["red"] = {**plain["materials"]["red"], "diffuse": [0.5, 0.5, 0.5, 1]}
    for color in ("rgb", "spectral:16"):
        plain["render"]["color"] = spec["render"]["color"] = color
        d = np.abs(renderer.render(plain).color.astype(int)
                   - renderer.render(spec).color.astype(int)).max()
        assert d <= 1, (color, d)


# -- intensity diagrams -----------------------------------------------------------------------
def test_ies_parser():
    v, h, cd = photometry.parse_ies(IES.read_text())
    assert v[0] == 0 and v[-1] == 90 and len(v) == 19 and list(h) == [0, 90]
    assert cd.shape == (2, 19) and cd[0, 0] == 2600 and cd[1, 5] == 1550
    t = photometry.ies_table(IES)
    assert len(t) == wgsl_constants()["DISTRIBUTION_SAMPLES"] == photometry.DISTRIBUTION_SAMPLES
    assert t[0] == 1.0 and t[180:].max() == 0  # 0.5° steps; nothing above the horizontal
    assert t[50] == pytest.approx((1380 + 1550) / 2 / 2600)  # 25°: the planes' mean
    with pytest.raises(photometry.PhotometryError, match="TILT=NONE"):
        photometry.parse_ies(IES.read_text().replace("TILT=NONE", "TILT=INCLUDE"))


def ies_scene(shading: str, distribution: dict | None) -> dict:
    light = {"position": [0.3, 1.6, 0.2, 1], "spot_direction": [0.2, -1, 0],
             "quadratic_attenuation": 0.2, "specular": [0.5, 0.5, 0.5]}
    if distribution is not None:
        light["distribution"] = distribution
    return {
        "camera": {"eye": [0, 4, 3.5], "center": [0, 0, 0], "fovy": 50},
        "render": {"width": 96, "height": 96, "shading": shading},
        "light_model": {"ambient": [0.05, 0.05, 0.05]},
        "lights": [light],
        "materials": {"floor": {"diffuse": [0.8, 0.8, 0.8], "specular": [0.3, 0.3, 0.3],
                                "shininess": 20}},
        "meshes": [{"primitive": "plane", "size": 6, "subdivisions": 4, "material": "floor",
                    "transform": {"rotate": [-90, 1, 0, 0]}},
                   {"primitive": "sphere", "subdivisions": 3, "radius": 0.4, "material": "floor",
                    "transform": {"translate": [-0.8, 0.4, 0.3]}}],
        "base_dir": str(IES.parent),
    }


@pytest.mark.parametrize("shading", ["flat", "gouraud", "phong"])
def test_ies_distribution_against_reference(renderer, shading):
    s = ies_scene(shading, {"ies": IES.name})
    c = compare(renderer, s, edge_px=1 / 256 if shading == "flat" else 0.0)
    assert c.compared > 4000 and c.max_lsb <= 1, str(c)
    plain = renderer.render(ies_scene(shading, None)).color.astype(int)
    assert np.abs(renderer.render(s).color.astype(int) - plain).max() > 40  # it does something


def test_table_distribution_against_reference_spectral(renderer):
    d = {"angles_deg": [0, 20, 35, 50, 70, 90], "intensity": [400, 700, 1000, 500, 80, 0]}
    s = ies_scene("phong", d)
    s["render"]["color"] = "spectral:8"
    s["lights"][0]["spectrum"] = {"peak_nm": 560, "fwhm_nm": 80}
    c = compare(renderer, s)
    assert c.compared > 4000 and c.max_lsb <= 1, str(c)


def test_every_spectrum_kind_against_reference(renderer):
    """All four material spectra, two materials, light spectra, and a second light with a
    distribution (so every section of the GPU's tables is indexed), two-sided, spectral:12."""
    s = rgb_scene("spectral:12", "phong")
    s["light_model"]["two_side"] = True
    s["lights"][0]["spectrum"] = {"wavelengths": [400, 500, 600, 700], "values": [0.2, 1, 0.6, 1]}
    s["lights"][1]["distribution"] = {"angles_deg": [0, 30, 60], "intensity": [1, 0.4, 0]}
    s["lights"][2]["spectrum"] = {"peak_nm": 620, "fwhm_nm": 60}
    s["materials"]["red"].update(ambient_spectrum=[0.1, 0.05, 0.2],
                                 diffuse_spectrum=[0.1, 0.8, 0.2, 0.7],
                                 specular_spectrum="E", emission=[0.1, 0.1, 0.1],
                                 emission_spectrum={"peak_nm": 450, "fwhm_nm": 30})
    s["meshes"][1]["back_material"] = {"diffuse_spectrum": [0.9, 0.1]}
    c = compare(renderer, s)
    assert c.compared > 1000 and c.max_lsb <= 1, str(c)
    plain = renderer.render(rgb_scene("spectral:12", "phong")).color.astype(int)
    assert np.abs(renderer.render(s).color.astype(int) - plain).max() > 30


# -- schema -----------------------------------------------------------------------------------
@pytest.mark.parametrize("patch, where, says", [
    ({"render": {"color": "spectral:3"}}, "render.color", "4..405"),
    ({"render": {"color": "spectral:406"}}, "render.color", "4..405"),
    ({"render": {"color": "cmyk"}}, "render.color", "rgb or spectral:N"),
    ({"lights": [{"spectrum": {"wavelengths": [400, 500], "values": [1, 2, 3]}}]},
     "lights.0.spectrum", "one per value"),
    ({"lights": [{"spectrum": {"peak_nm": 1200, "fwhm_nm": 5}}]}, "lights.0.spectrum.peak_nm",
     "less than or equal to 900"),
    ({"lights": [{"spectrum": "sodium"}]}, "lights.0.spectrum.named", "'D65' or 'E'"),
    ({"materials": {"m": {"diffuse_spectrum": [0.5]}}}, "materials.m.diffuse_spectrum",
     "at least 2"),
    ({"materials": {"m": {"diffuse_spectrum": [0.5, -1]}}}, "materials.m.diffuse_spectrum",
     "greater than or equal to 0"),
    ({"lights": [{"distribution": {"angles_deg": [0, 40, 30], "intensity": [1, 1, 1]}}]},
     "lights.0.distribution", "increase"),
    ({"lights": [{"distribution": {"angles_deg": [0, 90], "intensity": [1]}}]},
     "lights.0.distribution", "same length"),
    ({"lights": [{"distribution": {}}]}, "lights.0.distribution", "angles_deg + intensity"),
])
def test_schema_errors(patch, where, says):
    with pytest.raises(SceneError) as e:
        Scene.parse(patch)
    msg = str(e.value)
    assert where in msg and says in msg, msg


def test_render_time_errors(renderer, tmp_path):
    s = rgb_scene("spectral:8", "phong")
    checker = Path(__file__).resolve().parents[1] / "data" / "checker.png"
    s["meshes"][0]["material"] = {"diffuse_texture": str(checker)}
    for render in (renderer.render, render_reference):
        with pytest.raises(SceneError,
                           match=r"meshes\.0: textures and alpha_mode 'mask' need render.color"):
            render(s)
    s = ies_scene("phong", {"ies": "missing.ies"})
    with pytest.raises(SceneError, match=r"lights\.0\.distribution\.ies: cannot read"):
        renderer.render(s)
    bad = tmp_path / "bad.ies"
    bad.write_text("IESNA:LM-63-2002\nTILT=NONE\n1 1000 1 3 1 1 2 0 0 0\n1 1 10\n0 10\n0\n1 2\n")
    s = ies_scene("phong", {"ies": str(bad)})
    with pytest.raises(SceneError, match=r"lights\.0\.distribution\.ies: .*expected 3 vertical"):
        renderer.render(s)
    s = rgb_scene("spectral:8", "phong")
    s["lights"][0]["spectrum"] = {"wavelengths": [800, 900], "values": [0, 1]}  # 0 below 800
    with pytest.raises(SceneError, match=r"lights\.0\.spectrum: the spectrum has no visible"):
        renderer.render(s)


# -- binning against a 1 nm integral (issue 13, item 17) --------------------------------------
# A bin holds a spectrum's average and the lighting multiplies averages, so a product of two
# narrow features (a reflectance notched at 589 nm under a 589 nm line) is only as good as the
# bins are narrow.  Measured (XYZ error / Y against colour-science's 1 nm integration with the
# CIE 1 nm CMFs; GPU and reference alike): spectral:81 X 3.7 %, Y 3.0 %; :162 1.0 %, 0.9 %;
# :405 (1 nm bins) 0.24 %, 0.28 %.
LINE = {"peak_nm": 589.0, "fwhm_nm": 20.0}
NOTCH_WL = np.arange(380.0, 781.0)  # the reflectance is tabulated at 1 nm
NOTCH = 0.6 * (1 - 0.95 * np.exp(-0.5 * ((NOTCH_WL - 589) / (20 / 2.3548)) ** 2))
BINS_81_OFF, BINS_405_WITHIN = 0.025, 0.005  # XYZ error / Y


def line_on_notch(n: int, size: int = 16) -> dict:
    """Only the ambient term of one light (the line) on the notched reflectance: every covered
    pixel is the integral of their product, with no geometry in it."""
    return {
        "camera": {"eye": [0, 0, 3], "center": [0, 0, 0], "fovy": 40},
        "render": {"width": size, "height": size, "color": f"spectral:{n}", "hdr": True},
        "light_model": {"ambient": [0, 0, 0]},
        "lights": [{"position": [0, 0, 1, 0], "ambient": [1, 1, 1], "diffuse": [0, 0, 0],
                    "specular": [0, 0, 0], "spectrum": LINE}],
        "materials": {"notched": {
            "ambient": [0.3, 0.3, 0.3], "diffuse": [0, 0, 0], "specular": [0, 0, 0],
            "ambient_spectrum": {"wavelengths": NOTCH_WL.tolist(), "values": NOTCH.tolist()}}},
        "meshes": [{"primitive": "plane", "size": 4, "material": "notched"}],
    }


def integral_1nm_xyz(cie_1nm: bool) -> np.ndarray:
    """XYZ of the notched reflectance under the line (a white surface: Y = 1) by a 1 nm sum:
    colour-science's with the CIE 1 nm CMFs, or numpy's with the package's 5 nm tables
    interpolated linearly (the tables the bins average)."""
    from wgpu_shade.scene import Spectrum

    line = np.interp(NOTCH_WL, *Spectrum(**LINE).sampled())
    if cie_1nm:
        shape = colour.SpectralShape(380, 780, 1)
        cmfs = colour.MSDS_CMFS["CIE 1931 2 Degree Standard Observer"].copy().align(shape)
        sd = colour.SpectralDistribution(dict(zip(NOTCH_WL, NOTCH, strict=True)))
        light = colour.SpectralDistribution(dict(zip(NOTCH_WL, line, strict=True)))
        return colour.sd_to_XYZ(sd, cmfs, light, method="Integration") / 100
    wl, cmf, _ = cm.tables()
    cmf = np.stack([np.interp(NOTCH_WL, wl, cmf[:, j]) for j in range(3)], 1)
    return (line * NOTCH) @ cmf / (line @ cmf[:, 1])


def xyz_error(rgb: np.ndarray, truth: np.ndarray) -> np.ndarray:
    """|XYZ - truth| / Y_truth of a linear sRGB colour."""
    return np.abs(cm.SRGB_TO_XYZ @ np.asarray(rgb)[:3] - truth) / truth[1]


def test_spectral_accepts_1nm_bins():
    assert Scene.parse({"render": {"color": "spectral:405"}}).render.spectral_bins == 405
    assert Scene.parse({"render": {"color": "spectral:401"}}).render.spectral_bins == 401
    b, b81 = cm.bins(405), cm.bins(81)
    assert b.width == 1.0 and b.centers[0] == 378 and b.centers[-1] == 782
    # five 1 nm bins to each 5 nm bin: the 81-bin averages are the means of the 405-bin ones
    np.testing.assert_allclose(b.cmf.reshape(81, 5, 3).mean(1), b81.cmf, rtol=1e-12, atol=1e-15)
    np.testing.assert_allclose(b.rgb(b.d65), 1.0, atol=1e-12)  # D65 white at every N
    for rgb in [(0.8, 0.3, 0.1), (0, 0, 1), (1, 1, 0)]:  # the RGB fit round-trips at 405 too
        rho = cm.rgb_to_reflectance(rgb, 405)
        np.testing.assert_allclose(b.reflectance_rgb(rho), rgb, atol=1e-9)
        assert rho.min() >= 0 and rho.max() <= 1


def test_binning_error_against_1nm_integral():
    """The products both renderers form (assets.spectra: light term x reflectance, weighted to
    sRGB) against 1 nm sums: 81 bins are percents off, 1 nm bins a few tenths of a percent (and
    the finer, the closer)."""
    from wgpu_shade.assets import spectra

    scene = Scene.parse(line_on_notch(81))
    mat = scene.materials["notched"]
    errs = {}
    for n in (81, 162, 405):
        light = spectra.light_terms(scene, 0, n)[0]  # the ambient term: the line
        rgb = (light * spectra.material_terms(mat, n)[0]) @ spectra.weights(n)
        errs[n] = [xyz_error(rgb, integral_1nm_xyz(cie)).max() for cie in (False, True)]
    print({n: np.round(e, 5).tolist() for n, e in errs.items()})
    assert min(errs[81]) > BINS_81_OFF, errs
    assert max(errs[405]) < BINS_405_WITHIN, errs
    assert errs[81][0] > errs[162][0] > errs[405][0], errs
    # the two 1 nm sums differ by the CMFs (CIE 1 nm against 5 nm interpolated): 0.1 %
    np.testing.assert_allclose(integral_1nm_xyz(False)[:2], integral_1nm_xyz(True)[:2], rtol=2e-3)


def test_notch_under_line_renders_at_1nm(renderer):
    """GPU and reference at spectral:405 are the 1 nm integral (colour-science) within 0.5 % in
    XYZ; at spectral:81 they are more than 2.5 % off.  Every covered pixel is the same colour."""
    truth = integral_1nm_xyz(True)
    for n, ok in ((405, True), (81, False)):
        s = line_on_notch(n)
        for name, img in (("gpu", renderer.render(s)), ("reference", render_reference(s))):
            px = img.hdr[..., :3].reshape(-1, 3)
            assert np.ptp(px, 0).max() < 1e-6, (n, name)
            err = xyz_error(px[0], truth)
            if ok:
                assert err.max() < BINS_405_WITHIN, (n, name, err)
            else:
                assert err[:2].min() > BINS_81_OFF, (n, name, err)
