//! The fit job: a normal map (and where its sharpness comes from) fitted into a chain, with
//! the metadata `mipfit fit` records. `mipfit fit`, `mipfit batch` and the Python package's
//! `mipfit.fit` all run [`fit_level0`], and the file-based ones [`FitJob`], so that their
//! chains are byte-identical.

use mipfit_core::aniso::{build_chain_aniso, AnisoLevelReport, AnisoOptions, LobeShape};
use mipfit_core::fit::LevelReport;
use mipfit_core::{build_chain_owned, FitOptions, LobeMap, Named, ParamChain};
use mipfit_io::{IoError, MapSize, NormalReadOptions, PowerSource};
use std::path::{Path, PathBuf};

/// Bytes the fitter needs per level-0 texel at its peak, beside the decoded input: the chain
/// (20 B per texel over all levels, 27 B), the level-1 footprint moments and targets kept
/// while level 2 is built (about 60 B), and the rest of the working set. Measured peak RSS of
/// `mipfit fit` on the rock map: 126 MB at 1024², 544 MB at 2048², 1.71 GiB at 4096²
/// (107–130 B per texel, benches/README.md); 160 leaves a margin.
pub const FIT_BYTES_PER_TEXEL: u64 = 160;

/// `mipfit fit`'s constant power when no sharpness is given.
pub const DEFAULT_POWER: f32 = 64.0;

/// The sharpness of constant perceptual roughness `ρ` (`--roughness`): `α = ρ²`,
/// `p = 2/α² − 2` ([`mipfit_core::model::ggx::sharpness_of_alpha`]), clamped to the powers the
/// fitter accepts.
pub fn roughness_power(rho: f32) -> f32 {
    let alpha = (rho as f64 * rho as f64).max(1e-6);
    mipfit_core::model::ggx::sharpness_of_alpha(alpha)
        .clamp(mipfit_core::lobe::MIN_POWER, mipfit_core::lobe::MAX_POWER) as f32
}

/// What fitting a `w × h` map needs, beside decoding it.
pub fn fit_bytes(w: u32, h: u32) -> u64 {
    w as u64 * h as u64 * FIT_BYTES_PER_TEXEL + (64 << 20)
}

/// Level-0 texels in one band of a streamed fit ([`fit_streamed`]).
pub const STREAM_BAND_TEXELS: u64 = 1 << 20;

/// Maps of more texels than this are fitted band by band when they can be
/// ([`mipfit_core::fit::streamed::can_stream`]): 2048², where the whole-map fit holds about
/// 0.5 GB.
pub const STREAM_ABOVE_TEXELS: u64 = 1 << 22;

/// Bytes a streamed fit needs per level-0 texel of its band at its peak, beside the decoded
/// input: the band's lobes and texels (40 B), its shading for the distant level's 24
/// light/view pairs twice over (about 200 B), its level-1 moments and targets (about 70 B),
/// and the rest of the working set.
pub const STREAM_BYTES_PER_BAND_TEXEL: u64 = 480;

/// What the streamed fit of a `w × h` map in bands of `band_rows` rows needs beside decoding
/// it: one band's working set and the assembled level above the bands (at the whole-map
/// fit's rate per texel).
pub fn streamed_fit_bytes(w: u32, h: u32, band_rows: u32) -> u64 {
    let band = w as u64 * band_rows as u64;
    let top = band_rows.trailing_zeros();
    let above = mipfit_core::level_size(w, top) as u64 * mipfit_core::level_size(h, top) as u64;
    band * STREAM_BYTES_PER_BAND_TEXEL + above * FIT_BYTES_PER_TEXEL + (64 << 20)
}

/// What the streamed fit holds of its inputs: a normal map decoded whole (its file and
/// samples; none for a PNG it decodes row by row, `row_by_row`), and for a sharpness map its
/// file, samples and one `f32` per texel.
pub fn streamed_input_bytes(
    normal: &mipfit_io::ImageHeader,
    row_by_row: bool,
    maps: &[mipfit_io::ImageHeader],
) -> u64 {
    let mut needed = if row_by_row {
        0
    } else {
        normal.file_len + normal.decoded_bytes()
    };
    for m in maps {
        needed += m.scalar_map_bytes();
    }
    needed
}

