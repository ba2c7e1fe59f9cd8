//! Scene data on the GPU: the mesh's vertex and index buffers, the lobe chains as textures,
//! the bind group layouts the passes share, and the content fingerprints that let the renderer
//! upload a scene once and reuse it across frames.
//!
//! Formats: a lobe chain `[nx, ny, nz, k, p]` is two textures with every level of the chain,
//! `Rgba32Float` (n, k) and `R32Float` (p), read with the same sampler at the same coordinates,
//! so all five components are filtered with the same weights as on the CPU. 32-bit floats keep
//! the CPU's values exactly (p reaches thousands; f16 would round it). The material's
//! appearance (`mipfit_render::appearance::Appearance`, `[Y, metallic]` of a glTF material) is
//! a third texture of the same levels, `Rg32Float`, uploaded with each chain and bound beside
//! it ([`APPEARANCE_BINDING`]); a material without one binds a 1×1 texture the shaders do not
//! read (their `appearance` uniform is 0). The anisotropy of a GGX chain (channels
//! `[d_x, d_y, s]` of `mipfit_render::texture::LobeChain`, SPEC §7) is one more,
//! `Rgba32Float` `(d_x, d_y, s, 0)` with every level, bound at [`ANISO_BINDING`]; an isotropic
//! chain (no texel with `s > 0`, [`mipfit_render::texture::has_anisotropy`]) binds a 1×1 zero
//! texture, which sampling reads as `s = 0` and the passes that load texels skip (it has fewer
//! levels than the lobes, or is the only texel of a 1×1 chain).

use crate::context::Gpu;
use crate::error::GpuError;
use crate::shaders::Shader;
use mipfit_core::Brdf;
use mipfit_mesh::Mesh;
use mipfit_render::appearance::Appearance;
use mipfit_render::texture::{has_anisotropy, LobeChain};
use wgpu::util::DeviceExt;

/// Bytes per vertex: position (3), normal (3), uv (2), tangent (4) floats.
pub const VERTEX_STRIDE: u64 = 48;

/// The vertex attributes, locations 0–3: `VertexIn` of `mesh_vertex.wgsl`, the vertex input of
/// the texture-space pass (`tsl_lighting.wgsl`) and of the screen passes (`view.wgsl`).
pub const VERTEX_ATTRIBUTES: [wgpu::VertexAttribute; 4] = wgpu::vertex_attr_array![
    0 => Float32x3, 1 => Float32x3, 2 => Float32x2, 3 => Float32x4
];

/// The one vertex buffer layout of the mesh passes.
pub fn vertex_layout() -> wgpu::VertexBufferLayout<'static> {
    wgpu::VertexBufferLayout {
        array_stride: VERTEX_STRIDE,
        step_mode: wgpu::VertexStepMode::Vertex,
        attributes: &VERTEX_ATTRIBUTES,
    }
}

/// A 64-bit fingerprint of some bytes (FNV-1a over 8-byte words): cheap enough to run every
/// frame (several GB/s), so that a scene changed in place is uploaded again.
pub fn fingerprint(parts: &[&[u8]]) -> u64 {
    let mut h: u64 = 0xcbf2_9ce4_8422_2325;
    for p in parts {
        h = (h ^ p.len() as u64).wrapping_mul(0x0000_0100_0000_01b3);
        let mut chunks = p.chunks_exact(8);
        for c in &mut chunks {
            let w = u64::from_le_bytes(c.try_into().expect("8-byte chunk"));
            h = (h ^ w).wrapping_mul(0x0000_0100_0000_01b3);
        }
        for &b in chunks.remainder() {
            h = (h ^ b as u64).wrapping_mul(0x0000_0100_0000_01b3);
        }
    }
    h
}

