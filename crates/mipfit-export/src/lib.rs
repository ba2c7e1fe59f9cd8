//! Engine files from a fitted chain, with mipfit's own levels: never regenerated.
//!
//! A chain (SPEC §5: KTX2 RGBA32F, every level a unit normal in RGB and a stored lobe value in
//! A) becomes the textures engines load: a normal map and a perceptual-roughness map with the
//! same levels. Each level of the outputs is the quantized (and, for the compressed formats,
//! encoded) level of the chain; nothing is filtered again.
//!
//! The pipeline: [`EngineLevel::from_chain`] turns every level into unit normals and
//! roughness `ρ` ([`perceptual_roughness`]); a format module quantizes and encodes them
//! ([`ktx2_rgba8`], [`uastc`], [`dds`], [`png`]); [`export`] writes the files atomically
//! (temporary file beside the output, rename; nothing is left on error; existing outputs are
//! refused without `force`); [`readback::read_exported`] decodes a written set again and
//! [`readback::compare`] measures what quantization and compression added.
//!
//! The formats and their files (`OUT` = the output path without its extension):
//!
//! | format | files |
//! |---|---|
//! | `ktx2` | `OUT.ktx2`: `R8G8B8A8_UNORM`, RGB = `n·0.5 + 0.5`, A = 255; `OUT_roughness.ktx2`: `R8_UNORM` ρ, or with a metallic-roughness image `OUT_orm.ktx2`: RGBA8, R = its occlusion, G = ρ, B = its metallic, A = 255 |
//! | `ktx2-uastc` | the same two files, each UASTC (libktx), supercompression none or zstd |
//! | `dds` | `OUT.dds`: BC5 (RG = `n.xy·0.5 + 0.5`, the reader rebuilds z) or BC7 (RGB as above); `OUT_roughness.dds`: BC4 ρ; DX10 headers |
//! | `png` | `OUT_L.png`: RGB normal of level `L`; `OUT_roughness_L.png`: grey ρ of level `L`; 8 or 16 bit |
//!
//! An anisotropic chain (`--lobe aniso`) adds `OUT_anisotropy.<ext>` (PNG:
//! `OUT_anisotropy_L.png`): `KHR_materials_anisotropy`'s `anisotropyTexture`, RG = direction
//! `d·0.5 + 0.5`, B = strength (RGBA8 KTX2, UASTC, BC7 DDS, RGB PNG).
//!
//! Every KTX2 file has linear transfer (`KHR_DF_TRANSFER_LINEAR`): the values are data, not
//! colour. Known limitations: 2-D textures only; the DXT-era DDS header of BC5/BC4 files is
//! the DX10 one (old readers that only know FourCC `ATI2`/`ATI1` do not read them).

pub mod dds;
pub mod ktx2_rgba8;
pub mod png;
pub mod readback;
pub mod uastc;

mod libktx;

use std::path::{Path, PathBuf};

use mipfit_core::{Named, ParamChain};
use mipfit_io::IoError;

/// Perceptual roughness `ρ = sqrt(α)` of sharpness `p`, with `α = sqrt(2 / (p + 2))`.
///
/// Based on: SPEC §7, the Blinn-Phong ↔ GGX mapping (`α = sqrt(2/(p + 2))`, Walter et al. 2007
/// §5.2, as Filament's and Karis's notes use it) and glTF's `ρ` with `α = ρ²`. Every lobe model
/// of mipfit keeps its sharpness as this `p` (ARCHITECTURE.md, "the lobe model"), so for a GGX
/// chain, whose stored value is `α` itself, `p` from [`mipfit_core::Brdf::sharpness_of_stored`]
/// maps back to that `α` exactly (up to rounding). Clamped to `[0, 1]`; `p ≤ 0` gives 1.
#[inline]
pub fn perceptual_roughness(p: f32) -> f32 {
    if p.is_nan() || p <= 0.0 {
        return 1.0;
    }
    let alpha = (2.0 / (p as f64 + 2.0)).sqrt();
    alpha.sqrt().clamp(0.0, 1.0) as f32
}

