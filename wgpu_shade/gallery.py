"""The example gallery: the lighting lecture's figures, rendered and measured.

``examples/gallery/gallery.json`` lists groups of scenes (one group per idea of the lecture, each
with a caption stating the formula it shows); the scenes are JSON files beside it.
:func:`render_gallery` renders every scene on the GPU, times it, measures it against the float64
reference (:func:`wgpu_shade.reference.render_reference`) and writes the PNGs and an offline
``index.html`` (inline CSS and script only, no network).

Command line (a source checkout)::

    wgpu-shade gallery OUT_DIR [--size N]          # or: python -m wgpu_shade.gallery OUT_DIR
    python -m wgpu_shade.gallery --write-goldens   # tests/golden/*.png at the test's size (96)
"""

from __future__ import annotations

import argparse
import html
import json
import sys
import time
from collections.abc import Iterable
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np

from .scene import Scene

if TYPE_CHECKING:
    from .api import Renderer

ROOT = Path(__file__).resolve().parent.parent
# an installed wheel carries the scenes inside the package; a source checkout has examples/
_PACKAGED = Path(__file__).resolve().parent / "examples" / "gallery"
GALLERY_DIR = _PACKAGED if _PACKAGED.is_dir() else ROOT / "examples" / "gallery"
GOLDEN_DIR = ROOT / "tests" / "golden"
GOLDEN_SIZE = 96  # the size tests/test_gallery.py renders at


@dataclass(frozen=True)
class Entry:
    """One scene of the gallery: its group, file name stem, label and parsed scene."""

    group: str
    name: str
    label: str
    scene: Scene


@dataclass(frozen=True)
class Figure:
    """A pre-rendered image of a group (the physical reference's figures: Mitsuba takes
    minutes and the truth extra, so ``docs/gen/truth_figures.py --write`` renders them once and
    they are shipped beside the scenes): its file, relative to the gallery folder, and label."""

    file: str
    label: str


@dataclass(frozen=True)
class Group:
    id: str
    title: str
    caption: str
    entries: tuple[Entry, ...]
    figures: tuple[Figure, ...] = ()


@dataclass(frozen=True)
class Result:
    """A rendered entry: where its PNG is, its settings, timing and error against the
    reference over all pixels (RGB, 8-bit LSB; ``over_2lsb``: the share of pixels off by more
    than 2 LSB, silhouette pixels the two rasterisers cover differently among them)."""

    entry: Entry
    png: Path
    width: int
    height: int
    settings: dict[str, str]
    gpu_ms: float
    reference_ms: float
    max_lsb: int
    rmse_lsb: float
    over_2lsb: float


def sized(scene: Scene, size: int | None) -> Scene:
    """The scene with its longer image side set to ``size`` (aspect ratio kept)."""
    if size is None:
        return scene
    w, h = scene.render.width, scene.render.height
    k = size / max(w, h)
    r = scene.render.model_copy(update={"width": max(1, round(w * k)),
                                        "height": max(1, round(h * k))})
    return scene.model_copy(update={"render": r})


def load(directory: Path = GALLERY_DIR) -> tuple[str, list[Group]]:
    """The gallery's title and groups from ``directory/gallery.json``."""
    manifest = json.loads((directory / "gallery.json").read_text())
    groups = []
    for g in manifest["groups"]:
        entries = tuple(Entry(g["id"], s.get("name", Path(s["file"]).stem), s["label"],
                              _scene(directory, s)) for s in g.get("scenes", []))
        figures = tuple(Figure(f["file"], f["label"]) for f in g.get("figures", []))
        groups.append(Group(g["id"], g["title"], g["caption"], entries, figures))
    return manifest["title"], groups


def _scene(directory: Path, entry: dict) -> Scene:
    """An entry's scene: its file, with the entry's ``render`` settings (if any) over its own
    (one scene shown in several modes; the entry then needs its own ``name``)."""
    path = directory / entry["file"]
    if "render" not in entry:
        return Scene.parse(path)
    data = json.loads(path.read_text())
    data["render"] = {**data.get("render", {}), **entry["render"]}
    return Scene.parse(data, base_dir=path.resolve().parent)


