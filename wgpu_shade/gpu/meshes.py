"""Geometry and textures on the device: each mesh's vertex (and index) buffers and each
texture's bind group, uploaded once and kept by content within a byte and an entry budget
(least recently used go first; see wgpu_shade.assets.cache.LruCache)."""

from __future__ import annotations

import numpy as np
import wgpu

from ..assets import Geometry
from ..assets.textures import Texture
from ..memory import LruCache
from . import bindings
from .frame import GpuMesh

_U = wgpu.BufferUsage
_T = wgpu.TextureUsage
# a texture goes up in pieces of about this size, the queue drained between them, so the staging
# copies wgpu makes of the data stay this size however large the texture
UPLOAD_CHUNK_BYTES = 32 << 20


class MeshCache:
    """Meshes' buffers by content: at most ``max_bytes`` of buffers and ``max_meshes``
    meshes (None: no such budget)."""

    def __init__(self, device, max_meshes: int | None, max_bytes: int | None = None) -> None:
        self.device = device
        # without vertex colours location 2 reads this one white (instance-rate) vertex
        self.white = device.create_buffer_with_data(data=np.ones(4, np.float32).tobytes(),
                                                    usage=_U.VERTEX)
        self.cache = LruCache("gpu_meshes", max_bytes, max_meshes)

    def _bytes(self, gm: GpuMesh) -> int:
        bufs = [b for b in gm.buffers if b is not self.white] + [gm.index]
        return sum(b.size for b in bufs if b is not None)

    def get(self, g: Geometry, memo: dict | None = None) -> GpuMesh:
        """The buffers of ``g`` (by its key); ``memo``: a frame's own {key: GpuMesh}, so a
        frame uploads a mesh once even when the cache cannot keep it."""
        gm = (memo or {}).get(g.key) or self.cache.get(g.key)
        if gm is None:
            gm = self._upload(g)
            self.cache.put(g.key, gm, self._bytes(gm))
        if memo is not None:
            memo[g.key] = gm
        return gm

    def _upload(self, g: Geometry) -> GpuMesh:
        dev, md = self.device, g.data

        def vb(a):
            return dev.create_buffer_with_data(data=np.ascontiguousarray(a, np.float32).tobytes(),
                                               usage=_U.VERTEX)

        # positions go up relative to the mesh's centre, subtracted in float64; the centre is
        # folded into the modelview (also float64), so far-off geometry keeps f32 precision
        lo, hi = md.positions.min(0), md.positions.max(0)
        centre = (lo + hi) / 2
        min_alpha = 1.0 if md.colors is None else float(md.colors[:, 3].min())
        meta = (len(md.faces), min_alpha, centre, (hi - lo) / 2)
        textured = md.uv is not None
        if g.flat is not None:
            pos, sp, sn, col, uv = g.flat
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
        self.cache = LruCache("gpu_textures", max_bytes, max_textures)
        self._fence = device.create_buffer(size=4, usage=_U.COPY_SRC)
        self._sampler = device.create_sampler(
            address_mode_u="repeat", address_mode_v="repeat", mag_filter="linear",
            min_filter="linear", mipmap_filter="linear")

    def group(self, tex: Texture, memo: dict | None = None):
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
        self.cache.put(tex.key, (group, tex.nbytes), tex.nbytes)
        if memo is not None:
            memo[tex.key] = (group, tex.nbytes)
        return group
