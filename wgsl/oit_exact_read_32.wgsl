// Exact transparency, the resolve: the node pool as u32 words (bindings.COMPOSITE), for
// devices without shader-int64; see oit_exact_read_64.wgsl.

fn node_pair(i: u32, k: u32, words: u32) -> vec2<u32> {  // pair k of node i: (lo, hi)
    let at = i * words + 2u * k;
    return vec2<u32>(list_nodes[at], list_nodes[at + 1u]);
}
