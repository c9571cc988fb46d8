"""The GPU renderer: keeps the device, specialised pipelines, geometry buffers and render targets
across frames; each frame writes a few uniforms, records the opaque pass (and the transparency
passes of wgpu_shade/passes/) and reads the image back.

Threads: one Renderer may be shared; ``render`` holds a lock for the whole frame (its uniforms,
targets, caches and readback buffers are one set), so frames from several threads run one after
another, each the image a lone call gives.  Fork: see wgpu_shade.gpu.device."""

from __future__ import annotations

import hashlib
import threading
import time
from collections import OrderedDict
from dataclasses import dataclass, field, replace
from pathlib import Path

import numpy as np
import wgpu

from ..assets import geometry, textures
from ..assets import spectra as spectral
from ..assets.gltf_lights import add_file_lights
from ..assets.obj import expand_file_materials
from ..image import Image, to_8bit
from ..plan import Plan, make_plan
from ..plan.structs import struct_dtypes, wgsl_source
from ..scene import MAX_LIGHTS, MAX_MATERIALS, Mesh, Scene, SceneError, transforms
from . import device as gpu
from .passes import BLENDS

DRAW_STRIDE = 256  # dynamic uniform offsets must be multiples of 256
MAX_TARGETS = 8  # image size / format / sample count combinations kept
MESH_MODULES = ("structs", "bindings", "lighting", "fog", "mesh", "oit_weighted", "oit_peel")
TEXTURE_PRELUDE = {False: "texture_none", True: "texture_map"}  # put before MESH_MODULES
OPTIONAL_FEATURES = ("primitive-index", "float32-blendable", "shader-f16", "shader-f64")
PRECISION_FEATURE = {"f16": "shader-f16", "f64": "shader-f64"}
_U = wgpu.BufferUsage
_T = wgpu.TextureUsage


@dataclass
class GpuMesh:
    buffers: list  # position, normal, color, [shade point], uv
    index: object | None  # uint32 index buffer, None for de-indexed (flat) meshes
    count: int  # indices or vertices to draw
    vertex_colors: bool
    n_triangles: int
    min_vertex_alpha: float
    center: np.ndarray  # model-space bounding-box centre; buffers hold positions relative to it
    half_size: np.ndarray  # model-space bounding-box half extents
    textured: bool = False  # drawn with the texture shaders (wgsl/texture_map.wgsl)
    cull: str = "none"  # this frame's face culling and two-sided lighting for the mesh
    two_side: bool = False


@dataclass
class Frame:
    """One render's state, handed to the passes."""

    scene: Scene
    plan: Plan
    meshes: list[GpuMesh]
    models: list[np.ndarray]  # per mesh: model matrix of its uploaded (centred) positions
    opaque: list[int]  # mesh indices drawn in the opaque pass
    transparent: list[int]  # mesh indices left to the transparency pass
    blended: list[int]  # mesh indices the opaque pass alpha-blends (transparency = sorted)
    target: dict
    fmt: str
    samples: int
    info: dict = field(default_factory=dict)
    textures: list = field(default_factory=list)  # per mesh: its texture bind group or None

    def transparent_rect(self) -> tuple[int, int, int, int]:
        """The window rectangle (x, y, w, h) holding every transparent mesh: the full-screen
        composites need run only there."""
        w, h = self.target["width"], self.target["height"]
        if not self.transparent:
            return 0, 0, 0, 0
        # every mesh's 8 bounding-box corners at once (a Python loop costs ~1 ms at 64 meshes)
        signs = np.array([[sx, sy, sz, 0] for sx in (-1, 1) for sy in (-1, 1) for sz in (-1, 1)])
        half = np.array([[*self.meshes[i].half_size, 1.0] for i in self.transparent])
        corners = signs[None] * half[:, None] + np.array([0, 0, 0, 1.0])  # (n, 8, 4)
        models = np.stack([self.models[i] for i in self.transparent])  # (n, 4, 4)
        clip = ((self.plan.projection @ self.plan.view @ models) @ corners.transpose(0, 2, 1)
                ).transpose(0, 2, 1).reshape(-1, 4)
        if (clip[:, 3] <= 1e-9).any():  # a corner at or behind the eye: no tight bound
            return 0, 0, w, h
        ndc = clip[:, :2] / clip[:, 3:]
        px = np.stack([(ndc[:, 0] + 1) * 0.5 * w, (1 - ndc[:, 1]) * 0.5 * h])
        lo, hi = np.minimum(px.min(1), [w, h]), np.maximum(px.max(1), 0)
        x0, y0 = (int(max(np.floor(v) - 1, 0)) for v in lo)
        x1, y1 = int(min(np.ceil(hi[0]) + 1, w)), int(min(np.ceil(hi[1]) + 1, h))
        return (x0, y0, max(x1 - x0, 0), max(y1 - y0, 0)) if x1 > x0 and y1 > y0 else (0, 0, 0, 0)

    @property
    def far_depth(self) -> float:
        """The depth clear value: the far plane's window depth."""
        return 0.0 if self.scene.reversed_z else 1.0

    @property
    def near_depth(self) -> float:
        return 1.0 - self.far_depth


