// accumulate.wgsl — adds one reference sub-sample (a screen target whose depth test kept only
// the nearest surface) into the accumulator: a full-screen triangle (fullscreen.wgsl, prepended), additive blending.
//
// Blending the sub-sample pass itself into the accumulator would add every fragment that
// passes the depth test at the time it arrives, farther surfaces drawn first included; the
// separate pass adds only what is visible, with the CPU's tie rule.

@group(0) @binding(0) var sub_sample: texture_2d<f32>;

@fragment
fn fs_main(@builtin(position) pos: vec4<f32>) -> @location(0) vec4<f32> {
    return textureLoad(sub_sample, vec2<i32>(pos.xy), 0);
}
