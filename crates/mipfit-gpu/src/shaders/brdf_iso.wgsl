// brdf_iso.wgsl — the texel dispatch of models whose lobes are isotropic (Blinn-Phong: only GGX
// has anisotropic lobes, `--lobe aniso`): crates/mipfit-render/src/shading.rs `shade_texel` for
// such a model, which shades every texel with `shade` (its anisotropy, always (1, 0, 0) for
// these chains, is not read). Follows brdf.wgsl (shaders.rs `texel_file`).

fn shade_texel(texel: Lobe, l: vec3<f32>, v: vec3<f32>, intensity: f32, kd: f32, ks: f32, f0: f32) -> f32 {
    return shade(texel, l, v, intensity, kd, ks, f0);
}
