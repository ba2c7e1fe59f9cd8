//! Generated texture coordinates for meshes that have none: cylindrical, spherical and planar
//! projections, with seam and pole handling.
//!
//! Based on: the standard projector functions (e.g. Akenine-Möller et al., *Real-Time
//! Rendering*, 4th ed., §6.2.1). The axis of the cylindrical and spherical projections is `+Y`
//! through the centre of the bounding box, and the seam is at the back (`−Z`), so a mesh facing
//! `+Z` has `u = 0.5` in front and `u` growing towards `+X` there; with `v` down (top of the mesh
//! at `v = 0`) the tangent frame is then right-handed (`w = +1`) on the outside, as on the
//! built-in sphere.
//!
//! **Seams.** A triangle whose corners straddle `u = 0/1` would otherwise span the whole texture.
//! Each triangle takes the shortest arc covering its corners' `u` on the circle, and the corners
//! below the arc's start get `u + 1` (so `u ∈ [0, 2)`: the renderer addresses textures with
//! repeat); those corners use duplicated vertices. Every triangle's `u` range is then `< 0.5`.
//!
//! **Poles.** A vertex on the axis has no angle: it gets, per triangle, the mean `u` of the
//! triangle's other corners. A triangle that *encloses* the axis (its corners' shortest covering
//! arc is ≥ 0.5) treats its corner nearest to the axis the same way.
//!
//! Limitations: projections distort (cylindrical: texels stretch on surfaces facing ±Y;
//! spherical: near the poles; planar: on surfaces parallel to Z); no charts or packing.

use std::collections::HashMap;
use std::f32::consts::PI;
use std::fmt;
use std::str::FromStr;

use mipfit_core::Named;

use super::{bounding_box, Mesh};

/// How [`generate_uvs`] maps positions to texture coordinates (`v` down, see the module doc of
/// [`crate`]). Axis: `+Y` through the centre of the bounding box.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum UvProjection {
    /// `u = atan2(x − c_x, z − c_z) / 2π + 0.5` (seam at the back, `−Z`),
    /// `v = 1 − (y − y_min) / (y_max − y_min)`.
    Cylindrical,
    /// `u` as [`UvProjection::Cylindrical`], `v = θ / π` with `θ` the angle from `+Y` seen from
    /// the centre of the bounding box.
    Spherical,
    /// Projection on the XY plane of the bounding box with one extent `e` for both axes (no
    /// stretch): `u = (x − x_min) / e`, `v = 1 − (y − y_min) / e`, `e = max(x extent, y extent)`.
    Planar,
}

impl Named for UvProjection {
    const ALL: &'static [UvProjection] = &[
        UvProjection::Cylindrical,
        UvProjection::Spherical,
        UvProjection::Planar,
    ];

    fn name(self) -> &'static str {
        match self {
            UvProjection::Cylindrical => "cylindrical",
            UvProjection::Spherical => "spherical",
            UvProjection::Planar => "planar",
        }
    }

    fn help(self) -> &'static str {
        match self {
            UvProjection::Cylindrical => {
                "about the vertical axis (the patent's vertical stripes on the bunny)"
            }
            UvProjection::Spherical => "longitude and latitude about the centre",
            UvProjection::Planar => "the XY plane of the bounding box",
        }
    }
}

impl fmt::Display for UvProjection {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.pad(Named::name(*self))
    }
}

impl FromStr for UvProjection {
    type Err = String;

    /// Parses a [`Named::name`].
    fn from_str(s: &str) -> Result<Self, Self::Err> {
        UvProjection::from_name(s)
            .ok_or_else(|| format!("unknown UV projection {s:?} (cylindrical|spherical|planar)"))
    }
}

/// Replaces the UVs of `mesh` with the projection's (see [`UvProjection`] and the module doc for
/// seams and poles).
///
/// Vertices are duplicated where a seam or pole needs a second `u` (positions, normals and
/// triangles are updated accordingly). When the mesh had tangents, they are recomputed with
/// [`generate_tangents`](super::generate_tangents) for the new UVs.
pub fn generate_uvs(mesh: &mut Mesh, projection: UvProjection) {
    let Some((min, max)) = bounding_box(&mesh.positions) else {
        return;
    };
    let had_tangents = !mesh.tangents.is_empty();
    let projector = Projector::new(projection, min, max);
    let base: Vec<Projected> = mesh
        .positions
        .iter()
        .map(|p| projector.project(*p))
        .collect();
    mesh.uvs = base.iter().map(|b| b.uv).collect();
    if projection != UvProjection::Planar {
        split_seams_and_poles(mesh, &base);
    }
    if had_tangents {
        super::generate_tangents(mesh);
    }
}

