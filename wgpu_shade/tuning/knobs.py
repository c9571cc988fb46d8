"""The knobs the tuner turns: approximations only (how a scene is evaluated), never the model the
scene asks for (specular model, viewer model, lights, materials).  A knob writes one dotted scene
path (``render.shading``; ``meshes.*.subdivisions`` sets every tessellated primitive); its values
go from the least faithful to the most faithful, the last being what the truth renders with."""

from __future__ import annotations

import copy
import json
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from ..scene import Scene
from ..scene.edit import assign

TESSELLATED = ("sphere", "torus", "plane")  # the primitives with a ``subdivisions``
TRUTH_SUBDIVISIONS = 5  # the finest tessellation judged against (icosphere: 20,480 triangles)
TRUTH_BINS = 81  # spectral truth: 5 nm bins, the resolution of the CIE tables the bins integrate
SPECTRAL_STEPS = (4, 8, 16, 32)
PEEL_STEPS = (2, 4, 8, 16)


@dataclass(frozen=True)
class Knob:
    name: str  # what the tables and --knobs call it
    path: str  # the dotted scene path it writes
    values: tuple  # least faithful first; the last is the truth's

    @property
    def truth(self) -> Any:
        return self.values[-1]

    def rank(self, value: Any) -> int:
        """How faithful ``value`` is: its place in ``values``."""
        return self.values.index(value)


def shading() -> Knob:
    return Knob("shading", "render.shading", ("flat", "gouraud", "phong"))


def msaa() -> Knob:
    return Knob("msaa", "render.msaa", (1, 4))


def tessellation(truth_subdivisions: int = TRUTH_SUBDIVISIONS) -> Knob:
    return Knob("tessellation", "meshes.*.subdivisions", tuple(range(1, truth_subdivisions + 1)))


def precision() -> Knob:
    return Knob("precision", "render.precision", ("f16", "f32", "f64"))


def transparency() -> Knob:
    """The modes of scene.TRANSPARENCY_MODES, read now (a mode added there is tuned), in its
    order: peel at PEEL_STEPS layers, exact last (the truth), none left out (no blending is
    another look, not an approximation of the truth)."""
    from .. import scene  # the package's attribute at call time, not a copy made at import

    approx = [m for m in scene.TRANSPARENCY_MODES if m not in ("none", "exact")]
    values = [v for m in approx for v in ([f"peel:{n}" for n in PEEL_STEPS] if m == "peel"
                                          else [m])]
    return Knob("transparency", "render.transparency", (*values, "exact"))


def spectral(own_bins: int, truth_bins: int = TRUTH_BINS) -> Knob:
    steps = sorted({n for n in (*SPECTRAL_STEPS, own_bins) if n < truth_bins} | {truth_bins})
    return Knob("spectral", "render.color", tuple(f"spectral:{n}" for n in steps))


def interpolation() -> Knob:
    return Knob("interpolation", "render.interpolation", ("screen", "perspective"))


def shadows() -> Knob:
    """tune --truth physical: every light's shadow map off or on (the first step toward
    light transport; the truth has shadows)."""
    return Knob("shadows", "lights.*.shadow", ("off", "on"))


def ambient(own: tuple, fitted: tuple) -> Knob:
    """tune --truth physical: the scene's global ambient, or the one fitted to the truth in
    closed form (truth.fit: the ambient term as the stand-in for indirect light)."""
    return Knob("ambient", "light_model.ambient", (own, fitted))


KNOB_NAMES = ("shading", "msaa", "tessellation", "precision", "transparency", "spectral",
              "interpolation", "shadows", "ambient")


def applicable(scene: Scene, transparent: bool, truth_subdivisions: int = TRUTH_SUBDIVISIONS,
               truth_bins: int = TRUTH_BINS) -> list[Knob]:
    """The knobs that change something in ``scene``: msaa unless it has transparent meshes
    (the order-independent modes need 1 sample), tessellation where it has a sphere, torus or
    plane, transparency where it has transparent meshes (and asks for a mode other than
    ``none``, the draw-order blending of the gl profile), spectral bins where it renders
    spectrally."""
    out = [shading()]
    if not transparent:
        out.append(msaa())
    if any(m.primitive in TESSELLATED for m in scene.meshes):
        out.append(tessellation(truth_subdivisions))
    out.append(precision())
    if transparent and scene.transparency != "none":
        out.append(transparency())
    if scene.render.spectral_bins:
        out.append(spectral(scene.render.spectral_bins, truth_bins))
    out.append(interpolation())
    return out


