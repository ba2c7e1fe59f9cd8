//! Every WGSL module of the renderer parses and validates with naga (the version wgpu 30 uses),
//! for every lobe model, on any machine: no GPU needed.

use mipfit_core::{Brdf, Named};
use mipfit_gpu::shaders::{lobe_file, texel_file, Shader};

fn validate(name: &str, src: &str) -> naga::Module {
    let module = naga::front::wgsl::parse_str(src)
        .unwrap_or_else(|e| panic!("{name}: parse error\n{}", e.emit_to_string(src)));
    // The capabilities wgpu grants every adapter (no optional features needed).
    let mut validator = naga::valid::Validator::new(
        naga::valid::ValidationFlags::all(),
        naga::valid::Capabilities::default(),
    );
    validator
        .validate(&module)
        .unwrap_or_else(|e| panic!("{name}: validation error\n{}", e.emit_to_string(src)));
    module
}

#[test]
fn every_module_parses_and_validates_for_every_lobe_model() {
    for &brdf in Brdf::ALL {
        for shader in Shader::ALL {
            let name = format!("{} ({})", shader.name(), brdf.name());
            let module = validate(&name, &shader.source(brdf));
            assert!(!module.entry_points.is_empty(), "{name}: no entry point");
        }
    }
}

#[test]
fn every_shading_pass_starts_with_the_lobe_file_then_brdf() {
    for &brdf in Brdf::ALL {
        for shader in Shader::ALL {
            let names: Vec<&str> = shader.parts(brdf).iter().map(|p| p.0).collect();
            if shader.shades() {
                assert_eq!(
                    names[..3],
                    [lobe_file(brdf).0, "brdf.wgsl", texel_file(brdf).0],
                    "{names:?}"
                );
            } else {
                assert!(
                    !names
                        .iter()
                        .any(|n| n.starts_with("lobe_") || n.starts_with("brdf")),
                    "{}: {names:?}",
                    shader.name()
                );
            }
        }
    }
    for shader in [Shader::TslLighting, Shader::Screen, Shader::Reference] {
        assert!(shader.shades(), "{}", shader.name());
    }
}

/// Each lobe file defines exactly `fn specular_lobe(scale: f32, c: f32, v: f32) -> f32` and
/// `fn specular_shade(scale, n_dot_h, n_dot_l, n_dot_v, v_dot_h, v, f0: f32) -> f32`, the
/// signatures `brdf.wgsl` and the model seam (`LobeModel::specular_f32`,
/// `LobeModel::shade_specular_f32`) expect.
#[test]
fn every_lobe_file_defines_specular_lobe() {
    for &brdf in Brdf::ALL {
        let (name, text) = lobe_file(brdf);
        assert_eq!(name, format!("lobe_{}.wgsl", brdf.name().replace('-', "_")));
        let module = validate(name, text);
        let f32_ty = |h: naga::Handle<naga::Type>| {
            matches!(
                module.types[h].inner,
                naga::TypeInner::Scalar(naga::Scalar::F32)
            )
        };
        let signatures: [(&str, &[&str]); 2] = [
            ("specular_lobe", &["scale", "c", "v"]),
            (
                "specular_shade",
                &[
                    "scale", "n_dot_h", "n_dot_l", "n_dot_v", "v_dot_h", "v", "f0",
                ],
            ),
        ];
        for (fname, want) in signatures {
            let (_, f) = module
                .functions
                .iter()
                .find(|(_, f)| f.name.as_deref() == Some(fname))
                .unwrap_or_else(|| panic!("{name}: no fn {fname}"));
            let args: Vec<&str> = f
                .arguments
                .iter()
                .map(|a| a.name.as_deref().unwrap_or(""))
                .collect();
            assert_eq!(args, want, "{name}: {fname}");
            assert!(
                f.arguments.iter().all(|a| f32_ty(a.ty)),
                "{name}: {fname}: f32 arguments"
            );
            assert!(
                f.result.as_ref().is_some_and(|r| f32_ty(r.ty)),
                "{name}: {fname}: f32 result"
            );
        }
    }
}

/// The function `name` of `module`, with its arguments' names.
fn function<'m>(
    module: &'m naga::Module,
    name: &str,
) -> Option<(&'m naga::Function, Vec<&'m str>)> {
    module
        .functions
        .iter()
        .find(|(_, f)| f.name.as_deref() == Some(name))
        .map(|(_, f)| {
            let args = f
                .arguments
                .iter()
                .map(|a| a.name.as_deref().unwrap_or(""))
                .collect();
            (f, args)
        })
}

