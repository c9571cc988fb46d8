"""The process-wide caches of the assets (decoded textures, loaded mesh files, file expansions,
built geometry), registered by name: :func:`configure` sets their budgets for the whole process,
:func:`stats` reports their sizes (the service's /metrics).  Each is a
:class:`wgpu_shade.memory.LruCache`: an item bigger than its whole budget is not kept at all
(a render that uses it twice keeps it for itself, see images.texel_budget)."""

from __future__ import annotations

from ..memory import LruCache

REGISTRY: dict[str, LruCache] = {}


def register(cache: LruCache) -> LruCache:
    REGISTRY[cache.name] = cache
    return cache


def configure(**budgets: tuple[int | None, int | None]) -> None:
    """Budgets of the process's asset caches by name: ``configure(textures=(bytes, entries))``;
    names: those of :data:`REGISTRY` (textures, mesh_files, file_expansions)."""
    for name, (max_bytes, max_entries) in budgets.items():
        if name not in REGISTRY:
            raise ValueError(f"no cache {name!r} (allowed: {', '.join(sorted(REGISTRY))})")
        REGISTRY[name].set_limits(max_bytes, max_entries)


def stats() -> dict[str, dict[str, int | None]]:
    """{name: {"bytes", "entries", "max_bytes", "max_entries", "evictions"}} of the asset
    caches."""
    return {c.name: describe(c) for c in REGISTRY.values()}


def describe(c: LruCache) -> dict[str, int | None]:
    return {"bytes": c.nbytes, "entries": len(c), "max_bytes": c.max_bytes,
            "max_entries": c.max_entries, "evictions": c.evictions}
