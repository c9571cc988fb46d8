// Meshes without a texture.  The renderer puts this file or texture_map.wgsl in the mesh module
// (as it picks a precision prelude): each defines the stage interfaces of mesh.wgsl and the
// glue between them, so an untextured mesh has no texture binding, no texture-coordinate input
// and no extra varyings: it pays nothing for textures.
// Every varying that is not flat says @interpolate(perspective): for render.interpolation =
// screen, wgpu_shade/gpu/shaders.py wraps each *Out struct in a screen-space form (its
// perspective varyings times clip w, and w), so the values are linear in the window even on a
// triangle the clipper cut.
const TEXTURED: bool = false;

struct VertexIn {
    @location(0) position: vec3<f32>,
    @location(1) normal: vec3<f32>,
    @location(2) color: vec4<f32>,
    @builtin(instance_index) instance: u32,  // the draw record's index (mesh.wgsl)
}

struct FlatIn {
    @location(0) position: vec3<f32>,
    @location(1) normal: vec3<f32>,
    @location(2) color: vec4<f32>,
    @location(3) shade_point: vec3<f32>,
    @builtin(instance_index) instance: u32,
}

struct FlatOut {
    @builtin(position) @invariant clip: vec4<f32>,  // invariant: peeling tests "equal"
    @location(0) @interpolate(flat) front: vec4<f32>,
    @location(1) @interpolate(flat) back: vec4<f32>,
    @location(2) @interpolate(perspective) depth: f32,
    @location(3) @interpolate(flat) draw_id: u32,  // the draw record, for the fragment stage
}

struct SmoothOut {
    @builtin(position) @invariant clip: vec4<f32>,  // invariant: peeling tests "equal"
    @location(0) @interpolate(perspective) front: vec4<f32>,
    @location(1) @interpolate(perspective) back: vec4<f32>,
    @location(2) @interpolate(perspective) depth: f32,
    @location(3) @interpolate(flat) draw_id: u32,  // the draw record, for the fragment stage
}

struct PhongOut {
    @builtin(position) @invariant clip: vec4<f32>,  // invariant: peeling tests "equal"
    @location(0) @interpolate(perspective) eye_position: vec3<f32>,
    @location(1) @interpolate(perspective) eye_normal: vec3<f32>,
    @location(2) @interpolate(perspective) color: vec4<f32>,
    @location(3) @interpolate(flat) draw_id: u32,
}

fn flat_out(clip: vec4<f32>, c: Sides, depth: f32, v: FlatIn) -> FlatOut {
    return FlatOut(clip, c.front, c.back, depth, v.instance);
}

fn smooth_out(clip: vec4<f32>, c: Sides, depth: f32, v: VertexIn) -> SmoothOut {
    return SmoothOut(clip, c.front, c.back, depth, v.instance);
}

fn phong_out(clip: vec4<f32>, eye: vec3<f32>, normal: vec3<f32>, v: VertexIn) -> PhongOut {
    return PhongOut(clip, eye, normal, v.color, v.instance);
}

fn textured_flat(f: FlatOut, c: vec4<f32>, is_front: bool) -> vec4<f32> {
    return c;
}

fn textured_smooth(f: SmoothOut, c: vec4<f32>, is_front: bool) -> vec4<f32> {
    return c;
}

fn textured_phong(f: PhongOut, lit: Lit, is_front: bool) -> vec4<f32> {
    return lit.color;
}
