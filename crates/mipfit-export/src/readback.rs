//! Reading an exported file set back and measuring what quantization and compression added.
//!
//! [`read_exported`] takes the normal file of a set (`OUT.ktx2`, `OUT.dds`, or `OUT_0.png`;
//! `OUT.png` also names a PNG set) and finds its roughness file by the naming of
//! [`crate::output_paths`]. UASTC is decoded by libktx's transcoder, BCn by `bcdec_rs`.
//! [`compare`] scores the decoded levels against the float chain: per level, the angle between
//! the decoded normal (renormalized; z rebuilt for BC5) and the chain's, and `|Δρ|` against
//! [`crate::perceptual_roughness`] of the chain's sharpness.

use std::path::{Path, PathBuf};

use ddsfile::{Dds, DxgiFormat};
use mipfit_io::IoError;

use crate::{EngineLevel, Format};

/// One decoded level: normals as the file stores them decoded to `[−1, 1]` (not renormalized:
/// their length shows the quantization), and roughness in `[0, 1]`.
#[derive(Clone, Debug)]
pub struct DecodedLevel {
    pub width: u32,
    pub height: u32,
    pub normals: Vec<[f32; 3]>,
    pub roughness: Vec<f32>,
}

/// A decoded file set.
#[derive(Clone, Debug)]
pub struct Exported {
    pub format: Format,
    /// What the files hold, e.g. `R8G8B8A8_UNORM + R8_UNORM`.
    pub encoding: String,
    pub files: Vec<PathBuf>,
    pub levels: Vec<DecodedLevel>,
}

fn read(path: &Path) -> Result<Vec<u8>, IoError> {
    std::fs::read(path).map_err(|error| IoError::Io {
        path: path.to_path_buf(),
        op: "read",
        error,
    })
}

fn decode_err(path: &Path, message: impl Into<String>) -> IoError {
    IoError::Decode {
        path: path.to_path_buf(),
        message: message.into(),
    }
}

fn with_suffix(path: &Path, suffix: &str, ext: &str) -> PathBuf {
    let stem = path
        .file_stem()
        .map(|s| s.to_string_lossy().into_owned())
        .unwrap_or_default();
    path.with_file_name(format!("{stem}{suffix}.{ext}"))
}

/// Decodes a normal texel `v ∈ [0, 1]³` (`two`: only x and y stored, z rebuilt).
fn decode_normal(v: [f32; 3], two: bool) -> [f32; 3] {
    let x = v[0] * 2.0 - 1.0;
    let y = v[1] * 2.0 - 1.0;
    let z = if two {
        (1.0 - x * x - y * y).max(0.0).sqrt()
    } else {
        v[2] * 2.0 - 1.0
    };
    [x, y, z]
}

/// Reads the exported set whose normal file is `path`.
///
/// # Errors
/// [`IoError`] naming the file that is missing, unreadable or not an export of mipfit.
pub fn read_exported(path: &Path) -> Result<Exported, IoError> {
    let ext = path
        .extension()
        .and_then(|e| e.to_str())
        .map(|e| e.to_ascii_lowercase())
        .unwrap_or_default();
    match ext.as_str() {
        "ktx2" => read_ktx2_set(path),
        "dds" => read_dds_set(path),
        "png" => read_png_set(path),
        _ => Err(IoError::Unsupported {
            path: path.to_path_buf(),
            message: "not an exported file (.ktx2, .dds or .png)".into(),
        }),
    }
}

/// Decodes one KTX2 file to RGBA8 levels: (width, height, levels, UASTC?, what it is).
/// A decoded KTX2 file: width, height, RGBA8 levels, whether it was UASTC, what it held.
type Ktx2Decoded = (u32, u32, Vec<Vec<[u8; 4]>>, bool, String);

/// A decoded DDS file: its format and its levels (width, height, RGBA8 texels).
type DdsDecoded = (DxgiFormat, Vec<(u32, u32, Vec<[u8; 4]>)>);

