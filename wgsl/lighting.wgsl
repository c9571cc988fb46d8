// The lighting equation: OpenGL 2.1 section 2.14.1, which is the lecture's Phong model
//   I = e + ka*Ia_global + sum_i att_i * spot_i * (ka*Ia_i + kd*Id_i*(N.L) + f_i*ks*Is_i*spec_i)
// with spec_i = (N.H)^n (Blinn-Phong) or (R.V)^n (Phong) and f_i = 0 when N.L <= 0.
// Evaluated per face (flat), per vertex (Gouraud) or per fragment (Phong); never anything else.
//
// Split as three.js splits it (getPointLightInfo, then RE_Direct_BlinnPhong):
//   the incident light     incident_light(): where the light comes from (L) and how much of it
//                          arrives (scale = attenuation x spot x intensity diagram); one function
//                          per light type or modifier (directional_light, point_light,
//                          attenuation and its forms, gl_cone, smooth_cone, distribution)
//   the reflection model   reflect_light(): the surface's diffuse factor max(N.L, 0) and
//                          specular factor f (N.H)^n or f (R.V)^n, kept apart
//   the sum                light_rgb() / light_spectral(): colours x factors over the lights;
//                          the diffuse part (ka*Ia_i + (N.L) kd*Id_i) is what a texture scales,
//                          computed once and reused for Lit.modulated
// Keep the floating-point operations in the order written: re-associating or fusing them
// changes the renders in their last bits.

override N_LIGHTS: u32 = 0u;
override HAS_POSITIONAL: bool = true;   // any light with w != 0
override HAS_DIRECTIONAL: bool = true;  // any light with w = 0 (both: a test per light)
override HAS_SPOT: bool = true;         // any light with spot_cutoff != 180 or a smooth cone
override HAS_SMOOTH_CONE: bool = true;  // any light with KHR_lights_punctual's smooth cone
override ATTENUATION_FORMS: u32 = ATT_ALL_FORMS;  // bit ATT_* set for each form a light uses
override USE_SPECULAR: bool = true;     // false when no material and light has a specular colour
override SPECULAR_BLINN: bool = true;   // (N.H)^n; false: (R.V)^n
override LOCAL_VIEWER: bool = false;    // V towards the eye; false: V = (0, 0, 1)
override CLAMP_COLOR: bool = false;     // clamp lit colours to [0, 1] as fixed-function GL does
override VERTEX_COLORS: bool = false;   // per-vertex colours replace ambient and diffuse
override SPECTRAL_BINS: u32 = 0u;       // render.color = spectral:N: N wavelength bins; 0: rgb
override HAS_DISTRIBUTION: bool = false; // any light with an intensity diagram
override HAS_SHADOWS: bool = false;     // any light with a shadow map (shadow_map.wgsl)
// Uniform reads the scene makes needless are left out: on lavapipe each read a light costs a
// fragment about as much as an add and a multiply.  The arithmetic stays as it is, so the image
// is the same bit for bit.  (Leaving a zero light ambient term out altogether is not: the
// compiler then contracts the sum differently, 1 ulp apart; so the term stays, read once for
// all lights when they share it, see SHARED_LIGHT.)
override HAS_EMISSION: bool = true;         // any material with an emission (rgb != 0): 0 + x = x
// Light fields every light of the scene has alike (bits SHARED_*): read from lights[0], one
// read for all lights (the compiler merges reads of one address), the same numbers.  These
// depend on values, not only on what kinds of light there are: a scene whose lights stop sharing
// a field compiles one more pipeline (then cached).  A light's specular colour is not read from
// its diffuse one where the two are equal (3 reads less): colour edits of a one-light scene
// would then compile a pipeline.
override SHARED_LIGHT: u32 = 0u;
const SHARED_AMBIENT: u32 = 1u;
const SHARED_DIFFUSE: u32 = 2u;
const SHARED_SPECULAR: u32 = 4u;
const SHARED_ATTENUATION: u32 = 8u;  // attenuation and attenuation_form

// ---- the spectral tables -------------------------------------------------------------------

