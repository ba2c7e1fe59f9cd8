// feedback.wgsl — the minimum λ over the covered pixels of the feedback pre-pass
// (screen.wgsl `fs_feedback`: g = coverage, b = unclamped λ), for the feedback level rule
// (mipfit_render::level::LevelRule::Feedback: m = ⌊min λ − ε⌋).
//
// λ is reduced as an order-preserving u32 (`ordered`: sign bit flipped for positive floats,
// all bits for negative ones) with atomicMin, per workgroup then once per workgroup globally.
// NaN λ is skipped. The host clears `result` to 0xffffffff (= +∞ once decoded: nothing seen).

@group(0) @binding(0) var target_tex: texture_2d<f32>;
@group(0) @binding(1) var<storage, read_write> result: atomic<u32>;

var<workgroup> local_min: atomic<u32>;

fn ordered(x: f32) -> u32 {
    let b = bitcast<u32>(x);
    return select(b | 0x80000000u, ~b, (b & 0x80000000u) != 0u);
}

@compute @workgroup_size(8, 8)
fn main(@builtin(global_invocation_id) id: vec3<u32>, @builtin(local_invocation_index) li: u32) {
    if li == 0u {
        atomicStore(&local_min, 0xffffffffu);
    }
    workgroupBarrier();
    let size = textureDimensions(target_tex, 0);
    if id.x < size.x && id.y < size.y {
        let t = textureLoad(target_tex, vec2<i32>(id.xy), 0);
        if t.g > 0.5 && t.b == t.b {
            atomicMin(&local_min, ordered(t.b));
        }
    }
    workgroupBarrier();
    if li == 0u {
        atomicMin(&result, atomicLoad(&local_min));
    }
}
