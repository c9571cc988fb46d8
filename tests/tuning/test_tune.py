"""wgpu_shade.tune and `wgpu-shade tune`: the cheapest settings within an error budget, measured
on the scene against the float64 reference at the most faithful settings.  Small images (64-128
px), a few knobs a test where the test is about one of them, so the runs stay short; each
choice's error is recomputed here from a fresh render and a fresh reference."""

from __future__ import annotations

import json
import sys

import numpy as np
import pytest
from PIL import Image as PILImage

import wgpu_shade
from tests.oit_scenes import cyclic
from wgpu_shade import Scene, render_reference
from wgpu_shade.cli import main
from wgpu_shade.tuning import (
    Budget,
    Candidate,
    TuneError,
    TuneResult,
    apply_settings,
    apply_to_dict,
    most_demanding,
    parse_budget,
)
from wgpu_shade.tuning.knobs import shading
from wgpu_shade.tuning.plot import pareto_plot

# the deterministic cost model (api.estimated_frame_s): choices that no load on the machine changes
QUIET = {"log": lambda _msg: None, "clock": "model"}


def sphere_scene(size: int, subdivisions: int, specular: float, shininess: float,
                 **render) -> dict:
    """One sphere under one point light, filling most of the frame (a silhouette all round)."""
    return {
        "camera": {"eye": [0, 0, 3], "fovy": 45},
        "render": {"width": size, "height": size, "output": "linear", **render},
        "lights": [{"position": [-2, 2, 3, 1], "diffuse": [1, 1, 1],
                    "specular": [1, 1, 1]}],
        "materials": {"m": {"ambient": [0.1, 0.1, 0.1], "diffuse": [0.8, 0.6, 0.5],
                            "specular": [specular] * 3, "shininess": shininess}},
        "meshes": [{"primitive": "sphere", "subdivisions": subdivisions, "material": "m"}],
    }


def rmse(a: np.ndarray, b: np.ndarray) -> float:
    d = a[..., :3].astype(np.float64) - b[..., :3].astype(np.float64)
    return float(np.sqrt(np.mean(d ** 2)))


def truth_of(scene: dict, **render) -> np.ndarray:
    """The float64 reference of ``scene`` at the given most faithful settings."""
    s = json.loads(json.dumps(scene))
    s["render"].update(render)
    return render_reference(s).color


def by_values(result: TuneResult, **values) -> list[Candidate]:
    return [c for c in result.candidates
            if all(c.values.get(k) == v for k, v in values.items())]


def test_diffuse_fine_sphere_chooses_gouraud_not_phong(renderer):
    scene = sphere_scene(128, 4, specular=0.0, shininess=1)  # asks for phong (the default)
    r = wgpu_shade.tune(scene, max_rmse=1.0, knobs=["shading", "msaa", "tessellation"],
                        truth_subdivisions=4, frames=3, renderer=renderer, **QUIET)
    assert r.settings["render.shading"] in ("gouraud", "flat"), r.text()
    assert r.chosen.within and r.chosen.rmse_lsb <= 1.0
    # per-fragment Phong would have met the budget too: the choice was a choice
    assert any(c.within for c in by_values(r, shading="phong")), r.text()
    # its error, recomputed: the tuned scene on the GPU against a fresh truth
    img = renderer.render(r.apply()).color
    truth = truth_of(scene, shading="phong", msaa=4)
    assert rmse(img, truth) <= 1.0
    assert img[..., :3].std() > 20  # a lit sphere, not an empty frame


def test_shiny_coarse_sphere_needs_phong_or_finer_tessellation(renderer):
    scene = sphere_scene(128, 2, specular=0.9, shininess=100, shading="gouraud")
    r = wgpu_shade.tune(scene, max_rmse=1.0, knobs=["shading", "msaa", "tessellation"],
                        truth_subdivisions=4, frames=3, renderer=renderer, **QUIET)
    v = r.chosen.values
    assert v["shading"] == "phong" or v["tessellation"] > 2, r.text()
    # the scene as written (Gouraud on 320 triangles) is far over the budget, antialiased or not
    assert all(not c.within for c in by_values(r, shading="gouraud", tessellation=2))
    img = renderer.render(r.apply()).color
    for m in scene["meshes"]:  # the truth's tessellation
        m["subdivisions"] = 4
    truth = truth_of(scene, shading="phong", msaa=4)
    assert rmse(img, truth) <= 1.0 and r.chosen.rmse_lsb <= 1.0


