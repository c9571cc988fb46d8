// GPU-side data, declared once.  wgpu_shade/plan/structs.py parses these structs into numpy
// dtypes with WGSL's alignment rules, so Python packs exactly what the shaders read.  It also
// puts generated constants before this file: ATT_<FORM> (Light.attenuation_form) and
// ATT_ALL_FORMS from wgpu_shade.scene.ATTENUATION_FORMS, ALPHA_<MODE> (Material.alpha_mode)
// from ALPHA_MODES, each name's index in its tuple.
// Every vector here is in eye space (camera at the origin looking down -z), as in OpenGL.

const MAX_LIGHTS: u32 = 512u;
const MAX_SHADOW_LAYERS: u32 = 256u;  // shadow map layers a frame (a point light takes 6)
// materials a uniform array holds (a scene with more reads them from a storage array)
const MAX_MATERIALS: u32 = 256u;

// Reversed-Z: window depth 1 at the near plane, 0 at the far one (f32 keeps its precision
// where perspective crowds the depths); nearer() is "less" turned around accordingly.
override REVERSED_Z: bool = false;

fn nearer(a: f32, b: f32) -> bool {
    return select((a < b), (a > b), REVERSED_Z);  // parenthesised: `a < b, a >` parses as a template
}

// Light.flags bits
const LIGHT_POSITIONAL: u32 = 1u;  // position.w != 0
const LIGHT_SPOT: u32 = 2u;        // spot_cutoff != 180 or a smooth cone
const LIGHT_SMOOTH_CONE: u32 = 4u; // KHR_lights_punctual's cone: cone_scale, cone_offset
const LIGHT_DISTRIBUTION: u32 = 8u; // an intensity diagram (wgpu_shade/assets/photometry.py)

const DISTRIBUTION_SAMPLES: u32 = 361u;  // a diagram's table: θ = 0..180° in 0.5° steps

struct Light {
    position: vec4<f32>,       // w = 1: a point; w = 0: unit direction towards the light
    ambient: vec4<f32>,
    diffuse: vec4<f32>,
    specular: vec4<f32>,
    spot_direction: vec3<f32>, // unit
    spot_exponent: f32,
    attenuation: vec3<f32>,    // c1, c2, c3 (ATT_RANGE_WINDOW: range, 0, 0)
    spot_cos_cutoff: f32,
    flags: u32,
    attenuation_form: u32,     // ATT_* (generated; the forms are lighting.wgsl's att_*)
    cone_scale: f32,           // smooth cone: t = clamp(cos_a * cone_scale + cone_offset, 0, 1)
    cone_offset: f32,
}

struct Material {
    ambient: vec4<f32>,
    diffuse: vec4<f32>,
    specular: vec4<f32>,
    emission: vec4<f32>,
    shininess: f32,
    alpha: f32,
    spectrum_row: u32,         // spectral mode: the material's row of spectra in `tables`
    alpha_cutoff: f32,         // alpha_mode mask: fragments with alpha below it are discarded
    alpha_mode: u32,           // ALPHA_BLEND / _MASK / _OPAQUE (generated; textured meshes)
    _pad0: u32,
    _pad1: u32,
    _pad2: u32,
}

// Shadow maps (lights[i].shadow: wgpu_shade/plan/shadows.py), one row a light: its maps are
// shadow_layers[layer .. layer + faces) (faces 0: no shadow; 6: a cube), looked up over a pcf x pcf
// neighbourhood; a map texel at a point is texel x its clip w wide, and the point is moved
// normal_offset texels along its normal first.
struct ShadowLight {
    layer: u32,
    faces: u32,
    pcf: u32,
    _pad0: u32,
    texel: f32,
    normal_offset: f32,
    _pad1: f32,
    _pad2: f32,
}

struct ShadowPass {            // the shadow pass's layer (shadow_depth.wgsl)
    matrix: mat4x4<f32>,
}

struct Frame {
    projection: mat4x4<f32>,
    global_ambient: vec4<f32>,
    fog_color: vec4<f32>,
    fog_range: vec4<f32>,      // z_b, z_f, s_b, s_f  (OpenGL linear fog: end, start, 0, 1)
    fog_density: vec4<f32>,    // x: density for exp / exp2
    viewport: vec4<u32>,       // width, height
    oit_weight: vec4<f32>,     // weighted OIT: z' = x·z + y maps eye depth to [0.1, 500]; z: scale
}

struct Draw {
    modelview: mat4x4<f32>,
    normal_matrix: mat4x4<f32>, // inverse transpose of the modelview's 3x3, in the upper left
    material_front: u32,
    material_back: u32,
    index: u32,                // the draw's place in the scene: a tie-break for equal depths
    first_triangle: u32,       // triangles of the draws before it (exact: the fragment order)
}

// One transparent fragment in a per-pixel linked list (transparency = exact), in u32 words of
// the node pool, written and read in pairs (one 64-bit store or load each where the device has
// shader-int64: lavapipe stores and loads storage-buffer words lane by lane, one loop per
// scalar; oit_exact_store_*.wgsl, oit_exact_read_*.wgsl), so a node is an even number of words:
// as few as exactness allows, rounded up.  The pairs are grouped as the resolve reads them: the
// walk reads pair 0, the composite the colour, a tie the order.
//   pair 0:  depth   window depth (reversed with REVERSED_Z), bitcast
//            next    1 + index of the next node; 0 ends the list
//   then the lit colour, straight (not premultiplied) alpha:
//     half nodes (8-bit targets), pair 1: pack2x16float(r, g), pack2x16float(b, a): fp16 keeps
//       it to 2^-11 relative, far below an 8-bit LSB
//     full nodes (float targets), pairs 1, 2: r, g, b, a in f32
//   last pair: order   Draw.first_triangle + primitive index: the submission order of the
//                      fragment's triangle, so (depth, order) orders fragments as the
//                      reference's (depth, draw, primitive)
//              (one unused word)
const NODE_WORDS_HALF: u32 = 6u;
const NODE_WORDS_FULL: u32 = 8u;
const NODE_COLOR_PAIR: u32 = 1u;  // the colour's first pair

fn node_words(full: bool) -> u32 {
    return select(NODE_WORDS_HALF, NODE_WORDS_FULL, full);
}
