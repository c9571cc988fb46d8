// The lighting equation: OpenGL 2.1 section 2.14.1, which is the lecture's Phong model
//   I = e + ka*Ia_global + sum_i att_i * spot_i * (ka*Ia_i + kd*Id_i*(N.L) + f_i*ks*Is_i*spec_i)
// with spec_i = (N.H)^n (Blinn-Phong) or (R.V)^n (Phong) and f_i = 0 when N.L <= 0.
// Evaluated per face (flat), per vertex (Gouraud) or per fragment (Phong); never anything else.

override N_LIGHTS: u32 = 0u;
override HAS_POSITIONAL: bool = true;   // any light with w != 0
override HAS_DIRECTIONAL: bool = true;  // any light with w = 0 (both: a test per light)
override HAS_SPOT: bool = true;         // any light with spot_cutoff != 180
override ATTENUATION_FORMS: u32 = 7u;   // bit ATT_* set for each form a light uses
override USE_SPECULAR: bool = true;     // false when no material and light has a specular colour
override SPECULAR_BLINN: bool = true;   // (N.H)^n; false: (R.V)^n
override LOCAL_VIEWER: bool = false;    // V towards the eye; false: V = (0, 0, 1)
override CLAMP_COLOR: bool = false;     // clamp lit colours to [0, 1] as fixed-function GL does
override VERTEX_COLORS: bool = false;   // per-vertex colours replace ambient and diffuse

// f32 tolerances, mirrored by the reference renderer: a light closer to the point than 1e-6 of
// the point's eye distance is on the surface (direction undefined: N·L = 0), and the specular
// term needs N·L > 1e-5, not just > 0 (below that f32 cannot tell N·L's sign: a light in the
// plane of a surface would sparkle).
const ON_SURFACE: f32 = 1e-6;
const SPECULAR_GATE: f32 = 1e-5;

// Normalise without NaN: zero (or shorter than 1e-18) vectors give zero.  Eye space is
// camera-relative, so lengths past 1e19, where dot() would overflow, do not occur.
fn safe_normalize(v: vec3<f32>) -> vec3<f32> {
    let l2 = dot(v, v);
    return select(vec3<f32>(0.0), v * inverseSqrt(l2), l2 > 1e-36);
}

// x^e for x >= 0 with 0^0 = 1 (branch-free, see the specular term) (OpenGL's convention for shininess and spot exponent 0).
fn power(x: f32, e: f32) -> f32 {
    return select(select(0.0, pow(max(x, 1e-38), e), x > 0.0), 1.0, e == 0.0);
}

fn attenuation(light: Light, d: f32) -> f32 {
    let form = light.attenuation_form;
    if ((ATTENUATION_FORMS & (1u << ATT_INVERSE_SQUARE)) != 0u) {
        if (form == ATT_INVERSE_SQUARE) {
            return 1.0 / max(d * d, 1e-30);
        }
    }
    let k = light.attenuation;
    let a = 1.0 / max(k.x + (k.y + k.z * d) * d, 1e-30);
    if ((ATTENUATION_FORMS & (1u << ATT_CLAMPED)) != 0u) {
        if (form == ATT_CLAMPED) {
            return min(a, 1.0);
        }
    }
    return a;
}

// Colour (rgb) and alpha of surface point p (eye space) with normal n (any length) under all
// lights, for material m; vcolor is the vertex colour (used when VERTEX_COLORS).
fn light_surface(p: vec3<f32>, n_in: vec3<f32>, m: Material, vcolor: vec4<f32>) -> vec4<f32> {
    var ka = m.ambient.rgb;
    var kd = m.diffuse.rgb;
    var alpha = m.alpha;
    if (VERTEX_COLORS) {
        ka = vcolor.rgb;
        kd = vcolor.rgb;
        alpha = vcolor.a;
    }
    let n = safe_normalize(n_in);
    var v = vec3<f32>(0.0, 0.0, 1.0);
    if (LOCAL_VIEWER) {
        v = safe_normalize(-p);
    }
    var c = m.emission.rgb + ka * frame.global_ambient.rgb;
    for (var i = 0u; i < N_LIGHTS; i++) {
        let light = lights[i];
        var l = light.position.xyz;
        var scale = 1.0;
        var positional = HAS_POSITIONAL;
        if (HAS_POSITIONAL && HAS_DIRECTIONAL) {
            positional = (light.flags & LIGHT_POSITIONAL) != 0u;
        }
        if (positional) {
            let to_light = light.position.xyz - p;
            let d = length(to_light);
            l = select(vec3<f32>(0.0), to_light / d, d > ON_SURFACE * length(p));
            scale = attenuation(light, d);
        }
        if (HAS_SPOT) {
            if ((light.flags & LIGHT_SPOT) != 0u) {
                let cos_a = dot(-l, light.spot_direction);
                if (cos_a < light.spot_cos_cutoff) {
                    scale = 0.0;
                } else {
                    scale *= power(cos_a, light.spot_exponent);
                }
            }
        }
        let n_dot_l = dot(n, l);
        var term = ka * light.ambient.rgb + max(n_dot_l, 0.0) * kd * light.diffuse.rgb;
        // branch-free: data-dependent branches around pow() here segfault lavapipe's (Mesa 22.3)
        // vertex-shader compiler, so the N.L > 0 rule is a factor, not an if
        if (USE_SPECULAR) {
            var s: f32;
            if (SPECULAR_BLINN) {
                s = max(dot(n, safe_normalize(l + v)), 0.0);
            } else {
                s = max(dot(2.0 * n_dot_l * n - l, v), 0.0);
            }
            let f = select(0.0, 1.0, n_dot_l > SPECULAR_GATE);  // none from behind the surface
            term += f * power(s, m.shininess) * m.specular.rgb * light.specular.rgb;
        }
        c += scale * term;
    }
    if (CLAMP_COLOR) {
        c = clamp(c, vec3<f32>(0.0), vec3<f32>(1.0));
    }
    return vec4<f32>(c, alpha);
}