fn decode_ktx2(path: &Path) -> Result<Ktx2Decoded, IoError> {
    let bytes = read(path)?;
    let reader = ::ktx2::Reader::new(&bytes[..])
        .map_err(|e| decode_err(path, format!("not a KTX2 file: {e}")))?;
    let header = reader.header();
    let (w, h) = (header.pixel_width, header.pixel_height);
    match header.format.map(|f| f.value()) {
        None => {
            let (w, h, levels) =
                crate::uastc::decode_rgba8(&bytes).map_err(|e| decode_err(path, e))?;
            let levels = levels
                .into_iter()
                .map(|l| {
                    l.chunks_exact(4)
                        .map(|c| [c[0], c[1], c[2], c[3]])
                        .collect()
                })
                .collect();
            let zstd = if header.supercompression_scheme.is_some() {
                " + zstd"
            } else {
                ""
            };
            Ok((w, h, levels, true, format!("UASTC{zstd}")))
        }
        Some(
            f @ (mipfit_io::ktx2::VK_FORMAT_R8G8B8A8_UNORM | mipfit_io::ktx2::VK_FORMAT_R8_UNORM),
        ) => {
            let c = if f == mipfit_io::ktx2::VK_FORMAT_R8_UNORM {
                1
            } else {
                4
            };
            let mut levels = Vec::new();
            for (l, level) in reader.levels().enumerate() {
                let n = (w >> l).max(1) as usize * (h >> l).max(1) as usize;
                if level.data.len() != n * c {
                    return Err(decode_err(
                        path,
                        format!("level {l} has {} bytes", level.data.len()),
                    ));
                }
                levels.push(
                    level
                        .data
                        .chunks_exact(c)
                        .map(|t| {
                            if c == 1 {
                                [t[0], 0, 0, 0]
                            } else {
                                [t[0], t[1], t[2], t[3]]
                            }
                        })
                        .collect(),
                );
            }
            let name = if c == 1 { "R8_UNORM" } else { "R8G8B8A8_UNORM" };
            Ok((w, h, levels, false, name.to_string()))
        }
        Some(f) => Err(IoError::Unsupported {
            path: path.to_path_buf(),
            message: format!("vkFormat {f} is not one that mipfit exports"),
        }),
    }
}

fn read_ktx2_set(path: &Path) -> Result<Exported, IoError> {
    let (w, h, normals, uastc, what) = decode_ktx2(path)?;
    let rough_path = with_suffix(path, "_roughness", "ktx2");
    let orm_path = with_suffix(path, "_orm", "ktx2");
    let (second, channel) = if rough_path.is_file() {
        (rough_path, 0)
    } else if orm_path.is_file() {
        (orm_path, 1)
    } else {
        return Err(IoError::Io {
            path: rough_path,
            op: "read",
            error: std::io::Error::new(
                std::io::ErrorKind::NotFound,
                "no roughness file (nor _orm)",
            ),
        });
    };
    let (rw, rh, rough, _, rwhat) = decode_ktx2(&second)?;
    if (rw, rh, rough.len()) != (w, h, normals.len()) {
        return Err(IoError::InvalidInput {
            path: second,
            message: format!(
                "{rw}x{rh}, {} levels: does not match {}",
                rough.len(),
                path.display()
            ),
        });
    }
    let levels = normals
        .iter()
        .zip(&rough)
        .enumerate()
        .map(|(l, (n, r))| DecodedLevel {
            width: (w >> l).max(1),
            height: (h >> l).max(1),
            normals: n
                .iter()
                .map(|t| decode_normal([t[0], t[1], t[2]].map(|v| v as f32 / 255.0), false))
                .collect(),
            roughness: r.iter().map(|t| t[channel] as f32 / 255.0).collect(),
        })
        .collect();
    Ok(Exported {
        format: if uastc {
            Format::Ktx2Uastc
        } else {
            Format::Ktx2
        },
        encoding: format!(
            "{what} + {rwhat}{}",
            if channel == 1 { " (G of ORM)" } else { "" }
        ),
        files: vec![path.to_path_buf(), second],
        levels,
    })
}

