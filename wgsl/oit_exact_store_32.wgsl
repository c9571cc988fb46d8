// Exact transparency: the node pool as u32 words (bindings.EXACT_32), for devices without
// shader-int64; see oit_exact_store_64.wgsl.

fn node_capacity(words: u32) -> u32 {  // nodes of `words` u32 words the pool holds
    return arrayLength(&nodes) / words;
}

fn put_pair(at: u32, lo: u32, hi: u32) {  // u32 words at, at + 1
    nodes[at] = lo;
    nodes[at + 1u] = hi;
}
