// mipgen.wgsl — one box-filtered level of the lit texture's MIP chain (US 7,973,799 B2 FIG. 5
// step 34; crates/mipfit-render/src/texture.rs `MipChain::box_filtered`).
//
// Coarse texel (x, y) = Σ_j Σ_i wy_j · wx_i · fine(fx_i, fy_j), with the per-axis overlap
// weights of `mipfit_core::chain::axis_weights` (exact fractional coverage of the level-0
// footprints, SPEC §3), uploaded as a compressed-row table: `ranges[c] = (first tap, tap count)`
// for coarse column c (entries 0 … w_c − 1) and row c (entries w_c … w_c + h_c − 1), `taps[t] =
// (fine index, weight)`. For power-of-two sizes every coarse texel has two taps of weight ½ per
// axis: the 2×2 mean.

struct MipUniforms {
    coarse_size: vec2<u32>,
    _pad: vec2<u32>,
}

struct Tap {
    index: u32,
    weight: f32,
}

@group(0) @binding(0) var<uniform> mip: MipUniforms;
@group(0) @binding(1) var<storage, read> ranges: array<vec2<u32>>;
@group(0) @binding(2) var<storage, read> taps: array<Tap>;
@group(0) @binding(3) var fine: texture_2d<f32>;
@group(0) @binding(4) var coarse: texture_storage_2d<r32float, write>;

@compute @workgroup_size(8, 8)
fn main(@builtin(global_invocation_id) id: vec3<u32>) {
    if id.x >= mip.coarse_size.x || id.y >= mip.coarse_size.y {
        return;
    }
    let rx = ranges[id.x];
    let ry = ranges[mip.coarse_size.x + id.y];
    var acc = 0.0;
    for (var j = 0u; j < ry.y; j++) {
        let ty = taps[ry.x + j];
        var row = 0.0;
        for (var i = 0u; i < rx.y; i++) {
            let tx = taps[rx.x + i];
            row += tx.weight * textureLoad(fine, vec2<u32>(tx.index, ty.index), 0).x;
        }
        acc += ty.weight * row;
    }
    textureStore(coarse, vec2<i32>(id.xy), vec4<f32>(acc, 0.0, 0.0, 0.0));
}
