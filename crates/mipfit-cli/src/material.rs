//! The flags that say how to read a material (normal map, power source, ks), shared by `fit`,
//! `eval`, `render`, `compare` and `view`, each defined once; and the memory budget of reading
//! one.

use crate::args::named;
use crate::exit::{require_positive, Fail};
use crate::progress::note;
use crate::Context;
use clap::Args;
use mipfit_core::{LobeMap, Named, ParamChain};
use mipfit_io::{MapChannel, MapSize, NormalReadOptions, NormalY, PowerSource};
use mipfit_render::setup::NormalSource;
use std::path::{Path, PathBuf};

/// How to read the material.
#[derive(Args, Debug, Clone)]
pub struct MaterialArgs {
    /// Normal map convention (default up; a chain's own convention where one is read).
    #[arg(long, value_parser = named::<NormalY>())]
    pub normal_y: Option<NormalY>,
    /// Replace invalid normals (zero-length, grey or non-finite) with +Z instead of failing.
    #[arg(long)]
    pub fix_invalid: bool,
    /// Constant specular power p (default 64 when no map is given).
    #[arg(long, value_name = "P", allow_negative_numbers = true, conflicts_with_all = ["roughness", "power_map", "roughness_map", "gloss_map"])]
    pub power: Option<f32>,
    /// Constant perceptual roughness ρ in (0, 1], the GGX counterpart of --power: α = ρ²,
    /// p = 2/α² − 2 (SPEC §7).
    #[arg(long, value_name = "R", allow_negative_numbers = true, conflicts_with_all = ["power_map", "roughness_map", "gloss_map"])]
    pub roughness: Option<f32>,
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
    /// Perceptual roughness map ρ: α = ρ², p = 2/α² − 2 (for --brdf ggx: the GGX roughness
    /// itself, α = ρ²).
    #[arg(long, value_name = "FILE", conflicts_with = "gloss_map")]
    pub roughness_map: Option<PathBuf>,
    /// Gloss map: ρ = 1 − gloss, then as --roughness-map.
    #[arg(long, value_name = "FILE")]
    pub gloss_map: Option<PathBuf>,
    /// Channel of the power/roughness/gloss map.
    #[arg(long, value_parser = named::<MapChannel>(), default_value = "auto")]
    pub map_channel: MapChannel,
    /// Specular scale k (ks) of every texel (default 1).
    #[arg(long, value_name = "K", allow_negative_numbers = true)]
    pub ks: Option<f32>,
}

pub use mipfit_jobs::fit::{roughness_power, DEFAULT_POWER};

pub use mipfit_jobs::fit::fit_bytes;

