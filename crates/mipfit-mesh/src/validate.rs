//! Validation of loaded meshes: index ranges, finite attributes, degenerate triangles, unused
//! vertices, and the invariants every finished [`Mesh`] satisfies.
//!
//! Based on: STYLE.md §6 and §10 (errors say who is at fault; parsers must reject bad input
//! without panicking).
//!
//! Rules, in the order the loading pipeline (see [`crate`]) applies them:
//! 1. an index `≥ vertex count` → [`IoError::Decode`] (the file is corrupt);
//! 2. a non-finite position, normal or UV → [`IoError::InvalidInput`] naming the first bad vertex;
//! 3. a triangle that repeats an index or has zero area is dropped and counted. "Zero area" is
//!    `|e₁ × e₂| ≤ 10⁻⁶ |e₁| |e₂|` (computed in f64): the sine of its angle is below what f32
//!    positions resolve. Triangles with zero *UV* area are kept;
//! 4. vertices no remaining triangle uses are removed (they would have no normal and would
//!    inflate the bounding sphere).
//!
//! Limitations: no check for non-manifold or inconsistently wound meshes.

use std::path::Path;

use mipfit_io::IoError;

use super::{decode_error, invalid_error, Mesh, RawMesh};

/// Sine of the smallest triangle angle below which a triangle counts as having zero area.
const DEGENERATE_SINE: f64 = 1e-6;

/// Tolerance on unit lengths in [`check_invariants`].
const UNIT_TOLERANCE: f32 = 1e-3;

/// Refuses indices that point past the vertex arrays.
///
/// # Errors
/// [`IoError::Decode`] naming the first offending triangle.
pub(crate) fn check_indices(raw: &RawMesh, path: &Path) -> Result<(), IoError> {
    let n = raw.positions.len();
    for (t, tri) in raw.triangles.iter().enumerate() {
        if let Some(&i) = tri.iter().find(|&&i| i as usize >= n) {
            return Err(decode_error(
                path,
                format!("triangle {t} uses vertex index {i}, but the mesh has {n} vertices"),
            ));
        }
    }
    Ok(())
}

/// Refuses non-finite positions, normals and UVs.
///
/// # Errors
/// [`IoError::InvalidInput`] naming the first bad vertex (0-based, in the loader's vertex order)
/// and its value.
pub(crate) fn check_finite(raw: &RawMesh, path: &Path) -> Result<(), IoError> {
    first_non_finite(path, "position", &raw.positions)?;
    if let Some(normals) = &raw.normals {
        first_non_finite(path, "normal", normals)?;
    }
    if let Some(uvs) = &raw.uvs {
        first_non_finite(path, "texture coordinate", uvs)?;
    }
    Ok(())
}

fn first_non_finite<const N: usize>(
    path: &Path,
    what: &str,
    values: &[[f32; N]],
) -> Result<(), IoError> {
    match values.iter().position(|v| v.iter().any(|c| !c.is_finite())) {
        None => Ok(()),
        Some(i) => Err(invalid_error(
            path,
            format!("vertex {i} has a non-finite {what} {:?}", values[i]),
        )),
    }
}

/// Removes the triangles that repeat an index or have zero area; returns how many.
pub(crate) fn drop_degenerate(triangles: &mut Vec<[u32; 3]>, positions: &[[f32; 3]]) -> usize {
    let before = triangles.len();
    triangles.retain(|t| !is_degenerate(*t, positions));
    before - triangles.len()
}

/// A triangle that repeats an index or whose area is zero to f32 precision (see the module doc).
pub(crate) fn is_degenerate(tri: [u32; 3], positions: &[[f32; 3]]) -> bool {
    let [a, b, c] = tri;
    if a == b || b == c || a == c {
        return true;
    }
    let p = |i: u32| positions[i as usize].map(f64::from);
    let (pa, pb, pc) = (p(a), p(b), p(c));
    let e1 = [pb[0] - pa[0], pb[1] - pa[1], pb[2] - pa[2]];
    let e2 = [pc[0] - pa[0], pc[1] - pa[1], pc[2] - pa[2]];
    let cross = [
        e1[1] * e2[2] - e1[2] * e2[1],
        e1[2] * e2[0] - e1[0] * e2[2],
        e1[0] * e2[1] - e1[1] * e2[0],
    ];
    let len2 = |v: [f64; 3]| v[0] * v[0] + v[1] * v[1] + v[2] * v[2];
    let area2 = len2(cross);
    // Positions are finite and f64 does not overflow here, so area2 is never NaN.
    area2 <= DEGENERATE_SINE * DEGENERATE_SINE * len2(e1) * len2(e2)
}

