"""Every shader resource binding, declared once (as pygfx does): a :class:`Binding` writes its
WGSL declaration and its bind group layout entry, a :class:`Group` the declarations of a bind
group and its layout.  The shader sources hold no ``@group`` lines: the renderer puts
:meth:`Group.wgsl` into the modules it builds (wgsl/ names the variables in its comments).
Adding a binding changes one place: here."""

from __future__ import annotations

from collections.abc import Iterable
from dataclasses import dataclass, replace

import wgpu

from ..plan.structs import struct_dtypes
from .keys import descriptor_key

FRAGMENT = wgpu.ShaderStage.FRAGMENT
VERTEX = wgpu.ShaderStage.VERTEX
VERTEX_FRAGMENT = wgpu.ShaderStage.VERTEX | wgpu.ShaderStage.FRAGMENT

_BUFFERS = {"uniform": "<uniform>", "storage": "<storage, read_write>",
            "read-only-storage": "<storage, read>"}
_TEXTURES = {"texture": "float", "depth": "depth", "unfilterable": "unfilterable-float"}


@dataclass(frozen=True)
class Binding:
    """One resource: ``kind`` is a buffer type (uniform, storage, read-only-storage), a texture
    sample type (texture, depth, unfilterable) or sampler."""

    index: int
    name: str
    kind: str
    wgsl_type: str
    visibility: int = FRAGMENT
    dynamic: bool = False  # a dynamic-offset uniform: at least one ``wgsl_type`` struct long
    view: str = "2d"  # a texture's view dimension

    def declaration(self, group: int) -> str:
        return (f"@group({group}) @binding({self.index}) var{_BUFFERS.get(self.kind, '')} "
                f"{self.name}: {self.wgsl_type};")

    def layout_entry(self) -> dict:
        entry: dict = {"binding": self.index, "visibility": self.visibility}
        if self.kind in _BUFFERS:
            entry["buffer"] = {"type": self.kind}
            if self.dynamic:
                entry["buffer"].update(has_dynamic_offset=True,
                                       min_binding_size=struct_dtypes()[self.wgsl_type].itemsize)
        elif self.kind in ("sampler", "comparison"):
            entry["sampler"] = {"type": "filtering" if self.kind == "sampler" else "comparison"}
        else:
            entry["texture"] = {"sample_type": _TEXTURES[self.kind], "view_dimension": self.view}
        return entry

    def resource(self, value) -> object:
        """A bind group entry's resource: a buffer is bound whole unless given as a dict."""
        if self.kind in _BUFFERS and not isinstance(value, dict):
            return {"buffer": value}
        return value


@dataclass(frozen=True, eq=False)  # compared and hashed by identity: cheap cache keys
class Group:
    """The bindings of bind group ``index`` (the layouts are made from them: see Layouts)."""

    name: str
    index: int
    bindings: tuple[Binding, ...]

    def wgsl(self) -> str:
        return "\n".join(b.declaration(self.index) for b in self.bindings) + "\n"

    def layout_entries(self) -> list[dict]:
        return [b.layout_entry() for b in self.bindings]

    def subset(self, name: str, *names: str) -> Group:
        """The group as an entry point that uses only the bindings ``names`` sees it."""
        return Group(name, self.index, tuple(b for b in self.bindings if b.name in names))

    def entries(self, **resources) -> list[dict]:
        """Bind group entries, resources given by binding name."""
        if set(resources) != {b.name for b in self.bindings}:
            raise TypeError(f"group {self.name}: resources {sorted(resources)} for bindings "
                            f"{[b.name for b in self.bindings]}")
        return [{"binding": b.index, "resource": b.resource(resources[b.name])}
                for b in self.bindings]


def declarations(groups: Iterable[Group]) -> str:
    return "".join(g.wgsl() for g in groups)


# -- the mesh passes' groups: 0 frame, 1 draw, 2 the transparency pass's own, 3 the texture ----
FRAME = Group("frame", 0, (
    Binding(0, "frame", "uniform", "Frame", VERTEX_FRAGMENT),
    Binding(1, "lights", "uniform", "array<Light, MAX_LIGHTS>", VERTEX_FRAGMENT),
    Binding(2, "materials", "uniform", "array<Material, MAX_MATERIALS>", VERTEX_FRAGMENT),
    # spectra and intensity diagrams (layout: lighting.wgsl, packed by plan.pack_tables)
    Binding(3, "tables", "read-only-storage", "array<f32>", VERTEX_FRAGMENT),
))
# a scene with more materials than a uniform array holds (MAX_MATERIALS): a storage array as
# long as the scene's (lavapipe reads storage arrays ~35 % slower a fragment, so only then)
FRAME_MANY = Group("frame", 0, tuple(
    replace(b, kind="read-only-storage", wgsl_type="array<Material>")
    if b.name == "materials" else b for b in FRAME.bindings))
# shadow maps (lights[i].shadow: shadow_map.wgsl), added to group 0 of a scene that has them
SHADOW_BINDINGS = (
    Binding(4, "shadow_maps", "depth", "texture_depth_2d_array", VERTEX_FRAGMENT,
            view="2d-array"),
    Binding(5, "shadow_sampler", "comparison", "sampler_comparison", VERTEX_FRAGMENT),
    # uniforms, not storage: lavapipe gathers a storage read lane by lane (~5 ms a frame here
    # for these two rows of one light at 512², per light)
    Binding(6, "shadow_lights", "uniform", "array<ShadowLight, MAX_LIGHTS>", VERTEX_FRAGMENT),
    Binding(7, "shadow_layers", "uniform", "array<mat4x4<f32>, MAX_SHADOW_LAYERS>",
            VERTEX_FRAGMENT),
)
FRAME_GROUPS = {(many, shadowed): Group("frame", 0, base.bindings
                                        + (SHADOW_BINDINGS if shadowed else ()))
                for many, base in ((False, FRAME), (True, FRAME_MANY))
                for shadowed in (False, True)}
