"""wgpu-shade: the classic real-time lighting model (ambient, Lambert, Phong / Blinn-Phong, many
lights, attenuation, spots, fog; flat / Gouraud / Phong shading) rendered offscreen with WGSL
through wgpu-py, measured against an exact float64 reference renderer."""

from .gpu import NoAdapterError
from .image import Image
from .renderer import Renderer, render
from .scene import Camera, Fog, Light, LightModel, Material, Mesh, RenderSettings, Scene, SceneError

__all__ = [
    "Camera", "Fog", "Image", "Light", "LightModel", "Material", "Mesh", "NoAdapterError",
    "RenderSettings", "Renderer", "Scene", "SceneError", "render",
]
__version__ = "0.1.0"
