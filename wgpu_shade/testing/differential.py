"""Differential testing of a long-lived renderer, the way compilers and databases earn trust
(Csmith, SQLite): random scenes (testing.scenes) and random sequences of edits run through one
renderer whose cache budgets are forced small, so every cache evicts while the run goes on;
every frame must equal, bit for bit, the same scene drawn by a fresh Renderer, and a sample of
frames is checked against the float64 reference within a tolerance per mode (:data:`TOLERANCE`).

A run is made of segments: each starts from a new random scene, drawn from ``(seed, segment)``
alone, and goes on by edits, so a run resumes at any segment and a segment replays by itself.
A difference is shrunk (:func:`shrink`) to the fewest steps and scene parts that still show it.

The renderer under test is any ``draw(step_scene) -> Image``: a Renderer (:func:`kept`), a
service worker over HTTP, a batch worker (tests/testing/test_differential.py)."""

from __future__ import annotations

import gc
import json
import random
from collections.abc import Callable, Iterator
from dataclasses import dataclass, field

import numpy as np

from ..api import Image, Renderer, render_reference
from ..scene import Light, Material, Mesh, Scene
from . import scenes

STEPS_PER_SEGMENT = 12
# the long-lived renderers' budgets, a segment each in turn: every cache small, so each evicts
# within a segment; and small module and memo caches under the default pipeline budget, so
# pipelines outlive what they were built from (a stale key shows only then)
SMALL = {"max_cached_meshes": 2, "mesh_cache_bytes": 64 << 10, "max_cached_textures": 1,
         "texture_cache_bytes": 1 << 20, "max_pipelines": 3, "target_cache_bytes": 1 << 20,
         "max_specialized_modules": 1, "max_memo_entries": 1}
PROFILES: dict[str, dict] = {"small": SMALL,
                             "outliving": {"max_specialized_modules": 1, "max_memo_entries": 1,
                                           "max_cached_meshes": 1},
                             # the one memory budget forced tiny: every frame evicts across all
                             # the device caches (a pipeline alone is over it), in its LRU order
                             "tiny_memory": {"memory_bytes": 1 << 20}}

# Reference check: (LSB, share): at most ``share`` of the pixels both renderers see the same
# surface on (depth within 1e-4; centres within 1/256 px of an edge of the visible triangle left
# out, within EDGE_PX_MSAA under msaa) may differ by more than LSB.  msaa's share: a sample can
# see an occluder's edge that the visible triangle's edge distance does not know of.  textured:
# lavapipe filters texels with 8-bit weights (4 LSB seen by the soak, seed 24 segment 302).
# None: the mode's error has no fixed bound (weighted blending; sorted on cyclic overlaps;
# peel:N short of the depth complexity; f16 arithmetic; a depth range the f32 depth buffer
# cannot resolve, see depth_limited), measured by its own error measure elsewhere
# (docs/guides/transparency.md, docs/guides/precision.md), not here.
EDGE_PX_MSAA = 0.75
DEPTH_RANGE = 1e4  # see depth_limited
TOLERANCE: dict[str, tuple[int, float] | None] = {
    "f32": (2, 0.0), "f64": (2, 0.0), "exact": (2, 0.0), "spectral": (3, 0.0),
    "textured": (4, 0.0), "msaa": (2, 0.01),
    "f16": None, "weighted": None, "sorted": None, "peel": None, "depth_range": None}


# -- steps ---------------------------------------------------------------------------------
@dataclass
class Step:
    """One frame: a whole scene as JSON text (``scene``), or an edit made in place (``inplace``:
    a name of :data:`IN_PLACE` and its argument) on the Scene the previous frame's Image holds,
    as a user editing ``Image.scene`` would."""

    scene: str | None = None
    inplace: tuple[str, str] | None = None

    def describe(self) -> str:
        return self.scene if self.scene is not None else f"in place: {self.inplace}"


def _drop_light(s: Scene, _arg: str) -> None:
    if s.lights:
        s.lights.pop()


def _add_light(s: Scene, arg: str) -> None:
    if len(s.lights) < 8:
        s.lights.append(Light.model_validate_json(arg))


def _replace_light(s: Scene, arg: str) -> None:
    if s.lights:
        s.lights[0] = Light.model_validate_json(arg)


def _replace_material(s: Scene, arg: str) -> None:
    if s.materials:
        s.materials[next(iter(s.materials))] = Material.model_validate_json(arg)


def _drop_mesh(s: Scene, _arg: str) -> None:
    if len(s.meshes) > 1:
        s.meshes.pop()


def _add_mesh(s: Scene, arg: str) -> None:
    s.meshes.append(Mesh.model_validate_json(arg))


