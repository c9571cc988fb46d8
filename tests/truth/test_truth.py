"""The physical reference (wgpu_shade.truth, Mitsuba 3's scalar variants): where the classic
model and light transport must agree they do, within the Monte Carlo noise measured by two
seeds; what has no physical meaning is converted by a stated rule, or refused with --strict
naming the field; and global illumination shows what the classic model lacks."""

from __future__ import annotations

import numpy as np
import pytest
from scipy import ndimage

from wgpu_shade import Scene
from wgpu_shade.api import render_reference, render_truth
from wgpu_shade.cli import main
from wgpu_shade.truth import StrictError

ROOT = __import__("pathlib").Path(__file__).resolve().parents[2]

# a sphere, one point light falling off as 1/d², Lambert only, no ambient: no shadow can fall
# and nothing needs a conversion, so the classic model is the direct-lighting integral
LAMBERT = {"render": {"width": 64, "height": 64, "output": "linear", "hdr": True},
           "camera": {"eye": [0, 0, 4], "fovy": 40},
           "light_model": {"ambient": [0, 0, 0, 1]},
           "lights": [{"position": [2, 2, 3, 1], "diffuse": [1, 1, 1], "specular": [0, 0, 0],
                       "constant_attenuation": 0, "linear_attenuation": 0,
                       "quadratic_attenuation": 1}],
           "materials": {"m": {"ambient": [0, 0, 0], "diffuse": [0.8, 0.5, 0.3],
                               "specular": [0, 0, 0]}},
           "meshes": [{"primitive": "sphere", "subdivisions": 5, "material": "m"}]}


def test_a_lambert_sphere_agrees_with_mitsuba_direct_within_the_noise():
    truth = render_truth(LAMBERT, integrator="direct", spp=32, strict=True)
    assert truth.conversions == [] and truth.noise_rmse > 0
    classic = render_reference(LAMBERT).hdr[..., :3]
    lit = ndimage.binary_erosion(classic.sum(-1) > 0.02, iterations=2)  # off the silhouette
    assert lit.mean() > 0.2  # a lit sphere, not an empty frame
    diff = truth.hdr[lit] - classic[lit]
    assert np.sqrt(np.mean(diff ** 2)) <= 3 * truth.noise_rmse  # units, camera, pixel centres
    assert np.abs(diff.mean(0)).max() <= 0.01 * classic[lit].mean()  # no bias over 1 %
    # the image is not upside down or mirrored: its brightest pixels agree too
    assert np.argmax(truth.hdr.sum(-1)) in np.argsort(classic.sum(-1).ravel())[-20:]


def test_conversions_are_stated_and_strict_names_the_field(tmp_path, capsys):
    scene = {**LAMBERT, "light_model": {"ambient": [0.2, 0.2, 0.2, 1]},
             "lights": [{**LAMBERT["lights"][0], "constant_attenuation": 1,
                         "quadratic_attenuation": 0.1}]}
    t = render_truth(scene, spp=4)
    fields = [c.field for c in t.conversions]
    assert fields == ["light_model.ambient", "lights.0.attenuation"], fields
    assert "read as 1/d², matched at d_ref" in t.conversions[1].rule
    with pytest.raises(StrictError, match="light_model.ambient"):
        render_truth(scene, spp=4, strict=True)
    path = tmp_path / "s.json"
    path.write_text(Scene.parse(scene).model_dump_json(exclude_unset=True))
    assert main(["truth", str(path), "-o", str(tmp_path / "t.exr"), "--strict"]) == 2
    assert "light_model.ambient" in capsys.readouterr().err
    assert main(["truth", str(path), "-o", str(tmp_path / "t.exr"), "--spp", "4"]) == 0
    err = capsys.readouterr().err
    assert "converted lights.0.attenuation" in err and (tmp_path / "t.exr").is_file()
    with pytest.raises(ValueError, match="spp"):
        render_truth(scene, spp=0)