/// Decodes one DDS file: (format, levels of (w, h, texels)).
fn decode_dds(path: &Path) -> Result<DdsDecoded, IoError> {
    let bytes = read(path)?;
    let dds =
        Dds::read(&bytes[..]).map_err(|e| decode_err(path, format!("not a DDS file: {e}")))?;
    let format = dds
        .get_dxgi_format()
        .filter(|f| {
            matches!(
                f,
                DxgiFormat::BC4_UNorm | DxgiFormat::BC5_UNorm | DxgiFormat::BC7_UNorm
            )
        })
        .ok_or_else(|| IoError::Unsupported {
            path: path.to_path_buf(),
            message: "not a BC4/BC5/BC7 DDS file with a DX10 header".into(),
        })?;
    let (w0, h0) = (dds.get_width(), dds.get_height());
    let data = dds
        .get_data(0)
        .map_err(|e| decode_err(path, e.to_string()))?;
    let mut offset = 0;
    let mut levels = Vec::new();
    for l in 0..dds.get_num_mipmap_levels() {
        let (w, h) = ((w0 >> l).max(1), (h0 >> l).max(1));
        let (texels, next) = crate::dds::decode_level(data, offset, format, w, h)
            .map_err(|e| decode_err(path, e))?;
        offset = next;
        levels.push((w, h, texels));
    }
    Ok((format, levels))
}

fn read_dds_set(path: &Path) -> Result<Exported, IoError> {
    let (format, normals) = decode_dds(path)?;
    let second = with_suffix(path, "_roughness", "dds");
    let (rformat, rough) = decode_dds(&second)?;
    if rough.len() != normals.len() || rough[0].0 != normals[0].0 || rough[0].1 != normals[0].1 {
        return Err(IoError::InvalidInput {
            path: second,
            message: format!("its levels do not match {}", path.display()),
        });
    }
    let two = format == DxgiFormat::BC5_UNorm;
    let levels = normals
        .into_iter()
        .zip(rough)
        .map(|((w, h, n), (_, _, r))| DecodedLevel {
            width: w,
            height: h,
            normals: n
                .iter()
                .map(|t| decode_normal([t[0], t[1], t[2]].map(|v| v as f32 / 255.0), two))
                .collect(),
            roughness: r.iter().map(|t| t[0] as f32 / 255.0).collect(),
        })
        .collect();
    Ok(Exported {
        format: Format::Dds,
        encoding: format!("{format:?} + {rformat:?}"),
        files: vec![path.to_path_buf(), second],
        levels,
    })
}

fn decode_png(path: &Path) -> Result<image::DynamicImage, IoError> {
    let bytes = read(path)?;
    image::load_from_memory_with_format(&bytes, image::ImageFormat::Png)
        .map_err(|e| decode_err(path, format!("cannot decode PNG: {e}")))
}

