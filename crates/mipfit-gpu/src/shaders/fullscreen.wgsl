// fullscreen.wgsl — the vertex shader of the full-screen passes (accumulate.wgsl here, the
// viewer's display.wgsl in mipfit-view through `shaders::FULLSCREEN`): one triangle covering
// the target, from the vertex index alone.

@vertex
fn vs_main(@builtin(vertex_index) i: u32) -> @builtin(position) vec4<f32> {
    let x = f32((i << 1u) & 2u);
    let y = f32(i & 2u);
    return vec4<f32>(2.0 * x - 1.0, 1.0 - 2.0 * y, 0.0, 1.0);
}
