// lobe_ggx.wgsl — the specular lobe of the GGX (Trowbridge–Reitz) model (Walter et al. 2007
// eq. 33; SPEC §7): `specular_lobe(scale, c, v) = scale · D(c; α = v²)` at c = N·H > 0,
// D = α² / (π (c² (α² − 1) + 1)²), v = the texture's fourth lobe channel (for this model the
// perceptual roughness ρ, α = ρ²).
//
// The exact mirror of `mipfit_core::model::Ggx::specular_f32` (same operations in the same
// order), called by `shade` in brdf.wgsl with `scale = ks · k`.

fn specular_lobe(scale: f32, c: f32, v: f32) -> f32 {
    let a2 = v * v * v * v;
    let d = c * c * (a2 - 1.0) + 1.0;
    return scale * a2 / (3.14159265358979323846 * d * d);
}
