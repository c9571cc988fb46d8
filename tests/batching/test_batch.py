"""wgpu-shade batch on the local executor: real spawned workers with real lavapipe devices;
images compared byte for byte with Renderer.render of each scene; a real worker killed; a real
batch process killed and resumed."""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import threading
import time
from pathlib import Path

import numpy as np
import pytest

import wgpu_shade
from wgpu_shade import Scene, SceneError, cli
from wgpu_shade.batching import Limits, LocalExecutor, UsageError
from wgpu_shade.batching.manifest import Manifest, sha256_file
from wgpu_shade.encode import encode
from wgpu_shade.scene.edit import parse_assignment, split_values

from ..batch_scenes import BAD, SIZE, scene, write_twelve

ROOT = Path(__file__).resolve().parents[2]


def rows(out: Path) -> dict[str, dict]:
    return Manifest(out).load()


def expected_png(renderer, path_or_scene) -> bytes:
    s = Scene.parse(path_or_scene)
    return encode(renderer.render(s), "png", s.output)


# -- the dotted paths ------------------------------------------------------------------------

def test_scene_set_returns_a_new_validated_scene():
    base = Scene.parse(scene(10, "phong", 0.5))
    s = base.set("materials.m.shininess", 40).set("render.shading", "flat")
    assert (s.materials["m"].shininess, s.render.shading) == (40, "flat")
    assert (base.materials["m"].shininess, base.render.shading) == (10, "phong")  # unchanged
    assert s.set("lights.0.position", [0, 1, 0, 0]).lights[0].position == (0, 1, 0, 0)
    assert base.set("fog.mode", "linear").fog.mode == "linear"  # a None field takes new keys
    with pytest.raises(SceneError, match=r"render.shading: Input should be 'flat'"):
        base.set("render.shading", "bogus")
    with pytest.raises(SceneError, match=r"materials: no field 'q' \(allowed: m\)"):
        base.set("materials.q.shininess", 1)
    with pytest.raises(SceneError, match=r"lights: index '3' out of range \(allowed range 0..0\)"):
        base.set("lights.3.position", [0, 0, 1, 0])
    with pytest.raises(SceneError, match=r"render.width is a value"):
        base.set("render.width.x", 1)


def test_set_values_are_json_split_at_top_level_commas():
    assert parse_assignment("materials.m.shininess=3,10.5") == ("materials.m.shininess", [3, 10.5])
    assert parse_assignment("render.shading=flat, phong")[1] == ["flat", "phong"]
    assert parse_assignment("lights.0.position=[1,1,2,0],[0,1,0,0]")[1] == [[1, 1, 2, 0],
                                                                           [0, 1, 0, 0]]
    assert parse_assignment('x="a,b",true,null')[1] == ["a,b", True, None]
    assert split_values('{"a":[1,2]},3') == ['{"a":[1,2]}', "3"]
    for bad in ("render.shading", "=1", "a..b=1", "a=1,,2"):
        with pytest.raises(ValueError):
            parse_assignment(bad)


def test_render_set_is_scene_set(renderer, tmp_path):
    src = tmp_path / "s.json"
    src.write_text(json.dumps(scene(10, "phong", 0.5)))
    out = tmp_path / "o.png"
    assert cli.main(["render", str(src), "-o", str(out), "--set", "materials.m.shininess=80",
                     "--set", "render.shading=flat"]) == 0
    want = Scene.parse(src).set("materials.m.shininess", 80).set("render.shading", "flat")
    assert out.read_bytes() == expected_png(renderer, want)
    assert out.read_bytes() != expected_png(renderer, src)
    assert cli.main(["render", str(src), "-o", str(out), "--set", "render.nope=1"]) == 2
    assert cli.main(["render", str(src), "-o", str(out), "--set", "render.width=8,16"]) == 2


# -- the batch ---------------------------------------------------------------------------------

def check_twelve(renderer, paths: list[Path], out: Path) -> dict[str, dict]:
    """11 ok rows whose files are Renderer.render's bytes, one error row naming the field."""
    got = rows(out)
    assert sorted(got) == sorted(p.stem for p in paths)
    assert [n for n, r in got.items() if r["status"] != "ok"] == [BAD]
    assert got[BAD]["error"].startswith("invalid scene:\n  render.shading:"), got[BAD]["error"]
    assert got[BAD]["output"] is None and not (out / f"{BAD}.png").exists()
    for p in paths:
        if p.stem == BAD:
            continue
        r = got[p.stem]
        data = (out / r["output"]).read_bytes()
        assert data == expected_png(renderer, p), p.stem
        assert r["sha256"] == sha256_file(out / r["output"]) and r["attempts"] >= 1
        assert r["variant"] and r["worker"] and r["ms"] > 0
    assert len({(out / got[p.stem]["output"]).read_bytes() for p in paths
                if p.stem != BAD}) == 11  # eleven different images
    return got


