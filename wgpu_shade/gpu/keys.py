"""Cache keys derived from a whole wgpu descriptor (as pygfx does), so no key is kept by hand:
dicts, lists and scalars as they are, device objects by identity (the modules and layouts a
descriptor names live as long as the renderer, so an id is not reused while it is cached)."""

from __future__ import annotations

from collections.abc import Hashable


def descriptor_key(d: object) -> Hashable:
    if isinstance(d, dict):
        return tuple((k, descriptor_key(v)) for k, v in sorted(d.items()))
    if isinstance(d, (list, tuple)):
        return tuple(descriptor_key(v) for v in d)
    if isinstance(d, str) or d is None:
        return d
    if isinstance(d, (bool, int, float)):
        return type(d).__name__, d  # 1, 1.0 and True are equal keys otherwise
    return "object", id(d)
