// Full-screen passes that put the transparent result over the opaque image.  Each outputs
// premultiplied colour C and coverage A = 1 − T (T: transmittance), blended (one,
// one-minus-src-alpha): dst = C + T·dst, which is the lecture's
//   I = Σ_i α_i I_i Π_{b<i} (1 − α_b)  +  Π_i (1 − α_i) · I_opaque.

@vertex
fn vs_fullscreen(@builtin(vertex_index) i: u32) -> @builtin(position) vec4<f32> {
    let uv = vec2<f32>(f32((i << 1u) & 2u), f32(i & 2u));
    return vec4<f32>(uv * 2.0 - 1.0, 0.0, 1.0);
}

@group(0) @binding(0) var accum_tex: texture_2d<f32>;
@group(0) @binding(1) var reveal_tex: texture_2d<f32>;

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

// exact: sort each pixel's list by (depth, draw, primitive) and apply the formula
const MAX_SORTED: u32 = 64u;  // longer lists use an O(n^2) selection walk: slower, still exact

struct Resolve {
    width: u32,
    _pad0: u32,
    _pad1: u32,
    _pad2: u32,
}

@group(0) @binding(2) var<storage, read> list_heads: array<u32>;
@group(0) @binding(3) var<storage, read> list_nodes: array<Node>;
@group(0) @binding(4) var<uniform> resolve: Resolve;

fn before(a: Node, b: Node) -> bool {
    if (a.depth != b.depth) {
        return nearer(a.depth, b.depth);
    }
    if (a.draw != b.draw) {
        return a.draw < b.draw;
    }
    return a.primitive < b.primitive;
}

// a before b, for node indices with their depths at hand (the nodes are read only on ties)
fn before_at(da: f32, a: u32, db: f32, b: u32) -> bool {
    if (da != db) {
        return nearer(da, db);
    }
    return before(list_nodes[a], list_nodes[b]);
}

@fragment
fn fs_exact(@builtin(position) pos: vec4<f32>) -> @location(0) vec4<f32> {
    let head = list_heads[u32(pos.y) * resolve.width + u32(pos.x)];
    if (head == 0u) {
        discard;
    }
    // gather the list sorted (insertion as it is walked), depths in registers
    var depths: array<f32, MAX_SORTED>;
    var order: array<u32, MAX_SORTED>;
    var n = 0u;
    for (var i = head; i != 0u; i = list_nodes[i - 1u].next) {
        if (n < MAX_SORTED) {
            let d = list_nodes[i - 1u].depth;
            var j = n;
            while (j > 0u && before_at(d, i - 1u, depths[j - 1u], order[j - 1u])) {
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
            let f = list_nodes[order[i]].color;
            c += t * f.a * f.rgb;
            t *= 1.0 - f.a;
        }
    } else {
        var last = Node(vec4<f32>(0.0), 0.0, 0u, 0u, 0u);
        for (var step = 0u; step < n; step++) {  // next fragment after `last`, by walking
            var best = 0u;
            for (var i = head; i != 0u; i = list_nodes[i - 1u].next) {
                let cand = list_nodes[i - 1u];
                let after_last = step == 0u || before(last, cand);
                if (after_last && (best == 0u || before(cand, list_nodes[best - 1u]))) {
                    best = i;
                }
            }
            last = list_nodes[best - 1u];
            c += t * last.color.a * last.color.rgb;
            t *= 1.0 - last.color.a;
        }
    }
    return vec4<f32>(c, 1.0 - t);
}