/// One level as engines see it: unit normals and perceptual roughness, row-major.
#[derive(Clone, Debug, PartialEq)]
pub struct EngineLevel {
    pub width: u32,
    pub height: u32,
    /// Unit tangent-space normals, +Y up.
    pub normals: Vec<[f32; 3]>,
    /// Perceptual roughness `ρ ∈ [0, 1]`.
    pub roughness: Vec<f32>,
    /// For anisotropic chains (`--lobe aniso`), per texel `(d_x, d_y, s)`: the unit
    /// tangent-space direction and the strength of `KHR_materials_anisotropy` (SPEC §7).
    pub anisotropy: Option<Vec<[f32; 3]>>,
}

impl EngineLevel {
    /// Every level of `chain`: its normals renormalized, its sharpness as
    /// [`perceptual_roughness`]. The chain's lobes hold `p` already (read_chain applies
    /// `Brdf::sharpness_of_stored`), and its anisotropy when it has one.
    pub fn from_chain(chain: &ParamChain) -> Vec<EngineLevel> {
        chain
            .levels
            .iter()
            .enumerate()
            .map(|(l, level)| EngineLevel {
                width: level.width,
                height: level.height,
                normals: level.lobes.iter().map(|l| unit(l.n)).collect(),
                roughness: level
                    .lobes
                    .iter()
                    .map(|l| perceptual_roughness(l.p))
                    .collect(),
                anisotropy: chain.aniso.as_ref().map(|maps| {
                    maps[l]
                        .texels
                        .iter()
                        .map(|a| [a.d[0], a.d[1], a.s])
                        .collect()
                }),
            })
            .collect()
    }

    /// [`EngineLevel::anisotropy_rgb`] as RGBA8 texels (A = 255), the bytes of the 8-bit
    /// and BC7 anisotropy files.
    ///
    /// # Panics
    /// For an isotropic level (the anisotropy role is only asked of anisotropic chains).
    pub fn anisotropy_rgba8(&self) -> Vec<u8> {
        self.anisotropy_rgb()
            .expect("the anisotropy role needs an anisotropic chain")
            .iter()
            .flat_map(|t| [unorm8(t[0]), unorm8(t[1]), unorm8(t[2]), 255])
            .collect()
    }

    /// The anisotropy texture's RGB in `[0, 1]` (glTF `anisotropyTexture`: RG = `d·0.5 + 0.5`,
    /// B = `s`), or `None` for an isotropic level.
    pub fn anisotropy_rgb(&self) -> Option<Vec<[f32; 3]>> {
        self.anisotropy.as_ref().map(|a| {
            a.iter()
                .map(|t| [encode_component(t[0]), encode_component(t[1]), t[2]])
                .collect()
        })
    }
}

/// `n / |n|`, or +Z for a zero vector.
pub fn unit(n: [f32; 3]) -> [f32; 3] {
    let len = (n[0] * n[0] + n[1] * n[1] + n[2] * n[2]).sqrt();
    if len > 0.0 && len.is_finite() {
        [n[0] / len, n[1] / len, n[2] / len]
    } else {
        [0.0, 0.0, 1.0]
    }
}

/// `v ∈ [0, 1]` as an 8-bit UNORM value (round to nearest).
#[inline]
pub fn unorm8(v: f32) -> u8 {
    (v.clamp(0.0, 1.0) * 255.0).round() as u8
}

/// `v ∈ [0, 1]` as a 16-bit UNORM value (round to nearest).
#[inline]
pub fn unorm16(v: f32) -> u16 {
    (v.clamp(0.0, 1.0) * 65535.0).round() as u16
}

/// A normal component `c ∈ [−1, 1]` as `c·0.5 + 0.5`.
#[inline]
pub fn encode_component(c: f32) -> f32 {
    c * 0.5 + 0.5
}

/// The output format.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Format {
    /// Uncompressed RGBA8 normals and R8 roughness (or packed ORM), KTX2.
    Ktx2,
    /// The same levels encoded UASTC by libktx, KTX2 (KHR_texture_basisu).
    Ktx2Uastc,
    /// BC5 (or BC7) normals and BC4 roughness, DDS with DX10 headers.
    Dds,
    /// One PNG per level for normals and one for roughness.
    Png,
}

impl Named for Format {
    const ALL: &'static [Format] = &[Format::Ktx2, Format::Ktx2Uastc, Format::Dds, Format::Png];