def test_local_batch_of_twelve_one_invalid(renderer, tmp_path):
    paths = write_twelve(tmp_path / "scenes")
    out = tmp_path / "out"
    code = cli.main(["batch", str(tmp_path / "scenes"), "-o", str(out), "--workers", "2", "-q"])
    assert code == 1
    got = check_twelve(renderer, paths, out)
    assert len({r["worker"] for r in got.values() if r["status"] == "ok"}) == 2  # both worked
    assert sorted(p.name for p in out.iterdir()) == sorted(
        [f"{p.stem}.png" for p in paths if p.stem != BAD] + ["index.html", "manifest.jsonl"])


def test_sweep_grid_names_values_count(renderer, tmp_path):
    base = tmp_path / "base.json"
    base.write_text(json.dumps(scene(10, "phong", 0.5)))
    out = tmp_path / "out"
    s = wgpu_shade.batch(base, out, sets=["materials.m.shininess=3,160",
                                          "render.shading=flat,gouraud,phong"], workers=0)
    assert s.exit_code == 0 and s.rendered == 6 and len(s.rows) == 6
    names = [r["name"] for r in s.rows]
    assert names == [f"base_shininess-{v}_shading-{sh}"  # short: the recipe is in "values"
                     for v in (3, 160) for sh in ("flat", "gouraud", "phong")]
    assert [r["values"] for r in s.rows] == [
        {"materials.m.shininess": v, "render.shading": sh}
        for v in (3, 160) for sh in ("flat", "gouraud", "phong")]
    for r in s.rows:
        want = Scene.parse(base)
        for path, value in r["values"].items():
            want = want.set(path, value)
        assert (out / r["output"]).read_bytes() == expected_png(renderer, want), r["name"]
    assert len({(out / r["output"]).read_bytes() for r in s.rows}) == 6
    sheet = (out / "index.html").read_text()  # the contact sheet: a grid by the swept values
    assert sheet.count("<img ") == 6 and sheet.count("<tr>") == 3  # a header row, 2 lines
    assert "render.shading = gouraud" in sheet and "materials.m.shininess = 160" in sheet


def test_formats_and_single_value_set(renderer, tmp_path):
    base = tmp_path / "base.json"
    base.write_text(json.dumps(scene(10, "phong", 0.5)))
    out = tmp_path / "out"
    s = wgpu_shade.batch([base], out, sets=["render.width=48"], format="depth", workers=0)
    (row,) = s.rows
    assert row["name"] == "base" and row["values"] == {"render.width": 48}  # not in the name
    depth = np.load(out / "base.npy")
    want = renderer.render(Scene.parse(base).set("render.width", 48).set("render.depth", True))
    assert depth.shape == (SIZE, 48) and np.array_equal(depth, want.depth)
    assert 0 < (depth < 1).mean() < 1  # the sphere, and background around it


def test_usage_errors_exit_2(tmp_path, capsys):
    good = tmp_path / "s.json"
    good.write_text(json.dumps(scene(10, "phong", 0.5)))
    for argv, says in ((["nowhere.json"], "no such file"),
                       ([str(good), "--set", "render.shading"], "PATH=VALUE"),
                       ([str(good), "--set", "a=1", "--set", "a=2"], "given twice"),
                       ([str(tmp_path / "*.txt")], "no scene files"),
                       ([str(good), "--workers", "-1"], "allowed range 0..")):
        assert cli.main(["batch", *argv, "-o", str(tmp_path / "o"), "-q"]) == 2, argv
        assert says in capsys.readouterr().err, argv
    with pytest.raises(UsageError, match="over the limit of 3"):
        wgpu_shade.batching.sweep.items([None] * 2, [("a", [1, 2])], max_items=3)


def test_item_timeout_is_an_error_row(tmp_path):
    base = tmp_path / "base.json"
    base.write_text(json.dumps(scene(10, "phong", 0.5)))
    s = wgpu_shade.batch(base, tmp_path / "out", workers=0,
                         limits=Limits(item_timeout_s=1e-9))
    assert s.exit_code == 1 and s.rows[0]["error"].startswith("timeout: render stopped")


