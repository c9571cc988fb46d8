"""The public API, in one place: what the front ends (cli, service, gallery), notebooks and other
programs use. Nothing here does work of its own beyond choosing a renderer (and counting a
mesh's triangles without building it where the count is known)."""

from __future__ import annotations

import threading
from pathlib import Path

from . import assets
from .assets import cache, counts, framing, geometry
from .assets.counts import Counts
from .gpu import DeviceError, ForkedDeviceError, NoAdapterError, Renderer, RenderTimeout
from .image import Image
from .scene import Mesh, Scene, SceneError


def version() -> str:
    """The package's version: pyproject.toml's, through the installed metadata (read on first
    use: scanning the installed packages costs a render's start about 25 ms)."""
    from importlib import metadata

    try:
        return metadata.version("wgpu-shade")
    except metadata.PackageNotFoundError:  # a source tree that is not installed
        return "0+unknown"

_default: Renderer | None = None
_default_lock = threading.Lock()  # two threads' first render make one Renderer, not two


def render_reference(scene: Scene | dict | str | Path, **kwargs) -> Image:
    """The float64 reference renderer's image (wgpu_shade.reference.render_reference, imported
    on first use: a GPU render's start does not pay for it)."""
    from .reference import render_reference as reference

    return reference(scene, **kwargs)


def render_truth(scene: Scene | dict | str | Path, **kwargs):
    """The physical reference (Mitsuba 3; wgpu_shade.truth.render_truth, imported on first
    use): a TruthImage with the HDR radiance, its Monte Carlo noise and the conversions."""
    from .truth import render_truth as truth

    return truth(scene, **kwargs)


def fitted_ambient(base, ka, target):
    """The global ambient fitted to a physical image (truth.fit.fitted_ambient)."""
    from .truth.fit import fitted_ambient as fit

    return fit(base, ka, target)


def render(scene: Scene | dict | str | Path, reference: bool = False) -> Image:
    """One-call convenience: render with a process-wide Renderer (or the float64 reference)."""
    global _default
    if reference:
        return render_reference(scene)
    with _default_lock:
        if _default is None:
            _default = Renderer()
    return _default.render(scene)


def expand(scene: Scene | dict | str | Path, base_dir: str | Path | None = None) -> Scene:
    """The scene as both renderers take it: its glTF files' lights added, its mesh files'
    materials expanded (one inline mesh a material or glTF primitive), spectra reduced to RGB
    for ``color = rgb``.  A malformed file is a SceneError naming the field and the file.
    (The renderers do this themselves; front ends call it to check limits that count what the
    files hold.)"""
    return assets.expand(scene, None if base_dir is None else str(base_dir))


def resolved(scene: Scene | dict | str | Path, base_dir: str | Path | None = None) -> Scene:
    """The scene as written, with every default that depends on something written out: the
    fitted camera and the headlight of a scene that names neither camera nor lights, and the
    per-profile defaults (output, background, clamping, reversed Z, transparency mode, light
    colours, local viewer).  Mesh files stay file names.  ``wgpu-shade render --dump-scene``
    prints it: a scene to start from that renders as the original does."""
    written = Scene.parse(scene, None if base_dir is None else str(base_dir))
    update = framing.added(written, assets.expand(written))
    s = written.model_copy(update=update)
    r = s.render.model_copy(update={
        "output": s.output, "background": s.background, "clamp_color": s.clamp_color,
        "reversed_z": s.reversed_z, "transparency": s.transparency})
    lights = [light.model_copy(update={"diffuse": s.light_diffuse(i),
                                       "specular": s.light_specular(i)})
              for i, light in enumerate(s.lights)]
    model = s.light_model.model_copy(update={"local_viewer": s.local_viewer})
    return s.model_copy(update={"render": r, "lights": lights, "light_model": model})


def triangle_count(mesh: Mesh, base_dir: str | Path | None = None, where: str = "mesh") -> int:
    """How many triangles ``mesh`` renders with: inline faces counted, sphere, plane and cube
    from their subdivisions, tori and mesh files built (relative to ``base_dir``).  Raises
    SceneError naming ``where`` for a file that cannot be read."""
    if mesh.faces is not None:
        return len(mesh.faces)
    s = mesh.subdivisions
    if mesh.primitive == "sphere":  # icosphere: 20 · 4^s
        return 20 * 4 ** (3 if s is None else s)
    if mesh.primitive == "plane":
        return 2 * 4 ** (0 if s is None else s)
    if mesh.primitive == "cube":
        return 12
    return geometry.build(mesh, None if base_dir is None else str(base_dir), where).n_triangles


def scene_counts(scene: Scene | dict | str | Path) -> list[Counts]:
    """The triangles and vertices each of the scene's meshes will have, counted without building
    any (primitives from their subdivisions, files from their headers or lines: for OBJ its
    ``v`` and ``f`` lines): what a limit is checked on before the work (a lower bound for files
    whose polygons or instances the header does not show)."""
    return counts.scene_counts(Scene.parse(scene))


def estimated_frame_s(scene: Scene | dict | str | Path) -> float:
    """The opaque frame's time on lavapipe as plan.cost models it (every mesh over the whole
    image, its triangles, samples, lights and bins): a deterministic cost, what the tuner's
    ``clock="model"`` compares (a search that no load on the machine can change)."""
    from .plan.cost import draw_s

    s = Scene.parse(scene)
    r = s.render
    return sum(draw_s(s, r.width * r.height, triangle_count(m, s.base_dir, f"meshes.{i}"),
                      r.msaa) for i, m in enumerate(s.meshes))


def shadow_texels(scene: Scene) -> int:
    """The texels the scene's shadow maps take on the device (4 bytes each; plan.shadows)."""
    from .plan.shadows import texels

    return texels(scene)


def configure_caches(**budgets: tuple[int | None, int | None]) -> None:
    """(bytes, entries) budgets of the process's asset caches, by name: ``textures`` (decoded
    textures' mip levels), ``mesh_files`` (loaded glTF files), ``file_expansions`` (mesh files
    split by material); None: no such budget.  A Renderer's own device caches take theirs as
    its arguments; ``Renderer.cache_stats()`` reports them all."""
    cache.configure(**budgets)


__all__ = ["DeviceError", "ForkedDeviceError", "Image", "NoAdapterError", "RenderTimeout",
           "Renderer", "Scene", "SceneError", "configure_caches", "estimated_frame_s",
           "expand", "render", "render_reference", "resolved", "scene_counts",
           "triangle_count"]
