//! Stanford PLY meshes (ASCII, binary little- and big-endian), through `ply-rs-bw` (the
//! maintained fork of `ply-rs`: it bounds preallocation by declared counts and reports
//! truncation as an error).
//!
//! Based on: Greg Turk, "The PLY Polygon File Format" (1994), and the property names common
//! tools write (Blender, MeshLab, the Stanford scanning repository).
//!
//! Read: element `vertex` with `x y z` (any scalar type), optional `nx ny nz`, optional UVs as
//! `s t`, `u v`, `texture_u texture_v` or `texture_s texture_t` (`v` up in the file, flipped);
//! element `face` with a list `vertex_indices` or `vertex_index`, fan-triangulated (faces with
//! fewer than 3 vertices are dropped and counted). Other elements and properties are ignored.
//!
//! Limitations: non-convex polygons are fanned anyway; `ply-rs-bw` keeps every element as a map
//! of properties, so very large files (millions of vertices) load slowly.

use std::io::Cursor;
use std::path::Path;

use mipfit_io::IoError;
use ply_rs_bw::parser::Parser;
use ply_rs_bw::ply::{DefaultElement, Property};

use super::obj::file_name;
use super::{decode_error, RawMesh};

/// Property pairs accepted as texture coordinates, in order of preference.
const UV_NAMES: [(&str, &str); 4] = [
    ("s", "t"),
    ("u", "v"),
    ("texture_u", "texture_v"),
    ("texture_s", "texture_t"),
];

/// Parses a PLY file already read into memory.
///
/// # Errors
/// [`IoError::Decode`] for a malformed or truncated file, a missing `vertex` element or `x y z`
/// property, or a negative or out-of-range face index.
pub(crate) fn parse_ply(bytes: &[u8], path: &Path) -> Result<RawMesh, IoError> {
    let parser = Parser::<DefaultElement>::new();
    let ply = parser
        .read_ply(&mut Cursor::new(bytes))
        .map_err(|e| match e.kind() {
            std::io::ErrorKind::UnexpectedEof => decode_error(path, format!("truncated PLY: {e}")),
            _ => decode_error(path, format!("cannot parse PLY: {e}")),
        })?;
    let Some(vertices) = ply.payload.get("vertex") else {
        return Err(decode_error(path, "PLY has no vertex element"));
    };
    let positions = read_vector(vertices, ["x", "y", "z"])
        .ok_or_else(|| decode_error(path, "PLY vertices lack x, y or z"))?;
    let normals = read_vector(vertices, ["nx", "ny", "nz"]);
    let uvs = UV_NAMES
        .iter()
        .find_map(|&(u, v)| read_vector(vertices, [u, v]))
        .map(|uvs| uvs.into_iter().map(|[u, v]| [u, 1.0 - v]).collect());
    let faces = ply.payload.get("face").map_or(&[][..], |f| &f[..]);
    let (triangles, dropped_polygons) = fan_triangles(faces, positions.len(), path)?;
    Ok(RawMesh {
        name: file_name(path),
        positions,
        normals,
        uvs,
        partial_uvs: None,
        tangents: None,
        triangles,
        dropped_polygons,
    })
}

/// The scalar properties `names` of every element as `f32`, `None` if one is missing (or is a
/// list) on any element.
fn read_vector<const N: usize>(
    elements: &[DefaultElement],
    names: [&str; N],
) -> Option<Vec<[f32; N]>> {
    elements
        .iter()
        .map(|e| {
            let mut out = [0.0; N];
            for (o, name) in out.iter_mut().zip(names) {
                *o = e.get(name)?.to_f32_lossy()?;
            }
            Some(out)
        })
        .collect()
}

/// Fan triangles `(i₀, i_k, i_{k+1})` of every face; returns them and the number of faces with
/// fewer than 3 vertices.
fn fan_triangles(
    faces: &[DefaultElement],
    vertex_count: usize,
    path: &Path,
) -> Result<(Vec<[u32; 3]>, usize), IoError> {
    let mut triangles = Vec::with_capacity(faces.len());
    let mut dropped = 0;
    for (f, face) in faces.iter().enumerate() {
        let list = face
            .get("vertex_indices")
            .or_else(|| face.get("vertex_index"))
            .and_then(index_list)
            .ok_or_else(|| decode_error(path, format!("face {f} has no vertex_indices list")))?;
        let indices = list
            .iter()
            .map(|&i| {
                u32::try_from(i)
                    .ok()
                    .filter(|&i| (i as usize) < vertex_count)
            })
            .collect::<Option<Vec<u32>>>()
            .ok_or_else(|| {
                let message =
                    format!("face {f} has an index out of range ({vertex_count} vertices)");
                decode_error(path, message)
            })?;
        if indices.len() < 3 {
            dropped += 1;
            continue;
        }
        triangles.extend((1..indices.len() - 1).map(|k| [indices[0], indices[k], indices[k + 1]]));
    }
    Ok((triangles, dropped))
}

/// An integer list property as `i64`s (float lists are refused).
fn index_list(p: &Property) -> Option<Vec<i64>> {
    Some(match p {
        Property::ListChar(v) => v.iter().map(|&i| i64::from(i)).collect(),
        Property::ListUChar(v) => v.iter().map(|&i| i64::from(i)).collect(),
        Property::ListShort(v) => v.iter().map(|&i| i64::from(i)).collect(),
        Property::ListUShort(v) => v.iter().map(|&i| i64::from(i)).collect(),
        Property::ListInt(v) => v.iter().map(|&i| i64::from(i)).collect(),
        Property::ListUInt(v) => v.iter().map(|&i| i64::from(i)).collect(),
        _ => return None,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    const QUAD: &str = "ply\nformat ascii 1.0\nelement vertex 4\nproperty float x\n\
        property float y\nproperty float z\nproperty float s\nproperty float t\n\
        element face 2\nproperty list uchar int vertex_indices\nend_header\n\
        0 0 0 0 0\n1 0 0 1 0\n1 1 0 1 1\n0 1 0 0 1\n4 0 1 2 3\n2 0 1\n";

    #[test]
    fn ascii_quad_is_fanned_and_v_flipped() {
        let raw = parse_ply(QUAD.as_bytes(), Path::new("quad.ply")).unwrap();
        assert_eq!(raw.triangles, vec![[0, 1, 2], [0, 2, 3]]);
        assert_eq!(raw.dropped_polygons, 1);
        assert_eq!(raw.uvs.unwrap()[3], [0.0, 0.0]);
        assert!(raw.normals.is_none());
    }

    #[test]
    fn alternative_property_names_are_read() {
        let other = QUAD
            .replace(
                "property float s\nproperty float t",
                "property float texture_u\nproperty float texture_v",
            )
            .replace("vertex_indices", "vertex_index");
        let raw = parse_ply(other.as_bytes(), Path::new("quad.ply")).unwrap();
        assert_eq!(raw.triangles.len(), 2);
        assert_eq!(raw.uvs.unwrap()[1], [1.0, 1.0]);
    }

    #[test]
    fn out_of_range_index_is_a_decode_error() {
        let bad = QUAD.replace("4 0 1 2 3", "4 0 1 2 9");
        let e = parse_ply(bad.as_bytes(), Path::new("bad.ply")).unwrap_err();
        assert!(matches!(e, IoError::Decode { .. }), "{e}");
        assert!(e.to_string().contains("out of range"), "{e}");
    }
}