/// Fingerprint of a mesh's geometry.
pub fn mesh_fingerprint(mesh: &Mesh) -> u64 {
    fingerprint(&[
        bytemuck::cast_slice(&mesh.positions),
        bytemuck::cast_slice(&mesh.normals),
        bytemuck::cast_slice(&mesh.uvs),
        bytemuck::cast_slice(&mesh.tangents),
        bytemuck::cast_slice(&mesh.triangles),
    ])
}

/// Fingerprint of a lobe chain and the appearance uploaded with it.
pub fn chain_fingerprint(chain: &LobeChain, appearance: Option<&Appearance>) -> u64 {
    let mut parts: Vec<&[u8]> = Vec::with_capacity(2 * chain.levels.len() + 2);
    let dims = [chain.width0, chain.height0, chain.base];
    parts.push(bytemuck::cast_slice(&dims));
    for l in &chain.levels {
        parts.push(bytemuck::cast_slice(&l.texels));
    }
    let tag = [appearance.is_some() as u32];
    parts.push(bytemuck::cast_slice(&tag));
    if let Some(a) = appearance {
        for l in &a.levels.levels {
            parts.push(bytemuck::cast_slice(&l.texels));
        }
    }
    fingerprint(&parts)
}

/// The binding (group 1) of the appearance texture in every pass that reads lobes
/// (`appearance_tex` of the WGSL).
pub const APPEARANCE_BINDING: u32 = 4;

/// The binding (group 1) of the anisotropy texture in every pass that reads lobes
/// (`aniso_tex` of the WGSL).
pub const ANISO_BINDING: u32 = 5;

/// The mesh on the GPU.
pub struct MeshBuffers {
    pub fingerprint: u64,
    pub vertices: wgpu::Buffer,
    /// All triangles, in mesh order.
    pub indices: wgpu::Buffer,
    pub index_count: u32,
    /// `[u_min, u_max, v_min, v_max]` of the vertices' texture coordinates.
    pub uv_bounds: [f32; 4],
}

impl MeshBuffers {
    /// Uploads `mesh`.
    pub fn upload(gpu: &Gpu, mesh: &Mesh, fingerprint: u64) -> Result<MeshBuffers, GpuError> {
        let n = mesh.positions.len();
        let mut data = Vec::with_capacity(n * 12);
        let mut b = [
            f32::INFINITY,
            f32::NEG_INFINITY,
            f32::INFINITY,
            f32::NEG_INFINITY,
        ];
        for i in 0..n {
            data.extend_from_slice(&mesh.positions[i]);
            data.extend_from_slice(&mesh.normals[i]);
            data.extend_from_slice(&mesh.uvs[i]);
            data.extend_from_slice(&mesh.tangents[i]);
            let uv = mesh.uvs[i];
            b = [
                b[0].min(uv[0]),
                b[1].max(uv[0]),
                b[2].min(uv[1]),
                b[3].max(uv[1]),
            ];
        }
        let vbytes = (data.len() * 4) as u64;
        let ibytes = (mesh.triangles.len() * 12) as u64;
        for (what, bytes) in [("the vertex buffer", vbytes), ("the index buffer", ibytes)] {
            if bytes > gpu.limits.max_buffer_size {
                return Err(GpuError::TooLarge {
                    what: what.into(),
                    size: bytes,
                    limit_name: "max_buffer_size",
                    limit: gpu.limits.max_buffer_size,
                });
            }
        }
        if data.is_empty() {
            data.resize(12, 0.0);
        }
        let vertices = gpu
            .device
            .create_buffer_init(&wgpu::util::BufferInitDescriptor {
                label: Some("mesh vertices"),
                contents: bytemuck::cast_slice(&data),
                usage: wgpu::BufferUsages::VERTEX,
            });
        let indices = index_buffer(gpu, "mesh indices", bytemuck::cast_slice(&mesh.triangles));
        Ok(MeshBuffers {
            fingerprint,
            vertices,
            indices,
            index_count: mesh.triangles.len() as u32 * 3,
            uv_bounds: b,
        })
    }
}