# in-place edits of a Scene's lists and dict (its models are frozen; its containers are not)
IN_PLACE: dict[str, Callable[[Scene, str], None]] = {
    "drop_light": _drop_light, "add_light": _add_light, "replace_light": _replace_light,
    "replace_material": _replace_material, "drop_mesh": _drop_mesh, "add_mesh": _add_mesh}


def _slider(rng: random.Random, s: Scene) -> dict:
    """A value change as a slider makes it: one number moved a little."""
    choices = [("camera.eye", list(s.camera.eye), 0.2)]
    if s.lights:
        k = rng.randrange(len(s.lights))
        choices += [(f"lights.{k}.diffuse", list(s.lights[k].diffuse or (1, 1, 1, 1)), 0.05),
                    (f"lights.{k}.position", list(s.lights[k].position), 0.2)]
    name = next(iter(s.materials), None)
    if name is not None:
        m = s.materials[name]
        choices += [(f"materials.{name}.diffuse", list(m.diffuse), 0.05),
                    (f"materials.{name}.shininess", m.shininess, 4.0)]
    path, value, step = rng.choice(choices)
    if isinstance(value, list):
        i = rng.randrange(3)
        value[i] = round(min(max(value[i] + rng.uniform(-step, step), 0.0), 1.0)
                         if "diffuse" in path else value[i] + rng.uniform(-step, step), 4)
    else:
        value = round(max(value + rng.uniform(-step, step), 0.0), 3)
    return {path: value}


def _option(rng: random.Random, s: Scene) -> dict:
    """One render option changed (the transparency mode held to what msaa allows)."""
    r = scenes.render_settings(rng)
    key = rng.choice(["shading", "interpolation", "specular", "specialize", "precision",
                      "cull", "output", "width", "profile"])
    return {f"render.{key}": r[key]}


def next_step(rng: random.Random, scene: Scene, sliding: bool = False) -> Step:
    """A random edit of ``scene``: a slider, an option, an add or removal (through
    Scene.update, which makes a new Scene), or an in-place edit of the rendered Scene;
    ``sliding``: sliders only, as an explorer's user drags one."""
    kind = "slider" if sliding else rng.choices(
        ["slider", "option", "add", "remove", "inplace"], [5, 2, 1, 1, 2])[0]
    if kind == "inplace":
        name = rng.choice(list(IN_PLACE))
        arg = {"add_light": lambda: json.dumps(scenes.light(rng)),
               "replace_light": lambda: json.dumps(scenes.light(rng)),
               "replace_material": lambda: json.dumps(scenes.material(rng, False, False, False)),
               "add_mesh": lambda: json.dumps(scenes.mesh(rng, list(scene.materials)))
               }.get(name, lambda: "")()
        return Step(inplace=(name, arg))
    if kind == "slider":
        return Step(scene.update(_slider(rng, scene)).model_dump_json(exclude_unset=True))
    if kind == "option":
        try:
            return Step(scene.update(_option(rng, scene)).model_dump_json(exclude_unset=True))
        except ValueError:  # (an option the scene's others refuse: a slider instead)
            return Step(scene.update(_slider(rng, scene)).model_dump_json(exclude_unset=True))
    d = scene.model_dump(mode="json", exclude_unset=True)
    if kind == "add":
        d["lights"] = d.get("lights", [])[:7] + [scenes.light(rng)]
    elif d.get("lights"):
        d["lights"].pop(rng.randrange(len(d["lights"])))
    return Step(json.dumps(d))


def segment(seed: int, index: int, steps: int = STEPS_PER_SEGMENT) -> Iterator[Step]:
    """The steps of segment ``index`` of run ``seed``: a new random scene, then edits of it
    (every third segment: sliders only)."""
    rng = random.Random(f"{seed}:{index}")
    text = json.dumps(scenes.random_scene(rng))
    yield Step(text)
    scene = Scene.parse(text)
    for _ in range(steps - 1):
        step = next_step(rng, scene, sliding=index % 3 == 2)
        scene = applied(step, scene)
        yield step


def texts(steps: list[Step]) -> list[str]:
    """Each step's scene as JSON text, the in-place edits applied (what a front end that takes
    JSON, the service or a batch, is sent for the same sequence)."""
    out, scene = [], Scene()
    for step in steps:
        scene = applied(step, scene)
        out.append(scene.model_dump_json(exclude_unset=True))
    return out


def applied(step: Step, scene: Scene) -> Scene:
    """The scene after ``step``: its own, or a copy of ``scene`` with the in-place edit made
    (``scene`` itself stays as it was)."""
    if step.scene is not None:
        return Scene.parse(step.scene)
    edited = scene.model_copy(deep=True)
    IN_PLACE[step.inplace[0]](edited, step.inplace[1])
    return edited