/// Whether a `w × h` map fitted with `opts` and `lobe` can be fitted band by band, and if not
/// why (the option that prevents it, as `mipfit fit` names it).
pub fn why_not_streamed(
    w: u32,
    h: u32,
    opts: &FitOptions,
    lobe: LobeShape,
) -> Option<&'static str> {
    let fused = opts.brdf == mipfit_core::Brdf::Ggx && opts.method == mipfit_core::Method::Fit;
    if lobe == LobeShape::Aniso && !fused {
        Some("--lobe aniso other than GGX's fit")
    } else if !(w.is_power_of_two() && h.is_power_of_two()) {
        Some("a size that is not a power of two")
    } else if !mipfit_core::fit::streamed::can_stream(w, h, opts) {
        Some("--reference, or --objective texel with --init table")
    } else {
        None
    }
}

/// The band height of a streamed fit of a `w × h` map when the automatic rule streams it
/// (it can, and it has more than [`STREAM_ABOVE_TEXELS`] texels), else `None`.
pub fn auto_stream_band(w: u32, h: u32, opts: &FitOptions, lobe: LobeShape) -> Option<u32> {
    (why_not_streamed(w, h, opts, lobe).is_none() && w as u64 * h as u64 > STREAM_ABOVE_TEXELS)
        .then(|| mipfit_core::fit::streamed::band_rows(w, h, STREAM_BAND_TEXELS))
}

/// Fits the map of `rows` band by band ([`mipfit_core::fit::streamed`]) into the chain file
/// `out`, with the metadata `mipfit fit` records (`input_convention`, `power_source`); returns
/// the files written and the fitter's reports. The same bytes as [`fit_level0`] and
/// [`mipfit_io::write_chain`] (tested). `tick(n)` reports work units as [`fit_level0`].
///
/// # Errors
/// [`IoError`] of the output (exists without `force`, disk full, ...); nothing is left
/// behind.
///
/// # Panics
/// If the map and options cannot stream.
#[allow(clippy::too_many_arguments)]
pub fn fit_streamed(
    rows: &mut mipfit_io::LobeRows,
    opts: &FitOptions,
    lobe: LobeShape,
    band_rows: u32,
    input_convention: String,
    power_source: String,
    out: &Path,
    force: bool,
    tick: &(dyn Fn(u64) + Sync),
) -> Result<FittedFile, IoError> {
    let (w, h) = (rows.width(), rows.height());
    let aniso = lobe == LobeShape::Aniso;
    let writer = std::cell::RefCell::new(mipfit_io::ChainWriter::create_with(
        out, w, h, opts.brdf, aniso, force,
    )?);
    let tolerance = mipfit_core::distant::DEFAULT_TOLERANCE;
    let mut read = |y0, n| rows.rows(y0, n);
    let mut write =
        |level, lobes: &[mipfit_core::Lobe]| writer.borrow_mut().write_rows(level, lobes);
    let (done, aniso_reports) = if aniso {
        let aopts = AnisoOptions {
            error: opts.error,
            ..AnisoOptions::default()
        };
        mipfit_core::aniso::build_chain_aniso_streamed::<IoError>(
            w,
            h,
            opts,
            &aopts,
            band_rows,
            tolerance,
            &mut read,
            &mut write,
            &mut |level, texels| writer.borrow_mut().write_aniso_rows(level, texels),
            tick,
        )?
    } else {
        let done = mipfit_core::fit::streamed::build_chain_streamed::<IoError>(
            w, h, opts, band_rows, tolerance, &mut read, &mut write, tick,
        )?;
        (done, Vec::new())
    };
    let mut info = done.info;
    info.input_convention = input_convention;
    info.power_source = power_source;
    let written = writer.into_inner().finish(&info)?;
    Ok(FittedFile {
        written,
        reports: done.reports,
        aniso_reports,
        warnings: Vec::new(),
        width: w,
        height: h,
    })
}

