// Fog on the eye-space depth z (OpenGL's |z_e|), blended towards frame.fog_color.
//   linear and the lecture's depth cue: s = s_b + t (s_f - s_b), t = clamp((z - z_b) / (z_f - z_b))
//   exp: s = e^(-density z)     exp2: s = e^(-(density z)^2)
//   I = s I + (1 - s) I_dc

override FOG_MODE: u32 = 0u;  // 0 none, 1 linear or depth cue, 2 exp, 3 exp2

fn fog_factor(z: f32) -> f32 {
    if (FOG_MODE == 1u) {
        let r = frame.fog_range;
        var t: f32;
        if (r.y == r.x) {
            t = select(0.0, 1.0, z <= r.y);  // z_f = z_b: a step at that depth
        } else {
            t = clamp((z - r.x) / (r.y - r.x), 0.0, 1.0);
        }
        return r.z + t * (r.w - r.z);
    }
    let dz = frame.fog_density.x * z;
    if (FOG_MODE == 2u) {
        return clamp(exp(-dz), 0.0, 1.0);
    }
    return clamp(exp(-dz * dz), 0.0, 1.0);
}

fn apply_fog(c: vec4<f32>, z: f32) -> vec4<f32> {
    if (FOG_MODE == 0u) {
        return c;
    }
    let s = fog_factor(z);
    return vec4<f32>(mix(frame.fog_color.rgb, c.rgb, s), c.a);
}
