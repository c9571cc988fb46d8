// Exact transparency, collect pass: every transparent fragment in front of the opaque depth is
// appended to its pixel's linked list (node layout: structs.wgsl).  The shader tests the opaque
// depth itself, before shading: with storage writes the depth attachment's test runs after the
// shader, so a fragment behind an opaque surface would be shaded and stored before the test
// discarded it.  A node past the pool's end is counted but not stored; the renderer grows the
// pool and renders again.  fs_<shading>_exact write half nodes, fs_<shading>_exact_full full
// ones (generated: wgpu_shade/gpu/passes/exact.py).  Nodes are handed out by alloc_node():
// oit_exact_alloc_subgroup.wgsl (one atomicAdd per subgroup, where the device has subgroups)
// or oit_exact_alloc_atomic.wgsl (one per fragment); node words are written in pairs by
// put_pair(): oit_exact_store_64.wgsl (one 64-bit store a pair, where the device has
// shader-int64) or oit_exact_store_32.wgsl (two 32-bit stores).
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
    if (k < node_capacity(words)) {
        let pixel = u32(pos.y) * frame.viewport.x + u32(pos.x);
        let at = k * words;
        let next = atomicExchange(&heads[pixel], k + 1u);
        put_pair(at, bitcast<u32>(pos.z), next);
        if (full) {
            put_pair(at + 2u, bitcast<u32>(c.r), bitcast<u32>(c.g));
            put_pair(at + 4u, bitcast<u32>(c.b), bitcast<u32>(c.a));
        } else {
            let h = min(c, vec4<f32>(F16_MAX));  // finite in fp16 (8-bit output clamps anyway)
            put_pair(at + 2u, pack2x16float(h.rg), pack2x16float(h.ba));
        }
        put_pair(at + words - 2u, first_triangle() + primitive, 0u);
    }
}