/// Fits `level0` (moved into the chain as its level 0): the isotropic chain, with
/// [`LobeShape::Aniso`] each texel's anisotropic lobe too ([`build_chain_aniso`]: right after
/// its isotropic fit, the same chain as the two passes one after the other), then the chain's
/// distant level in its metadata.
/// `tick(n)` reports work units done ([`work_units`] per pass).
///
/// [`work_units`]: mipfit_core::fit::work_units
pub fn fit_level0(
    level0: LobeMap,
    opts: &FitOptions,
    lobe: LobeShape,
    tick: &(dyn Fn(u64) + Sync),
) -> (ParamChain, Vec<LevelReport>, Vec<AnisoLevelReport>) {
    let (mut chain, reports, aniso_reports) = if lobe == LobeShape::Aniso {
        let aopts = AnisoOptions {
            error: opts.error,
            ..AnisoOptions::default()
        };
        build_chain_aniso(level0, opts, &aopts, tick)
    } else {
        let (chain, reports) = build_chain_owned(level0, opts, tick);
        (chain, reports, Vec::new())
    };
    mipfit_core::distant::record(&mut chain, mipfit_core::distant::DEFAULT_TOLERANCE);
    (chain, reports, aniso_reports)
}

/// Work units [`fit_level0`] reports for a `w × h` map.
pub fn fit_units(w: u32, h: u32, lobe: LobeShape) -> u64 {
    let units = mipfit_core::fit::work_units(w, h);
    if lobe == LobeShape::Aniso {
        2 * units
    } else {
        units
    }
}

/// A normal map file and how to fit it.
#[derive(Clone, Debug, PartialEq)]
pub struct FitJob {
    pub normal: PathBuf,
    pub read: NormalReadOptions,
    pub power: PowerSource,
    /// The specular scale of every texel.
    pub ks: f32,
    pub fit: FitOptions,
    pub lobe: LobeShape,
}

/// A fitted job: the chain, the fitter's reports and the decoder's warnings.
pub struct Fitted {
    pub chain: ParamChain,
    pub reports: Vec<LevelReport>,
    pub aniso_reports: Vec<AnisoLevelReport>,
    pub warnings: Vec<String>,
}

/// A fitted job written to its chain file ([`FitJob::run_into`]).
pub struct FittedFile {
    pub written: Vec<PathBuf>,
    pub reports: Vec<LevelReport>,
    pub aniso_reports: Vec<AnisoLevelReport>,
    pub warnings: Vec<String>,
    pub width: u32,
    pub height: u32,
}

impl FitJob {
    /// The files the job reads: the normal map, then its sharpness map if any.
    pub fn inputs(&self) -> Vec<&Path> {
        let mut v = vec![self.normal.as_path()];
        match &self.power {
            PowerSource::Constant(_) => {}
            PowerSource::PowerMap { path, .. }
            | PowerSource::RoughnessMap { path, .. }
            | PowerSource::GlossMap { path, .. } => v.push(path),
        }
        v
    }

    /// Refuses, from the files' headers alone, a job whose decoding and fit would need more
    /// than `limit` bytes.
    pub fn check_memory(&self, limit: u64) -> Result<(), IoError> {
        let h = mipfit_io::probe_image(&self.normal)?;
        let maps = self.inputs()[1..]
            .iter()
            .map(|m| mipfit_io::probe_image(m))
            .collect::<Result<Vec<_>, _>>()?;
        let needed = match auto_stream_band(h.width, h.height, &self.fit, self.lobe) {
            Some(band) => self.streamed_bytes(&h, &maps, band)?,
            None => {
                h.normal_map_bytes()
                    + fit_bytes(h.width, h.height)
                    + maps.iter().map(|m| m.scalar_map_bytes()).sum::<u64>()
            }
        };
        mipfit_io::check_memory(
            &self.normal,
            format!("fitting the {}", h.describe()),
            needed,
            limit,
        )
    }

    /// Decodes level 0 (with the decoder's warnings).
    pub fn load(&self) -> Result<(LobeMap, Vec<String>), IoError> {
        let (m, warnings, _) = mipfit_io::load_lobes(
            &self.normal,
            &self.read,
            &self.power,
            self.ks,
            MapSize::Exact,
        )?;
        Ok((m, warnings))
    }

    /// Decodes and fits, recording what `mipfit fit` records (the normal convention and the
    /// power source).
    pub fn run(&self, tick: &(dyn Fn(u64) + Sync)) -> Result<Fitted, IoError> {
        let (level0, warnings) = self.load()?;
        let (mut chain, reports, aniso_reports) = fit_level0(level0, &self.fit, self.lobe, tick);
        chain.info.input_convention = self.read.y.as_convention().to_string();
        chain.info.power_source = self.power.describe();
        Ok(Fitted {
            chain,
            reports,
            aniso_reports,
            warnings,
        })
    }

