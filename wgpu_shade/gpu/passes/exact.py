"""transparency = exact: per-pixel linked lists.  A collect pass appends every transparent
fragment in front of the opaque depth (tested in the shader, before shading, see
oit_exact.wgsl) to its pixel's list (an atomic counter hands out nodes); a full-screen resolve
sorts each list by (depth, draw, primitive) and composites exactly.  Nodes (structs.wgsl) hold
the colour in fp16 for 8-bit targets (24 bytes) and in f32 for float ones (32 bytes).

No fragment is dropped silently: the counter keeps counting past the node pool; after the frame
the renderer reads it, grows the pool (up to ``render.oit_max_fragments`` and the device's
storage binding limit) and renders again; if the cap still truncates, ``info`` says how many
fragments were lost (``oit_fragments_lost``)."""

from __future__ import annotations

import re

import numpy as np
import wgpu

from ...plan.structs import wgsl_source
from ...scene import SceneError
from ..bindings import EXACT, EXACT_32, NODES_64, RESOLVE
from ..chunks import WHOLE, Part
from ..frame import Frame, back_to_front
from ..pipelines import PassVariant
from ..shaders import FragmentOutput, ShaderPart
from .base import TransparencyPass, register, scissor

_U = wgpu.BufferUsage
# node sizes in bytes, by "full" (f32 colour), from the layout's one statement in structs.wgsl
NODE_BYTES = {full: 4 * int(re.search(rf"const NODE_WORDS_{name}: u32 = (\d+)u;",
                                      wgsl_source("structs")).group(1))
              for full, name in ((False, "HALF"), (True, "FULL"))}
# fs_<shading>_exact write half nodes, fs_<shading>_exact_full full ones
COLLECT = {full: FragmentOutput(
    "_exact_full" if full else "_exact", "",
    "if (in_front(f.clip)) {{ collect({color}, f.clip, prim, " + str(full).lower() + "); }}",
    ", @builtin(primitive_index) prim: u32") for full in (False, True)}


def full_nodes(frame: Frame) -> bool:
    """f32 colours in the nodes where the target keeps more than 8 bits."""
    return frame.fmt in ("rgba16float", "rgba32float")


def _check_order(frame: Frame) -> None:
    """The fragment order word (Draw.first_triangle + primitive) must not wrap."""
    total = sum(m.n_triangles for m in frame.meshes)
    if total > 0xFFFFFFFF:
        raise SceneError(f"meshes: {total} triangles in all; transparency 'exact' orders them "
                         f"in 32 bits (allowed up to {0xFFFFFFFF})")


# the collect pass's WGSL, by whether the device has subgroups (node allocation: see
# oit_exact_alloc_*.wgsl) and 64-bit integers (node stores: oit_exact_store_*.wgsl)
SHADERS = {(sub, wide): ShaderPart(
    ("oit_exact", "oit_exact_alloc_" + ("subgroup" if sub else "atomic"),
     "oit_exact_store_" + ("64" if wide else "32")),
    EXACT if wide else EXACT_32, (COLLECT[False], COLLECT[True]), ("primitive_index",))
    for sub in (False, True) for wide in (False, True)}


