"""The scene: a validated, immutable description (camera, lights, materials, meshes, fog,
render settings), its 4×4 transforms and the resolver of scene-relative file names (paths). The
first layer: it imports nothing of the package but the colour tables."""

from . import paths, transforms
from .schema import (
    ALPHA_MODES,
    ATTENUATION_FORMS,
    MAX_LIGHTS,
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
    Shadow,
    Spectrum,
    Transform,
    Transparency,
    add_transparency_mode,
    format_errors,
    remove_transparency_mode,
)

__all__ = [
    "ALPHA_MODES", "ATTENUATION_FORMS", "MAX_LIGHTS", "PRIMITIVES",
    "TRANSPARENCY_MODES", "Camera", "Distribution", "Fog", "Light", "LightModel", "Material",
    "Mesh", "RenderSettings", "Scene", "SceneError", "Shadow", "Spectrum", "Transform",
    "Transparency",
    "add_transparency_mode", "format_errors", "paths", "remove_transparency_mode", "transforms",
]
