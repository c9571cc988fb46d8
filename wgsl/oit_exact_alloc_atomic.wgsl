// Exact transparency: a node index per fragment from the pool's counter (one atomicAdd each).
// Devices without subgroups; see oit_exact_alloc_subgroup.wgsl.

fn alloc_node() -> u32 {
    return atomicAdd(&fragment_count, 1u);
}