def test_the_cornell_box_bleeds_colour_only_with_global_illumination():
    """The ceiling beside the red wall: red above green in ``path``, not in ``direct``."""
    scene = Scene.parse(ROOT / "examples" / "gallery" / "mesh_cornell.json").update(
        {"render.width": 64, "render.height": 64})
    direct = render_truth(scene, integrator="direct", spp=16).hdr
    path = render_truth(scene, integrator="path", spp=32).hdr
    left, right = (slice(2, 8), slice(6, 18)), (slice(2, 8), slice(46, 58))

    def red_over_green(img, where):
        c = img[where].reshape(-1, 3).mean(0)
        return (c[0] - c[1]) / c.mean()

    assert abs(red_over_green(direct, left)) < 0.05  # lit white, straight from the lamp
    assert red_over_green(path, left) > 0.15  # the red wall's light, bounced
    assert red_over_green(path, right) < red_over_green(path, left) - 0.15  # green side


@pytest.mark.parametrize("n", [1, 10, 100])
def test_the_lobes_are_energy_normalised(n):
    """At normal incidence the Blinn lobe with the exact factor reflects all it receives (k_s = 1),
    the Phong lobe with (n + 2)/2π at most all; integrated over the hemisphere numerically."""
    from wgpu_shade.truth.bsdf import blinn_factor, phong_factor

    t = np.linspace(0, np.pi / 2, 20001)
    dt = t[1] - t[0]
    cos, sin = np.cos(t), np.sin(t)
    # view along N: H halfway between N and L (angle t / 2 from N); R = N
    blinn = blinn_factor(n) * np.cos(t / 2) ** n * cos * sin * 2 * np.pi
    phong = phong_factor(n) * cos ** n * cos * sin * 2 * np.pi
    assert abs(blinn.sum() * dt - 1) < 2e-3
    assert 0.9 < phong.sum() * dt <= 1 + 2e-3


def test_a_specular_sphere_gets_the_normalised_lobe():
    shiny = {**LAMBERT, "render": {**LAMBERT["render"], "width": 32, "height": 32},
             "lights": [{**LAMBERT["lights"][0], "specular": [1, 1, 1]}],
             "materials": {"m": {**LAMBERT["materials"]["m"], "specular": [0.5, 0.5, 0.5],
                                 "shininess": 40}}}
    matte = render_truth({**shiny, "materials": LAMBERT["materials"]}, spp=4).hdr
    lobe = render_truth(shiny, spp=4)
    assert lobe.conversions == [] and np.isfinite(lobe.hdr).all()
    assert lobe.hdr.max() > 3 * matte.max()  # the highlight, (n + 8)/8 brighter than k_s alone


def test_the_report_splits_the_distance(tmp_path):
    """On a convex object alone nothing inter-reflects: the indirect part is within the noise;
    the report's files are written and its parts add up to a whole that is not zero."""
    from wgpu_shade.api import fitted_ambient
    from wgpu_shade.truth_report import report

    scene = {**LAMBERT, "render": {**LAMBERT["render"], "width": 32, "height": 32},
             "light_model": {"ambient": [0.1, 0.1, 0.1, 1]},
             "materials": {"m": {**LAMBERT["materials"]["m"], "ambient": [0.8, 0.5, 0.3]}}}
    r = report(scene, tmp_path, spp=8)
    names = [p["name"].split(" (")[0] for p in r["parts"]]
    assert names == ["ambient and fog", "BRDF, normalisation and shadows", "indirect light",
                     "the whole distance"]
    indirect = r["parts"][2]["rmse"]
    assert indirect <= 3 * (r["noise_rmse"]["direct"] ** 2 + r["noise_rmse"]["path"] ** 2) ** .5
    assert r["parts"][0]["rmse"] > 0 and r["parts"][3]["rmse"] > 0
    for f in ("report.md", "report.json", "classic.png", "path.png", "diff_3.png"):
        assert (tmp_path / f).is_file(), f
    assert "light_model.ambient" in (tmp_path / "report.md").read_text()
    # the fit is the least-squares one: a known ambient is found again
    base, ka = np.full((4, 4, 3), 0.1), np.full((4, 4, 3), 0.5)
    assert np.allclose(fitted_ambient(base, ka, base + 0.3 * ka), 0.3)


# a plane and a sphere above it, one point light falling off as 1/d², Lambert only, no
# ambient: Mitsuba's direct integrator is the classic model with exact hard shadows
SHADOWED = {**LAMBERT, "camera": {"eye": [0, 3, 6], "center": [0, 0.4, 0], "fovy": 40},
            "lights": [{**LAMBERT["lights"][0], "position": [2.5, 4, 1.5, 1],
                        "diffuse": [12, 12, 12], "shadow": {"size": 1024}}],
            "meshes": [{"primitive": "plane", "size": 6, "material": "m",
                        "transform": {"rotate": [-90, 1, 0, 0]}},
                       {"primitive": "sphere", "subdivisions": 4, "radius": 0.7,
                        "material": "m", "transform": {"translate": [0, 1.0, 0]}}]}