def settings_of(scene: Scene) -> dict[str, str]:
    """The render settings a reader needs to reproduce the figure."""
    r = scene.render
    s = {"shading": r.shading, "specular": r.specular, "profile": r.profile,
         "output": scene.output, "msaa": str(r.msaa), "lights": str(len(scene.lights))}
    if scene.fog_mode != "none":
        s["fog"] = scene.fog_mode
    if r.color != "rgb":
        s["color"] = r.color
    if r.interpolation != "perspective":
        s["interpolation"] = r.interpolation
    if any(scene.material_of(m.material).opacity < 1 for m in scene.meshes):
        s["transparency"] = scene.transparency
    return s


def error_lsb(gpu: np.ndarray, ref: np.ndarray) -> tuple[int, float, float]:
    """Max and RMSE of the RGB difference between two 8-bit images in LSB, and the share of
    pixels off by more than 2 LSB."""
    d = gpu[..., :3].astype(np.float64) - ref[..., :3].astype(np.float64)
    over = float((np.abs(d).max(-1) > 2).mean())
    return int(np.abs(d).max()), float(np.sqrt(np.mean(d * d))), over


def _progress(items: list[Entry], show: bool) -> Iterable[Entry]:
    if not show:
        return items
    from tqdm import tqdm

    return tqdm(items, desc="gallery", unit="scene", file=sys.stderr)


def render_gallery(out_dir: Path, size: int | None = None, renderer: Renderer | None = None,
                   directory: Path = GALLERY_DIR, progress: bool = True) -> list[Result]:
    """Render every gallery scene into ``out_dir`` (PNGs and ``index.html``)."""
    from .api import Renderer, render_reference

    out_dir.mkdir(parents=True, exist_ok=True)
    title, groups = load(directory)
    renderer = renderer or Renderer()
    entries = [e for g in groups for e in g.entries]
    results = []
    for e in _progress(entries, progress):
        scene = sized(e.scene, size)
        renderer.render(scene)  # the first frame compiles pipelines: time the second
        t0 = time.perf_counter()
        img = renderer.render(scene)
        gpu_ms = 1e3 * (time.perf_counter() - t0)
        t0 = time.perf_counter()
        ref = render_reference(scene)
        ref_ms = 1e3 * (time.perf_counter() - t0)
        mx, rmse, over = error_lsb(img.color, ref.color)
        png = img.save(out_dir / f"{e.name}.png")
        results.append(Result(e, png, img.width, img.height, settings_of(scene), gpu_ms, ref_ms,
                              mx, rmse, over))
    for f in (f for g in groups for f in g.figures):  # shipped as rendered: copied
        (out_dir / Path(f.file).name).write_bytes((directory / f.file).read_bytes())
    (out_dir / "index.html").write_text(index_html(title, groups, results))
    return results


_CSS = """
body { font-family: sans-serif; background: #1d1f24; color: #e6e6e6; margin: 1.5em; }
h1 { font-size: 1.4em; } h2 { font-size: 1.1em; margin: 1.6em 0 0.3em; }
p.caption { max-width: 60em; color: #c8c8c8; }
.grid { display: flex; flex-wrap: wrap; gap: 1em; }
figure { margin: 0; background: #2a2d34; padding: 0.6em; border-radius: 4px; }
figure img { display: block; image-rendering: pixelated; }
figcaption { font-size: 0.8em; margin-top: 0.4em; }
figcaption b { display: block; font-size: 1.1em; }
figcaption code { color: #9fd0ff; }
#status { position: fixed; top: 0.5em; right: 0.8em; margin: 0; color: #8f8; }
"""

_SCRIPT = """
window.addEventListener("load", function () {
  var imgs = document.images, ok = 0;
  for (var i = 0; i < imgs.length; i++) {
    if (imgs[i].complete && imgs[i].naturalWidth > 0) ok++;
  }
  var s = "loaded " + ok + "/" + imgs.length;
  document.getElementById("status").textContent = s;
  document.title = s;
});
"""