/// One vertex's projected UV with what the seam pass needs.
#[derive(Clone, Copy, Debug)]
struct Projected {
    uv: [f32; 2],
    /// Distance from the axis.
    radial: f32,
    /// On the axis: `u` is undefined.
    on_axis: bool,
}

struct Projector {
    projection: UvProjection,
    min: [f32; 3],
    centre: [f32; 3],
    extent: [f32; 3],
    /// Distances from the axis up to this count as on it.
    axis_tolerance: f32,
}

impl Projector {
    fn new(projection: UvProjection, min: [f32; 3], max: [f32; 3]) -> Projector {
        let extent = [0, 1, 2].map(|a| max[a] - min[a]);
        let scale = extent.iter().fold(0.0f32, |m, e| m.max(*e));
        Projector {
            projection,
            min,
            centre: [0, 1, 2].map(|a| 0.5 * (min[a] + max[a])),
            extent,
            axis_tolerance: 1e-6 * scale,
        }
    }

    fn project(&self, p: [f32; 3]) -> Projected {
        let [x, y, z] = [0, 1, 2].map(|a| p[a] - self.centre[a]);
        let radial = (x * x + z * z).sqrt();
        let on_axis = radial <= self.axis_tolerance;
        let u = wrap01(x.atan2(z) / (2.0 * PI) + 0.5);
        let uv = match self.projection {
            UvProjection::Cylindrical => [u, 1.0 - ratio(p[1] - self.min[1], self.extent[1])],
            UvProjection::Spherical => {
                let r = (radial * radial + y * y).sqrt();
                let cos_theta = if r > 0.0 {
                    (y / r).clamp(-1.0, 1.0)
                } else {
                    0.0
                };
                [u, cos_theta.acos() / PI]
            }
            UvProjection::Planar => {
                let e = self.extent[0].max(self.extent[1]);
                [
                    ratio(p[0] - self.min[0], e),
                    1.0 - ratio(p[1] - self.min[1], e),
                ]
            }
        };
        Projected {
            uv,
            radial,
            on_axis,
        }
    }
}

/// `a / b`, or 0.5 when `b` is zero (a flat extent).
fn ratio(a: f32, b: f32) -> f32 {
    if b > 0.0 {
        (a / b).clamp(0.0, 1.0)
    } else {
        0.5
    }
}

/// `u` in `[0, 1)`.
fn wrap01(u: f32) -> f32 {
    let w = u - u.floor();
    if w >= 1.0 {
        0.0
    } else {
        w
    }
}

/// Gives every triangle corner its unwrapped `u` (seams, poles), duplicating vertices whose
/// corners need a `u` other than the vertex's own.
fn split_seams_and_poles(mesh: &mut Mesh, base: &[Projected]) {
    let mut duplicates: HashMap<(u32, u32), u32> = HashMap::new();
    for t in 0..mesh.triangles.len() {
        let tri = mesh.triangles[t];
        let corners = tri.map(|i| base[i as usize]);
        let us = unwrap_triangle(corners);
        for k in 0..3 {
            let vertex = tri[k];
            if us[k] != base[vertex as usize].uv[0] {
                let key = (vertex, us[k].to_bits());
                let index = *duplicates
                    .entry(key)
                    .or_insert_with(|| duplicate_vertex(mesh, vertex, us[k]));
                mesh.triangles[t][k] = index;
            }
        }
    }
}

/// Appends a copy of `vertex` with `u` replaced; returns its index.
fn duplicate_vertex(mesh: &mut Mesh, vertex: u32, u: f32) -> u32 {
    let i = vertex as usize;
    let index = mesh.positions.len() as u32;
    mesh.positions.push(mesh.positions[i]);
    mesh.normals.push(mesh.normals[i]);
    mesh.uvs.push([u, mesh.uvs[i][1]]);
    if mesh.tangents.len() > i {
        mesh.tangents.push(mesh.tangents[i]);
    }
    index
}

