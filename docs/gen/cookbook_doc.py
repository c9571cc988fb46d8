"""The cookbook: one copy-paste snippet per feature and the image that very snippet made.  Each
recipe's code is run as shown (Python by exec, shell lines by the CLI's main, in a scratch folder
with the repository's examples/ beside it), so a snippet that stops working fails the docs
build, and its picture is never stale.  docs/gen/cookbook.py writes the page at build time;
tests/test_docs.py checks that every recipe has its image."""

from __future__ import annotations

import io
import os
import shlex
import shutil
import subprocess
import sys
import tempfile
from contextlib import chdir, redirect_stderr, redirect_stdout
from dataclasses import dataclass
from pathlib import Path

import numpy as np
from PIL import Image as PILImage

ROOT = Path(__file__).resolve().parents[2]


@dataclass(frozen=True)
class Recipe:
    slug: str
    title: str
    text: str  # what it shows
    code: str  # Python, or shell lines starting with "wgpu-shade "
    image: str  # the file the code writes, shown on the page
    lang: str = "python"  # python: exec'd; sh: each line through the CLI; pytest: a test file


SPOT = """import wgpu_shade as ws

scene = {
    "render": {"width": 320, "height": 200},
    "camera": {"eye": [0, 3, 6], "center": [0, 0, 0]},
    "lights": [{"position": [0, 4, 0, 1], "spot_direction": [0, -1, 0],
                "spot_cutoff": 30, "spot_exponent": 10}],       # (-L·L')^p inside 30°
    "meshes": [{"primitive": "plane", "subdivisions": 6,
                "transform": {"rotate": [-90, 1, 0, 0], "scale": 4}}],
}
ws.render(scene).save("spot.png")
"""

HEADLIGHT = """import wgpu_shade as ws

scene = {
    "render": {"width": 320, "height": 200},
    "camera": {"eye": [2, 1.5, 4]},
    "lights": [{"position": [0, 0, 1, 0], "space": "camera"}],   # rides with the camera
    "materials": {"m": {"diffuse": [0.9, 0.6, 0.2], "specular": [1, 1, 1], "shininess": 40}},
    "meshes": [{"primitive": "torus", "material": "m"}],
}
ws.render(scene).save("headlight.png")
"""

FOG = """import wgpu_shade as ws

balls = [{"primitive": "sphere", "transform": {"translate": [2 * k - 5, 0, -3 * k]}}
         for k in range(6)]
scene = {"render": {"width": 320, "height": 200, "background": [0.6, 0.65, 0.7]},
         "camera": {"eye": [0, 1.5, 6], "center": [0, 0, -8]},
         "lights": [{"position": [1, 2, 3, 0]}],
         "fog": {"mode": "linear", "start": 4, "end": 20, "color": [0.6, 0.65, 0.7]},
         "meshes": balls}
ws.render(scene).save("fog.png")
"""

TRANSPARENCY = """import wgpu_shade as ws

scene = {"render": {"width": 320, "height": 200, "transparency": "exact"},  # or weighted,
         "lights": [{"position": [1, 1, 2, 0]}],                             # sorted, peel:4
         "materials": {"glass": {"diffuse": [0.2, 0.5, 0.9], "alpha": 0.4},
                       "amber": {"diffuse": [0.9, 0.6, 0.1], "alpha": 0.5}},
         "meshes": [{"primitive": "sphere", "material": "glass"},
                    {"primitive": "sphere", "material": "amber",
                     "transform": {"translate": [0.7, 0.3, 0.8], "scale": 0.6}},
                    {"primitive": "cube", "transform": {"translate": [0, 0, -2], "scale": 2}}]}
ws.render(scene).save("transparency.png")
"""

TEXTURES = """import wgpu_shade as ws

scene = {"render": {"width": 320, "height": 200},
         "camera": {"eye": [0, 2.5, 3]},
         "lights": [{"position": [0, 1, 1, 0]}],
         "materials": {"checker": {"diffuse_texture": "examples/meshes/checker.png"}},
         "meshes": [{"primitive": "plane", "material": "checker",
                     "transform": {"rotate": [-90, 1, 0, 0], "scale": 2}}]}
ws.render(scene).save("textures.png")
"""