def test_manifest_tolerates_a_torn_last_line(tmp_path):
    m = Manifest(tmp_path)
    m.append({"name": "a", "status": "ok"})
    m.close()
    with m.path.open("a") as f:
        f.write('{"name": "b", "sta')  # a kill in the middle of a row
    assert list(m.load()) == ["a"]
    m.append({"name": "c", "status": "ok"})
    m.close()
    assert [json.loads(x)["name"] for x in m.path.read_text().splitlines()] == ["a", "c"]


def run_in_thread(fn):
    box: dict = {}
    t = threading.Thread(target=lambda: box.update(result=fn()), daemon=True)
    t.start()
    return t, box


def wait_for(cond, timeout: float, what: str) -> None:
    deadline = time.monotonic() + timeout
    while not cond():
        assert time.monotonic() < deadline, f"timed out after {timeout} s waiting for {what}"
        time.sleep(0.01)


def test_a_killed_worker_is_replaced_and_its_item_retried(renderer, tmp_path):
    base = tmp_path / "base.json"
    base.write_text(json.dumps(scene(10, "phong", 0.5, size=256, lights=8)))  # ~70 ms each
    out = tmp_path / "out"
    ex = LocalExecutor(2)
    sets = ["materials.m.shininess=" + ",".join(str(v) for v in range(2, 26, 2))]  # 12 items
    t, box = run_in_thread(lambda: wgpu_shade.batch(base, out, sets=sets, executor=ex))
    wait_for(lambda: len(rows(out)) >= 2, 180, "two rows")
    victim = ex.pids()[0]
    os.kill(victim, signal.SIGKILL)
    t.join(180)
    assert not t.is_alive()
    s = box["result"]
    assert s.exit_code == 0 and s.rendered == 12, [r["error"] for r in s.rows]
    assert ex.replaced >= 1 and s.max_in_flight <= 2
    assert max(r["attempts"] for r in s.rows) == 2  # the item the victim held
    assert victim not in {int(r["worker"].rsplit(":", 1)[1]) for r in s.rows
                          if r["attempts"] == 2}
    for r in s.rows:
        want = Scene.parse(base).set("materials.m.shininess", r["values"]
                                     ["materials.m.shininess"])
        assert (out / r["output"]).read_bytes() == expected_png(renderer, want)


def test_resume_after_a_killed_batch_renders_the_rest_once(renderer, tmp_path):
    base = tmp_path / "base.json"
    base.write_text(json.dumps(scene(10, "phong", 0.5)))
    out = tmp_path / "out"
    argv = [sys.executable, "-m", "wgpu_shade.cli", "batch", str(base), "-o", str(out), "-q",
            "--workers", "1", "--set", "materials.m.shininess=" + ",".join(
                str(v) for v in range(2, 34, 2))]  # 16 images
    env = {**os.environ, "PYTHONPATH": str(ROOT)}
    proc = subprocess.Popen(argv, env=env, start_new_session=True)
    try:
        wait_for(lambda: sum(r["status"] == "ok" for r in rows(out).values()) >= 4, 180,
                 "four images")
    finally:
        os.killpg(proc.pid, signal.SIGKILL)  # the driver and its worker, mid-batch
        proc.wait(30)
    first = rows(out)
    assert 4 <= len(first) < 16
    for r in first.values():  # whatever the kill left is whole, and its row's hash is right
        assert sha256_file(out / r["output"]) == r["sha256"]
    (out / first[next(iter(first))]["output"]).unlink()  # one file lost since: rendered again
    again = subprocess.run(argv, env=env, timeout=300)
    assert again.returncode == 0
    final = rows(out)
    assert len(final) == 16 and all(r["status"] == "ok" for r in final.values())
    lines = (out / "manifest.jsonl").read_text().splitlines()
    assert len(lines) == 16  # compacted: one row an image
    redone = {n for n, r in final.items() if first.get(n) != r}
    assert redone == set(final) - set(first) | {next(iter(first))}  # nothing rendered twice
    pngs = sorted(p.name for p in out.glob("*.png"))
    assert pngs == sorted(r["output"] for r in final.values()) and not list(out.glob(".*"))
    for r in final.values():
        assert sha256_file(out / r["output"]) == r["sha256"]
    r = final["base_shininess-30"]
    want = Scene.parse(base).set("materials.m.shininess", 30)
    assert (out / r["output"]).read_bytes() == expected_png(renderer, want)


