"""The shader modules' sources: the WGSL files of wgsl/ concatenated (no macro language), the
binding declarations of bindings.py, and the fragment entry points, generated: one
:class:`FragmentOutput` per pass output times one entry per shading, all calling the same
``shade_<shading>`` of mesh.wgsl."""

from __future__ import annotations

import functools
import re
from collections.abc import Iterable
from dataclasses import dataclass

from ..plan import structs
from . import bindings

# the shipped sources are read once a process (modules are built from them again and again)
wgsl_source = functools.cache(structs.wgsl_source)

TEXTURE_PRELUDE = {False: "texture_none", True: "texture_map"}  # the stage interfaces
# per shading: its vertex input and output structs (texture_*.wgsl) and a fragment's eye depth
SHADINGS = {"flat": ("FlatIn", "FlatOut", "f.depth"),
            "gouraud": ("VertexIn", "SmoothOut", "f.depth"),
            "phong": ("VertexIn", "PhongOut", "-f.eye_position.z")}
INTERPOLATIONS = ("perspective", "screen")  # render.interpolation
# render.interpolation = screen, on every clipped triangle: the vertex stage hands on each
# perspective varying A times the clip w, and w; A·w and w are linear in clip space, so the
# clipper's new vertices get them right, and their perspective-correct quotient at a fragment
# is Σ b·A over the window barycentrics b, linear in the window: the Vulkan rule for
# NoPerspective outputs, kept by any clipper.  (lavapipe's own linear interpolation loses most
# of a triangle its clipper cut at a side of the frame.)
SCREEN_SUFFIX = "_screen"
INSTANCED_SUFFIX = "_instanced"  # the vertex entry of an instanced draw
_STRUCT = re.compile(r"struct (\w+Out) \{\n(.*?)\n\}", re.S)
_FIELD = re.compile(r"^\s*(@[^:]*?)\s*(\w+): ([\w<>]+),", re.M)


def _screen_forms(prelude: str) -> str:
    """For each *Out struct of a stage-interface prelude: its screen-space form (the same
    fields, a ``screen_w`` added) and the conversions to it and back."""
    out = []
    for name, body in _STRUCT.findall(prelude):
        fields = _FIELD.findall(body)
        last = max(int(m) for m in re.findall(r"@location\((\d+)\)", body))
        scaled = {f for a, f, _ in fields if "@interpolate(perspective)" in a}
        decl = "".join(f"    {a} {f}: {t},\n" for a, f, t in fields)
        there = ", ".join(f"o.{f} * w" if f in scaled else f"o.{f}" for _, f, _ in fields)
        back = ", ".join(f"s.{f} / s.screen_w" if f in scaled else f"s.{f}"
                         for _, f, _ in fields)
        out.append(
            f"struct {name}{SCREEN_SUFFIX} {{\n{decl}"
            f"    @location({last + 1}) @interpolate(perspective) screen_w: f32,\n}}\n\n"
            f"fn to_screen_{name}(o: {name}) -> {name}{SCREEN_SUFFIX} {{\n"
            f"    let w = o.clip.w;\n    return {name}{SCREEN_SUFFIX}({there}, w);\n}}\n\n"
            f"fn from_screen_{name}(s: {name}{SCREEN_SUFFIX}) -> {name} {{\n"
            f"    return {name}({back});\n}}\n")
    return "\n".join(out)


def vertex_entries(interpolation: str, many_materials: bool = False,
                   material_in: bool = False) -> str:
    """The vertex entry points: per shading, ``vs_<shading>`` for a draw of one mesh and
    ``vs_<shading>_instanced`` for instances of several (mesh.wgsl's load_draw, load_record),
    each around ``vertex_<shading>``, its output in screen-space form for
    render.interpolation = screen.  With ``many_materials`` each sets the vertex stage's front
    material (see FRONT_MATERIAL_VARYINGS), an instanced one from the instance attributes
    MaterialIn when ``material_in``."""
    read = "\n    vertex_material = material_at(front_row());" if many_materials else ""
    fetched = "\n    vertex_material = material_in(m);" if material_in else read
    loads = (("", "", f"load_draw(v.instance);{read}"),
             (INSTANCED_SUFFIX,
              ", t: ModelviewIn, r: InstanceIn" + (", m: MaterialIn" if material_in else ""),
              f"load_record(v.instance, t, r);{fetched}"))
    out = []
    for shading, (vin, vout, _) in SHADINGS.items():
        screen = interpolation == "screen"
        result = f"{vout}{SCREEN_SUFFIX}" if screen else vout
        value = f"to_screen_{vout}(vertex_{shading}(v))" if screen else f"vertex_{shading}(v)"
        for suffix, args, load in loads:
            out.append(f"@vertex\nfn vs_{shading}{suffix}(v: {vin}{args}) -> {result} {{\n"
                       f"    {load}\n    return {value};\n}}\n")
    return "".join(out)


