"""Recording draws: the mesh shader modules (one a precision, texture kind and interpolation;
value-specialised ones in a small LRU), the mesh and composite pipelines, and the draws of a
pass's meshes, consecutive copies of one mesh as one instanced draw.  What the passes are
handed: the device, its features and limits, the layouts, and these."""

from __future__ import annotations

from ..memory import LruCache
from . import bindings, shaders
from .frame import Frame, GpuMesh
from .pipelines import (
    CompositeVariant,
    PassVariant,
    Pipeline,
    PipelineCache,
    composite_descriptor,
    has_material_in,
    mesh_descriptor,
    mesh_groups,
    shadow_descriptor,
)
from .shaders import ShaderPart
from .uniforms import Uniforms

MAX_SPECIALIZED_MODULES = 64  # value-specialised modules kept (render.specialize = values)
# what a compiled pipeline weighs in a Renderer's memory budget: lavapipe's (Mesa 22.3) compiled
# code, measured as the RSS grown over 30 pipelines at a time (benchmarks/memory_soak.py
# --kinds): 2.3 MiB each under Phong, Gouraud or value-specialised, 2.75 MiB spectral
PIPELINE_BYTES = 5 * (1 << 19)  # 2.5 MiB
SPECIALIZED_MODULE_BYTES = 100_000  # its WGSL and naga's module (its pipelines weigh apart)


