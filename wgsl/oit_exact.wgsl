// Exact transparency, collect pass: every transparent fragment in front of the opaque depth is
// appended to its pixel's linked list (node layout: structs.wgsl).  The shader tests the opaque
// depth itself, before shading: with storage writes the depth attachment's test runs after the
// shader, so a fragment behind an opaque surface would be shaded and stored before the test
// discarded it.  A node past the pool's end is counted but not stored; the renderer grows the
// pool and renders again.  fs_<shading>_exact write half nodes, fs_<shading>_exact_full full
// ones (generated: wgpu_shade/gpu/passes/exact.py).  Nodes are handed out by alloc_node():
// oit_exact_alloc_subgroup.wgsl (one atomicAdd per subgroup, where the device has subgroups)
// or oit_exact_alloc_atomic.wgsl (one per fragment).
// (Needs `enable primitive_index;`, which the renderer puts first when the device has it.)

// Bindings (group 2: heads, nodes, fragment_count, opaque_depth_exact) are declared by
// wgpu_shade/gpu/bindings.py.

const F16_MAX: f32 = 65504.0;

fn in_front(pos: vec4<f32>) -> bool {
    return nearer(pos.z, textureLoad(opaque_depth_exact, vec2<i32>(pos.xy), 0));
}

fn collect(c: vec4<f32>, pos: vec4<f32>, primitive: u32, full: bool) {
    let k = alloc_node();
    let words = node_words(full);
    if (k < arrayLength(&nodes) / words) {
        let pixel = u32(pos.y) * frame.viewport.x + u32(pos.x);
        let at = k * words;
        nodes[at] = bitcast<u32>(pos.z);
        nodes[at + 1u] = draw.first_triangle + primitive;
        nodes[at + 2u] = atomicExchange(&heads[pixel], k + 1u);
        if (full) {
            nodes[at + NODE_COLOR] = bitcast<u32>(c.r);
            nodes[at + NODE_COLOR + 1u] = bitcast<u32>(c.g);
            nodes[at + NODE_COLOR + 2u] = bitcast<u32>(c.b);
            nodes[at + NODE_COLOR + 3u] = bitcast<u32>(c.a);
        } else {
            let h = min(c, vec4<f32>(F16_MAX));  // finite in fp16 (8-bit output clamps anyway)
            nodes[at + NODE_COLOR] = pack2x16float(h.rg);
            nodes[at + NODE_COLOR + 1u] = pack2x16float(h.ba);
        }
    }
}