fn read_png_set(path: &Path) -> Result<Exported, IoError> {
    // `OUT_0.png` or `OUT.png` names the set `OUT`.
    let stem = path
        .file_stem()
        .map(|s| s.to_string_lossy().into_owned())
        .unwrap_or_default();
    let base_stem = stem.strip_suffix("_0").unwrap_or(&stem).to_string();
    let base = path.with_file_name(format!("{base_stem}.png"));
    let mut levels = Vec::new();
    let mut files = Vec::new();
    let mut sixteen = false;
    loop {
        let l = levels.len();
        let np = with_suffix(&base, &format!("_{l}"), "png");
        if l > 0 && !np.is_file() {
            break;
        }
        let rp = with_suffix(&base, &format!("_roughness_{l}"), "png");
        let n = decode_png(&np)?;
        let r = decode_png(&rp)?;
        sixteen |= matches!(
            n.color(),
            image::ColorType::Rgb16 | image::ColorType::Rgba16
        );
        if (n.width(), n.height()) != (r.width(), r.height()) {
            return Err(IoError::InvalidInput {
                path: rp,
                message: format!(
                    "{}x{} does not match {}",
                    r.width(),
                    r.height(),
                    np.display()
                ),
            });
        }
        let (w, h) = (n.width(), n.height());
        let n = n.to_rgb32f();
        let r = r.to_luma32f();
        levels.push(DecodedLevel {
            width: w,
            height: h,
            normals: n.pixels().map(|p| decode_normal(p.0, false)).collect(),
            roughness: r.pixels().map(|p| p.0[0]).collect(),
        });
        files.push(np);
        files.push(rp);
        if (w, h) == (1, 1) {
            break;
        }
    }
    Ok(Exported {
        format: Format::Png,
        encoding: if sixteen { "PNG 16-bit" } else { "PNG 8-bit" }.to_string(),
        files,
        levels,
    })
}

/// What the export added to one level.
#[derive(Clone, Debug, PartialEq)]
pub struct LevelError {
    pub level: usize,
    pub width: u32,
    pub height: u32,
    /// Mean and largest angle between decoded and chain normals, degrees.
    pub mean_angle_deg: f64,
    pub max_angle_deg: f64,
    /// Mean and largest `|ρ_decoded − ρ_chain|`.
    pub mean_abs_roughness: f64,
    pub max_abs_roughness: f64,
}

/// The angle between `a` and `b` in degrees, in `f64` as `atan2(|a × b|, a · b)` (accurate
/// for small angles, where `acos` of a rounded dot product is not).
pub fn angle_deg(a: [f32; 3], b: [f32; 3]) -> f64 {
    let a = a.map(f64::from);
    let b = b.map(f64::from);
    let cross = [
        a[1] * b[2] - a[2] * b[1],
        a[2] * b[0] - a[0] * b[2],
        a[0] * b[1] - a[1] * b[0],
    ];
    let sin = (cross[0] * cross[0] + cross[1] * cross[1] + cross[2] * cross[2]).sqrt();
    let cos = a[0] * b[0] + a[1] * b[1] + a[2] * b[2];
    sin.atan2(cos).to_degrees()
}

/// Per-level errors of `exported` against the chain's levels (`EngineLevel::from_chain`).
///
/// # Errors
/// A message when the level counts or sizes differ.
pub fn compare(chain: &[EngineLevel], exported: &Exported) -> Result<Vec<LevelError>, String> {
    if chain.len() != exported.levels.len() {
        return Err(format!(
            "{} levels, the chain has {}",
            exported.levels.len(),
            chain.len()
        ));
    }
    let mut out = Vec::with_capacity(chain.len());
    for (l, (c, e)) in chain.iter().zip(&exported.levels).enumerate() {
        if (c.width, c.height) != (e.width, e.height) {
            return Err(format!(
                "level {l} is {}x{}, the chain's is {}x{}",
                e.width, e.height, c.width, c.height
            ));
        }
        let (mut sa, mut ma, mut sr, mut mr) = (0.0f64, 0.0f64, 0.0f64, 0.0f64);
        for i in 0..c.normals.len() {
            let a = angle_deg(e.normals[i], c.normals[i]);
            sa += a;
            ma = ma.max(a);
            let r = (e.roughness[i] as f64 - c.roughness[i] as f64).abs();
            sr += r;
            mr = mr.max(r);
        }
        let n = c.normals.len().max(1) as f64;
        out.push(LevelError {
            level: l,
            width: c.width,
            height: c.height,
            mean_angle_deg: sa / n,
            max_angle_deg: ma,
            mean_abs_roughness: sr / n,
            max_abs_roughness: mr,
        });
    }
    Ok(out)
}
