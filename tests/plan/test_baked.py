"""render.specialize = values (wgpu_shade/plan/baked.py): the light colours, attenuation, spot
shape, global ambient and a single material compiled into the shader as constants.

What it may change, measured here on every gallery scene against the uniform module
(``specialize: true``): the compiler folds the constants' 0s and 1s and so fuses the
multiply-adds differently, which moves the f32 lit colour by at most an ulp or two; 8-bit
images then differ by at most 1 LSB (f32 lighting: 0 on every gallery scene at the time of
writing) and float (hdr) images by at most an f32 epsilon a light, plus one (3 at most
over the gallery's scenes).  What it must not change: the
variant's behaviour (a camera or light move compiles nothing, a colour change compiles one
module), the budget of kept modules, and the error for a wrong value."""

from __future__ import annotations

import copy
import json
from pathlib import Path

import numpy as np
import pytest

from wgpu_shade import Renderer, Scene, SceneError
from wgpu_shade.gpu.draws import MAX_SPECIALIZED_MODULES

from ..conftest import ADAPTER

ROOT = Path(__file__).resolve().parents[2]
GALLERY = sorted(p for p in (ROOT / "examples" / "gallery").glob("*.json")
                 if p.name != "gallery.json")
SIZE = 48


def _pair(renderer: Renderer, path: Path, **render) -> tuple:
    d = json.loads(path.read_text())
    d.setdefault("render", {}).update({"width": SIZE, "height": SIZE, **render})
    plain = renderer.render(Scene.parse(d, path.parent))
    d["render"]["specialize"] = "values"
    baked = renderer.render(Scene.parse(d, path.parent))
    return plain, baked


def _ulps(a: np.ndarray, b: np.ndarray) -> float:
    """The largest difference in ulps of 1 (f32 epsilon), or of the value where it exceeds 1
    (a texture's modulation can leave a small value from two lit ones: an ulp of those)."""
    scale = np.finfo(np.float32).eps * np.maximum(1.0, np.maximum(np.abs(a), np.abs(b)))
    return float((np.abs(a.astype(np.float64) - b) / scale).max())


@pytest.mark.parametrize("path", GALLERY, ids=lambda p: p.stem)
def test_values_module_matches_the_uniform_one(renderer, path):
    plain, baked = _pair(renderer, path, hdr=True)
    assert baked.info["variant"].startswith(plain.info["variant"] + "-v"), baked.info["variant"]
    lsb = np.abs(plain.color.astype(int) - baked.color).max()
    assert lsb <= 1, f"{path.name}: {lsb} LSB"
    ulps, lights = _ulps(plain.hdr, baked.hdr), plain.info["lights"]
    assert ulps <= 1 + lights, f"{path.name}: {ulps} ulp with {lights} lights"
    assert plain.color[..., :3].std() > 3, f"{path.name}: image looks blank"


@pytest.mark.parametrize("name", ["several_lights.json", "spotlights.json", "mesh_spot.json"])
@pytest.mark.parametrize("render", [{"shading": "flat"}, {"shading": "gouraud"},
                                    {"precision": "f16"}, {"transparency": "weighted"}])
def test_values_module_in_every_shading_and_precision(renderer, name, render):
    plain, baked = _pair(renderer, ROOT / "examples" / "gallery" / name, **render)
    assert np.abs(plain.color.astype(int) - baked.color).max() <= 1


def test_camera_and_light_moves_keep_the_module_colours_do_not():
    r = Renderer(adapter=ADAPTER)  # its own: counts only these compiles
    d = json.loads((ROOT / "examples" / "gallery" / "several_lights.json").read_text())
    d.setdefault("render", {}).update({"width": 32, "height": 32, "specialize": "values"})
    first = r.render(d)
    assert first.info["pipelines_compiled"] == 1
    moved = copy.deepcopy(d)
    moved["camera"]["eye"] = [v + 0.5 for v in moved["camera"]["eye"]]
    moved["lights"][0]["position"][0] += 1.0
    again = r.render(moved)
    assert again.info["pipelines_compiled"] == 0
    assert again.info["variant"] == first.info["variant"]
    assert not np.array_equal(again.color, first.color)  # it did move
    recoloured = copy.deepcopy(d)
    recoloured["lights"][0]["diffuse"] = [0.25, 0.5, 0.75]
    other = r.render(recoloured)
    assert other.info["pipelines_compiled"] == 1 and other.info["variant"] != first.info["variant"]


def test_kept_modules_are_bounded():
    r = Renderer(adapter=ADAPTER)
    d = {"render": {"width": 8, "height": 8, "specialize": "values"},
         "lights": [{"position": [1, 1, 1, 0]}],
         "meshes": [{"primitive": "cube", "material": {"diffuse": [0.5, 0.5, 0.5]}}]}
    for k in range(MAX_SPECIALIZED_MODULES + 3):
        d["lights"][0]["diffuse"] = [1.0, 1.0, k / 16]
        r.render(d)
    assert not any(key[3] for key in r.draws.modules)  # (specialised ones are kept apart)
    assert len(r.draws.specialized) <= MAX_SPECIALIZED_MODULES
    assert len(r.draws.values) <= MAX_SPECIALIZED_MODULES