@dataclass(frozen=True)
class FragmentOutput:
    """Where a pass puts the shaded colour: entry points ``fs_<shading><suffix>`` whose body is
    ``body`` with ``{color}`` the straight-alpha colour (``shade_<shading>(f, is_front)``) and
    ``{eye_depth}`` the fragment's eye depth."""

    suffix: str
    result: str  # the return type ("" for none)
    body: str
    builtins: str = ""  # further parameters

    def entry(self, shading: str) -> str:
        return f"fs_{shading}{self.suffix}"

    def wgsl(self, shading: str, interpolation: str = "perspective") -> str:
        _, struct, eye_depth = SHADINGS[shading]
        body = self.body.format(color=f"shade_{shading}(f, is_front)", eye_depth=eye_depth)
        result = f" -> {self.result}" if self.result else ""
        screen = interpolation == "screen"
        arg = f"f_screen: {struct}{SCREEN_SUFFIX}" if screen else f"f: {struct}"
        return (f"@fragment\nfn {self.entry(shading)}({arg}, "
                f"@builtin(front_facing) is_front: bool{self.builtins}){result} {{\n"
                + (f"    let f = from_screen_{struct}(f_screen);\n" if screen else "")
                + "    load_fragment_record(f.draw_id);\n"  # (mesh.wgsl)
                f"    {body}\n}}\n")


OPAQUE = FragmentOutput("", "@location(0) vec4<f32>", "return {color};")


@dataclass(frozen=True)
class ShaderPart:
    """What a pass adds to the mesh module: WGSL files, its bind group, its fragment outputs,
    and the device features (WGSL ``enable`` names) they need."""

    files: tuple[str, ...] = ()
    group: bindings.Group | None = None
    outputs: tuple[FragmentOutput, ...] = ()
    enables: tuple[str, ...] = ()

    def wgsl(self, interpolation: str = "perspective") -> str:
        groups = (self.group,) if self.group else ()
        return (wgsl_source(*self.files) + "\n" + bindings.declarations(groups)
                + "".join(o.wgsl(s, interpolation) for o in self.outputs for s in SHADINGS))


# The per-fragment stage's front material (mesh.wgsl's shade_phong): read from the materials'
# array, or, for a scene whose materials are a storage array, handed on from the vertex stage as
# flat varyings (lavapipe gathers a storage read lane by lane: a thousand cubes of a thousand
# materials spent ~25 of their ~56 ms in that read; a flat varying is the provoking vertex's
# bits, so the pixels are the same).  Back faces of two-sided meshes still read the array.  The
# vertex stage's front material, ``vertex_material``, is read from the array once a vertex, or
# for an instanced draw fetched with the instance (MaterialIn: Uniforms.fronts, each mesh's
# front material row; pipelines.front_material_layout) where the device has the attributes.
FRONT_MATERIAL = ("fn phong_front(f: PhongOut) -> Material {\n"
                  "    return material_at(front_row());\n}\n\n"
                  "fn vertex_front() -> Material {\n"
                  "    return material_at(front_row());\n}\n")
_MATERIAL_VARYINGS = (("material_ambient", "vec4<f32>", "m.ambient"),
                      ("material_diffuse", "vec4<f32>", "m.diffuse"),
                      ("material_specular", "vec4<f32>", "m.specular"),
                      ("material_emission", "vec4<f32>", "m.emission"),
                      ("material_scalars", "vec4<f32>",
                       "vec4<f32>(m.shininess, m.alpha, m.alpha_cutoff, 0.0)"),
                      ("material_words", "vec2<u32>", "vec2<u32>(m.spectrum_row, m.alpha_mode)"))
MATERIAL_IN = """
var<private> vertex_material: Material;

fn vertex_front() -> Material {
    return vertex_material;
}

struct MaterialIn {
    @location(16) ambient: vec4<f32>,
    @location(17) diffuse: vec4<f32>,
    @location(18) specular: vec4<f32>,
    @location(19) emission: vec4<f32>,
    @location(20) scalars: vec4<u32>,  // shininess, alpha, spectrum_row, alpha_cutoff: the bits
    @location(21) alpha_mode: u32,
}

fn material_in(m: MaterialIn) -> Material {
    return Material(m.ambient, m.diffuse, m.specular, m.emission, bitcast<f32>(m.scalars.x),
                    bitcast<f32>(m.scalars.y), m.scalars.z, bitcast<f32>(m.scalars.w),
                    m.alpha_mode, 0u, 0u, 0u);
}
"""
MATERIAL_LOCATION = 16  # MaterialIn's first location (after InstanceIn's, mesh.wgsl)
MATERIAL_ATTRIBUTES = 6  # its fields: a device needs locations up to 21
FRONT_MATERIAL_VARYINGS = (
    "fn phong_front(f: PhongOut) -> Material {\n"
    "    return Material(f.material_ambient, f.material_diffuse, f.material_specular,\n"
    "                    f.material_emission, f.material_scalars.x, f.material_scalars.y,\n"
    "                    f.material_words.x, f.material_scalars.z, f.material_words.y,\n"
    "                    0u, 0u, 0u);\n}\n")


