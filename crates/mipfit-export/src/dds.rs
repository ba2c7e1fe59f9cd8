//! DDS files (DX10 header): BC5 normals (RG = `n.xy·0.5 + 0.5`; readers rebuild
//! `z = sqrt(1 − x² − y²)`) or BC7 normals (RGB = `n·0.5 + 0.5`, A = 255), and BC4 roughness;
//! every level of the chain.
//!
//! Based on: Microsoft's DDS and DXGI documentation (`DDS_HEADER_DXT10`, `DXGI_FORMAT_BC5_UNORM`
//! = 83, `BC4_UNORM` = 80, `BC7_UNORM` = 98; each level stores `max(1, ⌈w/4⌉) × max(1, ⌈h/4⌉)`
//! blocks, level 0 first); the encoders are Intel's ISPC Texture Compressor (`intel_tex_2`),
//! BC7 with its "opaque basic" profile; the container is `ddsfile`.
//!
//! The ISPC kernels encode whole 4×4 blocks, so a level whose size is not a multiple of 4
//! (every level below 4×4, and non-multiple-of-4 maps) is padded by repeating its last row and
//! column before encoding; decoders crop to the level's size, so the texels are ours.

use ddsfile::{AlphaMode, D3D10ResourceDimension, Dds, DxgiFormat, NewDxgiParams};
use intel_tex_2::{bc4, bc5, bc7, RSurface, RgSurface, RgbaSurface};

use crate::{encode_component, unorm8, EngineLevel, Role};

/// `data` (`c` bytes per texel, `w × h`) padded to multiples of 4 by edge repetition.
pub fn pad4(data: &[u8], w: u32, h: u32, c: usize) -> (Vec<u8>, u32, u32) {
    let (pw, ph) = (w.div_ceil(4) * 4, h.div_ceil(4) * 4);
    let mut out = Vec::with_capacity(pw as usize * ph as usize * c);
    for y in 0..ph {
        let sy = y.min(h - 1) as usize;
        for x in 0..pw {
            let sx = x.min(w - 1) as usize;
            let i = (sy * w as usize + sx) * c;
            out.extend_from_slice(&data[i..i + c]);
        }
    }
    (out, pw, ph)
}

/// The DXGI format of `role`'s file.
pub fn format_of(role: Role, bc7: bool) -> DxgiFormat {
    match (role, bc7) {
        (Role::Normal, false) => DxgiFormat::BC5_UNorm,
        (Role::Normal, true) | (Role::Anisotropy, _) => DxgiFormat::BC7_UNorm,
        _ => DxgiFormat::BC4_UNorm,
    }
}