// `tables` (declared in wgpu_shade/gpu/bindings.py; wgpu_shade/plan/plan.py's pack_tables packs
// it from wgpu_shade/assets/spectra.py's spectra), f32, in this order: the per-bin weights to
// linear sRGB (3 a bin), the global ambient spectrum, the vertex-colour basis (the sRGB
// primaries' reflectances), each light's ambient, diffuse and specular spectra, then
// (HAS_DISTRIBUTION) each light's intensity diagram, then each material's ambient, diffuse,
// specular and emission spectra.  N = 0 leaves only the diagrams.
fn light_spectra_base() -> u32 {
    return 7u * SPECTRAL_BINS;  // after the weights, the global ambient and the colour basis
}

// Bin b of a material's ambient (term 0) or diffuse (term 1) reflectance, at row mb of
// `tables`; with VERTEX_COLORS the vertex colour's spectrum instead, r·R + g·G + b·B over the
// primaries' reflectances (the basis at 4N, colorimetry.vertex_color_basis).
fn surface_bin(mb: u32, term: u32, b: u32, vcolor: vec4<f32>) -> real {
    let nb = SPECTRAL_BINS;
    if (VERTEX_COLORS) {
        let k = 4u * nb + b;
        return real(dot(vcolor.rgb, vec3<f32>(tables[k], tables[k + nb], tables[k + 2u * nb])));
    }
    return real(tables[mb + term * nb + b]);
}

fn distribution_base() -> u32 {
    return light_spectra_base() + 3u * SPECTRAL_BINS * N_LIGHTS;
}

fn material_spectra_base() -> u32 {
    return distribution_base() + select(0u, DISTRIBUTION_SAMPLES * N_LIGHTS, HAS_DISTRIBUTION);
}

fn bin_weight(b: u32) -> vec3<real> {
    return vec3<real>(real(tables[3u * b]), real(tables[3u * b + 1u]), real(tables[3u * b + 2u]));
}

fn shares(field: u32) -> bool {
    return (SHARED_LIGHT & field) != 0u;
}

// lights[i], the fields all lights share read from lights[0]
fn light_at(i: u32) -> Light {
    var light = lights[i];
    if (shares(SHARED_AMBIENT)) {
        light.ambient = lights[0].ambient;
    }
    if (shares(SHARED_DIFFUSE)) {
        light.diffuse = lights[0].diffuse;
    }
    if (shares(SHARED_SPECULAR)) {
        light.specular = lights[0].specular;
    }
    if (shares(SHARED_ATTENUATION)) {
        light.attenuation = lights[0].attenuation;
        light.attenuation_form = lights[0].attenuation_form;
    }
    return baked_light(i, light);  // values.wgsl: as read, or the specialised module's constants
}

// ---- arithmetic ----------------------------------------------------------------------------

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
// branch-free, see reflect_light.
fn power(x: real, e: real) -> real {
    let p = real_pow(max(x, REAL_TINY), e);
    return select(select(real(0.0), p, x > real(0.0)), real(1.0), e == real(0.0));
}

// ---- the incident light --------------------------------------------------------------------

// What arrives at the surface point from one light: the unit direction towards it (zero when
// the light is on the surface) and the wavelength-independent factor att x spot x diagram.
struct Incident {
    direction: vec3<real>,
    scale: real,
}

// The distance laws, Light.attenuation_form; the ATT_* constants are generated from
// wgpu_shade.scene.ATTENUATION_FORMS (plan/structs.py), each form's test compiled only where
// a light of the scene uses it (bit ATT_* of ATTENUATION_FORMS).
fn uses_form(form: u32) -> bool {
    return (ATTENUATION_FORMS & (1u << form)) != 0u;
}

fn att_inverse_square(d: real) -> real {  // 1 / d^2
    return real(1.0) / max(d * d, REAL_TINY);
}

// KHR_lights_punctual's: clamp(1 - (d / range)^4, 0, 1) / d^2
fn att_range_window(d: real, range: real) -> real {
    let q = d / range;
    let w = clamp(real(1.0) - (q * q) * (q * q), real(0.0), real(1.0));
    return w / max(d * d, REAL_TINY);
}

