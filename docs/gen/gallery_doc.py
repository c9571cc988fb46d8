"""The lecture page from examples/gallery/gallery.json: each group's formula (its caption),
the scene fields its figures set (linked to the scene reference) and the figures themselves.

A figure's PNG is docs/gallery/<name>.png when that file exists (rendered with
``python docs/gen/gallery_doc.py --write``), else it is rendered while the site is built, so
a new gallery scene needs no docs edit."""

from __future__ import annotations

import json
import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))
import schema_doc  # noqa: E402

ROOT = Path(__file__).resolve().parents[2]
GALLERY = ROOT / "examples" / "gallery"
IMAGES = ROOT / "docs" / "gallery"  # committed renders; the page links gallery/<name>.png
PAGE = "lecture.md"


def manifest() -> dict:
    return json.loads((GALLERY / "gallery.json").read_text())


def scene_json(entry: dict) -> dict:
    """An entry's scene as the reader would write it: the file, the entry's render overrides
    on top (as wgpu_shade.gallery does)."""
    data = json.loads((GALLERY / entry["file"]).read_text())
    if "render" in entry:
        data["render"] = {**data.get("render", {}), **entry["render"]}
    return data


def name_of(entry: dict) -> str:
    return entry.get("name", Path(entry["file"]).stem)


def render_png(name: str) -> bytes:
    """The figure rendered at its own size (as ``wgpu-shade gallery`` renders it)."""
    from wgpu_shade import Renderer
    from wgpu_shade.encode import png8_pillow
    from wgpu_shade.gallery import load

    _, groups = load(GALLERY)
    entry = next(e for g in groups for e in g.entries if e.name == name)
    return png8_pillow(_renderer(Renderer).render(entry.scene).color)


_RENDERER: list = []


def _renderer(cls):
    if not _RENDERER:
        _RENDERER.append(cls())
    return _RENDERER[0]


# how a model's fields are written in a scene (lights[].spot_cutoff, materials.*.diffuse, ...)
PATHS = {"Scene": "", "Camera": "camera.", "RenderSettings": "render.",
         "LightModel": "light_model.", "Light": "lights[].", "Material": "materials.*.",
         "Mesh": "meshes[].", "Fog": "fog.",
         "Transform": "meshes[].transform.", "Spectrum": "spectrum.",
         "Distribution": "lights[].distribution."}


def _link(model: str, field: str) -> str:
    label = PATHS.get(model, model.lower() + ".") + field
    return f"[`{label}`](scene/reference.md#{schema_doc.anchor(model, field)})"


# fields that stage a figure (where the camera is, the image size, which shape) rather than
# show its idea: each group lists them apart
STAGING = {("Camera", f) for f in ("eye", "center", "up", "fovy", "near", "far")} | {
    ("RenderSettings", "width"), ("RenderSettings", "height"), ("RenderSettings", "background"),
    ("Light", "position"), ("Mesh", "primitive"), ("Mesh", "radius"), ("Mesh", "size"),
    ("Mesh", "tube_radius"), ("Mesh", "material"), ("Mesh", "transform")} | {
    ("Transform", f) for f in ("matrix", "translate", "rotate", "scale")}


def frequent(ms: dict) -> set[tuple[str, str]]:
    """Fields that most gallery scenes set (the materials' colours, the global ambient, ...):
    a group's own idea is in the fields few other scenes set."""
    scenes = [s for g in manifest()["groups"] for s in g.get("scenes", [])]
    counts: dict[tuple[str, str], int] = {}
    for s in scenes:
        for k in schema_doc.fields_used(scene_json(s), ms=ms):
            counts[k] = counts.get(k, 0) + 1
    return {k for k, n in counts.items() if n > len(scenes) / 2}


def group_markdown(group: dict, ms: dict, common: set) -> str:
    lines = [f"## {group['title']} {{#{group['id']}}}", "", group["caption"], ""]
    used: dict[tuple[str, str], None] = {}
    for s in group.get("scenes", []):
        used.update(dict.fromkeys(schema_doc.fields_used(scene_json(s), ms=ms)))
    # the containers (Scene.lights, Scene.render, ...) say little: list the fields in them
    leaves = [k for k in used if k[0] != "Scene"]
    idea = ([k for k in leaves if k not in common]
            or [k for k in leaves if k not in STAGING])  # an idea made of the common fields
    rest = [k for k in leaves if k not in idea]
    if idea:
        lines += ["**Fields that control it:** " + ", ".join(_link(*k) for k in idea), ""]
    if rest:
        lines += ["*Also set (as in most figures):* " + ", ".join(_link(*k) for k in rest), ""]
    figs = []
    for s in group.get("scenes", []):
        n = name_of(s)
        figs.append(f'<figure markdown="span">\n![{s["label"]}](gallery/{n}.png)\n'
                    f'<figcaption>{s["label"]}</figcaption>\n</figure>')
    for f in group.get("figures", []):  # pre-rendered (docs/gen/figures.py copies them)
        name = Path(f["file"]).name
        figs.append(f'<figure markdown="span">\n![{f["label"]}](figures/{name})\n'
                    f'<figcaption>{f["label"]} (Mitsuba 3, pre-rendered)</figcaption>\n</figure>')
    lines += ['<div class="gallery" markdown>', *figs, "</div>", ""]
    for s in group.get("scenes", []):
        text = json.dumps(scene_json(s), indent=1, ensure_ascii=False)
        lines += [f'??? example "{name_of(s)}: `examples/gallery/{s["file"]}`'
                  f'{" with " + json.dumps(s["render"]) if "render" in s else ""}"', "",
                  "    ```json", *("    " + t for t in text.splitlines()), "    ```", ""]
    return "\n".join(lines)


def lecture_markdown() -> str:
    ms = schema_doc.models()
    common = STAGING | frequent(ms)
    return "\n".join(group_markdown(g, ms, common) for g in manifest()["groups"])


def figure_names() -> list[str]:
    return [name_of(s) for g in manifest()["groups"] for s in g.get("scenes", [])]


def main(argv: list[str]) -> int:
    if argv != ["--write"]:
        print("usage: python docs/gen/gallery_doc.py --write   (renders docs/gallery/*.png)")
        return 2
    IMAGES.mkdir(exist_ok=True)
    for n in figure_names():
        (IMAGES / f"{n}.png").write_bytes(render_png(n))
        print("wrote", IMAGES / f"{n}.png")
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
