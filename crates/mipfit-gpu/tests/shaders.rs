//! Every WGSL module of the renderer parses and validates with naga (the version wgpu 30 uses),
//! for every lobe model, on any machine: no GPU needed.

use mipfit_core::{Brdf, Named};
use mipfit_gpu::shaders::{lobe_file, Shader};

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
                assert_eq!(names[..2], [lobe_file(brdf).0, "brdf.wgsl"], "{names:?}");
            } else {
                assert!(
                    !names
                        .iter()
                        .any(|n| n.starts_with("lobe_") || *n == "brdf.wgsl"),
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