/// An index buffer (never empty: a zero-length buffer cannot be bound).
pub fn index_buffer(gpu: &Gpu, label: &str, indices: &[u32]) -> wgpu::Buffer {
    let dummy = [0u32; 3];
    let contents = if indices.is_empty() {
        &dummy[..]
    } else {
        indices
    };
    gpu.device
        .create_buffer_init(&wgpu::util::BufferInitDescriptor {
            label: Some(label),
            contents: bytemuck::cast_slice(contents),
            usage: wgpu::BufferUsages::INDEX,
        })
}

/// One lobe chain as the two textures of the module doc, with the material's appearance.
pub struct ChainTextures {
    pub fingerprint: u64,
    /// (nx, ny, nz, k), all levels.
    pub a: wgpu::TextureView,
    /// p, all levels.
    pub p: wgpu::TextureView,
    /// `[Y, metallic]`, all levels; 1×1 without an appearance.
    pub appearance: wgpu::TextureView,
    /// `(d_x, d_y, s, 0)`, all levels; 1×1 zero for an isotropic chain.
    pub aniso: wgpu::TextureView,
}

impl ChainTextures {
    /// The textures at bindings 0 (n, k), 1 (p), [`APPEARANCE_BINDING`] and
    /// [`ANISO_BINDING`], as every pass that reads lobes binds them (`lobe_a`, `lobe_p`,
    /// `appearance_tex`, `aniso_tex` of the WGSL).
    pub fn bindings(&self) -> [(u32, wgpu::BindingResource<'_>); 4] {
        [
            (0, texture(&self.a)),
            (1, texture(&self.p)),
            (APPEARANCE_BINDING, texture(&self.appearance)),
            (ANISO_BINDING, texture(&self.aniso)),
        ]
    }

    /// Uploads `chain` (which must start at level 0 and hold every level) and `appearance`
    /// (of the same levels).
    ///
    /// # Errors
    /// [`GpuError::TooLarge`] above `max_texture_dimension_2d`.
    pub fn upload(
        gpu: &Gpu,
        chain: &LobeChain,
        appearance: Option<&Appearance>,
        fingerprint: u64,
    ) -> Result<ChainTextures, GpuError> {
        let (w0, h0) = (chain.width0, chain.height0);
        gpu.check_texture_size("the material texture", w0, h0)?;
        let levels = chain.levels.len() as u32;
        let make = |label: &str, format: wgpu::TextureFormat| {
            texture_with_levels(gpu, label, (w0, h0), levels, format)
        };
        let ta = make("lobes (n, k)", wgpu::TextureFormat::Rgba32Float);
        let tp = make("lobes p", wgpu::TextureFormat::R32Float);
        for (i, level) in chain.levels.iter().enumerate() {
            let mut a = Vec::with_capacity(level.texels.len() * 4);
            let mut p = Vec::with_capacity(level.texels.len());
            for t in &level.texels {
                a.extend_from_slice(&[t[0], t[1], t[2], t[3]]);
                p.push(t[4]);
            }
            write_level(
                gpu,
                &ta,
                i as u32,
                (level.width, level.height),
                bytemuck::cast_slice(&a),
                16,
            );
            write_level(
                gpu,
                &tp,
                i as u32,
                (level.width, level.height),
                bytemuck::cast_slice(&p),
                4,
            );
        }
        let rg = wgpu::TextureFormat::Rg32Float;
        let tm = match appearance {
            Some(app) => {
                let t = texture_with_levels(gpu, "appearance", (w0, h0), levels, rg);
                for (i, level) in app.levels.levels.iter().enumerate().take(levels as usize) {
                    let bytes = bytemuck::cast_slice(&level.texels);
                    write_level(gpu, &t, i as u32, (level.width, level.height), bytes, 8);
                }
                t
            }
            None => {
                let t = texture_with_levels(gpu, "no appearance", (1, 1), 1, rg);
                write_level(gpu, &t, 0, (1, 1), bytemuck::cast_slice(&[0.0f32; 2]), 8);
                t
            }
        };
        let rgba = wgpu::TextureFormat::Rgba32Float;
        let tn = if has_anisotropy(chain) {
            let t = texture_with_levels(gpu, "lobes anisotropy", (w0, h0), levels, rgba);
            for (i, level) in chain.levels.iter().enumerate() {
                let d: Vec<[f32; 4]> = level
                    .texels
                    .iter()
                    .map(|t| [t[5], t[6], t[7], 0.0])
                    .collect();
                let bytes = bytemuck::cast_slice(&d);
                write_level(gpu, &t, i as u32, (level.width, level.height), bytes, 16);
            }
            t
        } else {
            let t = texture_with_levels(gpu, "no anisotropy", (1, 1), 1, rgba);
            write_level(gpu, &t, 0, (1, 1), bytemuck::cast_slice(&[0.0f32; 4]), 16);
            t
        };
        Ok(ChainTextures {
            fingerprint,
            a: ta.create_view(&Default::default()),
            p: tp.create_view(&Default::default()),
            appearance: tm.create_view(&Default::default()),
            aniso: tn.create_view(&Default::default()),
        })
    }
}

/// A sampled 2-D texture of level-0 size `(w0, h0)` with `levels` levels, written by queue
/// copies ([`write_level`]).
fn texture_with_levels(
    gpu: &Gpu,
    label: &str,
    (w0, h0): (u32, u32),
    levels: u32,
    format: wgpu::TextureFormat,
) -> wgpu::Texture {
    gpu.device.create_texture(&wgpu::TextureDescriptor {
        label: Some(label),
        size: wgpu::Extent3d {
            width: w0,
            height: h0,
            depth_or_array_layers: 1,
        },
        mip_level_count: levels,
        sample_count: 1,
        dimension: wgpu::TextureDimension::D2,
        format,
        usage: wgpu::TextureUsages::TEXTURE_BINDING | wgpu::TextureUsages::COPY_DST,
        view_formats: &[],
    })
}

/// Writes level `level` (`(w, h)` texels of `texel_bytes` each, row-major) of `texture`.
fn write_level(
    gpu: &Gpu,
    texture: &wgpu::Texture,
    level: u32,
    (w, h): (u32, u32),
    bytes: &[u8],
    texel_bytes: u32,
) {
    gpu.queue.write_texture(
        wgpu::TexelCopyTextureInfo {
            texture,
            mip_level: level,
            origin: wgpu::Origin3d::ZERO,
            aspect: wgpu::TextureAspect::All,
        },
        bytes,
        wgpu::TexelCopyBufferLayout {
            offset: 0,
            bytes_per_row: Some(w * texel_bytes),
            rows_per_image: Some(h),
        },
        wgpu::Extent3d {
            width: w,
            height: h,
            depth_or_array_layers: 1,
        },
    );
}

/// Bind group layout entry of a sampled 2-D float texture.
pub fn texture_entry(
    binding: u32,
    filterable: bool,
    visibility: wgpu::ShaderStages,
) -> wgpu::BindGroupLayoutEntry {
    wgpu::BindGroupLayoutEntry {
        binding,
        visibility,
        ty: wgpu::BindingType::Texture {
            sample_type: wgpu::TextureSampleType::Float { filterable },
            view_dimension: wgpu::TextureViewDimension::D2,
            multisampled: false,
        },
        count: None,
    }
}

/// Bind group layout entry of a buffer.
pub fn buffer_entry(
    binding: u32,
    ty: wgpu::BufferBindingType,
    dynamic: bool,
    visibility: wgpu::ShaderStages,
) -> wgpu::BindGroupLayoutEntry {
    wgpu::BindGroupLayoutEntry {
        binding,
        visibility,
        ty: wgpu::BindingType::Buffer {
            ty,
            has_dynamic_offset: dynamic,
            min_binding_size: None,
        },
        count: None,
    }
}

/// Bind group layout entry of a write-only `r32float` storage texture.
pub fn storage_texture_entry(binding: u32) -> wgpu::BindGroupLayoutEntry {
    wgpu::BindGroupLayoutEntry {
        binding,
        visibility: wgpu::ShaderStages::COMPUTE,
        ty: wgpu::BindingType::StorageTexture {
            access: wgpu::StorageTextureAccess::WriteOnly,
            format: wgpu::TextureFormat::R32Float,
            view_dimension: wgpu::TextureViewDimension::D2,
        },
        count: None,
    }
}

/// Compiles one assembled module that does not shade (inside the caller's error scope).
///
/// # Panics
/// For a module that shades ([`Shader::shades`]): use [`shading_module`].
pub fn shader_module(gpu: &Gpu, shader: Shader) -> wgpu::ShaderModule {
    assert!(
        !shader.shades(),
        "{} shades: compile it for a lobe model",
        shader.name()
    );
    shading_module(gpu, shader, Brdf::default())
}

/// Compiles one assembled module for lobe model `brdf` (inside the caller's error scope).
pub fn shading_module(gpu: &Gpu, shader: Shader, brdf: Brdf) -> wgpu::ShaderModule {
    gpu.device
        .create_shader_module(wgpu::ShaderModuleDescriptor {
            label: Some(shader.name()),
            source: wgpu::ShaderSource::Wgsl(shader.source(brdf).into()),
        })
}

/// A bind group of `layout` from `(binding, resource)` pairs.
pub fn bind_group(
    gpu: &Gpu,
    label: &str,
    layout: &wgpu::BindGroupLayout,
    entries: &[(u32, wgpu::BindingResource<'_>)],
) -> wgpu::BindGroup {
    let entries: Vec<wgpu::BindGroupEntry<'_>> = entries
        .iter()
        .map(|(binding, resource)| wgpu::BindGroupEntry {
            binding: *binding,
            resource: resource.clone(),
        })
        .collect();
    gpu.device.create_bind_group(&wgpu::BindGroupDescriptor {
        label: Some(label),
        layout,
        entries: &entries,
    })
}

/// A texture view as a binding resource.
pub fn texture(view: &wgpu::TextureView) -> wgpu::BindingResource<'_> {
    wgpu::BindingResource::TextureView(view)
}

/// A pipeline layout from bind group layouts.
pub fn pipeline_layout(
    gpu: &Gpu,
    label: &str,
    groups: &[&wgpu::BindGroupLayout],
) -> wgpu::PipelineLayout {
    let groups: Vec<Option<&wgpu::BindGroupLayout>> = groups.iter().map(|g| Some(*g)).collect();
    gpu.device
        .create_pipeline_layout(&wgpu::PipelineLayoutDescriptor {
            label: Some(label),
            bind_group_layouts: &groups,
            immediate_size: 0,
        })
}

/// A 2-D texture with one level.
pub fn texture_2d(
    gpu: &Gpu,
    label: &str,
    width: u32,
    height: u32,
    format: wgpu::TextureFormat,
    usage: wgpu::TextureUsages,
) -> wgpu::Texture {
    gpu.device.create_texture(&wgpu::TextureDescriptor {
        label: Some(label),
        size: wgpu::Extent3d {
            width,
            height,
            depth_or_array_layers: 1,
        },
        mip_level_count: 1,
        sample_count: 1,
        dimension: wgpu::TextureDimension::D2,
        format,
        usage,
        view_formats: &[],
    })
}

/// The lights as the `lights` storage buffer of `brdf.wgsl`: `(direction, intensity)` per
/// light; one zero entry when there is none (a binding cannot be empty).
pub fn light_data(lights: &[mipfit_render::shading::Light]) -> Vec<[f32; 4]> {
    let mut v: Vec<[f32; 4]> = lights
        .iter()
        .map(|l| [l.direction.x, l.direction.y, l.direction.z, l.intensity])
        .collect();
    if v.is_empty() {
        v.push([0.0; 4]);
    }
    v
}