def test_cyclic_transparency_refuses_sorted_and_weighted(renderer):
    scene = cyclic(96, "sorted")  # three quads with no back-to-front order
    r = wgpu_shade.tune(scene, max_rmse=1.0, max_flip=0.02, knobs=["transparency"],
                        frames=3, renderer=renderer, **QUIET)
    assert " FLIP " in r.table().splitlines()[0] and r.chosen.flip <= 0.02
    for mode in ("sorted", "weighted"):
        (c,) = by_values(r, transparency=mode)
        assert c.ok and not c.within and c.rmse_lsb > 1.0 and c.flip > 0.02, r.text()
    mode = r.settings["render.transparency"]
    assert mode == "exact" or mode.startswith("peel:"), r.text()
    if mode.startswith("peel:"):  # the smallest N that fits
        n = int(mode.split(":")[1])
        assert all(not c.within for c in r.candidates
                   if c.values["transparency"].startswith("peel:")
                   and int(c.values["transparency"].split(":")[1]) < n), r.text()
    img = renderer.render(r.apply()).color
    assert rmse(img, truth_of(scene, transparency="exact")) <= 1.0


def test_impossible_budget_names_the_best_error(renderer):
    # msaa stays 1 (not varied) while the truth has 4 exact samples: the silhouette's
    # aliasing keeps every candidate above RMSE 0
    scene = sphere_scene(64, 3, specular=0.5, shininess=20)
    with pytest.raises(TuneError) as e:
        wgpu_shade.tune(scene, max_rmse=0.0, knobs=["shading"], truth_subdivisions=3,
                        renderer=renderer, **QUIET)
    res = e.value.result
    assert res.chosen is None and res.settings == {}
    best = min(c.rmse_lsb for c in res.candidates if c.ok)
    assert best > 0 and not any(c.within for c in res.candidates)
    msg = str(e.value)
    assert "no candidate meets the budget" in msg and "best error reached" in msg
    assert f"RMSE {best:.2f}" in msg, msg


def test_time_budget_most_accurate_within_the_time_or_none(renderer):
    scene = sphere_scene(64, 3, specular=0.5, shininess=20)
    r = wgpu_shade.tune(scene, time_budget_ms=1e6, knobs=["shading", "msaa"],
                        truth_subdivisions=3, frames=3, renderer=renderer, **QUIET)
    ok = [c for c in r.candidates if c.ok]
    assert r.chosen.rmse_lsb == min(c.rmse_lsb for c in ok)
    assert r.settings["render.msaa"] == 4  # the most accurate has 4 samples, as the truth
    # a tighter budget (3x the fastest, room for the other load on the machine between the
    # runs): the most accurate of the candidates it measured within it
    fastest = min(ok, key=lambda c: c.ms)
    mid = 3 * fastest.ms
    r2 = wgpu_shade.tune(scene, time_budget_ms=mid, knobs=["shading", "msaa"],
                         truth_subdivisions=3, frames=3, renderer=renderer, **QUIET)
    inside = [c for c in r2.candidates if c.ok and c.ms <= mid]
    assert r2.chosen.ms <= mid
    assert r2.chosen.rmse_lsb == min(c.rmse_lsb for c in inside)
    with pytest.raises(TuneError, match="no candidate fits the time budget of 0.001 ms"):
        wgpu_shade.tune(scene, time_budget_ms=0.001, knobs=["shading"], truth_subdivisions=3,
                        renderer=renderer, **QUIET)