    fn name(self) -> &'static str {
        match self {
            Format::Ktx2 => "ktx2",
            Format::Ktx2Uastc => "ktx2-uastc",
            Format::Dds => "dds",
            Format::Png => "png",
        }
    }

    fn help(self) -> &'static str {
        match self {
            Format::Ktx2 => "KTX2 R8G8B8A8_UNORM normals + R8_UNORM roughness (or packed ORM)",
            Format::Ktx2Uastc => "KTX2 UASTC (libktx), optional RDO and zstd: KHR_texture_basisu",
            Format::Dds => "DDS BC5 (or BC7) normals + BC4 roughness",
            Format::Png => "PNG per level: NAME_L.png normals, NAME_roughness_L.png roughness",
        }
    }
}

impl Format {
    /// The extension of its files (without the dot).
    pub fn extension(self) -> &'static str {
        match self {
            Format::Ktx2 | Format::Ktx2Uastc => "ktx2",
            Format::Dds => "dds",
            Format::Png => "png",
        }
    }

    /// Whether `out` ends in this format's extension (any case).
    pub fn is_named_by(self, out: &Path) -> bool {
        out.extension()
            .and_then(|e| e.to_str())
            .is_some_and(|e| e.eq_ignore_ascii_case(self.extension()))
    }
}

/// Options of [`export`]. `Default`: 8 bit, BC5, no RDO, no zstd, no packing.
#[derive(Clone, Debug, Default)]
pub struct ExportOptions {
    /// PNG bit depth: 8 (default, also for 0) or 16.
    pub bits: u8,
    /// DDS: BC7 normals (RGB) instead of BC5 (RG).
    pub bc7: bool,
    /// UASTC: rate-distortion optimization (smaller after zstd, slightly larger error).
    pub rdo: bool,
    /// UASTC: zstd supercompression level (1–22), none when `None`.
    pub zstd: Option<u32>,
    /// KTX2 formats: a metallic-roughness image (R = occlusion, B = metallic) into whose G the
    /// roughness goes: the roughness file becomes `OUT_orm.ktx2`, RGBA8.
    pub pack_mr: Option<PathBuf>,
    /// Also the anisotropy texture (`--lobe aniso` chains): [`export`] and [`encode`] set it
    /// from the chain; set it to check the outputs of a chain not yet fitted
    /// ([`check_export`]).
    pub anisotropy: bool,
}

impl ExportOptions {
    /// The first option set that `format` does not take, as `(option, the formats that take
    /// it)` (`("bits", "png")`); front ends name it in their own spelling (`--bits`, `bits=`).
    pub fn misapplied(&self, format: Format) -> Option<(&'static str, &'static str)> {
        use Format as F;
        if self.bits != 8 && self.bits != 0 && format != F::Png {
            Some(("bits", "png"))
        } else if self.bc7 && format != F::Dds {
            Some(("bc7", "dds"))
        } else if self.rdo && format != F::Ktx2Uastc {
            Some(("rdo", "ktx2-uastc"))
        } else if self.zstd.is_some() && format != F::Ktx2Uastc {
            Some(("zstd", "ktx2-uastc"))
        } else if self.pack_mr.is_some() && !matches!(format, F::Ktx2 | F::Ktx2Uastc) {
            Some(("pack_mr", "ktx2 or ktx2-uastc"))
        } else {
            None
        }
    }
}

/// The role of one exported file.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Role {
    Normal,
    Roughness,
    /// Occlusion, roughness, metallic (R, G, B).
    Orm,
    /// `KHR_materials_anisotropy`'s `anisotropyTexture`: RG = direction `d·0.5 + 0.5`,
    /// B = strength.
    Anisotropy,
}

/// `out` without its extension, as a string path prefix (`dir/name.ktx2` → `dir/name`).
fn stem_path(out: &Path, suffix: &str, ext: &str) -> PathBuf {
    let stem = out
        .file_stem()
        .map(|s| s.to_string_lossy().into_owned())
        .unwrap_or_default();
    out.with_file_name(format!("{stem}{suffix}.{ext}"))
}

