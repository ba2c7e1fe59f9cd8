// lobe_ggx.wgsl — the specular lobe of the GGX (Trowbridge–Reitz) model (Walter et al. 2007
// eq. 33; SPEC §7): `specular_lobe(scale, c, v) = scale · D(c; α = v²)` at c = N·H > 0,
// D = α² / (π (c² (α² − 1) + 1)²), v = the texture's fourth lobe channel (for this model the
// perceptual roughness ρ, α = ρ²).
//
// The exact mirror of `mipfit_core::model::Ggx::specular_f32` (same operations in the same
// order). `specular_shade`, which `shade` in brdf.wgsl calls with `scale = ks · k`, is
// Cook–Torrance (SPEC §7), the mirror of `Ggx::shade_specular_f32`; `specular_shade_aniso`,
// which `shade_aniso` in brdf_aniso.wgsl calls, is its anisotropic form, the mirror of
// `mipfit_core::model::ggx::shade_specular_aniso_f32`.

fn specular_lobe(scale: f32, c: f32, v: f32) -> f32 {
    let a2 = v * v * v * v;
    let d = c * c * (a2 - 1.0) + 1.0;
    return scale * a2 / (3.14159265358979323846 * d * d);
}

// `Ggx::shade_specular_f32`: Cook–Torrance times N·L,
//   scale · D(N·H; α) · Vis · F(V·H) · N·L, α = v²,
//   D   = α² / (π ((N·H)² (α² − 1) + 1)²)                       (Walter et al. 2007 eq. 33)
//   Vis = G₂ / (4 (N·L)(N·V))
//       = 0.5 / (N·L sqrt((N·V)² (1 − α²) + α²) + N·V sqrt((N·L)² (1 − α²) + α²))
//         height-correlated Smith G₂ of GGX (Heitz 2014 eq. 99), visibility form of Karis 2013
//   F   = F0 + (1 − F0) (1 − V·H)⁵, V·H clamped to [0, 1]        (Schlick 1994 eq. 15)
// 0 where N·L ≤ 0 or N·V ≤ 0. Same operations in the same order as the Rust.
fn specular_shade(scale: f32, n_dot_h: f32, n_dot_l: f32, n_dot_v: f32, v_dot_h: f32, v: f32, f0: f32) -> f32 {
    if n_dot_l <= 0.0 || n_dot_v <= 0.0 {
        return 0.0;
    }
    let a2 = v * v * v * v;
    let d = n_dot_h * n_dot_h * (a2 - 1.0) + 1.0;
    let ndf = a2 / (3.14159265358979323846 * d * d);
    let g_v = n_dot_l * sqrt(n_dot_v * n_dot_v * (1.0 - a2) + a2);
    let g_l = n_dot_v * sqrt(n_dot_l * n_dot_l * (1.0 - a2) + a2);
    let vis = 0.5 / (g_v + g_l);
    let m = 1.0 - clamp(v_dot_h, 0.0, 1.0);
    let m2 = m * m;
    let fresnel = f0 + (1.0 - f0) * (m2 * m2 * m);
    return scale * ndf * vis * fresnel * n_dot_l;
}

// `ggx::shade_specular_aniso_f32`: the anisotropic lobe of KHR_materials_anisotropy (SPEC §7)
// in the texel's frame (t, b, n): `h`, `l`, `v` are (t·x, b·x, n·x),
//   scale · D · Vis · F(V·H) · N·L, α_b = ρ², α_t = mix(α_b, 1, s²),
//   D   = 1 / (π α_t α_b ((H·t/α_t)² + (H·b/α_b)² + (H·n)²)²)
//   Vis = 0.5 / (N·L |(α_t T·V, α_b B·V, N·V)| + N·V |(α_t T·L, α_b B·L, N·L)|)
//         (height-correlated Smith with the projected roughness, Heitz 2014 eq. 99)
//   F   = F0 + (1 − F0) (1 − V·H)⁵, V·H clamped to [0, 1]
// 0 where N·L ≤ 0, N·V ≤ 0 or N·H ≤ 0. Same operations in the same order as the Rust (the
// lengths written out, not `length`).
fn specular_shade_aniso(scale: f32, h: vec3<f32>, l: vec3<f32>, v: vec3<f32>, v_dot_h: f32, rho: f32, strength: f32, f0: f32) -> f32 {
    let n_dot_l = l.z;
    let n_dot_v = v.z;
    if n_dot_l <= 0.0 || n_dot_v <= 0.0 || h.z <= 0.0 {
        return 0.0;
    }
    let ab = rho * rho;
    let at = ab + (1.0 - ab) * strength * strength;
    let x = h.x / at;
    let y = h.y / ab;
    let q = x * x + y * y + h.z * h.z;
    let ndf = 1.0 / (3.14159265358979323846 * at * ab * q * q);
    let vt = at * v.x;
    let vb = ab * v.y;
    let g_v = n_dot_l * sqrt(vt * vt + vb * vb + n_dot_v * n_dot_v);
    let lt = at * l.x;
    let lb = ab * l.y;
    let g_l = n_dot_v * sqrt(lt * lt + lb * lb + n_dot_l * n_dot_l);
    let vis = 0.5 / (g_v + g_l);
    let m = 1.0 - clamp(v_dot_h, 0.0, 1.0);
    let m2 = m * m;
    let fresnel = f0 + (1.0 - f0) * (m2 * m2 * m);
    return scale * ndf * vis * fresnel * n_dot_l;
}
