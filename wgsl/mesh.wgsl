// Mesh pipelines: where the lighting is evaluated is the only difference between them.
//   flat:    per face, in the vertex stage, on de-indexed triangles whose three corners carry the
//            same shade point and normal; passed on with @interpolate(flat)
//   gouraud: per vertex, colours interpolated across the triangle
//   phong:   per fragment, on the interpolated eye-space position and normal

override TWO_SIDE: bool = false;  // back faces lit with -N and the back material

// Draw records (group 1, wgpu_shade/gpu/bindings.py): `draw` is the draw call's (its first
// mesh's, uniform), `draws[i]` mesh i's.  An instanced draw (INSTANCED: meshes sharing their
// buffers drawn as instances of one call; the instance index counts from the call's first
// instance, the first mesh's index) has its vertex stage fetch each instance's record as
// instance-rate vertex attributes (ModelviewIn, InstanceIn: the same buffer as `draws`,
// wgpu_shade/gpu/pipelines.py), so a thousand cubes of a thousand colours are one call; a draw of one mesh
// reads `draw`, as uniforms.  (lavapipe gathers a storage read lane by lane: reading the
// transforms from draws[i] at each vertex cost a thousand cubes ~9 of their ~21 ms; fetched
// attributes are the same bits.)  The fragment stages get the instance as the flat varying
// draw_id and read its record words from draws[i] (wgpu_shade/gpu/shaders.py calls
// load_fragment_record: `instance` is also the exact pass's order word, oit_exact.wgsl).
override INSTANCED: bool = false;

// the rest of an instanced draw's record, after instance.wgsl's ModelviewIn
struct InstanceIn {
    @location(12) normal_0: vec4<f32>,
    @location(13) normal_1: vec4<f32>,
    @location(14) normal_2: vec4<f32>,  // (its fourth column is (0, 0, 0, 1), as in Draw)
    @location(15) words: vec4<u32>,  // material_front, material_back, index, first_triangle
}

var<private> modelview: mat4x4<f32>;
var<private> normal_matrix: mat4x4<f32>;
var<private> instance: u32;
var<private> words: vec4<u32>;  // the record's last four: as InstanceIn.words

fn draw_words() -> vec4<u32> {
    return vec4<u32>(draw.material_front, draw.material_back, draw.index, draw.first_triangle);
}

// the vertex stage of a draw of one mesh
fn load_draw(i: u32) {
    instance = i;
    modelview = draw.modelview;
    normal_matrix = draw.normal_matrix;
    words = draw_words();
}

// the vertex stage of an instanced draw
fn load_record(i: u32, t: ModelviewIn, r: InstanceIn) {
    instance = i;
    modelview = modelview_in(t);
    normal_matrix = mat4x4<f32>(r.normal_0, r.normal_1, r.normal_2,
                                vec4<f32>(0.0, 0.0, 0.0, 1.0));
    words = r.words;
}

// the fragment stages
fn load_fragment_record(i: u32) {
    instance = i;
    if (INSTANCED) {
        words = vec4<u32>(draws[i].material_front, draws[i].material_back, draws[i].index,
                          draws[i].first_triangle);
    } else {
        words = draw_words();
    }
}

fn front_row() -> u32 {
    return words.x;
}

fn back_row() -> u32 {
    return words.y;
}

fn first_triangle() -> u32 {
    return words.w;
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
    let front = light_parts(p, n, vertex_front(), color);  // (shaders.py: read or fetched)
    var back = front;
    if (TWO_SIDE) {
        back = light_parts(p, -n, material_at(back_row()), color);
    }
    return Sides(front.color, back.color, front.modulated, back.modulated);
}

fn vertex_flat(v: FlatIn) -> FlatOut {
    let eye = to_eye(v.position);
    let c = light_both(to_eye(v.shade_point), normal_to_eye(v.normal), v.color);
    return flat_out(frame.projection * vec4<f32>(eye, 1.0), c, -eye.z, v);
}

fn vertex_gouraud(v: VertexIn) -> SmoothOut {
    let eye = to_eye(v.position);
    let c = light_both(eye, normal_to_eye(v.normal), v.color);
    return smooth_out(frame.projection * vec4<f32>(eye, 1.0), c, -eye.z, v);
}

fn vertex_phong(v: VertexIn) -> PhongOut {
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
