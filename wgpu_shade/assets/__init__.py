"""Assets: what a scene refers to, turned into numbers: primitives and mesh files (OBJ + MTL,
glTF / GLB, PLY, STL) with their normals, glTF lights, textures, spectra and intensity diagrams.
:func:`prepare` is the one step where a scene's files are read, for the GPU renderer and the
reference alike: it returns a :class:`Prepared` holding all of it.

The modules import one way, leaves first: normals (vertex-normal math), meshfiles (every
trimesh load: a file's parts with world-space arrays and file normals), photometry; then
geometry and gltf (on meshfiles); then obj (on gltf), textures (on gltf: embedded images),
gltf_lights, spectra; prepared (on all of them).  File names are joined to the scene's folder
by scene.paths.resolve."""

from __future__ import annotations

from ..scene import Scene
from . import framing, spectra
from .gltf_lights import add_file_lights
from .images import texel_budget
from .obj import expand_file_materials
from .prepared import Geometry, MaterialPairs, Prepared, Spectra, load


def expand(scene: Scene | dict | str, base_dir: str | None = None) -> Scene:
    """Parse ``scene`` and expand what its files hold: glTF lights (read before the glTF is
    split), a mesh file's materials (one mesh a material), then spectra reduced to RGB for
    ``color = rgb``; a scene with neither camera nor lights gets framing's defaults."""
    written = Scene.parse(scene, base_dir)
    return framing.apply(written, spectra.to_rgb(expand_file_materials(add_file_lights(written))))


def prepare(scene: Scene | dict | str, base_dir: str | None = None, *,
            max_texels: int | None = None) -> Prepared:
    """``expand(scene)`` with everything it refers to loaded (see :mod:`.prepared`);
    ``max_texels`` bounds the images decoded (images.texel_budget)."""
    with texel_budget(max_texels) as scope:  # (file materials may decode images too)
        return load(expand(scene, base_dir), scope)


__all__ = ["Geometry", "MaterialPairs", "Prepared", "Spectra", "add_file_lights", "expand",
           "expand_file_materials", "framing", "prepare", "spectra"]
