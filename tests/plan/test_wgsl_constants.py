"""The enumerations the scene defines (attenuation forms, alpha modes) are listed once, in
wgpu_shade.scene; their WGSL constants are generated from those tuples (plan/structs.py), the
plan packs each name's index, and the shader handles every form."""

from __future__ import annotations

import re

import numpy as np
import pytest

from wgpu_shade import Scene, SceneError
from wgpu_shade.assets import prepare
from wgpu_shade.plan import make_plan
from wgpu_shade.plan.structs import (
    ALL_ATTENUATION_FORMS,
    generated_constants,
    wgsl_constants,
    wgsl_dir,
    wgsl_source,
)
from wgpu_shade.scene import ALPHA_MODES, ATTENUATION_FORMS

from ..conftest import compare


def _code(text: str) -> str:
    return re.sub(r"//[^\n]*", "", text)


def test_wgsl_constants_agree_with_the_scene_lists():
    c = wgsl_constants()
    for k, form in enumerate(ATTENUATION_FORMS):
        assert c[f"ATT_{form.upper()}"] == k
    for k, mode in enumerate(ALPHA_MODES):
        assert c[f"ALPHA_{mode.upper()}"] == k
    assert c["ATT_ALL_FORMS"] == ALL_ATTENUATION_FORMS == 2 ** len(ATTENUATION_FORMS) - 1
    # the generated prelude comes with "structs", wherever a module includes it
    assert wgsl_source("structs").startswith(generated_constants())


def test_enumerations_are_not_written_in_the_wgsl_files():
    generated = set(re.findall(r"const (\w+):", generated_constants()))
    for path in sorted(wgsl_dir().glob("*.wgsl")):
        code = _code(path.read_text())
        assert not re.search(r"\bconst\s+(ATT|ALPHA)_", code), path.name  # generated only
        # every ATT_* / ALPHA_* name a shader uses is one of the generated ones
        used = set(re.findall(r"\b(?:ATT|ALPHA)_[A-Z_]+\b", code))
        assert used <= generated, (path.name, used - generated)
    lighting = (wgsl_dir() / "lighting.wgsl").read_text()
    # the all-forms default is the generated mask, not a number
    assert re.search(r"override ATTENUATION_FORMS: u32 = ATT_ALL_FORMS;", lighting)
    for form in ATTENUATION_FORMS:  # each form has its case in attenuation()
        assert f"ATT_{form.upper()}" in lighting


def test_unknown_attenuation_form_lists_the_forms():
    with pytest.raises(SceneError) as e:
        Scene.parse({"lights": [{"position": [0, 0, 1, 1], "attenuation": "linear"}]})
    msg = str(e.value)
    assert "lights.0.attenuation" in msg
    assert all(f"'{form}'" in msg for form in ATTENUATION_FORMS)


def _one_light_per_form(specialize: bool = True) -> dict:
    lights = []
    for k, form in enumerate(ATTENUATION_FORMS):
        light = {"position": [1.5 * np.cos(k * np.pi / 2), 1.5 * np.sin(k * np.pi / 2), 1.2, 1],
                 "diffuse": [0.5, 0.4, 0.3], "attenuation": form}
        if form == "range_window":
            light["range"] = 3.0
        else:
            light.update(constant_attenuation=0.5, linear_attenuation=0.2,
                         quadratic_attenuation=0.1)
        lights.append(light)
    return {"render": {"width": 48, "height": 48, "specialize": specialize},
            "camera": {"eye": [0, 0, 4]},
            "lights": lights,
            "meshes": [{"primitive": "plane", "size": 4,
                        "material": {"diffuse": [0.9, 0.9, 0.9], "specular": [0.3, 0.3, 0.3],
                                     "shininess": 8}}]}


def test_plan_packs_the_form_index_and_mask():
    scene = Scene.parse(_one_light_per_form())
    plan = make_plan(prepare(scene))
    assert list(plan.lights["attenuation_form"]) == list(range(len(ATTENUATION_FORMS)))
    assert plan.constants["ATTENUATION_FORMS"] == ALL_ATTENUATION_FORMS
    only = Scene.parse({**_one_light_per_form(), "lights": _one_light_per_form()["lights"][2:3]})
    assert make_plan(prepare(only)).constants["ATTENUATION_FORMS"] == 1 << 2


def test_every_attenuation_form_in_one_scene(renderer):
    """One point light per form: the specialised shader and the ubershader give the same image,
    and it matches the float64 reference to 1 LSB."""
    c = compare(renderer, _one_light_per_form())
    assert c.max_lsb <= 1 and c.excluded_share < 0.01, c
    a = renderer.render(_one_light_per_form()).color.astype(int)
    b = renderer.render(_one_light_per_form(specialize=False)).color.astype(int)
    assert np.abs(a - b).max() <= 1 and a.max() > 60


def _shared_fields_scene(specialize: bool = True, hdr: bool = True) -> dict:
    """Three point lights alike but for their positions (ambient, colours, attenuation), an
    emissive material: the reads SHARED_LIGHT and HAS_EMISSION leave out."""
    lights = [{"position": [1.5 * np.cos(k), 1.5 * np.sin(k), 1.5, 1], "ambient": [0.1, 0.05, 0],
               "diffuse": [0.6, 0.5, 0.4], "specular": [0.6, 0.5, 0.4],
               "constant_attenuation": 0.8, "linear_attenuation": 0.1,
               "attenuation": "clamped"} for k in range(3)]
    return {"render": {"width": 48, "height": 48, "specialize": specialize, "hdr": hdr,
                       "specular": "phong"},
            "camera": {"eye": [0, 0, 4]}, "light_model": {"local_viewer": True},
            "lights": lights,
            "meshes": [{"primitive": "sphere", "subdivisions": 2,
                        "material": {"diffuse": [0.9, 0.7, 0.5], "specular": [0.4, 0.4, 0.4],
                                     "emission": [0.05, 0, 0.02], "shininess": 20}}]}


def test_reads_left_out_keep_the_image_bit_for_bit(renderer):
    """The specialised shader reads shared light fields once, the ubershader each light's own:
    the float colours are the same bits, and the constants say what was shared."""
    plan = make_plan(prepare(_shared_fields_scene()))
    assert plan.constants["SHARED_LIGHT"] == 1 | 2 | 4 | 8
    assert plan.constants["HAS_EMISSION"] == 1
    varied = _shared_fields_scene()
    varied["lights"][1]["diffuse"] = [0.2, 0.5, 0.4]
    assert make_plan(prepare(varied)).constants["SHARED_LIGHT"] == 1 | 4 | 8  # not diffuse
    a = renderer.render(_shared_fields_scene()).hdr
    b = renderer.render(_shared_fields_scene(specialize=False)).hdr
    assert np.array_equal(a, b) and a.max() > 0.3
    assert make_plan(prepare(_shared_fields_scene(False))).constants.get("SHARED_LIGHT", 0) == 0
