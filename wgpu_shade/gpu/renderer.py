"""The GPU renderer: keeps the device, specialised pipelines, geometry buffers and render targets
across frames; each frame writes a few uniforms, records the opaque pass (and the transparency
passes of passes/) and reads the image back.  ``render`` reads as the frame's steps.

Caches (meshes' buffers, textures, pipelines here; decoded textures, loaded files and file
expansions in wgpu_shade.assets, process-wide) have byte and entry budgets, least recently used
going first: the constructor's arguments, and assets.cache.configure; ``cache_stats`` reports
them.

Threads: one Renderer may be shared; ``render`` holds a lock for the whole frame (its uniforms,
targets, caches and readback buffers are one set), so frames from several threads run one after
another, each the image a lone call gives.  Fork: see wgpu_shade.gpu.device.

Stopping: ``render(scene, timeout_s=..., cancel=...)`` submits a heavy opaque pass in chunks
(gpu.chunks: ranges of its draws' triangles, or rectangles of tiles) and raises RenderTimeout
between two of them once the time is up or the event is set, so a stopped frame gives the device
back within about ``chunk_s``; the image, when it finishes, is the one a single submit gives."""

from __future__ import annotations

import contextlib
import functools
import hashlib
import threading
import time
from collections.abc import Iterator
from dataclasses import replace
from pathlib import Path

import numpy as np
import wgpu

from .. import assets
from ..assets import cache as asset_caches
from ..assets import images, spectra, textures
from ..assets.cache import LruCache, MiB
from ..image import Image
from ..plan import Plan
from ..plan.cost import draw_parts_s, draw_s
from ..scene import Scene, SceneError
from . import bindings, readback, shaders
from . import device as gpu
from .chunks import CHUNK_S, Chunks, Draw, PassParts, Stop
from .frame import Frame, FrameVariant, GpuMesh, MaterialPairs, MeshVariant, model_matrices
from .memo import MAX_PLANS, SceneMemo
from .meshes import MeshCache, TextureCache
from .passes import PASSES, TransparencyPass, opaque_pass, pass_for, resolve_pass
from .pipelines import (
    CompositeVariant,
    PassVariant,
    Pipeline,
    PipelineCache,
    composite_descriptor,
    mesh_descriptor,
    mesh_groups,
)
from .targets import Targets
from .uniforms import MAX_DRAW_RECORDS, Uniforms, device_draw_records

# subgroup, shader-int64: the exact pass allocates its list nodes a subgroup at a time and
# writes them in 64-bit words (passes/exact.py)
OPTIONAL_FEATURES = ("primitive-index", "float32-blendable", "shader-f16", "shader-f64",
                     "subgroup", "shader-int64")
PRECISION_FEATURE = {"f16": "shader-f16", "f64": "shader-f64"}
MAX_RENDERS = 3  # a frame and up to two reruns (the exact mode growing its pool)
MAX_SPECIALIZED_MODULES = 8  # value-specialised modules kept (render.specialize = values)


