"""wgpu-shade: the classic real-time lighting model (ambient, Lambert, Phong / Blinn-Phong, many
lights, attenuation, spots, fog; flat / Gouraud / Phong shading) rendered offscreen with WGSL
through wgpu-py, measured against an exact float64 reference renderer.

The package's layers, data moving one way: ``scene`` -> ``assets`` -> ``plan`` -> ``gpu`` (or
``reference``) -> ``Image``; ``api`` is the public surface the front ends use."""

from . import batch  # a callable module: wgpu_shade.batch(...)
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
    "batch", "render", "render_reference",
]
__version__ = "0.1.0"
