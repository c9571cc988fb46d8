"""Geometry and textures on the device: each mesh's vertex (and index) buffers and each
texture's bind group, uploaded once and kept by content (least recently used go first)."""

from __future__ import annotations

import hashlib
from collections import OrderedDict

import numpy as np
import wgpu

from ..assets import geometry, textures
from ..scene import Mesh, Scene
from ..scene.paths import resolve
from . import bindings
from .frame import GpuMesh

_U = wgpu.BufferUsage
_T = wgpu.TextureUsage


def _mesh_key(mesh: Mesh, scene: Scene) -> str:
    """What a mesh's buffers depend on: its primitive's parameters, its file (path, time and
    size) or its inline arrays' content (polygons included); with its normal mode."""
    if mesh.primitive is not None:
        src = mesh.model_dump(include={"primitive", "subdivisions", "radius", "tube_radius",
                                       "size", "normal_mode"})
        return repr(sorted(src.items()))
    if mesh.file is not None:
        p = resolve(mesh.file, scene.base_dir, "meshes.file")
        st = p.stat() if p.is_file() else None
        return repr((str(p), st and st.st_mtime_ns, st and st.st_size, mesh.normal_mode))
    h = hashlib.blake2b(mesh.normal_mode.encode(), digest_size=16)
    for a, dt in ((mesh.vertices, np.float64), (mesh.faces, np.int64),
                  (mesh.normals, np.float64), (mesh.colors, np.float64),
                  (mesh.uvs, np.float64)):
        h.update(b"-" if a is None else np.asarray(a, dt).tobytes())
    if mesh.polygons is not None:  # (left out when absent: the keys of before stay)
        h.update(b"polygons" + np.asarray(mesh.polygons, np.int64).tobytes())
    return h.hexdigest()


class MeshCache:
    def __init__(self, device, max_meshes: int) -> None:
        self.device = device
        self.max_meshes = max_meshes
        self._meshes: OrderedDict = OrderedDict()
        # without vertex colours location 2 reads this one white (instance-rate) vertex
        self.white = device.create_buffer_with_data(data=np.ones(4, np.float32).tobytes(),
                                                    usage=_U.VERTEX)

    def get(self, mesh: Mesh, index: int, scene: Scene, flat: bool,
            textured: bool = False) -> GpuMesh:
        key = (_mesh_key(mesh, scene), flat, scene.is_gl and flat, textured)
        gm = self._meshes.get(key)
        if gm is not None:
            self._meshes.move_to_end(key)
            return gm
        md = geometry.build(mesh, scene.base_dir, f"meshes.{index}", uv=textured)
        gm = self._meshes[key] = self._upload(md, flat, scene.is_gl)
        if len(self._meshes) > self.max_meshes:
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
            bufs = [vb(pos - centre), vb(sn), vb(col) if col is not None else self.white,
                    vb(sp - centre)] + ([vb(uv)] if textured else [])
            return GpuMesh(bufs, None, len(pos), col is not None, *meta, textured)
        col = md.colors
        bufs = [vb(md.positions - centre), vb(md.normals),
                vb(col) if col is not None else self.white] + ([vb(md.uv)] if textured else [])
        idx = dev.create_buffer_with_data(data=md.faces.astype(np.uint32).tobytes(),
                                          usage=_U.INDEX)
        return GpuMesh(bufs, idx, md.faces.size, col is not None, *meta, textured)


class TextureCache:
    def __init__(self, device, layouts: bindings.Layouts, max_textures: int) -> None:
        self.device = device
        self.layouts = layouts
        self.max_textures = max_textures
        self._groups: OrderedDict = OrderedDict()  # Texture.key -> bind group
        self._sampler = device.create_sampler(
            address_mode_u="repeat", address_mode_v="repeat", mag_filter="linear",
            min_filter="linear", mipmap_filter="linear")

    def group(self, tex: textures.Texture):
        """The bind group of a texture (its mip chain uploaded once, shared by content)."""
        group = self._groups.get(tex.key)
        if group is not None:
            self._groups.move_to_end(tex.key)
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
        group = self._groups[tex.key] = self.layouts.bind_group(
            bindings.TEXTURE, surface_map=gt.create_view(), surface_sampler=self._sampler)
        if len(self._groups) > self.max_textures:
            self._groups.popitem(last=False)
        return group