def _figure(r: Result) -> str:
    e = html.escape
    settings = " ".join(f"{k}=<code>{e(v)}</code>" for k, v in r.settings.items())
    zoom = max(1, 256 // max(r.width, r.height))  # small test renders shown enlarged
    return (f'<figure id="{e(r.entry.name)}"><img src="{e(r.png.name)}" alt="{e(r.entry.label)}"'
            f' width="{zoom * r.width}" height="{zoom * r.height}">'
            f"<figcaption><b>{e(r.entry.label)}</b>{settings}<br>"
            f"{r.width}×{r.height}, GPU {r.gpu_ms:.1f} ms, reference {r.reference_ms:.0f} ms<br>"
            f"error vs float64 reference: max {r.max_lsb} LSB, RMSE {r.rmse_lsb:.2f} LSB, "
            f"{100 * r.over_2lsb:.1f}% of pixels &gt; 2 LSB"
            f"</figcaption></figure>")


def _prerendered(f: Figure) -> str:
    e = html.escape
    name = Path(f.file).name
    return (f'<figure id="{e(Path(name).stem)}"><img src="{e(name)}" alt="{e(f.label)}">'
            f"<figcaption><b>{e(f.label)}</b>Mitsuba 3 (the physical reference), rendered by "
            f"<code>docs/gen/truth_figures.py --write</code>, not by the gallery"
            f"</figcaption></figure>")


def index_html(title: str, groups: list[Group], results: list[Result]) -> str:
    """An offline page: each group's caption over a grid of its images."""
    by_name = {r.entry.name: r for r in results}
    parts = []
    for g in groups:
        figs = "\n".join([*(_figure(by_name[en.name]) for en in g.entries if en.name in by_name),
                          *(_prerendered(f) for f in g.figures)])
        parts.append(f'<section id="{html.escape(g.id)}"><h2>{html.escape(g.title)}</h2>'
                     f'<p class="caption">{html.escape(g.caption)}</p>'
                     f'<div class="grid">\n{figs}\n</div></section>')
    body = "\n".join(parts)
    return (f'<!DOCTYPE html>\n<html lang="en"><head><meta charset="utf-8">'
            f"<title>{html.escape(title)}</title><style>{_CSS}</style></head>\n<body>"
            f'<pre id="status">loading</pre><h1>{html.escape(title)}</h1>\n{body}\n'
            f"<script>{_SCRIPT}</script></body></html>\n")


def write_goldens(golden_dir: Path = GOLDEN_DIR, size: int = GOLDEN_SIZE) -> list[Path]:
    """Render the gallery at ``size`` on this adapter into ``golden_dir`` (the test's goldens)."""
    from .api import Renderer

    golden_dir.mkdir(parents=True, exist_ok=True)
    _, groups = load()
    renderer = Renderer()
    paths = []
    for e in _progress([e for g in groups for e in g.entries], True):
        paths.append(renderer.render(sized(e.scene, size)).save(golden_dir / f"{e.name}.png"))
    return paths


def add_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument("out_dir", type=Path, help="where the PNGs and index.html go")
    p.add_argument("--size", type=int, help="longer image side in pixels (default: each "
                                            "scene's own size)")


def run(args: argparse.Namespace) -> int:
    results = render_gallery(args.out_dir, args.size)
    print(f"wrote {len(results)} images and {args.out_dir / 'index.html'}", file=sys.stderr)
    return 0


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(prog="python -m wgpu_shade.gallery", description=__doc__,
                                formatter_class=argparse.RawDescriptionHelpFormatter)
    if argv is None:
        argv = sys.argv[1:]
    if argv[:1] == ["--write-goldens"]:
        paths = write_goldens()
        print(f"wrote {len(paths)} goldens to {GOLDEN_DIR}", file=sys.stderr)
        return 0
    add_arguments(p)
    return run(p.parse_args(argv))


if __name__ == "__main__":
    sys.exit(main())
