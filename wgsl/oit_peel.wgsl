// Depth peeling: pass k keeps, per pixel, the nearest transparent fragment behind layer k − 1
// (its depth buffer, sampled as prev_depth; ping-pong between two depth32float textures) and in
// front of the opaque surface, premultiplied, in a layer texture; composite.wgsl's
// fs_premultiplied then adds the layer under the earlier ones (blend one-minus-dst-alpha, one:
// front-to-back "under").  Exact up to N layers; fragments at exactly the same depth peel as one.

@group(2) @binding(0) var opaque_depth: texture_depth_2d;
@group(2) @binding(1) var prev_depth: texture_depth_2d;

fn peel(c: vec4<f32>, pos: vec4<f32>) -> vec4<f32> {
    let p = vec2<i32>(pos.xy);
    if (!nearer(pos.z, textureLoad(opaque_depth, p, 0))) {
        discard;  // behind the opaque surface (depth test "less")
    }
    if (!nearer(textureLoad(prev_depth, p, 0), pos.z)) {
        discard;  // peeled already (layer 0 samples a texture cleared to the near plane)
    }
    return vec4<f32>(c.rgb * c.a, c.a);
}

@fragment
fn fs_flat_peel(f: FlatOut, @builtin(front_facing) is_front: bool) -> @location(0) vec4<f32> {
    return peel(shade_flat(f, is_front), f.clip);
}

@fragment
fn fs_gouraud_peel(f: SmoothOut, @builtin(front_facing) is_front: bool) -> @location(0) vec4<f32> {
    return peel(shade_gouraud(f, is_front), f.clip);
}

@fragment
fn fs_phong_peel(f: PhongOut, @builtin(front_facing) is_front: bool) -> @location(0) vec4<f32> {
    return peel(shade_phong(f, is_front), f.clip);
}
