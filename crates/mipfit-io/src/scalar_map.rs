//! Scalar maps (specular power, roughness, gloss) and the level-0 lobes made from a normal map
//! plus a power source.
//!
//! Based on: SPEC §3 (level 0 = the decoded input; `f_i(H) = k_i p_i max(0, N_i·H)^(p_i)`) and
//! the roughness convention of `mipfit_core::lobe::power_from_roughness` (`α = ρ²`,
//! `p = 2/α² − 2`, the map of Unity HDRP, Unreal and TheRealMJP/SpecularAA).
//!
//! Values: 8/16-bit files read as `code / max` in `[0, 1]`, linearly (a PNG declaring sRGB gets
//! one warning, as for normal maps); OpenEXR float files as stored. The power sources map values
//! to powers as follows, then clamp to `[MIN_POWER, MAX_POWER]`:
//! - power map: `p = value · scale`;
//! - roughness map: `p = power_from_roughness(ρ)`, `ρ = min(value, 1)`;
//! - gloss map: `ρ = 1 − min(value, 1)`, then as roughness.
//!
//! A map must have the normal map's size ([`MapSize::Exact`], the default: a map of another
//! size given by a user is a mistake), unless the caller asks for [`MapSize::Resample`] (a glTF
//! material, whose textures are sampled independently at the same UV): the values are then
//! resampled to the normal map's size by [`crate::resample::resample`] before the mapping to
//! powers.
//!
//! Limitations: one channel per map.

use std::path::{Path, PathBuf};

use mipfit_core::lobe::{power_from_roughness, MAX_POWER, MIN_POWER};
use mipfit_core::{Lobe, LobeMap};

use crate::decode::{decode_image, pixels, Pixels};
use crate::error::IoError;
use crate::normal_map::NormalReadOptions;
use crate::resample::resample;

/// Which channel of a map file holds the value.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Hash)]
pub enum MapChannel {
    /// Grey images: the grey channel. Colour images: red, with a warning when R, G and B differ
    /// by more than 8/255 somewhere (the map is then probably packed, e.g. ORM).
    #[default]
    Auto,
    /// Red (the grey channel of a grey image).
    R,
    /// Green (the grey channel of a grey image).
    G,
    /// Blue (the grey channel of a grey image).
    B,
    /// Alpha; an error for images without alpha.
    A,
}

impl mipfit_core::Named for MapChannel {
    const ALL: &'static [MapChannel] = &[
        MapChannel::Auto,
        MapChannel::R,
        MapChannel::G,
        MapChannel::B,
        MapChannel::A,
    ];

    fn name(self) -> &'static str {
        match self {
            MapChannel::Auto => "auto",
            MapChannel::R => "r",
            MapChannel::G => "g",
            MapChannel::B => "b",
            MapChannel::A => "a",
        }
    }

    fn help(self) -> &'static str {
        match self {
            MapChannel::Auto => "grey, or R of a colour image (warned when R, G and B differ)",
            MapChannel::R => "red",
            MapChannel::G => "green (glTF packs roughness there)",
            MapChannel::B => "blue",
            MapChannel::A => "alpha",
        }
    }
}

/// A decoded one-channel map, row-major from the file's first row.
#[derive(Clone, Debug, PartialEq)]
pub struct ScalarMap {
    pub width: u32,
    pub height: u32,
    /// `width × height` values: in `[0, 1]` for integer files, as stored for float files.
    pub values: Vec<f32>,
    /// Non-fatal remarks, each one line naming the file.
    pub warnings: Vec<String>,
}

/// Largest difference between R, G and B (in `[0, 1]` units) that [`MapChannel::Auto`] accepts
/// silently.
const AUTO_CHANNEL_TOLERANCE: f32 = 8.0 / 255.0;