MESH = "wgpu-shade render examples/meshes/teapot.obj -o teapot.png --width 320 --height 200"

SPECTRAL = """import wgpu_shade as ws

scene = {"render": {"width": 320, "height": 200, "color": "spectral:16"},  # 16 bins
         "lights": [{"position": [1, 1, 2, 0], "spectrum": "D65"}],
         "materials": {"m": {"diffuse_spectrum": {"wavelengths": [400, 550, 700],
                                                  "values": [0.1, 0.8, 0.2]}}},
         "meshes": [{"primitive": "sphere", "material": "m"}]}
ws.render(scene).save("spectral.png")
"""

EXR = """wgpu-shade render examples/contract.json -o contract.exr  # half RGBA, Z = eye depth
wgpu-shade render examples/contract.json -o contract.png"""

BATCH = """wgpu-shade batch examples/contract.json -o sweep \\
    --set render.shading=flat,gouraud,phong --workers 0  # 0: in this process
# sweep/index.html is the contact sheet; sweep/manifest.jsonl every recipe"""

TUNE = """wgpu-shade tune examples/contract.json --max-rmse 2 --knobs shading,msaa -o tuned.json
wgpu-shade render tuned.json -o tuned.png"""

PLUGIN = """# test_figure.py in your project; `pytest --wgpu-shade-update` writes golden/sphere.png
# (the picture below), later runs compare with it (2 LSB by default); lavapipe needs no GPU
def test_sphere(wgpu_renderer, golden):
    img = wgpu_renderer.render({"render": {"width": 320, "height": 200},
                                "lights": [{"position": [1, 1, 2, 0]}],
                                "meshes": [{"primitive": "sphere"}]})
    golden.check(img, "sphere")
"""

PYRENDER = """import numpy as np
import pyrender
import trimesh
from wgpu_shade import OffscreenRenderer    # was: from pyrender import OffscreenRenderer

scene = pyrender.Scene(ambient_light=(0.1, 0.1, 0.1))
cow = trimesh.load("examples/meshes/spot.obj", force="mesh")
scene.add(pyrender.Mesh.from_trimesh(cow, material=pyrender.MetallicRoughnessMaterial(
    baseColorFactor=(0.9, 0.6, 0.4, 1.0), metallicFactor=0.0, roughnessFactor=0.5)))
pose = np.eye(4)
pose[:3, 3] = [0, 0.1, 3]
scene.add(pyrender.PerspectiveCamera(yfov=np.pi / 4), pose=pose)
scene.add(pyrender.DirectionalLight(intensity=3.0), pose=pose)
color, depth = OffscreenRenderer(320, 200).render(scene)   # depth: linear, 0 where nothing
from PIL import Image
Image.fromarray(color).save("pyrender.png")
"""

