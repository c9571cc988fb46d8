"""Cache keys derived from a whole wgpu descriptor (as pygfx does), so no key is kept by hand:
dicts, lists and scalars as they are, device objects by wgpu-py's ``uid`` (a process-wide counter,
never reused: an ``id()`` is, once its object is gone, and a key outliving its object would then
hand a new object's user the old one's pipeline)."""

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
    return "gpu", gpu_uid(d)


def gpu_uid(obj: object) -> int:
    """A wgpu object's never-reused identity; TypeError for anything else (no key by id())."""
    uid = getattr(obj, "uid", None)
    if not isinstance(uid, int):
        raise TypeError(f"no content or lasting identity to key a {type(obj).__name__} by")
    return uid


def gpu_objects(key: Hashable) -> set[int]:
    """The uids a descriptor_key names: what a cached object built from it depends on."""
    if isinstance(key, tuple):
        if len(key) == 2 and key[0] == "gpu" and isinstance(key[1], int):
            return {key[1]}
        return set().union(*map(gpu_objects, key)) if key else set()
    return set()