# -- running ----------------------------------------------------------------------------------
@dataclass
class Difference:
    """A frame the renderer under test drew otherwise than a fresh one (or than the reference,
    over its tolerance): the steps that led to it, the last one the frame."""

    steps: list[Step]
    what: str
    where: str = ""  # seed:segment:step

    def to_json(self) -> dict:
        return {"where": self.where, "what": self.what,
                "steps": [{"scene": s.scene} if s.scene is not None
                          else {"inplace": list(s.inplace)} for s in self.steps]}


@dataclass
class Tally:
    frames: int = 0
    reference_checked: int = 0
    reference_skipped: int = 0
    refused: int = 0  # frames both renderers refused alike (an edit the schema does not take)
    modes: dict[str, int] = field(default_factory=dict)  # frames per mode key
    worst: dict[str, int] = field(default_factory=dict)  # largest reference LSB per mode


def kept(profile: str = "small") -> Callable[[Scene], Image]:
    """A long-lived Renderer with the budgets of PROFILES[profile] as the ``draw`` under test;
    it draws Scenes (their identity matters to its memo) and JSON texts."""
    return Renderer(**PROFILES[profile]).render


def fresh(scene: Scene | str) -> Image:
    """The scene drawn by a Renderer made for it (what every frame must equal)."""
    text = scene if isinstance(scene, str) else scene.model_dump_json(exclude_unset=True)
    return Renderer().render(text)


def identical(a: Image, b: Image) -> str:
    """'' when the two images are bit for bit the same (colour, HDR, depth), else what differs."""
    for name in ("color", "hdr", "depth"):
        x, y = getattr(a, name), getattr(b, name)
        if (x is None) != (y is None):
            return f"{name}: one image has it, the other not"
        if x is not None and not np.array_equal(x, y, equal_nan=True):
            n = int((x != y).reshape(x.shape[0], x.shape[1], -1).any(-1).sum())
            err = np.abs(x.astype(np.float64) - y.astype(np.float64)).max()
            return f"{name}: {n} pixels differ, by up to {err:g}"
    return ""


def mode_key(scene: Scene) -> str:
    """The tolerance-table key a scene is checked under (its least exact feature first)."""
    r = scene.render
    t = scene.transparency.mode
    if r.precision == "f16":
        return "f16"
    if depth_limited(scene):
        return "depth_range"
    if t in ("weighted", "sorted", "peel"):
        return t
    if r.spectral_bins:
        return "spectral"
    if any(m.diffuse_texture or m.alpha_texture or m.alpha_mode == "mask"
           for m in _materials(scene)):
        return "textured"
    if r.msaa > 1:
        return "msaa"
    return "exact" if t == "exact" else r.precision


def depth_limited(scene: Scene) -> bool:
    """Whether the f32 depth buffer cannot tell apart surfaces a few hundredths apart: an
    orthographic camera over a depth range of more than 1e4 (its depth is linear; reversed-Z
    does not help it), or a perspective one with far/near over 1e4 without reversed-Z.  Found
    by the soak (seed 24, segment 252): a cube face and a sphere 0.03 apart at far = 5e5, the
    GPU's depth test picked the other surface than the float64 reference (194 LSB)."""
    cam = scene.camera
    if cam.projection == "orthographic":
        return cam.far - cam.near > DEPTH_RANGE
    return not scene.reversed_z and cam.far / cam.near > DEPTH_RANGE


def _materials(scene: Scene) -> list[Material]:
    """The materials the meshes draw with."""
    return [scene.material_of(m) for mesh in scene.meshes
            for m in (mesh.material, mesh.back_material or mesh.material)]


def reference_lsb(scene: Scene, img: Image) -> tuple[int, np.ndarray] | None:
    """The largest difference, in LSB, of ``img`` (rendered with depth) from the float64
    reference on the pixels both see the same surface on, and those differences; None if
    there are no such pixels."""
    ref = render_reference(scene)
    depth = img.depth
    mask = (ref.info["mesh_id"] >= 0) & (depth < 1.0) & (np.abs(depth - ref.depth) < 1e-4)
    # the GPU snaps vertices to 1/256 pixel: a centre that near an edge may be the other
    # triangle's (whose plane gives it another colour: flat shading, a sharp highlight); under
    # msaa a pixel's samples see both sides of an edge near its centre
    mask &= ref.info["edge_distance"] >= (EDGE_PX_MSAA if scene.render.msaa > 1 else 1 / 256)
    if not mask.any():
        return None
    diff = np.abs(img.color.astype(int) - ref.color.astype(int)).max(-1)[mask]
    return int(diff.max()), diff


