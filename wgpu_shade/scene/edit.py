"""Dotted scene paths: the one mechanism behind ``Scene.set``, ``wgpu-shade render --set`` and
``wgpu-shade batch --set``.  A path names a field by its keys and list indices
(``materials.m.shininess``, ``lights.0.position``, ``render.shading``); a value is JSON
(``10``, ``true``, ``[1, 0, 0, 1]``, ``"phong"``), or a bare string when it is not JSON
(``phong``).  This module edits plain dicts; ``Scene.set`` validates the result."""

from __future__ import annotations

import json
from typing import Any

MAX_SWEEP_VALUES = 10_000  # values one --set may list (the product is bounded by the batch)


class PathError(ValueError):
    """A path that names no field of the scene, or a malformed ``PATH=VALUES``."""


def split_path(path: str) -> list[str]:
    parts = path.split(".")
    if not path or any(p == "" for p in parts):
        raise PathError(f"scene path {path!r}: use dot-separated keys and list indices, "
                        "e.g. materials.m.shininess or lights.0.position")
    return parts


def _child(node: Any, key: str, where: str) -> tuple[Any, Any]:
    """(the key or index to use in ``node``, the child it names); a PathError names the
    keys (or the index range) ``node`` has."""
    if isinstance(node, dict):
        if key not in node:
            raise PathError(f"{where}: no field {key!r} (allowed: "
                            f"{', '.join(map(str, node)) or 'none'})")
        return key, node[key]
    if isinstance(node, list | tuple):
        if not key.isdigit() or int(key) >= len(node):
            raise PathError(f"{where}: index {key!r} out of range (allowed range "
                            f"0..{len(node) - 1})" if node else f"{where}: the list is empty")
        return int(key), node[int(key)]
    raise PathError(f"{where} is a value ({node!r}), not an object or a list")


def assign(data: dict, full: dict, path: str, value: Any) -> dict:
    """``data`` (a scene as given, e.g. ``model_dump(exclude_unset=True)``) with ``path`` set to
    ``value``, copied along the path only.  ``full`` is the same scene with every default
    filled in: a path must name one of its fields (a field that is None, e.g. ``fog``, takes
    new keys; the schema checks them)."""
    parts = split_path(path)
    out = dict(data)
    node, known = out, full
    for i, key in enumerate(parts):
        where = ".".join(parts[:i]) or "scene"
        if known is not None:
            index, known = _child(known, key, where)
        else:
            index = key
        if i == len(parts) - 1:
            node[index] = value
            break
        child = node[index] if _has(node, index) else None
        if child is not None and not isinstance(child, dict | list | tuple):
            raise PathError(f"{'.'.join(parts[:i + 1])} is a value ({child!r}), not an "
                            "object or a list")
        child = list(child) if isinstance(child, list | tuple) else dict(child or {})
        node[index] = child
        node = child
    return out


def _has(node: Any, index: Any) -> bool:
    if isinstance(node, dict):
        return index in node
    return isinstance(index, int) and index < len(node)


def parse_value(text: str) -> Any:
    """JSON when it parses (``10`` an int, ``[1,0,0]`` a list, ``null``), else the bare text."""
    try:
        return json.loads(text)
    except json.JSONDecodeError:
        return text


def split_values(text: str) -> list[str]:
    """``text`` split at the commas outside brackets, braces and quotes: ``[1,0],[0,1]`` is
    two values."""
    values, depth, quoted, start = [], 0, False, 0
    for i, ch in enumerate(text):
        if quoted:
            quoted = ch != '"' or text[i - 1] == "\\"
        elif ch == '"':
            quoted = True
        elif ch in "[{":
            depth += 1
        elif ch in "]}":
            depth -= 1
        elif ch == "," and depth == 0:
            values.append(text[start:i])
            start = i + 1
    values.append(text[start:])
    return values


def parse_assignment(text: str, max_values: int = MAX_SWEEP_VALUES) -> tuple[str, list[Any]]:
    """``PATH=V1,V2,...`` -> (path, [values]).  ``render --set`` takes one value, ``batch
    --set`` several (their product is the sweep)."""
    path, sep, rest = text.partition("=")
    if not sep or not rest:
        raise PathError(f"--set {text!r}: write PATH=VALUE or PATH=V1,V2,... "
                        "(e.g. materials.m.shininess=3,10,40)")
    split_path(path.strip())
    values = [parse_value(v.strip()) for v in split_values(rest)]
    if any(v == "" for v in values):
        raise PathError(f"--set {text!r}: an empty value (values are comma-separated)")
    if len(values) > max_values:
        raise PathError(f"--set {path}: {len(values)} values, over the limit of {max_values}")
    return path.strip(), values
