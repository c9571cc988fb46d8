// The shadow pass (wgpu_shade/gpu/passes/shadow.py): each mesh's depth seen from one shadow map
// layer, drawn with the frame's own Draw records (their modelview takes the mesh to eye space,
// shadow_pass.matrix eye space to the layer's clip space), fetched as instance attributes as
// mesh.wgsl's InstanceIn is (wgpu_shade/gpu/pipelines.py: shadow_descriptor).  Depth only: no
// fragment stage.
struct ShadowIn {
    @location(0) position: vec3<f32>,
    @location(8) modelview_0: vec4<f32>,
    @location(9) modelview_1: vec4<f32>,
    @location(10) modelview_2: vec4<f32>,
    @location(11) modelview_3: vec4<f32>,
}

@vertex
fn vs_shadow(v: ShadowIn) -> @builtin(position) vec4<f32> {
    let modelview = mat4x4<f32>(v.modelview_0, v.modelview_1, v.modelview_2, v.modelview_3);
    return shadow_pass.matrix * (modelview * vec4<f32>(v.position, 1.0));
}
