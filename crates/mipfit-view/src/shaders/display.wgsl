// display.wgsl — the viewer's present pass (present.rs): a full-screen triangle
// (mipfit-gpu's fullscreen.wgsl, prepended) that copies the linear radiance of the renderer's
// screen target (r channel, scaled by `scale`: `FrameTarget::radiance_scale`, 1/spp for the
// reference) to the sRGB swapchain image, which encodes it.

struct DisplayUniforms {
    scale: f32,
    _pad0: f32,
    _pad1: f32,
    _pad2: f32,
}

@group(0) @binding(0) var<uniform> display: DisplayUniforms;
@group(0) @binding(1) var radiance: texture_2d<f32>;

@fragment
fn fs_main(@builtin(position) pos: vec4<f32>) -> @location(0) vec4<f32> {
    let v = textureLoad(radiance, vec2<i32>(pos.xy), 0).x * display.scale;
    return vec4<f32>(v, v, v, 1.0);
}
