// Depth peeling, two passes a layer.  The depth pass keeps, per pixel, the nearest transparent
// fragment behind layer k − 1 (prev_depth: the last layer's depth buffer; ping-pong between two
// depth32float textures) and in front of the opaque surface; it shades nothing.  The colour
// pass draws again with depth test "equal" against that buffer, shades only the fragments of
// layer k and adds them, premultiplied, under the earlier layers (blend one-minus-dst-alpha,
// one: front-to-back "under").  Exact up to N layers; fragments at exactly the same depth are
// one layer, blended in submission order.

// Bindings (group 2: opaque_depth, prev_depth) are declared by wgpu_shade/gpu/bindings.py.

@fragment
fn fs_peel_depth(@builtin(position) pos: vec4<f32>) {
    let p = vec2<i32>(pos.xy);
    if (!nearer(pos.z, textureLoad(opaque_depth, p, 0))) {
        discard;  // behind the opaque surface (depth test "less")
    }
    if (!nearer(textureLoad(prev_depth, p, 0), pos.z)) {
        discard;  // peeled already (layer 0 samples a texture cleared to the near plane)
    }
}

fn premultiplied(c: vec4<f32>) -> vec4<f32> {
    return vec4<f32>(c.rgb * c.a, c.a);
}
