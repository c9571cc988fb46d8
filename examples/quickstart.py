"""The Python API in a dozen lines: a scene as a dict, rendered on the GPU and by the float64
reference, compared, and saved.  Run: python examples/quickstart.py"""

import numpy as np

from wgpu_shade import Renderer
from wgpu_shade.reference import render_reference

scene = {
    "camera": {"eye": [0, 1.5, 5], "center": [0, 0, 0]},
    "render": {"width": 320, "height": 240, "shading": "phong", "specular": "blinn"},
    "lights": [{"position": [2, 3, 2, 1], "diffuse": [1, 0.9, 0.8], "quadratic_attenuation": 0.02},
               {"position": [0, 0, 1, 0], "diffuse": [0.2, 0.2, 0.3], "space": "camera"}],
    "materials": {"glass": {"diffuse": [0.3, 0.6, 1.0], "specular": [1, 1, 1], "shininess": 80,
                            "alpha": 0.4},
                  "clay": {"diffuse": [0.8, 0.4, 0.2], "shininess": 4}},
    "meshes": [{"primitive": "sphere", "subdivisions": 4, "material": "glass",
                "transform": {"translate": [0.5, 0, 0.5]}},
               {"primitive": "torus", "material": "clay",
                "transform": {"translate": [-0.6, 0, -0.5], "rotate": [60, 1, 0, 0]}}],
}

renderer = Renderer()  # keep it: pipelines and buffers are reused by later frames
img = renderer.render(scene)  # transparency: exact (the standard profile's default)
ref = render_reference(scene)
print(img.info["variant"], f"{img.info['ms']['total']:.1f} ms",
      "max |GPU - reference| =", int(np.abs(img.color.astype(int) - ref.color).max()), "LSB")
img.save("quickstart.png")
