//! Every WGSL module of the renderer parses and validates with naga (the version wgpu 30 uses),
//! on any machine: no GPU needed.

use mipfit_gpu::shaders::Shader;

#[test]
fn every_module_parses_and_validates() {
    for shader in Shader::ALL {
        let src = shader.source();
        let module = naga::front::wgsl::parse_str(&src).unwrap_or_else(|e| {
            panic!("{}: parse error\n{}", shader.name(), e.emit_to_string(&src))
        });
        // The capabilities wgpu grants every adapter (no optional features needed).
        let mut validator = naga::valid::Validator::new(
            naga::valid::ValidationFlags::all(),
            naga::valid::Capabilities::default(),
        );
        validator.validate(&module).unwrap_or_else(|e| {
            panic!(
                "{}: validation error\n{}",
                shader.name(),
                e.emit_to_string(&src)
            )
        });
        assert!(
            !module.entry_points.is_empty(),
            "{}: no entry point",
            shader.name()
        );
    }
}

#[test]
fn brdf_is_shared_by_every_shading_pass() {
    for shader in [Shader::TslLighting, Shader::Screen, Shader::Reference] {
        assert_eq!(shader.parts()[0].0, "brdf.wgsl", "{}", shader.name());
    }
}
