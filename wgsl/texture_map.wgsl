// Meshes with a texture (or alpha_mode mask): the material's RGBA image, an rgba8unorm-srgb
// texture with the mip chain made on the CPU (wgpu_shade/textures.py), sampled trilinearly
// with repeat wrapping.  Group 2 is the transparency passes' (empty in the opaque pass).
const TEXTURED: bool = true;

@group(3) @binding(0) var surface_map: texture_2d<f32>;
@group(3) @binding(1) var surface_sampler: sampler;

fn surface_texel(uv: vec2<f32>) -> vec4<f32> {
    return textureSample(surface_map, surface_sampler, uv);
}
