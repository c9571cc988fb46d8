// The shadow pass (wgpu_shade/gpu/passes/shadow.py): each mesh's depth seen from one shadow map
// layer, drawn with the frame's own Draw records (their modelview takes the mesh to eye space,
// shadow_pass.matrix eye space to the layer's clip space; instance.wgsl fetches it).  Depth
// only: no fragment stage.
@vertex
fn vs_shadow(@location(0) position: vec3<f32>, t: ModelviewIn) -> @builtin(position) vec4<f32> {
    return shadow_pass.matrix * (modelview_in(t) * vec4<f32>(position, 1.0));
}
