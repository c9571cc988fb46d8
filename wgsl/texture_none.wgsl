// Meshes without a texture: no texture bindings; the renderer puts this file or
// texture_map.wgsl before lighting.wgsl, as it puts a precision prelude first.
const TEXTURED: bool = false;

fn surface_texel(uv: vec2<f32>) -> vec4<f32> {
    return vec4<f32>(1.0);
}
