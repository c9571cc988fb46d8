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
from .scene import Camera, Fog, Light, LightModel, Material, Mesh, RenderSettings, Scene, SceneError

__all__ = [
    "Camera", "Fog", "ForkedDeviceError", "Image", "Light", "LightModel", "Material", "Mesh",
    "NoAdapterError", "RenderSettings", "RenderTimeout", "Renderer", "Scene", "SceneError",
    "render", "render_reference", "tune",
]
__version__ = "0.1.0"


def __getattr__(name: str):
    # the tuner (wgpu_shade.tuning) is imported on first use, so a render's start does not pay
    if name == "tune":
        from .tuning import tune

        return tune
    raise AttributeError(f"module 'wgpu_shade' has no attribute {name!r}")
