// Resources of the mesh passes: the frame, the light and material arrays, the current draw.

@group(0) @binding(0) var<uniform> frame: Frame;
@group(0) @binding(1) var<uniform> lights: array<Light, MAX_LIGHTS>;
@group(0) @binding(2) var<uniform> materials: array<Material, MAX_MATERIALS>;
// spectra and intensity diagrams (layout: lighting.wgsl, filled by wgpu_shade/spectral.py)
@group(0) @binding(3) var<storage, read> tables: array<f32>;
@group(1) @binding(0) var<uniform> draw: Draw;
