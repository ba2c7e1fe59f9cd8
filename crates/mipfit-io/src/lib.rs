//! mipfit-io: the file formats of mipfit — normal, power, roughness and gloss maps in; KTX2
//! parameter chains and PNG previews out.
//!
//! Based on: SPEC §3 (decoding conventions) and §5 (the parameter chain file), STYLE.md §6
//! (errors by who is at fault) and §10 (a bad-input corpus and a fuzz target for every parser).
//!
//! # The pipeline, as far as files go
//! 0. **Before reading: what it will cost** ([`probe`]): [`probe_image`] and [`probe_ktx2`] read
//!    headers only and say what decoding will allocate; [`check_memory`] turns an estimate over
//!    a budget into [`IoError::TooLarge`], before the work starts.
//! 1. **Normal map → unit normals** ([`read_normal_map`]): PNG 8/16-bit, JPEG, TGA, OpenEXR;
//!    `N = 2v − 1`, renormalized, +Y up (DirectX maps flip green with [`NormalY::Down`]);
//!    grey+alpha maps reconstruct z. Values are data: decoded linearly whatever the file says.
//!    Grey texels (encoded length `|2v − 1|` below [`MIN_ENCODED_LENGTH`]) are invalid normals,
//!    and a map whose mean encoded length is far from 1 gets a warning.
//! 2. **Power source → level-0 lobes** ([`load_lobes`]): a constant power, or a power,
//!    roughness or gloss map of the same size ([`PowerSource`], [`read_scalar_map`]; or of
//!    another size, resampled, with [`MapSize::Resample`] and [`resample()`]), and a uniform
//!    `ks`, give the `LobeMap` that `mipfit-core` fits.
//!    A glTF material's base colour ([`read_colour_map`]) is decoded from sRGB to linear RGB
//!    for the renderers.
//! 3. **Chain → KTX2** ([`write_chain`], [`encode_chain_ktx2`]): vkFormat 109
//!    (R32G32B32A32_SFLOAT), rgba = (n, p), full chain, exactly as the KTX 2.0 specification and
//!    libktx lay it out, with the chain's provenance in `mipfit.*` metadata; per-texel `k` goes
//!    into a companion `<stem>.k.ktx2`. Writes are atomic ([`write_atomic`]).
//! 4. **KTX2 → chain** ([`read_chain`], [`decode_chain_ktx2`]), bit for bit, plus a summary
//!    ([`ktx2_info`]) and mipfit's own structural validator ([`validate_ktx2`]), whose findings
//!    are a typed catalogue ([`Problem`], [`ProblemId`]: stable code, area, severity); the byte
//!    API fails with a [`Ktx2Error`] of a [`Ktx2ErrorKind`]. CI also runs KTX-Software's
//!    `ktx2check` and the `ktx-parse` reader on written files (`tools/ktx/`). Layout of the code:
//!    [`ktx2`].
//! 5. **Chain → previews** ([`write_previews`]): per level, an RGB8 normal image and a 16-bit
//!    log-scale power image.
//!
//! Every error is an [`IoError`] whose `Display` is one line, `<path>: <problem>`, and whose
//! [`IoError::kind`] says who is at fault (the CLI maps it to its exit codes); no message names
//! a CLI option (the variants that need one carry it as data).
//!
//! # Example
//! ```
//! use mipfit_core::{ChainInfo, Lobe, LobeMap, ParamChain};
//! use mipfit_io::{decode_chain_ktx2, encode_chain_ktx2, validate_ktx2};
//!
//! let lobe = Lobe { n: [0.0, 0.0, 1.0], k: 1.0, p: 64.0 };
//! let chain = ParamChain {
//!     levels: vec![LobeMap::filled(2, 2, lobe), LobeMap::filled(1, 1, lobe)],
//!     info: ChainInfo {
//!         brdf: Default::default(),
//!         method: "linear".into(),
//!         error_integral: "none".into(),
//!         input_convention: "normal-y=up".into(),
//!         power_source: "power=64".into(),
//!         extra: vec![],
//!     },
//!     aniso: None,
//! };
//! let bytes = encode_chain_ktx2(&chain);
//! assert!(validate_ktx2(&bytes).is_empty());
//! assert_eq!(decode_chain_ktx2(&bytes).unwrap(), chain);
//! ```
#![forbid(unsafe_code)]

pub mod atomic;
pub mod colour_map;
mod decode;
pub mod error;
pub mod ktx2;
pub mod normal_map;
pub mod preview;
pub mod probe;
pub mod resample;
pub mod scalar_map;

pub use atomic::{write_atomic, write_files_atomic};
pub use colour_map::{read_colour_map, srgb_to_linear, ColourMap};
pub use decode::{png_reads_row_by_row, MAX_DECODE_BYTES};
pub use error::{check_memory, check_not_same_file, format_bytes, ErrorKind, IoError};
pub use ktx2::{
    aniso_companion_path, chain_uniform_k, check_chain, decode_aniso_ktx2, decode_chain_ktx2,
    decode_chain_ktx2_with_k, encode_aniso_ktx2, encode_chain_ktx2, encode_k_ktx2,
    encode_levels_ktx2, has_aniso, k_companion_path, ktx2_info, read_chain, validate_ktx2,
    write_chain, Area, ChainWriter, DfdBasicInfo, DfdSampleInfo, Ktx2Error, Ktx2ErrorKind,
    Ktx2Info, Ktx2LevelInfo, Problem, ProblemId, Severity,
};
pub use normal_map::{
    read_normal_map, scaled_normal, DecodedNormals, EncodedLength, NormalReadOptions, NormalRows,
    NormalY, MEAN_ENCODED_LENGTH_BAND, MIN_ENCODED_LENGTH,
};
pub use preview::write_previews;
pub use probe::{probe_image, probe_ktx2, ImageFileFormat, ImageHeader, Ktx2Header};
pub use resample::resample;
pub use scalar_map::{
    load_lobes, read_scalar_map, LobeRows, MapChannel, MapSize, PowerSource, ScalarMap,
};
