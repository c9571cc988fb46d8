"""Where a frame goes: ``Renderer.render`` traced call by call between the package's modules.

    python benchmarks/call_trace.py                       # the default scene and two gallery ones
    python benchmarks/call_trace.py --layers-from OTHER/pyproject.toml   # another checkout's ranks

What is counted: every Python call from one module of ``wgpu_shade`` into another, in a fresh
Renderer's first frame, after one frame of the same scene in the process (imports, shader
sources and asset caches warm: what a service's next Renderer meets).  Left out: calls into
``wgpu_shade.scene`` (the validated Scene is the value every layer reads: its properties and
lookups), into ``wgpu_shade.memory`` and ``assets.cache`` (the cache containers, and where
they were), and dunder methods (dataclass hashes, equalities and constructors, called by
Python itself).

What is reported, with the layers of pyproject.toml's import-linter contracts (the package
layers, and each subpackage's own):

* ``up``: calls into a module of a higher layer than the caller's (a call back);
* ``back``: calls into a module already on the call stack below the caller (re-entry);
* ``lower entries``: calls from the ``gpu`` package into each module of a lower package
  (assets, plan, image, ...), and the modules entered more than once."""

from __future__ import annotations

import argparse
import collections
import sys
from pathlib import Path

import tomllib

ROOT = Path(__file__).resolve().parents[1]
SCENES = ("default", "textures_alpha_modes", "spectral_metamers")
SKIP = ("wgpu_shade.scene", "wgpu_shade.memory", "wgpu_shade.assets.cache")


def ranks(pyproject: Path) -> dict[str, dict[str, int]]:
    """{container: {child: rank}}, rank 0 the top layer."""
    cfg = tomllib.loads(pyproject.read_text())["tool"]["importlinter"]
    out: dict[str, dict[str, int]] = {}
    for k in cfg["contracts"]:
        if k["type"] == "layers":
            for c in k["containers"]:
                out[c] = {n.strip(): r for r, layer in enumerate(k["layers"])
                          for n in layer.replace(":", "|").split("|")}
    return out


def above(layers: dict, caller: str, callee: str) -> bool:
    """Whether ``callee`` sits in a higher layer than ``caller``, in their deepest common
    container that has a layers contract."""
    a, b = caller.split("."), callee.split(".")
    for depth in range(min(len(a), len(b)) - 1, 0, -1):
        container = ".".join(a[:depth])
        if a[:depth] == b[:depth] and container in layers and a[depth] != b[depth]:
            ra, rb = layers[container].get(a[depth]), layers[container].get(b[depth])
            return ra is not None and rb is not None and rb < ra
    return False


def trace(scene, renderer_cls) -> list[tuple[str, str, str, bool]]:
    """(caller, callee, function, callee already on the stack) of each counted call."""
    renderer_cls().render(scene)  # the process warm
    r = renderer_cls()
    calls: list = []

    def prof(frame, event, arg):
        if event != "call" or frame.f_back is None:
            return
        callee, caller = frame.f_globals.get("__name__", ""), frame.f_back.f_globals.get(
            "__name__", "")
        name = frame.f_code.co_name
        if (callee == caller or not callee.startswith("wgpu_shade")
                or not caller.startswith("wgpu_shade") or callee.startswith(SKIP)
                or (name.startswith("__") and name.endswith("__"))):
            return
        f, on_stack = frame.f_back.f_back, False
        while f is not None and not on_stack:
            on_stack = f.f_globals.get("__name__") == callee
            f = f.f_back
        calls.append((caller, callee, name, on_stack))

    sys.setprofile(prof)
    try:
        r.render(scene)
    finally:
        sys.setprofile(None)
    return calls


def report(name: str, calls: list, layers: dict) -> str:
    up = [c for c in calls if above(layers, c[0], c[1])]
    back = [c for c in calls if c[3]]
    lower = collections.Counter(
        (c[1], c[2]) for c in calls if c[0].startswith("wgpu_shade.gpu")
        and not c[1].startswith(("wgpu_shade.gpu", "wgpu_shade.api")))
    per_module = collections.Counter()
    for (mod, _), n in lower.items():
        per_module[mod] += n
    lines = [f"## {name}", "",
             f"- calls between modules: {len(calls)}, modules: "
             f"{len({c[1] for c in calls} | {c[0] for c in calls})}",
             f"- up a layer: {len(up)}" + "".join(f"\n  - {a} -> {b}.{f}" for a, b, f, _ in
                                               sorted(set(up))),
             f"- back into a module on the stack: {len(back)}" + "".join(
                 f"\n  - {a} -> {b}.{f}" for a, b, f, _ in sorted(set(back))),
             f"- from gpu into lower packages: {sum(lower.values())} calls into "
             f"{len(per_module)} modules; entered more than once: "
             + (", ".join(f"{m} ({n})" for m, n in per_module.most_common() if n > 1)
                or "none"),
             *(f"  - {m}.{f}: {n}" for (m, f), n in sorted(lower.items())), ""]
    return "\n".join(lines)


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--layers-from", type=Path, default=ROOT / "pyproject.toml")
    args = ap.parse_args()
    import wgpu_shade as ws
    from wgpu_shade.cli import default_scene

    layers = ranks(args.layers_from)
    gallery = ROOT / "examples" / "gallery"
    for name in SCENES:
        scene = default_scene() if name == "default" else ws.Scene.parse(
            gallery / f"{name}.json")
        print(report(name, trace(scene.set("render.width", 64).set("render.height", 48),
                                 ws.Renderer), layers))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
