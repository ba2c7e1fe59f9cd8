//! The catalogue of problems mipfit's KTX2 validator reports: each with a stable numeric code
//! grouped by the part of the file it is about, a severity, and a one-line summary.
//!
//! Based on: KTX-Software 5.0's `ktx validate` (`tools/ktx/validation_messages.h`: every issue
//! has a stable id grouped by area — 3xxx header, 4xxx level index, 6xxx DFD, 7xxx metadata —
//! a type, warning or error, a general message and a detail with the values) and the KTX 2.0
//! specification, whose rules the checks enforce (see [`super::validate`]).
//!
//! Codes are mipfit's own, not KTX-Software's: the hundreds digit is the [`Area`]
//! (1 file and header, 2 level index, 3 DFD, 4 key/value data, 5 level data, 6 mipfit
//! metadata). A code, once published, keeps its meaning; retired codes are not reused.
//! `Display` of a [`Problem`] is `error[105]: typeSize is 3, vkFormat 109 needs 4`.
//!
//! Limitations: a code names the rule, not every way of breaking it; the message carries the
//! offending values as text, not as typed fields.

use std::fmt;

/// How bad a problem is. Errors make the file invalid (and a chain undecodable); warnings do
/// not.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub enum Severity {
    Warning,
    Error,
}

impl Severity {
    /// `"error"` or `"warning"`.
    pub fn as_str(self) -> &'static str {
        match self {
            Severity::Warning => "warning",
            Severity::Error => "error",
        }
    }
}

/// The part of the file a problem is about; the hundreds digit of its code.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub enum Area {
    /// 1xx: the file identifier, the 80-byte header and its supercompression global data.
    Header,
    /// 2xx: the level index entries (offsets, lengths, sizes).
    LevelIndex,
    /// 3xx: the data format descriptor.
    Dfd,
    /// 4xx: key/value data.
    KeyValue,
    /// 5xx: where the level data lies: within the file, in order, without gaps.
    LevelData,
    /// 6xx: mipfit's own `mipfit.*` metadata.
    Mipfit,
}

impl Area {
    /// The area's name in reports: `header`, `level index`, `DFD`, `key/value data`,
    /// `level data`, `mipfit metadata`.
    pub fn as_str(self) -> &'static str {
        match self {
            Area::Header => "header",
            Area::LevelIndex => "level index",
            Area::Dfd => "DFD",
            Area::KeyValue => "key/value data",
            Area::LevelData => "level data",
            Area::Mipfit => "mipfit metadata",
        }
    }

    /// The first code of the area: 100, 200, …, 600.
    pub fn first_code(self) -> u16 {
        100 * (self as u16 + 1)
    }
}