    /// Decodes, fits and writes the chain file `out` (and its companions), band by band where
    /// [`auto_stream_band`] says (large power-of-two maps), else whole: the same bytes as
    /// [`FitJob::run`] and [`mipfit_io::write_chain`].
    ///
    /// # Errors
    /// As [`FitJob::run`], and the output's [`IoError`]s (`out` exists, disk full, ...).
    pub fn run_into(&self, out: &Path, tick: &(dyn Fn(u64) + Sync)) -> Result<FittedFile, IoError> {
        let h = mipfit_io::probe_image(&self.normal)?;
        if let Some(band) = auto_stream_band(h.width, h.height, &self.fit, self.lobe) {
            let (mut rows, warnings) = self.open_rows()?;
            let fitted = self.fit_rows_into(&mut rows, band, out, false, tick)?;
            return Ok(FittedFile { warnings, ..fitted });
        }
        let fitted = self.run(tick)?;
        let written = mipfit_io::write_chain(out, &fitted.chain, false)?;
        Ok(FittedFile {
            written,
            width: fitted.chain.levels[0].width,
            height: fitted.chain.levels[0].height,
            reports: fitted.reports,
            aniso_reports: fitted.aniso_reports,
            warnings: fitted.warnings,
        })
    }

    /// What fitting this job band by band in bands of `band_rows` rows needs, from the
    /// headers of its normal map (`normal`) and sharpness maps (`maps`):
    /// [`streamed_input_bytes`] and [`streamed_fit_bytes`].
    ///
    /// # Errors
    /// As [`mipfit_io::png_reads_row_by_row`].
    pub fn streamed_bytes(
        &self,
        normal: &mipfit_io::ImageHeader,
        maps: &[mipfit_io::ImageHeader],
        band_rows: u32,
    ) -> Result<u64, IoError> {
        let row_by_row = mipfit_io::png_reads_row_by_row(&self.normal)?;
        Ok(streamed_input_bytes(normal, row_by_row, maps)
            + streamed_fit_bytes(normal.width, normal.height, band_rows))
    }

    /// Decodes and checks the inputs of a streamed fit, the normal map row by row where it can
    /// ([`mipfit_io::LobeRows::open_streaming`]), with the decoders' warnings.
    ///
    /// # Errors
    /// As [`FitJob::load`].
    pub fn open_rows(&self) -> Result<(mipfit_io::LobeRows, Vec<String>), IoError> {
        mipfit_io::LobeRows::open_streaming(
            &self.normal,
            &self.read,
            &self.power,
            self.ks,
            MapSize::Exact,
        )
    }

    /// Fits `rows` (from [`FitJob::open_rows`]) band by band into `out` ([`fit_streamed`]),
    /// recording what [`FitJob::run`] records. The warnings of the result are empty (the
    /// caller has them from `open_rows`).
    ///
    /// # Errors
    /// As [`fit_streamed`].
    pub fn fit_rows_into(
        &self,
        rows: &mut mipfit_io::LobeRows,
        band_rows: u32,
        out: &Path,
        force: bool,
        tick: &(dyn Fn(u64) + Sync),
    ) -> Result<FittedFile, IoError> {
        fit_streamed(
            rows,
            &self.fit,
            self.lobe,
            band_rows,
            self.read.y.as_convention().to_string(),
            self.power.describe(),
            out,
            force,
            tick,
        )
    }

    /// The options as one canonical line: every field that changes the output, with the
    /// power source as the chain records it. Part of the batch cache's key.
    pub fn options_key(&self) -> String {
        let f = &self.fit;
        // As recorded in the chain's metadata (sharpness maps by the path given), so that the
        // key determines every output byte.
        let power = self.power.describe();
        format!(
            "brdf={};method={};objective={};error={};init={};fit_k={};reference={};lobe={};\
             normal_y={};fix_invalid={};scale={};ks={};power={power};table_fraction={};\
             quadrature={:?};bfgs={:?}",
            f.brdf.name(),
            f.method.name(),
            f.objective.name(),
            f.error.name(),
            f.init.name(),
            f.fit_k,
            f.reference,
            self.lobe.name(),
            self.read.y.name(),
            self.read.fix_invalid,
            self.read.scale,
            self.ks,
            f.table_fraction,
            f.quadrature,
            f.bfgs,
        )
    }
}