/// The files [`export`] writes for `out` (in order), with their roles and, for PNG, levels.
pub fn output_paths(
    format: Format,
    out: &Path,
    levels: usize,
    opts: &ExportOptions,
) -> Vec<(PathBuf, Role, Option<usize>)> {
    let ext = format.extension();
    match format {
        Format::Ktx2 | Format::Ktx2Uastc => {
            let second = if opts.pack_mr.is_some() {
                (stem_path(out, "_orm", ext), Role::Orm, None)
            } else {
                (stem_path(out, "_roughness", ext), Role::Roughness, None)
            };
            let mut v = vec![(stem_path(out, "", ext), Role::Normal, None), second];
            if opts.anisotropy {
                v.push((stem_path(out, "_anisotropy", ext), Role::Anisotropy, None));
            }
            v
        }
        Format::Dds => {
            let mut v = vec![
                (stem_path(out, "", ext), Role::Normal, None),
                (stem_path(out, "_roughness", ext), Role::Roughness, None),
            ];
            if opts.anisotropy {
                v.push((stem_path(out, "_anisotropy", ext), Role::Anisotropy, None));
            }
            v
        }
        Format::Png => {
            let mut v = Vec::with_capacity(3 * levels);
            let mut roles = vec![("", Role::Normal), ("_roughness", Role::Roughness)];
            if opts.anisotropy {
                roles.push(("_anisotropy", Role::Anisotropy));
            }
            for (suffix, role) in roles {
                for l in 0..levels {
                    v.push((stem_path(out, &format!("{suffix}_{l}"), ext), role, Some(l)));
                }
            }
            v
        }
    }
}

/// Checks what [`export`] needs before any work: the options fit the format and the chain
/// (UASTC: level 0 a multiple of 4 on both axes; `bits` 8 or 16), no output is an input, and
/// no output exists unless `force`. `chain_path` names the chain in errors.
///
/// # Errors
/// [`IoError::InvalidInput`] (UASTC size, packing with a non-KTX2 format, bad bits),
/// [`IoError::SameAsInput`], [`IoError::OutputExists`].
pub fn check_export(
    format: Format,
    chain_path: &Path,
    (width, height, levels): (u32, u32, usize),
    out: &Path,
    opts: &ExportOptions,
    force: bool,
) -> Result<Vec<PathBuf>, IoError> {
    let invalid = |message: String| IoError::InvalidInput {
        path: chain_path.to_path_buf(),
        message,
    };
    if format == Format::Ktx2Uastc && (width % 4 != 0 || height % 4 != 0) {
        return Err(invalid(format!(
            "UASTC (KHR_texture_basisu) needs a level 0 whose width and height are multiples of 4; the chain is {width}x{height}"
        )));
    }
    if opts.bits != 0 && opts.bits != 8 && opts.bits != 16 {
        return Err(invalid(format!(
            "bit depth must be 8 or 16, not {}",
            opts.bits
        )));
    }
    if opts.pack_mr.is_some() && !matches!(format, Format::Ktx2 | Format::Ktx2Uastc) {
        return Err(invalid(format!(
            "packing into a metallic-roughness image is for the KTX2 formats, not {}",
            format.name()
        )));
    }
    if let Some(z) = opts.zstd {
        if format != Format::Ktx2Uastc || !(1..=22).contains(&z) {
            return Err(invalid(format!(
                "zstd level {z}: zstd supercompression is for ktx2-uastc, levels 1 to 22"
            )));
        }
    }
    let paths: Vec<PathBuf> = output_paths(format, out, levels, opts)
        .into_iter()
        .map(|(p, _, _)| p)
        .collect();
    let mut inputs: Vec<&Path> = vec![chain_path];
    if let Some(mr) = &opts.pack_mr {
        inputs.push(mr);
    }
    for p in &paths {
        mipfit_io::check_not_same_file(p, &inputs)?;
        if !force && std::fs::symlink_metadata(p).is_ok() {
            return Err(IoError::OutputExists { path: p.clone() });
        }
    }
    Ok(paths)
}

