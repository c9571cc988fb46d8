"""The public API, in one place: what the front ends (cli, service, gallery), notebooks and other
programs use. Nothing here does work of its own beyond choosing a renderer."""

from __future__ import annotations

from pathlib import Path

from .gpu import ForkedDeviceError, NoAdapterError, Renderer
from .image import Image
from .reference import render_reference
from .scene import Scene, SceneError

_default: Renderer | None = None


def render(scene: Scene | dict | str | Path, reference: bool = False) -> Image:
    """One-call convenience: render with a process-wide Renderer (or the float64 reference)."""
    global _default
    if reference:
        return render_reference(scene)
    if _default is None:
        _default = Renderer()
    return _default.render(scene)


__all__ = ["ForkedDeviceError", "Image", "NoAdapterError", "Renderer", "Scene", "SceneError",
           "render", "render_reference"]
