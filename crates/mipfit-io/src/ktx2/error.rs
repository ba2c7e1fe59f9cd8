//! The typed error of the KTX2 byte API ([`super::ktx2_info`], [`super::decode_chain_ktx2`],
//! [`super::decode_chain_ktx2_with_k`], [`super::check_chain`]), grouped by what is wrong.
//!
//! Based on: STYLE.md §6 (errors say who is at fault) and image-rs/image's grouping (decode,
//! unsupported, limits, parameter). The byte API has no path, so it cannot return an
//! [`IoError`]; [`super::read_chain`] maps the kinds onto `IoError` variants
//! ([`Ktx2Error::into_io`]): `Truncated`, `NotKtx2` and `Corrupt` → [`IoError::Decode`],
//! `Unsupported` → [`IoError::Unsupported`], the rest → [`IoError::InvalidInput`].

use std::path::Path;

use super::problem::ProblemId;
use crate::error::IoError;

/// What is wrong with KTX2 bytes or with a chain, as far as a caller needs to tell.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum Ktx2ErrorKind {
    /// The bytes end before what the header or the level index describes: shorter than the
    /// 80-byte header, a level index, DFD, key/value data or level past the end.
    Truncated,
    /// Not a KTX2 file at all: the file identifier is wrong.
    NotKtx2,
    /// A KTX2 file whose structure is broken: it fails [`super::validate_ktx2`] other than by
    /// being truncated.
    Corrupt,
    /// A valid KTX2 file that is not a mipfit chain: another vkFormat, a 1-D, 3-D, array or cube
    /// texture, or supercompression.
    Unsupported,
    /// A chain whose values or metadata cannot be used: a non-finite value, a negative power, a
    /// `mipfit.ks` that is neither a finite number nor `per-texel`, a non-finite `k`.
    InvalidValue,
    /// Parts that must agree do not: the companion's size or level count against the chain's;
    /// level sizes or lobe counts of an in-memory chain ([`super::check_chain`]).
    Inconsistent,
    /// `mipfit.ks` is `per-texel`, and no companion `.k.ktx2` was given (use
    /// [`super::decode_chain_ktx2_with_k`] or [`super::read_chain`]).
    NeedsCompanion,
}

/// An error of the KTX2 byte API. `Display` is one line: the message, prefixed with `k file: `
/// when the companion is at fault and `unsupported: ` for [`Ktx2ErrorKind::Unsupported`].
#[derive(Clone, Debug, PartialEq, Eq, thiserror::Error)]
#[error("{}{}{message}", if *in_companion { "k file: " } else { "" },
    if *kind == Ktx2ErrorKind::Unsupported { "unsupported: " } else { "" })]
pub struct Ktx2Error {
    pub kind: Ktx2ErrorKind,
    /// The problem, with the offending values, without prefixes.
    pub message: String,
    /// The validation check that failed first, for [`Ktx2ErrorKind::Truncated`],
    /// [`Ktx2ErrorKind::NotKtx2`] and [`Ktx2ErrorKind::Corrupt`].
    pub problem: Option<ProblemId>,
    /// The problem is in the companion `.k.ktx2` bytes, not in the chain file.
    pub in_companion: bool,
}

impl Ktx2Error {
    pub(crate) fn new(kind: Ktx2ErrorKind, message: impl Into<String>) -> Self {
        Ktx2Error {
            kind,
            message: message.into(),
            problem: None,
            in_companion: false,
        }
    }

    /// An error found by a validation check (`kind` from the check: truncated or corrupt).
    pub(crate) fn from_problem(id: ProblemId, message: impl Into<String>) -> Self {
        let kind = match id {
            ProblemId::NotKtx2 => Ktx2ErrorKind::NotKtx2,
            id if id.is_truncation() => Ktx2ErrorKind::Truncated,
            _ => Ktx2ErrorKind::Corrupt,
        };
        Ktx2Error {
            problem: Some(id),
            ..Ktx2Error::new(kind, message)
        }
    }

    pub(crate) fn at_companion(self) -> Self {
        Ktx2Error {
            in_companion: true,
            ..self
        }
    }

    /// The error as an [`IoError`] about `path`, or about `k_path` when the companion is at
    /// fault; the message is [`Ktx2Error::message`] (the `IoError` variant carries the rest).
    pub fn into_io(self, path: &Path, k_path: &Path) -> IoError {
        let path = if self.in_companion { k_path } else { path };
        match self.kind {
            Ktx2ErrorKind::Truncated | Ktx2ErrorKind::NotKtx2 | Ktx2ErrorKind::Corrupt => {
                IoError::decode(path, self.message)
            }
            Ktx2ErrorKind::Unsupported => IoError::unsupported(path, self.message),
            Ktx2ErrorKind::InvalidValue
            | Ktx2ErrorKind::Inconsistent
            | Ktx2ErrorKind::NeedsCompanion => IoError::invalid(path, self.message),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn display_prefixes_and_io_mapping() {
        let e = Ktx2Error::new(Ktx2ErrorKind::Unsupported, "vkFormat 97, expected 109");
        assert_eq!(e.to_string(), "unsupported: vkFormat 97, expected 109");
        let io = e
            .clone()
            .into_io(Path::new("a.ktx2"), Path::new("a.k.ktx2"));
        assert_eq!(
            io.to_string(),
            "a.ktx2: unsupported: vkFormat 97, expected 109"
        );
        let e = Ktx2Error::from_problem(ProblemId::LevelPastEnd, "level 0: ...").at_companion();
        assert_eq!(e.kind, Ktx2ErrorKind::Truncated);
        assert_eq!(e.to_string(), "k file: level 0: ...");
        let io = e.into_io(Path::new("a.ktx2"), Path::new("a.k.ktx2"));
        assert!(matches!(&io, IoError::Decode { path, .. } if path == Path::new("a.k.ktx2")));
        assert_eq!(
            Ktx2Error::from_problem(ProblemId::NotKtx2, "x").kind,
            Ktx2ErrorKind::NotKtx2
        );
        assert_eq!(
            Ktx2Error::from_problem(ProblemId::TypeSizeMismatch, "x").kind,
            Ktx2ErrorKind::Corrupt
        );
    }
}
