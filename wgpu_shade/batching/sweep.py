"""Sweeps: the Cartesian product of ``--set PATH=V1,V2,...`` over every source, each point
named by its values (``base__render.shading=flat``) so that a rerun finds the same names."""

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
    for src in sources:
        for combo in itertools.product(*(v for _, v in sets)):
            values = dict(zip(paths, combo, strict=True))
            name = "__".join([src.name, *(f"{p}={label(v)}" for p, v in values.items())])
            n = seen.get(name, 0) + 1
            seen[name] = n
            out.append(Item(src, values, name if n == 1 else f"{name}~{n}"))
    return out