/// The DDS file of `role` (normals, roughness, or the anisotropy texture, always BC7).
///
/// # Errors
/// `ddsfile`'s message when it cannot lay out the file.
pub fn encode(levels: &[EngineLevel], role: Role, bc7: bool) -> Result<Vec<u8>, String> {
    let format = format_of(role, bc7);
    let mut data = Vec::new();
    for level in levels {
        let (w, h) = (level.width, level.height);
        let blocks = match (role, bc7) {
            (Role::Normal, false) => {
                let rg: Vec<u8> = level
                    .normals
                    .iter()
                    .flat_map(|n| {
                        [
                            unorm8(encode_component(n[0])),
                            unorm8(encode_component(n[1])),
                        ]
                    })
                    .collect();
                let (p, pw, ph) = pad4(&rg, w, h, 2);
                bc5::compress_blocks(&RgSurface {
                    data: &p,
                    width: pw,
                    height: ph,
                    stride: pw * 2,
                })
            }
            (Role::Normal, true) | (Role::Anisotropy, _) => {
                let rgba: Vec<u8> = match role {
                    Role::Anisotropy => level.anisotropy_rgba8(),
                    _ => level
                        .normals
                        .iter()
                        .flat_map(|n| {
                            [
                                unorm8(encode_component(n[0])),
                                unorm8(encode_component(n[1])),
                                unorm8(encode_component(n[2])),
                                255,
                            ]
                        })
                        .collect(),
                };
                let (p, pw, ph) = pad4(&rgba, w, h, 4);
                bc7::compress_blocks(
                    &bc7::opaque_basic_settings(),
                    &RgbaSurface {
                        data: &p,
                        width: pw,
                        height: ph,
                        stride: pw * 4,
                    },
                )
            }
            _ => {
                let r: Vec<u8> = level.roughness.iter().map(|&v| unorm8(v)).collect();
                let (p, pw, ph) = pad4(&r, w, h, 1);
                bc4::compress_blocks(&RSurface {
                    data: &p,
                    width: pw,
                    height: ph,
                    stride: pw,
                })
            }
        };
        data.extend_from_slice(&blocks);
    }
    let mut dds = Dds::new_dxgi(NewDxgiParams {
        height: levels[0].height,
        width: levels[0].width,
        depth: None,
        format,
        mipmap_levels: Some(levels.len() as u32),
        array_layers: None,
        caps2: None,
        is_cubemap: false,
        resource_dimension: D3D10ResourceDimension::Texture2D,
        alpha_mode: AlphaMode::Unknown,
    })
    .map_err(|e| e.to_string())?;
    if dds.data.len() != data.len() {
        return Err(format!(
            "{} bytes of blocks for a {}-byte DDS layout",
            data.len(),
            dds.data.len()
        ));
    }
    dds.data = data;
    let mut out = Vec::new();
    dds.write(&mut out).map_err(|e| e.to_string())?;
    Ok(out)
}

/// Block bytes of `format` (8 for BC4, 16 for BC5/BC7).
pub fn block_bytes(format: DxgiFormat) -> usize {
    if format == DxgiFormat::BC4_UNorm {
        8
    } else {
        16
    }
}

/// Decodes the BCn data of `level` (`w × h`) of a DDS file's `data` starting at `offset`:
/// the decoded texels (4 bytes each: RGBA for BC7, RG00 for BC5, R000 for BC4) and the next
/// offset.
///
/// # Errors
/// When the data is too short.
pub fn decode_level(
    data: &[u8],
    offset: usize,
    format: DxgiFormat,
    w: u32,
    h: u32,
) -> Result<(Vec<[u8; 4]>, usize), String> {
    let (bw, bh) = (w.div_ceil(4) as usize, h.div_ceil(4) as usize);
    let bb = block_bytes(format);
    let end = offset + bw * bh * bb;
    if end > data.len() {
        return Err(format!("level {w}x{h} lies outside the data"));
    }
    let mut out = vec![[0u8; 4]; w as usize * h as usize];
    for by in 0..bh {
        for bx in 0..bw {
            let block = &data[offset + (by * bw + bx) * bb..][..bb];
            let mut texels = [[0u8; 4]; 16];
            match format {
                DxgiFormat::BC4_UNorm => {
                    let mut r = [0u8; 16];
                    bcdec_rs::bc4(block, &mut r, 4, false);
                    for i in 0..16 {
                        texels[i][0] = r[i];
                    }
                }
                DxgiFormat::BC5_UNorm => {
                    let mut rg = [0u8; 32];
                    bcdec_rs::bc5(block, &mut rg, 8, false);
                    for i in 0..16 {
                        texels[i][0] = rg[2 * i];
                        texels[i][1] = rg[2 * i + 1];
                    }
                }
                _ => {
                    let mut rgba = [0u8; 64];
                    bcdec_rs::bc7(block, &mut rgba, 16);
                    for i in 0..16 {
                        texels[i].copy_from_slice(&rgba[4 * i..4 * i + 4]);
                    }
                }
            }
            for ty in 0..4 {
                for tx in 0..4 {
                    let (x, y) = (bx * 4 + tx, by * 4 + ty);
                    if x < w as usize && y < h as usize {
                        out[y * w as usize + x] = texels[ty * 4 + tx];
                    }
                }
            }
        }
    }
    Ok((out, end))
}
