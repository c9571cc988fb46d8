"""Writes khr_lights.gltf: a 2×2 plane (z = 0, facing +z, 12×12 cells) lit by one light of each
KHR_lights_punctual type, two of them under a translated, rotated parent node (so the node
hierarchy matters).  Run from this folder: python make_khr_lights.py"""

import base64
import json
import math

import numpy as np

n = 12
g = np.linspace(-1, 1, n + 1)
xx, yy = np.meshgrid(g, g)
pos = np.stack([xx.ravel(), yy.ravel(), np.zeros(xx.size)], 1).astype(np.float32)
nor = np.tile(np.float32([0, 0, 1]), (len(pos), 1))
idx = []
for r in range(n):
    for c in range(n):
        a = r * (n + 1) + c
        idx += [a, a + 1, a + n + 2, a, a + n + 2, a + n + 1]
idx = np.asarray(idx, np.uint16)
blob = pos.tobytes() + nor.tobytes() + idx.tobytes()
half = math.sqrt(0.5)
doc = {
    "asset": {"version": "2.0", "generator": "wgpu-shade tests/data/make_khr_lights.py"},
    "extensionsUsed": ["KHR_lights_punctual"],
    "extensions": {"KHR_lights_punctual": {"lights": [
        {"type": "point", "color": [1.0, 0.4, 0.3], "intensity": 1.5, "range": 1.4},
        {"type": "spot", "color": [0.3, 0.6, 1.0], "intensity": 3.0,
         "spot": {"innerConeAngle": math.radians(12), "outerConeAngle": math.radians(30)}},
        {"type": "directional", "color": [0.9, 0.9, 0.6], "intensity": 0.6},
    ]}},
    "scene": 0,
    "scenes": [{"nodes": [0, 1, 2]}],
    "nodes": [
        {"name": "plane", "mesh": 0},
        {"name": "rig", "translation": [0.0, 0.0, 0.5], "rotation": [0.0, 0.0, half, half],
         "children": [3, 4]},
        # directional: rotated 40 degrees about x, so it shines down its -z, tilted towards -y
        {"name": "sun", "rotation": [math.sin(math.radians(20)), 0.0, 0.0,
                                     math.cos(math.radians(20))],
         "extensions": {"KHR_lights_punctual": {"light": 2}}},
        {"name": "bulb", "translation": [0.5, 0.0, 0.1],
         "extensions": {"KHR_lights_punctual": {"light": 0}}},
        {"name": "spot", "translation": [-0.3, 0.4, 0.7],
         "extensions": {"KHR_lights_punctual": {"light": 1}}},
    ],
    "meshes": [{"primitives": [{"attributes": {"POSITION": 0, "NORMAL": 1}, "indices": 2}]}],
    "accessors": [
        {"bufferView": 0, "componentType": 5126, "count": len(pos), "type": "VEC3",
         "min": pos.min(0).tolist(), "max": pos.max(0).tolist()},
        {"bufferView": 1, "componentType": 5126, "count": len(nor), "type": "VEC3"},
        {"bufferView": 2, "componentType": 5123, "count": len(idx), "type": "SCALAR"},
    ],
    "bufferViews": [
        {"buffer": 0, "byteOffset": 0, "byteLength": pos.nbytes},
        {"buffer": 0, "byteOffset": pos.nbytes, "byteLength": nor.nbytes},
        {"buffer": 0, "byteOffset": pos.nbytes + nor.nbytes, "byteLength": idx.nbytes},
    ],
    "buffers": [{"byteLength": len(blob), "uri": "data:application/octet-stream;base64,"
                 + base64.b64encode(blob).decode()}],
}
with open("khr_lights.gltf", "w") as f:
    json.dump(doc, f, indent=1)
