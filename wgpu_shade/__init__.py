"""wgpu-shade: the classic real-time lighting model (ambient, Lambert, Phong / Blinn-Phong, many
lights, attenuation, spots, fog; flat / Gouraud / Phong shading) rendered offscreen with WGSL
through wgpu-py, measured against an exact float64 reference renderer.

The package's layers, data moving one way: ``scene`` -> ``assets`` -> ``plan`` -> ``gpu`` (or
``reference``) -> ``Image``; ``api`` is the public surface the front ends use."""

import gc as _gc

# The imports below make some 10^5 long-lived objects (pydantic's validators, numpy, wgpu's
# structs) and next to no garbage; the cyclic collector's passes over them while they load and
# right after are ~30 ms of a new process's first image.  So it is paused for them, and what
# they made goes straight to its oldest generation (freeze + unfreeze: a list splice, no
# pass), scanned at the next full collection as anything long-lived.  Restored if it was on.
_gc_was_enabled = _gc.isenabled()
_gc.disable()
try:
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
finally:
    if _gc.get_freeze_count() == 0:  # (a process that froze objects itself keeps them frozen)
        _gc.freeze()
        _gc.unfreeze()
    if _gc_was_enabled:
        _gc.enable()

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
