// view.wgsl — the camera uniforms and the vertex shader of the screen passes (screen.wgsl,
// reference.wgsl), and the level of detail the screen sampler computes, for the frame
// statistics. Prepended after the lobe file, brdf.wgsl and mesh_vertex.wgsl.
//
// `clip_from_world` is mipfit-render's pinhole camera (camera.rs: x = cx + f X/z,
// y = cy − f Y/z, z = −Z) as a matrix, with reversed depth `near / z` (depth test `Greater`:
// larger 1/z wins, ties to the earlier triangle, as raster.rs). The reference pass jitters it
// by moving the principal point.

struct ViewUniforms {
    clip_from_world: mat4x4<f32>,
    eye: vec3<f32>,
    kd: f32,
    ks: f32,
    light_count: u32,
    // Level-0 size of the material (the LOD of both the lobe and the lit chains is taken on it).
    size0: vec2<f32>,
    // λ is clamped to [lod_min, lod_max]: the stored levels (m … last for the lit chain).
    lod_min: f32,
    lod_max: f32,
    // 1 for trilinear, N for anisotropic filtering with at most N samples.
    max_aniso: f32,
    // Schlick's F0 of the Cook–Torrance models (shading.rs `Surface::f0`).
    f0: f32,
    // 1 when the material has an appearance (appearance_tex: [Y, metallic], surface_kd_f0).
    appearance: u32,
    // 1 when kd comes from the base colour, 0 when the scene's kd wins.
    kd_from_base: u32,
    _pad0: u32,
    _pad1: u32,
}

@group(0) @binding(0) var<uniform> view: ViewUniforms;

struct VsOut {
    @builtin(position) clip: vec4<f32>,
    @location(0) world: vec3<f32>,
    @location(1) normal: vec3<f32>,
    @location(2) uv: vec2<f32>,
    @location(3) tangent: vec4<f32>,
}

@vertex
fn vs_main(v: VertexIn) -> VsOut {
    var out: VsOut;
    out.clip = view.clip_from_world * vec4<f32>(v.position, 1.0);
    out.world = v.position;
    out.normal = v.normal;
    out.uv = v.uv;
    out.tangent = v.tangent;
    return out;
}

// texture.rs `lod`: `lod_unclamped` is its λ, `lod_of` the λ after clamping. ρx = |∂(u·w0, v·h0)/∂x|, ρy likewise; trilinear λ = log2 ρmax, anisotropic
// η = min(ρmax/ρmin, N), λ = log2(ρmax/η); then clamped to the stored levels (NaN → lod_min).
// This is what the shader reports, not what the hardware computed (implementations may
// approximate ρ within the bounds Vulkan allows).
fn lod_unclamped(dx: vec2<f32>, dy: vec2<f32>) -> f32 {
    let rx = length(dx * view.size0);
    let ry = length(dy * view.size0);
    let rmax = max(rx, ry);
    let rmin = min(rx, ry);
    var eta = 1.0;
    if view.max_aniso > 1.0 {
        if rmin > 0.0 {
            eta = max(min(rmax / rmin, view.max_aniso), 1.0);
        } else if rmax > 0.0 {
            eta = view.max_aniso;
        }
    }
    return log2(rmax / eta);
}

fn lod_of(dx: vec2<f32>, dy: vec2<f32>) -> f32 {
    let lambda = lod_unclamped(dx, dy);
    if !(lambda >= view.lod_min) {
        return view.lod_min;
    }
    return min(lambda, view.lod_max);
}
