// brdf_aniso.wgsl — the texel dispatch of models with anisotropic lobes (GGX; SPEC §7, the
// lobe of KHR_materials_anisotropy): mirrors crates/mipfit-render/src/shading.rs `shade_aniso`
// and `shade_texel` line for line. Follows brdf.wgsl (shaders.rs `texel_file`); calls the lobe
// file's `specular_shade_aniso` (lobe_ggx.wgsl).
//
// The texel's anisotropy `aniso` = (d_x, d_y, s): the tangent-space direction, filtered as a
// vector and made here a unit tangent orthogonal to N, and the strength, filtered as a scalar.

// `shade_aniso`: `shade` with the anisotropic Cook–Torrance term in the frame (t, b, n) of the
// texel; strength 0, or a direction parallel to N, shades as `shade`.
fn shade_aniso(texel: Lobe, l: vec3<f32>, v: vec3<f32>, intensity: f32, kd: f32, ks: f32, f0: f32) -> f32 {
    let strength = clamp(texel.aniso.z, 0.0, 1.0);
    if l.z <= 0.0 {
        return 0.0;
    }
    let n = normalize_or(texel.n, vec3<f32>(0.0, 0.0, 1.0));
    let d = vec3<f32>(texel.aniso.x, texel.aniso.y, 0.0);
    let t = normalize_or(d - n * dot(n, d), vec3<f32>(0.0));
    if strength <= 0.0 || all(t == vec3<f32>(0.0)) {
        return shade(texel, l, v, intensity, kd, ks, f0);
    }
    let b = cross(n, t);
    let diffuse = kd * max(dot(n, l), 0.0);
    var specular = 0.0;
    if v.z > 0.0 {
        let h = normalize_or(l + v, vec3<f32>(0.0));
        if dot(n, h) > 0.0 {
            let h_t = vec3<f32>(dot(t, h), dot(b, h), dot(n, h));
            let l_t = vec3<f32>(dot(t, l), dot(b, l), dot(n, l));
            let v_t = vec3<f32>(dot(t, v), dot(b, v), dot(n, v));
            specular = specular_shade_aniso(ks * texel.k, h_t, l_t, v_t, dot(v, h), texel.p, strength, f0);
        }
    }
    return intensity * (diffuse + specular);
}

// `shade_texel`: `shade_aniso` where the strength is positive, else `shade`.
fn shade_texel(texel: Lobe, l: vec3<f32>, v: vec3<f32>, intensity: f32, kd: f32, ks: f32, f0: f32) -> f32 {
    if texel.aniso.z > 0.0 {
        return shade_aniso(texel, l, v, intensity, kd, ks, f0);
    }
    return shade(texel, l, v, intensity, kd, ks, f0);
}
