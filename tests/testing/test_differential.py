"""The differential harness in CI: a fixed-seed sample of random scenes and edit sequences
(wgpu_shade.testing.differential) through a long-lived Renderer with small budgets, a
long-lived service worker (a real `wgpu-shade serve`) and a long-lived batch worker; every frame
equals a fresh Renderer's, bit for bit.  The soak (benchmarks/soak.py, docs/benchmarks/soak.md)
runs the same for thousands of frames."""

from __future__ import annotations

import io
import json

import numpy as np
import pytest
from PIL import Image as PILImage

import wgpu_shade
from wgpu_shade.testing import differential as D
from wgpu_shade.testing import scenes

from ..service.test_http import cli_server

SEED = 2024
# segments each test plays (12 frames each, about 0.3 s a frame with the fresh renders)
SAMPLE = {"renderer": 8, "service": 3, "batch": 3}


@pytest.mark.parametrize("profile", list(D.PROFILES))
def test_long_lived_renderer_draws_what_a_fresh_one_draws(profile):
    tally = D.Tally()
    draw = D.kept(profile)
    for seg in range(SAMPLE["renderer"]):
        diff = D.play(list(D.segment(SEED, seg)), draw, tally, reference_every=5,
                      where=f"{SEED}:{seg}")
        assert diff is None, (diff.what, [s.describe()[:400] for s in diff.steps])
    assert tally.frames >= 0.8 * SAMPLE["renderer"] * D.STEPS_PER_SEGMENT
    assert len(tally.modes) >= 4  # the sample spans modes, not one
    assert tally.reference_checked >= 2, tally
    memory = draw.__self__.memory  # (the tiny budget evicted, every frame, across caches)
    if profile == "tiny_memory":
        assert memory.evictions >= tally.frames, (memory.evictions, tally.frames)
        assert memory.nbytes <= 3 * (1 << 20)  # what the last frame drew with, no more


@pytest.mark.parametrize("runs", ["copies", "many"])
def test_instanced_runs_long_lived_draw_what_a_fresh_one_draws(runs):
    """Scenes with a run of copies of one primitive (one instanced draw: records and, past the
    uniform array's 256 materials, front materials fetched as instance attributes), then edits
    of them, through a long-lived Renderer whose every cache evicts (tiny_memory)."""
    import random

    tally = D.Tally()
    draw = D.kept("tiny_memory")
    for seg in range(2):
        rng = random.Random(f"{SEED}:{runs}:{seg}")
        text = json.dumps(scenes.random_scene(rng, runs))
        steps, scene = [D.Step(text)], wgpu_shade.Scene.parse(text)
        assert len(scene.meshes) >= (130 if runs == "many" else 2)
        for _ in range(D.STEPS_PER_SEGMENT - 1):
            steps.append(D.next_step(rng, scene))
            scene = D.applied(steps[-1], scene)
        diff = D.play(steps, draw, tally, reference_every=0, where=f"{runs}:{seg}")
        assert diff is None, (diff.what, [s.describe()[:400] for s in diff.steps])
    assert tally.frames >= D.STEPS_PER_SEGMENT


def _untextured(seg: int) -> list[str]:
    """A segment's scenes as JSON, for front ends that take JSON (no scene-relative files:
    the texture of a textured material is left out)."""
    out = []
    for text in D.texts(list(D.segment(SEED, seg))):
        d = json.loads(text)
        d.pop("base_dir", None)
        for m in d.get("materials", {}).values():
            m.pop("diffuse_texture", None)
        out.append(json.dumps(d))
    return out


def _pixels(png: bytes) -> np.ndarray:
    return np.asarray(PILImage.open(io.BytesIO(png)).convert("RGBA"))


def test_long_lived_service_worker_draws_what_a_fresh_renderer_draws(tmp_path):
    with cli_server(tmp_path, "--workers", "1") as srv, srv.client() as c:
        for seg in range(SAMPLE["service"]):
            for k, text in enumerate(_untextured(seg)):
                r = c.post("/render", content=text, headers={"content-type": "application/json"})
                want = D._outcome(D.fresh, text)
                if not isinstance(want, wgpu_shade.Image):
                    assert r.status_code == 422, (seg, k, want, r.text)
                    continue
                assert r.status_code == 200, (seg, k, r.text)
                assert np.array_equal(_pixels(r.content), want.color), (seg, k, text[:300])


