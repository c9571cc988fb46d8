// The shadow pass (wgpu_shade/gpu/passes/shadow.py): each mesh's depth seen from one shadow map
// layer, drawn with the frame's own Draw records (their modelview takes the mesh to eye space,
// shadow_pass.matrix eye space to the layer's clip space).  Depth only: no fragment stage.
@vertex
fn vs_shadow(@location(0) position: vec3<f32>, @builtin(instance_index) instance: u32)
        -> @builtin(position) vec4<f32> {
    return shadow_pass.matrix * (draws[instance].modelview * vec4<f32>(position, 1.0));
}
