//! Built-in meshes: a subdivided plane, a tiled floor, a UV sphere, a torus, the Stanford bunny
//! and Keenan Crane's Spot.
//!
//! Based on: the usual parametric surfaces, laid out so that, seen from outside, `u` runs to
//! the right and `v` downwards (the image convention of [`crate`]): the tangent frame is
//! then right-handed (`cross(T, B) = N`, `w = +1`) and the grid triangles
//! `(top-left, bottom-left, bottom-right)`, `(top-left, bottom-right, top-right)` are
//! counter-clockwise from outside. Grid seams are duplicated columns/rows, so `u` and `v` run
//! from 0 to 1 without wrapping; trigonometry is done in f64 and seam vertices take exactly the
//! position of the vertex they duplicate (no cracks).
//!
//! The bunny is the Stanford 3D Scanning Repository's `bun_zipper_res2.ply` (8,171 vertices,
//! 16,301 triangles; courtesy of the Stanford Computer Graphics Laboratory, see
//! `assets/stanford-bunny/SOURCE.md`), embedded, centred on its bounding box and scaled to a
//! bounding-sphere radius of 1, upright (`+Y` up, facing `+Z` as in the file), with
//! [`UvProjection::Cylindrical`] UVs: a normal map whose stripes vary along `u` gives the
//! vertical stripes of the patent's FIG. 1.
//!
//! Spot is Keenan Crane's `spot_triangulated.obj` (public domain, see
//! `assets/keenan-crane-spot/SOURCE.md`), embedded, centred and scaled the same way, with its
//! own unique UV layout: the mesh on which texture-space lighting has nothing overlapping.
//!
//! All built-ins go through the same validation and MikkTSpace tangents as loaded meshes.

use std::f64::consts::PI;
use std::path::Path;

use super::{finish_mesh, ply, Mesh, MeshLimits, RawMesh, UvProjection};

/// Names accepted by [`builtin_mesh`].
pub const BUILTIN_MESHES: &[&str] = &["plane", "floor", "sphere", "torus", "bunny", "spot"];

/// The embedded Stanford bunny (ASCII PLY).
const BUNNY_PLY: &[u8] = include_bytes!("../assets/stanford-bunny/bun_zipper_res2.ply");

/// The embedded Spot (OBJ).
const SPOT_OBJ: &[u8] = include_bytes!("../assets/keenan-crane-spot/spot_triangulated.obj");

/// The floor's size in tiles (one texture repeat per unit): across (X) and in depth (Z).
pub const FLOOR_TILES: [u32; 2] = [16, 48];

/// A built-in mesh by name (see [`BUILTIN_MESHES`]), `None` for an unknown name.
///
/// - `plane`: 2 × 2 in the XY plane facing `+Z`, centred at the origin, a 16 × 16 grid of quads;
///   UVs `[0, 1]²` with `uv = (0, 0)` at `(−1, +1, 0)` (so `T = +X`, `B = +Y`).
/// - `floor`: [`FLOOR_TILES`] = 16 × 48 units in the XZ plane facing `+Y`, centred at the
///   origin, one quad per unit; UVs repeat once per unit (`u` along `+X`, `v` along `+Z`, so
///   `T = +X`, `B = −Z`). Seen from `+Z` at a grazing angle it recedes to the horizon and shows
///   every MIP level in one frame. Texture-space lighting does not apply to it: every tile maps
///   to the same texels.
/// - `sphere`: unit UV sphere, 64 segments × 32 rings; `u` around `+Y` (seam at the back, `−Z`;
///   `u = 0.5` faces `+Z`), `v` from the top pole (`v = 0`) to the bottom (`v = 1`); pole
///   vertices are one per segment, at the segment's middle `u`.
/// - `torus`: major radius 1 in the XY plane (axis `+Z`, the hole faces the viewer on `+Z`),
///   minor radius 0.4, 64 × 32; `u` around the major circle, `v` around the tube.
/// - `bunny`: the Stanford bunny (see the module doc), radius-1 bounding sphere, cylindrical UVs.
/// - `spot`: Keenan Crane's Spot (see the module doc), radius-1 bounding sphere, its own UVs.
pub fn builtin_mesh(name: &str) -> Option<Mesh> {
    let raw = match name {
        "plane" => plane(16),
        "floor" => floor(FLOOR_TILES[0] as usize, FLOOR_TILES[1] as usize),
        "sphere" => sphere(64, 32),
        "torus" => torus(64, 32, 1.0, 0.4),
        "bunny" => return Some(bunny()),
        "spot" => return Some(spot()),
        _ => return None,
    };
    Some(finish(raw, None))
}

/// Runs the loaders' pipeline on built-in data; it is valid by construction.
fn finish(raw: RawMesh, uv: Option<UvProjection>) -> Mesh {
    let name = raw.name.clone();
    match finish_mesh(raw, Path::new(&name), uv) {
        Ok((mesh, _)) => mesh,
        Err(e) => panic!("built-in mesh {name} is invalid: {e}"),
    }
}

fn plane(n: usize) -> RawMesh {
    grid("plane", n, n, |i, j| {
        let (u, v) = (i as f64 / n as f64, j as f64 / n as f64);
        ([2.0 * u - 1.0, 1.0 - 2.0 * v, 0.0], [0.0, 0.0, 1.0])
    })
}

