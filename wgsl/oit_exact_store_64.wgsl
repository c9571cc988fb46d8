// Exact transparency: the node pool seen as 64-bit words (bindings.EXACT: nodes is
// array<u64>), a pair of the node's u32 words (structs.wgsl) written with one store.  lavapipe
// stores storage-buffer words lane by lane, one loop per scalar: a half node is 3 stores
// instead of 5, a full one 4 instead of 7 (layers(16) at 512², one rasterizer thread, the
// resolve left out: 48.4 -> 42.8 ms).  The pool is little-endian: the pair (lo, hi) is words
// (2i, 2i + 1), which the resolve reads as u32.

fn node_capacity(words: u32) -> u32 {  // nodes of `words` u32 words the pool holds
    return arrayLength(&nodes) * 2u / words;
}

fn put_pair(at: u32, lo: u32, hi: u32) {  // u32 words at, at + 1 (at even)
    nodes[at / 2u] = u64(lo) | (u64(hi) << 32u);
}
