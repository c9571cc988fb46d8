// A draw record's modelview as an instanced vertex stage fetches it: instance-rate attributes
// from the records buffer, one record an instance (wgpu_shade/gpu/pipelines.py: record_layout),
// in the mesh stages (mesh.wgsl, with InstanceIn after it) and the shadow pass
// (shadow_depth.wgsl).  lavapipe gathers a storage read lane by lane; a fetched attribute is
// the same bits, read once a vertex.
struct ModelviewIn {
    @location(8) modelview_0: vec4<f32>,
    @location(9) modelview_1: vec4<f32>,
    @location(10) modelview_2: vec4<f32>,
    @location(11) modelview_3: vec4<f32>,
}

fn modelview_in(t: ModelviewIn) -> mat4x4<f32> {
    return mat4x4<f32>(t.modelview_0, t.modelview_1, t.modelview_2, t.modelview_3);
}
