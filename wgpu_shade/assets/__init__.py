"""Assets: what a scene refers to, turned into numbers: primitives and mesh files (OBJ + MTL,
glTF / GLB, PLY, STL) with their normals, glTF lights, textures, spectra and intensity diagrams.
:func:`prepare` is the one preparation step the GPU renderer and the reference share.

The modules import one way, leaves first: normals (vertex-normal math), meshfiles (every
trimesh load: a file's parts with world-space arrays and file normals), photometry; then
geometry and gltf (on meshfiles); then obj (on gltf), textures (on gltf: embedded images),
gltf_lights, spectra.  File names are joined to the scene's folder by scene.paths.resolve."""

from __future__ import annotations

from ..scene import Scene
from . import framing, spectra
from .gltf_lights import add_file_lights
from .obj import expand_file_materials


def prepare(scene: Scene | dict | str, base_dir: str | None = None) -> Scene:
    """Parse ``scene`` and expand what its files hold: glTF lights (read before the glTF is
    split), a mesh file's materials (one mesh a material), then spectra reduced to RGB for
    ``color = rgb``; a scene with neither camera nor lights gets framing's defaults."""
    written = Scene.parse(scene, base_dir)
    return framing.apply(written, spectra.prepare(expand_file_materials(add_file_lights(written))))


__all__ = ["add_file_lights", "framing", "expand_file_materials", "prepare", "spectra"]