def test_reduced_size_is_checked_at_full_size(renderer):
    scene = sphere_scene(128, 3, specular=0.5, shininess=20)
    r = wgpu_shade.tune(scene, max_rmse=2.0, knobs=["shading", "msaa"], tune_size=64,
                        truth_subdivisions=3, frames=3, renderer=renderer, **QUIET)
    assert r.tune_size in ((64, 64), (128, 128))  # 128: it failed at full size, tuned there
    assert r.full_size == (128, 128) and r.full_check is not None
    assert any("full size" in n for n in r.notes), r.notes
    img = renderer.render(r.apply()).color
    assert rmse(img, truth_of(scene, shading="phong", msaa=4)) <= 2.0


def test_candidate_limit_stops_the_search_and_says_so(renderer):
    scene = sphere_scene(64, 3, specular=0.5, shininess=20)
    r = wgpu_shade.tune(scene, max_rmse=200.0, max_candidates=3, truth_subdivisions=3,
                        renderer=renderer, **QUIET)
    assert len(r.candidates) == 3
    assert any("candidate limit (3" in n for n in r.notes)


def test_bad_arguments_name_the_argument():
    scene = sphere_scene(64, 3, specular=0.5, shininess=20)
    with pytest.raises(ValueError, match="max_rmse: must be a number >= 0"):
        wgpu_shade.tune(scene, max_rmse=-1)
    with pytest.raises(ValueError, match="give a budget"):
        wgpu_shade.tune(scene)
    with pytest.raises(ValueError, match=r"tune_size: must be an integer in 16\.\.16384"):
        wgpu_shade.tune(scene, max_rmse=1, tune_size=2)
    with pytest.raises(ValueError, match="knobs: unknown knob 'specular'"):
        wgpu_shade.tune(scene, max_rmse=1, knobs=["specular"], **QUIET)
    with pytest.raises(ValueError, match="--tune: expected NAME=VALUE"):
        parse_budget("rmse=1")


def test_cli_writes_the_tuned_scene_json_and_plot(tmp_path, capsys):
    src = tmp_path / "cyclic.json"
    src.write_text(json.dumps(cyclic(64, "sorted")))
    out, png, js = tmp_path / "tuned.json", tmp_path / "pareto.png", tmp_path / "run.json"
    rc = main(["tune", str(src), "--max-rmse", "1", "--knobs", "transparency", "-q",
               "-o", str(out), "--plot", str(png), "--json", str(js)])
    printed = capsys.readouterr().out
    assert rc == 0, printed
    assert "chosen:" in printed and "| sorted |" in printed and "over" in printed
    run = json.loads(js.read_text())
    tuned = json.loads(out.read_text())
    assert tuned["render"]["transparency"] == run["settings"]["render.transparency"]
    assert "base_dir" not in tuned  # written next to the scene: nothing to resolve
    assert len(run["candidates"]) >= 7 and run["clock"] in ("cpu", "wall")
    Scene.parse(out)  # a valid scene
    plot = np.asarray(PILImage.open(png).convert("RGB"))
    assert plot.shape[0] > 300 and plot.std() > 10
    # red (over) and green (within) markers are both drawn
    assert ((plot[..., 0] > 180) & (plot[..., 1] < 120)).sum() > 20
    assert ((plot[..., 1] > 120) & (plot[..., 0] < 80)).sum() > 20


def test_cli_impossible_budget_exits_1_and_writes_nothing(tmp_path, capsys):
    src = tmp_path / "s.json"
    src.write_text(json.dumps(sphere_scene(64, 2, specular=0.5, shininess=20)))
    out = tmp_path / "tuned.json"
    rc = main(["tune", str(src), "--max-rmse", "0", "--knobs", "shading", "-q",
               "--truth-subdivisions", "2", "-o", str(out)])
    err = capsys.readouterr().err
    assert rc == 1 and "best error reached" in err and not out.exists()
    with pytest.raises(SystemExit) as e:
        main(["tune", str(src), "--max-rmse", "-1"])
    assert e.value.code == 2 and "must be >= 0" in capsys.readouterr().err