FRAME_GROUPS[False, False], FRAME_GROUPS[True, False] = FRAME, FRAME_MANY


def frame_group(many_materials: bool, shadowed: bool) -> Group:
    """Group 0 of a mesh module: materials a uniform or a storage array, shadow maps or not."""
    return FRAME_GROUPS[many_materials, shadowed]


# the draw call's record (its first mesh's, at a dynamic offset: what the fragment stage reads is
# uniform) and every record of the frame, indexed by instance (mesh.wgsl): the vertex stage's
# transforms and the exact pass's order word
DRAW = Group("draw", 1, (
    Binding(0, "draw", "uniform", "Draw", VERTEX_FRAGMENT, dynamic=True),
    Binding(1, "draws", "read-only-storage", "array<Draw>", VERTEX_FRAGMENT),
))
PEEL = Group("peel", 2, (  # oit_peel.wgsl
    Binding(0, "opaque_depth", "depth", "texture_depth_2d"),
    Binding(1, "prev_depth", "depth", "texture_depth_2d"),
))
EXACT = Group("exact", 2, (  # oit_exact.wgsl: the per-pixel lists
    Binding(0, "heads", "storage", "array<atomic<u32>>"),
    Binding(1, "nodes", "storage", "array<u64>"),  # written in 64-bit pairs: oit_exact_store_64
    Binding(2, "fragment_count", "storage", "atomic<u32>"),
    Binding(3, "opaque_depth_exact", "depth", "texture_depth_2d"),
))
# the device feature with which the exact pass's node pool is written and read in 64-bit words
# (EXACT, COMPOSITE_64), else in 32-bit ones (EXACT_32, COMPOSITE)
NODES_64 = "shader-int64"
EXACT_32 = Group("exact_32", 2, tuple(  # the same layout, u32 words: devices without shader-int64
    replace(b, wgsl_type="array<u32>") if b.name == "nodes" else b for b in EXACT.bindings))
SHADOW_PASS = Group("shadow_pass", 0, (  # shadow_depth.wgsl: the layer drawn
    Binding(0, "shadow_pass", "uniform", "ShadowPass", VERTEX, dynamic=True),
))
TEXTURE = Group("texture", 3, (  # texture_map.wgsl
    Binding(0, "surface_map", "texture", "texture_2d<f32>"),
    Binding(1, "surface_sampler", "sampler", "sampler"),
))

# -- the full-screen composites' group 0 (composite.wgsl); each entry point uses a part --------
COMPOSITE = Group("composite", 0, (
    Binding(0, "accum_tex", "unfilterable", "texture_2d<f32>"),
    Binding(1, "reveal_tex", "unfilterable", "texture_2d<f32>"),
    Binding(2, "list_heads", "read-only-storage", "array<u32>"),
    Binding(3, "list_nodes", "read-only-storage", "array<u32>"),  # layout: structs.wgsl
    Binding(4, "resolve", "uniform", "Resolve"),
))
COMPOSITE_64 = Group("composite_64", 0, tuple(  # the pool read in pairs: oit_exact_read_64
    replace(b, wgsl_type="array<u64>") if b.name == "list_nodes" else b
    for b in COMPOSITE.bindings))
WEIGHTED_COMPOSITE = COMPOSITE.subset("weighted", "accum_tex", "reveal_tex")  # fs_weighted
PREMULTIPLIED_COMPOSITE = COMPOSITE.subset("premultiplied", "accum_tex")  # fs_premultiplied
RESOLVE = COMPOSITE.subset("resolve", "list_heads", "list_nodes", "resolve")  # fs_exact[_full]

EMPTY = Group("empty", -1, ())  # fills an index a pipeline layout skips (wgpu wants them all)


class Layouts:
    """Bind group and pipeline layouts, each made once per device, keyed by their entries."""

    def __init__(self, device) -> None:
        self.device = device
        self._groups: dict = {}  # descriptor_key(entries) -> GPUBindGroupLayout
        self._pipelines: dict = {}  # descriptor_key(group layouts) -> GPUPipelineLayout
        self.empty_group = device.create_bind_group(layout=self.group(EMPTY), entries=[])

    def group(self, group: Group):
        key = descriptor_key(group.layout_entries())
        layout = self._groups.get(key)
        if layout is None:
            layout = self._groups[key] = self.device.create_bind_group_layout(
                entries=group.layout_entries())
        return layout

    def pipeline(self, groups: tuple[Group, ...]) -> tuple[object, tuple[int, ...]]:
        """The pipeline layout of ``groups`` (each at its index) and the indices between them
        it filled with the empty group, which a draw must then bind."""
        at = {g.index: g for g in groups}
        n = max(at, default=-1) + 1
        group_layouts = [self.group(at.get(i, EMPTY)) for i in range(n)]
        key = descriptor_key(group_layouts)  # the layouts, themselves keyed by their entries
        layout = self._pipelines.get(key)
        if layout is None:
            layout = self._pipelines[key] = self.device.create_pipeline_layout(
                bind_group_layouts=group_layouts)
        return layout, tuple(i for i in range(n) if i not in at)

    def bind_group(self, group: Group, **resources):
        return self.device.create_bind_group(layout=self.group(group),
                                             entries=group.entries(**resources))