fn att_gl(k: vec3<real>, d: real) -> real {  // 1 / (c1 + c2 d + c3 d^2), k = (c1, c2, c3)
    return real(1.0) / max(k.x + (k.y + k.z * d) * d, REAL_TINY);
}

// Light.attenuation_form is form (or, when the scene's lights use that form only, need not be
// read: a uniform read less per light and fragment).
fn is_form(light: Light, form: u32) -> bool {
    if (ATTENUATION_FORMS == (1u << form)) {
        return true;
    }
    return light.attenuation_form == form;
}

// Each form the scene uses is computed and the light's own selected: a branch on a uniform
// value would make lavapipe compile and keep a shader variant every draw (see incident_light).
fn attenuation(light: Light, d: real) -> real {
    let k = vec3<real>(light.attenuation);
    let gl = att_gl(k, d);  // ATT_GL
    var a = gl;
    if (uses_form(ATT_CLAMPED)) {  // the lecture's min(1 / (c1 + c2 d + c3 d^2), 1)
        a = select(a, min(gl, real(1.0)), is_form(light, ATT_CLAMPED));
    }
    if (uses_form(ATT_RANGE_WINDOW)) {  // k.x is the range
        a = select(a, att_range_window(d, k.x), is_form(light, ATT_RANGE_WINDOW));
    }
    if (uses_form(ATT_INVERSE_SQUARE)) {
        a = select(a, att_inverse_square(d), is_form(light, ATT_INVERSE_SQUARE));
    }
    return a;
}

// A light at infinity (w = 0): position.xyz is the unit direction towards it; no attenuation.
fn directional_light(light: Light) -> Incident {
    return Incident(vec3<real>(light.position.xyz), real(1.0));
}

// A light at a point: the direction towards it and its distance law.
fn point_light(light: Light, p: vec3<real>, on_surface: real) -> Incident {
    let to_light = vec3<real>(light.position.xyz) - p;
    let d = length(to_light);
    let l = select(vec3<real>(0.0), to_light / d, d > on_surface);
    return Incident(l, attenuation(light, d));
}

// OpenGL's spot cone on `scale`: (-L·L')^p inside the cutoff, 0 outside (cos_a = -L·L').
// (a select, not a branch: for a directional spot light cos_a is uniform, see incident_light)
fn gl_cone(light: Light, cos_a: real, scale: real) -> real {
    return select(scale * power(cos_a, real(light.spot_exponent)), real(0.0),
                  cos_a < real(light.spot_cos_cutoff));
}

// KHR_lights_punctual's smooth cone on `scale`: t² with t = clamp(cos_a·cone_scale + cone_offset,
// 0, 1).
fn smooth_cone(light: Light, cos_a: real, scale: real) -> real {
    let t = clamp(cos_a * real(light.cone_scale) + real(light.cone_offset),
                  real(0.0), real(1.0));
    return scale * (t * t);
}

// Light i's intensity diagram at cos_a (the cosine of the angle from its axis), linear in the
// angle; acos in f32 (SPIR-V has no f64 acos)
fn distribution(i: u32, cos_a: real) -> real {
    let x = degrees(acos(clamp(f32(cos_a), -1.0, 1.0))) * f32(DISTRIBUTION_SAMPLES - 1u) / 180.0;
    let j = min(u32(floor(x)), DISTRIBUTION_SAMPLES - 2u);
    let base = distribution_base() + i * DISTRIBUTION_SAMPLES + j;
    return real(mix(tables[base], tables[base + 1u], x - f32(j)));
}

