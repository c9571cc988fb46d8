// Full-screen passes that put the transparent result over the opaque image.  Each outputs
// premultiplied colour C and coverage A = 1 − T (T: transmittance), blended (one,
// one-minus-src-alpha): dst = C + T·dst, which is the lecture's
//   I = Σ_i α_i I_i Π_{b<i} (1 − α_b)  +  Π_i (1 − α_i) · I_opaque.

@vertex
fn vs_fullscreen(@builtin(vertex_index) i: u32) -> @builtin(position) vec4<f32> {
    let uv = vec2<f32>(f32((i << 1u) & 2u), f32(i & 2u));
    return vec4<f32>(uv * 2.0 - 1.0, 0.0, 1.0);
}

// Group 0 (accum_tex, reveal_tex, list_heads, list_nodes, resolve) is declared by
// wgpu_shade/gpu/bindings.py (COMPOSITE, or COMPOSITE_64 where list_nodes is read in 64-bit
// words: oit_exact_read_*.wgsl); each entry point below uses a part of it.

// weighted: C = T_total-weighted average colour · (1 − revealage)
@fragment
fn fs_weighted(@builtin(position) pos: vec4<f32>) -> @location(0) vec4<f32> {
    let p = vec2<i32>(pos.xy);
    let accum = textureLoad(accum_tex, p, 0);
    let reveal = textureLoad(reveal_tex, p, 0).r;
    if (reveal >= 1.0) {
        discard;
    }
    let average = accum.rgb / max(accum.a, 1e-30);
    return vec4<f32>(average * (1.0 - reveal), 1.0 - reveal);
}

// peel: the layers were accumulated premultiplied, front to back
@fragment
fn fs_premultiplied(@builtin(position) pos: vec4<f32>) -> @location(0) vec4<f32> {
    return textureLoad(accum_tex, vec2<i32>(pos.xy), 0);
}

// exact: sort each pixel's list by (depth, order), i.e. (depth, draw, primitive), and apply the
// formula; fs_exact reads half nodes, fs_exact_full full ones (structs.wgsl)
const MAX_SORTED: u32 = 64u;  // longer lists use an O(n^2) selection walk: slower, still exact

struct Resolve {
    width: u32,
    _pad0: u32,
    _pad1: u32,
    _pad2: u32,
}

// node i's fields (layout: structs.wgsl), from node_pair (oit_exact_read_*.wgsl)
fn node_head(i: u32, words: u32) -> vec2<u32> {  // (depth bits, next): what the walk reads
    return node_pair(i, 0u, words);
}

fn node_depth(i: u32, words: u32) -> f32 {
    return bitcast<f32>(node_head(i, words).x);
}

fn node_next(i: u32, words: u32) -> u32 {
    return node_head(i, words).y;
}

fn node_order(i: u32, words: u32) -> u32 {
    return node_pair(i, words / 2u - 1u, words).x;
}

fn node_color(i: u32, full: bool) -> vec4<f32> {
    let words = node_words(full);
    let a = node_pair(i, NODE_COLOR_PAIR, words);
    if (full) {
        return bitcast<vec4<f32>>(vec4<u32>(a, node_pair(i, NODE_COLOR_PAIR + 1u, words)));
    }
    return vec4<f32>(unpack2x16float(a.x), unpack2x16float(a.y));
}

// fragment (da, oa) before (db, ob): nearer, or at equal depth submitted first
fn before(da: f32, oa: u32, db: f32, ob: u32) -> bool {
    return nearer(da, db) || (da == db && oa < ob);
}

// a before b, for node indices with their depths at hand (the orders are read only on ties)
fn before_at(da: f32, a: u32, db: f32, b: u32, words: u32) -> bool {
    if (da != db) {
        return nearer(da, db);
    }
    return node_order(a, words) < node_order(b, words);
}

fn resolve_list(pos: vec4<f32>, full: bool) -> vec4<f32> {
    let words = node_words(full);
    let head = list_heads[u32(pos.y) * resolve.width + u32(pos.x)];
    if (head == 0u) {
        discard;
    }
    // gather the list sorted (insertion as it is walked), depths in registers
    var depths: array<f32, MAX_SORTED>;
    var order: array<u32, MAX_SORTED>;
    var n = 0u;
    var next = 0u;
    for (var i = head; i != 0u; i = next) {
        let h = node_head(i - 1u, words);  // depth and next: one load
        next = h.y;
        if (n < MAX_SORTED) {
            let d = bitcast<f32>(h.x);
            var j = n;
            while (j > 0u && before_at(d, i - 1u, depths[j - 1u], order[j - 1u], words)) {
                depths[j] = depths[j - 1u];
                order[j] = order[j - 1u];
                j--;
            }
            depths[j] = d;
            order[j] = i - 1u;
        }
        n++;
    }
    var c = vec3<f32>(0.0);
    var t = 1.0;
    if (n <= MAX_SORTED) {
        for (var i = 0u; i < n; i++) {
            let f = node_color(order[i], full);
            c += t * f.a * f.rgb;
            t *= 1.0 - f.a;
        }
    } else {
        var last_depth = 0.0;
        var last_order = 0u;
        for (var step = 0u; step < n; step++) {  // next fragment after `last`, by walking
            var best = 0u;
            var best_depth = 0.0;
            var best_order = 0u;
            for (var i = head; i != 0u; i = node_next(i - 1u, words)) {
                let d = node_depth(i - 1u, words);
                let o = node_order(i - 1u, words);
                let after_last = step == 0u || before(last_depth, last_order, d, o);
                if (after_last && (best == 0u || before(d, o, best_depth, best_order))) {
                    best = i;
                    best_depth = d;
                    best_order = o;
                }
            }
            last_depth = best_depth;
            last_order = best_order;
            let f = node_color(best - 1u, full);
            c += t * f.a * f.rgb;
            t *= 1.0 - f.a;
        }
    }
    return vec4<f32>(c, 1.0 - t);
}

@fragment
fn fs_exact(@builtin(position) pos: vec4<f32>) -> @location(0) vec4<f32> {
    return resolve_list(pos, false);
}

@fragment
fn fs_exact_full(@builtin(position) pos: vec4<f32>) -> @location(0) vec4<f32> {
    return resolve_list(pos, true);
}
