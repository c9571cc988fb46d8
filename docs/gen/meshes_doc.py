"""The example meshes' sizes and axes, measured with trimesh at build time (so the table is
the files' own), for the scene reference page."""

from __future__ import annotations

from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[2]
MESHES = ROOT / "examples" / "meshes"

# what the numbers alone do not say (checked against the files: see the notes)
AXES = {
    "spot.obj": "+y up (feet at y = −0.74), the body's length along z; no normals in the file",
    "teapot.obj": "+y up, base at y = 0; spout towards +x, handle towards −x",
    "CornellBox-Glossy.obj": "+y up, floor at y = 0, light in the ceiling at y = 1.59; the "
                             "open side faces +z (back wall at z = −1.04); 8 MTL materials",
    "AlphaBlendModeTest.glb": ("+y up; the plates stand in a row along x in the xy plane, "
                               "seen from +z"),
}


def measure(path: Path) -> tuple[int, np.ndarray]:
    """(triangles, bounds) of a mesh file, a glTF scene's node transforms applied."""
    import trimesh

    m = trimesh.load(path)
    if isinstance(m, trimesh.Scene):
        m = m.to_geometry() if hasattr(m, "to_geometry") else m.dump(concatenate=True)
    return len(m.faces), np.asarray(m.bounds)


def markdown() -> str:
    rows = ["## Example meshes {#example-meshes}", "",
            "`examples/meshes/` (attribution in `examples/meshes/SOURCES.md`), measured with "
            "trimesh when this page was built. Units are the files' own; a scene scales them "
            "with the mesh's [`transform`](#mesh-transform).", "",
            "| file | triangles | min (x, y, z) | max (x, y, z) | size | axes |",
            "|---|---:|---|---|---|---|"]
    for name, axes in AXES.items():
        n, b = measure(MESHES / name)
        b = np.where(np.abs(b) < 5e-3, 0.0, b)  # no −0.00
        fmt = lambda v: "(" + ", ".join(f"{x + 0.0:.2f}" for x in v) + ")"  # noqa: E731
        rows.append(f"| `{name}` | {n:,} | {fmt(b[0])} | {fmt(b[1])} | {fmt(b[1] - b[0])} | "
                    f"{axes} |")
    return "\n".join(rows) + "\n"
