"""Command line: ``wgpu-shade render [SCENE.json | MESH] -o out.png [--format F] [--reference]
[--info] [--dump-scene]``,
``wgpu-shade serve [--host 127.0.0.1] [--port 8000]`` (the HTTP service, ``service`` extra) and
``wgpu-shade gallery OUT_DIR [--size N]`` (the example gallery, ``examples/gallery/``)."""

from __future__ import annotations

import argparse
import sys
from importlib import resources
from pathlib import Path

from . import render_cli
from .api import NoAdapterError
from .encode import FORMATS, FormatError, needs
from .scene import Scene, SceneError


def default_scene() -> Scene:
    """The built-in scene: coloured point lights, a spotlight, a headlight, fog, shiny and matte
    spheres on a floor."""
    text = (resources.files("wgpu_shade") / "scenes" / "default.json").read_text()
    return Scene.parse(text)


def _scene(args: argparse.Namespace, fmt: str) -> Scene:
    """The scene file (or the built-in one) with the command line's overrides, and the float
    colour or depth that ``fmt`` needs."""
    scene = render_cli.source_scene(args.scene, default_scene())
    overrides = {k: v for k, v in (("width", args.width), ("height", args.height),
                                   ("shading", args.shading), ("msaa", args.msaa),
                                   ("color", args.color), ("transparency", args.transparency),
                                   ("profile", args.profile), ("depth", args.depth),
                                   ("interpolation", args.interpolation)) if v}
    overrides.update({k: True for k in needs(fmt or "png")})
    if overrides:
        data = scene.model_dump(exclude_unset=True)
        data["render"] = {**data.get("render", {}), **overrides}
        scene = Scene.parse(data)
    return scene


def _render(args: argparse.Namespace) -> int:
    if args.dump_scene:
        print(render_cli.dump(_scene(args, None)))
        return 0
    fmt = render_cli.check_output(args.output, args.format)  # before rendering
    scene = _scene(args, fmt)
    for note in render_cli.notes(scene):
        print(f"wgpu-shade: note: {note}", file=sys.stderr)
    if args.reference:
        from .api import render_reference

        img = render_reference(scene)
    else:
        from .api import Renderer

        img = Renderer().render(scene)
    img.save(args.output, fmt, scene.output)
    if args.info:
        print(render_cli.info(img))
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
    r = sub.add_parser("render", help="render a scene (default: the built-in one) or a mesh "
                                      "file to PNG, JPEG, WebP, OpenEXR or .npy")
    r.add_argument("scene", nargs="?", type=Path,
                   help="scene JSON file, or a mesh file (" + ", ".join(render_cli.MESH_SUFFIXES)
                   + ") rendered with a fitted camera and a headlight")
    r.add_argument("-o", "--output", type=Path, default=Path("out.png"),
                   help=".png, .jpg, .webp, .exr, .npy (float colour), .depth.npy (window "
                        "depth), .eye_depth.npy (eye-space depth); its folder is made if "
                        "missing; checked before rendering")
    r.add_argument("--format", choices=list(FORMATS),
                   help="; ".join(f"{k}: {f.doc}" for k, f in FORMATS.items())
                   + " (default: from the -o suffix)")
    r.add_argument("--reference", action="store_true", help="use the float64 reference renderer")
    r.add_argument("--info", action="store_true",
                   help="print adapter, shader variant, transparency mode, triangles, timings")
    r.add_argument("--dump-scene", action="store_true",
                   help="print the resolved scene (defaults filled in, fitted camera and "
                        "headlight included) as JSON, and render nothing")
    r.add_argument("--width", type=int)
    r.add_argument("--height", type=int)
    r.add_argument("--shading", choices=["flat", "gouraud", "phong"])
    r.add_argument("--interpolation", choices=["perspective", "screen"],
                   help="varyings across a triangle: perspective-correct (default) or linear "
                        "in screen space (the lecture's scan-line rule)")
    r.add_argument("--msaa", type=int, choices=[1, 4])
    r.add_argument("--color", help="rgb or spectral:N (N wavelength bins, 4..405; 405: 1 nm)")
    r.add_argument("--transparency", metavar="MODE", help=render_cli.TRANSPARENCY_HELP)
    r.add_argument("--profile", choices=["standard", "gl"],
                   help="defaults: standard, or gl (OpenGL 2.1's: linear output, no blending)")
    r.add_argument("--depth", action="store_true",
                   help="also render depth: an .exr gets a Z channel (eye-space depth)")
    # serve's and gallery's modules are imported only for those commands (a render's start)
    command = argv[0] if argv else None
    s = sub.add_parser("serve", help="the HTTP rendering service (FastAPI + uvicorn)")
    if command == "serve":
        from . import service

        service.add_arguments(s)
    sub.add_parser("bench", add_help=False,
                   help="speed against accuracy benchmark (benchmarks/tradeoff.py; "
                        "`wgpu-shade bench --help`)")
    g = sub.add_parser("gallery", help="render the example gallery (examples/gallery/) to PNGs "
                                       "and an offline index.html")
    if command == "gallery":
        from . import gallery

        gallery.add_arguments(g)
    t = sub.add_parser("tune", help="the cheapest settings within an error budget (or the most "
                       "accurate within a frame time), measured on the scene against the "
                       "float64 reference")
    if command == "tune":
        from .tuning import cli as tune_cli

        tune_cli.add_arguments(t)
    args = p.parse_args(argv)
    if args.command == "tune":
        from .tuning import cli as tune_cli

        return tune_cli.run(args)
    if args.command == "serve":
        from . import service

        return service.main(args)
    if args.command == "gallery":
        from . import gallery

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