def select(knobs: list[Knob], names: list[str] | None = None,
           fixed: list[str] | None = None) -> list[Knob]:
    """The knobs to vary: ``names`` (default all applicable) less ``fixed``; an unknown name
    is a ValueError listing the names."""
    for n in [*(names or []), *(fixed or [])]:
        if n not in KNOB_NAMES:
            raise ValueError(f"knobs: unknown knob {n!r} (one of {', '.join(KNOB_NAMES)})")
    keep = [k for k in knobs if (names is None or k.name in names) and k.name not in (fixed or [])]
    if not keep:
        raise ValueError("knobs: nothing left to vary in this scene (its knobs: "
                         + ", ".join(k.name for k in knobs) + ")")
    return keep


def own_value(scene: Scene, knob: Knob) -> Any:
    """What ``scene`` itself sets ``knob`` to."""
    r = scene.render
    if knob.name == "tessellation":  # the finest of its primitives (their defaults: 3, 3, 0)
        s = max(m.subdivisions if m.subdivisions is not None else
                (0 if m.primitive == "plane" else 3)
                for m in scene.meshes if m.primitive in TESSELLATED)
        return min(max(s, knob.values[0]), knob.values[-1])
    if knob.name == "transparency":
        return str(scene.transparency)
    if knob.name == "shadows":
        return "on" if scene.has_shadows else "off"
    if knob.name == "ambient":
        return knob.values[0]
    return {"shading": r.shading, "msaa": r.msaa, "precision": r.precision,
            "spectral": r.color, "interpolation": r.interpolation}[knob.name]


# -- applying settings ------------------------------------------------------------------------
def scene_data(scene: Scene | dict | str | Path) -> tuple[dict, str | None]:
    """The scene as a JSON-able dict (a file or a dict as written, a Scene as set) and the
    folder its relative file names are relative to."""
    if isinstance(scene, Scene):
        return json.loads(scene.model_dump_json(exclude_unset=True)), scene.base_dir
    if isinstance(scene, dict):
        return copy.deepcopy(scene), scene.get("base_dir")
    parsed = Scene.parse(scene)  # a path or JSON text: its errors are SceneErrors
    text = scene if isinstance(scene, str) and scene.lstrip().startswith("{") else None
    data = json.loads(text) if text else json.loads(Path(scene).read_text())
    return data, parsed.base_dir


def set_path(data: dict, path: str, value: Any) -> dict:
    """``data`` (a scene dict) with ``value`` at the dotted ``path``, through the scene's one
    dotted-path writer (:func:`wgpu_shade.scene.edit.assign`).  ``meshes.*.subdivisions`` sets
    every sphere, torus and plane; ``render.color`` is left alone on an rgb scene (spectral bins
    mean nothing there), so one choice can be applied to every scene of a batch."""
    if path == "lights.*.shadow":  # ("off" / "on": the map's defaults)
        for light in data.get("lights", []):
            if isinstance(light, dict):
                light["shadow"] = True if value == "on" else None
        return data
    if path == "meshes.*.subdivisions":
        for m in data.get("meshes", []):
            if m.get("primitive") in TESSELLATED:
                m["subdivisions"] = value
        return data
    if path == "render.color" and data.get("render", {}).get("color", "rgb") == "rgb":
        return data
    return assign(data, None, path, value)  # the knobs' paths are the schema's; it checks them


def apply_to_dict(scene: Scene | dict | str | Path, settings: dict[str, Any]) -> dict:
    """The scene as a JSON-able dict with ``settings`` (dotted path -> value) written in."""
    data, base_dir = scene_data(scene)
    for path, value in settings.items():
        data = set_path(data, path, value)
    if base_dir is not None and "base_dir" not in data:
        data["base_dir"] = str(base_dir)
    return data


def apply_settings(scene: Scene | dict | str | Path, settings: dict[str, Any]) -> Scene:
    """``scene`` with the tuner's choice (dotted path -> value) applied, validated."""
    return Scene.parse(apply_to_dict(scene, settings))


def most_demanding(choices: list[dict[str, Any]]) -> dict[str, Any]:
    """One choice for several scenes: each path at the most faithful value any of them chose
    (for ``batch --tune-sample K``)."""
    order = {k.path: k for k in (shading(), msaa(), tessellation(8), precision(),
                                 transparency(), spectral(405, 405), interpolation())}
    out: dict[str, Any] = {}
    for choice in choices:
        for path, v in choice.items():
            k = order.get(path)
            if path not in out:
                out[path] = v
            elif k is not None and path == "render.color":
                out[path] = max(out[path], v, key=lambda c: int(c.split(":")[1]))
            elif k is not None and path == "render.transparency":
                out[path] = max(out[path], v, key=_transparency_rank)
            elif k is not None:
                out[path] = max(out[path], v, key=k.rank)
    return out


def _transparency_rank(mode: str) -> float:
    if mode == "exact":
        return float("inf")
    if mode.startswith("peel:"):
        return 1 + int(mode.split(":")[1])
    return {"sorted": 0, "weighted": 0.5}.get(mode, -1)
