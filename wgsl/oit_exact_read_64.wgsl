// Exact transparency, the resolve: the node pool seen as 64-bit words (bindings.COMPOSITE_64:
// list_nodes is array<u64>, where the device has shader-int64), a pair of a node's u32 words
// (structs.wgsl) read with one load.  lavapipe loads a storage-buffer word lane by lane, one loop
// per scalar: the walk's depth and next come in one load, a half node's colour in one
// (layers(16) at 512², one rasterizer thread: 71.4 -> 63.7 ms).  The pool is little-endian:
// the pair (lo, hi) is words (2k, 2k + 1).

fn node_pair(i: u32, k: u32, words: u32) -> vec2<u32> {  // pair k of node i: (lo, hi)
    let p = list_nodes[i * (words / 2u) + k];
    return vec2<u32>(u32(p), u32(p >> 32u));
}
