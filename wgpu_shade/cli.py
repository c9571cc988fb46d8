"""Command line: ``wgpu-shade render [SCENE.json] -o out.png [--format F] [--reference] [--info]``,
``wgpu-shade serve [--host 127.0.0.1] [--port 8000]`` (the HTTP service, ``service`` extra),
``wgpu-shade gallery OUT_DIR [--size N]`` (the example gallery, ``examples/gallery/``) and
``wgpu-shade batch INPUTS... -o OUT_DIR [--set PATH=V1,V2]`` (many scenes, sweeps; ``batch``)."""

from __future__ import annotations

import argparse
import json
import sys
from importlib import resources
from pathlib import Path

from . import gallery, service
from .api import NoAdapterError
from .batch import cli as batch_cli
from .encode import FORMATS, FormatError, format_for
from .scene import Scene, SceneError


def default_scene() -> Scene:
    """The built-in scene: coloured point lights, a spotlight, a headlight, fog, shiny and matte
    spheres on a floor."""
    text = (resources.files("wgpu_shade") / "scenes" / "default.json").read_text()
    return Scene.parse(text)


def _scene(args: argparse.Namespace, fmt: str) -> Scene:
    """The scene file (or the built-in one) with the command line's overrides, and the float
    colour or depth that ``fmt`` needs."""
    scene = Scene.parse(args.scene) if args.scene else default_scene()
    overrides = {k: v for k, v in (("width", args.width), ("height", args.height),
                                   ("shading", args.shading), ("msaa", args.msaa),
                                   ("color", args.color),
                                   ("interpolation", args.interpolation)) if v}
    if fmt in ("hdr", "png16"):
        overrides["hdr"] = True
    elif fmt == "depth":
        overrides["depth"] = True
    if overrides:
        data = scene.model_dump(exclude_unset=True)
        data["render"] = {**data.get("render", {}), **overrides}
        scene = Scene.parse(data)
    for text in args.sets:  # --set PATH=VALUE: the dotted paths of Scene.set
        path, values = _assignment(text)
        scene = scene.set(path, values[0])
    return scene


def _assignment(text: str) -> tuple[str, list]:
    from .scene.edit import PathError, parse_assignment

    try:
        path, values = parse_assignment(text)
    except PathError as e:
        raise SceneError(str(e)) from None
    if len(values) != 1:
        raise SceneError(f"--set {path}: render takes one value (batch sweeps several)")
    return path, values


def _render(args: argparse.Namespace) -> int:
    fmt = format_for(args.output, args.format)  # before rendering: a bad name fails at once
    scene = _scene(args, fmt)
    if args.reference:
        from .api import render_reference

        img = render_reference(scene)
    else:
        from .api import Renderer

        img = Renderer().render(scene)
    args.output.parent.mkdir(parents=True, exist_ok=True)
    img.save(args.output, fmt, scene.output)
    if args.info:
        shown = {k: v for k, v in img.info.items() if k in ("adapter", "variant", "triangles",
                                                             "pipelines_compiled", "ms")}
        print(json.dumps(shown, indent=2))
    print(f"wrote {args.output} ({img.width}x{img.height})", file=sys.stderr)
    return 0


def _bench(argv: list[str]) -> int:
    """Run benchmarks/tradeoff.py's main (a source checkout and the ``bench`` extra)."""
    import importlib.util

    path = Path(__file__).resolve().parent.parent / "benchmarks" / "tradeoff.py"
    if not path.is_file():
        print(f"wgpu-shade: bench needs a source checkout ({path} not found)", file=sys.stderr)
        return 2
    spec = importlib.util.spec_from_file_location("wgpu_shade_tradeoff", path)
    module = importlib.util.module_from_spec(spec)
    sys.modules[spec.name] = module  # its dataclasses look their module up
    spec.loader.exec_module(module)
    module.main(argv, prog="wgpu-shade bench")
    return 0


def main(argv: list[str] | None = None) -> int:
    argv = sys.argv[1:] if argv is None else argv
    if argv[:1] == ["bench"]:  # every later argument is the benchmark's own
        return _bench(argv[1:])
    p = argparse.ArgumentParser(prog="wgpu-shade", description=__doc__)
    sub = p.add_subparsers(dest="command", required=True)
    r = sub.add_parser("render", help="render a scene (default: the built-in one) to PNG or .npy")
    r.add_argument("scene", nargs="?", type=Path, help="scene JSON file")
    r.add_argument("-o", "--output", type=Path, default=Path("out.png"),
                   help="PNG, or .npy for float32 HDR colour (its folder is made if missing)")
    r.add_argument("--format", choices=list(FORMATS),
                   help="; ".join(f"{k}: {f.doc}" for k, f in FORMATS.items())
                   + " (default: from the -o suffix)")
    r.add_argument("--reference", action="store_true", help="use the float64 reference renderer")
    r.add_argument("--info", action="store_true", help="print adapter, shader variant, timings")
    r.add_argument("--width", type=int)
    r.add_argument("--height", type=int)
    r.add_argument("--shading", choices=["flat", "gouraud", "phong"])
    r.add_argument("--interpolation", choices=["perspective", "screen"],
                   help="varyings across a triangle: perspective-correct (default) or linear "
                        "in screen space (the lecture's scan-line rule)")
    r.add_argument("--msaa", type=int, choices=[1, 4])
    r.add_argument("--color", help="rgb or spectral:N (N wavelength bins, 4..405; 405: 1 nm)")
    r.add_argument("--set", dest="sets", action="append", default=[], metavar="PATH=VALUE",
                   help="set a dotted scene path to a JSON value, e.g. materials.m.shininess=10 "
                        "(repeatable; after the options above)")
    s = sub.add_parser("serve", help="the HTTP rendering service (FastAPI + uvicorn)")
    service.add_arguments(s)
    sub.add_parser("bench", add_help=False,
                   help="speed against accuracy benchmark (benchmarks/tradeoff.py; "
                        "`wgpu-shade bench --help`)")
    g = sub.add_parser("gallery", help="render the example gallery (examples/gallery/) to PNGs "
                                       "and an offline index.html")
    gallery.add_arguments(g)
    b = sub.add_parser("batch", help="render many scenes and sweeps to a folder with a "
                                     "manifest (local worker processes or Ray)")
    batch_cli.add_arguments(b)
    args = p.parse_args(argv)
    if args.command == "batch":
        return batch_cli.main(args)
    if args.command == "serve":
        return service.main(args)
    if args.command == "gallery":
        try:
            return gallery.run(args)
        except NoAdapterError as e:
            print(f"wgpu-shade: {e}", file=sys.stderr)
            return 2
    try:
        return _render(args)
    except (SceneError, NoAdapterError, FormatError) as e:
        print(f"wgpu-shade: {e}", file=sys.stderr)
        return 2


if __name__ == "__main__":
    sys.exit(main())
