"""A glTF mutation fuzzer: a GLB's JSON chunk with one to three of its slots (materials,
textures, images, samplers, accessors, buffer views, meshes, nodes) given an odd value or
deleted, its binary chunk kept.  tests/service/test_hardening.py runs a fixed-seed sample
through the library and the service; benchmarks/glb_fuzz.py runs more."""

from __future__ import annotations

import copy
import json
import random
import struct

ODD = [None, True, 0, -1, 7, 1e300, -0.5, "x", "", [], [1, 2], {}, {"index": 99}]
SECTIONS = ("materials", "textures", "images", "samplers", "accessors", "bufferViews", "meshes",
            "nodes")
_JSON, _MAGIC = 0x4E4F534A, 0x46546C67


def read_glb(data: bytes) -> tuple[dict, bytes]:
    """(the JSON chunk, the rest of the file from the binary chunk on)."""
    length = struct.unpack("<I", data[12:16])[0]
    return json.loads(data[20:20 + length]), data[20 + length:]


def write_glb(doc: dict, rest: bytes) -> bytes:
    text = json.dumps(doc).encode()
    text += b" " * (-len(text) % 4)
    body = struct.pack("<II", len(text), _JSON) + text + rest
    return struct.pack("<III", _MAGIC, 2, 12 + len(body)) + body


def mutate(doc: dict, rng: random.Random) -> dict:
    doc = copy.deepcopy(doc)
    for _ in range(rng.randint(1, 3)):
        slots, stack = [], [(doc, k) for k in SECTIONS if k in doc]
        while stack:
            container, key = stack.pop()
            slots.append((container, key))
            v = container[key]
            items = v.items() if isinstance(v, dict) else enumerate(v) \
                if isinstance(v, list) else ()
            stack += [(v, k) for k, _ in items]
        container, key = rng.choice(slots)
        if isinstance(container, dict) and rng.random() < 0.2:
            del container[key]
        else:
            container[key] = copy.deepcopy(rng.choice(ODD))
    return doc