# depth tests turned around for reversed-Z, so ``less`` still means "nearer passes"
_REVERSED_TEST = {"less": "greater", "less-equal": "greater-equal", "greater": "less",
                  "greater-equal": "less-equal"}


def _vertex_layouts(flat: bool, vertex_colors: bool, textured: bool = False) -> list[dict]:
    def at(loc: int, fmt: str = "float32x3", stride: int = 12, step: str = "vertex"):
        return {"array_stride": stride, "step_mode": step,
                "attributes": [{"format": fmt, "offset": 0, "shader_location": loc}]}

    # without vertex colours a one-element instance-rate buffer feeds location 2
    layouts = [at(0), at(1), at(2, "float32x4", 16, "vertex" if vertex_colors else "instance")]
    if flat:
        layouts.append(at(3))
    if textured:  # texture coordinates (untextured shaders have no such input)
        layouts.append(at(4, "float32x2", 8))
    return layouts


class Renderer:
    """Renders Scenes (or dicts / JSON) to Images; reuse one for many frames.  Thread-safe by a
    lock: concurrent ``render`` calls are serialised, one frame at a time."""

    def __init__(self, adapter: str = "auto", max_cached_meshes: int = 64):
        self._lock = threading.Lock()  # one frame at a time: a frame's GPU state is shared
        self.adapter = gpu.request_adapter(adapter)
        self.device = gpu.request_device(self.adapter, OPTIONAL_FEATURES)
        self.features = set(self.device.features)
        self.info = dict(self.adapter.info)
        dev = self.device
        self.limits = self.adapter.limits
        self._modules: dict = {}
        self.composite_module = dev.create_shader_module(code=wgsl_source("structs",
                                                                          "composite"))
        dt = struct_dtypes()
        usage = _U.UNIFORM | _U.COPY_DST
        self._frame_buf = dev.create_buffer(size=dt["Frame"].itemsize, usage=usage)
        self._light_buf = dev.create_buffer(size=dt["Light"].itemsize * MAX_LIGHTS, usage=usage)
        self._mat_buf = dev.create_buffer(size=dt["Material"].itemsize * MAX_MATERIALS, usage=usage)
        self._draw_buf = None
        self._draw_capacity = 0
        vis = wgpu.ShaderStage.VERTEX | wgpu.ShaderStage.FRAGMENT
        self._bind_layouts: dict = {}
        self._bgl0 = self.bind_layout("frame", [
            {"binding": i, "visibility": vis, "buffer": {"type": "uniform"}} for i in range(3)
        ] + [{"binding": 3, "visibility": vis, "buffer": {"type": "read-only-storage"}}])
        self._bgl1 = self.bind_layout("draw", [{
            "binding": 0, "visibility": vis,
            "buffer": {"type": "uniform", "has_dynamic_offset": True,
                       "min_binding_size": dt["Draw"].itemsize},
        }])
        self._layouts: dict = {}
        self._tables_buf = None
        self._tables_buffer(16)
        white = np.ones(4, np.float32)
        self._white = dev.create_buffer_with_data(data=white.tobytes(), usage=_U.VERTEX)
        self.bind_layout("none", [])  # group 2 of textured pipelines in passes without one
        self._empty_group = dev.create_bind_group(layout=self.bind_layout("none"), entries=[])
        self.bind_layout("texture", [
            {"binding": 0, "visibility": wgpu.ShaderStage.FRAGMENT,
             "texture": {"sample_type": "float", "view_dimension": "2d"}},
            {"binding": 1, "visibility": wgpu.ShaderStage.FRAGMENT,
             "sampler": {"type": "filtering"}}])
        self._sampler = dev.create_sampler(
            address_mode_u="repeat", address_mode_v="repeat", mag_filter="linear",
            min_filter="linear", mipmap_filter="linear")
        self._textures: OrderedDict = OrderedDict()  # Texture.key -> bind group
        self._empty2: set[int] = set()  # ids of pipelines with the empty group 2
        self._pipelines: dict = {}
        self._meshes: OrderedDict = OrderedDict()
        self._max_meshes = max_cached_meshes
        self._targets: OrderedDict = OrderedDict()  # least recently used first
        self.pipelines_compiled = 0
        self.pass_state: dict = {}  # per transparency mode: its own targets and buffers

    # -- pipelines ------------------------------------------------------------------------
    def mesh_module(self, precision: str, textured: bool = False):
        """The mesh shader module, its lighting arithmetic in ``precision``, with the texture
        bindings when ``textured``."""
        key = (precision, textured)
        if key not in self._modules:
            enables = ["f16"] if precision == "f16" else []
            src = wgsl_source(f"precision_{precision}", TEXTURE_PRELUDE[textured], *MESH_MODULES)
            if "primitive-index" in self.features:  # the exact mode's collect pass needs it
                enables.append("primitive_index")
                src += wgsl_source("oit_exact")
            src = "".join(f"enable {e};\n" for e in enables) + src
            self._modules[key] = self.device.create_shader_module(code=src)
        return self._modules[key]

    def bind_layout(self, name: str, entries: list[dict] | None = None):
        """A bind group layout by name, made once per device from ``entries``."""
        if name not in self._bind_layouts:
            self._bind_layouts[name] = self.device.create_bind_group_layout(entries=entries)
        return self._bind_layouts[name]

    def _pipeline_layout(self, groups: tuple[str, ...]):
        if groups not in self._layouts:
            self._layouts[groups] = self.device.create_pipeline_layout(
                bind_group_layouts=[self.bind_layout(g) for g in groups])
        return self._layouts[groups]

    def mesh_pipeline(self, frame: Frame, gm: GpuMesh, kind: str = "", targets=None,
                      depth: tuple | None = None, extra_layout: str | None = None,
                      fragment: str | None = None):
        """The pipeline drawing ``gm`` for pass ``kind`` ("" opaque, "weighted", "peel",
        "exact"): ``targets`` are (format, blend name) pairs, ``depth`` (compare, write),
        ``extra_layout`` the name of a third bind group layout (see ``bind_layout``),
        ``fragment`` a fragment entry point other than fs_<shading>[_<kind>]."""
        r = frame.scene.render
        targets = targets if targets is not None else ((frame.fmt, "replace"),)
        depth = depth if depth is not None else (r.depth_test, r.depth_write)
        if frame.scene.reversed_z:
            depth = (_REVERSED_TEST.get(depth[0], depth[0]), depth[1])
        key = (r.shading, r.precision, tuple(sorted(frame.plan.constants.items())),
               gm.vertex_colors, gm.textured, frame.samples, gm.cull, gm.two_side,
               r.front_face, kind, targets, depth, extra_layout, fragment)
        pipe = self._pipelines.get(key)
        if pipe is not None:
            return pipe
        consts = dict(frame.plan.constants)
        consts["VERTEX_COLORS"] = float(gm.vertex_colors)
        consts["TWO_SIDE"] = float(gm.two_side)
        entry = fragment or ("fs_" + r.shading + (f"_{kind}" if kind else ""))
        module = self.mesh_module(r.precision, gm.textured)
        groups = ("frame", "draw") + ((extra_layout,) if extra_layout else ())
        if gm.textured:
            groups = ("frame", "draw", extra_layout or "none", "texture")
        pipe = self.device.create_render_pipeline(
            layout=self._pipeline_layout(groups),
            vertex={"module": module, "entry_point": f"vs_{r.shading}",
                    "constants": consts, "buffers": _vertex_layouts(r.shading == "flat",
                                                                    gm.vertex_colors,
                                                                    gm.textured)},
            primitive={"topology": "triangle-list", "front_face": r.front_face,
                       "cull_mode": gm.cull},
            depth_stencil={"format": "depth32float", "depth_write_enabled": depth[1],
                           "depth_compare": depth[0]},
            multisample={"count": frame.samples},
            fragment={"module": module, "entry_point": entry, "constants": consts,
                      "targets": [{"format": f, "blend": BLENDS[b]} for f, b in targets]},
        )
        self._pipelines[key] = pipe
        if gm.textured and not extra_layout:
            self._empty2.add(id(pipe))
        self.pipelines_compiled += 1
        return pipe

    def composite_pipeline(self, entry: str, fmt: str, blend: str, layout: str,
                           reversed_z: bool = False):
        """A full-screen pass of composite.wgsl drawing into ``fmt``; ``layout`` names its bind
        group layout."""
        key = ("composite", entry, fmt, blend, layout, reversed_z)
        pipe = self._pipelines.get(key)
        if pipe is None:
            pipe = self.device.create_render_pipeline(
                layout=self._pipeline_layout((layout,)),
                vertex={"module": self.composite_module, "entry_point": "vs_fullscreen"},
                primitive={"topology": "triangle-list"},
                fragment={"module": self.composite_module, "entry_point": entry,
                          "constants": {"REVERSED_Z": float(reversed_z)},
                          "targets": [{"format": fmt, "blend": BLENDS[blend]}]},
            )
            self._pipelines[key] = pipe
            self.pipelines_compiled += 1
        return pipe

    def draw_meshes(self, pass_, frame: Frame, which: list[int], pipeline_for) -> None:
        """Record the draws of meshes ``which``; ``pipeline_for(i, gm)`` picks each pipeline."""
        pass_.set_bind_group(0, self._bind0)
        for i in which:
            gm = frame.meshes[i]
            pipe = pipeline_for(i, gm)
            pass_.set_pipeline(pipe)
            pass_.set_bind_group(1, self._bind1, [i * DRAW_STRIDE])
            if gm.textured:
                if id(pipe) in self._empty2:
                    pass_.set_bind_group(2, self._empty_group)
                pass_.set_bind_group(3, frame.textures[i])
            for slot, b in enumerate(gm.buffers):
                pass_.set_vertex_buffer(slot, b)
            if gm.index is not None:
                pass_.set_index_buffer(gm.index, "uint32")
                pass_.draw_indexed(gm.count)
            else:
                pass_.draw(gm.count)

    # -- geometry and targets -------------------------------------------------------------
    def _mesh(self, mesh: Mesh, index: int, scene: Scene, flat: bool,
              textured: bool = False) -> GpuMesh:
        md = None
        if mesh.primitive is not None:
            src = mesh.model_dump(include={"primitive", "subdivisions", "radius", "tube_radius",
                                           "size", "normal_mode"})
            key = repr(sorted(src.items()))
        elif mesh.file is not None:
            p = Path(mesh.file)
            if not p.is_absolute() and scene.base_dir:
                p = Path(scene.base_dir) / p
            st = p.stat() if p.is_file() else None
            key = repr((str(p), st and st.st_mtime_ns, st and st.st_size, mesh.normal_mode))
        else:  # inline arrays: keyed by their content, built only when new
            h = hashlib.blake2b(mesh.normal_mode.encode(), digest_size=16)
            for a, dt in ((mesh.vertices, np.float64), (mesh.faces, np.int64),
                          (mesh.normals, np.float64), (mesh.colors, np.float64),
                          (mesh.uvs, np.float64)):
                h.update(b"-" if a is None else np.asarray(a, dt).tobytes())
            key = h.hexdigest()
        key = (key, flat, scene.is_gl and flat, textured)
        gm = self._meshes.get(key)
        if gm is not None:
            self._meshes.move_to_end(key)
            return gm
        if md is None:
            md = geometry.build(mesh, scene.base_dir, f"meshes.{index}", uv=textured)
        gm = self._upload(md, flat, scene.is_gl)
        self._meshes[key] = gm
        if len(self._meshes) > self._max_meshes:
            self._meshes.popitem(last=False)
        return gm

    def _upload(self, md: geometry.MeshData, flat: bool, gl: bool) -> GpuMesh:
        dev = self.device

        def vb(a):
            return dev.create_buffer_with_data(data=np.ascontiguousarray(a, np.float32).tobytes(),
                                               usage=_U.VERTEX)

        # positions go up relative to the mesh's centre, subtracted in float64; the centre is
        # folded into the modelview (also float64), so far-off geometry keeps f32 precision
        lo, hi = md.positions.min(0), md.positions.max(0)
        centre = (lo + hi) / 2
        min_alpha = 1.0 if md.colors is None else float(md.colors[:, 3].min())
        meta = (md.n_triangles, min_alpha, centre, (hi - lo) / 2)
        textured = md.uv is not None
        if flat:
            pos, sp, sn, col, uv = geometry.flat_arrays(md, gl)
            bufs = [vb(pos - centre), vb(sn), vb(col) if col is not None else self._white,
                    vb(sp - centre)] + ([vb(uv)] if textured else [])
            return GpuMesh(bufs, None, len(pos), col is not None, *meta, textured)
        col = md.colors
        bufs = [vb(md.positions - centre), vb(md.normals),
                vb(col) if col is not None else self._white] + ([vb(md.uv)] if textured else [])
        idx = dev.create_buffer_with_data(data=md.faces.astype(np.uint32).tobytes(),
                                          usage=_U.INDEX)
        return GpuMesh(bufs, idx, md.faces.size, col is not None, *meta, textured)

    def _texture_group(self, tex: textures.Texture):
        """The bind group of a texture (its mip chain uploaded once, shared by content)."""
        group = self._textures.get(tex.key)
        if group is not None:
            self._textures.move_to_end(tex.key)
            return group
        w, h = tex.size
        gt = self.device.create_texture(size=(w, h, 1), format="rgba8unorm-srgb",
                                        mip_level_count=len(tex.levels),
                                        usage=_T.TEXTURE_BINDING | _T.COPY_DST)
        for k, level in enumerate(tex.levels):
            lh, lw = level.shape[:2]
            self.device.queue.write_texture(
                {"texture": gt, "mip_level": k, "origin": (0, 0, 0)}, level.tobytes(),
                {"offset": 0, "bytes_per_row": 4 * lw, "rows_per_image": lh}, (lw, lh, 1))
        group = self.device.create_bind_group(layout=self.bind_layout("texture"), entries=[
            {"binding": 0, "resource": gt.create_view()},
            {"binding": 1, "resource": self._sampler}])
        self._textures[tex.key] = group
        if len(self._textures) > self._max_meshes:
            self._textures.popitem(last=False)
        return group

    def _target(self, w: int, h: int, fmt: str, samples: int, want_depth: bool):
        key = (w, h, fmt, samples)
        t = self._targets.get(key)
        if t is not None:
            self._targets.move_to_end(key)
        else:
            if len(self._targets) >= MAX_TARGETS:  # drop the least recently used size
                old, _ = self._targets.popitem(last=False)
                self.pass_state = {k: v for k, v in self.pass_state.items() if k[1] != old}
            dev = self.device
            size = (w, h, 1)
            color = dev.create_texture(size=size, format=fmt,
                                       usage=_T.RENDER_ATTACHMENT | _T.COPY_SRC)
            msaa = None
            if samples > 1:
                msaa = dev.create_texture(size=size, format=fmt, usage=_T.RENDER_ATTACHMENT,
                                          sample_count=samples)
            depth = dev.create_texture(
                size=size, format="depth32float", sample_count=samples,
                usage=_T.RENDER_ATTACHMENT | _T.COPY_SRC | _T.TEXTURE_BINDING)
            bpp = 16 if fmt == "rgba32float" else 8 if fmt == "rgba16float" else 4
            row = -(-w * bpp // 256) * 256
            read = dev.create_buffer(size=row * h, usage=_U.COPY_DST | _U.MAP_READ)
            t = {"key": key, "width": w, "height": h, "color": color, "msaa": msaa,
                 "depth": depth, "bpp": bpp, "row": row, "read": read,
                 "color_view": color.create_view(),
                 "msaa_view": msaa.create_view() if msaa else None,
                 "depth_view": depth.create_view()}
            self._targets[key] = t
        if want_depth and "depth_read" not in t:
            t["depth_row"] = -(-w * 4 // 256) * 256
            t["depth_read"] = self.device.create_buffer(size=t["depth_row"] * h,
                                                        usage=_U.COPY_DST | _U.MAP_READ)
        return t

    def _tables_buffer(self, nbytes: int):
        """The ``tables`` storage buffer (spectra, intensity diagrams), grown as needed; group 0
        is rebuilt around it."""
        if self._tables_buf is not None and self._tables_buf.size >= nbytes:
            return
        size = max(nbytes, 2 * (self._tables_buf.size if self._tables_buf else 0), 16)
        self._tables_buf = self.device.create_buffer(size=size, usage=_U.STORAGE | _U.COPY_DST)
        self._bind0 = self.device.create_bind_group(layout=self._bgl0, entries=[
            {"binding": 0, "resource": {"buffer": self._frame_buf}},
            {"binding": 1, "resource": {"buffer": self._light_buf}},
            {"binding": 2, "resource": {"buffer": self._mat_buf}},
            {"binding": 3, "resource": {"buffer": self._tables_buf}},
        ])

    def _draws_buffer(self, n: int):
        if n > self._draw_capacity:
            self._draw_capacity = max(n, 2 * self._draw_capacity, 16)
            self._draw_buf = self.device.create_buffer(
                size=self._draw_capacity * DRAW_STRIDE, usage=_U.UNIFORM | _U.COPY_DST)
            self._bind1 = self.device.create_bind_group(layout=self._bgl1, entries=[{
                "binding": 0,
                "resource": {"buffer": self._draw_buf, "offset": 0,
                             "size": struct_dtypes()["Draw"].itemsize},
            }])

    # -- a frame ----------------------------------------------------------------------------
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
        if scene.transparency == "exact" and "primitive-index" not in self.features:
            raise SceneError("render.transparency: 'exact' needs the device feature "
                             "primitive-index, which this adapter lacks (use peel:N)")

    def color_format(self, scene: Scene) -> str:
        r = scene.render
        if not r.hdr:
            return "rgba8unorm-srgb" if scene.output == "srgb" else "rgba8unorm"
        if r.msaa > 1 or "float32-blendable" not in self.features:
            return "rgba16float"  # rgba32float can be neither resolved nor (here) blended
        return "rgba32float"

    def render(self, scene: Scene | dict | str | Path) -> Image:
        """The scene's image; threads calling this wait for each other (one frame at a time).
        In a forked child of a process that had a device it raises ForkedDeviceError."""
        gpu.check_not_forked()  # before the lock: fork may have copied it held
        with self._lock:
            return self._render(scene)

    def _render(self, scene: Scene | dict | str | Path) -> Image:
        t0 = time.perf_counter()
        # files' materials (OBJ + MTL: one mesh a material) and lights (glTF)
        scene = expand_file_materials(add_file_lights(Scene.parse(scene)))
        scene = spectral.prepare(scene)  # rgb: spectra reduced to RGB
        self.check(scene)
        r = scene.render
        plan = make_plan(scene)
        fmt = self.color_format(scene)
        compiled = self.pipelines_compiled
        flat = r.shading == "flat"
        mapped = [textures.mesh_material(scene, m, f"meshes.{i}")
                  for i, m in enumerate(scene.meshes)]
        meshes = [replace(self._mesh(m, i, scene, flat, mapped[i] is not None),
                          cull=scene.mesh_cull(m), two_side=scene.mesh_two_side(m))
                  for i, m in enumerate(scene.meshes)]
        for i, t in enumerate(mapped):
            spectral.check_rgb_only(r, f"meshes.{i}", t is not None)
        groups = [None if t is None else self._texture_group(textures.load(
            t, scene.base_dir, textures.material_path(m, i)))
            for i, (m, t) in enumerate(zip(scene.meshes, mapped, strict=True))]
        models = [m.transform.to_matrix() @ transforms.translation(gm.center)
                  for m, gm in zip(scene.meshes, meshes, strict=True)]
        opaque, transparent, blended = self._split(scene, plan, meshes, models)
        t1 = time.perf_counter()

        q = self.device.queue
        q.write_buffer(self._frame_buf, 0, plan.frame.tobytes())
        q.write_buffer(self._light_buf, 0, plan.lights.tobytes())
        q.write_buffer(self._mat_buf, 0, plan.materials.tobytes())
        self._tables_buffer(plan.tables.nbytes)
        q.write_buffer(self._tables_buf, 0, plan.tables.tobytes())
        if meshes:
            self._draws_buffer(len(meshes))
            draws = np.zeros((len(meshes), DRAW_STRIDE), np.uint8)
            first = np.cumsum([0] + [gm.n_triangles for gm in meshes])
            for i, m in enumerate(scene.meshes):
                d = plan.draw(models[i], scene.material_of(m.material),
                              scene.material_of(m.back_material or m.material), i,
                              int(first[i]) & 0xFFFFFFFF)
                draws[i, : d.nbytes] = np.frombuffer(d.tobytes(), np.uint8)
            q.write_buffer(self._draw_buf, 0, draws.tobytes())

        tgt = self._target(r.width, r.height, fmt, r.msaa, r.depth)
        frame = Frame(scene, plan, meshes, models, opaque, transparent, blended, tgt, fmt,
                      r.msaa, textures=groups)
        mode = scene.transparency
        for _attempt in range(3):  # the exact mode may grow its pool and render again
            enc = self.device.create_command_encoder()
            self._opaque_pass(enc, frame, tgt, r.msaa)
            if transparent and mode not in ("none", "sorted"):
                _pass_module(mode).encode(self, frame, enc)
            dtgt = tgt
            if r.depth and r.msaa > 1:  # MSAA depth cannot be copied: a 1-sample depth pass
                dtgt = self._target(r.width, r.height, fmt, 1, True)
                depth_frame = Frame(scene, plan, meshes, models, opaque, [], blended, dtgt,
                                    fmt, 1, textures=groups)
                self._opaque_pass(enc, depth_frame, dtgt, 1)
            self._copy_out(enc, tgt, dtgt, r)
            q.submit([enc.finish()])
            if not (transparent and mode == "exact"
                    and _pass_module(mode).needs_rerun(self, frame)):
                break
        t2 = time.perf_counter()

        h, w = r.height, r.width
        raw = self._read(tgt["read"], tgt["row"], h, w * tgt["bpp"])
        hdr = depth = None
        if fmt in ("rgba32float", "rgba16float"):
            hdr = raw.view(np.float32 if fmt == "rgba32float" else np.float16).reshape(h, w, 4)
            hdr = hdr.astype(np.float32)
            color = to_8bit(hdr, scene.output)
        else:
            color = raw.reshape(h, w, 4)
        if r.depth:
            depth = self._read(dtgt["depth_read"], dtgt["depth_row"], h, w * 4)
            depth = depth.view(np.float32).reshape(h, w)
            if scene.reversed_z:
                depth = 1.0 - depth  # report OpenGL's window depth either way
        t3 = time.perf_counter()
        info = {
            "adapter": self.info.get("device"),
            "variant": variant_name(r.shading, plan.constants),
            "transparency": mode,
            "color": r.color,
            "lights": len(scene.lights),  # the scene's and its glTF files'
            "transparent_meshes": len(transparent) + len(blended),
            "pipelines_compiled": self.pipelines_compiled - compiled,
            "triangles": sum(m.n_triangles for m in meshes),
            **frame.info,
            "ms": {"prepare": 1e3 * (t1 - t0), "encode": 1e3 * (t2 - t1),
                   "gpu_and_readback": 1e3 * (t3 - t2), "total": 1e3 * (t3 - t0)},
        }
        return Image(color, hdr, depth, info)

    @staticmethod
    def _split(scene: Scene, plan: Plan, meshes: list[GpuMesh], models: list[np.ndarray]):
        """Opaque, transparent and blended mesh indices: ``sorted`` moves the transparent ones
        into the opaque pass, blended, back to front after the opaque meshes."""
        mode = scene.transparency
        opaque, transparent = [], []
        for i, (m, gm) in enumerate(zip(scene.meshes, meshes, strict=True)):
            alpha = min(textures.mesh_opacity(scene, m, i), gm.min_vertex_alpha)
            (transparent if alpha < 1 and mode != "none" else opaque).append(i)
        if mode == "sorted" and transparent:
            blended = back_to_front(plan, models, transparent)
            return opaque + blended, [], blended
        return opaque, transparent, []

    def _opaque_pass(self, enc, frame: Frame, tgt: dict, samples: int) -> None:
        """Clear, then the opaque meshes (and, for ``sorted``, the blended ones after them)."""
        scene = frame.scene
        bg = scene.background
        view = tgt["msaa_view"] if samples > 1 else tgt["color_view"]
        pass_ = enc.begin_render_pass(
            color_attachments=[{
                "view": view, "resolve_target": tgt["color_view"] if samples > 1 else None,
                "clear_value": tuple(float(c) for c in bg), "load_op": "clear",
                "store_op": "store",
            }],
            depth_stencil_attachment={"view": tgt["depth_view"],
                                      "depth_clear_value": frame.far_depth,
                                      "depth_load_op": "clear", "depth_store_op": "store"},
        )
        blended = set(frame.blended)

        def pipeline_for(i: int, gm: GpuMesh):
            if i in blended:
                return self.mesh_pipeline(frame, gm, targets=((frame.fmt, "over"),),
                                          depth=(scene.render.depth_test, False))
            return self.mesh_pipeline(frame, gm)

        self.draw_meshes(pass_, frame, frame.opaque, pipeline_for)
        pass_.end()

    def _copy_out(self, enc, tgt: dict, dtgt: dict, r) -> None:
        h, w = r.height, r.width
        enc.copy_texture_to_buffer(
            {"texture": tgt["color"]},
            {"buffer": tgt["read"], "bytes_per_row": tgt["row"], "rows_per_image": h}, (w, h, 1))
        if r.depth:
            enc.copy_texture_to_buffer(
                {"texture": dtgt["depth"], "aspect": "depth-only"},
                {"buffer": dtgt["depth_read"], "bytes_per_row": dtgt["depth_row"],
                 "rows_per_image": h}, (w, h, 1))

    @staticmethod
    def _read(buf, row: int, h: int, used: int) -> np.ndarray:
        buf.map_sync(wgpu.MapMode.READ)
        try:
            data = np.frombuffer(buf.read_mapped(copy=False), np.uint8).reshape(h, row)
            out = data[:, :used].copy()  # a copy: the mapping is reused by the next frame
        finally:
            buf.unmap()
        return out


def back_to_front(plan: Plan, models: list[np.ndarray], which: list[int]) -> list[int]:
    """Mesh indices ``which`` sorted farthest first by the eye depth of their bounding-box
    centres."""
    return sorted(which, key=lambda i: (plan.view @ models[i])[2, 3])  # more negative: farther


def _pass_module(mode: str):
    from .passes import exact, peel, weighted

    return {"weighted": weighted, "exact": exact}.get(mode, peel)


def variant_name(shading: str, constants: dict) -> str:
    """A short, stable name for a shader variant, e.g. ``phong-L4-a1f13c``."""
    digest = hashlib.blake2b(repr(sorted(constants.items())).encode(), digest_size=3).hexdigest()
    return f"{shading}-L{int(constants['N_LIGHTS'])}-{digest}"
