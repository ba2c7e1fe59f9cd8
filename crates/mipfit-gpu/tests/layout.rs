//! Every host-written WGSL struct has the same size and field offsets in Rust (`#[repr(C)]`,
//! bytemuck) as in naga's reflection of the WGSL: a mismatch would silently feed the shader
//! garbage.

use mipfit_core::{Brdf, Named};
use mipfit_gpu::uniforms::layouts;

#[test]
fn rust_structs_match_wgsl_layouts() {
    for (layout, &brdf) in layouts()
        .into_iter()
        .flat_map(|l| Brdf::ALL.iter().map(move |b| (l.clone(), b)))
    {
        let src = layout.shader.source(brdf);
        let module = naga::front::wgsl::parse_str(&src).expect("shaders parse (tests/shaders.rs)");
        let ty = module
            .types
            .iter()
            .find(|(_, t)| t.name.as_deref() == Some(layout.name))
            .unwrap_or_else(|| panic!("{}: no struct {}", layout.shader.name(), layout.name))
            .1;
        let naga::TypeInner::Struct { members, span } = &ty.inner else {
            panic!("{} is not a struct", layout.name);
        };
        let wgsl: Vec<(String, usize)> = members
            .iter()
            .map(|m| (m.name.clone().unwrap_or_default(), m.offset as usize))
            .collect();
        let rust: Vec<(String, usize)> = layout
            .fields
            .iter()
            .map(|(n, o)| (n.to_string(), *o))
            .collect();
        assert_eq!(
            rust,
            wgsl,
            "{} in {}: fields (name, offset)",
            layout.name,
            layout.shader.name()
        );
        assert_eq!(
            layout.size,
            *span as usize,
            "{} in {}: size",
            layout.name,
            layout.shader.name()
        );
    }
}