class Draws:
    """``shader_parts``: what the transparency passes the device can run add to the mesh
    modules; ``instancing``: meshes in a row sharing their buffers are one instanced draw."""

    def __init__(self, device, limits, layouts: bindings.Layouts, uniforms: Uniforms,
                 shader_parts: list[ShaderPart], max_pipelines: int | None,
                 max_specialized_modules: int = MAX_SPECIALIZED_MODULES,
                 instancing: bool = True) -> None:
        self.device, self.limits, self.layouts, self.uniforms = device, limits, layouts, uniforms
        self.features = set(device.features)
        self.shader_parts, self.instancing = shader_parts, instancing
        # many materials: instanced draws fetch their front material (shaders.MATERIAL_IN)
        self.material_in = has_material_in(device.limits)
        self.pipelines = PipelineCache(device, max_pipelines)
        self.modules: dict = {}
        # render.specialize = values: key -> plan.baked.Values, and their modules
        self.values = LruCache("specialized_values", None, max_specialized_modules)
        self.specialized = LruCache("specialized_modules", None, max_specialized_modules,
                                    on_evict=lambda _, module: self.pipelines.forget(module))
        self._composite_modules: dict[bool, object] = {}  # by 64-bit node reads
        self.shadow_module = None  # made when a scene first has shadows

    def mesh_module(self, precision: str, textured: bool = False,
                    interpolation: str = "perspective", values: str = "",
                    many_materials: bool = False, shadowed: bool = False):
        """The mesh shader module, its lighting arithmetic in ``precision``, with the texture
        bindings when ``textured``, its varyings interpolated by ``interpolation``, the
        scene values ``values`` compiled in (a plan.baked key, render.specialize = values;
        "": read from the uniforms), its materials in a storage array if ``many_materials``,
        the shadow maps' lookup if ``shadowed``, and the shader parts of every pass the device
        can run."""
        material_in = many_materials and self.material_in
        key = (precision, textured, interpolation, values, many_materials, shadowed, material_in)
        # specialised modules: only the few last ones are kept (their pipelines are cached)
        module = (self.specialized if values else self.modules).get(key)
        if module is None:
            src = self.values.get(values).wgsl() if values else None
            module = self.device.create_shader_module(code=shaders.mesh_source(
                precision, textured, self.shader_parts, interpolation, src, many_materials,
                shadowed, material_in))
            if values:
                self.specialized.put(key, module, SPECIALIZED_MODULE_BYTES)
            else:
                self.modules[key] = module
        return module

    def mesh_pipeline(self, frame: Frame, gm: GpuMesh, pv: PassVariant,
                      instanced: bool = False) -> Pipeline:
        """The pipeline drawing ``gm`` in a pass asking ``pv``, as instances of several meshes
        if ``instanced``."""
        fv, mv = frame.variant, gm.variant
        key = (fv, mv, pv, instanced, self.material_in)
        pipe = self.pipelines.get(key)
        if pipe is None:
            layout, filled = self.layouts.pipeline(mesh_groups(fv, mv, pv))
            module = self.mesh_module(fv.precision, mv.textured, fv.interpolation, fv.values,
                                      fv.many_materials, fv.shadowed)
            pipe = self.pipelines.put(key, mesh_descriptor(fv, mv, pv, module, layout,
                                                           instanced, self.material_in),
                                      filled, PIPELINE_BYTES)
        return pipe

    def shadow_pipeline(self) -> Pipeline:
        """The shadow pass's depth-only pipeline (shadow_depth.wgsl)."""
        pipe = self.pipelines.get("shadow")
        if pipe is None:
            if self.shadow_module is None:
                self.shadow_module = self.device.create_shader_module(
                    code=shaders.shadow_source())
            layout, filled = self.layouts.pipeline((bindings.SHADOW_PASS, bindings.DRAW))
            pipe = self.pipelines.put("shadow", shadow_descriptor(self.shadow_module, layout),
                                      filled, PIPELINE_BYTES)
        return pipe

    def composite_module(self, wide: bool | None = None):
        """The full-screen composites' module, its node reads 64 bits wide (``wide``; by
        default where the device has bindings.NODES_64: shaders.composite_source)."""
        if wide is None:
            wide = bindings.NODES_64 in self.features
        if wide not in self._composite_modules:
            self._composite_modules[wide] = self.device.create_shader_module(
                code=shaders.composite_source(wide))
        return self._composite_modules[wide]

    def composite_pipeline(self, cv: CompositeVariant) -> Pipeline:
        """A full-screen pass of composite.wgsl."""
        wide = bindings.NODES_64 in self.features
        pipe = self.pipelines.get((cv, wide))
        if pipe is None:
            layout, filled = self.layouts.pipeline((cv.group,))
            pipe = self.pipelines.put((cv, wide),
                                      composite_descriptor(cv, self.composite_module(wide),
                                                           layout), filled, PIPELINE_BYTES)
        return pipe

    def draw_meshes(self, pass_, frame: Frame, which: list[int], pv: PassVariant,
                    ranges: dict[int, tuple[int, int]] | None = None) -> None:
        """Record the draws of meshes ``which`` with the pipelines ``pv`` asks for; with
        ``ranges`` (mesh -> first triangle, count) only those triangles of each.  Meshes next
        to each other in ``which`` and in the scene that share their buffers, pipeline,
        texture (a thousand copies of one primitive, whatever their materials) are one
        instanced draw: instance k reads the transforms and materials of the run's k-th mesh
        (mesh.wgsl), and instances are drawn in order, so the pixels are those of one draw a
        mesh."""
        uniforms = self.uniforms
        pass_.set_bind_group(0, uniforms.frame_group)
        pipes: dict = {}  # by mesh variant: one cache lookup per kind of mesh
        # what is bound: a state the pass already has is not set again; a new pipeline binds all
        pipe = texture = buffers = variant = records_slot = None
        fronts = frame.variant.many_materials and self.material_in
        calls = 0
        for i, n in instance_runs(frame, which, ranges, self.instancing):
            gm = frame.meshes[i]
            key = (gm.variant, n > 1)
            if pipe is None or key != variant:
                variant = key
                if key not in pipes:
                    pipes[key] = self.mesh_pipeline(frame, gm, pv, n > 1)
                if pipes[key] is not pipe:
                    pipe, texture, buffers = pipes[key], None, None
                    pass_.set_pipeline(pipe.gpu)
                    for g in pipe.filled:
                        pass_.set_bind_group(g, self.layouts.empty_group)
            pass_.set_bind_group(1, uniforms.draw_group, uniforms.offset(i))
            if gm.textured and frame.textures[i] is not texture:
                texture = frame.textures[i]
                pass_.set_bind_group(bindings.TEXTURE.index, texture)
            if buffers is not gm.buffers:
                buffers = self._bind_buffers(pass_, gm, buffers)
                if records_slot is not None and records_slot < len(buffers):
                    records_slot = None  # (a mesh's own buffer is bound there now)
            if n > 1 and records_slot != len(buffers):  # InstanceIn (pipelines.record_layout)
                records_slot = len(buffers)
                pass_.set_vertex_buffer(records_slot, uniforms.records)
                if fronts:  # and MaterialIn (pipelines.front_material_layout)
                    pass_.set_vertex_buffer(records_slot + 1, uniforms.fronts)
            first, count = (0, gm.count) if ranges is None else (3 * k for k in ranges[i])
            if gm.index is not None:
                pass_.draw_indexed(count, n, first, 0, i)
            else:
                pass_.draw(count, n, first, i)
            calls += 1
        frame.info["draw_calls"] = frame.info.get("draw_calls", 0) + calls

    @staticmethod
    def _bind_buffers(pass_, gm: GpuMesh, bound: list | None) -> list:
        """Set ``gm``'s vertex (and index) buffers where they differ from ``bound``."""
        for slot, b in enumerate(gm.buffers):
            if bound is None or slot >= len(bound) or bound[slot] is not b:
                pass_.set_vertex_buffer(slot, b)
        if gm.index is not None:
            pass_.set_index_buffer(gm.index, "uint32")
        return gm.buffers


def instance_runs(frame: Frame, which: list[int], ranges: dict | None = None,
                  instancing: bool = True) -> list[tuple[int, int]]:
    """``which`` as (first mesh, count) runs of meshes drawn by one instanced draw: consecutive
    in ``which`` and in the scene (their records are then consecutive), the same GpuMesh (the
    same buffers and mesh variant), texture and triangle range (``ranges``: mesh -> first
    triangle, count); each instance reads its own materials (mesh.wgsl).  Without
    ``instancing`` each mesh is its own run."""
    if not instancing:
        return [(i, 1) for i in which]
    meshes, tex = frame.meshes, frame.textures
    runs: list[list[int]] = []
    last = -2
    for i in which:
        if (i == last + 1 and meshes[i] is meshes[last]
                and (not meshes[i].textured or tex[i] is tex[last])
                and (ranges is None or ranges[i] == ranges[last])):
            runs[-1][1] += 1
        else:
            runs.append([i, 1])
        last = i
    return [(i, n) for i, n in runs]
