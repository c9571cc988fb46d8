"""Scenes the batch tests share: a dozen tiny (64 x 64) scene files, one of them invalid."""

from __future__ import annotations

import json
from pathlib import Path

SIZE = 64
BAD = "s06"  # render.shading: "bogus"


def scene(shininess: float, shading: str, color: float, size: int = SIZE,
          lights: int = 1) -> dict:
    """A lit sphere; ``size`` and ``lights`` make it slower to render (the fault tests)."""
    return {"render": {"width": size, "height": size, "shading": shading},
            "camera": {"eye": [0, 0, 4]},
            "lights": [{"position": [1, 1, 2 + i, 0]} for i in range(lights)],
            "materials": {"m": {"diffuse": [color, 0.3, 1 - color, 1], "specular": [1, 1, 1, 1],
                                "shininess": shininess}},
            "meshes": [{"primitive": "sphere", "subdivisions": 2, "material": "m"}]}


def write_twelve(folder: Path) -> list[Path]:
    """s00..s11: shininess, shading and colour varied; s06 has an unknown shading."""
    folder.mkdir(parents=True, exist_ok=True)
    paths = []
    for i in range(12):
        data = scene(4 + 10 * i, ("flat", "gouraud", "phong")[i % 3], i / 11)
        if f"s{i:02d}" == BAD:
            data["render"]["shading"] = "bogus"
        p = folder / f"s{i:02d}.json"
        p.write_text(json.dumps(data))
        paths.append(p)
    return paths