// Light i at point p: its type (directional or point) gives L and the attenuation; a spot cone
// (either kind) and an intensity diagram then scale it.  The HAS_* switches leave out the kinds
// of light the scene has none of.  Which kind a light is (Light.flags) is data, never a branch:
// every kind the scene has is computed and the light's own selected.  lavapipe (Mesa 22.3)
// inlines uniform values that a branch tests, compiling a new shader variant at every draw and
// keeping it: 0.6-3.4 MB a frame on the gallery's mixed-light scenes (tests/gpu/test_memory.py).
fn incident_light(i: u32, p: vec3<real>, on_surface: real) -> Incident {
    let light = light_at(i);
    var inc = directional_light(light);
    if (HAS_POSITIONAL) {
        let point = point_light(light, p, on_surface);
        var positional = true;
        if (HAS_DIRECTIONAL) {
            positional = (light.flags & LIGHT_POSITIONAL) != 0u;
        }
        inc = Incident(select(inc.direction, point.direction, positional),
                       select(inc.scale, point.scale, positional));
    }
    if (HAS_SPOT) {
        let cos_a = dot(-inc.direction, vec3<real>(light.spot_direction));
        var coned = gl_cone(light, cos_a, inc.scale);
        if (HAS_SMOOTH_CONE) {
            coned = select(coned, smooth_cone(light, cos_a, inc.scale),
                           (light.flags & LIGHT_SMOOTH_CONE) != 0u);
        }
        inc.scale = select(inc.scale, coned, (light.flags & LIGHT_SPOT) != 0u);
    }
    if (HAS_DISTRIBUTION) {
        let g = distribution(i, dot(-inc.direction, vec3<real>(light.spot_direction)));
        inc.scale *= select(real(1.0), g, (light.flags & LIGHT_DISTRIBUTION) != 0u);
    }
    return inc;
}

// ---- the reflection model -----------------------------------------------------------------

// The surface's response to light from direction l, apart from any colour: diffuse max(N·L, 0)
// and specular f·(N·H)^n or f·(R·V)^n (0 without USE_SPECULAR).
struct Reflected {
    diffuse: real,
    specular: real,
}

fn blinn_specular(n: vec3<real>, l: vec3<real>, v: vec3<real>) -> real {
    return max(dot(n, safe_normalize(l + v)), real(0.0));  // N·H
}

fn phong_specular(n: vec3<real>, l: vec3<real>, v: vec3<real>, n_dot_l: real) -> real {
    return max(dot(real(2.0) * n_dot_l * n - l, v), real(0.0));  // R·V
}

fn reflect_light(n: vec3<real>, l: vec3<real>, v: vec3<real>, shininess: real) -> Reflected {
    let n_dot_l = dot(n, l);
    var spec = real(0.0);
    // branch-free: data-dependent branches around pow() here segfault lavapipe's (Mesa 22.3)
    // vertex-shader compiler, so the N.L > 0 rule is a factor, not an if
    if (USE_SPECULAR) {
        var s: real;
        if (SPECULAR_BLINN) {
            s = blinn_specular(n, l, v);
        } else {
            s = phong_specular(n, l, v, n_dot_l);
        }
        let f = select(real(0.0), real(1.0), n_dot_l > real(SPECULAR_GATE));
        spec = f * power(s, shininess);
    }
    return Reflected(max(n_dot_l, real(0.0)), spec);
}

// ---- the sum over the lights --------------------------------------------------------------

// Light i's diffuse and specular factors where its shadow map says how much of it arrives
// (HAS_SHADOWS; the ambient term is never shadowed: it stands for light from everywhere).
fn shadowed(i: u32, s: Surface, r: Reflected) -> Reflected {
    if (HAS_SHADOWS) {
        let seen = shadow_visibility(i, s.p_f32, s.n);
        return Reflected(r.diffuse * seen, r.specular * seen);
    }
    return r;
}

// The shade point: eye-space position, unit normal and view direction, the material's (or the
// vertex colour's) reflectances, and the distance below which a light is on the surface.
struct Surface {
    p: vec3<real>,
    n: vec3<real>,
    v: vec3<real>,
    ka: vec3<real>,
    kd: vec3<real>,
    ks: vec3<real>,
    shininess: real,
    on_surface: real,
    alpha: f32,
    p_f32: vec3<f32>,  // p as given (f16 arithmetic would round it: the shadow maps' lookup)
}

fn surface_point(p_in: vec3<f32>, n_in: vec3<f32>, m: Material, vcolor: vec4<f32>) -> Surface {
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
    let on_surface = real(ON_SURFACE) * length(p);  // lights nearer than this have no direction
    return Surface(p, n, v, ka, kd, vec3<real>(m.specular.rgb), real(m.shininess), on_surface,
                   alpha, p_in);
}

