// Exact transparency, collect pass: every transparent fragment in front of the opaque depth is
// appended to its pixel's linked list.  The shader tests the opaque depth itself: with storage
// writes the depth attachment's test runs after the shader, so a fragment behind an opaque
// surface would be stored before the test discarded it.  A node past the
// pool's end is counted but not stored; the renderer grows the pool and renders again.
// (Needs `enable primitive_index;`, which the renderer puts first when the device has it.)

@group(2) @binding(0) var<storage, read_write> heads: array<atomic<u32>>;
@group(2) @binding(1) var<storage, read_write> nodes: array<Node>;
@group(2) @binding(2) var<storage, read_write> fragment_count: atomic<u32>;
@group(2) @binding(3) var opaque_depth_exact: texture_depth_2d;

fn collect(c: vec4<f32>, pos: vec4<f32>, primitive: u32) {
    if (!nearer(pos.z, textureLoad(opaque_depth_exact, vec2<i32>(pos.xy), 0))) {
        return;  // behind the opaque surface (depth test "less")
    }
    let k = atomicAdd(&fragment_count, 1u);
    if (k < arrayLength(&nodes)) {
        let pixel = u32(pos.y) * frame.viewport.x + u32(pos.x);
        let next = atomicExchange(&heads[pixel], k + 1u);
        nodes[k] = Node(c, pos.z, draw.index, primitive, next);
    }
}

@fragment
fn fs_flat_exact(f: FlatOut, @builtin(front_facing) is_front: bool,
                 @builtin(primitive_index) prim: u32) {
    collect(shade_flat(f, is_front), f.clip, prim);
}

@fragment
fn fs_gouraud_exact(f: SmoothOut, @builtin(front_facing) is_front: bool,
                    @builtin(primitive_index) prim: u32) {
    collect(shade_gouraud(f, is_front), f.clip, prim);
}

@fragment
fn fs_phong_exact(f: PhongOut, @builtin(front_facing) is_front: bool,
                  @builtin(primitive_index) prim: u32) {
    collect(shade_phong(f, is_front), f.clip, prim);
}
