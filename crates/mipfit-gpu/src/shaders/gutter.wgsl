// gutter.wgsl — fills the lit texture's uncovered texels (crates/mipfit-render/src/tsl.rs step 3)
// with a jump flood (Rong & Tan 2006, "Jump flooding in GPU with applications to Voronoi
// diagram and distance transform").
//
// Seeds are the covered texels (value ≥ 0; the lighting pass clears to −1). The metric is the
// CPU's: the 4-neighbourhood (Manhattan) distance on the torus (REPEAT on both axes); ties go to
// the lower seed index. `jfa_init` makes every covered texel its own seed and counts them,
// `jfa_step` runs with steps 2^⌈log2 max(w,h)⌉⁻¹ … 2, 1 and one more 1 ("JFA+1"), and
// `jfa_resolve` writes every texel of level m: its own value when covered, the value of its
// seed otherwise, 0 when nothing at all is covered (the CPU leaves zeros then).
//
// Difference from the CPU (breadth-first search in scan order): the CPU picks *a* texel at the
// least Manhattan distance by queue order; JFA picks the lowest-index seed among those it has
// seen, and JFA can (rarely) miss the exact nearest seed. Every texel is filled either way, and
// texels next to covered ones (the ones bilinear filtering reads) agree.

struct JfaUniforms {
    size: vec2<u32>,
    // This dispatch's step k reduced modulo the size on each axis (k can exceed a small side).
    step: vec2<u32>,
}

struct Counters {
    fragments: atomic<u32>,
    covered: atomic<u32>,
}

// Seeds are packed texel coordinates, x | y << 16 (sides ≤ 65535): no integer division, which
// software rasterizers such as llvmpipe run one lane at a time.
const NONE: u32 = 0xffffffffu;

@group(0) @binding(0) var<uniform> jfa: JfaUniforms;
@group(0) @binding(1) var<storage, read> seeds_in: array<u32>;
@group(0) @binding(2) var<storage, read_write> seeds_out: array<u32>;
@group(0) @binding(3) var<storage, read_write> values: array<f32>;
@group(0) @binding(4) var<storage, read_write> counters: Counters;
@group(1) @binding(0) var lit_in: texture_2d<f32>;
@group(1) @binding(1) var lit_out: texture_storage_2d<r32float, write>;

var<workgroup> covered_here: atomic<u32>;

fn unpack(s: u32) -> vec2<u32> {
    return vec2<u32>(s & 0xffffu, s >> 16u);
}

fn index_of(p: vec2<u32>) -> u32 {
    return p.y * jfa.size.x + p.x;
}

// 4-neighbourhood (Manhattan) distance on the torus.
fn torus_distance(a: vec2<u32>, b: vec2<u32>) -> u32 {
    let d = max(a, b) - min(a, b);
    return min(d.x, jfa.size.x - d.x) + min(d.y, jfa.size.y - d.y);
}

// (x + o) mod n for x < n, o < n.
fn wrap_add(x: u32, o: u32, n: u32) -> u32 {
    let y = x + o;
    return select(y, y - n, y >= n);
}

@compute @workgroup_size(16, 16)
fn jfa_init(@builtin(global_invocation_id) id: vec3<u32>, @builtin(local_invocation_index) li: u32) {
    if li == 0u {
        atomicStore(&covered_here, 0u);
    }
    workgroupBarrier();
    if id.x < jfa.size.x && id.y < jfa.size.y {
        let i = index_of(id.xy);
        let v = textureLoad(lit_in, vec2<i32>(id.xy), 0).x;
        values[i] = v;
        if v >= 0.0 {
            seeds_out[i] = id.x | (id.y << 16u);
            atomicAdd(&covered_here, 1u);
        } else {
            seeds_out[i] = NONE;
        }
    }
    workgroupBarrier();
    if li == 0u {
        atomicAdd(&counters.covered, atomicLoad(&covered_here));
    }
}

@compute @workgroup_size(16, 16)
fn jfa_step(@builtin(global_invocation_id) id: vec3<u32>) {
    if id.x >= jfa.size.x || id.y >= jfa.size.y {
        return;
    }
    let p = id.xy;
    var best = seeds_in[index_of(p)];
    var best_d = NONE;
    var best_i = NONE;
    if best != NONE {
        best_d = torus_distance(p, unpack(best));
        best_i = index_of(unpack(best));
    }
    // −k, 0, +k on each axis, as additions modulo the size.
    let xs = array<u32, 3>(wrap_add(p.x, jfa.size.x - jfa.step.x, jfa.size.x), p.x, wrap_add(p.x, jfa.step.x, jfa.size.x));
    let ys = array<u32, 3>(wrap_add(p.y, jfa.size.y - jfa.step.y, jfa.size.y), p.y, wrap_add(p.y, jfa.step.y, jfa.size.y));
    for (var j = 0u; j < 3u; j++) {
        for (var i = 0u; i < 3u; i++) {
            let s = seeds_in[index_of(vec2<u32>(xs[i], ys[j]))];
            if s != NONE {
                let q = unpack(s);
                let d = torus_distance(p, q);
                let qi = index_of(q);
                if d < best_d || (d == best_d && qi < best_i) {
                    best = s;
                    best_d = d;
                    best_i = qi;
                }
            }
        }
    }
    seeds_out[index_of(p)] = best;
}

@compute @workgroup_size(16, 16)
fn jfa_resolve(@builtin(global_invocation_id) id: vec3<u32>) {
    if id.x >= jfa.size.x || id.y >= jfa.size.y {
        return;
    }
    let s = seeds_in[index_of(id.xy)];
    var v = 0.0;
    if s != NONE {
        v = values[index_of(unpack(s))];
    }
    textureStore(lit_out, vec2<i32>(id.xy), vec4<f32>(v, 0.0, 0.0, 0.0));
}
