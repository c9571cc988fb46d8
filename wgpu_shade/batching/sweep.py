"""Sweeps: the Cartesian product of ``--set PATH=V1,V2,...`` over every source, each point
named by its values, short (``dragon_shading-flat_shininess-4``: each path by its last part, or
as many parts as tell the sweep's paths apart), so that a rerun finds the same names; the full
recipe is in the manifest's ``values``."""

from __future__ import annotations

import itertools
import json
import re
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

from ..scene.edit import parse_assignment
from .inputs import Source, UsageError

MAX_ITEMS = 1_000_000  # sources x sweep points one batch may hold (a named limit)


@dataclass(frozen=True)
class Item:
    """One image to render: its source, the sweep's values for it (path -> value) and the
    output's name (no suffix)."""

    source: Source
    values: dict[str, Any]
    name: str
    azimuth: float | None = None  # --orbit: the camera turned by this many degrees


def parse_sets(sets: Sequence[str]) -> list[tuple[str, list[Any]]]:
    """``["PATH=V1,V2", ...]`` -> [(path, values)], each path once."""
    out: list[tuple[str, list[Any]]] = []
    for text in sets:
        try:
            path, values = parse_assignment(text)
        except ValueError as e:
            raise UsageError(str(e)) from None
        if any(path == p for p, _ in out):
            raise UsageError(f"--set {path} is given twice: list its values in one --set")
        out.append((path, values))
    return out


def label(value: Any) -> str:
    """A value as a file name part: strings as they are, lists joined by commas, numbers and
    the rest as JSON; characters that are not safe in file names become '_'."""
    if isinstance(value, list | tuple):
        text = ",".join(label(v) for v in value)
    else:
        text = value if isinstance(value, str) else json.dumps(value)
    return re.sub(r"[^\w.,+=-]", "_", text)


def short_names(paths: Sequence[str]) -> dict[str, str]:
    """Each path's shortest ending (in dotted parts) that no other path of the sweep ends with:
    materials.m.shininess -> shininess; lights.0.diffuse and lights.1.diffuse -> 0.diffuse and
    1.diffuse."""
    out = {}
    for path in paths:
        parts = path.split(".")
        for k in range(1, len(parts) + 1):
            end = ".".join(parts[-k:])
            if not any(o != path and (o == end or o.endswith("." + end)) for o in paths):
                break
        out[path] = end
    return out


def items(sources: Sequence[Source], sets: Sequence[tuple[str, list[Any]]],
          max_items: int = MAX_ITEMS) -> list[Item]:
    """Every (source, sweep point), sources outer, the last --set varying fastest; names made
    unique by a ``~N`` suffix in order (so that they are the same on every run)."""
    points = 1
    for _, values in sets:
        points *= len(values)
    if len(sources) * points > max_items:
        raise UsageError(f"{len(sources)} scenes x {points} sweep points = "
                         f"{len(sources) * points} images, over the limit of {max_items}")
    out, seen = [], {}
    paths = [p for p, _ in sets]
    short = short_names(paths)
    for src in sources:
        for combo in itertools.product(*(v for _, v in sets)):
            values = dict(zip(paths, combo, strict=True))
            name = "_".join([src.name, *(f"{short[p]}-{label(v)}" for p, v in values.items())])
            n = seen.get(name, 0) + 1
            seen[name] = n
            out.append(Item(src, values, name if n == 1 else f"{name}~{n}"))
    return out