def test_a_wrong_value_names_the_field_and_the_choices():
    with pytest.raises(SceneError) as e:
        Scene.parse({"render": {"specialize": "value"}})
    msg = str(e.value)
    assert "render.specialize" in msg and "values" in msg


def test_repeated_frames_reuse_scene_and_plan_within_budgets():
    """gpu.memo: the same scene text gives the same Scene (and so Plan) without parsing it
    again; the texts kept are bounded in entries and bytes, big dicts are not kept at all, and
    an edited dict is a new scene (never a stale one)."""
    from wgpu_shade.assets import prepare
    from wgpu_shade.gpu import memo

    r = Renderer(adapter=ADAPTER)
    d = {"render": {"width": 8, "height": 8}, "lights": [{"position": [1, 1, 1, 0]}],
         "meshes": [{"primitive": "cube"}]}
    first = r.render(d)
    scene = r.memo.scene(d)
    prepared = prepare(scene)
    assert isinstance(scene, Scene) and r.memo.plan(prepared) is r.memo.plan(prepared)
    d["lights"][0]["diffuse"] = [1, 0, 0]  # edited in place: another text, another scene
    red = r.render(d)
    assert red.color[..., 1].max() < first.color[..., 1].max()
    for k in range(memo.MAX_PARSED + 5):
        r.render({**d, "render": {"width": 8, "height": 8 + k}})
    assert len(r.memo.parsed) <= memo.MAX_PARSED
    assert r.memo.parsed.nbytes <= memo.PARSED_BYTES
    big = {**d, "meshes": [{"vertices": [[0, 0, 0]] * (memo.MAX_INLINE_ROWS + 1),
                             "faces": [[0, 0, 0]]}]}
    assert memo._text(big) is None


def test_a_scene_list_edited_in_place_is_not_served_a_stale_plan():
    """Scenes are frozen models, but their lists are Python lists: an append, a removal or a
    replaced item between two renders of the same Scene object gives a new plan."""
    r = Renderer(adapter=ADAPTER)
    scene = Scene.parse({"render": {"width": 16, "height": 16},
                         "lights": [{"position": [0, 0, 1, 0], "diffuse": [0.2, 0.2, 0.2]}],
                         "meshes": [{"primitive": "cube"}]})
    dim = r.render(scene).color
    scene.lights.append(scene.lights[0].model_copy(update={"diffuse": (1.0, 1.0, 1.0, 1.0)}))
    bright = r.render(scene)
    assert bright.info["lights"] == 2 and bright.color[..., :3].mean() > dim[..., :3].mean()
    scene.meshes.clear()
    assert r.render(scene).info["triangles"] == 0
    d = {"render": {"width": 16, "height": 16}, "lights": [{"position": [0, 0, 1, 0]}],
         "camera": {"eye": [0, 0, 5]}, "meshes": [{"primitive": "cube"}]}
    first = r.render(d)
    assert first.scene is r.memo.scene(d)  # the Image's scene is the one d parsed to
    first.scene.meshes.clear()
    assert r.memo.scene(d) is d  # edited since: parsed again
    assert r.render(d).info["triangles"] == first.info["triangles"] > 0  # d as written


def test_inline_mesh_keys_are_kept_within_their_byte_budget(monkeypatch):
    """assets.prepared keeps inline meshes' content keys by Mesh object, so it holds the Meshes'
    arrays: a byte budget on what it holds; a mesh bigger than the budget is not kept."""
    from wgpu_shade.assets import prepared as meshes
    from wgpu_shade.memory import LruCache

    keys = LruCache("inline_mesh_keys", 4096, 4096, lambda e: e[1])
    monkeypatch.setattr(meshes, "_INLINE_KEYS", keys)
    r = Renderer(adapter=ADAPTER)
    tri = {"faces": [[0, 1, 2]], "vertices": [[0, 0, 0], [1, 0, 0], [0, 1, 0]]}
    small = [{**tri, "vertices": [[k, 0, 0], [k + 1, 0, 0], [k, 1, 0]]} for k in range(60)]
    big = {"faces": [[0, 1, 2]] * 200, "vertices": [[0, 0, 0], [1, 0, 0], [0, 1, 0]] * 100}
    r.render({"render": {"width": 8, "height": 8}, "meshes": [*small, big]})
    assert 0 < keys.nbytes <= 4096 and keys.evictions > 0
    big_bytes = meshes._held_bytes(r.memo.scene({"render": {"width": 8, "height": 8},
                                                 "meshes": [*small, big]}).meshes[-1])
    assert big_bytes > 4096 and all(e[1] < big_bytes for e in keys.values())  # big not kept
