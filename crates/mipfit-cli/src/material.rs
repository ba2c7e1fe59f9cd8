//! The flags that say how to read a material (normal map, power source, ks), shared by `fit`
//! and `eval`, each defined once.

use crate::exit::{require_positive, Fail};
use crate::progress::note;
use clap::{Args, ValueEnum};
use mipfit_core::LobeMap;
use mipfit_io::{load_lobes, MapChannel, NormalReadOptions, NormalY, PowerSource};
use std::path::{Path, PathBuf};

#[derive(Clone, Copy, Debug, PartialEq, Eq, ValueEnum)]
pub enum YArg {
    /// OpenGL / glTF: green is +Y (default).
    Up,
    /// DirectX: green is −Y (flipped on reading).
    Down,
}

#[derive(Clone, Copy, Debug, PartialEq, Eq, ValueEnum)]
pub enum ChannelArg {
    Auto,
    R,
    G,
    B,
    A,
}

/// How to read the material.
#[derive(Args, Debug, Clone)]
pub struct MaterialArgs {
    /// Normal map convention: `up` (OpenGL, default) or `down` (DirectX: green flipped).
    #[arg(long, value_enum, default_value_t = YArg::Up)]
    pub normal_y: YArg,
    /// Replace zero-length or non-finite normals with +Z instead of failing.
    #[arg(long)]
    pub fix_invalid: bool,
    /// Constant specular power p (default 64 when no map is given).
    #[arg(long, value_name = "P", allow_negative_numbers = true, conflicts_with_all = ["power_map", "roughness_map", "gloss_map"])]
    pub power: Option<f32>,
    /// Grey power map: p = value × --power-scale (value in [0, 1]; EXR floats as stored).
    #[arg(long, value_name = "FILE", conflicts_with_all = ["roughness_map", "gloss_map"])]
    pub power_map: Option<PathBuf>,
    /// Scale of --power-map.
    #[arg(
        long,
        value_name = "S",
        default_value_t = 1000.0,
        requires = "power_map"
    )]
    pub power_scale: f32,
    /// Perceptual roughness map ρ: α = ρ², p = 2/α² − 2.
    #[arg(long, value_name = "FILE", conflicts_with = "gloss_map")]
    pub roughness_map: Option<PathBuf>,
    /// Gloss map: ρ = 1 − gloss, then as --roughness-map.
    #[arg(long, value_name = "FILE")]
    pub gloss_map: Option<PathBuf>,
    /// Channel of the power/roughness/gloss map (auto: grey, or R of a colour image).
    #[arg(long, value_enum, default_value_t = ChannelArg::Auto)]
    pub map_channel: ChannelArg,
    /// Specular scale k (ks) of every texel.
    #[arg(
        long,
        value_name = "K",
        default_value_t = 1.0,
        allow_negative_numbers = true
    )]
    pub ks: f32,
}

/// Default constant power when no power option is given.
pub const DEFAULT_POWER: f32 = 64.0;

impl MaterialArgs {
    pub fn power_source(&self) -> PowerSource {
        let channel = match self.map_channel {
            ChannelArg::Auto => MapChannel::Auto,
            ChannelArg::R => MapChannel::R,
            ChannelArg::G => MapChannel::G,
            ChannelArg::B => MapChannel::B,
            ChannelArg::A => MapChannel::A,
        };
        if let Some(p) = &self.power_map {
            PowerSource::PowerMap {
                path: p.clone(),
                scale: self.power_scale,
                channel,
            }
        } else if let Some(p) = &self.roughness_map {
            PowerSource::RoughnessMap {
                path: p.clone(),
                channel,
            }
        } else if let Some(p) = &self.gloss_map {
            PowerSource::GlossMap {
                path: p.clone(),
                channel,
            }
        } else {
            PowerSource::Constant(self.power.unwrap_or(DEFAULT_POWER))
        }
    }

    /// The input files (for the output-is-an-input check).
    pub fn map_paths(&self) -> Vec<&Path> {
        [&self.power_map, &self.roughness_map, &self.gloss_map]
            .into_iter()
            .flatten()
            .map(|p| p.as_path())
            .collect()
    }

    pub fn normal_options(&self) -> NormalReadOptions {
        NormalReadOptions {
            y: if self.normal_y == YArg::Down {
                NormalY::Down
            } else {
                NormalY::Up
            },
            fix_invalid: self.fix_invalid,
        }
    }

    /// `normal-y=up` or `normal-y=down` (recorded in the chain's metadata).
    pub fn convention(&self) -> String {
        format!(
            "normal-y={}",
            if self.normal_y == YArg::Down {
                "down"
            } else {
                "up"
            }
        )
    }

    /// Reads the level-0 lobes, printing warnings (unless `quiet`).
    pub fn load(&self, normal: &Path, quiet: bool) -> Result<LobeMap, Fail> {
        if let Some(p) = self.power {
            require_positive("--power", p)?;
        }
        require_positive("--ks", self.ks)?;
        require_positive("--power-scale", self.power_scale)?;
        let (map, warnings, fixed) = load_lobes(
            normal,
            &self.normal_options(),
            &self.power_source(),
            self.ks,
        )?;
        for w in warnings {
            note(quiet, &format!("mipfit: warning: {w}"));
        }
        if fixed > 0 {
            note(
                quiet,
                &format!(
                    "mipfit: {}: replaced {fixed} invalid normals with +Z (--fix-invalid)",
                    normal.display()
                ),
            );
        }
        Ok(map)
    }
}
