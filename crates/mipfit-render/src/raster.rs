//! The screen rasterizer: a visibility pass that finds, for every sample of every pixel, the
//! nearest triangle and its barycentric coordinates.
//!
//! Based on: the rasterization rules of Direct3D/Vulkan — vertex positions snapped to a fixed
//! sub-pixel grid (1/256 pixel), exact integer edge functions, and a tie rule that gives a
//! sample exactly on an edge shared by two triangles to exactly one of them (the "top-left"
//! idea, stated here as: the edge whose direction has `dy < 0`, or `dy = 0` and `dx > 0`, owns
//! it). Depth test on interpolated `1/z`, ties to the lower triangle index, so the result does
//! not depend on the order or the thread that rasterized a triangle.
//!
//! Written here rather than taken from a crate: the reference renderer needs deterministic,
//! exactly specified coverage at arbitrary sub-sample positions, with perspective-correct
//! barycentrics and analytic texture-coordinate derivatives; no CPU rasterizer crate offers
//! that contract.

use crate::camera::Camera;
use crate::texture::UvDerivatives;
use glam::Vec3;
use mipfit_mesh::Mesh;
use rayon::prelude::*;

/// Sub-pixel grid of the snapped vertex and sample positions.
pub const SUBPIXEL: f64 = 256.0;
/// Rows rasterized by one task.
const BAND_ROWS: u32 = 8;

/// The mesh projected by one camera.
#[derive(Clone, Debug)]
pub struct Projected {
    pub width: u32,
    pub height: u32,
    /// Snapped screen positions in 1/256 pixel (coverage).
    fixed: Vec<[i64; 2]>,
    /// Exact screen positions in pixels (derivatives, so that they are those of the true
    /// projection that level selection bounds).
    exact: Vec<[f64; 2]>,
    /// `1/z` per vertex (`z` = view depth).
    inv_z: Vec<f32>,
    /// View depth per vertex.
    pub depth: Vec<f32>,
    /// Triangle lists per band of [`BAND_ROWS`] rows.
    bins: Vec<Vec<u32>>,
}

/// Why a mesh cannot be projected.
#[derive(Clone, Debug, PartialEq)]
pub enum ProjectError {
    /// A vertex is at or behind the camera plane (`depth` is its view depth).
    CameraInside { vertex: usize, depth: f32 },
}

impl Projected {
    /// Projects every vertex; fails when one is not in front of the camera.
    pub fn new(mesh: &Mesh, cam: &Camera) -> Result<Projected, ProjectError> {
        let axes = cam.axes();
        let f = cam.focal_px() as f64;
        let [cx, cy] = cam.principal_point();
        let mut fixed = Vec::with_capacity(mesh.positions.len());
        let mut exact = Vec::with_capacity(mesh.positions.len());
        let mut inv_z = Vec::with_capacity(mesh.positions.len());
        let mut depth = Vec::with_capacity(mesh.positions.len());
        for (i, p) in mesh.positions.iter().enumerate() {
            let v = cam.to_view(&axes, Vec3::from(*p));
            let z = -v.z;
            if !crate::plan::in_front(z) {
                return Err(ProjectError::CameraInside {
                    vertex: i,
                    depth: z,
                });
            }
            let x = cx as f64 + f * v.x as f64 / z as f64;
            let y = cy as f64 - f * v.y as f64 / z as f64;
            fixed.push([(x * SUBPIXEL).round() as i64, (y * SUBPIXEL).round() as i64]);
            exact.push([x, y]);
            inv_z.push(1.0 / z);
            depth.push(z);
        }
        let bands = cam.height.div_ceil(BAND_ROWS) as usize;
        let mut bins = vec![Vec::new(); bands];
        for (t, tri) in mesh.triangles.iter().enumerate() {
            let ys = tri.map(|i| fixed[i as usize][1] as f64 / SUBPIXEL);
            let lo = ys.iter().cloned().fold(f64::INFINITY, f64::min).floor() - 1.0;
            let hi = ys.iter().cloned().fold(f64::NEG_INFINITY, f64::max).ceil() + 1.0;
            if hi < 0.0 || lo >= cam.height as f64 {
                continue;
            }
            let b0 = (lo.max(0.0) as u32 / BAND_ROWS) as usize;
            let b1 = ((hi.min(cam.height as f64 - 1.0)) as u32 / BAND_ROWS) as usize;
            for band in &mut bins[b0..=b1.min(bands - 1)] {
                band.push(t as u32);
            }
        }
        Ok(Projected {
            width: cam.width,
            height: cam.height,
            fixed,
            exact,
            inv_z,
            depth,
            bins,
        })
    }

    /// Screen position of vertex `i` in pixels (as snapped).
    pub fn screen(&self, i: u32) -> [f64; 2] {
        let p = self.fixed[i as usize];
        [p[0] as f64 / SUBPIXEL, p[1] as f64 / SUBPIXEL]
    }
}

