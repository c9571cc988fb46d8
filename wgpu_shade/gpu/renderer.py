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

from .. import assets
from ..assets import Prepared
from ..assets import cache as asset_caches
from ..assets.images import TRIM_AFTER_TEXELS
from ..image import Image
from ..memory import RENDERER_MEMORY_BYTES, MemoryBudget, MiB, trim_heap
from ..plan import Plan
from ..scene import Scene
from . import bindings, device, limits, readback
from .chunks import CHUNK_S, Stop
from .draws import MAX_SPECIALIZED_MODULES, Draws
from .frame import Frame, FrameVariant, GpuMesh, MeshVariant, model_matrices
from .memo import MAX_PLANS, SceneMemo
from .meshes import MeshCache, TextureCache
from .passes import PASSES, TransparencyPass, pass_for
from .shaders import ShaderPart
from .submit import Submitter
from .targets import Targets
from .uniforms import MAX_DRAW_RECORDS, Uniforms, device_draw_records

# subgroup, shader-int64: the exact pass allocates its list nodes a subgroup at a time and
# writes them in 64-bit words (passes/exact.py)
OPTIONAL_FEATURES = ("primitive-index", "float32-blendable", "shader-f16", "shader-f64",
                     "subgroup", "shader-int64")
MAX_RENDERS = 3  # a frame and up to two reruns (the exact mode growing its pool)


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
                 max_memo_entries: int = MAX_PLANS,
                 memory_bytes: int | None = RENDERER_MEMORY_BYTES):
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
        with them); ``max_memo_entries``: parsed scenes and plans kept (gpu.memo).
        ``memory_bytes``: one budget over all of the device caches above (meshes, textures,
        targets, pipelines and specialised modules, each pipeline weighed by what lavapipe's
        compiled code takes: draws.PIPELINE_BYTES), one least-recently-used order across
        them; the per-cache limits still bound each within it (None: no overall budget)."""
        self.max_texels = max_texels
        self._lock = threading.Lock()  # one frame at a time: a frame's GPU state is shared
        self._stopping = threading.local()  # Renderer.stopping: this thread's Stop
        self.adapter = device.request_adapter(adapter)
        self.device = device.request_device(self.adapter, OPTIONAL_FEATURES)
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
        self.draws = Draws(self.device, self.limits, self.layouts, self.uniforms,
                           shader_parts(self.features), max_pipelines,
                           max_specialized_modules, instancing)
        self.pipelines = self.draws.pipelines
        self.passes: dict[str, TransparencyPass] = {name: cls(self.draws)
                                                    for name, cls in PASSES.items()}
        self.submitter = Submitter(self.draws)
        self.memo = SceneMemo(max_memo_entries, max_plans=max_memo_entries)
        self.memory = MemoryBudget("renderer_memory", memory_bytes)
        self._trimmed_at = 0  # the budget's evictions when the heap was last trimmed
        self.memory.track(self.meshes.cache, self.textures.cache, self.targets.cache,
                          self.pipelines.cache, self.draws.specialized)

    def drop_features(self, features: set[str]) -> None:
        """Build this renderer's shaders from now on as for a device without ``features``: the
        fallback paths other devices take (tests and benchmarks set them beside the fast ones).
        Before the first render: what was built keeps its paths."""
        self.features = self.draws.features = self.features - set(features)
        self.draws.shader_parts = shader_parts(self.features)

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
    def instancing(self) -> bool:
        """Meshes in a row sharing their buffers are one instanced draw (False: one a mesh)."""
        return self.draws.instancing

    @instancing.setter
    def instancing(self, on: bool) -> None:
        self.draws.instancing = on

    @property
    def pipelines_compiled(self) -> int:
        return self.pipelines.compiled

    def cache_stats(self) -> dict[str, dict[str, int | None]]:
        """{cache: {"bytes", "entries", "max_bytes", "max_entries", "evictions"}}: this
        Renderer's device caches and the process's asset caches."""
        own = (self.meshes.cache, self.textures.cache, self.pipelines.cache, self.targets.cache,
               self.draws.specialized)
        return {**asset_caches.stats(), **{c.name: asset_caches.describe(c) for c in own},
                self.memory.name: self.memory.describe()}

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
        device.check_not_forked()  # before the lock: fork may have copied it held
        with self._lock:
            self.memory.begin_frame()
            try:
                img, texels = self._render(scene, stop)
            finally:
                self.memory.end_frame()
        evicted = self.memory.evictions != self._trimmed_at
        if evicted or texels >= TRIM_AFTER_TEXELS:  # what went (this frame's textures, the
            self._trimmed_at = self.memory.evictions  # budget's evictions of the frames
            trim_heap()  # before: wgpu frees at the next submit) leaves heap: give it back
        return img

    def _render(self, scene: Scene | dict | str | Path, stop: Stop) -> tuple[Image, int]:
        t0 = time.perf_counter()
        prepared = assets.prepare(self._parsed(scene), max_texels=self.max_texels)
        mode = prepared.scene.transparency.mode
        limits.check_scene(prepared.scene, self.limits, self.features,
                           self.uniforms.max_draw_records, pass_for(self.passes, mode).features)
        plan = self.memo.plan(prepared)
        limits.check_materials(plan, self.limits)
        compiled = self.pipelines_compiled
        frame = self._frame(prepared, plan)  # meshes and textures uploaded, target
        if plan.values is not None:  # its module is built from these (Draws.mesh_module)
            self.draws.values.put(plan.values.key, plan.values)
        tpass = pass_for(self.passes, frame.scene.transparency.mode)
        tpass.split(frame, self._transparent(frame, prepared.opacity))
        t1 = time.perf_counter()
        self.uniforms.write(plan, frame)
        for _ in range(MAX_RENDERS):
            self.submitter.submit(frame, tpass, stop)
            if not (frame.transparent and tpass.needs_rerun(frame)):
                break
        t2 = time.perf_counter()
        color, hdr, depth = readback.arrays(frame)
        t3 = time.perf_counter()
        info = self._info(frame, self.pipelines_compiled - compiled)
        info["ms"] = {"prepare": 1e3 * (t1 - t0), "encode": 1e3 * (t2 - t1),
                      "gpu_and_readback": 1e3 * (t3 - t2), "total": 1e3 * (t3 - t0)}
        return Image(color, hdr, depth, info, frame.scene), prepared.texels

    def _parsed(self, data: Scene | dict | str | Path) -> Scene:
        """``data`` parsed, or the Scene the same text parsed to before (gpu.memo)."""
        known = self.memo.scene(data)
        if isinstance(known, Scene):
            return known
        scene = Scene.parse(data)
        self.memo.keep(data, scene)
        return scene

    def _frame(self, prepared: Prepared, plan: Plan) -> Frame:
        """Upload what the frame draws: meshes and textures (cached by content); pick the
        target."""
        scene, r = prepared.scene, prepared.scene.render
        memo: dict = {}  # the frame's own: each mesh and texture uploaded once, cached or not
        meshes = self._meshes(prepared, memo)
        groups: dict = {}  # id(Texture) -> bind group (the Prepared holds the textures)
        for t in prepared.textures:
            if t is not None and id(t) not in groups:
                groups[id(t)] = self.textures.group(t, memo)
        models = self.memo.models(scene, meshes, model_matrices)
        fmt = limits.color_format(scene, self.features)
        tgt = self.targets.get(r.width, r.height, fmt, r.msaa, r.depth)
        frame = Frame(scene, plan, meshes, models, [], [], [], tgt, fmt, r.msaa,
                      FrameVariant.of(scene, plan, fmt), pairs=prepared.pairs, depth_target=tgt,
                      textures=[None if t is None else groups[id(t)] for t in prepared.textures])
        if r.depth and r.msaa > 1:  # MSAA depth cannot be copied: a 1-sample depth pass
            frame.depth_target = self.targets.get(r.width, r.height, fmt, 1, True)
        return frame

    def _meshes(self, prepared: Prepared, memo: dict) -> list[GpuMesh]:
        """Each mesh's GpuMesh with its variant; meshes sharing buffers and a variant share one
        object (what draws.instance_runs groups by).  A thousand copies of one primitive cost
        a tuple and a dictionary lookup each."""
        scene, out, seen = prepared.scene, [], {}
        cull, two = scene.render.cull, scene.light_model.two_side
        for m, g, t in zip(scene.meshes, prepared.geometry, prepared.mapped, strict=True):
            # (Scene.mesh_cull and mesh_two_side, inlined; the Prepared holds the Geometry)
            key = (id(g), t is not None, cull if m.cull is None else m.cull,
                   two if m.two_side is None else m.two_side)
            gm = seen.get(key)
            if gm is None:
                gm = self.meshes.get(g, memo)
                variant = MeshVariant(gm.vertex_colors, *key[1:])
                gm = seen[key] = memo.setdefault(("variant", id(gm), variant),
                                                 replace(gm, variant=variant))
            out.append(gm)
        return out

    @staticmethod
    def _transparent(frame: Frame, opacity: np.ndarray) -> list[int]:
        """The meshes with alpha < 1 (material, texture or vertex colours); the rest are set
        opaque."""
        n = len(frame.meshes)
        clear = np.minimum(opacity, frame.per_mesh("min_vertex_alpha").reshape(n)) < 1
        frame.opaque += np.flatnonzero(~clear).tolist()
        return np.flatnonzero(clear).tolist()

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


@functools.lru_cache(maxsize=256)
def variant_name(shading: str, constants: tuple, values: str = "") -> str:
    """A short, stable name for a shader variant (``constants``: the sorted (name, value)
    pairs), e.g. ``phong-L4-a1f13c``; render.specialize = values adds the values' key, e.g.
    ``phong-L4-a1f13c-v3e0b9d``."""
    digest = hashlib.blake2b(repr(list(constants)).encode(), digest_size=3).hexdigest()
    n = int(dict(constants)["N_LIGHTS"])
    return f"{shading}-L{n}-{digest}" + (f"-v{values[:6]}" if values else "")


def shader_parts(features: set[str]) -> list[ShaderPart]:
    """What the transparency passes the device can run add to the mesh modules."""
    parts = (cls.shader_for(features) for cls in PASSES.values()
             if features.issuperset(cls.features))
    return [p for p in parts if p is not None]
