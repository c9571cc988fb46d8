"""The shadow pass (lights[i].shadow): before the frame's own passes, each shadow map layer
cleared and the opaque meshes' depth drawn into it, seen from its light (plan.shadows places the
layers, shadow_depth.wgsl draws them).  Meshes left to a transparency pass cast no shadow: a
map holds one depth a texel, so glass would shadow as stone does."""

from __future__ import annotations

from ..draws import Draws, instance_runs
from ..frame import Frame


def shadow_pass(draws: Draws, enc, frame: Frame) -> None:
    maps, shadows = frame.plan.shadows, draws.uniforms.shadows
    if maps is None:
        return
    pipe = draws.shadow_pipeline()
    casters = frame.opaque[:len(frame.opaque) - len(frame.blended)]  # (as opaque_pass)
    runs = instance_runs(frame, casters, None, draws.instancing)
    for layer in range(len(maps.layers)):
        pass_ = enc.begin_render_pass(color_attachments=[], depth_stencil_attachment={
            "view": shadows.layer_views[layer], "depth_clear_value": 1.0,
            "depth_load_op": "clear", "depth_store_op": "store"})
        pass_.set_pipeline(pipe.gpu)
        pass_.set_bind_group(0, shadows.pass_group, draws.uniforms.offset(layer))
        pass_.set_bind_group(1, draws.uniforms.draw_group, draws.uniforms.offset(0))
        pass_.set_vertex_buffer(1, draws.uniforms.records)  # the modelviews (vs_shadow)
        for i, n in runs:
            gm = frame.meshes[i]
            pass_.set_vertex_buffer(0, gm.buffers[0])
            if gm.index is not None:
                pass_.set_index_buffer(gm.index, "uint32")
                pass_.draw_indexed(gm.count, n, 0, 0, i)
            else:
                pass_.draw(gm.count, n, 0, i)
        pass_.end()
