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

// The arithmetic runs in `real`, the scene's render.precision: the renderer puts a prelude
// before this file (wgsl/precision_f16.wgsl, _f32 or _f64) that defines `real`, REAL_TINY (a
// positive number the type still holds) and real_pow (SPIR-V has no f64 pow: f32 there).
// Inputs arrive in f32 (varyings, uniforms) and the colour leaves in f32.

// Tolerances, mirrored by the reference renderer: a light closer to the point than 1e-6 of the
// point's eye distance is on the surface (direction undefined: N·L = 0), and the specular term
// needs N·L > 1e-5, not just > 0 (below that f32 cannot tell N·L's sign: a light in the plane
// of a surface would sparkle).
const ON_SURFACE = 1e-6;
const SPECULAR_GATE = 1e-5;

// Normalise without NaN: zero (or underflowing) vectors give zero.  Eye space is camera-
// relative, so lengths where dot() would overflow do not occur (f16: keep the scene within
// about 200 units of the camera; see the precision notes in the README).
fn safe_normalize(v: vec3<real>) -> vec3<real> {
    let l2 = dot(v, v);
    return select(vec3<real>(0.0), v * inverseSqrt(l2), l2 > REAL_TINY);
}

// x^e for x >= 0 with 0^0 = 1 (OpenGL's convention for shininess and spot exponent 0);
// branch-free, see the specular term.
fn power(x: real, e: real) -> real {
    let p = real_pow(max(x, REAL_TINY), e);
    return select(select(real(0.0), p, x > real(0.0)), real(1.0), e == real(0.0));
}

fn attenuation(light: Light, d: real) -> real {
    let form = light.attenuation_form;
    if ((ATTENUATION_FORMS & (1u << ATT_INVERSE_SQUARE)) != 0u) {
        if (form == ATT_INVERSE_SQUARE) {
            return real(1.0) / max(d * d, REAL_TINY);
        }
    }
    let k = vec3<real>(light.attenuation);
    let a = real(1.0) / max(k.x + (k.y + k.z * d) * d, REAL_TINY);
    if ((ATTENUATION_FORMS & (1u << ATT_CLAMPED)) != 0u) {
        if (form == ATT_CLAMPED) {
            return min(a, real(1.0));
        }
    }
    return a;
}

// Colour (rgb) and alpha of surface point p (eye space) with normal n (any length) under all
// lights, for material m; vcolor is the vertex colour (used when VERTEX_COLORS).
fn light_surface(p_in: vec3<f32>, n_in: vec3<f32>, m: Material, vcolor: vec4<f32>) -> vec4<f32> {
    return light_parts(p_in, n_in, m, vcolor).color;
}

// The lit colour and, for textured meshes (TEXTURED, from the texture prelude), the part of it
// a diffuse texture scales: ka*Ia_global + sum_i att_i*spot_i*(ka*Ia_i + kd*Id_i*(N.L)), the
// terms proportional to the surface colour (ka, kd); emission and specular are not in it (as
// GL_MODULATE with GL_SEPARATE_SPECULAR_COLOR leaves the specular out).  Untextured shaders do
// not compute it: their colour is the same arithmetic as before textures existed.
struct Lit {
    color: vec4<f32>,
    modulated: vec3<f32>,
}

fn light_parts(p_in: vec3<f32>, n_in: vec3<f32>, m: Material, vcolor: vec4<f32>) -> Lit {
    var ka = vec3<real>(m.ambient.rgb);
    var kd = vec3<real>(m.diffuse.rgb);
    var alpha = m.alpha;
    if (VERTEX_COLORS) {
        ka = vec3<real>(vcolor.rgb);
        kd = vec3<real>(vcolor.rgb);
        alpha = vcolor.a;
    }
    let p = vec3<real>(p_in);
    let n = safe_normalize(vec3<real>(n_in));
    var v = vec3<real>(0.0, 0.0, 1.0);
    if (LOCAL_VIEWER) {
        v = safe_normalize(-p);
    }
    let ks = vec3<real>(m.specular.rgb);
    let shininess = real(m.shininess);
    var c = vec3<real>(m.emission.rgb) + ka * vec3<real>(frame.global_ambient.rgb);
    var modulated = vec3<real>(0.0);
    if (TEXTURED) {
        modulated = ka * vec3<real>(frame.global_ambient.rgb);
    }
    let on_surface = real(ON_SURFACE) * length(p);  // lights nearer than this have no direction
    for (var i = 0u; i < N_LIGHTS; i++) {
        let light = lights[i];
        var l = vec3<real>(light.position.xyz);
        var scale = real(1.0);
        var positional = HAS_POSITIONAL;
        if (HAS_POSITIONAL && HAS_DIRECTIONAL) {
            positional = (light.flags & LIGHT_POSITIONAL) != 0u;
        }
        if (positional) {
            let to_light = vec3<real>(light.position.xyz) - p;
            let d = length(to_light);
            l = select(vec3<real>(0.0), to_light / d, d > on_surface);
            scale = attenuation(light, d);
        }
        if (HAS_SPOT) {
            if ((light.flags & LIGHT_SPOT) != 0u) {
                let cos_a = dot(-l, vec3<real>(light.spot_direction));
                if (cos_a < real(light.spot_cos_cutoff)) {
                    scale = real(0.0);
                } else {
                    scale *= power(cos_a, real(light.spot_exponent));
                }
            }
        }
        let n_dot_l = dot(n, l);
        var term = ka * vec3<real>(light.ambient.rgb)
                 + max(n_dot_l, real(0.0)) * kd * vec3<real>(light.diffuse.rgb);
        // branch-free: data-dependent branches around pow() here segfault lavapipe's (Mesa 22.3)
        // vertex-shader compiler, so the N.L > 0 rule is a factor, not an if
        if (USE_SPECULAR) {
            var s: real;
            if (SPECULAR_BLINN) {
                s = max(dot(n, safe_normalize(l + v)), real(0.0));
            } else {
                s = max(dot(real(2.0) * n_dot_l * n - l, v), real(0.0));
            }
            let f = select(real(0.0), real(1.0), n_dot_l > real(SPECULAR_GATE));
            term += f * power(s, shininess) * ks * vec3<real>(light.specular.rgb);
        }
        c += scale * term;
        if (TEXTURED) {
            modulated += scale * (ka * vec3<real>(light.ambient.rgb)
                                  + max(n_dot_l, real(0.0)) * kd * vec3<real>(light.diffuse.rgb));
        }
    }
    if (CLAMP_COLOR) {
        c = clamp(c, vec3<real>(0.0), vec3<real>(1.0));
    }
    return Lit(vec4<f32>(vec3<f32>(c), alpha), vec3<f32>(modulated));
}
