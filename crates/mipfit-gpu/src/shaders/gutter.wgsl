// gutter.wgsl — fills the lit texture's uncovered texels (crates/mipfit-render/src/tsl.rs step 3)
// with a jump flood (Rong & Tan 2006, "Jump flooding in GPU with applications to Voronoi
// diagram and distance transform").
//
// Seeds are the covered texels (value ≥ 0; the lighting pass clears to −1). The metric is the
// CPU's: the 4-neighbourhood (Manhattan) distance on the torus (REPEAT on both axes); ties go to
// the lower seed index. `jfa_init` writes seed = own index for covered texels and counts them,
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
    step: u32,
    _pad: u32,
}

struct Counters {
    fragments: atomic<u32>,
    covered: atomic<u32>,
}

const NONE: u32 = 0xffffffffu;

@group(0) @binding(0) var<uniform> jfa: JfaUniforms;
@group(0) @binding(1) var<storage, read> seeds_in: array<u32>;
@group(0) @binding(2) var<storage, read_write> seeds_out: array<u32>;
@group(0) @binding(3) var<storage, read_write> values: array<f32>;
@group(0) @binding(4) var<storage, read_write> counters: Counters;
@group(1) @binding(0) var lit_in: texture_2d<f32>;
@group(1) @binding(1) var lit_out: texture_storage_2d<r32float, write>;

fn torus_distance(a: u32, b: u32) -> u32 {
    let w = jfa.size.x;
    let h = jfa.size.y;
    let dx = max(a % w, b % w) - min(a % w, b % w);
    let dy = max(a / w, b / w) - min(a / w, b / w);
    return min(dx, w - dx) + min(dy, h - dy);
}

@compute @workgroup_size(8, 8)
fn jfa_init(@builtin(global_invocation_id) id: vec3<u32>) {
    if id.x >= jfa.size.x || id.y >= jfa.size.y {
        return;
    }
    let i = id.y * jfa.size.x + id.x;
    let v = textureLoad(lit_in, vec2<i32>(id.xy), 0).x;
    values[i] = v;
    if v >= 0.0 {
        seeds_out[i] = i;
        atomicAdd(&counters.covered, 1u);
    } else {
        seeds_out[i] = NONE;
    }
}

@compute @workgroup_size(8, 8)
fn jfa_step(@builtin(global_invocation_id) id: vec3<u32>) {
    if id.x >= jfa.size.x || id.y >= jfa.size.y {
        return;
    }
    let w = i32(jfa.size.x);
    let h = i32(jfa.size.y);
    let i = id.y * jfa.size.x + id.x;
    var best = seeds_in[i];
    var best_d = select(torus_distance(i, best), NONE, best == NONE);
    let k = i32(jfa.step);
    for (var dy = -1; dy <= 1; dy++) {
        for (var dx = -1; dx <= 1; dx++) {
            let x = (((i32(id.x) + dx * k) % w) + w) % w;
            let y = (((i32(id.y) + dy * k) % h) + h) % h;
            let s = seeds_in[u32(y * w + x)];
            if s != NONE {
                let d = torus_distance(i, s);
                if d < best_d || (d == best_d && s < best) {
                    best = s;
                    best_d = d;
                }
            }
        }
    }
    seeds_out[i] = best;
}

@compute @workgroup_size(8, 8)
fn jfa_resolve(@builtin(global_invocation_id) id: vec3<u32>) {
    if id.x >= jfa.size.x || id.y >= jfa.size.y {
        return;
    }
    let i = id.y * jfa.size.x + id.x;
    let s = seeds_in[i];
    var v = 0.0;
    if s != NONE {
        v = values[s];
    }
    textureStore(lit_out, vec2<i32>(id.xy), vec4<f32>(v, 0.0, 0.0, 0.0));
}