/// The triangle seen by one sample and its screen-linear barycentrics `(l0, l1, l2)` of the
/// triangle's vertices as stored (not perspective-corrected).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Hit {
    pub tri: u32,
    pub l: [f32; 3],
}

/// The integer edge function of `a → b` at `p` (twice the signed area of `a, b, p`).
#[inline]
fn edge(a: [i64; 2], b: [i64; 2], p: [i64; 2]) -> i64 {
    (b[0] - a[0]) * (p[1] - a[1]) - (b[1] - a[1]) * (p[0] - a[0])
}

/// Whether edge `a → b` owns samples exactly on it (see the module doc).
#[inline]
fn owns(a: [i64; 2], b: [i64; 2]) -> bool {
    let (dx, dy) = (b[0] - a[0], b[1] - a[1]);
    dy < 0 || (dy == 0 && dx > 0)
}

#[inline]
fn inside(e: i64, owner: bool) -> bool {
    e > 0 || (e == 0 && owner)
}

/// A triangle snapped to the fixed-point grid and oriented to positive area, ready for exact
/// coverage tests: the setup both rasterizers share (screen samples here, texel centres in
/// [`crate::tsl`]).
pub(crate) struct SnappedTriangle {
    v: [[i64; 2]; 3],
    /// `order[c]`: which stored vertex (0, 1, 2) is vertex `c` of the oriented triangle.
    pub order: [usize; 3],
    area: f64,
    own: [bool; 3],
}

impl SnappedTriangle {
    /// Orients the snapped vertices `v` (stored order); `None` for zero area.
    pub fn new(mut v: [[i64; 2]; 3]) -> Option<SnappedTriangle> {
        let mut order = [0usize, 1, 2];
        let area = edge(v[0], v[1], v[2]);
        if area == 0 {
            return None;
        }
        if area < 0 {
            v.swap(1, 2);
            order.swap(1, 2);
        }
        Some(SnappedTriangle {
            v,
            order,
            area: area.abs() as f64,
            own: [owns(v[1], v[2]), owns(v[2], v[0]), owns(v[0], v[1])],
        })
    }

    /// Inclusive bounding box in whole cells (pixels or texels), unclamped:
    /// `[xmin, xmax, ymin, ymax]`.
    pub fn cells(&self) -> [i64; 4] {
        let s = SUBPIXEL as i64;
        let (xs, ys) = (self.v.map(|q| q[0]), self.v.map(|q| q[1]));
        let min = |a: [i64; 3]| a[0].min(a[1]).min(a[2]).div_euclid(s);
        let max = |a: [i64; 3]| a[0].max(a[1]).max(a[2]).div_euclid(s);
        [min(xs), max(xs), min(ys), max(ys)]
    }

    /// The barycentrics of `q` in oriented vertex order when the triangle covers it (tie rule
    /// of the module doc), else `None`.
    #[inline]
    pub fn cover(&self, q: [i64; 2]) -> Option<[f32; 3]> {
        let v = &self.v;
        let e = [
            edge(v[1], v[2], q),
            edge(v[2], v[0], q),
            edge(v[0], v[1], q),
        ];
        if !(0..3).all(|k| inside(e[k], self.own[k])) {
            return None;
        }
        Some(e.map(|x| (x as f64 / self.area) as f32))
    }
}

/// Rasterizes rows `[y0, y1)` (within one band) for the given sample offsets (in `[0, 1)²`
/// of a pixel); `out[(row·width + x)·spp + s]`.
fn rasterize_band(
    p: &Projected,
    mesh: &Mesh,
    band: usize,
    samples: &[[i64; 2]],
    out: &mut [Option<Hit>],
    depth: &mut [f32],
) {
    let spp = samples.len();
    let y0 = band as u32 * BAND_ROWS;
    let y1 = (y0 + BAND_ROWS).min(p.height);
    let s = SUBPIXEL as i64;
    for &t in &p.bins[band] {
        let tri = mesh.triangles[t as usize];
        let Some(snap) = SnappedTriangle::new(tri.map(|i| p.fixed[i as usize])) else {
            continue;
        };
        let [xmin, xmax, ymin, ymax] = snap.cells();
        let (xmin, xmax) = (xmin.max(0), xmax.min(p.width as i64 - 1));
        let (ymin, ymax) = (ymin.max(y0 as i64), ymax.min(y1 as i64 - 1));
        if xmin > xmax || ymin > ymax {
            continue;
        }
        let idx = snap.order;
        let iz = idx.map(|k| p.inv_z[tri[k] as usize]);
        for py in ymin..=ymax {
            for px in xmin..=xmax {
                let base = ((py as u32 - y0) as usize * p.width as usize + px as usize) * spp;
                for (si, off) in samples.iter().enumerate() {
                    let q = [px * s + off[0], py * s + off[1]];
                    let Some(b) = snap.cover(q) else {
                        continue;
                    };
                    let q_depth = b[0] * iz[0] + b[1] * iz[1] + b[2] * iz[2];
                    let k = base + si;
                    if q_depth > depth[k] {
                        depth[k] = q_depth;
                        let mut l = [0.0f32; 3];
                        for c in 0..3 {
                            l[idx[c]] = b[c];
                        }
                        out[k] = Some(Hit { tri: t, l });
                    }
                }
            }
        }
    }
}

