//! The lit texture of texture-space lighting: `R32Float` radiance, allocated with the material's
//! full chain (level-0 size, every level), of which the frame writes levels `m …` only.
//!
//! Why the full chain rather than a texture whose level 0 is level `m`: the screen pass then
//! computes its LOD on the level-0 size, as the CPU does (`texture::lod` on `width0 × height0`),
//! and the sampler's `lod_min_clamp = m` keeps it off the unwritten finer levels. A texture
//! based at level `m` would compute λ on `w_m = ⌊w0 / 2^m⌋`, which for non-power-of-two sizes
//! is off by `log2(w0 / (2^m w_m))`. The price is the memory of levels `0 … m − 1` (4/3 of
//! `4 · w0 · h0` bytes in all), not their shading.

use crate::context::Gpu;
use crate::error::GpuError;
use crate::mipgen::{MipStep, MipgenPass};
use crate::tsl_lighting::LIT_FORMAT;
use mipfit_core::level_size;
use mipfit_render::render::Material;

/// The lit texture and everything sized by it.
pub struct LitTexture {
    pub width0: u32,
    pub height0: u32,
    pub levels: u32,
    /// All levels (the screen pass samples this).
    pub full: wgpu::TextureView,
    /// One view per level (render target, sampled, storage).
    pub level_views: Vec<wgpu::TextureView>,
    /// Mip generation from each level to the next.
    pub steps: Vec<MipStep>,
    /// Depth of the lighting pass at one level's size: `(level, view)`.
    depth: Option<(u32, wgpu::TextureView)>,
}

impl LitTexture {
    pub fn new(
        gpu: &Gpu,
        mipgen: &MipgenPass,
        width0: u32,
        height0: u32,
        levels: u32,
    ) -> Result<LitTexture, GpuError> {
        gpu.check_texture_size("the lit texture", width0, height0)?;
        let texture = gpu.device.create_texture(&wgpu::TextureDescriptor {
            label: Some("lit texture"),
            size: wgpu::Extent3d {
                width: width0,
                height: height0,
                depth_or_array_layers: 1,
            },
            mip_level_count: levels,
            sample_count: 1,
            dimension: wgpu::TextureDimension::D2,
            format: LIT_FORMAT,
            usage: wgpu::TextureUsages::RENDER_ATTACHMENT
                | wgpu::TextureUsages::TEXTURE_BINDING
                | wgpu::TextureUsages::STORAGE_BINDING
                | wgpu::TextureUsages::COPY_SRC,
            view_formats: &[],
        });
        let full = texture.create_view(&Default::default());
        let level_views: Vec<wgpu::TextureView> = (0..levels)
            .map(|l| {
                texture.create_view(&wgpu::TextureViewDescriptor {
                    label: Some("lit level"),
                    base_mip_level: l,
                    mip_level_count: Some(1),
                    ..Default::default()
                })
            })
            .collect();
        let steps = mipgen.steps(gpu, width0, height0, &level_views)?;
        Ok(LitTexture {
            width0,
            height0,
            levels,
            full,
            level_views,
            steps,
            depth: None,
        })
    }

    /// The lit texture in `slot`, (re)created when it does not have `material`'s level-0 size
    /// and level count.
    ///
    /// # Errors
    /// As [`LitTexture::new`].
    pub fn for_material<'s>(
        slot: &'s mut Option<LitTexture>,
        gpu: &Gpu,
        mipgen: &MipgenPass,
        material: &Material,
    ) -> Result<&'s mut LitTexture, GpuError> {
        let (w0, h0) = material.size();
        let levels = material.level_count();
        if !matches!(slot, Some(l) if l.width0 == w0 && l.height0 == h0 && l.levels == levels) {
            *slot = Some(LitTexture::new(gpu, mipgen, w0, h0, levels)?);
        }
        Ok(slot.as_mut().expect("created above"))
    }

    /// Size of level `level`.
    pub fn level_size(&self, level: u32) -> (u32, u32) {
        (
            level_size(self.width0, level),
            level_size(self.height0, level),
        )
    }

    /// The depth view for the lighting pass at `level` (created on first use of that size).
    pub fn depth(&mut self, gpu: &Gpu, level: u32) -> &wgpu::TextureView {
        if self.depth.as_ref().map(|d| d.0) != Some(level) {
            let (w, h) = self.level_size(level);
            let t = crate::resources::texture_2d(
                gpu,
                "tsl depth",
                w,
                h,
                wgpu::TextureFormat::Depth32Float,
                wgpu::TextureUsages::RENDER_ATTACHMENT,
            );
            self.depth = Some((level, t.create_view(&Default::default())));
        }
        &self.depth.as_ref().expect("just created").1
    }
}