def test_a_hung_worker_is_killed_at_the_hard_deadline(tmp_path):
    base = tmp_path / "base.json"
    base.write_text(json.dumps(scene(10, "phong", 0.5, size=256, lights=8)))
    out = tmp_path / "out"
    limits = Limits(item_timeout_s=10.0, kill_grace_s=1.0)  # first renders compile: ~3-5 s
    ex = LocalExecutor(1, limits)
    sets = ["materials.m.shininess=" + ",".join(str(v) for v in range(2, 26, 2))]  # 12 items
    t, box = run_in_thread(lambda: wgpu_shade.batch(base, out, sets=sets, executor=ex,
                                                    limits=limits))
    wait_for(lambda: len(rows(out)) >= 1, 180, "a row")
    (victim,) = ex.pids()
    os.kill(victim, signal.SIGSTOP)  # alive, and silent: only the deadline can tell
    t0 = time.monotonic()
    wait_for(lambda: ex.replaced >= 1, 60, "the hung worker replaced")
    assert time.monotonic() - t0 < limits.hard_deadline_s() + 5
    t.join(180)
    s = box["result"]
    assert s.exit_code == 0 and s.rendered == 12, [r["error"] for r in s.rows]
    assert [r["attempts"] for r in s.rows].count(2) == 1
    with pytest.raises(ProcessLookupError):  # killed, not left stopped
        os.kill(victim, 0)


# -- batch --tune (issue 17): the tuner's choice made once, applied to every scene ------------

def tune_scene(light_x: float) -> dict:
    """A dull, finely tessellated sphere: Gouraud (or flat) is within RMSE 1 of the truth."""
    return {"camera": {"eye": [0, 0, 3], "fovy": 45},
            "render": {"width": 64, "height": 64, "output": "linear"},
            "lights": [{"position": [light_x, 2, 3, 1], "diffuse": [1, 1, 1],
                        "specular": [1, 1, 1]}],
            "materials": {"m": {"ambient": [0.1, 0.1, 0.1], "diffuse": [0.8, 0.6, 0.5],
                                "specular": [0, 0, 0], "shininess": 1}},
            "meshes": [{"primitive": "sphere", "subdivisions": 4, "material": "m"}]}


def test_batch_tune_applies_one_choice_to_every_scene(tmp_path, renderer):
    from wgpu_shade.tuning import apply_settings

    folder = tmp_path / "scenes"
    folder.mkdir()
    for i, x in enumerate((-2, 0, 2)):
        (folder / f"s{i}.json").write_text(json.dumps(tune_scene(x)))
    out = tmp_path / "out"
    budget = {"max_rmse": 1.0, "knobs": ["shading", "msaa", "tessellation"],
              "truth_subdivisions": 4, "frames": 3, "tune_size": 64,
              "clock": "model"}  # a deterministic cost: the choice holds on a loaded machine
    s = wgpu_shade.batch(folder, out, workers=0, tune=budget, tune_sample=2)
    assert s.exit_code == 0 and s.rendered == 3
    report = json.loads((out / "tune.json").read_text())
    choice = report["settings"]
    assert choice["render.shading"] in ("gouraud", "flat"), report  # not the scene's phong
    assert sorted(report["scenes"]) == ["s0", "s1"]  # the sample: the first two scenes
    for name, row in rows(out).items():
        assert row["tuned"]["settings"] == choice
        tuned = apply_settings(folder / f"{name}.json", choice)
        assert (out / row["output"]).read_bytes() == expected_png(renderer, tuned), name
    # a rerun with the same budget renders nothing; the choice is in each row's recipe
    again = wgpu_shade.batch(folder, out, workers=0, tune=budget, tune_sample=2)
    assert again.rendered == 0 and again.skipped == 3


def test_batch_tune_usage_errors_exit_2(tmp_path):
    base = tmp_path / "s.json"
    base.write_text(json.dumps(tune_scene(0)))
    for tune in (["--tune", "max-rmse=x"], ["--tune", "speed=1"],
                 ["--tune", "max-rmse=1", "--tune-sample", "0"]):
        argv = ["batch", str(base), "-o", str(tmp_path / "o"), "-q", *tune]
        assert cli.main(argv) == 2, tune
    assert not (tmp_path / "o" / "manifest.jsonl").exists()