/// Snaps sample offsets (fractions of a pixel) to the sub-pixel grid.
pub fn snap_samples(samples: &[[f32; 2]]) -> Vec<[i64; 2]> {
    samples
        .iter()
        .map(|o| {
            [
                (o[0] as f64 * SUBPIXEL).round() as i64,
                (o[1] as f64 * SUBPIXEL).round() as i64,
            ]
        })
        .collect()
}

/// The one sample of the screen passes: the pixel centre.
pub const PIXEL_CENTRE: [[f32; 2]; 1] = [[0.5, 0.5]];

/// Rasterizes the whole image with the given per-pixel sample offsets and calls
/// `shade_pixel(x, y, hits)` for every pixel (hits: one per sample) in parallel over bands of
/// rows. Returns the values in row-major order. Deterministic: each band is rasterized
/// independently in triangle order.
pub fn rasterize<T, F>(p: &Projected, mesh: &Mesh, samples: &[[f32; 2]], shade_pixel: F) -> Vec<T>
where
    T: Send,
    F: Fn(u32, u32, &[Option<Hit>]) -> T + Sync,
{
    let snapped = snap_samples(samples);
    let spp = snapped.len();
    let bands = p.bins.len();
    let rows: Vec<Vec<T>> = (0..bands)
        .into_par_iter()
        .map(|band| {
            let y0 = band as u32 * BAND_ROWS;
            let y1 = (y0 + BAND_ROWS).min(p.height);
            let n = (y1 - y0) as usize * p.width as usize * spp;
            let mut hits = vec![None; n];
            let mut depth = vec![0.0f32; n];
            rasterize_band(p, mesh, band, &snapped, &mut hits, &mut depth);
            let mut out = Vec::with_capacity((y1 - y0) as usize * p.width as usize);
            for y in y0..y1 {
                for x in 0..p.width {
                    let k = ((y - y0) as usize * p.width as usize + x as usize) * spp;
                    out.push(shade_pixel(x, y, &hits[k..k + spp]));
                }
            }
            out
        })
        .collect();
    rows.into_iter().flatten().collect()
}

/// Perspective-correct barycentrics of a hit.
#[inline]
pub fn perspective_barycentrics(p: &Projected, mesh: &Mesh, hit: &Hit) -> [f32; 3] {
    let tri = mesh.triangles[hit.tri as usize];
    let w = [0, 1, 2].map(|k| hit.l[k] * p.inv_z[tri[k] as usize]);
    let s = w[0] + w[1] + w[2];
    if s > 0.0 {
        w.map(|x| x / s)
    } else {
        hit.l
    }
}

/// Analytic screen derivatives of the texture coordinate at a hit: the UV of a triangle is
/// `u = (Σ l_i u_i / z_i) / (Σ l_i / z_i)` with `l_i` linear in the screen position, so
/// `∂u/∂x = (∂U/∂x − u ∂q/∂x) / q` with `U = Σ l_i u_i / z_i`, `q = Σ l_i / z_i`.
pub fn uv_derivatives(p: &Projected, mesh: &Mesh, hit: &Hit) -> UvDerivatives {
    let tri = mesh.triangles[hit.tri as usize];
    let s = tri.map(|i| p.exact[i as usize]);
    // l_0 = E(v1, v2, p) / A with E(a, b, p) = (bx − ax)(py − ay) − (by − ay)(px − ax).
    let area =
        (s[1][0] - s[0][0]) * (s[2][1] - s[0][1]) - (s[1][1] - s[0][1]) * (s[2][0] - s[0][0]);
    if area == 0.0 {
        return UvDerivatives {
            dx: [0.0; 2],
            dy: [0.0; 2],
        };
    }
    let grad = |a: [f64; 2], b: [f64; 2]| [-(b[1] - a[1]) / area, (b[0] - a[0]) / area];
    let g = [grad(s[1], s[2]), grad(s[2], s[0]), grad(s[0], s[1])];
    let iz = tri.map(|i| p.inv_z[i as usize] as f64);
    let uv = tri.map(|i| mesh.uvs[i as usize]);
    let l = hit.l.map(|x| x as f64);
    let q: f64 = (0..3).map(|k| l[k] * iz[k]).sum();
    let mut d = [[0.0f32; 2]; 2];
    for axis in 0..2 {
        let qd: f64 = (0..3).map(|k| g[k][axis] * iz[k]).sum();
        for c in 0..2 {
            let u: f64 = (0..3).map(|k| l[k] * iz[k] * uv[k][c] as f64).sum::<f64>() / q;
            let ud: f64 = (0..3).map(|k| g[k][axis] * iz[k] * uv[k][c] as f64).sum();
            d[axis][c] = ((ud - u * qd) / q) as f32;
        }
    }
    UvDerivatives { dx: d[0], dy: d[1] }
}
