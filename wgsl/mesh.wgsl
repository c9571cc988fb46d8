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
}

struct FlatIn {
    @location(0) position: vec3<f32>,
    @location(1) normal: vec3<f32>,
    @location(2) color: vec4<f32>,
    @location(3) shade_point: vec3<f32>,
}

struct FlatOut {
    @builtin(position) @invariant clip: vec4<f32>,  // invariant: peeling tests "equal"
    @location(0) @interpolate(flat) front: vec4<f32>,
    @location(1) @interpolate(flat) back: vec4<f32>,
    @location(2) depth: f32,
}

struct SmoothOut {
    @builtin(position) @invariant clip: vec4<f32>,  // invariant: peeling tests "equal"
    @location(0) front: vec4<f32>,
    @location(1) back: vec4<f32>,
    @location(2) depth: f32,
}

struct PhongOut {
    @builtin(position) @invariant clip: vec4<f32>,  // invariant: peeling tests "equal"
    @location(0) eye_position: vec3<f32>,
    @location(1) eye_normal: vec3<f32>,
    @location(2) color: vec4<f32>,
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
}

fn light_both(p: vec3<f32>, n: vec3<f32>, color: vec4<f32>) -> Sides {
    let front = light_surface(p, n, materials[draw.material_front], color);
    var back = front;
    if (TWO_SIDE) {
        back = light_surface(p, -n, materials[draw.material_back], color);
    }
    return Sides(front, back);
}

@vertex
fn vs_flat(v: FlatIn) -> FlatOut {
    let eye = to_eye(v.position);
    let c = light_both(to_eye(v.shade_point), normal_to_eye(v.normal), v.color);
    return FlatOut(frame.projection * vec4<f32>(eye, 1.0), c.front, c.back, -eye.z);
}

@vertex
fn vs_gouraud(v: VertexIn) -> SmoothOut {
    let eye = to_eye(v.position);
    let c = light_both(eye, normal_to_eye(v.normal), v.color);
    return SmoothOut(frame.projection * vec4<f32>(eye, 1.0), c.front, c.back, -eye.z);
}

@vertex
fn vs_phong(v: VertexIn) -> PhongOut {
    let eye = to_eye(v.position);
    return PhongOut(frame.projection * vec4<f32>(eye, 1.0), eye, normal_to_eye(v.normal), v.color);
}

fn pick(front: vec4<f32>, back: vec4<f32>, is_front: bool) -> vec4<f32> {
    return select(back, front, is_front);
}

// The fragment's colour (straight alpha) in each shading mode; the fs_* entry points of this
// file and of oit_*.wgsl only decide where it goes.
fn shade_flat(f: FlatOut, is_front: bool) -> vec4<f32> {
    return apply_fog(pick(f.front, f.back, is_front), f.depth);
}

fn shade_gouraud(f: SmoothOut, is_front: bool) -> vec4<f32> {
    return apply_fog(pick(f.front, f.back, is_front), f.depth);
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
    return apply_fog(light_surface(f.eye_position, n, m, f.color), -f.eye_position.z);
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
