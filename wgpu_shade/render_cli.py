"""``wgpu-shade render``'s first steps: a mesh file as the scene, the output path checked before
anything renders, ``--dump-scene``, the notes printed when one setting changes another, and what
``--info`` shows.  (cli.py registers the switches and calls these.)"""

from __future__ import annotations

import json
import os
import re
from pathlib import Path

from . import scene as scenes
from .api import Image, resolved
from .encode import FORMATS, FormatError, by_suffix, format_for
from .scene import Scene

# what `wgpu-shade render MESH -o out.png` takes as the scene itself (trimesh's loaders)
INFO_KEYS = ("adapter", "variant", "transparency", "color", "lights", "triangles",
             "pipelines_compiled", "ms")
# what --transparency says of each mode; the modes themselves are scene.TRANSPARENCY_MODES
TRANSPARENCY_DOC = {
    "none": "no blending: the material's alpha is written into the PNG's alpha, which viewers "
            "show washed out over their page; the gl profile's default",
    "sorted": "by mesh, back to front; the default with --msaa 4",
    "weighted": "blended OIT",
    "peel": "N depth-peeled layers",
    "exact": "default; every fragment sorted per pixel"}


def plain(text: str) -> str:
    """A docstring's text for a terminal: Sphinx's ``code`` and :role:`~a.b` markup as plain
    words."""
    text = re.sub(r":(?:func|class|attr|meth|mod|data|exc):`~?([^`]+)`",
                  lambda m: m.group(1).split(".")[-1], text)
    return text.replace("``", "")


def _help(text: str) -> str:
    return plain(text).replace("%", "%%")  # argparse formats help with %: a % is literal


def transparency_help() -> str:
    """--transparency's help: every mode of scene.TRANSPARENCY_MODES, read now."""
    modes = [("peel:N" if m == "peel" else m, TRANSPARENCY_DOC.get(m))
             for m in scenes.TRANSPARENCY_MODES]
    return _help("how surfaces with alpha < 1 are drawn: " + ", ".join(
        f"{name} ({doc})" if doc else name for name, doc in modes))


def output_help() -> str:
    """-o's help: the name endings that pick each format of encode.FORMATS, read now."""
    table = by_suffix()  # an ending two formats pick is one's only
    picked = [(name, [e for e in f.picks if table[e] == name]) for name, f in FORMATS.items()]
    ends = ", ".join(f"{'/'.join(e)} ({name})" for name, e in picked if e)
    return _help(f"{ends} (--format for the others); its folder is made if missing; checked "
                 "before rendering")


def format_help() -> str:
    """--format's help: each format of encode.FORMATS with its doc, read now."""
    return _help("; ".join(f"{k}: {f.doc}" for k, f in FORMATS.items())
                 + " (default: from the -o suffix)")


def source_scene(path: Path | None, default: Scene) -> Scene:
    """The scene file or mesh file (scene.sources), or ``default``."""
    return default if path is None else Scene.parse(path)


def check_output(path: Path, fmt: str | None) -> str:
    """The format ``path`` is written in, checked before anything renders: a known name, and a
    folder that exists (made here if missing) and can be written.  Raises FormatError with one
    line naming what is supported or what is wrong with the folder."""
    fmt = format_for(path, fmt)
    folder = path.parent
    try:
        folder.mkdir(parents=True, exist_ok=True)
    except OSError as e:
        raise FormatError(f"cannot write {path}: cannot make its folder {folder} "
                          f"({e.strerror})") from None
    if path.is_dir():
        raise FormatError(f"cannot write {path}: it is a folder; name a file")
    if not os.access(folder, os.W_OK):
        raise FormatError(f"cannot write {path}: its folder {folder} is not writable")
    return fmt


def dump(scene: Scene) -> str:
    """The resolved scene (:func:`wgpu_shade.api.resolved`) as JSON to start from."""
    data = resolved(scene).model_dump(mode="json", exclude={"base_dir"}, exclude_none=True)
    return json.dumps(data, indent=2)


def notes(scene: Scene, mesh_file: bool = False) -> list[str]:
    """One line for each setting that another one changed, or a default the user may not
    expect, for the scene about to render; ``mesh_file``: the scene is a mesh file given on
    the command line, whose fitted camera and headlight are what was asked for."""
    out = []
    given = scene.model_fields_set
    r = scene.render
    blended = any(scene.material_opacity(m) < 1 for m in scene.meshes)
    fog = scene.fog
    if (scene.is_gl and fog is not None and fog.mode == "linear"
            and not {"start", "end"} & fog.model_fields_set):
        out.append("fog: the gl profile keeps OpenGL's linear range, start 0 and end 1 (the "
                   "standard profile spans the meshes' depths); set fog.start and fog.end")
    if scene.meshes and "camera" not in given and "lights" not in given and not mesh_file:
        out.append("the scene names no camera and no lights: a camera fitted to its meshes"
                   + ("" if scene.is_gl else " and a headlight") + " (--dump-scene shows them)")
    if r.transparency is None and r.msaa != 1 and not scene.is_gl and blended:
        out.append("msaa 4 switches transparency from 'exact' to 'sorted' (exact needs msaa 1; "
                   "set --transparency to choose)")
    if str(scene.transparency) == "none" and blended:
        out.append("transparency 'none' writes the materials' alpha into the image, which "
                   "viewers show washed out (use --transparency exact to composite)")
    return out


def info(img: Image) -> str:
    """--info's JSON: times in ms to 0.01 ms (a timer's last digits say nothing)."""
    return json.dumps({k: _rounded(img.info[k]) for k in INFO_KEYS if k in img.info}, indent=2)


def _rounded(v: object) -> object:
    if isinstance(v, float):
        return round(v, 2)
    if isinstance(v, dict):
        return {k: _rounded(x) for k, x in v.items()}
    return v