/// The `u` of each corner of one triangle, unwrapped so that the range is the shortest arc
/// covering the corners (see the module doc).
fn unwrap_triangle(corners: [Projected; 3]) -> [f32; 3] {
    let mut pole = corners.map(|c| c.on_axis);
    let off_axis = |pole: &[bool; 3]| (0..3).filter(|&k| !pole[k]).collect::<Vec<_>>();
    let mut off = off_axis(&pole);
    if off.is_empty() {
        return corners.map(|c| c.uv[0]);
    }
    let mut arc = covering_arc(&off.iter().map(|&k| corners[k].uv[0]).collect::<Vec<_>>());
    if arc.length >= 0.5 && off.len() == 3 {
        // The triangle encloses the axis: its corner nearest to the axis acts as the pole.
        let nearest = (0..3)
            .min_by(|&a, &b| corners[a].radial.total_cmp(&corners[b].radial))
            .unwrap_or(0);
        pole[nearest] = true;
        off = off_axis(&pole);
        arc = covering_arc(&off.iter().map(|&k| corners[k].uv[0]).collect::<Vec<_>>());
    }
    let mut us = corners.map(|c| arc.unwrap(c.uv[0]));
    let mean = off.iter().map(|&k| us[k]).sum::<f32>() / off.len() as f32;
    for k in 0..3 {
        if pole[k] {
            us[k] = mean;
        }
    }
    us
}

/// The shortest arc of the unit circle (`u` modulo 1) that covers a set of `u` values.
#[derive(Clone, Copy, Debug)]
struct Arc {
    start: f32,
    length: f32,
}

impl Arc {
    /// `u` placed on the arc: values below its start are moved up by one turn.
    fn unwrap(self, u: f32) -> f32 {
        if u < self.start {
            u + 1.0
        } else {
            u
        }
    }
}

/// The covering arc starts after the largest gap between the sorted values (cyclically).
fn covering_arc(us: &[f32]) -> Arc {
    let mut sorted = us.to_vec();
    sorted.sort_by(f32::total_cmp);
    let m = sorted.len();
    let mut best = (sorted[0] + 1.0 - sorted[m - 1], 0);
    for j in 1..m {
        let gap = sorted[j] - sorted[j - 1];
        if gap > best.0 {
            best = (gap, j);
        }
    }
    Arc {
        start: sorted[best.1],
        length: 1.0 - best.0,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn corner(u: f32, radial: f32) -> Projected {
        Projected {
            uv: [u, 0.5],
            radial,
            on_axis: radial == 0.0,
        }
    }

    #[test]
    fn seam_triangle_is_unwrapped_past_one() {
        let us = unwrap_triangle([corner(0.95, 1.0), corner(0.02, 1.0), corner(0.99, 1.0)]);
        assert_eq!([us[0], us[2]], [0.95, 0.99]);
        assert!((us[1] - 1.02).abs() < 1e-6, "{us:?}");
        let us = unwrap_triangle([corner(0.2, 1.0), corner(0.3, 1.0), corner(0.25, 1.0)]);
        assert_eq!(us, [0.2, 0.3, 0.25]);
    }

    #[test]
    fn pole_vertex_takes_the_mean_u() {
        let us = unwrap_triangle([corner(0.5, 0.0), corner(0.9, 1.0), corner(0.1, 1.0)]);
        assert!(
            (us[0] - 1.0).abs() < 1e-6 && us[1] == 0.9 && us[2] == 1.1,
            "{us:?}"
        );
        // Enclosing the axis: the nearest corner becomes the pole.
        let us = unwrap_triangle([corner(0.0, 1.0), corner(0.35, 0.1), corner(0.7, 1.0)]);
        let range = us.iter().cloned().fold(f32::MIN, f32::max)
            - us.iter().cloned().fold(f32::MAX, f32::min);
        assert!(range < 0.5, "{us:?}");
    }

    #[test]
    fn projection_names_round_trip() {
        for &p in UvProjection::ALL {
            assert_eq!(p.name().parse::<UvProjection>(), Ok(p));
        }
        assert!("cubic".parse::<UvProjection>().is_err());
    }
}
