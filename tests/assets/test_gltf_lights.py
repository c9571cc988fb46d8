"""KHR_lights_punctual (issue 8): a glTF file's lights become scene lights, placed by the node
hierarchy, in the extension's units, with its range window and smooth spot cone; rendered on
lavapipe against the float64 reference.  tests/data/khr_lights.gltf (written by
make_khr_lights.py next to it) has one light of each type, two under a rotated parent."""

from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np
import pytest

from wgpu_shade import Scene, SceneError
from wgpu_shade.assets.gltf_lights import add_file_lights

from ..conftest import compare

DATA = Path(__file__).resolve().parents[1] / "data"
GLTF = DATA / "khr_lights.gltf"


def lit_scene(shading: str = "phong", size: int = 96, **mesh) -> dict:
    return {"camera": {"eye": [0, -1.6, 2.2], "center": [0, 0, 0], "up": [0, 0, 1], "fovy": 50},
            "render": {"width": size, "height": size, "shading": shading},
            "light_model": {"ambient": [0, 0, 0]},
            "meshes": [{"file": str(GLTF), **mesh,
                        "material": {"ambient": [0, 0, 0], "diffuse": [0.8, 0.8, 0.8],
                                     "specular": [0.3, 0.3, 0.3], "shininess": 20}}]}


def test_lights_by_the_extension_text():
    """Positions and directions through the node hierarchy, colour·intensity/π, range window,
    cone angles in degrees: written out here from the file, not from the loader."""
    lights = add_file_lights(Scene.parse(lit_scene())).lights
    assert len(lights) == 3
    sun, bulb, spot = lights  # node order: sun (2), bulb (3), spot (4)
    t = math.radians(40)  # +z turned 40 degrees about x
    np.testing.assert_allclose(sun.position, [0, -math.sin(t), math.cos(t), 0], atol=1e-12)
    np.testing.assert_allclose(sun.diffuse[:3], np.array([0.9, 0.9, 0.6]) * 0.6 / math.pi)
    # the rig turns its children 90 degrees about z and lifts them 0.5
    np.testing.assert_allclose(bulb.position, [0, 0.5, 0.6, 1], atol=1e-12)
    assert bulb.attenuation == "range_window" and bulb.range == 1.4
    np.testing.assert_allclose(bulb.specular[:3], np.array([1.0, 0.4, 0.3]) * 1.5 / math.pi)
    np.testing.assert_allclose(spot.position, [-0.4, -0.3, 1.2, 1], atol=1e-12)
    np.testing.assert_allclose(spot.spot_direction, [0, 0, -1], atol=1e-12)
    assert spot.attenuation == "inverse_square"  # no range: infinite
    assert spot.spot_inner_angle == pytest.approx(12) and spot.spot_outer_angle == pytest.approx(30)
    assert all(lt.ambient[:3] == (0, 0, 0) for lt in lights)


def test_mesh_transform_moves_the_lights():
    moved = add_file_lights(Scene.parse(lit_scene(
        transform={"translate": [1, 2, 3], "rotate": [90, 0, 0, 1]}))).lights
    np.testing.assert_allclose(moved[1].position, [1 - 0.5, 2, 3.6, 1], atol=1e-12)
    np.testing.assert_allclose(moved[0].position[3], 0)
    assert add_file_lights(Scene.parse(lit_scene(file_lights=False))).lights == []


@pytest.mark.parametrize("shading", ["flat", "gouraud", "phong"])
def test_khr_lights_against_reference(renderer, shading):
    """All three lights on the plane, GPU against the float64 reference: max 1 LSB."""
    scene = lit_scene(shading)
    c = compare(renderer, scene, edge_px=1 / 256 if shading == "flat" else 0.0)
    assert c.max_lsb <= 1, c
    assert c.excluded_share < 0.01, c
    img = renderer.render(scene).color[..., :3].astype(int)
    # each light shows: the spot's blue disc, the bulb's red window, the sun's yellowish wash
    assert img[..., 2].max() > 150 and img[..., 0].max() > 150 and img.min() >= 0
    assert (img.sum(-1) == 0).sum() < img.shape[0] * img.shape[1] * 0.5  # not a black image


def test_ubershader_agrees(renderer):
    """specialize: false (every light kind and form compiled in, chosen per light) gives the
    specialised image to 1 LSB."""
    scene = lit_scene()
    uber = {**scene, "render": {**scene["render"], "specialize": False}}
    a = renderer.render(scene).color.astype(int)
    b = renderer.render(uber).color.astype(int)
    assert np.abs(a - b).max() <= 1 and a.max() > 100


def test_smooth_cone_and_range_window_in_the_image(renderer):
    """Only the spot, then only the bulb: the spot's rim is smooth (many grey levels between
    its full inner disc and the dark outside), the bulb lights nothing beyond its range."""
    doc = json.loads(GLTF.read_text())
    img = {}
    for keep in ("spot", "bulb"):
        scene = lit_scene(size=128)
        # the scene's own lights are empty; the file's are filtered by copying the file
        scene["lights"] = []
        s = add_file_lights(Scene.parse(scene))
        lt = [x for x in s.lights if (x.is_spot if keep == "spot" else x.range is not None)]
        s = s.model_copy(update={"lights": lt, "meshes": [
            s.meshes[0].model_copy(update={"file_lights": False})]})
        img[keep] = renderer.render(s).color[..., :3].astype(int).max(-1)
    levels = np.unique(img["spot"])
    assert len(levels) > 40 and img["spot"].max() > 200 and (img["spot"] == 0).mean() > 0.3
    assert (img["bulb"] == 0).mean() > 0.3 and img["bulb"].max() > 100
    assert doc["extensions"]["KHR_lights_punctual"]["lights"][0]["range"] == 1.4


def test_bad_light_is_named(tmp_path):
    doc = json.loads(GLTF.read_text())
    doc["extensions"]["KHR_lights_punctual"]["lights"][1]["type"] = "area"
    bad = tmp_path / "bad.gltf"
    bad.write_text(json.dumps(doc))
    with pytest.raises(SceneError, match=r"meshes\.0\.file.*light 1.*'area'.*allowed"):
        add_file_lights(Scene.parse({"meshes": [{"file": str(bad)}]}))


@pytest.mark.parametrize("light,field", [
    ({"position": [0, 0, 1, 1], "range": 2}, "range goes with attenuation = range_window"),
    ({"position": [0, 0, 1, 1], "attenuation": "range_window"}, "range goes with"),
    ({"position": [0, 0, 1, 1], "attenuation": "range_window", "range": 0}, r"range"),
    ({"position": [0, 0, 1, 1], "spot_outer_angle": 20, "spot_inner_angle": 20},
     "must be less than spot_outer_angle"),
    ({"position": [0, 0, 1, 1], "spot_outer_angle": 95}, r"spot_outer_angle"),
    ({"position": [0, 0, 1, 1], "spot_outer_angle": 30, "spot_cutoff": 40}, "not both"),
    ({"position": [0, 0, 1, 1], "spot_inner_angle": 10}, "needs spot_outer_angle"),
])
def test_schema_errors(light, field):
    with pytest.raises(SceneError, match=field) as e:
        Scene.parse({"lights": [light]})
    assert "lights.0" in str(e.value)
