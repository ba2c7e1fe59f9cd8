//! Vertex normals: area-weighted averages of the face normals, and repair of zero-length ones.
//!
//! Based on: the classic area-weighted vertex normal, `N_v = normalize(Σ_t (p₁ − p₀) × (p₂ − p₀))`
//! over the triangles `t` using `v` (the unnormalized cross product is twice the area times the
//! unit face normal). See Max, "Weights for Computing Vertex Normals from Facet Normals", 1999.
//!
//! Limitations: no angle weighting and no crease splitting (hard edges come out smooth); where
//! the sum cancels (a vertex shared by two opposite faces) the normal of the first face using the
//! vertex is taken.

/// Unit area-weighted vertex normals of a counter-clockwise triangle mesh.
///
/// Preconditions: every vertex is used by at least one non-degenerate triangle (what
/// validation leaves); otherwise that vertex gets `+Z`.
pub fn area_weighted_normals(positions: &[[f32; 3]], triangles: &[[u32; 3]]) -> Vec<[f32; 3]> {
    let mut sums = vec![[0.0f64; 3]; positions.len()];
    for tri in triangles {
        let n = face_cross(positions, *tri);
        for &i in tri {
            let s = &mut sums[i as usize];
            for a in 0..3 {
                s[a] += n[a];
            }
        }
    }
    let fallback = first_face_normals(positions, triangles);
    sums.iter()
        .zip(&fallback)
        .map(|(s, f)| normalize(*s).unwrap_or(*f))
        .collect()
}

/// Normalizes supplied normals; a zero-length one is replaced by the area-weighted geometric
/// normal of its vertex.
pub fn repair_normals(
    mut normals: Vec<[f32; 3]>,
    positions: &[[f32; 3]],
    triangles: &[[u32; 3]],
) -> Vec<[f32; 3]> {
    let mut geometric: Option<Vec<[f32; 3]>> = None;
    for i in 0..normals.len() {
        match normalize(normals[i].map(f64::from)) {
            Some(n) => normals[i] = n,
            None => {
                let g =
                    geometric.get_or_insert_with(|| area_weighted_normals(positions, triangles));
                normals[i] = g[i];
            }
        }
    }
    normals
}

/// Per vertex, the unit normal of the first non-degenerate triangle using it (`+Z` if none).
fn first_face_normals(positions: &[[f32; 3]], triangles: &[[u32; 3]]) -> Vec<[f32; 3]> {
    let mut out: Vec<Option<[f32; 3]>> = vec![None; positions.len()];
    for tri in triangles {
        let Some(n) = normalize(face_cross(positions, *tri)) else {
            continue;
        };
        for &i in tri {
            out[i as usize].get_or_insert(n);
        }
    }
    out.into_iter()
        .map(|n| n.unwrap_or([0.0, 0.0, 1.0]))
        .collect()
}

/// `(p₁ − p₀) × (p₂ − p₀)` in f64: twice the area times the unit face normal.
pub(crate) fn face_cross(positions: &[[f32; 3]], tri: [u32; 3]) -> [f64; 3] {
    let p = |k: usize| positions[tri[k] as usize].map(f64::from);
    let (a, b, c) = (p(0), p(1), p(2));
    let e1 = [b[0] - a[0], b[1] - a[1], b[2] - a[2]];
    let e2 = [c[0] - a[0], c[1] - a[1], c[2] - a[2]];
    [
        e1[1] * e2[2] - e1[2] * e2[1],
        e1[2] * e2[0] - e1[0] * e2[2],
        e1[0] * e2[1] - e1[1] * e2[0],
    ]
}

/// The unit vector along `v` in f32, `None` when `v` is zero, tiny or not finite.
pub(crate) fn normalize(v: [f64; 3]) -> Option<[f32; 3]> {
    let len = (v[0] * v[0] + v[1] * v[1] + v[2] * v[2]).sqrt();
    if !(len > 1e-30 && len.is_finite()) {
        return None;
    }
    Some(v.map(|c| (c / len) as f32))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn normals_follow_winding_and_area() {
        // Two triangles folded along the x axis: a big one facing +Z, a small one facing +Y.
        let p = [
            [0.0, 0.0, 0.0],
            [1.0, 0.0, 0.0],
            [0.0, 10.0, 0.0],
            [0.0, 0.0, -0.1],
        ];
        let n = area_weighted_normals(&p, &[[0, 1, 2], [0, 1, 3]]);
        assert_eq!(n[2], [0.0, 0.0, 1.0]);
        assert_eq!(n[3], [0.0, 1.0, 0.0]);
        assert!(n[0][2] > 0.99 && n[0][1] > 0.0, "{:?}", n[0]);
    }

    #[test]
    fn zero_normals_are_replaced_and_cancelling_sums_fall_back() {
        let p = [[0.0, 0.0, 0.0], [1.0, 0.0, 0.0], [0.0, 1.0, 0.0]];
        let both_sides = [[0, 1, 2], [0, 2, 1]];
        let n = repair_normals(vec![[0.0; 3], [0.0, 0.0, -3.0], [0.0; 3]], &p, &both_sides);
        assert_eq!(n, vec![[0.0, 0.0, 1.0], [0.0, 0.0, -1.0], [0.0, 0.0, 1.0]]);
    }
}