def _material_varyings(prelude: str) -> str:
    """The prelude with the front material's fields added to PhongOut as flat varyings, filled
    by phong_out in the vertex stage."""
    body = re.search(r"struct PhongOut \{\n(.*?)\n\}", prelude, re.S)
    last = max(int(m) for m in re.findall(r"@location\((\d+)\)", body.group(1)))
    fields = "".join(f"\n    @location({last + 1 + k}) @interpolate(flat) {name}: {t},"
                     for k, (name, t, _) in enumerate(_MATERIAL_VARYINGS))
    out = prelude[:body.end(1)] + fields + prelude[body.end(1):]
    values = ", ".join(v for _, _, v in _MATERIAL_VARYINGS)
    ret = re.search(r"(fn phong_out\(.*?\n)(\s*)return PhongOut\((.*?)\);", out, re.S)
    return (out[:ret.start(2)] + f"{ret.group(2)}let m = vertex_material;"
            f"{ret.group(2)}return PhongOut({ret.group(3)}, {values});" + out[ret.end():])


def stage_interfaces(textured: bool, interpolation: str = "perspective",
                     many_materials: bool = False) -> str:
    """The texture prelude (the mesh stages' interfaces), with the front material as flat
    varyings when ``many_materials``, and their screen-space forms when
    ``render.interpolation`` is screen."""
    if interpolation not in INTERPOLATIONS:
        raise ValueError(f"interpolation: {interpolation!r} (allowed: {INTERPOLATIONS})")
    src = wgsl_source(TEXTURE_PRELUDE[textured])
    if many_materials:
        src = _material_varyings(src) + "\n" + FRONT_MATERIAL_VARYINGS + MATERIAL_IN
    else:
        src = src + "\n" + FRONT_MATERIAL
    return src + "\n" + _screen_forms(src) if interpolation == "screen" else src


SHADOW_PRELUDE = {False: "shadow_none", True: "shadow_map"}  # lights[i].shadow


def mesh_source(precision: str, textured: bool, parts: Iterable[ShaderPart],
                interpolation: str = "perspective", values: str | None = None,
                many_materials: bool = False, shadowed: bool = False,
                material_in: bool = False) -> str:
    """The mesh module: lighting arithmetic in ``precision``, the texture bindings when
    ``textured``, varyings interpolated by ``interpolation`` (perspective | screen), the opaque
    pass and every pass part given; ``values``: a value-specialised module's replacement for
    wgsl/values.wgsl (plan.baked), None for the uniforms; ``many_materials``: the materials in a
    storage array; ``shadowed``: the shadow maps' bindings and lookup (bindings.frame_group);
    ``material_in``: with many materials, instanced draws fetch their front material as
    instance attributes (vertex_entries)."""
    parts = list(parts)
    enables = (["f16"] if precision == "f16" else []) + [e for p in parts for e in p.enables]
    frame = bindings.frame_group(many_materials, shadowed)
    groups = (frame, bindings.DRAW) + ((bindings.TEXTURE,) if textured else ())
    src = (wgsl_source(f"precision_{precision}") + "\n"
           + stage_interfaces(textured, interpolation, many_materials) + "\n"
           + wgsl_source("structs", "instance", SHADOW_PRELUDE[shadowed])
           + "\n" + bindings.declarations(groups)
           + (wgsl_source("values") if values is None else values) + "\n"
           + wgsl_source("lighting", "fog", "mesh") + "\n"
           + vertex_entries(interpolation, many_materials, many_materials and material_in)
           + "".join(OPAQUE.wgsl(s, interpolation) for s in SHADINGS)
           + "".join(p.wgsl(interpolation) for p in parts))
    return "".join(f"enable {e};\n" for e in enables) + src


def shadow_source() -> str:
    """The shadow pass's module (depth only)."""
    return (wgsl_source("structs", "instance", "shadow_depth") + "\n"
            + bindings.declarations((bindings.SHADOW_PASS, bindings.DRAW)))


def composite_source(wide: bool) -> str:
    """The full-screen composites' module; ``wide``: the exact resolve reads the node pool in
    64-bit words (a device with shader-int64: oit_exact_read_64.wgsl), else in 32-bit ones."""
    reads, group = ("64", bindings.COMPOSITE_64) if wide else ("32", bindings.COMPOSITE)
    return (wgsl_source("structs", "oit_exact_read_" + reads, "composite") + "\n"
            + bindings.declarations((group,)))
