// Meshes with a texture (or alpha_mode mask): the material's RGBA image, an rgba8unorm-srgb
// texture with the mip chain made on the CPU (wgpu_shade/assets/textures.py), sampled trilinearly
// with repeat wrapping.  Group 2 is the transparency passes' (where a pass has none, the
// pipeline layout fills it with an empty group: wgpu_shade/gpu/bindings.py).  The
// stage interfaces carry texture coordinates and, for flat and Gouraud, the part of the lit
// colour a texture scales (Lit.modulated), interpolated like the colour.
// Every varying that is not flat says @interpolate(perspective): for render.interpolation =
// screen, wgpu_shade/gpu/shaders.py wraps each *Out struct in a screen-space form (its
// perspective varyings times clip w, and w), so the values are linear in the window even on a
// triangle the clipper cut.
const TEXTURED: bool = true;

// group 3 (surface_map, surface_sampler): declared by wgpu_shade/gpu/bindings.py

struct VertexIn {
    @location(0) position: vec3<f32>,
    @location(1) normal: vec3<f32>,
    @location(2) color: vec4<f32>,
    @location(4) uv: vec2<f32>,
    @builtin(instance_index) instance: u32,  // the draw record's index (mesh.wgsl)
}

struct FlatIn {
    @location(0) position: vec3<f32>,
    @location(1) normal: vec3<f32>,
    @location(2) color: vec4<f32>,
    @location(3) shade_point: vec3<f32>,
    @location(4) uv: vec2<f32>,
    @builtin(instance_index) instance: u32,
}

struct FlatOut {
    @builtin(position) @invariant clip: vec4<f32>,  // invariant: peeling tests "equal"
    @location(0) @interpolate(flat) front: vec4<f32>,
    @location(1) @interpolate(flat) back: vec4<f32>,
    @location(2) @interpolate(perspective) depth: f32,
    @location(3) @interpolate(perspective) uv: vec2<f32>,
    @location(4) @interpolate(flat) front_mod: vec3<f32>,
    @location(5) @interpolate(flat) back_mod: vec3<f32>,
    @location(6) @interpolate(flat) draw_id: u32,  // the draw record, for the fragment stage
}

struct SmoothOut {
    @builtin(position) @invariant clip: vec4<f32>,  // invariant: peeling tests "equal"
    @location(0) @interpolate(perspective) front: vec4<f32>,
    @location(1) @interpolate(perspective) back: vec4<f32>,
    @location(2) @interpolate(perspective) depth: f32,
    @location(3) @interpolate(perspective) uv: vec2<f32>,
    @location(4) @interpolate(perspective) front_mod: vec3<f32>,
    @location(5) @interpolate(perspective) back_mod: vec3<f32>,
    @location(6) @interpolate(flat) draw_id: u32,
}

struct PhongOut {
    @builtin(position) @invariant clip: vec4<f32>,  // invariant: peeling tests "equal"
    @location(0) @interpolate(perspective) eye_position: vec3<f32>,
    @location(1) @interpolate(perspective) eye_normal: vec3<f32>,
    @location(2) @interpolate(perspective) color: vec4<f32>,
    @location(3) @interpolate(perspective) uv: vec2<f32>,
    @location(4) @interpolate(flat) draw_id: u32,
}

fn flat_out(clip: vec4<f32>, c: Sides, depth: f32, v: FlatIn) -> FlatOut {
    return FlatOut(clip, c.front, c.back, depth, v.uv, c.front_mod, c.back_mod, v.instance);
}

fn smooth_out(clip: vec4<f32>, c: Sides, depth: f32, v: VertexIn) -> SmoothOut {
    return SmoothOut(clip, c.front, c.back, depth, v.uv, c.front_mod, c.back_mod,
                     v.instance);
}

fn phong_out(clip: vec4<f32>, eye: vec3<f32>, normal: vec3<f32>, v: VertexIn) -> PhongOut {
    return PhongOut(clip, eye, normal, v.color, v.uv, v.instance);
}

// The texel multiplies the terms proportional to the surface colour: c + (texel − 1)·modulated,
// in every shading mode (flat and Gouraud interpolate `modulated` as they do the colour, so
// only the k_a / k_d part is scaled: the separate-specular idea of GL_MODULATE); with
// CLAMP_COLOR clamped again.  Alpha is multiplied by the texel's, then the material's alpha
// mode: mask discards below the cutoff and draws the rest with alpha 1, opaque draws alpha 1.
fn apply_texture(c: vec4<f32>, modulated: vec3<f32>, uv: vec2<f32>, is_front: bool) -> vec4<f32> {
    let t = textureSample(surface_map, surface_sampler, uv);
    var rgb = c.rgb + (t.rgb - vec3<f32>(1.0)) * modulated;
    if (CLAMP_COLOR) {
        rgb = clamp(rgb, vec3<f32>(0.0), vec3<f32>(1.0));
    }
    var a = c.a * t.a;
    let m = material_at(select(back_row(), front_row(), is_front || !TWO_SIDE));
    // (no branch on the uniform alpha mode alone: see lighting.wgsl's incident_light)
    let mask = m.alpha_mode == ALPHA_MASK;
    if (mask & (a < m.alpha_cutoff)) {
        discard;
    }
    a = select(a, 1.0, mask | (m.alpha_mode == ALPHA_OPAQUE));
    return vec4<f32>(rgb, a);
}

fn textured_flat(f: FlatOut, c: vec4<f32>, is_front: bool) -> vec4<f32> {
    return apply_texture(c, select(f.back_mod, f.front_mod, is_front), f.uv, is_front);
}

fn textured_smooth(f: SmoothOut, c: vec4<f32>, is_front: bool) -> vec4<f32> {
    return apply_texture(c, select(f.back_mod, f.front_mod, is_front), f.uv, is_front);
}

fn textured_phong(f: PhongOut, lit: Lit, is_front: bool) -> vec4<f32> {
    return apply_texture(lit.color, lit.modulated, f.uv, is_front);
}