/// Reads one channel of a map file (PNG 8/16-bit grey or colour, JPEG, TGA, OpenEXR float).
///
/// # Errors
/// - [`IoError::Io`], [`IoError::Decode`], [`IoError::Unsupported`]: as for
///   [`read_normal_map`].
/// - [`IoError::NoAlphaChannel`]: [`MapChannel::A`] on an image without alpha.
/// - [`IoError::InvalidInput`]: zero-size image; a non-finite value in a float file.
pub fn read_scalar_map(path: &Path, channel: MapChannel) -> Result<ScalarMap, IoError> {
    let (img, mut warnings) = decode_image(path)?;
    let px = pixels(path, &img)?;
    let colour = px.channels >= 3;
    let has_alpha = px.channels == 2 || px.channels == 4;
    let c = match channel {
        MapChannel::Auto | MapChannel::R => 0,
        MapChannel::G if colour => 1,
        MapChannel::B if colour => 2,
        MapChannel::G | MapChannel::B => 0,
        MapChannel::A if has_alpha => px.channels - 1,
        MapChannel::A => {
            return Err(IoError::NoAlphaChannel {
                path: path.to_path_buf(),
            })
        }
    };
    if channel == MapChannel::Auto && colour {
        if let Some(t) = first_colour_texel(&px) {
            let w = px.width as usize;
            warnings.push(format!(
                "{}: R, G and B differ by more than 8/255 (first at texel ({}, {})); using R \
                 (a packed map? name its channel)",
                path.display(),
                t % w,
                t / w
            ));
        }
    }
    let n = px.len();
    let mut values = Vec::with_capacity(n);
    for t in 0..n {
        let v = px.value(t, c);
        if !v.is_finite() {
            let w = px.width as usize;
            return Err(IoError::invalid(
                path,
                format!("value {v} at texel ({}, {}) is not finite", t % w, t / w),
            ));
        }
        values.push(v);
    }
    Ok(ScalarMap {
        width: px.width,
        height: px.height,
        values,
        warnings,
    })
}

fn first_colour_texel(px: &Pixels<'_>) -> Option<usize> {
    (0..px.len()).find(|&t| {
        let (r, g, b) = (px.value(t, 0), px.value(t, 1), px.value(t, 2));
        (r - g).abs() > AUTO_CHANNEL_TOLERANCE
            || (r - b).abs() > AUTO_CHANNEL_TOLERANCE
            || (g - b).abs() > AUTO_CHANNEL_TOLERANCE
    })
}

/// What [`load_lobes`] does with a power, roughness or gloss map whose size differs from the
/// normal map's.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Hash)]
pub enum MapSize {
    /// Refuse it, naming both sizes (the default: a map given for a normal map must match it).
    #[default]
    Exact,
    /// Resample its values to the normal map's size ([`crate::resample::resample`], the
    /// triangle filter) before mapping them to powers: a glTF material's
    /// `metallicRoughnessTexture` and `normalTexture` need not have the same size.
    Resample,
}

/// Where the level-0 specular powers come from.
#[derive(Clone, Debug, PartialEq)]
pub enum PowerSource {
    /// One power for every texel (finite, `> 0`).
    Constant(f32),
    /// A map of powers: `p = value · scale` (`scale` finite, `> 0`; e.g. 10000 for a `[0, 1]`
    /// 16-bit map of powers up to 10000).
    PowerMap {
        path: PathBuf,
        scale: f32,
        channel: MapChannel,
    },
    /// A perceptual-roughness map: `p = power_from_roughness(ρ)` of `ρ = factor · value`
    /// (`factor` 1 unless a glTF material's `roughnessFactor` scales its texture).
    RoughnessMap {
        path: PathBuf,
        channel: MapChannel,
        factor: f32,
    },
    /// A gloss (smoothness) map: `ρ = 1 − gloss`, then as roughness.
    GlossMap { path: PathBuf, channel: MapChannel },
}

impl PowerSource {
    /// A short description for chain metadata (`ChainInfo::power_source`), e.g. `power=64`,
    /// `power-map=p.png*10000`, `roughness-map=r.png`, `gloss-map=g.png:a`.
    pub fn describe(&self) -> String {
        fn ch(c: MapChannel) -> &'static str {
            match c {
                MapChannel::Auto => "",
                MapChannel::R => ":r",
                MapChannel::G => ":g",
                MapChannel::B => ":b",
                MapChannel::A => ":a",
            }
        }
        match self {
            PowerSource::Constant(p) => format!("power={p}"),
            PowerSource::PowerMap {
                path,
                scale,
                channel,
            } => {
                format!("power-map={}{}*{scale}", path.display(), ch(*channel))
            }
            PowerSource::RoughnessMap {
                path,
                channel,
                factor,
            } => {
                let f = if *factor == 1.0 {
                    String::new()
                } else {
                    format!("*{factor}")
                };
                format!("roughness-map={}{}{f}", path.display(), ch(*channel))
            }
            PowerSource::GlossMap { path, channel } => {
                format!("gloss-map={}{}", path.display(), ch(*channel))
            }
        }
    }
}

