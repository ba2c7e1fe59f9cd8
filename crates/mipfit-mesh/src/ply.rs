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
//! Before parsing the payload, the header's element counts are checked: the bytes after
//! `end_header` must hold at least the declared elements (binary: the sizes of their scalars
//! and list counts; ASCII: two characters per property), and the memory estimate (see
//! [`crate::limits`]) must fit the budget — so a 100-byte file declaring four billion vertices
//! is refused before `ply-rs-bw` allocates for them.
//!
//! Limitations: non-convex polygons are fanned anyway; `ply-rs-bw` keeps every element as a map
//! of properties, so very large files (millions of vertices) load slowly.

use std::io::Cursor;
use std::path::Path;

use mipfit_io::IoError;
use ply_rs_bw::parser::{Parser, Reader};
use ply_rs_bw::ply::{DefaultElement, Encoding, Header, Property, PropertyType, ScalarType};

use super::limits::{self, MeshLimits, PLY_ELEMENT_BYTES, PLY_PROPERTY_BYTES};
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
/// [`IoError::Decode`] for a malformed or truncated file (also a header declaring more elements
/// than the file holds), a missing `vertex` element or `x y z` property, or a negative or
/// out-of-range face index; [`IoError::TooLarge`] when the estimate exceeds `limits`.
pub(crate) fn parse_ply(
    bytes: &[u8],
    path: &Path,
    limits: &MeshLimits,
) -> Result<RawMesh, IoError> {
    check_header(bytes, path, limits)?;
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

/// Checks the counts of the header against the bytes after it and against the budget. A header
/// that does not parse is left to the full parser (which reports it as before).
///
/// # Errors
/// [`IoError::Decode`] ("truncated PLY: …") when the declared elements need more bytes than
/// follow the header; [`IoError::TooLarge`] when the estimate exceeds `limits`.
fn check_header(bytes: &[u8], path: &Path, limits: &MeshLimits) -> Result<(), IoError> {
    let parser = Parser::<DefaultElement>::new();
    let Ok(header) = parser.read_header(&mut Reader::new(Cursor::new(bytes))) else {
        return Ok(());
    };
    let Some(payload) = payload_start(bytes) else {
        return Ok(());
    };
    let available = (bytes.len() - payload) as u128;
    let (mut least, mut parsed) = (0u128, 0u128);
    for element in header.elements.values() {
        let count = element.count as u128;
        let properties = element.properties.len() as u128;
        let per_element: u128 = element
            .properties
            .values()
            .map(|p| least_bytes(&header, &p.data_type))
            .sum();
        least = least.saturating_add(count.saturating_mul(per_element));
        let cost = PLY_ELEMENT_BYTES as u128 + properties * PLY_PROPERTY_BYTES as u128;
        parsed = parsed.saturating_add(count.saturating_mul(cost));
    }
    let declared = || {
        let counts: Vec<String> = header
            .elements
            .values()
            .map(|e| format!("{} {}", e.count, e.name))
            .collect();
        counts.join(", ")
    };
    if least > available {
        let message = format!(
            "truncated PLY: the header declares {} elements, at least {least} bytes of data, \
             but {available} bytes follow it",
            declared()
        );
        return Err(decode_error(path, message));
    }
    let count = |name: &str| header.elements.get(name).map_or(0, |e| e.count as u64);
    // Fan triangulation gives at least one triangle per face; lists are counted as they are
    // read (a polygon's extra triangles are covered by the factor 2 of `mesh_bytes`).
    let needed = (bytes.len() as u64)
        .saturating_add(u64::try_from(parsed).unwrap_or(u64::MAX))
        .saturating_add(limits::mesh_bytes(count("vertex"), count("face")));
    limits::check(path, limits, needed, || {
        format!("loading {} elements", declared())
    })
}

/// Where the payload starts: after the line `end_header` (its `\n`), if there is one.
fn payload_start(bytes: &[u8]) -> Option<usize> {
    let key = b"end_header";
    let at = bytes.windows(key.len()).position(|w| w == key)?;
    let newline = bytes[at..].iter().position(|&b| b == b'\n')?;
    Some(at + newline + 1)
}

/// The fewest bytes one property can take in the payload: binary, its scalar size (a list, its
/// count's: it may be empty); ASCII, two characters (a digit and a separator).
fn least_bytes(header: &Header, property: &PropertyType) -> u128 {
    let size = |t: &ScalarType| match t {
        ScalarType::Char | ScalarType::UChar => 1,
        ScalarType::Short | ScalarType::UShort => 2,
        ScalarType::Int | ScalarType::UInt | ScalarType::Float => 4,
        ScalarType::Double => 8,
    };
    match (&header.encoding, property) {
        (Encoding::Ascii, _) => 2,
        (_, PropertyType::Scalar(t)) => size(t),
        (_, PropertyType::List(count, _)) => size(count),
    }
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

    const LIMITS: MeshLimits = MeshLimits::NONE;

    #[test]
    fn declared_counts_must_fit_the_file_and_the_budget() {
        // ASCII: 4 vertices of 5 properties need at least 40 bytes, 2 faces 4.
        let cut = &QUAD[..QUAD.find("end_header\n").unwrap() + 11 + 30];
        let e = parse_ply(cut.as_bytes(), Path::new("cut.ply"), &LIMITS).unwrap_err();
        assert!(matches!(e, IoError::Decode { .. }), "{e}");
        assert!(
            e.to_string()
                .contains("truncated PLY: the header declares 4 vertex, 2 face elements"),
            "{e}"
        );
        let huge = QUAD.replace("element vertex 4", "element vertex 4000000000");
        let e = parse_ply(huge.as_bytes(), Path::new("huge.ply"), &LIMITS).unwrap_err();
        assert!(e.to_string().contains("4000000000 vertex"), "{e}");
        // Within the file, but over the budget.
        let small = MeshLimits { max_bytes: 1000 };
        let e = parse_ply(QUAD.as_bytes(), Path::new("quad.ply"), &small).unwrap_err();
        assert!(matches!(e, IoError::TooLarge { .. }), "{e}");
        assert!(
            e.to_string().contains("loading 4 vertex, 2 face elements"),
            "{e}"
        );
    }

    #[test]
    fn ascii_quad_is_fanned_and_v_flipped() {
        let raw = parse_ply(QUAD.as_bytes(), Path::new("quad.ply"), &LIMITS).unwrap();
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
        let raw = parse_ply(other.as_bytes(), Path::new("quad.ply"), &LIMITS).unwrap();
        assert_eq!(raw.triangles.len(), 2);
        assert_eq!(raw.uvs.unwrap()[1], [1.0, 1.0]);
    }

    #[test]
    fn out_of_range_index_is_a_decode_error() {
        let bad = QUAD.replace("4 0 1 2 3", "4 0 1 2 9");
        let e = parse_ply(bad.as_bytes(), Path::new("bad.ply"), &LIMITS).unwrap_err();
        assert!(matches!(e, IoError::Decode { .. }), "{e}");
        assert!(e.to_string().contains("out of range"), "{e}");
    }
}
