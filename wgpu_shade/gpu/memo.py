"""What a renderer keeps between frames of one scene, so the Python of a repeated frame is a few
lookups: the Scene a dict or JSON text parses to (by the text's content: parsing is a pure
function of it) and the Plan of a Scene (by identity: Scenes are immutable values, edited by
``Scene.set`` / ``Scene.update`` into new ones).  Both have entry and byte budgets."""

from __future__ import annotations

import json
from collections.abc import Callable
from pathlib import Path

import numpy as np

from ..assets import Prepared
from ..memory import Held, LruCache, MiB
from ..plan import Plan, make_plan
from ..scene import Scene

MAX_PARSED = 16  # scene texts whose Scene is kept
PARSED_BYTES = 8 * MiB  # of their canonical JSON text (the key)
MAX_PLANS = 16  # Scenes whose Plan (and model matrices) are kept
MAX_KEY_CHARS = 1 << 20  # longer scene texts are not kept (one entry of the byte budget)
MAX_INLINE_ROWS = 4096  # dicts with more inline mesh rows are not written as JSON to find out


class SceneMemo:
    def __init__(self, max_parsed: int | None = MAX_PARSED,
                 parsed_bytes: int | None = PARSED_BYTES, max_plans: int | None = MAX_PLANS):
        self.parsed = LruCache("parsed_scenes", parsed_bytes, max_parsed,
                               lambda entry: len(entry[0]))
        self.plans = LruCache("plans", None, max_plans)

    def scene(self, data: Scene | dict | str | Path) -> Scene | dict | str | Path:
        """The Scene a dict or JSON text parses to, if it was parsed before; else ``data``
        (then parsed by the renderer and kept here by ``keep``)."""
        key = _text(data)
        hit = None if key is None else self.parsed.get(key)
        if hit is None or not _same(hit[2], _contents(hit[1])):  # (edited in place: parse again)
            return data
        return hit[1]

    def keep(self, data, scene: Scene) -> None:
        key = _text(data)
        if key is not None and scene is not data:
            self.parsed.put(key, (key, scene, _contents(scene)))

    def plan(self, prepared: Prepared) -> Plan:
        """make_plan(prepared), once for each prepared Scene object kept (and its lists'
        contents: a list edited in place is a new plan)."""
        scene = prepared.scene
        hit = self.plans.get(Held(scene))
        contents = _contents(scene)
        if hit is not None and _same(hit[1], contents):
            return hit[0]
        plan = make_plan(prepared)
        self.plans.put(Held(scene), (plan, contents))
        return plan

    def models(self, scene: Scene, meshes: list, make: Callable) -> list:
        """``make(scene, meshes)``, the model matrices, once for each Scene object and set of
        uploaded meshes (their centres are in the matrices); the same list object each time,
        so the draw records made from it need not be rebuilt (gpu.uniforms)."""
        key = ("models", Held(scene))
        uploaded = tuple(m.buffers for m in meshes)  # a re-upload makes new buffers (held)
        hit = self.plans.get(key)
        contents = _contents(scene)
        if hit is not None and _same(hit[0], uploaded) and _same(hit[2], contents):
            return hit[1]
        models = make(scene, meshes)
        self.plans.put(key, (uploaded, models, contents))
        return models


def _contents(scene: Scene) -> tuple:
    """What a Scene's mutable containers hold (its models are frozen, its arrays read-only,
    but ``scene.lights.append(...)`` is possible): the objects themselves, held by the entry
    (an id() would be reused once its object is gone), compared by identity (:func:`_same`)."""
    return (*scene.lights, None, *scene.meshes, None, *scene.materials,
            *scene.materials.values())


def _same(a: tuple, b: tuple) -> bool:
    """Two _contents (or tuples of buffers) hold the same objects, in order: a few microseconds
    (== would compare the models' fields)."""
    return len(a) == len(b) and all(x is y for x, y in zip(a, b, strict=True))


def _text(data) -> str | None:
    """The canonical text of a dict or JSON string scene; None for anything else (a Scene,
    a file path, a dict JSON cannot write) and for big ones (writing the JSON of a dict with
    large inline meshes would cost about what parsing it does)."""
    if isinstance(data, str) and data.lstrip().startswith("{"):
        return data if len(data) <= MAX_KEY_CHARS else None
    if isinstance(data, dict) and _inline_rows(data) <= MAX_INLINE_ROWS:
        try:
            text = json.dumps(data, sort_keys=True, separators=(",", ":"), default=_numpy)
        except (TypeError, ValueError):
            return None
        return text if len(text) <= MAX_KEY_CHARS else None
    return None


def _numpy(x):
    """numpy scalars and arrays in a scene dict, as JSON writes their values (exactly)."""
    if isinstance(x, np.generic | np.ndarray):
        return x.tolist()
    raise TypeError(type(x).__name__)


def _inline_rows(data: dict) -> int:
    meshes = data.get("meshes")
    if not isinstance(meshes, list):
        return 0
    rows = (m.get(k) for m in meshes if isinstance(m, dict)
            for k in ("vertices", "faces", "normals", "colors", "uvs", "polygons"))
    return sum(len(r) for r in rows if hasattr(r, "__len__"))
