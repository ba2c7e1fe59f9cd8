//! The memory budget of mesh loading: each loader estimates, from the counts its file declares,
//! what loading will take, and refuses before allocating when that exceeds
//! [`MeshLimits::max_bytes`].
//!
//! Based on: STYLE.md §6 (a refused resource is the input's fault: [`IoError::TooLarge`], exit
//! 3) and image-rs/image's `Limits::max_alloc` (a budget in bytes checked against what the
//! header declares, before decoding).
//!
//! The estimate, in bytes, is the file (held whole) plus the loader's intermediate form plus
//! twice the finished mesh:
//!
//! `needed = file + loader + 2 · (48 · vertices + 12 · triangles)`
//!
//! A finished vertex is 48 bytes (position 12, normal 12, UV 8, tangent 16), a triangle 12; the
//! factor 2 covers the copies of validation and compaction and the vertices that generated UVs
//! and tangents split. The loader's part:
//! - OBJ (`tobj`): 12 bytes per `v` and `vn`, 8 per `vt`, and [`OBJ_CORNER_BYTES`] per face
//!   corner (`tobj`'s single-index vertex arrays, index and de-duplication map);
//! - PLY (`ply-rs-bw`, a map of properties per element): [`PLY_ELEMENT_BYTES`] per element and
//!   [`PLY_PROPERTY_BYTES`] per property of every element;
//! - glTF: the buffers (their declared or actual length), and `8` bytes per index read; vertex
//!   and triangle counts are summed over every instance the scene draws.
//!
//! Measured against peak resident memory (`/usr/bin/time`, debug build, less the ~3 MB of an
//! empty process): the full Stanford bunny (`bun_zipper.ply`, 35947 vertices, 69451 faces)
//! peaks at about 58 MB and is estimated at 67 MB; Spot (OBJ) peaks at about 3 MB, estimated at
//! 3.5 MB.
//!
//! Limitations: an estimate of the big allocations, not an exact account (allocator slack and
//! small metadata are left out, PLY list values are not counted); it is meant to refuse absurd
//! inputs early, not to meter reasonable ones.

use std::path::Path;

use mipfit_io::IoError;

/// Bytes of one vertex of a finished [`crate::Mesh`]: position, normal, UV, tangent.
pub const VERTEX_BYTES: u64 = 12 + 12 + 8 + 16;
/// Bytes of one triangle of a finished [`crate::Mesh`].
pub const TRIANGLE_BYTES: u64 = 12;
/// Bytes per OBJ face corner while `tobj` loads (vertex arrays, index, de-duplication entry).
pub const OBJ_CORNER_BYTES: u64 = 80;
/// Bytes per PLY element in `ply-rs-bw`'s `DefaultElement` (an `IndexMap`: the map, its hash
/// table and the slack of its entry vector), before properties.
pub const PLY_ELEMENT_BYTES: u64 = 256;
/// Bytes per property of a PLY element in `ply-rs-bw` (a 64-byte map entry, the key's own
/// string allocation, a hash slot).
pub const PLY_PROPERTY_BYTES: u64 = 128;

/// How much memory loading a mesh may take (see the module documentation for the estimate).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub struct MeshLimits {
    /// Largest estimate accepted, in bytes. Default [`MeshLimits::DEFAULT_MAX_BYTES`].
    pub max_bytes: u64,
}

impl MeshLimits {
    /// 4 GiB: as much as `mipfit-io` lets an image decode take (`MAX_DECODE_BYTES`). The real
    /// meshes of `../shared/data` are estimated at 64 MiB at most (the full Stanford bunny).
    pub const DEFAULT_MAX_BYTES: u64 = 4 << 30;

    /// No limit (`u64::MAX`).
    pub const NONE: MeshLimits = MeshLimits {
        max_bytes: u64::MAX,
    };
}

impl Default for MeshLimits {
    fn default() -> Self {
        MeshLimits {
            max_bytes: MeshLimits::DEFAULT_MAX_BYTES,
        }
    }
}

/// `2 · (48 · vertices + 12 · triangles)`: the finished mesh and its working copies.
pub(crate) fn mesh_bytes(vertices: u64, triangles: u64) -> u64 {
    vertices
        .saturating_mul(VERTEX_BYTES)
        .saturating_add(triangles.saturating_mul(TRIANGLE_BYTES))
        .saturating_mul(2)
}

/// Refuses a load whose estimate exceeds the budget. `what` (called only then) says what was
/// counted, e.g. `loading 35947 vertex and 69451 face elements`.
///
/// # Errors
/// [`IoError::TooLarge`].
pub(crate) fn check(
    path: &Path,
    limits: &MeshLimits,
    needed: u64,
    what: impl FnOnce() -> String,
) -> Result<(), IoError> {
    if needed <= limits.max_bytes {
        return Ok(());
    }
    mipfit_io::check_memory(path, what(), needed, limits.max_bytes)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn estimate_and_refusal() {
        assert_eq!(mesh_bytes(1, 1), 2 * (48 + 12));
        assert_eq!(mesh_bytes(u64::MAX, 1), u64::MAX);
        let limits = MeshLimits { max_bytes: 100 };
        check(Path::new("m.ply"), &limits, 100, || unreachable!()).unwrap();
        let e = check(Path::new("m.ply"), &limits, 2 << 20, || "loading it".into()).unwrap_err();
        assert!(matches!(e, IoError::TooLarge { .. }), "{e}");
        assert_eq!(
            e.to_string(),
            "m.ply: loading it would need 2.0 MiB of memory, more than the limit of 100 bytes"
        );
    }
}