/// Whether `f` calls the function `callee` of `module`.
fn calls(module: &naga::Module, f: &naga::Function, callee: &str) -> bool {
    fn walk(module: &naga::Module, block: &naga::Block, callee: &str) -> bool {
        block.iter().any(|st| match st {
            naga::Statement::Call { function, .. } => {
                module.functions[*function].name.as_deref() == Some(callee)
            }
            naga::Statement::Block(b) => walk(module, b, callee),
            naga::Statement::If { accept, reject, .. } => {
                walk(module, accept, callee) || walk(module, reject, callee)
            }
            naga::Statement::Loop {
                body, continuing, ..
            } => walk(module, body, callee) || walk(module, continuing, callee),
            _ => false,
        })
    }
    walk(module, &f.body, callee)
}

/// GGX's lobe file defines `specular_shade_aniso(scale, h, l, v, v_dot_h, rho, strength, f0)`
/// (h, l, v in the texel's frame, `vec3<f32>`; the rest `f32`), the twin of
/// `mipfit_core::model::ggx::shade_specular_aniso_f32`; every shading module's `shade_point`
/// shades through `shade_texel`, which for GGX dispatches to `shade_aniso` (and so to
/// `specular_shade_aniso`) or `shade`, and for Blinn-Phong is `shade` alone: no anisotropic
/// code in its modules.
#[test]
fn ggx_modules_shade_anisotropic_texels_and_blinn_phong_modules_do_not() {
    let (name, text) = lobe_file(Brdf::Ggx);
    let module = validate(name, text);
    let (f, args) = function(&module, "specular_shade_aniso").expect("GGX: specular_shade_aniso");
    assert_eq!(
        args,
        ["scale", "h", "l", "v", "v_dot_h", "rho", "strength", "f0"]
    );
    let kinds: Vec<&naga::TypeInner> = f
        .arguments
        .iter()
        .map(|a| &module.types[a.ty].inner)
        .collect();
    let vec3 = naga::TypeInner::Vector {
        size: naga::VectorSize::Tri,
        scalar: naga::Scalar::F32,
    };
    let scalar = naga::TypeInner::Scalar(naga::Scalar::F32);
    for (i, k) in kinds.iter().enumerate() {
        let want = if (1..=3).contains(&i) { &vec3 } else { &scalar };
        assert_eq!(*k, want, "specular_shade_aniso argument {}", args[i]);
    }
    for &brdf in Brdf::ALL {
        for shader in Shader::ALL.into_iter().filter(|s| s.shades()) {
            let label = format!("{} ({})", shader.name(), brdf.name());
            let module = validate(&label, &shader.source(brdf));
            let (point, _) = function(&module, "shade_point").expect("shade_point");
            assert!(calls(&module, point, "shade_texel"), "{label}");
            let (texel, args) = function(&module, "shade_texel").expect("shade_texel");
            assert_eq!(
                args,
                ["texel", "l", "v", "intensity", "kd", "ks", "f0"],
                "{label}"
            );
            assert!(calls(&module, texel, "shade"), "{label}");
            match brdf {
                Brdf::Ggx => {
                    assert!(calls(&module, texel, "shade_aniso"), "{label}");
                    let (aniso, _) = function(&module, "shade_aniso").expect("shade_aniso");
                    assert!(calls(&module, aniso, "specular_shade_aniso"), "{label}");
                    assert!(calls(&module, aniso, "shade"), "{label}: s = 0 falls back");
                }
                Brdf::BlinnPhong => {
                    assert!(function(&module, "shade_aniso").is_none(), "{label}");
                    assert!(
                        function(&module, "specular_shade_aniso").is_none(),
                        "{label}"
                    );
                }
            }
        }
    }
}

/// Every pass that reads lobes declares the anisotropy texture `aniso_tex` at group 1,
/// binding 5 (the crate's `resources::ANISO_BINDING`), beside the lobes (as the host binds it, `ChainTextures::bindings`).
#[test]
fn every_lobe_pass_binds_the_anisotropy_texture() {
    for &brdf in Brdf::ALL {
        for shader in [Shader::TslLighting, Shader::Screen, Shader::Reference] {
            let label = format!("{} ({})", shader.name(), brdf.name());
            let module = validate(&label, &shader.source(brdf));
            let (_, var) = module
                .global_variables
                .iter()
                .find(|(_, v)| v.name.as_deref() == Some("aniso_tex"))
                .unwrap_or_else(|| panic!("{label}: no aniso_tex"));
            assert_eq!(
                var.binding,
                Some(naga::ResourceBinding {
                    group: 1,
                    binding: 5
                }),
                "{label}"
            );
        }
    }
}