def test_long_lived_batch_worker_draws_what_a_fresh_renderer_draws(tmp_path):
    lines = [t for seg in range(SAMPLE["batch"]) for t in _untextured(seg)]
    src = tmp_path / "seq.jsonl"
    src.write_text("\n".join(lines) + "\n")
    summary = wgpu_shade.batch(src, tmp_path / "out", workers=1)  # one warm worker, in order
    rows = {r["input"]: r for r in summary.rows}
    assert len(rows) == len(lines)
    for k, text in enumerate(lines):
        row = rows[f"{src}:{k + 1}"]
        want = D._outcome(D.fresh, text)
        if not isinstance(want, wgpu_shade.Image):
            assert row["status"] != "ok", (k, want)
            continue
        assert row["status"] == "ok", row
        got = _pixels((tmp_path / "out" / row["output"]).read_bytes())
        assert np.array_equal(got, want.color), (k, text[:300])


def test_generator_covers_the_schema():
    """Over the CI sample's seeds: every transparency mode, shading, interpolation, light kind
    and attenuation form, and every clip plane."""
    import random

    seen: dict[str, set] = {k: set() for k in ("mode", "shading", "interp", "att", "kind")}
    for seg in range(200):
        s = scenes.random_scene(random.Random(f"{SEED}:{seg}"))
        r = s["render"]
        seen["mode"].add(r["transparency"].split(":")[0])
        seen["shading"].add(r["shading"])
        seen["interp"].add(r["interpolation"])
        for light in s["lights"]:
            seen["kind"].add("directional" if light["position"][3] == 0 else
                             "spot" if "spot_direction" in light else "point")
            seen["att"].add(light.get("attenuation"))
    assert seen["mode"] == set(wgpu_shade.scene.TRANSPARENCY_MODES)
    assert seen["shading"] == {"flat", "gouraud", "phong"} and len(seen["interp"]) == 2
    assert seen["kind"] == {"directional", "point", "spot"}
    assert set(wgpu_shade.scene.ATTENUATION_FORMS) <= seen["att"]


def test_shrink_keeps_only_what_the_difference_needs():
    """The shrinker on a made-up difference that needs one earlier step and one light."""
    full = {"lights": [{"position": [0, 0, 1, 0]}] * 3, "meshes": [{"primitive": "cube"}] * 3,
            "render": {"width": 8, "shading": "flat"}}
    steps = [D.Step(json.dumps(full)) for _ in range(6)]
    steps[2] = D.Step(json.dumps({"marker": 1}))

    def reproduces(s: list) -> bool:
        return (any("marker" in x.scene for x in s[:-1])
                and len(json.loads(s[-1].scene).get("lights", [])) >= 1)

    small = D.shrink(D.Difference(steps, "made up"), reproduces)
    assert [json.loads(s.scene) for s in small.steps] == [
        {"marker": 1}, {"lights": [{"position": [0, 0, 1, 0]}], "meshes": [{"primitive": "cube"}],
                        "render": {}}]


def test_soak_finding_orthographic_depth_range_is_left_out_of_the_reference_check():
    """Seed 24, segment 252, step 5 of the soak: an orthographic camera with far = 5e5 (reversed
    Z, linear depth) cannot tell a cube face from a sphere 0.03 behind it in f32; the GPU and the
    float64 reference picked different surfaces at one pixel (194 LSB).  Depth precision, not a
    renderer defect: such frames are checked long-lived against fresh only."""
    text = D.texts(list(D.segment(24, 252)))[5]
    scene = wgpu_shade.Scene.parse(text)
    assert D.depth_limited(scene) and D.mode_key(scene) == "depth_range"
    assert D.TOLERANCE["depth_range"] is None
    assert not D.depth_limited(scene.set("camera.far", 50.0))
