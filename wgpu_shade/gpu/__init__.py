"""The GPU renderer: device and adapter choice, bind group layouts, the pipeline cache, and the
frame (opaque pass, transparency passes, resolve, readback) through wgpu."""

from .chunks import RenderTimeout
from .device import NO_ADAPTER, ForkedDeviceError, NoAdapterError, is_lavapipe, request_adapter
from .renderer import Renderer

__all__ = ["NO_ADAPTER", "ForkedDeviceError", "NoAdapterError", "RenderTimeout", "Renderer",
           "is_lavapipe", "request_adapter"]