def test_shadow_maps_agree_with_mitsuba_direct_outside_the_penumbra(renderer):
    truth = render_truth(SHADOWED, integrator="direct", spp=32, strict=True)
    assert truth.conversions == []  # (a shadow map is no conversion: the truth has shadows)
    gpu = renderer.render(SHADOWED).hdr[..., :3]
    unshadowed = {**SHADOWED, "lights": [{**SHADOWED["lights"][0], "shadow": None}]}
    plain = renderer.render(unshadowed).hdr[..., :3]
    shadow = (plain - gpu).sum(-1) > 0.05  # where the map took light away
    assert shadow.mean() > 0.03
    lit = ndimage.binary_erosion(plain.sum(-1) > 0.02, iterations=2)  # off the silhouettes
    edge = ndimage.binary_dilation(shadow, iterations=2) & ~ndimage.binary_erosion(
        shadow, iterations=2)  # the filtered edge (pcf 3 at 1024² is under a pixel here)
    keep = lit & ~edge
    rmse = np.sqrt(np.mean((truth.hdr[keep] - gpu[keep]) ** 2))
    assert rmse <= 3 * truth.noise_rmse, (rmse, truth.noise_rmse)
    # and it can fail: without the map the shadow's pixels are lit, far from the truth
    inside = shadow & keep
    assert np.sqrt(np.mean((truth.hdr[inside] - plain[inside]) ** 2)) > 10 * truth.noise_rmse


def test_tune_against_the_physical_truth_turns_shadow_maps_on():
    """`tune --truth physical`: the same plane and sphere without shadow maps; with the error
    budget between the two, only shadows on can meet it (the cost model: no timing)."""
    import wgpu_shade

    scene = {**SHADOWED, "render": {"width": 48, "height": 48},
             "lights": [{k: v for k, v in SHADOWED["lights"][0].items() if k != "shadow"}]}
    r = wgpu_shade.tune(scene, max_rmse=18, truth="physical", truth_spp=16,
                        knobs=["shadows", "ambient"], clock="model", log=lambda _m: None)
    own = r.knobs[1].values[0]  # the scene's own ambient
    by = {c.values["shadows"]: c for c in r.candidates if c.values["ambient"] == own}
    assert by["off"].rmse_lsb > 18 >= by["on"].rmse_lsb, (by["off"].rmse_lsb, by["on"].rmse_lsb)
    assert r.chosen.values["shadows"] == "on" and r.settings["lights.*.shadow"] == "on"
    assert r.apply().lights[0].shadow is not None
    assert "Mitsuba 3's path tracer" in r.text() and "Monte Carlo noise" in r.text()


def test_tune_fits_the_ambient_to_the_path_traced_cornell_box(tmp_path, capsys):
    """The fitted global ambient (closed form) brings the classic Cornell box closer to the
    path-traced one than the scene's own; the CLI runs it and writes the tuned scene."""
    scene = Scene.parse(ROOT / "examples" / "gallery" / "mesh_cornell.json").update(
        {"render.width": 40, "render.height": 40})
    path = tmp_path / "cornell.json"
    path.write_text(scene.model_dump_json(exclude_unset=True))
    out = tmp_path / "tuned.json"
    code = main(["tune", str(path), "--truth", "physical", "--truth-spp", "8", "--knobs",
                 "ambient", "--max-rmse", "1000", "--clock", "model", "-q", "-o", str(out),
                 "--json", str(tmp_path / "run.json")])
    assert code == 0, capsys.readouterr().err
    run = __import__("json").loads((tmp_path / "run.json").read_text())
    own, fitted = sorted(run["candidates"], key=lambda c: c["values"]["ambient"] != list(
        scene.light_model.ambient))
    assert fitted["values"]["ambient"][0] > scene.light_model.ambient[0]  # indirect light added
    assert fitted["rmse_lsb"] < 0.85 * own["rmse_lsb"], (own["rmse_lsb"], fitted["rmse_lsb"])
    assert "Mitsuba 3's path tracer at 8 samples" in run["truth"]
    assert out.is_file()
