// lobe_blinn_phong.wgsl — the specular lobe of the normalized Blinn-Phong model (US 7,973,799 B2
// eq. 5): `specular_lobe(scale, c, v) = scale · v · c^v` at c = N·H > 0, v = the texture's
// fourth lobe channel (for this model the power p itself).
//
// The exact mirror of `mipfit_core::model::BlinnPhong::specular_f32` (same operations in the
// same order: `scale * v * cos.powf(v)`), called by `shade` in brdf.wgsl with
// `scale = ks · k`. `specular_shade` is the term `shade` adds: for this model the lobe itself
// (eq. 5; `LobeModel::shade_specular_f32`'s default, which BlinnPhong keeps), the cosines and
// `f0` unused. shaders.rs prepends the lobe file of the scene's model
// (`mipfit_render::render::Material::brdf`) before brdf.wgsl in every pass that shades.

fn specular_lobe(scale: f32, c: f32, v: f32) -> f32 {
    return scale * v * pow(c, v);
}

// `BlinnPhong::shade_specular_f32` (the trait's default): `specular_lobe(scale, n_dot_h, v)`.
fn specular_shade(scale: f32, n_dot_h: f32, n_dot_l: f32, n_dot_v: f32, v_dot_h: f32, v: f32, f0: f32) -> f32 {
    return specular_lobe(scale, n_dot_h, v);
}