def play(steps: list[Step], draw: Callable[[Scene], Image], tally: Tally | None = None,
         reference_every: int = 0, where: str = "") -> Difference | None:
    """Run ``steps`` through ``draw``, one after another as a long-lived user would (an
    in-place step edits the Scene the previous frame's Image holds), then draw each frame's
    scene with a fresh renderer; the first frame that differs (or, every
    ``reference_every``-th frame, is off the reference beyond TOLERANCE), or None."""
    last: Image | None = None
    drawn: list[tuple[str, Image]] = []
    for step in steps:
        gc.collect()  # what died is gone before the frame: a reused id() would show
        if step.scene is not None:
            scene = Scene.parse(step.scene)
        else:
            scene = last.scene if last is not None and last.scene is not None else Scene()
            IN_PLACE[step.inplace[0]](scene, step.inplace[1])
        text = scene.model_dump_json(exclude_unset=True)  # (as it is now)
        last = _outcome(draw, scene)
        drawn.append((text, last))
        last = last if isinstance(last, Image) else None
    for k, (text, img) in enumerate(drawn):
        want = _outcome(fresh, text)
        what = (identical(img, want) if isinstance(img, Image) and isinstance(want, Image)
                else "" if img == want else f"outcomes: {img!r} against {want!r}")
        if what:
            return Difference(steps[:k + 1], f"long-lived vs fresh: {what}", f"{where}:{k}")
        if tally is not None and not isinstance(img, Image):
            tally.refused += 1
        elif tally is not None:
            tally.frames += 1
            scene = Scene.parse(text)
            key = mode_key(scene)
            tally.modes[key] = tally.modes.get(key, 0) + 1
            if reference_every and tally.frames % reference_every == 0:
                what = _reference(scene, tally)
                if what:
                    return Difference([Step(text)], what, f"{where}:{k}")
    return None


def _outcome(draw: Callable, scene: Scene | str) -> Image | str:
    """The image, or the error a scene is refused with (which both renderers must agree on)."""
    try:
        return draw(scene)
    except ValueError as e:  # SceneError and pydantic's: a refusal, named
        return f"{type(e).__name__}: {e}"


def _reference(scene: Scene, tally: Tally) -> str:
    key = mode_key(scene)
    tol = TOLERANCE[key]
    if tol is None:
        tally.reference_skipped += 1
        return ""
    s = scene.model_copy(update={"render": scene.render.model_copy(update={"depth": True})})
    got = reference_lsb(s, fresh(s))
    tally.reference_checked += 1
    if got is None:
        return ""
    lsb, diff = got
    tally.worst[key] = max(tally.worst.get(key, 0), lsb)
    max_lsb, share = tol
    over = float(np.mean(diff > max_lsb))
    return "" if over <= share else (f"reference: {lsb} LSB, {100 * over:.2f}% of "
                                     f"{diff.size} pixels over {max_lsb} LSB ({key})")


# -- shrinking --------------------------------------------------------------------------------
def shrink(diff: Difference, reproduces: Callable[[list[Step]], bool],
           budget: int = 200) -> Difference:
    """The steps of ``diff`` made fewer (delta debugging over the steps before the last one),
    then the last scene made smaller (a light, a mesh, the fog, the light model or a render
    option left out at a time), while ``reproduces(steps)`` still holds; at most ``budget``
    tries."""
    steps, tries = list(diff.steps), 0
    chunk = max(1, (len(steps) - 1) // 2)
    while chunk >= 1 and tries < budget and len(steps) > 1:
        for lo in range(0, len(steps) - 1, chunk):
            trial = steps[:lo] + steps[min(lo + chunk, len(steps) - 1):]
            tries += 1
            if len(trial) < len(steps) and reproduces(trial):
                steps = trial
                break
        else:
            chunk //= 2
    while tries < budget and steps[-1].scene is not None:
        for cut in _scene_cuts(json.loads(steps[-1].scene)):
            tries += 1
            trial = steps[:-1] + [Step(json.dumps(cut))]
            if reproduces(trial):
                steps = trial
                break
            if tries >= budget:
                break
        else:
            break
    return Difference(steps, diff.what, diff.where)


def _scene_cuts(d: dict) -> Iterator[dict]:
    """The scene with one part left out: a light, a mesh (one stays), the fog, the light
    model, a render option."""
    def without(*path) -> dict:
        trial = json.loads(json.dumps(d))
        node = trial
        for key in path[:-1]:
            node = node[key]
        node.pop(path[-1])
        return trial

    for i in reversed(range(len(d.get("lights", [])))):
        yield without("lights", i)
    meshes = d.get("meshes", [])
    for i in reversed(range(len(meshes) if len(meshes) > 1 else 0)):
        yield without("meshes", i)
    for key in ("fog", "light_model"):
        if key in d:
            yield without(key)
    for key in d.get("render", {}):
        yield without("render", key)
