// Mesh pipelines: where the lighting is evaluated is the only difference between them.
//   flat:    per face, in the vertex stage, on de-indexed triangles whose three corners carry the
//            same shade point and normal; passed on with @interpolate(flat)
//   gouraud: per vertex, colours interpolated across the triangle
//   phong:   per fragment, on the interpolated eye-space position and normal

override TWO_SIDE: bool = false;  // back faces lit with -N and the back material

struct VertexIn {
    @location(0) position: vec3<f32>,
    @location(1) normal: vec3<f32>,
    @location(2) color: vec4<f32>,
    @location(4) uv: vec2<f32>,  // texture coordinates (a constant 0 for untextured meshes)
}

struct FlatIn {
    @location(0) position: vec3<f32>,
    @location(1) normal: vec3<f32>,
    @location(2) color: vec4<f32>,
    @location(3) shade_point: vec3<f32>,
    @location(4) uv: vec2<f32>,
}

struct FlatOut {
    @builtin(position) @invariant clip: vec4<f32>,  // invariant: peeling tests "equal"
    @location(0) @interpolate(flat) front: vec4<f32>,
    @location(1) @interpolate(flat) back: vec4<f32>,
    @location(2) depth: f32,
    @location(3) uv: vec2<f32>,
    @location(4) @interpolate(flat) front_mod: vec3<f32>,  // Lit.modulated (textured only)
    @location(5) @interpolate(flat) back_mod: vec3<f32>,
}

struct SmoothOut {
    @builtin(position) @invariant clip: vec4<f32>,  // invariant: peeling tests "equal"
    @location(0) front: vec4<f32>,
    @location(1) back: vec4<f32>,
    @location(2) depth: f32,
    @location(3) uv: vec2<f32>,
    @location(4) front_mod: vec3<f32>,  // Lit.modulated, interpolated (textured only)
    @location(5) back_mod: vec3<f32>,
}

struct PhongOut {
    @builtin(position) @invariant clip: vec4<f32>,  // invariant: peeling tests "equal"
    @location(0) eye_position: vec3<f32>,
    @location(1) eye_normal: vec3<f32>,
    @location(2) color: vec4<f32>,
    @location(3) uv: vec2<f32>,
}

fn to_eye(p: vec3<f32>) -> vec3<f32> {
    return (draw.modelview * vec4<f32>(p, 1.0)).xyz;
}

fn normal_to_eye(n: vec3<f32>) -> vec3<f32> {
    return (draw.normal_matrix * vec4<f32>(n, 0.0)).xyz;
}

// Front and back colours of one shade point (back = front unless two-sided).
struct Sides {
    front: vec4<f32>,
    back: vec4<f32>,
    front_mod: vec3<f32>,
    back_mod: vec3<f32>,
}

fn light_both(p: vec3<f32>, n: vec3<f32>, color: vec4<f32>) -> Sides {
    let front = light_parts(p, n, materials[draw.material_front], color);
    var back = front;
    if (TWO_SIDE) {
        back = light_parts(p, -n, materials[draw.material_back], color);
    }
    return Sides(front.color, back.color, front.modulated, back.modulated);
}

@vertex
fn vs_flat(v: FlatIn) -> FlatOut {
    let eye = to_eye(v.position);
    let c = light_both(to_eye(v.shade_point), normal_to_eye(v.normal), v.color);
    return FlatOut(frame.projection * vec4<f32>(eye, 1.0), c.front, c.back, -eye.z, v.uv,
                   c.front_mod, c.back_mod);
}

@vertex
fn vs_gouraud(v: VertexIn) -> SmoothOut {
    let eye = to_eye(v.position);
    let c = light_both(eye, normal_to_eye(v.normal), v.color);
    return SmoothOut(frame.projection * vec4<f32>(eye, 1.0), c.front, c.back, -eye.z, v.uv,
                     c.front_mod, c.back_mod);
}

@vertex
fn vs_phong(v: VertexIn) -> PhongOut {
    let eye = to_eye(v.position);
    return PhongOut(frame.projection * vec4<f32>(eye, 1.0), eye, normal_to_eye(v.normal), v.color,
                    v.uv);
}

fn pick(front: vec4<f32>, back: vec4<f32>, is_front: bool) -> vec4<f32> {
    return select(back, front, is_front);
}

// A textured fragment (TEXTURED, from the texture prelude): the texel multiplies the terms
// proportional to the surface colour, c + (texel − 1)·modulated, in every shading mode (flat
// and Gouraud interpolate `modulated` as they do the colour, so only the k_d part is scaled,
// the separate-specular idea of GL_MODULATE); with CLAMP_COLOR clamped again.  Alpha is
// multiplied by the texel's, then the material's alpha mode: mask discards below the cutoff
// and draws the rest with alpha 1, opaque draws alpha 1.  Untextured: c unchanged.
fn apply_texture(c: vec4<f32>, modulated: vec3<f32>, uv: vec2<f32>, material: u32) -> vec4<f32> {
    if (!TEXTURED) {
        return c;
    }
    let t = surface_texel(uv);
    var rgb = c.rgb + (t.rgb - vec3<f32>(1.0)) * modulated;
    if (CLAMP_COLOR) {
        rgb = clamp(rgb, vec3<f32>(0.0), vec3<f32>(1.0));
    }
    var a = c.a * t.a;
    let m = materials[material];
    if (m.alpha_mode == ALPHA_MASK) {
        if (a < m.alpha_cutoff) {
            discard;
        }
        a = 1.0;
    } else if (m.alpha_mode == ALPHA_OPAQUE) {
        a = 1.0;
    }
    return vec4<f32>(rgb, a);
}

fn side_material(is_front: bool) -> u32 {
    return select(draw.material_back, draw.material_front, is_front || !TWO_SIDE);
}

// The fragment's colour (straight alpha) in each shading mode; the fs_* entry points of this
// file and of oit_*.wgsl only decide where it goes.
fn shade_flat(f: FlatOut, is_front: bool) -> vec4<f32> {
    let c = apply_texture(pick(f.front, f.back, is_front),
                          select(f.back_mod, f.front_mod, is_front), f.uv, side_material(is_front));
    return apply_fog(c, f.depth);
}

fn shade_gouraud(f: SmoothOut, is_front: bool) -> vec4<f32> {
    let c = apply_texture(pick(f.front, f.back, is_front),
                          select(f.back_mod, f.front_mod, is_front), f.uv, side_material(is_front));
    return apply_fog(c, f.depth);
}

fn shade_phong(f: PhongOut, is_front: bool) -> vec4<f32> {
    var n = f.eye_normal;
    var m = materials[draw.material_front];
    if (TWO_SIDE) {
        if (!is_front) {
            n = -n;
            m = materials[draw.material_back];
        }
    }
    let lit = light_parts(f.eye_position, n, m, f.color);
    let c = apply_texture(lit.color, lit.modulated, f.uv, side_material(is_front));
    return apply_fog(c, -f.eye_position.z);
}

@fragment
fn fs_flat(f: FlatOut, @builtin(front_facing) is_front: bool) -> @location(0) vec4<f32> {
    return shade_flat(f, is_front);
}

@fragment
fn fs_gouraud(f: SmoothOut, @builtin(front_facing) is_front: bool) -> @location(0) vec4<f32> {
    return shade_gouraud(f, is_front);
}

@fragment
fn fs_phong(f: PhongOut, @builtin(front_facing) is_front: bool) -> @location(0) vec4<f32> {
    return shade_phong(f, is_front);
}
