"""The wgpu device: adapter choice, the lavapipe check, the one clear error when there is no
Vulkan adapter at all, and the one when a forked child would hang on its parent's device.

Fork: ``fork`` copies memory but not threads, and a wgpu device leans on threads of the process
that made it (lavapipe's queue thread, llvmpipe's pools, wgpu-py's poller).  In a child of a
process that has made a device any submit waits forever: with an inherited Renderer, and with a
new one too, since wgpu-py keeps one wgpu-native instance a process and the child's new device
comes from the parent's instance.  So a process that has made a device marks its forked children
(``os.register_at_fork``), and there :func:`request_adapter` and ``Renderer.render`` raise
:class:`ForkedDeviceError` before touching wgpu.  Forking before any device exists works, and so
does the ``spawn`` start method.  The child never releases the inherited devices (why, and
how: :func:`_after_fork_in_child`); Mesa's own C exit handler may still crash such a child at
interpreter exit (multiprocessing's workers leave by ``os._exit`` and skip it)."""

from __future__ import annotations

import ctypes
import os
import weakref

NO_ADAPTER = (
    "lavapipe not found, install mesa-vulkan-drivers "
    "(Debian/Ubuntu: sudo apt-get install mesa-vulkan-drivers): "
    "wgpu-shade found no usable Vulkan adapter"
)


FORKED = (
    "this process was forked from one that had already made a wgpu device (a wgpu-shade "
    "Renderer), and wgpu's device threads do not survive fork: rendering here would hang. "
    "Use the spawn start method (multiprocessing.get_context('spawn'), or "
    "multiprocessing.set_start_method('spawn')), or create the Renderer only after forking, "
    "in each child, with none made in the parent before it forks"
)


class NoAdapterError(RuntimeError):
    """No adapter that wgpu-shade can render with."""


class ForkedDeviceError(NoAdapterError):
    """This process is a fork of one that had a wgpu device: no device can work here."""


_devices: weakref.WeakSet = weakref.WeakSet()  # the live devices this process made
_made_device = False  # this process (or one it was forked from) has made a device
_forked_after_device = False  # ... and this process is a fork of it


def _after_fork_in_child() -> None:
    """In a child forked from a process that had made a device: mark it, and leak the devices
    it inherited, on purpose and for good.

    Why leak: the child holds copies of the parent's ``GPUDevice`` objects, but not the threads
    behind them.  When one's reference count reaches zero, wgpu-py's finalizer releases it
    through wgpu-native (``wgpuDeviceRelease`` -> ``vkDestroyDevice``), and that waits on the
    parent's driver threads (lavapipe's queue thread), which do not exist here: the child hangs
    or crashes, at the latest at interpreter exit.  So the destructor must never run in the
    child.  wgpu-py has no public way to detach it (and no fork handling of its own), and
    holding the devices in a list is not enough: interpreter finalization clears module
    globals and runs the collector, which would release them anyway.  ``Py_IncRef`` (CPython's
    stable C API, through ctypes' documented ``pythonapi``) adds one reference that no Python
    object holds, so the count never reaches zero and the finalizer never runs.  What leaks is
    the devices made before the fork (one per Renderer) in a child that cannot use them
    (:class:`ForkedDeviceError`); the OS takes the memory back when the child exits."""
    global _forked_after_device
    if not _made_device:
        return
    _forked_after_device = True
    for dev in list(_devices):
        ctypes.pythonapi.Py_IncRef(ctypes.py_object(dev))
    _devices.clear()


os.register_at_fork(after_in_child=_after_fork_in_child)


def check_not_forked() -> None:
    """Raise ForkedDeviceError in a forked child of a process that had made a device."""
    if _forked_after_device:
        raise ForkedDeviceError(FORKED)


def is_lavapipe(info: dict) -> bool:
    return "llvmpipe" in str(info.get("device", "")).lower()


def request_adapter(kind: str = "auto"):
    """``auto``: the best adapter (a real GPU where there is one, else lavapipe);
    ``lavapipe``: Mesa's software Vulkan only; ``gpu``: a hardware adapter only.
    The environment variable WGPU_SHADE_ADAPTER overrides ``auto``."""
    import wgpu

    check_not_forked()  # before wgpu: the inherited instance would hang at the first submit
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
        # instanced draws of many materials fetch them (pipelines.has_material_in)
        "max-vertex-attributes": adapter.limits["max-vertex-attributes"],
    }
    global _made_device
    check_not_forked()
    _made_device = True  # set first: a fork from another thread while this runs is marked too
    dev = adapter.request_device_sync(required_features=features, required_limits=limits)
    _devices.add(dev)
    return dev
