// Exact transparency: node indices for a whole subgroup from one atomicAdd on the pool's
// counter (the first active invocation adds the number of active ones; each takes base + its
// rank).  On lavapipe the counter's atomics are per lane and every fragment of the frame hits
// the same word from both rasterizer threads: one atomic per subgroup took layers(16) at 512²
// from 44.4 to 40.6 ms (resolve left out).  Which node a fragment gets does not change the image:
// the resolve orders each list by (depth, order).  Only the invocations that call it (those in
// front of the opaque depth) are active, so the count stays the number of fragments stored.

fn alloc_node() -> u32 {
    let rank = subgroupExclusiveAdd(1u);
    let lanes = subgroupAdd(1u);
    var base = 0u;
    if (rank == 0u) {
        base = atomicAdd(&fragment_count, lanes);
    }
    return subgroupBroadcastFirst(base) + rank;
}
