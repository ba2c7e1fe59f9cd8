//! A chain file written level row by level row, for chains too large to hold in memory (the
//! streamed fit, `mipfit_core::fit::streamed`): the same bytes as [`super::write_chain`].
//!
//! KTX2 stores the smallest level first and level 0 last, while a streamed fit finishes level
//! 0's rows first and the small levels last; the key/value data before the levels holds
//! metadata known only at the end (the distant level, whether `k` is uniform). So each level's
//! rows go to a scratch file beside the output (named and removed as [`crate::atomic`]'s
//! temporary files), and [`ChainWriter::finish`] lays out the file and copies the levels into
//! it, smallest first, then commits it atomically. Disk use is twice the chain until then.

use std::path::{Path, PathBuf};

use ::ktx2::Format;
use mipfit_core::aniso::Aniso;
use mipfit_core::chain::{level_count, level_size};
use mipfit_core::{Brdf, ChainInfo, Lobe};

use super::write::{aniso_companion_path, chain_kv, k_companion_path, layout};
use crate::atomic::{check_destination, AtomicFile};
use crate::error::IoError;

/// A chain file being written row by row (module docs).
pub struct ChainWriter {
    path: PathBuf,
    force: bool,
    width: u32,
    height: u32,
    brdf: Brdf,
    /// Per level: the stored values (RGBA32F) and the `k` (R32F) of the rows so far.
    levels: Vec<(AtomicFile, AtomicFile)>,
    /// Per level, for a chain with anisotropic lobes: `(d_x, d_y, s, 0)` (RGBA32F).
    aniso: Option<Vec<AtomicFile>>,
    rows: Vec<u32>,
    /// The first `k`, and whether every `k` so far equals it.
    first_k: Option<f32>,
    uniform_k: bool,
}

impl ChainWriter {
    /// Starts the chain file `path` of a `width × height` chain of `brdf` lobes.
    ///
    /// # Errors
    /// [`IoError::OutputExists`] when `path` exists without `force` (a `k` companion is
    /// checked when it is written, as [`super::write_chain`] does);
    /// [`IoError::Io`] when the scratch files cannot be created.
    pub fn create(
        path: &Path,
        width: u32,
        height: u32,
        brdf: Brdf,
        force: bool,
    ) -> Result<Self, IoError> {
        Self::create_with(path, width, height, brdf, false, force)
    }

    /// [`ChainWriter::create`] for a chain with anisotropic lobes (`aniso`): its rows go to
    /// [`ChainWriter::write_aniso_rows`] and its companion `<stem>.aniso.ktx2`.
    ///
    /// # Errors
    /// As [`ChainWriter::create`], also when the anisotropy companion exists without `force`.
    pub fn create_with(
        path: &Path,
        width: u32,
        height: u32,
        brdf: Brdf,
        aniso: bool,
        force: bool,
    ) -> Result<Self, IoError> {
        check_destination(path, force)?;
        if aniso {
            check_destination(&aniso_companion_path(path), force)?;
        }
        let n = level_count(width, height) as usize;
        let levels = (0..n)
            .map(|_| Ok((AtomicFile::scratch(path)?, AtomicFile::scratch(path)?)))
            .collect::<Result<Vec<_>, IoError>>()?;
        let aniso = if aniso {
            Some(
                (0..n)
                    .map(|_| AtomicFile::scratch(path))
                    .collect::<Result<Vec<_>, IoError>>()?,
            )
        } else {
            None
        };
        Ok(ChainWriter {
            aniso,
            path: path.to_path_buf(),
            force,
            width,
            height,
            brdf,
            levels,
            rows: vec![0; n],
            first_k: None,
            uniform_k: true,
        })
    }

    /// Appends whole rows of `level`.
    ///
    /// # Errors
    /// [`IoError::Io`] naming the output (disk full, ...).
    ///
    /// # Panics
    /// If `lobes` is not whole rows, or runs past the level's last row.
    pub fn write_rows(&mut self, level: u32, lobes: &[Lobe]) -> Result<(), IoError> {
        let w = level_size(self.width, level) as usize;
        assert_eq!(lobes.len() % w, 0, "whole rows of level {level}");
        let l = level as usize;
        self.rows[l] += (lobes.len() / w) as u32;
        assert!(
            self.rows[l] <= level_size(self.height, level),
            "rows past level {level}'s last"
        );
        let mut data = Vec::with_capacity(lobes.len() * 16);
        let mut k = Vec::with_capacity(lobes.len() * 4);
        for lobe in lobes {
            let stored = self.brdf.stored_value(lobe.p);
            for v in [lobe.n[0], lobe.n[1], lobe.n[2], stored] {
                data.extend_from_slice(&v.to_le_bytes());
            }
            k.extend_from_slice(&lobe.k.to_le_bytes());
            let first = *self.first_k.get_or_insert(lobe.k);
            self.uniform_k &= lobe.k == first;
        }
        self.levels[l].0.write(&data)?;
        self.levels[l].1.write(&k)
    }

    /// Appends whole rows of `level`'s anisotropy (a chain made with
    /// [`ChainWriter::create_with`] `aniso`).
    ///
    /// # Errors
    /// As [`ChainWriter::write_rows`].
    ///
    /// # Panics
    /// Without anisotropy, or for rows that are not whole.
    pub fn write_aniso_rows(&mut self, level: u32, texels: &[Aniso]) -> Result<(), IoError> {
        let w = level_size(self.width, level) as usize;
        assert_eq!(texels.len() % w, 0, "whole rows of level {level}");
        let files = self.aniso.as_mut().expect("a chain with anisotropy");
        let mut data = Vec::with_capacity(texels.len() * 16);
        for a in texels {
            for v in [a.d[0], a.d[1], a.s, 0.0] {
                data.extend_from_slice(&v.to_le_bytes());
            }
        }
        files[level as usize].write(&data)
    }

