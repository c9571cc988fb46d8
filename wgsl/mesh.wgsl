// Mesh pipelines: where the lighting is evaluated is the only difference between them.
//   flat:    per face, in the vertex stage, on de-indexed triangles whose three corners carry the
//            same shade point and normal; passed on with @interpolate(flat)
//   gouraud: per vertex, colours interpolated across the triangle
//   phong:   per fragment, on the interpolated eye-space position and normal

override TWO_SIDE: bool = false;  // back faces lit with -N and the back material

// Draw records (group 1, wgpu_shade/gpu/bindings.py): `draw` is the draw call's (its first
// mesh's, uniform), `draws[i]` mesh i's.  An instanced draw (INSTANCED: meshes sharing their
// buffers drawn as instances of one call; the instance index counts from the call's first
// instance, the first mesh's index) takes each vertex's transforms and each instance's material
// rows from draws[instance] (a thousand cubes of a thousand colours are one call); a draw of
// one mesh reads them from `draw`, as uniforms (storage reads in the vertex stage cost
// lavapipe ~7 % of a one-mesh frame).  The fragment stages get the instance as the flat
// varying draw_id (wgpu_shade/gpu/shaders.py sets `instance`: also the exact pass's order
// word, oit_exact.wgsl).
override INSTANCED: bool = false;

var<private> modelview: mat4x4<f32>;
var<private> normal_matrix: mat4x4<f32>;
var<private> instance: u32;

fn load_instance(i: u32) {
    instance = i;
    if (INSTANCED) {
        modelview = draws[i].modelview;
        normal_matrix = draws[i].normal_matrix;
    } else {
        modelview = draw.modelview;
        normal_matrix = draw.normal_matrix;
    }
}

fn first_triangle() -> u32 {
    if (INSTANCED) {
        return draws[instance].first_triangle;
    }
    return draw.first_triangle;
}

fn front_row() -> u32 {
    if (INSTANCED) {
        return draws[instance].material_front;
    }
    return draw.material_front;
}

fn back_row() -> u32 {
    if (INSTANCED) {
        return draws[instance].material_back;
    }
    return draw.material_back;
}

fn to_eye(p: vec3<f32>) -> vec3<f32> {
    return (modelview * vec4<f32>(p, 1.0)).xyz;
}

fn normal_to_eye(n: vec3<f32>) -> vec3<f32> {
    return (normal_matrix * vec4<f32>(n, 0.0)).xyz;
}

// Front and back colours of one shade point (back = front unless two-sided).
struct Sides {
    front: vec4<f32>,
    back: vec4<f32>,
    front_mod: vec3<f32>,
    back_mod: vec3<f32>,
}

fn light_both(p: vec3<f32>, n: vec3<f32>, color: vec4<f32>) -> Sides {
    let front = light_parts(p, n, material_at(front_row()), color);
    var back = front;
    if (TWO_SIDE) {
        back = light_parts(p, -n, material_at(back_row()), color);
    }
    return Sides(front.color, back.color, front.modulated, back.modulated);
}

fn vertex_flat(v: FlatIn) -> FlatOut {
    load_instance(v.instance);
    let eye = to_eye(v.position);
    let c = light_both(to_eye(v.shade_point), normal_to_eye(v.normal), v.color);
    return flat_out(frame.projection * vec4<f32>(eye, 1.0), c, -eye.z, v);
}

fn vertex_gouraud(v: VertexIn) -> SmoothOut {
    load_instance(v.instance);
    let eye = to_eye(v.position);
    let c = light_both(eye, normal_to_eye(v.normal), v.color);
    return smooth_out(frame.projection * vec4<f32>(eye, 1.0), c, -eye.z, v);
}

fn vertex_phong(v: VertexIn) -> PhongOut {
    load_instance(v.instance);
    let eye = to_eye(v.position);
    return phong_out(frame.projection * vec4<f32>(eye, 1.0), eye, normal_to_eye(v.normal), v);
}

fn pick(front: vec4<f32>, back: vec4<f32>, is_front: bool) -> vec4<f32> {
    return select(back, front, is_front);
}

// The vertex_<shading> above are the vertex stages' bodies: wgpu_shade/gpu/shaders.py writes the
// entry points vs_<shading> around them (and, for render.interpolation = screen, the varyings'
// screen-space form).
// The fragment's colour (straight alpha) in each shading mode.  The fs_<shading>[_<output>]
// entry points only decide where it goes: wgpu_shade/gpu/shaders.py generates them, one per
// pass output (FragmentOutput: here the opaque pass's, and each oit_*.wgsl's) and shading.
fn shade_flat(f: FlatOut, is_front: bool) -> vec4<f32> {
    return apply_fog(textured_flat(f, pick(f.front, f.back, is_front), is_front), f.depth);
}

fn shade_gouraud(f: SmoothOut, is_front: bool) -> vec4<f32> {
    return apply_fog(textured_smooth(f, pick(f.front, f.back, is_front), is_front), f.depth);
}

fn shade_phong(f: PhongOut, is_front: bool) -> vec4<f32> {
    var n = f.eye_normal;
    var m = phong_front(f);  // (wgpu_shade/gpu/shaders.py: from the array or flat varyings)
    if (TWO_SIDE) {
        if (!is_front) {
            n = -n;
            m = material_at(back_row());
        }
    }
    let lit = light_parts(f.eye_position, n, m, f.color);
    return apply_fog(textured_phong(f, lit, is_front), -f.eye_position.z);
}