RECIPES = [
    Recipe("spot", "A spot light", "The lecture's spot: cutoff angle and falloff "
           "(−L·L′)^p, on a finely divided floor.", SPOT, "spot.png"),
    Recipe("headlight", "A headlight", "A directional light in camera space moves with the "
           "camera (`space: camera`).", HEADLIGHT, "headlight.png"),
    Recipe("fog", "Fog", "Linear depth-cue fog from eye depth 4 to 20 (a fog given without "
           "start and end spans the scene's depths).", FOG, "fog.png"),
    Recipe("transparency", "Transparency", "Order-independent transparency: `exact` per-pixel "
           "lists, or the cheaper `weighted`, `sorted` and `peel:N`.", TRANSPARENCY,
           "transparency.png"),
    Recipe("textures", "Textures", "A diffuse texture on a plane (mipmapped, sRGB-decoded).",
           TEXTURES, "textures.png"),
    Recipe("mesh", "A mesh file", "Any OBJ, PLY, STL, GLB or glTF: a fitted camera and a "
           "headlight when the scene names neither.", MESH, "teapot.png", "sh"),
    Recipe("spectral", "Spectral colour", "Wavelength-dependent reflectance and light, in 16 "
           "bins, converted to sRGB at the end.", SPECTRAL, "spectral.png"),
    Recipe("exr", "OpenEXR output", "Linear half-float colour with the eye depth as Z (the "
           "picture here is the PNG of the same scene).", EXR, "contract.png", "sh"),
    Recipe("batch", "A batch sweep", "Three shadings of one scene, with a contact sheet and a "
           "manifest (the picture: the three images side by side).", BATCH, "sweep.png", "sh"),
    Recipe("tune", "Tuning", "The cheapest settings within 2 LSB RMSE of the float64 reference, "
           "written as a scene.", TUNE, "tuned.png", "sh"),
    Recipe("plugin", "The pytest plugin", "Golden-image tests for your own project on "
           "lavapipe.", PLUGIN, "golden/sphere.png", "pytest"),
    Recipe("pyrender", "Coming from pyrender", "A pyrender script, one import changed.",
           PYRENDER, "pyrender.png"),
]


def _shell(code: str) -> None:
    from wgpu_shade.cli import main

    for line in code.replace("\\\n", " ").splitlines():
        line = line.split("#")[0].strip()
        if line:
            argv = shlex.split(line)
            assert argv[0] == "wgpu-shade", line
            with redirect_stderr(io.StringIO()), redirect_stdout(io.StringIO()):
                code = main(argv[1:])
            if code != 0:
                raise RuntimeError(f"cookbook: `{line}` exited {code}")


def _strip(folder: Path) -> None:
    """sweep/*.png side by side as sweep.png (the batch recipe's picture)."""
    imgs = [PILImage.open(p).convert("RGBA") for p in sorted((folder / "sweep").glob("*.png"))]
    w = sum(i.width for i in imgs)
    out = PILImage.new("RGBA", (w, max(i.height for i in imgs)))
    x = 0
    for i in imgs:
        out.paste(i, (x, 0))
        x += i.width
    out.save(folder / "sweep.png")


def run(recipe: Recipe) -> bytes:
    """The recipe's image, made by running its code as shown."""
    with tempfile.TemporaryDirectory() as tmp, chdir(tmp):
        os.symlink(ROOT / "examples", Path(tmp) / "examples")
        if recipe.lang == "sh":
            _shell(recipe.code)
            if recipe.slug == "batch":
                _strip(Path(tmp))
        elif recipe.lang == "pytest":
            Path("test_figure.py").write_text(recipe.code)
            done = subprocess.run([sys.executable, "-m", "pytest", "-q", "-p", "no:cacheprovider",
                                   "--wgpu-shade-update", "test_figure.py"],
                                  capture_output=True, text=True, timeout=300)
            if done.returncode != 0:
                raise RuntimeError(f"cookbook: the plugin recipe failed:\n{done.stdout[-2000:]}")
        else:
            exec(compile(recipe.code, recipe.slug, "exec"), {"__name__": "cookbook"})
        data = (Path(tmp) / recipe.image).read_bytes()
        shutil.rmtree(Path(tmp) / "sweep", ignore_errors=True)
    a = np.asarray(PILImage.open(io.BytesIO(data)).convert("RGB"), float)
    if a.std() < 1.0:
        raise RuntimeError(f"cookbook: the {recipe.slug} recipe made a blank image")
    return data


def page() -> str:
    out = ["# Cookbook", "",
           "One snippet per feature, and the image that very snippet made when this site was "
           "built (each runs as shown, from the repository's root). Copy, paste, change.", ""]
    for r in RECIPES:
        lang = "python" if r.lang == "pytest" else r.lang
        out += [f"## {r.title}", "", r.text, "", f"```{lang}", r.code.rstrip(), "```", "",
                f"![{r.title}](cookbook/{r.slug}.png)", ""]
    return "\n".join(out)