/// Builds the level-0 lobes: normals from `normal`, powers from `power`, `k = ks` everywhere;
/// a map of another size than the normal map's is refused or resampled as `size` says.
///
/// Powers are clamped to `[MIN_POWER, MAX_POWER]` (after the mapping of the module docs).
/// Returns the map, the warnings of all files read, and the number of invalid normals replaced
/// (see [`NormalReadOptions::fix_invalid`]).
///
/// # Errors
/// Everything [`read_normal_map`] and [`read_scalar_map`] return, and [`IoError::InvalidInput`]
/// for: a constant power or `scale` that is not finite and `> 0`; `ks` not finite and `> 0`
/// (these name the normal map's path); with [`MapSize::Exact`], a map whose size differs from
/// the normal map's (naming both sizes); a negative map value.
pub fn load_lobes(
    normal: &Path,
    nopts: &NormalReadOptions,
    power: &PowerSource,
    ks: f32,
    size: MapSize,
) -> Result<(LobeMap, Vec<String>, usize), IoError> {
    let (mut rows, warnings) = LobeRows::open(normal, nopts, power, ks, size)?;
    let fixed = rows.normals.fixed_invalid;
    let map = LobeMap {
        width: rows.width(),
        height: rows.height(),
        lobes: rows.rows(0, rows.height())?,
    };
    Ok((map, warnings, fixed))
}

/// The level-0 lobes of a normal map and its sharpness source, made row by row on request
/// (the streamed fit): the normal map and any sharpness map are decoded and checked once, and
/// only their samples (and the map's values) are kept. [`load_lobes`] is `open` and every row.
pub struct LobeRows {
    normals: crate::normal_map::NormalRows,
    /// One power per texel, or `None` for a constant `constant`.
    powers: Option<Vec<f32>>,
    constant: f32,
    ks: f32,
}

impl LobeRows {
    /// Decodes and checks the files as [`load_lobes`] does; returns the rows and the warnings
    /// of all files read.
    ///
    /// # Errors
    /// As [`load_lobes`].
    pub fn open(
        normal: &Path,
        nopts: &NormalReadOptions,
        power: &PowerSource,
        ks: f32,
        size: MapSize,
    ) -> Result<(Self, Vec<String>), IoError> {
        Self::open_with(normal, nopts, power, ks, size, false)
    }

    /// As [`LobeRows::open`], with the normal map read as
    /// [`crate::NormalRows::open_streaming`] does (a PNG decoded row by row, never whole).
    ///
    /// # Errors
    /// As [`load_lobes`].
    pub fn open_streaming(
        normal: &Path,
        nopts: &NormalReadOptions,
        power: &PowerSource,
        ks: f32,
        size: MapSize,
    ) -> Result<(Self, Vec<String>), IoError> {
        Self::open_with(normal, nopts, power, ks, size, true)
    }

    fn open_with(
        normal: &Path,
        nopts: &NormalReadOptions,
        power: &PowerSource,
        ks: f32,
        size: MapSize,
        streaming: bool,
    ) -> Result<(Self, Vec<String>), IoError> {
        check_scalars(normal, power, ks)?;
        let mut normals = if streaming {
            crate::normal_map::NormalRows::open_streaming(normal, nopts)?
        } else {
            crate::normal_map::NormalRows::open(normal, nopts)?
        };
        let mut warnings = std::mem::take(&mut normals.warnings);
        let clamp = |p: f64| p.clamp(MIN_POWER, MAX_POWER) as f32;
        let dims = (normals.width, normals.height);
        // A sharpness map's values as powers, through `power_of` (the module docs' mappings).
        let mut read = |path: &Path, channel: MapChannel, power_of: &dyn Fn(f64) -> f64| {
            let map = read_matching(path, channel, normal, dims, size)?;
            warnings.extend(map.warnings.iter().cloned());
            let v: Vec<f32> = map
                .values
                .iter()
                .map(|&v| clamp(power_of(v as f64)))
                .collect();
            Ok::<_, IoError>((Some(v), 0.0))
        };
        let (powers, constant) = match power {
            PowerSource::Constant(p) => (None, clamp(*p as f64)),
            PowerSource::PowerMap {
                path,
                scale,
                channel,
            } => read(path, *channel, &|v| v * *scale as f64)?,
            PowerSource::RoughnessMap {
                path,
                channel,
                factor,
            } => read(path, *channel, &|v| {
                power_from_roughness((*factor as f64 * v).min(1.0))
            })?,
            PowerSource::GlossMap { path, channel } => {
                read(path, *channel, &|v| power_from_roughness(1.0 - v.min(1.0)))?
            }
        };
        Ok((
            LobeRows {
                normals,
                powers,
                constant,
                ks,
            },
            warnings,
        ))
    }

