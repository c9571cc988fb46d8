// Where the lighting reads the scene's values that do not move with the camera: the light
// colours, attenuation and spot shape, the global ambient and the materials.  This file reads
// them from the uniforms.  A value-specialised module (wgpu_shade/plan/baked.py, used for a
// scene rendered long enough that compiling pays) replaces it with the same three functions
// returning WGSL constants, so the fragment stage loads no uniform for them (on lavapipe each
// uniform scalar costs a load per 4x4 block) and the compiler folds 0s and 1s.  Light
// positions and spot directions are eye space: always from the uniforms.
const BAKED: bool = false;

fn baked_light(i: u32, light: Light) -> Light {
    return light;
}

fn global_ambient() -> vec4<f32> {
    return frame.global_ambient;
}

fn material_at(row: u32) -> Material {
    return materials[row];
}