/// Encodes every file of `chain` in `format` for the output `out` (paths as
/// [`output_paths`]), without writing anything.
///
/// # Errors
/// [`IoError`] when the metallic-roughness image cannot be read, or an encoder fails
/// ([`IoError::InvalidInput`] naming `out`).
pub fn encode(
    format: Format,
    chain: &ParamChain,
    out: &Path,
    opts: &ExportOptions,
) -> Result<Vec<(PathBuf, Vec<u8>)>, IoError> {
    let levels = EngineLevel::from_chain(chain);
    let opts = &ExportOptions {
        anisotropy: chain.aniso.is_some(),
        ..opts.clone()
    };
    let paths = output_paths(format, out, levels.len(), opts);
    let orm = match &opts.pack_mr {
        Some(mr) => Some(ktx2_rgba8::load_mr(mr, &levels)?),
        None => None,
    };
    let mut files = Vec::with_capacity(paths.len());
    for (path, role, level) in paths {
        let bytes = match format {
            Format::Ktx2 => ktx2_rgba8::encode(&levels, role, orm.as_deref()),
            Format::Ktx2Uastc => {
                let raw = ktx2_rgba8::raw_levels(&levels, role, orm.as_deref());
                uastc::encode(&levels, role, &raw, opts).map_err(|message| {
                    IoError::InvalidInput {
                        path: path.clone(),
                        message: format!("UASTC encoding failed: {message}"),
                    }
                })?
            }
            Format::Dds => {
                dds::encode(&levels, role, opts.bc7).map_err(|message| IoError::InvalidInput {
                    path: path.clone(),
                    message: format!("DDS encoding failed: {message}"),
                })?
            }
            Format::Png => {
                let l = level.expect("png paths carry their level");
                png::encode(&levels[l], role, opts.bits == 16).map_err(|message| {
                    IoError::InvalidInput {
                        path: path.clone(),
                        message: format!("PNG encoding failed: {message}"),
                    }
                })?
            }
        };
        files.push((path, bytes));
    }
    Ok(files)
}

/// Exports `chain` (read from `chain_path`, which names it in errors) as `format` at `out`:
/// checks ([`check_export`]), encodes ([`encode`]) and writes every file atomically. Returns
/// the files written.
///
/// # Errors
/// As [`check_export`] and [`encode`]; [`IoError::Io`] when the file system refuses (nothing
/// is left behind).
pub fn export(
    format: Format,
    chain: &ParamChain,
    chain_path: &Path,
    out: &Path,
    opts: &ExportOptions,
    force: bool,
) -> Result<Vec<PathBuf>, IoError> {
    let first = chain.levels.first().ok_or_else(|| IoError::InvalidInput {
        path: chain_path.to_path_buf(),
        message: "chain has no levels".into(),
    })?;
    let opts = &ExportOptions {
        anisotropy: chain.aniso.is_some(),
        ..opts.clone()
    };
    check_export(
        format,
        chain_path,
        (first.width, first.height, chain.levels.len()),
        out,
        opts,
        force,
    )?;
    let files = encode(format, chain, out, opts)?;
    let refs: Vec<(&Path, &[u8])> = files
        .iter()
        .map(|(p, b)| (p.as_path(), b.as_slice()))
        .collect();
    mipfit_io::write_files_atomic(&refs, force)?;
    Ok(files.into_iter().map(|(p, _)| p).collect())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn roughness_mapping_round_trips_ggx_alpha() {
        // SPEC §7: p = 2/α² − 2 is the power of α; ρ² must give α back.
        for alpha in [0.05f64, 0.2, 0.5, 0.9, 1.0] {
            let p = (2.0 / (alpha * alpha) - 2.0) as f32;
            let rho = perceptual_roughness(p) as f64;
            assert!((rho * rho - alpha).abs() < 1e-5, "α {alpha}: ρ {rho}");
        }
        assert_eq!(perceptual_roughness(0.0), 1.0);
        assert!(perceptual_roughness(1e9) < 0.01);
    }

    #[test]
    fn png_paths_are_per_level() {
        let p = output_paths(Format::Png, Path::new("d/rock.png"), 2, &Default::default());
        let names: Vec<_> = p.iter().map(|(p, _, _)| p.display().to_string()).collect();
        assert_eq!(
            names,
            [
                "d/rock_0.png",
                "d/rock_1.png",
                "d/rock_roughness_0.png",
                "d/rock_roughness_1.png"
            ]
        );
    }
}
