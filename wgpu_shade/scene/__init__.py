"""The scene: a validated, immutable description (camera, lights, materials, meshes, fog,
render settings) and its 4×4 transforms. The first layer: it imports nothing of the package but
the colour tables."""

from . import transforms
from .schema import (
    MAX_LIGHTS,
    MAX_MATERIALS,
    PRIMITIVES,
    TRANSPARENCY_MODES,
    Camera,
    Distribution,
    Fog,
    Light,
    LightModel,
    Material,
    Mesh,
    RenderSettings,
    Scene,
    SceneError,
    Spectrum,
    Transform,
    Transparency,
    format_errors,
)

__all__ = [
    "MAX_LIGHTS", "MAX_MATERIALS", "PRIMITIVES", "Camera", "Distribution", "Fog", "Light",
    "LightModel", "Material", "Mesh", "RenderSettings", "Scene", "SceneError", "Spectrum",
    "TRANSPARENCY_MODES", "Transform", "Transparency", "format_errors", "transforms",
]
