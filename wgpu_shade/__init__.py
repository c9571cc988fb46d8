"""wgpu-shade: the classic real-time lighting model (ambient, Lambert, Phong / Blinn-Phong, many
lights, attenuation, spots, fog; flat / Gouraud / Phong shading) rendered offscreen with WGSL
through wgpu-py, measured against an exact float64 reference renderer.

The package's layers, data moving one way: ``scene`` -> ``assets`` -> ``plan`` -> ``gpu`` (or
``reference``) -> ``Image``; ``api`` is the public surface the front ends use."""

from .api import (
    ForkedDeviceError,
    Image,
    NoAdapterError,
    Renderer,
    RenderTimeout,
    render,
    render_reference,
)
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

__all__ = [
    "Camera", "Fog", "ForkedDeviceError", "Image", "Light", "LightModel", "Material", "Mesh",
    "NoAdapterError", "RenderSettings", "RenderTimeout", "Renderer", "Scene", "SceneError",
    "batch", "render", "render_reference", "tune",
]


def __getattr__(name: str):
    # batch and the tuner are imported on first use, so a render's start does not pay for them
    if name == "__version__":
        from .api import version

        return version()
    if name == "batch":
        from .batching import batch

        return batch
    if name == "tune":
        from .tuning import tune

        return tune
    raise AttributeError(f"module 'wgpu_shade' has no attribute {name!r}")