class Renderer:
    """Renders Scenes (or dicts / JSON) to Images; reuse one for many frames.  Thread-safe by a
    lock: concurrent ``render`` calls are serialised, one frame at a time."""

    def __init__(self, adapter: str = "auto", max_cached_meshes: int | None = 64, *,
                 mesh_cache_bytes: int | None = 256 * MiB,
                 max_cached_textures: int | None = 64,
                 texture_cache_bytes: int | None = 256 * MiB,
                 max_pipelines: int | None = 256,
                 target_cache_bytes: int | None = 512 * MiB,
                 max_texels: int | None = None,
                 max_draw_records: int = MAX_DRAW_RECORDS, instancing: bool = True,
                 max_specialized_modules: int = MAX_SPECIALIZED_MODULES,
                 max_memo_entries: int = MAX_PLANS):
        """``max_cached_meshes`` / ``mesh_cache_bytes``: meshes kept on the device and the
        bytes of their buffers; ``max_cached_textures`` / ``texture_cache_bytes``: textures on
        the device and the bytes of their mip levels; ``max_pipelines``: compiled pipelines
        (None: no such budget); ``target_cache_bytes``: render targets kept (8 at most).
        ``max_texels``: texels the images one render decodes may hold
        (from their headers, before decoding; None: no budget; the side limit is
        textures.MAX_TEXTURE_SIDE either way).  ``max_draw_records``: meshes a frame may draw
        (one draw record each, in one storage buffer; at most what the device's storage
        binding size holds).  ``instancing``: meshes in a row sharing their buffers are one
        instanced draw (False: one draw a mesh; the same image).  ``max_specialized_modules``:
        value-specialised shader modules kept (render.specialize = values; their pipelines go
        with them); ``max_memo_entries``: parsed scenes and plans kept (gpu.memo)."""
        self.max_texels = max_texels
        self.instancing = instancing
        self._lock = threading.Lock()  # one frame at a time: a frame's GPU state is shared
        self._stopping = threading.local()  # Renderer.stopping: this thread's Stop
        self.adapter = gpu.request_adapter(adapter)
        self.device = gpu.request_device(self.adapter, OPTIONAL_FEATURES)
        self.features = set(self.device.features)
        self.info = dict(self.adapter.info)
        self.limits = self.adapter.limits
        self.layouts = bindings.Layouts(self.device)
        device_records = device_draw_records(self.limits)
        if not 1 <= max_draw_records <= device_records:
            raise ValueError(f"max_draw_records must be in 1..{device_records} on this device "
                             f"(got {max_draw_records})")
        self.uniforms = Uniforms(self.device, self.layouts, max_draw_records)
        self.meshes = MeshCache(self.device, max_cached_meshes, mesh_cache_bytes)
        self.textures = TextureCache(self.device, self.layouts, max_cached_textures,
                                     texture_cache_bytes)
        self.targets = Targets(self.device, max_bytes=target_cache_bytes)
        self.pipelines = PipelineCache(self.device, max_pipelines)
        self._fence = self.device.create_buffer(  # waited on between chunks (gpu.chunks)
            size=4, usage=wgpu.BufferUsage.MAP_READ | wgpu.BufferUsage.COPY_DST)
        self.passes: dict[str, TransparencyPass] = {name: cls(self)
                                                    for name, cls in PASSES.items()}
        self._modules: dict = {}
        # render.specialize = values: key -> plan.baked.Values, and their modules
        self._values = LruCache("specialized_values", None, max_specialized_modules)
        self._specialized = LruCache("specialized_modules", None, max_specialized_modules,
                                     on_evict=lambda _, module: self.pipelines.forget(module))
        self.memo = SceneMemo(max_memo_entries, max_plans=max_memo_entries)
        self.composite_module = self.device.create_shader_module(
            code=shaders.composite_source())

    @contextlib.contextmanager
    def stopping(self, timeout_s: float | None = None, cancel: threading.Event | None = None,
                 chunk_s: float = CHUNK_S) -> Iterator[None]:
        """Within this block, this thread's ``render`` calls (a subclass's included) stop as
        ``render(..., timeout_s=, cancel=, chunk_s=)`` would, ``timeout_s`` counted from each
        call."""
        self._stopping.stop = Stop(timeout_s, cancel, chunk_s)
        try:
            yield
        finally:
            self._stopping.stop = None

    @property
    def pipelines_compiled(self) -> int:
        return self.pipelines.compiled

    def cache_stats(self) -> dict[str, dict[str, int | None]]:
        """{cache: {"bytes", "entries", "max_bytes", "max_entries", "evictions"}}: this
        Renderer's device caches and the process's asset caches."""
        own = (self.meshes.cache, self.textures.cache, self.pipelines.cache, self.targets.cache)
        return {**asset_caches.stats(), **{c.name: asset_caches.describe(c) for c in own}}

    # -- a frame ----------------------------------------------------------------------------
    def render(self, scene: Scene | dict | str | Path, *, timeout_s: float | None = None,
               cancel: threading.Event | None = None, chunk_s: float = CHUNK_S) -> Image:
        """The scene's image; threads calling this wait for each other (one frame at a time).
        In a forked child of a process that had a device it raises ForkedDeviceError.

        With ``timeout_s`` (seconds from this call, the wait for the lock included) or
        ``cancel`` it raises RenderTimeout once the time is up or the event is set, checked
        between submits of about ``chunk_s`` seconds each (see gpu.chunks)."""
        stop = getattr(self._stopping, "stop", None)
        if stop is None or timeout_s is not None or cancel is not None:
            stop = Stop(timeout_s, cancel, chunk_s)
        else:
            stop = replace(stop, started=time.perf_counter())
        gpu.check_not_forked()  # before the lock: fork may have copied it held
        with self._lock:
            with textures.texel_budget(self.max_texels) as scope:
                img = self._render(scene, stop)
            if scope.used >= images.TRIM_AFTER_TEXELS:  # its textures are gone: give back
                images.trim_heap()                     # the heap they leave (see trim_heap)
            return img

    def _render(self, scene: Scene | dict | str | Path, stop: Stop) -> Image:
        t0 = time.perf_counter()
        scene = assets.prepare(self._parsed(scene))  # file lights and materials, spectra
        self.check(scene)
        plan = self.memo.plan(scene)
        compiled = self.pipelines_compiled
        frame = self._frame(scene, plan)  # meshes and textures uploaded, split, target
        if plan.values is not None:  # its module is built from these (mesh_module)
            self._values.put(plan.values.key, plan.values)
        tpass = pass_for(self.passes, scene.transparency.mode)
        tpass.split(frame, self._transparent(frame))
        t1 = time.perf_counter()
        self.uniforms.write(plan, frame)
        for _ in range(MAX_RENDERS):
            self._submit(frame, tpass, stop)
            if not (frame.transparent and tpass.needs_rerun(frame)):
                break
        t2 = time.perf_counter()
        color, hdr, depth = readback.arrays(frame)
        t3 = time.perf_counter()
        info = self._info(frame, self.pipelines_compiled - compiled)
        info["ms"] = {"prepare": 1e3 * (t1 - t0), "encode": 1e3 * (t2 - t1),
                      "gpu_and_readback": 1e3 * (t3 - t2), "total": 1e3 * (t3 - t0)}
        return Image(color, hdr, depth, info, frame.scene)

    def _parsed(self, data: Scene | dict | str | Path) -> Scene:
        """``data`` parsed, or the Scene the same text parsed to before (gpu.memo)."""
        known = self.memo.scene(data)
        if isinstance(known, Scene):
            return known
        scene = Scene.parse(data)
        self.memo.keep(data, scene)
        return scene

    def check(self, scene: Scene) -> None:
        """Device-dependent limits (the schema checks the rest)."""
        lim = self.limits["max-texture-dimension-2d"]
        r = scene.render
        if r.width > lim or r.height > lim:
            raise SceneError(f"render.width/height: {r.width}x{r.height} exceeds this device's "
                             f"limit of {lim} pixels a side (allowed range 1..{lim})")
        need = PRECISION_FEATURE.get(r.precision)
        if need and need not in self.features:
            raise SceneError(f"render.precision: {r.precision!r} needs the device feature "
                             f"{need}, which this adapter lacks (allowed here: f32"
                             + "".join(f", {p}" for p, f in PRECISION_FEATURE.items()
                                       if f in self.features) + ")")
        records = self.uniforms.max_draw_records
        if len(scene.meshes) > records:
            raise SceneError(f"meshes: {len(scene.meshes)} meshes, files' included; this "
                             f"renderer draws up to {records} a frame (max_draw_records; "
                             f"allowed range 0..{records})")
        mode = scene.transparency.mode
        for need in pass_for(self.passes, mode).features:
            if need not in self.features:
                raise SceneError(f"render.transparency: {mode!r} needs the device feature "
                                 f"{need}, which this adapter lacks (use peel:N)")

    def color_format(self, scene: Scene) -> str:
        r = scene.render
        if not r.hdr:
            return "rgba8unorm-srgb" if scene.output == "srgb" else "rgba8unorm"
        if r.msaa > 1 or "float32-blendable" not in self.features:
            return "rgba16float"  # rgba32float can be neither resolved nor (here) blended
        return "rgba32float"

    def _frame(self, scene: Scene, plan: Plan) -> Frame:
        """Upload what the frame draws: meshes (cached by content), textures; pick the target."""
        r = scene.render
        pairs = MaterialPairs.of(scene)
        mapped = per_materials(scene, lambda m, i: textures.mesh_material(scene, m,
                                                                          f"meshes.{i}"), pairs)
        memo: dict = {}  # the frame's own: each mesh and texture uploaded once, cached or not
        meshes = self._meshes(scene, mapped, memo)
        if r.spectral_bins:  # (the only case check_rgb_only can refuse)
            for i, t in enumerate(mapped):
                spectra.check_rgb_only(r, f"meshes.{i}", t is not None)
        loaded: dict = {}  # id(texture reference) -> group: a shared material's loaded once

        def group(i: int, m, t):
            if id(t) not in loaded:
                loaded[id(t)] = self.textures.group(textures.load(
                    t, scene.base_dir, textures.material_path(m, i)), memo)
            return loaded[id(t)]

        groups = [None if t is None else group(i, m, t)
                  for i, (m, t) in enumerate(zip(scene.meshes, mapped, strict=True))]
        models = self.memo.models(scene, meshes, model_matrices)
        fmt = self.color_format(scene)
        tgt = self.targets.get(r.width, r.height, fmt, r.msaa, r.depth)
        frame = Frame(scene, plan, meshes, models, [], [], [], tgt, fmt, r.msaa,
                      FrameVariant.of(scene, plan, fmt), textures=groups, depth_target=tgt,
                      pairs=pairs)
        if r.depth and r.msaa > 1:  # MSAA depth cannot be copied: a 1-sample depth pass
            frame.depth_target = self.targets.get(r.width, r.height, fmt, 1, True)
        return frame

    def _meshes(self, scene: Scene, mapped: list, memo: dict) -> list[GpuMesh]:
        """Each mesh's GpuMesh.  Primitives are looked up by their parameters and variant
        first: a thousand copies of one cube cost a tuple and a dictionary lookup each (and
        share one GpuMesh object, which is what instance_runs groups by)."""
        cull, two = scene.render.cull, scene.light_model.two_side
        seen: dict = {}
        out = []
        for i, m in enumerate(scene.meshes):
            textured = mapped[i] is not None
            if m.primitive is None:
                out.append(self._mesh(scene, i, textured, memo))
                continue
            # _mesh_key's fields (equal tuples: equal keys, the floats being > 0) and variant's
            key = (m.primitive, m.subdivisions, m.radius, m.tube_radius, m.size, m.normal_mode,
                   textured, cull if m.cull is None else m.cull,
                   two if m.two_side is None else m.two_side)
            gm = seen.get(key)
            if gm is None:
                gm = seen[key] = self._mesh(scene, i, textured, memo)
            out.append(gm)
        return out

    def _mesh(self, scene: Scene, i: int, textured: bool, memo: dict | None = None) -> GpuMesh:
        m = scene.meshes[i]
        gm = self.meshes.get(m, i, scene, scene.render.shading == "flat", textured, memo)
        variant = MeshVariant(gm.vertex_colors, gm.textured, scene.mesh_cull(m),
                              scene.mesh_two_side(m))
        if memo is None:
            return replace(gm, variant=variant)
        key = ("variant", id(gm), variant)  # meshes sharing buffers and variant share one
        if key not in memo:
            memo[key] = replace(gm, variant=variant)
        return memo[key]

    @staticmethod
    def _transparent(frame: Frame) -> list[int]:
        """The meshes with alpha < 1 (material, texture or vertex colours); the rest are set
        opaque."""
        scene = frame.scene
        pairs = frame.pairs or MaterialPairs.of(scene)
        opacity = np.array([textures.mesh_opacity(scene, scene.meshes[i], i)
                            for i in pairs.firsts], np.float64).reshape(-1)[pairs.kinds]
        n = len(frame.meshes)
        clear = np.minimum(opacity, frame.per_mesh("min_vertex_alpha").reshape(n)) < 1
        frame.opaque += np.flatnonzero(~clear).tolist()
        return np.flatnonzero(clear).tolist()

    def _submit(self, frame: Frame, tpass: TransparencyPass, stop: Stop) -> None:
        """Record and submit the frame: the opaque pass, the transparency pass, the 1-sample
        depth pass under MSAA, the copies to the readback buffers.  With ``stop`` active, an
        opaque pass estimated over ``stop.chunk_s`` goes first, chunk by chunk, and so does a
        transparency pass (in parts: gpu.chunks.PassParts)."""
        depth = None
        if frame.depth_target is not frame.target:
            depth = replace(frame, transparent=[], target=frame.depth_target, samples=1,
                            variant=replace(frame.variant, samples=1))
        chunked = [False, False]
        parts = None
        if stop.active:
            stop.check()
            for k, f in enumerate((frame, depth)):
                draws = None if f is None else self._draws(f, stop.chunk_s)
                if draws is not None:
                    chunks = Chunks(draws, stop.chunk_s)
                    if not chunks.single:
                        self._chunked(f, chunks, stop)
                        chunked[k] = True
            if frame.transparent:
                parts = self._parts(frame, tpass, stop.chunk_s)
        enc = self.device.create_command_encoder()
        if not chunked[0]:
            opaque_pass(self, enc, frame)
        elif frame.samples > 1:
            resolve_pass(enc, frame)
        if frame.transparent and parts is None:
            tpass.encode(frame, enc)
        elif parts is not None:  # the opaque image first, then the parts, each waited for
            self.device.queue.submit([enc.finish()])
            self._in_parts(frame, tpass, parts, stop)
            enc = self.device.create_command_encoder()
        if depth is not None and not chunked[1]:
            opaque_pass(self, enc, depth)
        readback.copy_out(enc, frame)
        self.device.queue.submit([enc.finish()])

    @staticmethod
    def _parts(frame: Frame, tpass: TransparencyPass, chunk_s: float) -> PassParts | None:
        """The transparency pass's parts, None if it is estimated under ``chunk_s``: each step
        draws the transparent meshes once (plan.cost.draw_parts_s: their vertices and setup
        wherever the part is, each mesh's points spread over its own screen rectangle), times
        the pass's cost factor."""
        which = frame.transparent
        rects = frame.screen_rects(which)
        fixed, area = draw_parts_s(frame.scene, rects[:, 2] * rects[:, 3],
                                   frame.triangles()[which], 1)
        k = tpass.cost_factor
        rect = frame.transparent_rect()
        parts = PassParts(rect, tpass.steps(frame), k * float(np.sum(fixed)),
                          list(zip(map(tuple, rects.tolist()), (k * area).tolist(),
                                   strict=True)), chunk_s)
        return None if parts.single or rect[2] * rect[3] == 0 else parts

    def _in_parts(self, frame: Frame, tpass: TransparencyPass, parts: PassParts,
                  stop: Stop) -> None:
        for part in parts:
            stop.check()
            t = time.perf_counter()
            enc = self.device.create_command_encoder()
            tpass.encode(frame, enc, part)
            self._wait(enc)
            parts.took(time.perf_counter() - t)
        frame.info["transparency_parts"] = frame.info.get("transparency_parts", 0) + parts.count

    def _wait(self, enc) -> None:
        """Submit ``enc`` and wait for it (mapping the fence waits for the queue)."""
        enc.clear_buffer(self._fence)
        self.device.queue.submit([enc.finish()])
        self._fence.map_sync(wgpu.MapMode.READ)  # (queue.on_submitted_work_done_sync
        self._fence.unmap()  # fails in wgpu-py 0.32: its callback's type is out of date)

    @staticmethod
    def _draws(frame: Frame, chunk_s: float) -> list[Draw] | None:
        """The opaque pass's draws, in order, with their estimated cost (plan.cost); None if
        the pass is estimated under ``chunk_s`` even with every mesh covering the target.
        (draw_s on arrays: the same float operations, mesh by mesh, as on numbers.)"""
        scene, samples, tgt = frame.scene, frame.samples, frame.target
        which = list(dict.fromkeys(frame.opaque))
        tris = frame.triangles()[which] if which else np.zeros(0, np.int64)
        if sum(draw_s(scene, tgt.width * tgt.height, tris, samples).tolist()) <= chunk_s:
            return None
        rects = frame.screen_rects(which)
        cost = draw_s(scene, rects[:, 2] * rects[:, 3], tris, samples).tolist()
        return [Draw(i, n, tuple(r), c) for i, n, r, c
                in zip(which, tris.tolist(), rects.tolist(), cost, strict=True)]

    def _chunked(self, frame: Frame, chunks: Chunks, stop: Stop) -> None:
        """The opaque pass of ``frame`` chunk by chunk, each submitted and waited for, ``stop``
        checked before each."""
        for chunk in chunks:
            stop.check()
            t = time.perf_counter()
            enc = self.device.create_command_encoder()
            opaque_pass(self, enc, frame, chunk)
            self._wait(enc)
            chunks.took(time.perf_counter() - t)
        frame.info["chunks"] = frame.info.get("chunks", 0) + chunks.count

    def _info(self, frame: Frame, compiled: int) -> dict:
        scene, r = frame.scene, frame.scene.render
        return {
            "adapter": self.info.get("device"),
            "variant": variant_name(r.shading, frame.variant.constants, frame.variant.values),
            "transparency": str(scene.transparency),
            "color": r.color,
            "lights": len(scene.lights),  # the scene's and its glTF files'
            "transparent_meshes": len(frame.transparent) + len(frame.blended),
            "pipelines_compiled": compiled,
            "triangles": int(frame.triangles().sum()),
            **frame.info,
        }

    # -- pipelines and draws ----------------------------------------------------------------
    def mesh_module(self, precision: str, textured: bool = False,
                    interpolation: str = "perspective", values: str = ""):
        """The mesh shader module, its lighting arithmetic in ``precision``, with the texture
        bindings when ``textured``, its varyings interpolated by ``interpolation``, the
        scene values ``values`` compiled in (a plan.baked key, render.specialize = values;
        "": read from the uniforms), and the shader parts of every pass the device can run."""
        key = (precision, textured, interpolation, values)
        # specialised modules: only the few last ones are kept (their pipelines are cached)
        module = (self._specialized if values else self._modules).get(key)
        if module is None:
            parts = [p.shader for p in self.passes.values()
                     if p.shader and self.features.issuperset(p.features)]
            src = self._values.get(values).wgsl() if values else None
            module = self.device.create_shader_module(
                code=shaders.mesh_source(precision, textured, parts, interpolation, src))
            if values:
                self._specialized.put(key, module)
            else:
                self._modules[key] = module
        return module

    def mesh_pipeline(self, frame: Frame, gm: GpuMesh, pv: PassVariant,
                      instanced: bool = False) -> Pipeline:
        """The pipeline drawing ``gm`` in a pass asking ``pv``, as instances of several meshes
        if ``instanced``."""
        fv, mv = frame.variant, gm.variant

        def build():
            layout, filled = self.layouts.pipeline(mesh_groups(mv, pv))
            module = self.mesh_module(fv.precision, mv.textured, fv.interpolation, fv.values)
            return mesh_descriptor(fv, mv, pv, module, layout, instanced), filled

        return self.pipelines.get((fv, mv, pv, instanced), build)

    def composite_pipeline(self, cv: CompositeVariant) -> Pipeline:
        """A full-screen pass of composite.wgsl."""
        def build():
            layout, filled = self.layouts.pipeline((cv.group,))
            return composite_descriptor(cv, self.composite_module, layout), filled

        return self.pipelines.get(cv, build)

    def draw_meshes(self, pass_, frame: Frame, which: list[int], pv: PassVariant,
                    ranges: dict[int, tuple[int, int]] | None = None) -> None:
        """Record the draws of meshes ``which`` with the pipelines ``pv`` asks for; with
        ``ranges`` (mesh -> first triangle, count) only those triangles of each.  Meshes next
        to each other in ``which`` and in the scene that share their buffers, pipeline,
        texture and materials (a thousand copies of one primitive) are one instanced draw:
        instance k reads the transforms of the run's k-th mesh (mesh.wgsl), the fragments the
        run's materials, and instances are drawn in order, so the pixels are those of one draw
        a mesh."""
        uniforms = self.uniforms
        pass_.set_bind_group(0, uniforms.frame_group)
        pipes: dict = {}  # by mesh variant: one cache lookup per kind of mesh
        # what is bound: a state the pass already has is not set again; a new pipeline binds all
        pipe = texture = buffers = variant = None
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