    /// Width of level 0.
    pub fn width(&self) -> u32 {
        self.normals.width
    }

    /// Height of level 0.
    pub fn height(&self) -> u32 {
        self.normals.height
    }

    /// How many invalid normals are replaced by `+Z`.
    pub fn fixed_invalid(&self) -> usize {
        self.normals.fixed_invalid
    }

    /// The lobes of rows `y0..y0 + rows`, row-major.
    ///
    /// # Errors
    /// As [`crate::NormalRows::rows`].
    ///
    /// # Panics
    /// If the rows run past the map.
    pub fn rows(&mut self, y0: u32, rows: u32) -> Result<Vec<Lobe>, IoError> {
        let normals = self.normals.rows(y0, rows)?;
        let first = y0 as usize * self.width() as usize;
        Ok(normals
            .into_iter()
            .enumerate()
            .map(|(i, n)| Lobe {
                n,
                k: self.ks,
                p: match &self.powers {
                    Some(p) => p[first + i],
                    None => self.constant,
                },
            })
            .collect())
    }
}

/// The scalar options of [`load_lobes`], checked (errors name the normal map).
fn check_scalars(normal: &Path, power: &PowerSource, ks: f32) -> Result<(), IoError> {
    if !(ks.is_finite() && ks > 0.0) {
        return Err(IoError::invalid(
            normal,
            format!("specular scale ks must be finite and > 0 (got {ks})"),
        ));
    }
    match power {
        PowerSource::Constant(p) if !(p.is_finite() && *p > 0.0) => {
            return Err(IoError::invalid(
                normal,
                format!("specular power must be finite and > 0 (got {p})"),
            ));
        }
        PowerSource::RoughnessMap { factor, .. } if !(factor.is_finite() && *factor >= 0.0) => {
            return Err(IoError::invalid(
                normal,
                format!("roughness factor must be finite and >= 0 (got {factor})"),
            ));
        }
        PowerSource::PowerMap { scale, .. } if !(scale.is_finite() && *scale > 0.0) => {
            return Err(IoError::invalid(
                normal,
                format!("power map scale must be finite and > 0 (got {scale})"),
            ));
        }
        _ => {}
    }
    Ok(())
}

/// Reads a scalar map, checks its values for sign, and checks its size against the normal
/// map's `(width, height)` or resamples it to that size.
fn read_matching(
    path: &Path,
    channel: MapChannel,
    normal: &Path,
    (width, height): (u32, u32),
    size: MapSize,
) -> Result<ScalarMap, IoError> {
    let mut map = read_scalar_map(path, channel)?;
    if (map.width, map.height) != (width, height) && size == MapSize::Exact {
        return Err(IoError::invalid(
            path,
            format!(
                "map is {}x{} but the normal map {} is {width}x{height}",
                map.width,
                map.height,
                normal.display()
            ),
        ));
    }
    if let Some(t) = map.values.iter().position(|&v| v < 0.0) {
        let w = map.width as usize;
        return Err(IoError::invalid(
            path,
            format!(
                "negative value {} at texel ({}, {})",
                map.values[t],
                t % w,
                t / w
            ),
        ));
    }
    if (map.width, map.height) != (width, height) {
        map.values = resample(&map.values, map.width, map.height, width, height);
        (map.width, map.height) = (width, height);
    }
    Ok(map)
}