// The lit colour and the part of it a texture scales (rgb mode with TEXTURED only; else 0).
struct Sum {
    color: vec3<real>,
    modulated: vec3<real>,
}

fn light_rgb(s: Surface, m: Material) -> Sum {
    let ambient = s.ka * vec3<real>(global_ambient().rgb);
    var c = ambient;
    if (HAS_EMISSION) {
        c = vec3<real>(m.emission.rgb) + ambient;
    }
    var modulated = vec3<real>(0.0);
    if (TEXTURED) {
        modulated = ambient;
    }
    for (var i = 0u; i < N_LIGHTS; i++) {
        let light = light_at(i);
        let inc = incident_light(i, s.p, s.on_surface);
        let r = shadowed(i, s, reflect_light(s.n, inc.direction, s.v, s.shininess));
        // the diffuse part: the terms proportional to the surface colour
        let diffuse = s.ka * vec3<real>(light.ambient.rgb)
                    + r.diffuse * s.kd * vec3<real>(light.diffuse.rgb);
        var term = diffuse;
        if (USE_SPECULAR) {
            term += r.specular * s.ks * vec3<real>(light.specular.rgb);
        }
        c += inc.scale * term;
        if (TEXTURED) {
            modulated += inc.scale * diffuse;
        }
    }
    return Sum(c, modulated);
}

// The same equation per wavelength bin, integrated to linear sRGB bin by bin.
fn light_spectral(s: Surface, m: Material, vcolor: vec4<f32>) -> Sum {
    let nb = SPECTRAL_BINS;
    let mb = material_spectra_base() + m.spectrum_row * 4u * nb;  // ka, kd, ks, emission
    var c = vec3<real>(0.0);
    for (var b = 0u; b < nb; b++) {  // emission + ka x global ambient
        c += (real(tables[mb + 3u * nb + b])
              + surface_bin(mb, 0u, b, vcolor) * real(tables[3u * nb + b])) * bin_weight(b);
    }
    for (var i = 0u; i < N_LIGHTS; i++) {
        let inc = incident_light(i, s.p, s.on_surface);
        let r = shadowed(i, s, reflect_light(s.n, inc.direction, s.v, s.shininess));
        let lb = light_spectra_base() + i * 3u * nb;  // ambient, diffuse, specular
        for (var b = 0u; b < nb; b++) {
            var e = surface_bin(mb, 0u, b, vcolor) * real(tables[lb + b])
                  + r.diffuse * surface_bin(mb, 1u, b, vcolor) * real(tables[lb + nb + b]);
            if (USE_SPECULAR) {
                e += r.specular * real(tables[mb + 2u * nb + b]) * real(tables[lb + 2u * nb + b]);
            }
            c += (inc.scale * e) * bin_weight(b);
        }
    }
    return Sum(c, vec3<real>(0.0));
}

// The lit colour and, for textured meshes (TEXTURED, from the texture prelude), the part of it
// a diffuse texture scales: ka*Ia_global + sum_i att_i*spot_i*(ka*Ia_i + kd*Id_i*(N.L)), the
// terms proportional to the surface colour (ka, kd); emission and specular are not in it (as
// GL_MODULATE with GL_SEPARATE_SPECULAR_COLOR leaves the specular out).  Untextured shaders do
// not compute it.  Textures are RGB only (the renderer refuses them with spectral colour).
// p_in is the surface point (eye space), n_in its normal (any length), m the material, vcolor
// the vertex colour (used when VERTEX_COLORS).
struct Lit {
    color: vec4<f32>,
    modulated: vec3<f32>,
}

fn light_parts(p_in: vec3<f32>, n_in: vec3<f32>, m: Material, vcolor: vec4<f32>) -> Lit {
    let s = surface_point(p_in, n_in, m, vcolor);
    var sum: Sum;
    if (SPECTRAL_BINS == 0u) {
        sum = light_rgb(s, m);
    } else {
        sum = light_spectral(s, m, vcolor);
    }
    var c = sum.color;
    if (CLAMP_COLOR) {
        c = clamp(c, vec3<real>(0.0), vec3<real>(1.0));
    }
    return Lit(vec4<f32>(vec3<f32>(c), s.alpha), vec3<f32>(sum.modulated));
}
