//! The `#[repr(C)]` mirrors of the WGSL structs the host writes (uniform blocks and the
//! mip-generation tap table), and their layouts for the test that checks them against naga's
//! reflection of the WGSL (`tests/layout.rs`): sizes and field offsets must agree exactly, and
//! field names are the WGSL names.
//!
//! Fields are documented where they are declared, in the WGSL.
#![allow(missing_docs)]

use crate::projection::clip_from_world;
use crate::shaders::Shader;
use bytemuck::{Pod, Zeroable};
use mipfit_render::camera::Camera;
use mipfit_render::render::Scene;
use mipfit_render::texture::Filter;
use std::mem::{offset_of, size_of};

/// `ViewUniforms` of `view.wgsl` (screen passes and reference).
#[repr(C)]
#[derive(Clone, Copy, Debug, Default, Pod, Zeroable)]
pub struct ViewUniforms {
    /// Column-major world → clip matrix (see `view.wgsl`).
    pub clip_from_world: [[f32; 4]; 4],
    pub eye: [f32; 3],
    pub kd: f32,
    pub ks: f32,
    pub light_count: u32,
    /// Level-0 size of the material.
    pub size0: [f32; 2],
    pub lod_min: f32,
    pub lod_max: f32,
    pub max_aniso: f32,
    pub f0: f32,
    pub appearance: u32,
    pub kd_from_base: u32,
    pub _pad0: u32,
    pub _pad1: u32,
}

/// `appearance` and `kd_from_base` of the uniforms: whether `scene`'s material has an
/// appearance ([`mipfit_render::appearance::Appearance`]) and takes `kd` from it.
pub fn appearance_flags(scene: &Scene) -> (u32, u32) {
    match &scene.material.appearance {
        Some(a) => (1, a.kd_from_base as u32),
        None => (0, 0),
    }
}

impl ViewUniforms {
    /// The uniforms of a screen pass of `scene` seen by `cam` with near plane `near`: λ clamped
    /// to `[lod_min, last level]`, `filter`'s anisotropy (at most 16).
    pub fn new(
        scene: &Scene,
        cam: &Camera,
        near: f64,
        lod_min: u32,
        filter: Filter,
    ) -> ViewUniforms {
        let (w0, h0) = scene.material.size();
        let (appearance, kd_from_base) = appearance_flags(scene);
        ViewUniforms {
            clip_from_world: clip_from_world(cam, near),
            eye: cam.eye.to_array(),
            kd: scene.surface.kd,
            ks: scene.surface.ks,
            light_count: scene.lights.len() as u32,
            size0: [w0 as f32, h0 as f32],
            lod_min: lod_min as f32,
            lod_max: scene.material.level_count().saturating_sub(1) as f32,
            max_aniso: match filter {
                Filter::Trilinear => 1.0,
                Filter::Anisotropic(n) => n.clamp(1, 16) as f32,
            },
            f0: scene.surface.f0,
            appearance,
            kd_from_base,
            _pad0: 0,
            _pad1: 0,
        }
    }
}

/// `TslUniforms` of `tsl_lighting.wgsl`.
#[repr(C)]
#[derive(Clone, Copy, Debug, Default, Pod, Zeroable)]
pub struct TslUniforms {
    pub view_z: [f32; 4],
    pub eye: [f32; 3],
    pub kd: f32,
    pub ks: f32,
    pub light_count: u32,
    pub level: u32,
    pub instances_x: u32,
    pub offset_origin: [i32; 2],
    pub depth_near: f32,
    pub depth_scale: f32,
    pub f0: f32,
    pub appearance: u32,
    pub kd_from_base: u32,
    pub _pad0: f32,
}

/// `JfaUniforms` of `gutter.wgsl`.
#[repr(C)]
#[derive(Clone, Copy, Debug, Default, Pod, Zeroable)]
pub struct JfaUniforms {
    pub size: [u32; 2],
    /// The step modulo the size on each axis.
    pub step: [u32; 2],
}

/// `MipUniforms` of `mipgen.wgsl`.
#[repr(C)]
#[derive(Clone, Copy, Debug, Default, Pod, Zeroable)]
pub struct MipUniforms {
    pub coarse_size: [u32; 2],
    pub _pad: [u32; 2],
}

/// `Tap` of `mipgen.wgsl` (a storage-buffer element): fine texel index and its weight.
#[repr(C)]
#[derive(Clone, Copy, Debug, Default, Pod, Zeroable)]
pub struct Tap {
    pub index: u32,
    pub weight: f32,
}

/// The host-side layout of one WGSL struct.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct StructLayout {
    /// A module that declares the struct.
    pub shader: Shader,
    /// The struct's WGSL name (also the Rust name).
    pub name: &'static str,
    /// `size_of` the Rust struct.
    pub size: usize,
    /// `(field name, offset)` in declaration order.
    pub fields: Vec<(&'static str, usize)>,
}

macro_rules! layout {
    ($shader:expr, $ty:ident { $($field:ident),* $(,)? }) => {
        StructLayout {
            shader: $shader,
            name: stringify!($ty),
            size: size_of::<$ty>(),
            fields: vec![$((stringify!($field), offset_of!($ty, $field))),*],
        }
    };
}

/// Every host-written WGSL struct with its Rust layout.
pub fn layouts() -> Vec<StructLayout> {
    vec![
        layout!(
            Shader::Screen,
            ViewUniforms {
                clip_from_world,
                eye,
                kd,
                ks,
                light_count,
                size0,
                lod_min,
                lod_max,
                max_aniso,
                f0,
                appearance,
                kd_from_base,
                _pad0,
                _pad1
            }
        ),
        layout!(
            Shader::Reference,
            ViewUniforms {
                clip_from_world,
                eye,
                kd,
                ks,
                light_count,
                size0,
                lod_min,
                lod_max,
                max_aniso,
                f0,
                appearance,
                kd_from_base,
                _pad0,
                _pad1
            }
        ),
        layout!(
            Shader::TslLighting,
            TslUniforms {
                view_z,
                eye,
                kd,
                ks,
                light_count,
                level,
                instances_x,
                offset_origin,
                depth_near,
                depth_scale,
                f0,
                appearance,
                kd_from_base,
                _pad0
            }
        ),
        layout!(Shader::Gutter, JfaUniforms { size, step }),
        layout!(Shader::Mipgen, MipUniforms { coarse_size, _pad }),
        layout!(Shader::Mipgen, Tap { index, weight }),
    ]
}
