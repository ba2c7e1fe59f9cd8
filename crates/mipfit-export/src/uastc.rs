//! UASTC KTX2 files (`KHR_texture_basisu`): the 8-bit levels of [`crate::ktx2_rgba8`], each
//! encoded UASTC by libktx ([`crate::libktx`]), optionally with UASTC RDO and zstd
//! supercompression.
//!
//! Based on: the KTX 2.0 specification (UASTC: vkFormat 0, colour model `KHR_DF_MODEL_UASTC`,
//! supercompression 0 or 2 = zstd) and `KHR_texture_basisu` (UASTC or ETC1S, base width and
//! height multiples of 4, the full chain).
//!
//! Level 0 must be a multiple of 4 on both axes: [`crate::check_export`] refuses other chains
//! (exit 3 in the CLI) rather than padding, because padding would change the texture's size and
//! so its texel-to-UV mapping, and engines would sample the padded border.

use crate::ktx2_rgba8::{content_key, format_of};
use crate::{EngineLevel, ExportOptions, Role};

/// The UASTC KTX2 file of `role` from its 8-bit levels `raw` (as `ktx2_rgba8::raw_levels`).
///
/// # Errors
/// libktx's message when it refuses.
pub fn encode(
    levels: &[EngineLevel],
    role: Role,
    raw: &[Vec<u8>],
    opts: &ExportOptions,
) -> Result<Vec<u8>, String> {
    let format = format_of(role);
    let texel_bytes = if role == Role::Roughness { 1 } else { 4 };
    let mut tex = crate::libktx::Texture::from_levels(
        format.value(),
        texel_bytes,
        levels[0].width,
        levels[0].height,
        raw,
    )?;
    tex.set_kv("KTXorientation", "rd")?;
    tex.set_kv("KTXwriter", mipfit_io::ktx2::WRITER)?;
    tex.set_kv("mipfit.content", content_key(role))?;
    tex.set_kv("mipfit.version", env!("CARGO_PKG_VERSION"))?;
    tex.compress_uastc(opts.rdo)?;
    if let Some(level) = opts.zstd {
        // libktx 4.0 sizes zstd's output buffer by the input, so it fails ("Out of memory")
        // where zstd cannot make the data smaller: tiny chains, whose frames cost more than
        // they save.
        tex.deflate_zstd(level).map_err(|e| {
            format!("{e} (libktx 4.0 fails when zstd cannot make the data smaller, as on tiny chains; export without zstd)")
        })?;
    }
    tex.write_to_memory()
}

/// Decodes a UASTC (or uncompressed RGBA8/R8) KTX2 file: (width, height, RGBA8 levels).
///
/// # Errors
/// libktx's message when it cannot read or decode the file.
pub fn decode_rgba8(bytes: &[u8]) -> Result<(u32, u32, Vec<Vec<u8>>), String> {
    let mut tex = crate::libktx::Texture::from_memory(bytes)?;
    if !tex.needs_transcoding() {
        return Err("not a Basis Universal (UASTC) texture".into());
    }
    tex.transcode_rgba8()?;
    let (w, h, n) = tex.dims();
    let levels = (0..n)
        .map(|l| tex.level_data(l, 4))
        .collect::<Result<Vec<_>, _>>()?;
    Ok((w, h, levels))
}
