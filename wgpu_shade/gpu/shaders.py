"""The shader modules' sources: the WGSL files of wgsl/ concatenated (no macro language), the
binding declarations of bindings.py, and the fragment entry points, generated: one
:class:`FragmentOutput` per pass output times one entry per shading, all calling the same
``shade_<shading>`` of mesh.wgsl."""

from __future__ import annotations

from collections.abc import Iterable
from dataclasses import dataclass

from ..plan.structs import wgsl_source
from . import bindings

TEXTURE_PRELUDE = {False: "texture_none", True: "texture_map"}  # the stage interfaces
# render.interpolation -> the attribute of every varying that is not flat.  WGSL interpolation
# attributes cannot depend on override constants, so the choice is made when the module is
# built: the preludes write ``@interpolate(perspective)`` on each such varying, and the
# ``screen`` module has it replaced (the only change between the two).
INTERPOLATION = {"perspective": "@interpolate(perspective)", "screen": "@interpolate(linear)"}
# per shading: its fragment input struct (texture_*.wgsl) and the eye depth of a fragment
SHADINGS = {"flat": ("FlatOut", "f.depth"), "gouraud": ("SmoothOut", "f.depth"),
            "phong": ("PhongOut", "-f.eye_position.z")}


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

    def wgsl(self, shading: str) -> str:
        struct, eye_depth = SHADINGS[shading]
        body = self.body.format(color=f"shade_{shading}(f, is_front)", eye_depth=eye_depth)
        result = f" -> {self.result}" if self.result else ""
        return (f"@fragment\nfn {self.entry(shading)}(f: {struct}, "
                f"@builtin(front_facing) is_front: bool{self.builtins}){result} {{\n"
                f"    instance = f.draw_id;\n"  # the fragment's instance (mesh.wgsl)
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

    def wgsl(self) -> str:
        groups = (self.group,) if self.group else ()
        return (wgsl_source(*self.files) + "\n" + bindings.declarations(groups)
                + "".join(o.wgsl(s) for o in self.outputs for s in SHADINGS))


def stage_interfaces(textured: bool, interpolation: str = "perspective") -> str:
    """The texture prelude (the mesh stages' interfaces), its varyings interpolated as
    ``render.interpolation`` says."""
    src = wgsl_source(TEXTURE_PRELUDE[textured])
    return src.replace(INTERPOLATION["perspective"], INTERPOLATION[interpolation])


def mesh_source(precision: str, textured: bool, parts: Iterable[ShaderPart],
                interpolation: str = "perspective", values: str | None = None) -> str:
    """The mesh module: lighting arithmetic in ``precision``, the texture bindings when
    ``textured``, varyings interpolated by ``interpolation`` (perspective | screen), the opaque
    pass and every pass part given; ``values``: a value-specialised module's replacement for
    wgsl/values.wgsl (plan.baked), None for the uniforms."""
    parts = list(parts)
    enables = (["f16"] if precision == "f16" else []) + [e for p in parts for e in p.enables]
    groups = (bindings.FRAME, bindings.DRAW) + ((bindings.TEXTURE,) if textured else ())
    src = (wgsl_source(f"precision_{precision}") + "\n"
           + stage_interfaces(textured, interpolation) + "\n" + wgsl_source("structs")
           + "\n" + bindings.declarations(groups)
           + (wgsl_source("values") if values is None else values) + "\n"
           + wgsl_source("lighting", "fog", "mesh") + "\n"
           + "".join(OPAQUE.wgsl(s) for s in SHADINGS)
           + "".join(p.wgsl() for p in parts))
    return "".join(f"enable {e};\n" for e in enables) + src


def composite_source() -> str:
    """The full-screen composites' module."""
    return (wgsl_source("structs", "composite") + "\n"
            + bindings.declarations((bindings.COMPOSITE,)))
