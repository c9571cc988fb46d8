"""What a worker does with one item, the same in every executor: render the validated scene
with its warm Renderer, encode it in the batch's format, and hand back the bytes (the driver
writes the files).  A scene the device refuses, a mesh file that cannot be read or a render past
its time is that item's error, never the worker's end."""

from __future__ import annotations

import os
import socket
import time
from dataclasses import dataclass, field
from typing import TYPE_CHECKING

from ..api import RenderTimeout, SceneError
from ..encode import FORMATS, FormatError, encode
from ..scene import Scene

if TYPE_CHECKING:
    from ..api import Renderer


@dataclass(frozen=True)
class Task:
    key: int  # the item's index in the batch
    scene: Scene
    fmt: str
    timeout_s: float | None


@dataclass
class Result:
    key: int
    data: bytes | None = None  # the encoded file; None on error
    error: str | None = None
    ms: float = 0.0  # render and encode, in the worker
    variant: str | None = None
    worker: str = field(default_factory=lambda: worker_id())
    internal: bool = False  # an unexpected exception: the worker makes a new Renderer


_INLINE = ("vertices", "faces", "normals", "colors", "uvs", "polygons")


def task_bytes(task: Task) -> int:
    """What an item holds in flight at most: its inputs sent with the scene (inline mesh
    arrays) and its encoded file coming back (encode.Format.max_bytes)."""
    r = task.scene.render
    inline = sum(getattr(m, k).nbytes for m in task.scene.meshes for k in _INLINE
                 if getattr(m, k, None) is not None)
    return inline + FORMATS[task.fmt].max_bytes(r.width, r.height)


def worker_id() -> str:
    return f"{socket.gethostname()}:{os.getpid()}"


def render_task(renderer: Renderer, task: Task) -> Result:
    t0 = time.perf_counter()
    try:
        img = renderer.render(task.scene, timeout_s=task.timeout_s)
        data = encode(img, task.fmt, task.scene.output)
    except (SceneError, FormatError) as e:
        return Result(task.key, error=str(e), ms=1e3 * (time.perf_counter() - t0))
    except RenderTimeout as e:
        return Result(task.key, error=f"timeout: {e}", ms=1e3 * (time.perf_counter() - t0))
    except Exception as e:  # a wgpu error or a lost device: this item fails, the next gets a
        return Result(task.key, error=f"render failed: {type(e).__name__}: {e}",  # new device
                      ms=1e3 * (time.perf_counter() - t0), internal=True)
    return Result(task.key, data, ms=1e3 * (time.perf_counter() - t0),
                  variant=img.info.get("variant"))
