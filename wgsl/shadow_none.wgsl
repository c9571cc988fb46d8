// Scenes without shadow maps: every light reaches every point it faces (lighting.wgsl calls
// this only under HAS_SHADOWS; the module declares no shadow bindings).
fn shadow_visibility(i: u32, p: vec3<f32>, n: vec3<real>) -> real {
    return real(1.0);
}
