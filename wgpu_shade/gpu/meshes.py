"""Geometry and textures on the device: each mesh's vertex (and index) buffers and each
texture's bind group, uploaded once and kept by content within a byte and an entry budget
(least recently used go first; see wgpu_shade.assets.cache.LruCache)."""

from __future__ import annotations

import hashlib

import numpy as np
import wgpu

from ..assets import geometry, textures
from ..assets.cache import Held, LruCache
from ..scene import Mesh, Scene
from ..scene.paths import resolve
from . import bindings
from .frame import GpuMesh

_U = wgpu.BufferUsage
_T = wgpu.TextureUsage
# a texture goes up in pieces of about this size, the queue drained between them, so the staging
# copies wgpu makes of the data stay this size however large the texture
UPLOAD_CHUNK_BYTES = 32 << 20


def _mesh_key(mesh: Mesh, scene: Scene) -> str:
    """What a mesh's buffers depend on: its primitive's parameters, its file (path, time and
    size) or its inline arrays' content (polygons included); with its normal mode."""
    if mesh.primitive is not None:  # (the fields by hand: model_dump costs 20 us a mesh)
        return repr((mesh.primitive, mesh.subdivisions, mesh.radius, mesh.tube_radius,
                     mesh.size, mesh.normal_mode))
    if mesh.file is not None:
        p = resolve(mesh.file, scene.base_dir, "meshes.file")
        st = p.stat() if p.is_file() else None
        return repr((str(p), st and st.st_mtime_ns, st and st.st_size, mesh.normal_mode))
    hit = _INLINE_KEYS.get(Held(mesh))  # (Meshes are immutable: the same one, the same key)
    if hit is not None:
        return hit[0]
    h = hashlib.blake2b(mesh.normal_mode.encode(), digest_size=16)
    for a, dt in zip(_inline_arrays(mesh), _INLINE_DTYPES, strict=True):
        h.update(b"-" if a is None else np.asarray(a, dt).tobytes())
    if mesh.polygons is not None:  # (left out when absent: the keys of before stay)
        h.update(b"polygons" + np.asarray(mesh.polygons, np.int64).tobytes())
    _INLINE_KEYS.put(Held(mesh), (h.hexdigest(), _held_bytes(mesh)))
    return h.hexdigest()


_INLINE_DTYPES = (np.float64, np.int64, np.float64, np.float64, np.float64)


def _inline_arrays(mesh: Mesh) -> tuple:
    return mesh.vertices, mesh.faces, mesh.normals, mesh.colors, mesh.uvs


def _held_bytes(mesh: Mesh) -> int:
    """What keeping a Mesh alive for its key holds: its inline arrays."""
    return sum(np.asarray(a).nbytes for a in (*_inline_arrays(mesh), mesh.polygons)
               if a is not None)


# inline meshes' content keys by Mesh object: a repeated frame of a parsed scene hashes none.
# The entry holds the Mesh (so its id stays its own), hence a budget in the bytes it keeps.
INLINE_KEYS_BYTES = 64 << 20
_INLINE_KEYS = LruCache("inline_mesh_keys", INLINE_KEYS_BYTES, 4096, lambda e: e[1])


class MeshCache:
    """Meshes' buffers by content: at most ``max_bytes`` of buffers and ``max_meshes``
    meshes (None: no such budget)."""

    def __init__(self, device, max_meshes: int | None, max_bytes: int | None = None) -> None:
        self.device = device
        # without vertex colours location 2 reads this one white (instance-rate) vertex
        self.white = device.create_buffer_with_data(data=np.ones(4, np.float32).tobytes(),
                                                    usage=_U.VERTEX)
        self.cache = LruCache("gpu_meshes", max_bytes, max_meshes, self._bytes)

    def _bytes(self, gm: GpuMesh) -> int:
        bufs = [b for b in gm.buffers if b is not self.white] + [gm.index]
        return sum(b.size for b in bufs if b is not None)

    def get(self, mesh: Mesh, index: int, scene: Scene, flat: bool,
            textured: bool = False, memo: dict | None = None) -> GpuMesh:
        """The mesh's buffers; ``memo``: a frame's own {key: GpuMesh}, so a frame uploads a
        mesh once even when the cache cannot keep it."""
        key = (_mesh_key(mesh, scene), flat, scene.is_gl and flat, textured)
        gm = (memo or {}).get(key) or self.cache.get(key)
        if gm is None:
            md = geometry.build(mesh, scene.base_dir, f"meshes.{index}", uv=textured)
            gm = self.cache.put(key, self._upload(md, flat, scene.is_gl))
        if memo is not None:
            memo[key] = gm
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
    """Textures' bind groups by content (Texture.key): at most ``max_bytes`` of mip levels on
    the device and ``max_textures`` textures (None: no such budget)."""

    def __init__(self, device, layouts: bindings.Layouts, max_textures: int | None,
                 max_bytes: int | None = None) -> None:
        self.device = device
        self.layouts = layouts
        self.cache = LruCache("gpu_textures", max_bytes, max_textures, lambda e: e[1])
        self._fence = device.create_buffer(size=4, usage=_U.COPY_SRC)
        self._sampler = device.create_sampler(
            address_mode_u="repeat", address_mode_v="repeat", mag_filter="linear",
            min_filter="linear", mipmap_filter="linear")

    def group(self, tex: textures.Texture, memo: dict | None = None):
        """The bind group of a texture (its mip chain uploaded once, shared by content);
        ``memo``: a frame's own {Texture.key: group}, as for meshes."""
        hit = (memo or {}).get(tex.key) or self.cache.get(tex.key)
        if hit is not None:
            return hit[0]
        w, h = tex.size
        gt = self.device.create_texture(size=(w, h, 1), format="rgba8unorm-srgb",
                                        mip_level_count=len(tex.levels),
                                        usage=_T.TEXTURE_BINDING | _T.COPY_DST)
        staged = 0  # bytes written since the queue last finished its work
        for k, level in enumerate(tex.levels):
            lh, lw = level.shape[:2]
            rows = max(1, UPLOAD_CHUNK_BYTES // (4 * lw))
            for y in range(0, lh, rows):
                part = level[y:y + rows]
                self.device.queue.write_texture(
                    {"texture": gt, "mip_level": k, "origin": (0, y, 0)}, part,
                    {"offset": 0, "bytes_per_row": 4 * lw, "rows_per_image": len(part)},
                    (lw, len(part), 1))
                staged += part.nbytes
                if staged >= UPLOAD_CHUNK_BYTES:  # let the staging copies go before the next
                    self.device.queue.read_buffer(self._fence)  # submits, waits for the queue
                    staged = 0
        group = self.layouts.bind_group(
            bindings.TEXTURE, surface_map=gt.create_view(), surface_sampler=self._sampler)
        self.cache.put(tex.key, (group, tex.nbytes))
        if memo is not None:
            memo[tex.key] = (group, tex.nbytes)
        return group
