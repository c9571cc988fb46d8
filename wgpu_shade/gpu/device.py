"""The wgpu device: adapter choice, the lavapipe check and the one clear error when there is no
Vulkan adapter at all."""

from __future__ import annotations

import os

NO_ADAPTER = (
    "lavapipe not found, install mesa-vulkan-drivers "
    "(Debian/Ubuntu: sudo apt-get install mesa-vulkan-drivers): "
    "wgpu-shade found no usable Vulkan adapter"
)


class NoAdapterError(RuntimeError):
    """No adapter that wgpu-shade can render with."""


def is_lavapipe(info: dict) -> bool:
    return "llvmpipe" in str(info.get("device", "")).lower()


def request_adapter(kind: str = "auto"):
    """``auto``: the best adapter (a real GPU where there is one, else lavapipe);
    ``lavapipe``: Mesa's software Vulkan only; ``gpu``: a hardware adapter only.
    The environment variable WGPU_SHADE_ADAPTER overrides ``auto``."""
    import wgpu

    os.environ.setdefault("XDG_RUNTIME_DIR", "/tmp")  # silences a harmless Mesa warning
    if kind == "auto":
        kind = os.environ.get("WGPU_SHADE_ADAPTER", "auto")
    try:
        adapters = wgpu.gpu.enumerate_adapters_sync()
    except Exception as e:  # wgpu raises RuntimeError-ish types when Vulkan is absent
        raise NoAdapterError(f"{NO_ADAPTER} ({e})") from None
    usable = [a for a in adapters if a.info.get("backend_type") in ("Vulkan", "Metal", "D3D12")]
    soft = [a for a in usable if is_lavapipe(a.info)]
    hard = [a for a in usable if a.info.get("adapter_type") in ("DiscreteGPU", "IntegratedGPU")]
    pick = {"lavapipe": soft, "gpu": hard, "auto": hard + soft}.get(kind)
    if pick is None:
        raise ValueError(f"adapter kind must be auto, lavapipe or gpu (got {kind!r})")
    if not pick:
        if kind == "gpu":
            raise NoAdapterError("no hardware GPU adapter found (WGPU_SHADE_ADAPTER=gpu)")
        raise NoAdapterError(NO_ADAPTER)
    return pick[0]


def request_device(adapter, want: tuple[str, ...] = ()):
    """A device with the optional features in ``want`` that the adapter offers."""
    features = [f for f in want if f in adapter.features]
    limits = {
        "max-uniform-buffer-binding-size": adapter.limits["max-uniform-buffer-binding-size"],
        "max-texture-dimension-2d": adapter.limits["max-texture-dimension-2d"],
        "max-buffer-size": adapter.limits["max-buffer-size"],
        "max-storage-buffer-binding-size": adapter.limits["max-storage-buffer-binding-size"],
    }
    return adapter.request_device_sync(required_features=features, required_limits=limits)
