//! Per-vertex tangent frames: MikkTSpace for meshes without tangents, and clean-up of supplied
//! (glTF `TANGENT`) ones.
//!
//! Based on: M. Mikkelsen, "Simulation of Wrinkled Surfaces Revisited", MSc thesis, 2008
//! (MikkTSpace), through the `mikktspace` crate (a port of the reference `mikktspace.c`, the
//! generator glTF 2.0 recommends and Blender bakes with).
//!
//! **Convention.** MikkTSpace returns `T` along `∂P/∂s` and a sign with bitangent
//! `B = sign · cross(N, T)` along `∂P/∂t` of the coordinates it is given. It is fed
//! `(s, t) = (u, 1 − v)`, i.e. `t` up, so its `B` points along `−∂P/∂v`, towards the top of the
//! image (normal map `+Y`): the sign is then our `w` unchanged. glTF's `TANGENT` uses the same
//! convention (glTF 2.0 §3.7.2.1: "bitangent = cross(normal.xyz, tangent.xyz) * tangent.w",
//! normal textures "+Y up" with `v` down) and is kept.
//!
//! **Splitting.** MikkTSpace computes one frame per triangle corner; corners of one vertex that
//! disagree (mirrored UVs, hard tangent-space seams) get duplicated vertices, as the reference
//! implementation's de-index / re-index does.
//!
//! Limitations: a corner MikkTSpace leaves undefined (no usable UV gradient anywhere near it)
//! gets an arbitrary unit tangent perpendicular to `N` with `w = +1`.

use mikktspace::Geometry;

use super::normals::normalize;
use super::Mesh;

/// Corners of one vertex whose tangents differ by less than this (1 − cos) share the vertex.
const SAME_TANGENT: f32 = 1e-5;

/// Computes MikkTSpace tangents for `mesh` (replacing any) in the module convention.
///
/// Vertices whose triangles need different frames are duplicated (positions, normals, UVs
/// copied; triangles re-indexed). Every resulting tangent is unit, perpendicular to its normal,
/// with `w = ±1`.
///
/// Preconditions: unit normals, finite UVs, no degenerate triangles (what the loaders
/// guarantee).
pub fn generate_tangents(mesh: &mut Mesh) {
    let corners = vec![[0.0; 4]; mesh.triangles.len() * 3];
    let mut input = MikkInput {
        mesh: &*mesh,
        corners,
    };
    if !mikktspace::generate_tangents(&mut input) {
        input.corners.iter_mut().for_each(|c| *c = [0.0; 4]);
    }
    let corners = input.corners;
    split_by_tangent(mesh, &corners);
    for i in 0..mesh.tangents.len() {
        mesh.tangents[i] = orthonormal_tangent(mesh.tangents[i], mesh.normals[i]);
    }
}

/// Cleans supplied tangents in place: `xyz` made unit and perpendicular to the normal
/// (Gram–Schmidt), `w` snapped to ±1. Returns `false`, leaving them for [`generate_tangents`],
/// when there are none for every vertex or one is unusable (not finite, zero, or along `N`).
pub(crate) fn repair_supplied_tangents(mesh: &mut Mesh) -> bool {
    if mesh.tangents.len() != mesh.positions.len() || mesh.tangents.is_empty() {
        return false;
    }
    let mut repaired = Vec::with_capacity(mesh.tangents.len());
    for (t, n) in mesh.tangents.iter().zip(&mesh.normals) {
        if !t.iter().all(|c| c.is_finite()) {
            return false;
        }
        let Some(xyz) = perpendicular_part(*t, *n) else {
            return false;
        };
        repaired.push([xyz[0], xyz[1], xyz[2], sign(t[3])]);
    }
    mesh.tangents = repaired;
    true
}

/// The geometry MikkTSpace reads (faces are our triangles) and the per-corner frames it writes.
struct MikkInput<'a> {
    mesh: &'a Mesh,
    corners: Vec<[f32; 4]>,
}

impl MikkInput<'_> {
    fn vertex(&self, face: usize, vert: usize) -> usize {
        self.mesh.triangles[face][vert] as usize
    }
}

impl Geometry for MikkInput<'_> {
    fn num_faces(&self) -> usize {
        self.mesh.triangles.len()
    }

    fn num_vertices_of_face(&self, _face: usize) -> usize {
        3
    }

    fn position(&self, face: usize, vert: usize) -> [f32; 3] {
        self.mesh.positions[self.vertex(face, vert)]
    }

    fn normal(&self, face: usize, vert: usize) -> [f32; 3] {
        self.mesh.normals[self.vertex(face, vert)]
    }

    /// `v` flipped to up, so that MikkTSpace's bitangent points to the top of the image.
    fn tex_coord(&self, face: usize, vert: usize) -> [f32; 2] {
        let [u, v] = self.mesh.uvs[self.vertex(face, vert)];
        [u, 1.0 - v]
    }

    fn set_tangent_encoded(&mut self, tangent: [f32; 4], face: usize, vert: usize) {
        if let Some(c) = self.corners.get_mut(face * 3 + vert) {
            *c = tangent;
        }
    }
}

