// tsl_lighting.wgsl — the texture-space lighting pass (US 7,973,799 B2 FIG. 3 block 12, FIG. 5
// step 33; crates/mipfit-render/src/tsl.rs steps 1–2). Prepended with the lobe file
// (lobe_<model>.wgsl), brdf.wgsl and mesh_vertex.wgsl (shaders.rs).
//
// The render target is the lit texture's level m (w_m × h_m texels, R32Float, cleared to −1 =
// "not covered"). The vertex shader puts each vertex at its texture coordinate,
// x = 2u − 1, y = 1 − 2v, so that framebuffer texel (x, y) is UV texel (x, y) of level m and
// fragments sit at texel centres. Instance i adds the integer UV offset
// `offset_origin + (i mod instances_x, i div instances_x)`: coordinates outside [0, 1) wrap like
// the CPU's REPEAT. Depth is the view depth of the surface point, mapped affinely into [0, 1]
// (`(depth − depth_near) · depth_scale`), with a `Less` test: where UV islands overlap, the
// point nearer the camera wins and ties go to the earlier triangle, as on the CPU.
//
// Each fragment counts itself (`counters.fragments`): fragments − covered texels is the number
// of overlapping coverages (tsl.rs `overlapping_texels`). The shader writes storage, so early
// depth tests are off and every rasterized fragment runs and counts.

struct TslUniforms {
    // Row z of the world-to-view transform: view depth = −(dot(view_z.xyz, p) + view_z.w).
    view_z: vec4<f32>,
    eye: vec3<f32>,
    kd: f32,
    ks: f32,
    light_count: u32,
    // The level m whose lobes are shaded (and whose size the target has).
    level: u32,
    instances_x: u32,
    offset_origin: vec2<i32>,
    depth_near: f32,
    depth_scale: f32,
    // Schlick's F0 of the Cook–Torrance models (shading.rs `Surface::f0`).
    f0: f32,
    // As view.wgsl's: the material's appearance, and whether kd comes from it.
    appearance: u32,
    kd_from_base: u32,
    _pad0: f32,
}

struct Counters {
    fragments: atomic<u32>,
    covered: atomic<u32>,
}

@group(0) @binding(0) var<uniform> tsl: TslUniforms;
@group(0) @binding(2) var<storage, read_write> counters: Counters;
@group(1) @binding(0) var lobe_a: texture_2d<f32>;
@group(1) @binding(1) var lobe_p: texture_2d<f32>;
// The material's appearance [Y, metallic], the lobes' levels (1×1 and unread without one).
@group(1) @binding(4) var appearance_tex: texture_2d<f32>;
// The chain's anisotropy (d_x, d_y, s, 0), the lobes' levels; 1×1 zero and unread for an
// isotropic chain (read only where it has as many levels as the lobes: an isotropic chain of
// one 1×1 level reads the zero texel, s = 0, which is isotropic too).
@group(1) @binding(5) var aniso_tex: texture_2d<f32>;

struct VsOut {
    @builtin(position) clip: vec4<f32>,
    @location(0) @interpolate(linear) world: vec3<f32>,
    @location(1) @interpolate(linear) normal: vec3<f32>,
    @location(2) @interpolate(linear) tangent: vec4<f32>,
}

@vertex
fn vs_main(v: VertexIn, @builtin(instance_index) instance: u32) -> VsOut {
    let offset = tsl.offset_origin + vec2<i32>(i32(instance % tsl.instances_x), i32(instance / tsl.instances_x));
    let uv = v.uv + vec2<f32>(offset);
    let depth = -(dot(tsl.view_z.xyz, v.position) + tsl.view_z.w);
    var out: VsOut;
    out.clip = vec4<f32>(2.0 * uv.x - 1.0, 1.0 - 2.0 * uv.y, clamp((depth - tsl.depth_near) * tsl.depth_scale, 0.0, 1.0), 1.0);
    out.world = v.position;
    out.normal = v.normal;
    out.tangent = v.tangent;
    return out;
}

@fragment
fn fs_main(in: VsOut) -> @location(0) f32 {
    atomicAdd(&counters.fragments, 1u);
    // Point sampling of level m: the lobe of this very texel.
    let texel = vec2<i32>(floor(in.clip.xy));
    let a = textureLoad(lobe_a, texel, i32(tsl.level));
    let p = textureLoad(lobe_p, texel, i32(tsl.level)).x;
    var an = vec3<f32>(0.0);
    if textureNumLevels(aniso_tex) == textureNumLevels(lobe_a) {
        an = textureLoad(aniso_tex, texel, i32(tsl.level)).xyz;
    }
    // The surface of the same texel (tsl.rs `CoverShader::shade`).
    var look = vec2<f32>(0.0);
    if tsl.appearance != 0u {
        look = textureLoad(appearance_tex, texel, i32(tsl.level)).xy;
    }
    let s = surface_kd_f0(look, tsl.kd, tsl.f0, tsl.appearance, tsl.kd_from_base);
    let frame = make_frame(in.normal, in.tangent.xyz, in.tangent.w);
    return shade_point(Lobe(a.xyz, a.w, p, an), frame, in.world, tsl.eye, tsl.light_count, s.x, tsl.ks, s.y);
}