/// Removes the vertices that no triangle uses, keeping the order of the others.
pub(crate) fn remove_unreferenced(raw: &mut RawMesh) {
    let n = raw.positions.len();
    let mut new_index = vec![u32::MAX; n];
    for tri in &raw.triangles {
        for &i in tri {
            new_index[i as usize] = 0;
        }
    }
    let kept: Vec<usize> = (0..n).filter(|&i| new_index[i] == 0).collect();
    if kept.len() == n {
        return;
    }
    for (new, &old) in kept.iter().enumerate() {
        new_index[old] = new as u32;
    }
    for tri in &mut raw.triangles {
        *tri = tri.map(|i| new_index[i as usize]);
    }
    raw.positions = pick(&raw.positions, &kept);
    raw.normals = raw.normals.as_ref().map(|v| pick(v, &kept));
    raw.uvs = raw.uvs.as_ref().map(|v| pick(v, &kept));
    raw.tangents = raw.tangents.as_ref().map(|v| pick(v, &kept));
}

fn pick<T: Copy>(values: &[T], kept: &[usize]) -> Vec<T> {
    kept.iter().map(|&i| values[i]).collect()
}

/// See [`Mesh::check_invariants`].
pub(crate) fn check_invariants(mesh: &Mesh) -> Result<(), String> {
    let n = mesh.positions.len();
    let lengths = [mesh.normals.len(), mesh.uvs.len(), mesh.tangents.len()];
    if lengths.iter().any(|&l| l != n) {
        return Err(format!(
            "{n} positions but {} normals, {} uvs, {} tangents",
            lengths[0], lengths[1], lengths[2]
        ));
    }
    for i in 0..n {
        check_vertex(mesh, i).map_err(|problem| format!("vertex {i}: {problem}"))?;
    }
    for (t, tri) in mesh.triangles.iter().enumerate() {
        if tri.iter().any(|&i| i as usize >= n) {
            return Err(format!(
                "triangle {t} {tri:?}: index out of range (n = {n})"
            ));
        }
        if tri[0] == tri[1] || tri[1] == tri[2] || tri[0] == tri[2] {
            return Err(format!("triangle {t} {tri:?} repeats an index"));
        }
    }
    Ok(())
}

fn check_vertex(mesh: &Mesh, i: usize) -> Result<(), String> {
    let (p, nrm, uv, t) = (
        mesh.positions[i],
        mesh.normals[i],
        mesh.uvs[i],
        mesh.tangents[i],
    );
    let finite = p
        .iter()
        .chain(&nrm)
        .chain(&uv)
        .chain(&t)
        .all(|c| c.is_finite());
    if !finite {
        return Err(format!(
            "non-finite value p={p:?} n={nrm:?} uv={uv:?} t={t:?}"
        ));
    }
    let len = |v: [f32; 3]| (v[0] * v[0] + v[1] * v[1] + v[2] * v[2]).sqrt();
    if (len(nrm) - 1.0).abs() > UNIT_TOLERANCE {
        return Err(format!("normal {nrm:?} is not unit length"));
    }
    if (len([t[0], t[1], t[2]]) - 1.0).abs() > UNIT_TOLERANCE {
        return Err(format!("tangent {t:?} is not unit length"));
    }
    if t[3] != 1.0 && t[3] != -1.0 {
        return Err(format!("tangent sign w = {} is not ±1", t[3]));
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn degenerate_triangles_are_recognised() {
        let p = [
            [0.0, 0.0, 0.0],
            [1.0, 0.0, 0.0],
            [2.0, 0.0, 0.0],
            [0.0, 1.0, 0.0],
        ];
        assert!(is_degenerate([0, 0, 1], &p), "repeated index");
        assert!(is_degenerate([0, 1, 2], &p), "collinear");
        assert!(!is_degenerate([0, 1, 3], &p));
        let tiny = [[0.0, 0.0, 0.0], [1e-30, 0.0, 0.0], [0.0, 1e-30, 0.0]];
        assert!(!is_degenerate([0, 1, 2], &tiny), "small but not zero area");
    }

    #[test]
    fn unreferenced_vertices_are_removed() {
        let mut raw = RawMesh {
            positions: vec![[9.0; 3], [0.0; 3], [1.0, 0.0, 0.0], [0.0, 1.0, 0.0]],
            uvs: Some(vec![[9.0; 2], [0.0; 2], [1.0, 0.0], [0.0, 1.0]]),
            triangles: vec![[1, 2, 3]],
            ..RawMesh::default()
        };
        remove_unreferenced(&mut raw);
        assert_eq!(raw.triangles, vec![[0, 1, 2]]);
        assert_eq!(raw.positions[0], [0.0; 3]);
        assert_eq!(raw.uvs.unwrap()[2], [0.0, 1.0]);
    }
}
