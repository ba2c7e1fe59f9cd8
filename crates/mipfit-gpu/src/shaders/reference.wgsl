// reference.wgsl — one sub-sample of the reference (eq. 1; crates/mipfit-render/src/render.rs
// `render_reference`). Prepended with the lobe file (lobe_<model>.wgsl), brdf.wgsl,
// mesh_vertex.wgsl and view.wgsl (shaders.rs).
//
// The pass runs once per offset of `mipfit_render::render::stratified_pattern`, with the
// projection jittered so that the pixel centre lands where the CPU puts that sub-sample. Each
// fragment shades the four level-0 lobes bilinear filtering would read (texture.rs
// `bilinear_taps`: fetched with textureLoad, REPEAT, taps of weight 0 skipped) and returns
// their weighted sum into a sub-sample target (r = radiance, g = 1 where the mesh is seen,
// b = BRDF taps evaluated), whose visible surface accumulate.wgsl then adds into the
// accumulator: r = Σ radiance, g = sub-samples that saw the mesh, b = taps. The host divides r
// by spp.

@group(1) @binding(0) var lobe_a: texture_2d<f32>;
@group(1) @binding(1) var lobe_p: texture_2d<f32>;
// The material's appearance [Y, metallic] at level 0 (1×1 and unread without one).
@group(1) @binding(4) var appearance_tex: texture_2d<f32>;
// The chain's anisotropy (d_x, d_y, s, 0) at level 0; 1×1 zero and unread for an isotropic
// chain (as in tsl_lighting.wgsl: read where it has the lobes' level count).
@group(1) @binding(5) var aniso_tex: texture_2d<f32>;

// n·⌊x/n⌋ subtracted in float (exact for |x| < 2^24), then one correction either way: integer
// `%` is scalar in software rasterizers such as llvmpipe.
fn wrap(x: i32, n: i32) -> i32 {
    let q = x - n * i32(floor(f32(x) / f32(n)));
    return select(select(q, q - n, q >= n), q + n, q < 0);
}

fn fetch(x: i32, y: i32, size: vec2<i32>) -> Lobe {
    let q = vec2<i32>(wrap(x, size.x), wrap(y, size.y));
    let a = textureLoad(lobe_a, q, 0);
    var an = vec3<f32>(0.0);
    if textureNumLevels(aniso_tex) == textureNumLevels(lobe_a) {
        an = textureLoad(aniso_tex, q, 0).xyz;
    }
    return Lobe(a.xyz, a.w, textureLoad(lobe_p, q, 0).x, an);
}

// The surface (kd, f0) of level-0 texel (x, y) (render.rs `Material::surface_of_texel`).
fn fetch_surface(x: i32, y: i32, size: vec2<i32>) -> vec2<f32> {
    var look = vec2<f32>(0.0);
    if view.appearance != 0u {
        look = textureLoad(appearance_tex, vec2<i32>(wrap(x, size.x), wrap(y, size.y)), 0).xy;
    }
    return surface_kd_f0(look, view.kd, view.f0, view.appearance, view.kd_from_base);
}

@fragment
fn fs_main(in: VsOut) -> @location(0) vec4<f32> {
    let size = vec2<i32>(textureDimensions(lobe_a, 0));
    let x = in.uv.x * f32(size.x) - 0.5;
    let y = in.uv.y * f32(size.y) - 0.5;
    let x0 = floor(x);
    let y0 = floor(y);
    let fx = x - x0;
    let fy = y - y0;
    let xi = i32(x0);
    let yi = i32(y0);
    let frame = make_frame(in.normal, in.tangent.xyz, in.tangent.w);
    let offsets = array<vec2<i32>, 4>(vec2<i32>(0, 0), vec2<i32>(1, 0), vec2<i32>(0, 1), vec2<i32>(1, 1));
    let weights = array<f32, 4>((1.0 - fx) * (1.0 - fy), fx * (1.0 - fy), (1.0 - fx) * fy, fx * fy);
    var sum = 0.0;
    var taps = 0.0;
    for (var k = 0; k < 4; k++) {
        let w = weights[k];
        if w > 0.0 {
            let t = fetch(xi + offsets[k].x, yi + offsets[k].y, size);
            let s = fetch_surface(xi + offsets[k].x, yi + offsets[k].y, size);
            sum += w * shade_point(t, frame, in.world, view.eye, view.light_count, s.x, view.ks, s.y);
            taps += 1.0;
        }
    }
    return vec4<f32>(sum, 1.0, taps, 0.0);
}
