//! Wavefront OBJ meshes, through `tobj`.
//!
//! Based on: the OBJ format as Wavefront's *Advanced Visualizer* manual (appendix B) describes
//! it; parsing by `tobj` (triangulated as fans, one index per vertex: a vertex is a distinct
//! `v/vt/vn` triple).
//!
//! All objects and groups are merged into one mesh; materials (`mtllib`, `usemtl`) are ignored
//! and `.mtl` files are not opened. `vt`'s `v` points up and is flipped (`v = 1 − v_file`).
//! Faces with one or two vertices, and `p`/`l` elements, are ignored.
//!
//! Limitations: a face that is not a convex polygon is fanned anyway; when only some vertices
//! have `vn` (or `vt`), none is used (normals are recomputed; UVs must be generated).

use std::io::Cursor;
use std::path::Path;

use mipfit_io::IoError;

use super::limits::{self, MeshLimits, OBJ_CORNER_BYTES};
use super::{decode_error, RawMesh};

/// Parses an OBJ file already read into memory.
///
/// # Errors
/// [`IoError::Decode`] for what `tobj` refuses (malformed numbers or faces, indices out of
/// range), naming `path`; [`IoError::TooLarge`] when the estimate from the counted lines (see
/// [`crate::limits`]) exceeds `limits`.
pub(crate) fn parse_obj(
    bytes: &[u8],
    path: &Path,
    limits: &MeshLimits,
) -> Result<RawMesh, IoError> {
    let counts = scan(bytes, path)?;
    let needed = (bytes.len() as u64)
        .saturating_add(12 * (counts.v + counts.vn) + 8 * counts.vt)
        .saturating_add(counts.corners.saturating_mul(OBJ_CORNER_BYTES))
        .saturating_add(limits::mesh_bytes(counts.corners, counts.triangles));
    limits::check(path, limits, needed, || {
        format!(
            "loading {} vertices and {} triangles ({} face corners)",
            counts.v, counts.triangles, counts.corners
        )
    })?;
    let options = tobj::LoadOptions {
        single_index: true,
        triangulate: true,
        ignore_points: true,
        ignore_lines: true,
    };
    let no_materials = |_: &Path| Err(tobj::LoadError::OpenFileFailed);
    let (models, _) = tobj::load_obj_buf(&mut Cursor::new(bytes), &options, no_materials)
        .map_err(|e| decode_error(path, format!("cannot parse OBJ: {e}")))?;
    let mut merged = ObjParts::default();
    for model in &models {
        merged.append(&model.mesh, path)?;
    }
    Ok(merged.into_raw(file_name(path)))
}

/// What an OBJ file declares, counted line by line.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
struct Counts {
    v: u64,
    vt: u64,
    vn: u64,
    /// Vertex references of all faces (`f a b c d` has 4).
    corners: u64,
    /// Triangles of the fan triangulation: `corners − 2` per face of 3 or more.
    triangles: u64,
}

/// Counts the elements of an OBJ file, and refuses relative (negative) face indices that point
/// before the first element: `tobj` turns them into huge indices whose bounds check overflows.
///
/// # Errors
/// [`IoError::Decode`] naming the line.
fn scan(bytes: &[u8], path: &Path) -> Result<Counts, IoError> {
    let mut c = Counts::default();
    for (line_number, line) in bytes.split(|&b| b == b'\n').enumerate() {
        let line = String::from_utf8_lossy(line);
        let mut words = line.split_whitespace();
        match words.next() {
            Some("v") => c.v += 1,
            Some("vt") => c.vt += 1,
            Some("vn") => c.vn += 1,
            Some("f") => {
                let counts = [c.v as i64, c.vt as i64, c.vn as i64];
                let mut corners = 0u64;
                for word in words {
                    corners += 1;
                    for (k, part) in word.split('/').take(3).enumerate() {
                        let before_start = part.parse::<i64>().is_ok_and(|x| x < -counts[k]);
                        if before_start {
                            let message = format!(
                                "line {}: relative index {part} points before the first element",
                                line_number + 1
                            );
                            return Err(decode_error(path, message));
                        }
                    }
                }
                c.corners += corners;
                c.triangles += corners.saturating_sub(2);
            }
            _ => {}
        }
    }
    Ok(c)
}

/// The vertex arrays of all models, concatenated, with how many vertices had each attribute.
#[derive(Default)]
struct ObjParts {
    positions: Vec<[f32; 3]>,
    normals: Vec<[f32; 3]>,
    uvs: Vec<[f32; 2]>,
    with_normals: usize,
    with_uvs: usize,
    triangles: Vec<[u32; 3]>,
}

impl ObjParts {
    fn append(&mut self, mesh: &tobj::Mesh, path: &Path) -> Result<(), IoError> {
        let n = mesh.positions.len() / 3;
        let offset = self.positions.len();
        let too_many = || decode_error(path, "more than 2^32 vertices");
        u32::try_from(offset + n).map_err(|_| too_many())?;
        self.positions
            .extend(mesh.positions.chunks_exact(3).map(|p| [p[0], p[1], p[2]]));
        // With single_index, tobj gives a per-vertex array only if every vertex had the
        // attribute; otherwise the array is shorter and cannot be matched to vertices.
        if mesh.normals.len() == 3 * n {
            self.with_normals += n;
            self.normals
                .extend(mesh.normals.chunks_exact(3).map(|v| [v[0], v[1], v[2]]));
        } else {
            self.normals.resize(offset + n, [0.0; 3]);
        }
        if mesh.texcoords.len() == 2 * n {
            self.with_uvs += n;
            self.uvs
                .extend(mesh.texcoords.chunks_exact(2).map(|t| [t[0], 1.0 - t[1]]));
        } else {
            self.with_uvs += mesh.texcoords.len() / 2;
            self.uvs.resize(offset + n, [0.0; 2]);
        }
        if !mesh.indices.len().is_multiple_of(3) {
            return Err(decode_error(
                path,
                "triangulated face list is not a multiple of 3",
            ));
        }
        let offset = offset as u32;
        self.triangles.extend(
            mesh.indices
                .chunks_exact(3)
                .map(|t| [t[0], t[1], t[2]].map(|i| i.saturating_add(offset))),
        );
        Ok(())
    }

    fn into_raw(self, name: String) -> RawMesh {
        let n = self.positions.len();
        let partial_uvs = (self.with_uvs > 0 && self.with_uvs < n).then_some(self.with_uvs);
        RawMesh {
            name,
            normals: (n > 0 && self.with_normals == n).then_some(self.normals),
            uvs: (n > 0 && self.with_uvs == n).then_some(self.uvs),
            partial_uvs,
            tangents: None,
            positions: self.positions,
            triangles: self.triangles,
            dropped_polygons: 0,
        }
    }
}

/// The file name of `path`, for [`super::Mesh::name`].
pub(crate) fn file_name(path: &Path) -> String {
    path.file_name().map_or_else(
        || path.display().to_string(),
        |n| n.to_string_lossy().into_owned(),
    )
}
