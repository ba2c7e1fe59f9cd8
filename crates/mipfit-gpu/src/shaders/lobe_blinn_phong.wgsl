// lobe_blinn_phong.wgsl — the specular lobe of the normalized Blinn-Phong model (US 7,973,799 B2
// eq. 5): `specular_lobe(scale, c, v) = scale · v · c^v` at c = N·H > 0, v = the texture's
// fourth lobe channel (for this model the power p itself).
//
// The exact mirror of `mipfit_core::model::BlinnPhong::specular_f32` (same operations in the
// same order: `scale * v * cos.powf(v)`), called by `shade` in brdf.wgsl with
// `scale = ks · k`. shaders.rs prepends the lobe file of the scene's model
// (`mipfit_render::render::Material::brdf`) before brdf.wgsl in every pass that shades.

fn specular_lobe(scale: f32, c: f32, v: f32) -> f32 {
    return scale * v * pow(c, v);
}
