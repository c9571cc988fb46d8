"""The GPU renderer: device and adapter choice, bind group layouts, the pipeline cache, and the
frame (opaque pass, transparency passes, resolve, readback) through wgpu."""

from wgpu import GPUError as DeviceError

from .chunks import RenderTimeout
from .device import (
    NO_ADAPTER,
    ForkedDeviceError,
    NoAdapterError,
    is_lavapipe,
    request_adapter,
)
from .renderer import Renderer

# DeviceError: what the device failing raises (validation on a lost device, out of memory,
# internal), the one render error that is neither the scene's nor a bug
__all__ = ["NO_ADAPTER", "DeviceError", "ForkedDeviceError", "NoAdapterError", "RenderTimeout",
           "Renderer", "is_lavapipe", "request_adapter"]
