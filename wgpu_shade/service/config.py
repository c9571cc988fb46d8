"""The service's limits: one :class:`ServiceConfig`, each field set by ``WGPU_SHADE_<FIELD>`` or
``wgpu-shade serve --<field>``."""

from __future__ import annotations

import os
from collections.abc import Mapping
from dataclasses import dataclass, fields
from typing import Any

from ..memory import RENDERER_MEMORY_BYTES

ENV_PREFIX = "WGPU_SHADE_"
# prometheus_client's: where worker processes share their metrics (set by serve --workers N)
MULTIPROC_ENV = "PROMETHEUS_MULTIPROC_DIR"


@dataclass(frozen=True)
class ServiceConfig:
    """Queue, time limit and request limits; each is ``WGPU_SHADE_<NAME>`` in the environment."""

    queue_size: int = 16  # renders waiting for the device (the one rendering not counted)
    render_timeout_s: float = 30.0  # from the body being read to the image being ready
    # a render is submitted in chunks of about this many seconds, and stopped between two of
    # them at render_timeout_s (or when the client goes away): the device is free again by then
    render_chunk_s: float = 0.25
    max_body_bytes: int = 16 << 20
    body_timeout_s: float = 30.0  # to receive a whole request body (a dripping upload goes)
    max_pixels: int = 2048 * 2048  # render.width * render.height
    max_triangles: int = 1_000_000  # over all meshes
    max_vertices: int = 3_000_000  # inline vertices over all meshes
    max_lights: int = 64
    max_meshes: int = 256
    max_upload_files: int = 8
    max_upload_bytes: int = 16 << 20  # all uploaded files together
    max_abs_number: float = 1e9  # any number in the scene
    max_texels: int = 4096 * 4096  # texels of the images a render decodes (from their headers)
    max_shadow_texels: int = 16 * 1024 * 1024  # lights' shadow maps (4 B each; a cube is 6)
    # caches, least recently used first out (bytes; and entries for the pipelines)
    texture_cache_bytes: int = 128 << 20  # decoded textures' 8-bit mip levels
    gpu_texture_cache_bytes: int = 128 << 20  # the same levels on the device
    mesh_cache_bytes: int = 128 << 20  # meshes' vertex and index buffers on the device
    file_cache_bytes: int = 128 << 20  # loaded glTF files, and mesh files split by material
    max_pipelines: int = 256  # compiled render pipelines
    # the Renderer's device caches together (meshes, textures, targets, pipelines at 2.5 MiB
    # each: lavapipe's compiled code), one least-recently-used order: a worker stays < 512 MiB
    memory_bytes: int = RENDERER_MEMORY_BYTES
    target_cache_bytes: int = 512 << 20  # render targets (8 sizes at most) and their readback
    # POST /reference (the explorer's error button): the float64 reference is numpy on the CPU,
    # ~100x slower than the device, so it gets its own, stricter budget (one at a time)
    reference_max_pixels: int = 512 * 256  # render.width * render.height
    reference_max_triangles: int = 40_000  # triangles drawn (the reference's time grows with them)
    reference_timeout_s: float = 20.0  # from the body being read to the reference being done

    def __post_init__(self) -> None:
        for f in fields(self):
            if not getattr(self, f.name) > 0:
                raise ValueError(f"{f.name} must be > 0 (got {getattr(self, f.name)})")

    @classmethod
    def from_env(cls, env: Mapping[str, str] | None = None) -> ServiceConfig:
        env = os.environ if env is None else env
        kw: dict[str, Any] = {}
        for f in fields(cls):
            raw = env.get(ENV_PREFIX + f.name.upper())
            if raw is not None:
                try:
                    kw[f.name] = type(f.default)(raw)
                except ValueError:
                    raise ValueError(f"{ENV_PREFIX}{f.name.upper()}={raw!r} is not "
                                     f"a valid {type(f.default).__name__}") from None
        return cls(**kw)

    def renderer_args(self) -> dict[str, int]:
        """The Renderer's arguments for these limits."""
        return {"max_texels": self.max_texels, "texture_cache_bytes": self.gpu_texture_cache_bytes,
                "mesh_cache_bytes": self.mesh_cache_bytes, "max_pipelines": self.max_pipelines,
                "target_cache_bytes": self.target_cache_bytes, "memory_bytes": self.memory_bytes}

    def asset_caches(self) -> dict[str, tuple[int | None, int | None]]:
        """The budgets of the process's asset caches (api.configure_caches)."""
        return {"textures": (self.texture_cache_bytes, 32),
                "mesh_files": (self.file_cache_bytes, 8),
                "file_expansions": (self.file_cache_bytes, 64)}

    def to_env(self) -> dict[str, str]:
        return {ENV_PREFIX + f.name.upper(): str(getattr(self, f.name)) for f in fields(self)}
