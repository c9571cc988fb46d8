"""transparency = exact: per-pixel linked lists.  A collect pass appends every transparent
fragment in front of the opaque depth (tested in the shader, before shading, see
oit_exact.wgsl) to its pixel's list (an atomic counter hands out nodes); a full-screen resolve
sorts each list by (depth, draw, primitive) and composites exactly.  Nodes (structs.wgsl) hold
the colour in fp16 for 8-bit targets (20 bytes) and in f32 for float ones (28 bytes).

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
from ..renderer import back_to_front
from . import composite

_U = wgpu.BufferUsage
# node sizes in bytes, by "full" (f32 colour), from the layout's one statement in structs.wgsl
NODE_BYTES = {full: 4 * int(re.search(rf"const NODE_WORDS_{name}: u32 = (\d+)u;",
                                      wgsl_source("structs")).group(1))
              for full, name in ((False, "HALF"), (True, "FULL"))}


def full_nodes(frame) -> bool:
    """f32 colours in the nodes where the target keeps more than 8 bits."""
    return frame.fmt in ("rgba16float", "rgba32float")


def _capacity_limit(renderer, frame) -> int:
    node = NODE_BYTES[full_nodes(frame)]
    device_max = renderer.limits["max-storage-buffer-binding-size"] // node
    return min(frame.scene.render.oit_max_fragments, device_max)


def _state(renderer, frame) -> dict:
    key = ("exact", frame.target["key"])
    st = renderer.pass_state.get(key)
    w, h = frame.target["width"], frame.target["height"]
    limit = _capacity_limit(renderer, frame)
    if st is None:
        st = {"capacity": min(max(2 * w * h, 1 << 16), limit),
              "node_bytes": NODE_BYTES[full_nodes(frame)]}
        renderer.pass_state[key] = st
    if st["capacity"] > limit:  # this scene caps the pool lower than the last one did
        st["capacity"] = limit
        st.pop("nodes", None)
    if "nodes" not in st:
        _allocate(renderer, st, w, h, frame.target["depth"].create_view())
    return st


def _allocate(renderer, st: dict, w: int, h: int, opaque_depth) -> None:
    dev = renderer.device
    frag = wgpu.ShaderStage.FRAGMENT
    st["opaque_depth"] = opaque_depth
    st["heads"] = dev.create_buffer(size=4 * w * h, usage=_U.STORAGE | _U.COPY_DST)
    st["nodes"] = dev.create_buffer(size=st["node_bytes"] * st["capacity"], usage=_U.STORAGE)
    st["count"] = dev.create_buffer(size=4, usage=_U.STORAGE | _U.COPY_DST | _U.COPY_SRC)
    st["count_read"] = dev.create_buffer(size=4, usage=_U.COPY_DST | _U.MAP_READ)
    storage = {"visibility": frag, "buffer": {"type": "storage"}}
    layout = renderer.bind_layout("exact", [
        *({"binding": i, **storage} for i in range(3)),
        {"binding": 3, "visibility": frag, "texture": {"sample_type": "depth"}}])
    st["bind"] = dev.create_bind_group(layout=layout, entries=[
        {"binding": 0, "resource": {"buffer": st["heads"]}},
        {"binding": 1, "resource": {"buffer": st["nodes"]}},
        {"binding": 2, "resource": {"buffer": st["count"]}},
        {"binding": 3, "resource": st["opaque_depth"]}])
    ro = {"visibility": frag, "buffer": {"type": "read-only-storage"}}
    resolve = renderer.bind_layout("resolve", [
        {"binding": 2, **ro}, {"binding": 3, **ro},
        {"binding": 4, "visibility": frag, "buffer": {"type": "uniform"}}])
    params = dev.create_buffer_with_data(data=np.array([w, 0, 0, 0], np.uint32).tobytes(),
                                         usage=_U.UNIFORM)
    st["resolve_bind"] = dev.create_bind_group(layout=resolve, entries=[
        {"binding": 2, "resource": {"buffer": st["heads"]}},
        {"binding": 3, "resource": {"buffer": st["nodes"]}},
        {"binding": 4, "resource": {"buffer": params}}])
    st["bytes"] = 4 * w * h + st["node_bytes"] * st["capacity"]


def _check_order(frame) -> None:
    """The fragment order word (Draw.first_triangle + primitive) must not wrap."""
    total = sum(m.n_triangles for m in frame.meshes)
    if total > 0xFFFFFFFF:
        raise SceneError(f"meshes: {total} triangles in all; transparency 'exact' orders them "
                         f"in 32 bits (allowed up to {0xFFFFFFFF})")


def encode(renderer, frame, enc) -> None:
    st = _state(renderer, frame)
    full = full_nodes(frame)
    _check_order(frame)
    enc.clear_buffer(st["heads"])
    enc.clear_buffer(st["count"])
    # the opaque depth, read-only: the shader also samples it (see oit_exact.wgsl)
    pass_ = enc.begin_render_pass(color_attachments=[], depth_stencil_attachment={
        "view": frame.target["depth_view"], "depth_read_only": True})
    pass_.set_bind_group(2, st["bind"])
    # the shader tests "less" against the opaque depth itself, before shading: the
    # attachment's (late) test would only repeat it
    test = frame.scene.render.depth_test
    depth = ("always" if test == "less" else test, False)
    entry = f"fs_{frame.scene.render.shading}_exact" + ("_full" if full else "")
    # drawn back to front, each pixel's list (newest first) comes out nearly sorted front to
    # back, which the resolve's insertion sort takes in about one comparison a node (-5 % at
    # 16 layers, -22 % at 64); the order of equal depths does not depend on it
    which = back_to_front(frame.plan, frame.models, frame.transparent)
    renderer.draw_meshes(pass_, frame, which, lambda _, gm: renderer.mesh_pipeline(
        frame, gm, "exact", (), depth, "exact", entry))
    pass_.end()
    composite(renderer, frame, enc, "fs_exact_full" if full else "fs_exact", "resolve",
              st["resolve_bind"])
    enc.copy_buffer_to_buffer(st["count"], 0, st["count_read"], 0, 4)


def needs_rerun(renderer, frame) -> bool:
    """Read the fragment count; grow the pool and ask for another render if it overflowed."""
    st = _state(renderer, frame)
    st["count_read"].map_sync(wgpu.MapMode.READ)
    count = int(np.frombuffer(st["count_read"].read_mapped(), np.uint32)[0])
    st["count_read"].unmap()
    limit = _capacity_limit(renderer, frame)
    frame.info["oit_fragments"] = count
    frame.info["oit_memory_bytes"] = st["bytes"]
    frame.info["oit_fragments_lost"] = max(count - st["capacity"], 0)
    if count <= st["capacity"] or st["capacity"] >= limit:
        return False
    st["capacity"] = min(1 << (count - 1).bit_length(), limit)
    del st["nodes"]
    _allocate(renderer, st, frame.target["width"], frame.target["height"],
              st["opaque_depth"])
    return True
