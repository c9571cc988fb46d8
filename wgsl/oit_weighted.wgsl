// Weighted blended order-independent transparency (McGuire & Bavoil 2013).  Each fragment adds
// w·(α·I, α) to an accumulation target (blend one, one) and multiplies a revealage target by
// (1 − α) (blend zero, one-minus-src); composite.wgsl divides and blends the average over the
// opaque image.  The weight w(z, α) = α·f(z) is the paper's eq. 7–10 on the eye depth z rescaled
// to the range the constants were tuned for ([0.1, 500]), or f = 1 ("alpha").  With fp16 targets
// w is scaled by frame.oit_weight.z (2^-6): the average accum.rgb / accum.a does not change, and
// 64 layers of the largest weight (3e3) still sum below fp16's 65504.

override OIT_WEIGHT: u32 = 1u;  // 0 alpha, 1 eq7, 2 eq8, 3 eq9, 4 eq10

struct WeightedOut {
    @location(0) accum: vec4<f32>,
    @location(1) reveal: f32,
}

fn oit_weight(alpha: f32, eye_depth: f32, window_depth: f32) -> f32 {
    let z = frame.oit_weight.x * eye_depth + frame.oit_weight.y;
    let far2 = (z / 200.0) * (z / 200.0);  // integer powers as products: no pow()
    var f = 1.0;
    if (OIT_WEIGHT == 1u) {
        let near = z / 5.0;
        f = clamp(10.0 / (1e-5 + near * near + far2 * far2 * far2), 1e-2, 3e3);
    } else if (OIT_WEIGHT == 2u) {
        let near = z / 10.0;
        f = clamp(10.0 / (1e-5 + near * near * near + far2 * far2 * far2), 1e-2, 3e3);
    } else if (OIT_WEIGHT == 3u) {
        f = clamp(0.03 / (1e-5 + far2 * far2), 1e-2, 3e3);
    } else if (OIT_WEIGHT == 4u) {
        let d = select(1.0 - window_depth, window_depth, REVERSED_Z);  // 1 − OpenGL depth
        f = max(1e-2, 3e3 * d * d * d);
    }
    return alpha * f * frame.oit_weight.z;
}

fn weighted(c: vec4<f32>, eye_depth: f32, window_depth: f32) -> WeightedOut {
    let w = oit_weight(c.a, eye_depth, window_depth);
    return WeightedOut(vec4<f32>(c.rgb * c.a, c.a) * w, c.a);
}