    /// Writes the chain file (and the `k` companion when `k` is not uniform, the anisotropy
    /// companion for anisotropic lobes), with `info` as
    /// its metadata, and commits it; returns the paths written.
    ///
    /// # Errors
    /// [`IoError::Io`] naming the output; [`IoError::OutputExists`] as [`ChainWriter::create`].
    ///
    /// # Panics
    /// If a level is missing rows, or `info` names another model.
    pub fn finish(mut self, info: &ChainInfo) -> Result<Vec<PathBuf>, IoError> {
        assert_eq!(info.brdf, self.brdf, "the chain's model");
        for (l, rows) in self.rows.iter().enumerate() {
            assert_eq!(
                *rows,
                level_size(self.height, l as u32),
                "level {l} has every row"
            );
        }
        let uniform = self.uniform_k.then_some(self.first_k).flatten();
        let kv = chain_kv(info, uniform);
        // (file, format, bytes per texel, which scratch files: 0 chain, 1 k, 2 anisotropy)
        let mut files = vec![(self.path.clone(), Format::R32G32B32A32_SFLOAT, 16u64, 0)];
        if uniform.is_none() {
            files.push((k_companion_path(&self.path), Format::R32_SFLOAT, 4, 1));
        }
        if self.aniso.is_some() {
            files.push((
                aniso_companion_path(&self.path),
                Format::R32G32B32A32_SFLOAT,
                16,
                2,
            ));
        }
        let mut outputs = Vec::new();
        for (path, format, texel, which) in files.iter() {
            // As `encode_k_ktx2` and `encode_aniso_ktx2` write them.
            let content = |c: &str| {
                vec![
                    ("mipfit.content", c.to_string()),
                    ("mipfit.version", env!("CARGO_PKG_VERSION").to_string()),
                ]
            };
            let kv: Vec<(&str, String)> = match which {
                0 => kv.iter().map(|(k, v)| (k.as_str(), v.clone())).collect(),
                1 => content("k"),
                _ => content("anisotropy"),
            };
            let lengths: Vec<u64> = (0..self.levels.len() as u32)
                .map(|l| {
                    level_size(self.width, l) as u64 * level_size(self.height, l) as u64 * texel
                })
                .collect();
            let (prefix, index) = layout(*format, self.width, self.height, &lengths, kv);
            let mut out = AtomicFile::create(path, self.force)?;
            out.write(&prefix)?;
            for l in (0..self.levels.len()).rev() {
                out.pad_to(index[l].byte_offset)?;
                let scratch = match which {
                    0 => &mut self.levels[l].0,
                    1 => &mut self.levels[l].1,
                    _ => &mut self.aniso.as_mut().expect("anisotropy")[l],
                };
                out.append(scratch)?;
            }
            outputs.push((out, path.clone()));
        }
        let mut written = Vec::new();
        for (out, path) in outputs {
            out.commit(self.force)?;
            written.push(path);
        }
        Ok(written)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use mipfit_core::procedural::{lobe_map, Pattern};

    /// Rows in uneven pieces, levels interleaved as a streamed fit writes them: the bytes of
    /// `write_chain`, with and without a `k` companion, and no scratch file left.
    #[test]
    fn rows_give_write_chains_bytes() {
        let dir = tempfile::tempdir().unwrap();
        for per_texel_k in [false, true] {
            let mut m = lobe_map(&Pattern::Bumps { period: 6.0 }, 32, 16, 48.0, 1.0);
            if per_texel_k {
                m.lobes[5].k = 0.5;
            }
            let (mut chain, _) = mipfit_core::build_chain(
                &m,
                &mipfit_core::FitOptions {
                    brdf: Brdf::Ggx,
                    method: mipfit_core::Method::Toksvig,
                    ..Default::default()
                },
                &|_| {},
            );
            chain.info.extra.push(("distantLevel".into(), "3".into()));
            let whole = dir.path().join(format!("whole{per_texel_k}.ktx2"));
            let rows = dir.path().join(format!("rows{per_texel_k}.ktx2"));
            let expected = crate::write_chain(&whole, &chain, false).unwrap();
            let mut w = ChainWriter::create(&rows, 32, 16, Brdf::Ggx, false).unwrap();
            for (l, level) in chain.levels.iter().enumerate().rev() {
                let row = level.width as usize;
                for piece in level.lobes.chunks(row * 3) {
                    w.write_rows(l as u32, piece).unwrap();
                }
            }
            let written = w.finish(&chain.info).unwrap();
            assert_eq!(written.len(), expected.len());
            for (a, b) in expected.iter().zip(&written) {
                assert_eq!(
                    std::fs::read(a).unwrap(),
                    std::fs::read(b).unwrap(),
                    "{}",
                    b.display()
                );
            }
            // Refuses to overwrite, and leaves nothing behind.
            let e = ChainWriter::create(&rows, 32, 16, Brdf::Ggx, false)
                .err()
                .unwrap();
            assert!(matches!(e, IoError::OutputExists { .. }), "{e}");
        }
        let mut names: Vec<String> = std::fs::read_dir(dir.path())
            .unwrap()
            .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
            .collect();
        names.sort();
        assert_eq!(
            names,
            [
                "rowsfalse.ktx2",
                "rowstrue.k.ktx2",
                "rowstrue.ktx2",
                "wholefalse.ktx2",
                "wholetrue.k.ktx2",
                "wholetrue.ktx2"
            ]
        );
    }
}