def per_materials(scene: Scene, fn, pairs: MaterialPairs | None = None) -> list:
    """``fn(mesh, index)`` for each mesh, computed once per (material, back material) pair of
    references (``pairs``: MaterialPairs.of(scene), if known): what depends on a mesh's
    materials alone (its texture, its opacity) costs a list lookup for the thousandth mesh
    that shares them.  Errors are the first such mesh's, as they were."""
    pairs = MaterialPairs.of(scene) if pairs is None else pairs
    return pairs.each([fn(scene.meshes[i], i) for i in pairs.firsts])


@functools.lru_cache(maxsize=256)
def variant_name(shading: str, constants: tuple, values: str = "") -> str:
    """A short, stable name for a shader variant (``constants``: the sorted (name, value)
    pairs), e.g. ``phong-L4-a1f13c``; render.specialize = values adds the values' key, e.g.
    ``phong-L4-a1f13c-v3e0b9d``."""
    digest = hashlib.blake2b(repr(list(constants)).encode(), digest_size=3).hexdigest()
    n = int(dict(constants)["N_LIGHTS"])
    return f"{shading}-L{n}-{digest}" + (f"-v{values[:6]}" if values else "")



def instance_runs(frame: Frame, which: list[int], ranges: dict | None = None,
                  instancing: bool = True) -> list[tuple[int, int]]:
    """``which`` as (first mesh, count) runs of meshes drawn by one instanced draw: consecutive
    in ``which`` and in the scene (their records are then consecutive), the same GpuMesh (the
    same buffers and mesh variant), texture, material references and triangle range
    (``ranges``: mesh -> first triangle, count).  Without ``instancing`` each mesh is its own
    run."""
    if not instancing:
        return [(i, 1) for i in which]
    meshes, tex = frame.meshes, frame.textures
    pairs = (frame.pairs or MaterialPairs.of(frame.scene)).kinds.tolist()
    runs: list[list[int]] = []
    last = -2
    for i in which:
        if (i == last + 1 and meshes[i] is meshes[last] and pairs[i] == pairs[last]
                and (not meshes[i].textured or tex[i] is tex[last])
                and (ranges is None or ranges[i] == ranges[last])):
            runs[-1][1] += 1
        else:
            runs.append([i, 1])
        last = i
    return [(i, n) for i, n in runs]
