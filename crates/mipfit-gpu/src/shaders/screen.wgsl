// screen.wgsl — the screen passes (crates/mipfit-render/src/render.rs): `fs_direct` for
// screen-linear and screen-fitted (the lobe chain sampled with hardware trilinear or
// anisotropic filtering, shaded once per pixel, n renormalized in `shade`), `fs_tsl` for tsl
// and tsl-full (the lit chain sampled; its sampler has lod_min_clamp = m), `fs_feedback` for the
// feedback level rule (λ only). Prepended with the lobe file (lobe_<model>.wgsl), brdf.wgsl,
// mesh_vertex.wgsl and view.wgsl (shaders.rs).
//
// Output (Rgba32Float): r = radiance, g = 1 where the mesh covers the pixel centre, b = the
// clamped λ of `lod_of` (for FrameStats::finest_level_read / lambda_read_min).
//
// The lobe chain is two textures read with the same sampler at the same coordinates:
// `lobe_a` = (nx, ny, nz, k) in Rgba32Float, `lobe_p` = p in R32Float, so all five components
// are filtered with the same weights, as the CPU filters `[nx, ny, nz, k, p]`; a third,
// `aniso_tex` = (d_x, d_y, s, 0) in Rgba32Float, read with them, carries the anisotropy of a GGX
// chain (all zero, 1×1, for an isotropic chain: s = 0 shades isotropically), so the CPU's
// eight channels `[nx, ny, nz, k, p, d_x, d_y, s]` all get the same weights.

@group(1) @binding(0) var lobe_a: texture_2d<f32>;
@group(1) @binding(1) var lobe_p: texture_2d<f32>;
@group(1) @binding(2) var lit: texture_2d<f32>;
@group(1) @binding(3) var samp: sampler;
// The material's appearance [Y, metallic] (fs_direct), the lobes' levels, sampled with the same
// sampler at the same coordinates (render.rs `Material::surface_at`); 1×1 without one.
@group(1) @binding(4) var appearance_tex: texture_2d<f32>;
// The chain's anisotropy (d_x, d_y, s, 0), the lobes' levels; 1×1 zero for an isotropic chain.
@group(1) @binding(5) var aniso_tex: texture_2d<f32>;

@fragment
fn fs_direct(in: VsOut) -> @location(0) vec4<f32> {
    let lambda = lod_of(dpdx(in.uv), dpdy(in.uv));
    let a = textureSample(lobe_a, samp, in.uv);
    let p = textureSample(lobe_p, samp, in.uv).x;
    let an = textureSample(aniso_tex, samp, in.uv).xyz;
    let look = textureSample(appearance_tex, samp, in.uv).xy;
    let s = surface_kd_f0(look, view.kd, view.f0, view.appearance, view.kd_from_base);
    let frame = make_frame(in.normal, in.tangent.xyz, in.tangent.w);
    let v = shade_point(Lobe(a.xyz, a.w, p, an), frame, in.world, view.eye, view.light_count, s.x, view.ks, s.y);
    return vec4<f32>(v, 1.0, lambda, 0.0);
}

@fragment
fn fs_tsl(in: VsOut) -> @location(0) vec4<f32> {
    let lambda = lod_of(dpdx(in.uv), dpdy(in.uv));
    let v = textureSample(lit, samp, in.uv).x;
    return vec4<f32>(v, 1.0, lambda, 0.0);
}

// The feedback level rule's pre-pass (mipfit_render::level::LevelRule::Feedback): only the
// visibility and the unclamped λ of every covered pixel centre, reduced by feedback.wgsl.
@fragment
fn fs_feedback(in: VsOut) -> @location(0) vec4<f32> {
    return vec4<f32>(0.0, 1.0, lod_unclamped(dpdx(in.uv), dpdy(in.uv)), 0.0);
}
