"""wgpu-shade: the classic real-time lighting model (ambient, Lambert, Phong / Blinn-Phong, many
lights, attenuation, spots, fog; flat / Gouraud / Phong shading) rendered offscreen with WGSL
through wgpu-py, measured against an exact float64 reference renderer.

The package's layers, data moving one way: ``scene`` -> ``assets`` -> ``plan`` -> ``gpu`` (or
``reference``) -> ``Image``; ``api`` is the public surface the front ends use."""

from __future__ import annotations

import importlib
from typing import TYPE_CHECKING, Any

# the public names and the module each comes from, imported on first use (PEP 562): importing
# the package, or a light part of it such as the pytest plugin, loads neither wgpu nor pydantic
PUBLIC = {
    **dict.fromkeys(("ForkedDeviceError", "Image", "NoAdapterError", "Renderer", "RenderTimeout",
                     "render", "render_reference"), "api"),
    **dict.fromkeys(("Camera", "Fog", "Light", "LightModel", "Material", "Mesh",
                     "RenderSettings", "Scene", "SceneError"), "scene"),
    "batch": "batching", "tune": "tuning",
    "OffscreenRenderer": "offscreen", "RenderFlags": "offscreen",
}
__all__ = sorted(PUBLIC)

if TYPE_CHECKING:
    from .api import (
        ForkedDeviceError,
        Image,
        NoAdapterError,
        Renderer,
        RenderTimeout,
        render,
        render_reference,
    )
    from .batching import batch
    from .offscreen import OffscreenRenderer, RenderFlags
    from .scene import (
        Camera,
        Fog,
        Light,
        LightModel,
        Material,
        Mesh,
        RenderSettings,
        Scene,
        SceneError,
    )
    from .tuning import tune


def __getattr__(name: str) -> Any:
    if name == "__version__":
        from .api import version

        return version()
    if name not in PUBLIC:
        raise AttributeError(f"module 'wgpu_shade' has no attribute {name!r}")
    value = getattr(importlib.import_module(f".{PUBLIC[name]}", __name__), name)
    globals()[name] = value  # found directly from now on
    return value


def __dir__() -> list[str]:
    return sorted({*globals(), *PUBLIC})