impl MaterialArgs {
    pub fn power_source(&self) -> PowerSource {
        let channel = self.map_channel;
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
                factor: 1.0,
            }
        } else if let Some(p) = &self.gloss_map {
            PowerSource::GlossMap {
                path: p.clone(),
                channel,
            }
        } else if let Some(r) = self.roughness {
            PowerSource::Constant(roughness_power(r))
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
            y: self.normal_y.unwrap_or_default(),
            fix_invalid: self.fix_invalid,
            ..NormalReadOptions::DEFAULT
        }
    }

    /// `normal-y=up` or `normal-y=down` (recorded in the chain's metadata).
    pub fn convention(&self) -> String {
        self.normal_options().y.as_convention().to_string()
    }

    /// The specular scale of every texel.
    pub fn ks(&self) -> f32 {
        self.ks.unwrap_or(1.0)
    }

    /// Whether a flag says where the powers come from.
    pub fn names_power(&self) -> bool {
        self.power.is_some()
            || self.roughness.is_some()
            || self.power_map.is_some()
            || self.roughness_map.is_some()
            || self.gloss_map.is_some()
    }

    /// Refuses the flags that contradict a chain's own material (`path`), naming both values:
    /// its level 0 is the decoded input and its metadata say how it was read, so a flag can
    /// only restate them.
    pub fn check_against_chain(&self, path: &Path, chain: &ParamChain) -> Result<(), Fail> {
        let recorded = &chain.info.input_convention;
        if let Some(y) = self.normal_y {
            let given = y.as_convention();
            if recorded.starts_with("normal-y=") && recorded != given {
                return Err(Fail::Usage(format!(
                    "--normal-y {} contradicts {}, which records {recorded}",
                    y.name(),
                    path.display()
                )));
            }
        }
        let level0 = &chain.levels[0];
        if let Some(k) = self.ks {
            if let Some(k0) = level0.uniform_k().filter(|&k0| k0 != k) {
                return Err(Fail::Usage(format!(
                    "--ks {k} contradicts {}, whose level 0 has k = {k0}",
                    path.display()
                )));
            }
        }
        if self.names_power() {
            let source = self.power_source();
            let same = match source {
                PowerSource::Constant(p) => level0.lobes.iter().all(|l| l.p == p),
                _ => false,
            };
            if !same {
                let flag = match &source {
                    PowerSource::Constant(_) if self.roughness.is_some() => {
                        format!("--roughness {}", self.roughness.unwrap_or_default())
                    }
                    PowerSource::Constant(p) => format!("--power {p}"),
                    PowerSource::PowerMap { path, .. } => format!("--power-map {}", path.display()),
                    PowerSource::RoughnessMap { path, .. } => {
                        format!("--roughness-map {}", path.display())
                    }
                    PowerSource::GlossMap { path, .. } => format!("--gloss-map {}", path.display()),
                };
                return Err(Fail::Usage(format!(
                    "{flag} contradicts {}, which records {} (its level 0 holds the powers)",
                    path.display(),
                    chain.info.power_source
                )));
            }
        }
        Ok(())
    }

    /// Checks the numeric flags (usage errors).
    pub fn check(&self) -> Result<(), Fail> {
        if let Some(p) = self.power {
            require_positive("--power", p)?;
        }
        if let Some(k) = self.ks {
            require_positive("--ks", k)?;
        }
        if let Some(r) = self.roughness {
            if !(r > 0.0 && r <= 1.0) {
                return Err(Fail::Usage(format!(
                    "--roughness must be in (0, 1], got {r}"
                )));
            }
        }
        require_positive("--power-scale", self.power_scale)
    }

    /// The normal map `normal` with these flags; a power map of another size is refused (the
    /// user gave both files).
    pub fn normal_source(&self, normal: &Path) -> NormalSource {
        NormalSource {
            path: normal.to_path_buf(),
            read: self.normal_options(),
            power: self.power_source(),
            ks: self.ks(),
            map_size: MapSize::Exact,
        }
    }

    /// Refuses a map whose decoding and fit (`fit`: also the fitter's working set) would need
    /// more than the budget, from the headers alone.
    pub fn check_memory(&self, normal: &Path, fit: bool, ctx: &Context) -> Result<(), Fail> {
        let h = mipfit_io::probe_image(normal)?;
        let mut needed = h.normal_map_bytes();
        if fit {
            needed += fit_bytes(h.width, h.height);
        }
        for map in self.map_paths() {
            needed += mipfit_io::probe_image(map)?.scalar_map_bytes();
        }
        let what = if fit {
            format!("fitting the {}", h.describe())
        } else {
            format!("reading the {}", h.describe())
        };
        mipfit_io::check_memory(normal, &what, needed, ctx.max_memory)?;
        Ok(())
    }

    /// Reads the level-0 lobes, printing warnings (unless `quiet`), after checking the flags
    /// and the memory budget (`fit`: the map will be fitted).
    pub fn load(&self, normal: &Path, fit: bool, ctx: &Context) -> Result<LobeMap, Fail> {
        self.check()?;
        self.check_memory(normal, fit, ctx)?;
        let (map, warnings) = self.normal_source(normal).load()?;
        print_warnings(warnings, ctx);
        Ok(map)
    }
}

/// Prints the decoders' warnings (unless `--quiet`), with the flag that answers one.
pub fn print_warnings(warnings: Vec<String>, ctx: &Context) {
    for w in warnings {
        let hint = if w.contains("name its channel") {
            " (--map-channel)"
        } else {
            ""
        };
        note(ctx.quiet, &format!("mipfit: warning: {w}{hint}"));
    }
}