@register
class ExactPass(TransparencyPass):
    name = "exact"
    features = ("primitive-index",)
    cost_factor = 1.5  # the lists' stores, and their resolve

    @classmethod
    def shader_for(cls, features: set[str]) -> ShaderPart:
        """Per device: with subgroups and 64-bit words, or without."""
        return SHADERS["subgroup" in features, NODES_64 in features]

    def _capacity_limit(self, frame: Frame) -> int:
        node = NODE_BYTES[full_nodes(frame)]
        device_max = self.draws.limits["max-storage-buffer-binding-size"] // node
        return min(frame.scene.render.oit_max_fragments, device_max)

    def _state(self, frame: Frame) -> dict:
        st = self.state(frame)
        limit = self._capacity_limit(frame)
        if st is None:
            w, h = frame.target.width, frame.target.height
            st = self.keep(frame, {"capacity": min(max(2 * w * h, 1 << 16), limit),
                                   "node_bytes": NODE_BYTES[full_nodes(frame)]})
        if st["capacity"] > limit:  # this scene caps the pool lower than the last one did
            st["capacity"] = limit
            st.pop("nodes", None)
        if "nodes" not in st:
            self._allocate(st, frame)
        return st

    def _allocate(self, st: dict, frame: Frame) -> None:
        dev, layouts = self.draws.device, self.draws.layouts
        w, h = frame.target.width, frame.target.height
        st.setdefault("opaque_depth", frame.target.depth.create_view())
        st["heads"] = dev.create_buffer(size=4 * w * h, usage=_U.STORAGE | _U.COPY_DST)
        st["nodes"] = dev.create_buffer(size=st["node_bytes"] * st["capacity"], usage=_U.STORAGE)
        st["count"] = dev.create_buffer(size=4, usage=_U.STORAGE | _U.COPY_DST | _U.COPY_SRC)
        st["count_read"] = dev.create_buffer(size=4, usage=_U.COPY_DST | _U.MAP_READ)
        st["bind"] = layouts.bind_group(EXACT, heads=st["heads"], nodes=st["nodes"],
                                        fragment_count=st["count"],
                                        opaque_depth_exact=st["opaque_depth"])
        params = dev.create_buffer_with_data(data=np.array([w, 0, 0, 0], np.uint32).tobytes(),
                                             usage=_U.UNIFORM)
        st["resolve_bind"] = layouts.bind_group(RESOLVE, list_heads=st["heads"],
                                                list_nodes=st["nodes"], resolve=params)
        st["bytes"] = 4 * w * h + st["node_bytes"] * st["capacity"]

    def encode(self, frame: Frame, enc, part: Part = WHOLE) -> None:
        st = self._state(frame)
        full = full_nodes(frame)
        if part.first:
            _check_order(frame)
            enc.clear_buffer(st["heads"])
            enc.clear_buffer(st["count"])
        # the opaque depth, read-only: the shader also samples it (see oit_exact.wgsl)
        pass_ = enc.begin_render_pass(color_attachments=[], depth_stencil_attachment={
            "view": frame.target.depth_view, "depth_read_only": True})
        pass_.set_bind_group(2, st["bind"])
        # the shader tests "less" against the opaque depth itself, before shading: the
        # attachment's (late) test would only repeat it
        test = frame.scene.render.depth_test
        pv = PassVariant(COLLECT[full].suffix, (), ("always" if test == "less" else test, False),
                         EXACT)
        # drawn back to front, each pixel's list (newest first) comes out nearly sorted front
        # to back, which the resolve's insertion sort takes in about one comparison a node
        # (-5 % at 16 layers, -22 % at 64); the order of equal depths does not depend on it
        which = back_to_front(frame.plan, frame.models, frame.transparent)
        scissor(pass_, part)
        self.draws.draw_meshes(pass_, frame, which, pv)
        pass_.end()
        if part.last:
            self.composite(frame, enc, "fs_exact_full" if full else "fs_exact", RESOLVE,
                           st["resolve_bind"])
            enc.copy_buffer_to_buffer(st["count"], 0, st["count_read"], 0, 4)

    def needs_rerun(self, frame: Frame) -> bool:
        """Read the fragment count; grow the pool and ask for another render if it overflowed."""
        st = self._state(frame)
        st["count_read"].map_sync(wgpu.MapMode.READ)
        count = int(np.frombuffer(st["count_read"].read_mapped(), np.uint32)[0])
        st["count_read"].unmap()
        limit = self._capacity_limit(frame)
        frame.info["oit_fragments"] = count
        frame.info["oit_memory_bytes"] = st["bytes"]
        frame.info["oit_fragments_lost"] = max(count - st["capacity"], 0)
        if count <= st["capacity"] or st["capacity"] >= limit:
            return False
        st["capacity"] = min(1 << (count - 1).bit_length(), limit)
        del st["nodes"]
        self._allocate(st, frame)
        return True