/// Sets one tangent per vertex from per-corner tangents, duplicating a vertex for each group of
/// its corners with a different frame.
fn split_by_tangent(mesh: &mut Mesh, corners: &[[f32; 4]]) {
    let n = mesh.positions.len();
    mesh.tangents = vec![[0.0; 4]; n];
    // Per original vertex: the frames seen so far and the vertex index that carries each.
    let mut groups: Vec<Vec<([f32; 4], u32)>> = vec![Vec::new(); n];
    for t in 0..mesh.triangles.len() {
        for k in 0..3 {
            let vertex = mesh.triangles[t][k];
            let tangent = corners[t * 3 + k];
            let seen = &mut groups[vertex as usize];
            let index = match seen.iter().find(|(g, _)| same_frame(*g, tangent)) {
                Some(&(_, index)) => index,
                None if seen.is_empty() => {
                    mesh.tangents[vertex as usize] = tangent;
                    seen.push((tangent, vertex));
                    vertex
                }
                None => {
                    let index = duplicate_with_tangent(mesh, vertex, tangent);
                    groups[vertex as usize].push((tangent, index));
                    index
                }
            };
            mesh.triangles[t][k] = index;
        }
    }
}

fn same_frame(a: [f32; 4], b: [f32; 4]) -> bool {
    let dot = a[0] * b[0] + a[1] * b[1] + a[2] * b[2];
    sign(a[3]) == sign(b[3]) && (dot >= 1.0 - SAME_TANGENT || a == b)
}

fn duplicate_with_tangent(mesh: &mut Mesh, vertex: u32, tangent: [f32; 4]) -> u32 {
    let i = vertex as usize;
    let index = mesh.positions.len() as u32;
    mesh.positions.push(mesh.positions[i]);
    mesh.normals.push(mesh.normals[i]);
    mesh.uvs.push(mesh.uvs[i]);
    mesh.tangents.push(tangent);
    index
}

/// A unit tangent perpendicular to `n` with `w = ±1`: Gram–Schmidt of `t`, or any perpendicular
/// direction when `t` is unusable.
fn orthonormal_tangent(t: [f32; 4], n: [f32; 3]) -> [f32; 4] {
    let usable = t.iter().all(|c| c.is_finite());
    let xyz = usable
        .then(|| perpendicular_part(t, n))
        .flatten()
        .unwrap_or_else(|| any_perpendicular(n));
    [
        xyz[0],
        xyz[1],
        xyz[2],
        if usable { sign(t[3]) } else { 1.0 },
    ]
}

/// `normalize(t − n (n · t))`, `None` when `t` is (nearly) zero or along `n`.
fn perpendicular_part(t: [f32; 4], n: [f32; 3]) -> Option<[f32; 3]> {
    let t = [t[0], t[1], t[2]].map(f64::from);
    let n = n.map(f64::from);
    let len = (t[0] * t[0] + t[1] * t[1] + t[2] * t[2]).sqrt();
    let d = t[0] * n[0] + t[1] * n[1] + t[2] * n[2];
    let p = [t[0] - d * n[0], t[1] - d * n[1], t[2] - d * n[2]];
    let plen = (p[0] * p[0] + p[1] * p[1] + p[2] * p[2]).sqrt();
    if plen.is_nan() || plen <= 1e-4 * len {
        return None;
    }
    normalize(p)
}

/// A unit vector perpendicular to unit `n`.
fn any_perpendicular(n: [f32; 3]) -> [f32; 3] {
    let axis = if n[0].abs() < 0.9 {
        [1.0, 0.0, 0.0]
    } else {
        [0.0, 1.0, 0.0]
    };
    perpendicular_part([axis[0], axis[1], axis[2], 1.0], n).unwrap_or([1.0, 0.0, 0.0])
}

/// `−1` for negative `w`, else `+1`.
fn sign(w: f32) -> f32 {
    if w < 0.0 {
        -1.0
    } else {
        1.0
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn mirrored_uvs_split_the_shared_vertices() {
        // Two triangles sharing the edge 1–2, the right one with u mirrored.
        let mut mesh = Mesh {
            name: "mirror".into(),
            positions: vec![
                [0.0, 0.0, 0.0],
                [1.0, 0.0, 0.0],
                [1.0, 1.0, 0.0],
                [2.0, 0.0, 0.0],
            ],
            normals: vec![[0.0, 0.0, 1.0]; 4],
            uvs: vec![[0.0, 1.0], [1.0, 1.0], [1.0, 0.0], [0.0, 1.0]],
            tangents: Vec::new(),
            triangles: vec![[0, 1, 2], [1, 3, 2]],
        };
        generate_tangents(&mut mesh);
        assert_eq!(mesh.check_invariants(), Ok(()));
        let t0 = mesh.tangents[mesh.triangles[0][0] as usize];
        let t1 = mesh.tangents[mesh.triangles[1][1] as usize];
        assert!(t0[0] > 0.99 && t0[3] == 1.0, "{t0:?}");
        assert!(t1[0] < -0.99 && t1[3] == -1.0, "{t1:?}");
        assert_eq!(mesh.positions.len(), 6, "vertices 1 and 2 are duplicated");
    }

    #[test]
    fn supplied_tangents_are_orthonormalized() {
        let mut mesh = Mesh {
            name: "t".into(),
            positions: vec![[0.0; 3]],
            normals: vec![[0.0, 0.0, 1.0]],
            uvs: vec![[0.0; 2]],
            tangents: vec![[2.0, 0.0, 0.5, -0.3]],
            triangles: Vec::new(),
        };
        assert!(repair_supplied_tangents(&mut mesh));
        assert_eq!(mesh.tangents, vec![[1.0, 0.0, 0.0, -1.0]]);
        mesh.tangents = vec![[0.0, 0.0, 1.0, 1.0]];
        assert!(!repair_supplied_tangents(&mut mesh), "along the normal");
    }
}