/// `cols × rows` unit tiles in the XZ plane facing `+Y`, `uv = (x, z)` from the corner
/// `(−cols/2, 0, −rows/2)`.
fn floor(cols: usize, rows: usize) -> RawMesh {
    let mut raw = grid("floor", cols, rows, |i, j| {
        let (x, z) = (i as f64 - cols as f64 / 2.0, j as f64 - rows as f64 / 2.0);
        ([x, 0.0, z], [0.0, 1.0, 0.0])
    });
    for (k, uv) in raw
        .uvs
        .as_mut()
        .expect("grid has UVs")
        .iter_mut()
        .enumerate()
    {
        let (i, j) = (k % (cols + 1), k / (cols + 1));
        *uv = [i as f32, j as f32];
    }
    raw
}

/// `P(u, v) = (−sin φ sin θ, cos θ, −cos φ sin θ)` with `φ = 2πu`, `θ = πv`.
fn sphere(segments: usize, rings: usize) -> RawMesh {
    let mut raw = grid("sphere", segments, rings, |i, j| {
        let phi = 2.0 * PI * (i % segments) as f64 / segments as f64;
        let theta = PI * j as f64 / rings as f64;
        let s = if j == 0 || j == rings {
            0.0
        } else {
            theta.sin()
        };
        let y = match j {
            0 => 1.0,
            j if j == rings => -1.0,
            _ => theta.cos(),
        };
        let p = [-phi.sin() * s, y, -phi.cos() * s];
        (p, p)
    });
    // The triangles of the pole rows that join two pole vertices have zero area and are
    // dropped; each remaining pole vertex gets the middle u of its segment.
    let uvs = raw.uvs.as_mut().expect("grid has UVs");
    let row = segments + 1;
    let half = 0.5 / segments as f32;
    for i in 0..row {
        uvs[i][0] += half;
        uvs[rings * row + i][0] -= half;
    }
    raw
}

/// `P = ((R + r cos β) cos α, (R + r cos β) sin α, r sin β)` with `α = 2πu`, `β = −2πv` (the
/// sign makes `v` grow downwards on the outside).
fn torus(segments: usize, tube: usize, major: f64, minor: f64) -> RawMesh {
    grid("torus", segments, tube, |i, j| {
        let alpha = 2.0 * PI * (i % segments) as f64 / segments as f64;
        let beta = -2.0 * PI * (j % tube) as f64 / tube as f64;
        let ring = major + minor * beta.cos();
        let p = [ring * alpha.cos(), ring * alpha.sin(), minor * beta.sin()];
        let n = [
            beta.cos() * alpha.cos(),
            beta.cos() * alpha.sin(),
            beta.sin(),
        ];
        (p, n)
    })
}

/// A `(cols + 1) × (rows + 1)` vertex grid with `uv = (i / cols, j / rows)`; `at(i, j)` gives the
/// position and unit normal.
fn grid(
    name: &str,
    cols: usize,
    rows: usize,
    at: impl Fn(usize, usize) -> ([f64; 3], [f64; 3]),
) -> RawMesh {
    let mut raw = RawMesh {
        name: name.to_string(),
        ..RawMesh::default()
    };
    let (mut normals, mut uvs) = (Vec::new(), Vec::new());
    for j in 0..=rows {
        for i in 0..=cols {
            let (p, n) = at(i, j);
            raw.positions.push(p.map(|c| c as f32));
            normals.push(n.map(|c| c as f32));
            uvs.push([i as f32 / cols as f32, j as f32 / rows as f32]);
        }
    }
    let index = |i: usize, j: usize| (j * (cols + 1) + i) as u32;
    for j in 0..rows {
        for i in 0..cols {
            let (tl, tr) = (index(i, j), index(i + 1, j));
            let (bl, br) = (index(i, j + 1), index(i + 1, j + 1));
            raw.triangles.push([tl, bl, br]);
            raw.triangles.push([tl, br, tr]);
        }
    }
    raw.normals = Some(normals);
    raw.uvs = Some(uvs);
    raw
}

fn bunny() -> Mesh {
    // Embedded, known size: no budget.
    let mut raw = match ply::parse_ply(BUNNY_PLY, Path::new("bunny"), &MeshLimits::NONE) {
        Ok(raw) => raw,
        Err(e) => panic!("embedded bunny does not parse: {e}"),
    };
    raw.name = "bunny".into();
    normalize_to_unit_sphere(&mut raw.positions);
    finish(raw, Some(UvProjection::Cylindrical))
}

fn spot() -> Mesh {
    // Embedded, known size: no budget.
    let mut raw = match super::obj::parse_obj(SPOT_OBJ, Path::new("spot"), &MeshLimits::NONE) {
        Ok(raw) => raw,
        Err(e) => panic!("embedded spot does not parse: {e}"),
    };
    raw.name = "spot".into();
    normalize_to_unit_sphere(&mut raw.positions);
    finish(raw, None)
}

/// Moves the bounding-box centre to the origin and scales the farthest point to distance 1.
fn normalize_to_unit_sphere(positions: &mut [[f32; 3]]) {
    let Some((min, max)) = super::bounding_box(positions) else {
        return;
    };
    let centre = [0, 1, 2].map(|a| 0.5 * (f64::from(min[a]) + f64::from(max[a])));
    let radius = positions
        .iter()
        .map(|p| {
            (0..3)
                .map(|a| (f64::from(p[a]) - centre[a]).powi(2))
                .sum::<f64>()
        })
        .fold(0.0, f64::max)
        .sqrt();
    if radius > 0.0 {
        for p in positions {
            *p = [0, 1, 2].map(|a| ((f64::from(p[a]) - centre[a]) / radius) as f32);
        }
    }
}