macro_rules! catalogue {
    ($($(#[$doc:meta])* $name:ident = $code:literal, $severity:ident, $area:ident, $summary:literal;)*) => {
        /// A rule of the validator. [`ProblemId::code`] is stable; see the module documentation.
        #[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
        #[non_exhaustive]
        pub enum ProblemId {
            $($(#[$doc])* $name,)*
        }

        impl ProblemId {
            /// Every rule, in code order.
            pub const ALL: &'static [ProblemId] = &[$(ProblemId::$name,)*];

            /// The stable numeric code; its hundreds digit is the [`Area`].
            pub fn code(self) -> u16 {
                match self { $(ProblemId::$name => $code,)* }
            }

            /// Error or warning.
            pub fn severity(self) -> Severity {
                match self { $(ProblemId::$name => Severity::$severity,)* }
            }

            /// The part of the file the rule is about.
            pub fn area(self) -> Area {
                match self { $(ProblemId::$name => Area::$area,)* }
            }

            /// What the rule requires, in one sentence (the message of a [`Problem`] gives the
            /// values).
            pub fn summary(self) -> &'static str {
                match self { $(ProblemId::$name => $summary,)* }
            }
        }
    };
}

catalogue! {
    // 1xx: file identifier, header, supercompression global data.
    /// The first 12 bytes are not the KTX2 identifier `«KTX 20»\r\n\x1A\n`.
    NotKtx2 = 101, Error, Header, "the file must start with the KTX2 identifier";
    /// Fewer than 80 bytes.
    HeaderTruncated = 102, Error, Header, "the file must hold the 80-byte header";
    WidthZero = 103, Error, Header, "pixelWidth must not be 0";
    TypeSizeZero = 104, Error, Header, "typeSize must not be 0";
    /// typeSize other than 4 for vkFormat 109 or 100.
    TypeSizeMismatch = 105, Error, Header, "typeSize must match the vkFormat (4 for 109 and 100)";
    DepthWithoutHeight = 106, Error, Header, "pixelHeight must not be 0 when pixelDepth is not 0";
    CubeNotSquare = 107, Error, Header, "cube map faces must be square 2-D images";
    InvalidFaceCount = 108, Error, Header, "faceCount must be 1 or 6";
    TooManyLevels = 109, Error, Header, "levelCount must not exceed a full chain";
    InvalidSupercompression = 110, Error, Header, "supercompressionScheme must be 0 to 3 or a vendor scheme";
    /// A scheme in the vendor range 0x10000..=0x1FFFF: its data cannot be checked.
    VendorSupercompression = 111, Warning, Header, "vendor supercompression schemes cannot be validated";
    SgdNotApplicable = 112, Error, Header, "sgdByteOffset and sgdByteLength must be 0 without BasisLZ";
    SgdMisaligned = 113, Error, Header, "sgdByteOffset must be a multiple of 8";
    SgdPastEnd = 114, Error, Header, "supercompression global data must lie within the file";

    // 2xx: level index.
    /// The index (`levelCount` entries of 24 bytes after the header) runs past the end.
    LevelIndexPastEnd = 201, Error, LevelIndex, "the level index must lie within the file";
    LevelMisaligned = 202, Error, LevelIndex, "byteOffset must be a multiple of lcm(texel size, 4)";
    UncompressedLengthMismatch = 203, Error, LevelIndex, "uncompressedByteLength must equal byteLength without supercompression";
    LevelByteLength = 204, Error, LevelIndex, "byteLength must be the level's size (width x height x depth x layers x faces x texel)";
    LevelOverlapsMetadata = 205, Error, LevelIndex, "level data must start after the metadata";

    // 3xx: data format descriptor.
    DfdOffset = 301, Error, Dfd, "the DFD must follow the level index";
    DfdMisaligned = 302, Error, Dfd, "dfdByteOffset must be a multiple of 4";
    DfdPastEnd = 303, Error, Dfd, "the DFD must lie within the file";
    DfdTooShort = 304, Error, Dfd, "dfdByteLength must hold a basic DFD block";
    DfdTotalSize = 305, Error, Dfd, "dfdTotalSize must equal dfdByteLength";
    DfdBlockTruncated = 306, Error, Dfd, "every DFD block must have a complete header";
    DfdBlockSize = 307, Error, Dfd, "every DFD block's descriptorBlockSize must fit in the DFD";
    BasicBlockSize = 308, Error, Dfd, "the basic DFD block must be 24 + 16 x samples bytes";
    DfdNoBlock = 309, Error, Dfd, "the DFD must have a descriptor block";
    /// For vkFormat 109 and 100, the DFD must be byte-equal to the one libktx writes.
    DfdNotLibktx = 310, Error, Dfd, "the DFD must be the one libktx writes for the vkFormat";

    // 4xx: key/value data.
    KvdOffsetWithoutLength = 401, Error, KeyValue, "kvdByteOffset must be 0 when kvdByteLength is 0";
    KvdOffset = 402, Error, KeyValue, "key/value data must follow the DFD";
    KvdMisaligned = 403, Error, KeyValue, "kvdByteOffset must be a multiple of 4";
    KvdPastEnd = 404, Error, KeyValue, "key/value data must lie within the file";
    KvdEntryTruncated = 405, Error, KeyValue, "every entry must have its 4-byte length";
    KvdEntryPastEnd = 406, Error, KeyValue, "every entry must lie within the key/value data";
    KeyNotTerminated = 407, Error, KeyValue, "keys must be NUL-terminated";
    KeyEmpty = 408, Error, KeyValue, "keys must not be empty";
    KeyNotUtf8 = 409, Error, KeyValue, "keys must be UTF-8";
    PaddingNotZero = 410, Error, KeyValue, "padding after an entry must be zero bytes";
    PaddingMissing = 411, Error, KeyValue, "the last entry must be padded to 4 bytes";
    KeysNotSorted = 412, Error, KeyValue, "keys must be sorted by their bytes and unique";
    /// Values of `KTX*`, `ktx*` and `mipfit.*` keys are text and end with a NUL.
    ValueNotTerminated = 413, Error, KeyValue, "text values must be NUL-terminated";
    OrientationInvalid = 414, Error, KeyValue, "KTXorientation must be like 'rd' (r|l, d|u, o|i)";
    /// KTX-Software warns too: writers are urged to identify themselves.
    WriterMissing = 415, Warning, KeyValue, "KTXwriter should name the program that wrote the file";

    // 5xx: level data.
    /// A level's bytes (byteOffset + byteLength) run past the end of the file.
    LevelPastEnd = 501, Error, LevelData, "level data must lie within the file";
    LevelOrder = 502, Error, LevelData, "levels must be stored smallest first without overlap";
    LevelPadding = 503, Error, LevelData, "levels must be separated by no more padding than alignment needs";
    FirstLevelOffset = 504, Error, LevelData, "the smallest level must start right after the metadata";
    TrailingBytes = 505, Error, LevelData, "level 0 must end the file";

    // 6xx: mipfit metadata.
    /// `mipfit.ks` is neither `per-texel` nor a finite number (the chain cannot be decoded).
    KsInvalid = 601, Error, Mipfit, "mipfit.ks must be a finite number or 'per-texel'";
    /// A vkFormat-109 file without any `mipfit.*` key: read as a chain with `k = 1` and
    /// provenance `unknown`.
    NoMipfitMetadata = 602, Warning, Mipfit, "a vkFormat-109 file without mipfit metadata reads with k = 1";
    /// A `mipfit.*` value that is not UTF-8 text is ignored when decoding.
    MipfitValueNotUtf8 = 603, Warning, Mipfit, "mipfit.* values must be UTF-8 text";
    /// `mipfit.brdf` names no lobe model mipfit knows (the chain cannot be decoded).
    BrdfUnknown = 604, Error, Mipfit, "mipfit.brdf must name a lobe model mipfit knows";
}

impl ProblemId {
    /// True for the rules a truncated file breaks: something runs past the end of the file.
    pub fn is_truncation(self) -> bool {
        matches!(
            self,
            ProblemId::HeaderTruncated
                | ProblemId::SgdPastEnd
                | ProblemId::LevelIndexPastEnd
                | ProblemId::DfdPastEnd
                | ProblemId::KvdPastEnd
                | ProblemId::LevelPastEnd
        )
    }
}

impl fmt::Display for ProblemId {
    /// `error[105]` / `warning[415]`.
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "{}[{}]", self.severity().as_str(), self.code())
    }
}

/// One problem found in a file: the rule it breaks and a one-line message with the offending
/// values (`typeSize is 3, vkFormat 109 needs 4`).
#[derive(Clone, Debug, PartialEq, Eq, Hash)]
pub struct Problem {
    pub id: ProblemId,
    pub message: String,
}

impl Problem {
    pub(crate) fn new(id: ProblemId, message: impl Into<String>) -> Self {
        Problem {
            id,
            message: message.into(),
        }
    }

    /// [`ProblemId::code`] of the rule.
    pub fn code(&self) -> u16 {
        self.id.code()
    }

    /// [`ProblemId::severity`] of the rule.
    pub fn severity(&self) -> Severity {
        self.id.severity()
    }

    /// True for [`Severity::Error`].
    pub fn is_error(&self) -> bool {
        self.severity() == Severity::Error
    }
}

impl fmt::Display for Problem {
    /// `error[105]: typeSize is 3, vkFormat 109 needs 4`.
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "{}: {}", self.id, self.message)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn codes_are_unique_sorted_and_in_their_area() {
        let codes: Vec<u16> = ProblemId::ALL.iter().map(|p| p.code()).collect();
        assert!(codes.windows(2).all(|w| w[0] < w[1]), "{codes:?}");
        for &id in ProblemId::ALL {
            let first = id.area().first_code();
            assert!(
                (first..first + 100).contains(&id.code()),
                "{id:?} {} not in {first}..",
                id.code()
            );
            assert!(!id.summary().is_empty());
        }
    }

    #[test]
    fn display_shows_severity_and_code() {
        let p = Problem::new(
            ProblemId::TypeSizeMismatch,
            "typeSize is 3, vkFormat 109 needs 4",
        );
        assert_eq!(
            p.to_string(),
            "error[105]: typeSize is 3, vkFormat 109 needs 4"
        );
        assert!(p.is_error());
        let w = Problem::new(ProblemId::WriterMissing, "no KTXwriter");
        assert_eq!(w.to_string(), "warning[415]: no KTXwriter");
        assert_eq!(w.id.area().as_str(), "key/value data");
    }
}
