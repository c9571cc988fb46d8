"""The scene: a validated, immutable description (camera, lights, materials, meshes, fog,
render settings), its 4×4 transforms and the resolver of scene-relative file names (paths). The
first layer: it imports nothing of the package but the colour tables."""

from . import paths, transforms
from .schema import (
    ALPHA_MODES,
    ATTENUATION_FORMS,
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
    "ALPHA_MODES", "ATTENUATION_FORMS", "MAX_LIGHTS", "MAX_MATERIALS", "PRIMITIVES",
    "TRANSPARENCY_MODES", "Camera", "Distribution", "Fog", "Light", "LightModel", "Material",
    "Mesh", "RenderSettings", "Scene", "SceneError", "Spectrum", "Transform", "Transparency",
    "format_errors", "paths", "transforms",
]
