// brdf.wgsl — the BRDF of US 7,973,799 B2 eq. 5 and the surface frame it is evaluated in.
//
// Mirrors crates/mipfit-render/src/shading.rs line for line (`shade`, `shade_point`,
// `Frame::new`) and glam's `normalize_or` / `any_orthonormal_vector`; prepended to every pass
// that shades (tsl_lighting.wgsl, screen.wgsl, reference.wgsl) by string concatenation, after
// the lobe file of the scene's model (`lobe_<model>.wgsl`, chosen in shaders.rs), which defines
// `specular_lobe(scale, c, v)` (the model's `Brdf::specular_f32`) and
// `specular_shade(scale, n_dot_h, n_dot_l, n_dot_v, v_dot_h, v, f0)` (its
// `Brdf::shade_specular_f32`: eq. 5 for Blinn-Phong, Cook–Torrance for GGX). The model's texel
// file follows it (brdf_aniso.wgsl for GGX, brdf_iso.wgsl otherwise): its `shade_texel`, which
// `shade_point` calls, is shading.rs `shade_texel` (anisotropic GGX texels: `shade_aniso`).
//
// Every pass that includes this file binds the scene's lights at @group(0) @binding(1): one
// vec4 per directional light, xyz = unit world direction towards the light, w = intensity.
//
// Known difference: `f32::signum(-0.0)` is −1 in Rust and +1 here (`n.z >= 0.0`); it only
// matters for a normal with z = −0.0 and a degenerate tangent.

@group(0) @binding(1) var<storage, read> lights: array<vec4<f32>>;

const FLT_MAX: f32 = 3.40282347e38;

// glam `Vec3::normalize_or`: `v · (1/|v|)` when `1/|v|` is finite and > 0, else `fallback`.
fn normalize_or(v: vec3<f32>, fallback: vec3<f32>) -> vec3<f32> {
    let len = length(v);
    if len > 0.0 && len <= FLT_MAX {
        let rcp = 1.0 / len;
        if rcp <= FLT_MAX && rcp > 0.0 {
            return v * rcp;
        }
    }
    return fallback;
}

// glam `Vec3::any_orthonormal_vector` (Duff et al. 2017, "Building an orthonormal basis, revisited").
fn any_orthonormal_vector(n: vec3<f32>) -> vec3<f32> {
    let s = select(-1.0, 1.0, n.z >= 0.0);
    let a = -1.0 / (s + n.z);
    let b = n.x * n.y * a;
    return vec3<f32>(b, s + n.y * n.y * a, -n.y);
}

// An orthonormal tangent frame (shading.rs `Frame`).
struct SurfaceFrame {
    t: vec3<f32>,
    b: vec3<f32>,
    n: vec3<f32>,
}

// `Frame::new`: Gram-Schmidt from the interpolated normal, tangent and bitangent sign (B = w N×T).
fn make_frame(normal: vec3<f32>, tangent: vec3<f32>, sign: f32) -> SurfaceFrame {
    let n = normalize_or(normal, vec3<f32>(0.0, 0.0, 1.0));
    let t = normalize_or(tangent - n * dot(n, tangent), any_orthonormal_vector(n));
    let b = cross(n, t) * select(1.0, -1.0, sign < 0.0);
    return SurfaceFrame(t, b, n);
}

// `Frame::to_tangent`.
fn to_tangent(f: SurfaceFrame, d: vec3<f32>) -> vec3<f32> {
    return vec3<f32>(dot(d, f.t), dot(d, f.b), dot(d, f.n));
}

// One lobe texel `[nx, ny, nz, k, p, d_x, d_y, s]` (n not necessarily unit; p = the model's
// texture value of the shape, `Brdf::texture_value`: for Blinn-Phong the power; aniso = the
// direction and strength of an anisotropic GGX lobe, (0, 0, 0) or (1, 0, 0) when isotropic).
struct Lobe {
    n: vec3<f32>,
    k: f32,
    p: f32,
    aniso: vec3<f32>,
}

// `shade`, for tangent-space unit light `l` and view `v`:
// E · (kd · max(0, N·L) + specular_shade(ks · k, N·H, N·L, N·V, V·H, p, f0))
// (Blinn-Phong, eq. 5: ks · k p max(0, N·H)^p; GGX: Cook–Torrance),
// nothing from below the horizon (L_z ≤ 0), no specular for V_z ≤ 0 or N·H ≤ 0.
fn shade(texel: Lobe, l: vec3<f32>, v: vec3<f32>, intensity: f32, kd: f32, ks: f32, f0: f32) -> f32 {
    if l.z <= 0.0 {
        return 0.0;
    }
    let n = normalize_or(texel.n, vec3<f32>(0.0, 0.0, 1.0));
    let diffuse = kd * max(dot(n, l), 0.0);
    var specular = 0.0;
    if v.z > 0.0 {
        let h = normalize_or(l + v, vec3<f32>(0.0));
        let c = dot(n, h);
        if c > 0.0 {
            specular = specular_shade(ks * texel.k, c, dot(n, l), dot(n, v), dot(v, h), texel.p, f0);
        }
    }
    return intensity * (diffuse + specular);
}

// appearance.rs `Appearance::surface`: (kd, f0) at one texel [Y, metallic] of the material's
// appearance, kd = (1 − m) Y (the scene's kd unless `kd_from_base`), f0 = (1 − m) f0 + m Y;
// the scene's kd and f0 where the material has none (`appearance` 0).
fn surface_kd_f0(texel: vec2<f32>, kd: f32, f0: f32, appearance: u32, kd_from_base: u32) -> vec2<f32> {
    if appearance == 0u {
        return vec2<f32>(kd, f0);
    }
    let y = texel.x;
    let m = texel.y;
    let d = select(kd, (1.0 - m) * y, kd_from_base != 0u);
    return vec2<f32>(d, (1.0 - m) * f0 + m * y);
}

// `shade_point`: all lights at a point with frame `frame`, world position `pos`, seen from `eye`
// (each light: the texel file's `shade_texel`).
fn shade_point(texel: Lobe, frame: SurfaceFrame, pos: vec3<f32>, eye: vec3<f32>, light_count: u32, kd: f32, ks: f32, f0: f32) -> f32 {
    let v = to_tangent(frame, normalize_or(eye - pos, frame.n));
    var out = 0.0;
    for (var i = 0u; i < light_count; i++) {
        let light = lights[i];
        out += shade_texel(texel, to_tangent(frame, light.xyz), v, light.w, kd, ks, f0);
    }
    return out;
}
