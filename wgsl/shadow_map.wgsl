// Shadow maps (lights[i].shadow; wgpu_shade/plan/shadows.py places them, the shadow pass of
// wgpu_shade/gpu/passes/shadow.py draws them): how much of light i reaches eye-space point p
// with normal n, in [0, 1].  shadow_lights[i] says which layers of shadow_maps are light i's;
// shadow_layers[k] takes eye space to layer k's clip space.  A cube (6 layers) is looked up in
// the face whose clip w (distance along its axis) is largest: the face the point lies in.
// The point is moved normal_offset map texels along its normal first (against acne), then
// compared over a pcf x pcf neighbourhood of texels, each a bilinear 2 x 2 comparison
// (percentage-closer filtering).  Outside a map, or past its far plane: lit.

fn shadow_layer(sl: ShadowLight, p: vec4<f32>) -> u32 {
    var best = sl.layer;
    var w = -3.4e38;
    for (var k = 0u; k < sl.faces; k++) {
        let m = shadow_layers[sl.layer + k];
        let wk = dot(vec4<f32>(m[0].w, m[1].w, m[2].w, m[3].w), p);
        best = select(best, sl.layer + k, wk > w);
        w = max(w, wk);
    }
    return best;
}

fn shadow_visibility(i: u32, p_in: vec3<f32>, n_in: vec3<real>) -> real {
    let sl = shadow_lights[i];
    if (sl.faces == 0u) {
        return real(1.0);
    }
    let p = vec4<f32>(p_in, 1.0);
    let layer = shadow_layer(sl, p);
    let m = shadow_layers[layer];
    let w = (m * p).w;
    let moved = vec3<f32>(n_in) * (sl.normal_offset * sl.texel * abs(w));
    let q = m * vec4<f32>(p.xyz + moved, 1.0);
    let ndc = q.xyz / q.w;
    let uv = vec2<f32>(ndc.x * 0.5 + 0.5, 0.5 - ndc.y * 0.5);
    // (a cube's faces cover every direction: the face picked holds the point, and rounding
    // that puts it a hair outside must not light a seam, so only single maps test the edges;
    // taps past a face's edge read its border texels)
    let in_map = sl.faces > 1u || (all(uv >= vec2<f32>(0.0)) && all(uv <= vec2<f32>(1.0)));
    let inside = q.w > 0.0 && in_map && ndc.z <= 1.0;
    let k = i32(sl.pcf / 2u);
    let step = 1.0 / f32(textureDimensions(shadow_maps).x);
    var sum = 0.0;
    for (var dy = -k; dy <= k; dy++) {
        for (var dx = -k; dx <= k; dx++) {
            let at = uv + vec2<f32>(f32(dx), f32(dy)) * step;
            sum += textureSampleCompareLevel(shadow_maps, shadow_sampler, at, i32(layer), ndc.z);
        }
    }
    let n = f32(2 * k + 1);
    return real(select(1.0, sum / (n * n), inside));
}