def test_plot_without_matplotlib_is_a_clear_error(monkeypatch, tmp_path):
    c = Candidate({"shading": "phong"}, {"render.shading": "phong"}, ms=1.0, max_lsb=3,
                  rmse_lsb=0.5, within=True)
    r = TuneResult({}, Budget(max_rmse=1.0), [shading()], [c], c, (64, 64), (64, 64))
    monkeypatch.setitem(sys.modules, "matplotlib", None)  # as if the bench extra were absent
    with pytest.raises(RuntimeError, match=r"needs matplotlib: pip install 'wgpu-shade\[bench\]'"):
        pareto_plot(r, tmp_path / "p.png")


def test_settings_apply_to_any_scene_and_merge():
    scene = {"render": {"width": 32, "height": 32},
             "meshes": [{"primitive": "sphere"}, {"primitive": "cube"},
                        {"primitive": "plane", "subdivisions": 1}]}
    choice = {"render.shading": "gouraud", "render.msaa": 4, "meshes.*.subdivisions": 2,
              "render.color": "spectral:16"}
    s = apply_settings(scene, choice)
    assert s.render.shading == "gouraud" and s.render.msaa == 4
    assert [m.subdivisions for m in s.meshes] == [2, None, 2]  # the cube has none
    assert s.render.color == "rgb"  # bins mean nothing to an rgb scene: left alone
    spectral = apply_to_dict({**scene, "render": {"color": "spectral:8"}}, choice)
    assert spectral["render"]["color"] == "spectral:16"
    assert scene["render"] == {"width": 32, "height": 32}  # the input is not modified
    merged = most_demanding([
        {"render.shading": "gouraud", "render.transparency": "peel:8", "render.msaa": 1},
        {"render.shading": "flat", "render.transparency": "peel:4", "render.msaa": 4},
        {"render.shading": "phong", "render.transparency": "weighted"},
    ])
    assert merged == {"render.shading": "phong", "render.transparency": "peel:8",
                      "render.msaa": 4}
    assert most_demanding([{"render.transparency": "peel:16"},
                           {"render.transparency": "exact"}])["render.transparency"] == "exact"
    assert parse_budget("max-rmse=1, max-error=8") == {"max_rmse": 1.0, "max_error": 8.0}


def test_the_scene_keeps_its_geometry_and_one_truth_is_kept(renderer, monkeypatch):
    """Tessellation is varied only when asked for (a figure's subdivisions 1 stays 1); the
    truth is computed once a scene and size and reused by a second tune of the same scene;
    each time comes with its spread (min, median, max of its frames)."""
    from wgpu_shade.tuning import measure

    measure.TRUTHS.clear()
    made = []
    real = measure.render_reference
    monkeypatch.setattr(measure, "render_reference", lambda s: made.append(s) or real(s))
    scene = sphere_scene(96, 1, specular=0.5, shininess=20)
    r = wgpu_shade.tune(scene, max_rmse=40.0, frames=3, renderer=renderer,
                        log=lambda _m: None, clock="wall")
    assert "tessellation" not in [k.name for k in r.knobs]
    assert not any("subdivisions" in p for p in r.settings)
    assert [m.subdivisions for m in Scene.parse(r.apply()).meshes] == [1]
    assert [m.subdivisions for m in made[0].meshes] == [1]  # the truth: the same geometry
    assert len(made) == 1  # 96 px: tuned at the full size, one truth
    wgpu_shade.tune(scene, max_rmse=40.0, frames=3, renderer=renderer, log=lambda _m: None,
                    clock="wall")
    assert len(made) == 1  # the same scene again: its truth is kept
    lo, mid, hi = r.chosen.spread()
    assert lo <= mid <= hi and mid == r.chosen.ms and len(r.chosen.frames_ms) >= 3
    assert "ms min–max" in r.table() and r.summary()["chosen"]["ms_min_median_max"][1] == \
        round(r.chosen.ms, 3)
