"""Command line: ``wgpu-shade render [SCENE.json | MESH] -o out.png [--format F] [--reference]
[--info] [--dump-scene] [--set PATH=VALUE]``,
``wgpu-shade serve [--host 127.0.0.1] [--port 8000]`` (the HTTP service, ``service`` extra),
``wgpu-shade gallery OUT_DIR [--size N]`` (the example gallery, ``examples/gallery/``),
``wgpu-shade batch INPUTS... -o OUT_DIR [--set PATH=V1,V2]`` (many scenes, sweeps) and
``wgpu-shade tune SCENE --max-rmse R`` (the cheapest settings within an error budget)."""

from __future__ import annotations

import argparse
import gc
import sys
from importlib import resources
from pathlib import Path

from . import render_cli
from .api import NoAdapterError
from .encode import FORMATS, FormatError, needs
from .scene import Scene, SceneError, sources
from .scene.sources import MESH_SUFFIXES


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
    if args.up:
        scene = scene.set("up", args.up)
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
    if args.dump_scene:
        print(render_cli.dump(_scene(args, None)))
        return 0
    fmt = render_cli.check_output(args.output, args.format)  # before rendering
    scene = _scene(args, fmt)
    mesh_file = args.scene is not None and sources.is_mesh_path(args.scene)
    for note in render_cli.notes(scene, mesh_file):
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


def _add_render_arguments(r: argparse.ArgumentParser) -> None:
    r.add_argument("scene", nargs="?", type=Path,
                   help="scene JSON file, or a mesh file (" + ", ".join(MESH_SUFFIXES)
                   + ") rendered with a fitted camera and a headlight")
    r.add_argument("-o", "--output", type=Path, default=Path("out.png"),
                   help=render_cli.output_help())  # both: encode.FORMATS as it is now
    r.add_argument("--format", choices=list(FORMATS), help=render_cli.format_help())
    r.add_argument("--reference", action="store_true", help="use the float64 reference renderer")
    r.add_argument("--info", action="store_true",
                   help="print adapter, shader variant, transparency mode, triangles, timings")
    r.add_argument("--dump-scene", action="store_true",
                   help="print the resolved scene (defaults filled in, fitted camera and "
                        "headlight included) as JSON, and render nothing")
    r.add_argument("--width", type=int)
    r.add_argument("--height", type=int)
    r.add_argument("--shading", choices=["flat", "gouraud", "phong"])
    r.add_argument("--up", choices=["y", "z"],
                   help="the up axis a mesh file is framed with (default: y; an STL file "
                        "resting on z = 0 is taken as z-up)")
    r.add_argument("--interpolation", choices=["perspective", "screen"],
                   help="varyings across a triangle: perspective-correct (default) or linear "
                        "in screen space (the lecture's scan-line rule)")
    r.add_argument("--msaa", type=int, choices=[1, 4])
    r.add_argument("--color", help="rgb or spectral:N (N wavelength bins, 4..405; 405: 1 nm)")
    r.add_argument("--transparency", metavar="MODE", help=render_cli.transparency_help())
    r.add_argument("--profile", choices=["standard", "gl"],
                   help="defaults: standard, or gl (OpenGL 2.1's: linear output, no blending)")
    r.add_argument("--depth", action="store_true",
                   help="also render depth: an .exr gets a Z channel (eye-space depth)")
    r.add_argument("--set", dest="sets", action="append", default=[], metavar="PATH=VALUE",
                   help="set a dotted scene path to a JSON value, e.g. materials.m.shininess=10 "
                        "(repeatable; after the options above)")


# the other commands, each in its own module, imported only when it runs (a render's start)
FRONT_ENDS = {
    "serve": "the HTTP rendering service (FastAPI + uvicorn)",
    "gallery": "render the example gallery (examples/gallery/) to PNGs and an offline index.html",
    "tune": "the cheapest settings within an error budget (or the most accurate within a frame "
            "time), measured on the scene against the float64 reference",
    "batch": "render many scenes and sweeps to a folder with a manifest (local worker processes "
             "or Ray)",
    "truth": "the scene through the physical reference (Mitsuba 3): HDR radiance and its noise",
}


def _front_end(command: str):
    """The module of a command of FRONT_ENDS: it has add_arguments(parser) and main(args)."""
    if command == "serve":
        from . import service as module
    elif command == "gallery":
        from . import gallery as module
    elif command == "tune":
        from .tuning import cli as module
    elif command == "truth":
        from . import truth_cli as module
    else:
        from .batching import cli as module
    return module


def run() -> int:
    """The ``wgpu-shade`` console script: :func:`main` in a process that ends right after.
    For ``render`` (one image) the cyclic collector is off: its passes over the objects a
    first image makes (cffi types, wgpu descriptors, the scene's arrays; few cycles) are
    ~30 ms.  At the end the objects are frozen out of it, so the interpreter's exit skips its
    collections over them (~0.1 s).  Exit handlers, buffered output and everything freed by
    reference count still run; the image is written and closed before this returns."""
    if sys.argv[1:2] == ["render"]:
        gc.disable()
    code = main()
    sys.stdout.flush()
    sys.stderr.flush()
    gc.freeze()
    return code


def main(argv: list[str] | None = None) -> int:
    argv = sys.argv[1:] if argv is None else argv
    if argv[:1] == ["bench"]:  # every later argument is the benchmark's own
        return _bench(argv[1:])
    p = argparse.ArgumentParser(prog="wgpu-shade", description=render_cli.plain(__doc__))
    sub = p.add_subparsers(dest="command", required=True)
    _add_render_arguments(sub.add_parser(
        "render", help="render a scene (default: the built-in one) or a mesh file to PNG, "
                       "JPEG, WebP, OpenEXR or .npy"))
    sub.add_parser("bench", add_help=False,
                   help="speed against accuracy benchmark (benchmarks/tradeoff.py; "
                        "`wgpu-shade bench --help`)")
    command = argv[0] if argv else None
    for name, help_text in FRONT_ENDS.items():
        parser = sub.add_parser(name, help=help_text)
        if name == command:  # only the command that runs imports its module
            _front_end(name).add_arguments(parser)
    args = p.parse_args(argv)
    if args.command in ("serve", "tune", "batch", "truth"):
        return _front_end(args.command).main(args)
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
    sys.exit(run())
