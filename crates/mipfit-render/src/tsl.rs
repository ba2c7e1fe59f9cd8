//! Texture-space lighting (SPEC §2 A1–A3, FIG. 3 block 12, FIG. 5 steps 32–34): shade the
//! object into its own UV layout at level `m`, fill a gutter, box-filter the lit texture into
//! a MIP chain.
//!
//! 1. **UV raster.** Every triangle is rasterized with its texture coordinates as positions
//!    into a `w_m × h_m` texture (level `m`'s size), at texel centres, with the same snapped
//!    integer edge functions and tie rule as the screen rasterizer ([`crate::raster`]), so a
//!    texel on an edge shared by two triangles is shaded once. Coordinates outside `[0, 1)`
//!    wrap (`REPEAT`). Where UV islands overlap (mirrored or non-injective UVs) the surface
//!    point nearer the camera wins, ties to the lower triangle index: texture-space lighting
//!    needs a unique UV layout, and this keeps the visible side right where it has none.
//! 2. **Shade.** Each covered texel evaluates eq. 5 with its own point-sampled lobe of level
//!    `m` (`N, k, p` of texel `(x, y)` of level `m`, and its anisotropy where the chain has
//!    one, [`crate::shading::shade_texel`]; and its `kd`, `F0` from the same texel of
//!    the material's appearance, [`crate::appearance`]), the surface frame and position
//!    interpolated affinely in UV space, the view vector from that position to the eye.
//!    Triangles that face away from the camera everywhere, or whose screen bounding box misses
//!    the image, are culled (option): the screen pass cannot read them.
//! 3. **Gutter.** Every texel that no triangle covered takes the value of the nearest covered
//!    texel (breadth-first from all covered texels at once, 4-neighbourhood, wrapping, in scan
//!    order), so bilinear, trilinear and anisotropic filtering never read an unlit texel at
//!    any level, across UV-island borders and seams.
//! 4. **MIP.** Levels `m + 1 …` are box-filtered (exact coverage for non-power-of-two sizes).

use crate::camera::Camera;
use crate::plan::{LitPlan, ReadSet};
use crate::raster::{SnappedTriangle, SUBPIXEL};
use crate::render::Material;
use crate::shading::{shade_point, Frame, Light, Surface, ANISO_TEXEL};
use crate::texture::{Level, MipChain};
use glam::Vec3;
use mipfit_core::chain::axis_weights;
use mipfit_core::Brdf;
use mipfit_mesh::Mesh;
use rayon::prelude::*;
use std::collections::VecDeque;

/// The lit texture of one frame: levels `m …` of radiance.
#[derive(Clone, Debug)]
pub struct LitTexture {
    pub chain: MipChain<1>,
    /// Texels shaded by the BRDF (the cost of the pass).
    pub texels_shaded: u64,
    /// Texels filled by the gutter (copied, not shaded).
    pub gutter_texels: u64,
    /// Texels that more than one triangle covered (overlapping UVs).
    pub overlapping_texels: u64,
    /// Triangles culled (facing away or off screen).
    pub culled_triangles: u64,
}

/// One covered texel: the triangle, its UV-space barycentrics and the view depth that decides
/// overlaps.
#[derive(Clone, Copy, Debug)]
struct Cover {
    tri: u32,
    b: [f32; 3],
    depth: f32,
}

/// Shades the covered texels of one level: eq. 5 with the texel's own lobe (and surface) at
/// the surface point its cover names.
struct CoverShader<'a> {
    mesh: &'a Mesh,
    brdf: Brdf,
    material: &'a Material,
    level: u32,
    lobes: &'a Level<ANISO_TEXEL>,
    eye: Vec3,
    lights: &'a [Light],
    surface: &'a Surface,
}

impl<'a> CoverShader<'a> {
    fn new(
        mesh: &'a Mesh,
        material: &'a Material,
        level: u32,
        eye: Vec3,
        lights: &'a [Light],
        surface: &'a Surface,
    ) -> Self {
        CoverShader {
            mesh,
            brdf: material.brdf,
            material,
            level,
            lobes: material.fitted.level(level),
            eye,
            lights,
            surface,
        }
    }

    /// The radiance of texel `k`, covered by `c`.
    #[inline]
    fn shade(&self, k: usize, c: &Cover) -> f32 {
        let tri = self.mesh.triangles[c.tri as usize];
        let (pos, frame) = surface_at(self.mesh, tri, c.b);
        let w = self.lobes.width as usize;
        let surface = self.material.surface_of_texel(
            self.surface,
            self.level,
            (k % w) as i64,
            (k / w) as i64,
        );
        shade_point(
            self.brdf,
            &self.lobes.texels[k],
            &frame,
            pos,
            self.eye,
            self.lights,
            &surface,
        )
    }
}

/// Whether texture-space lighting may skip a triangle: it faces away from the eye at all three
/// vertices, or its screen bounding box misses the image.
pub fn culled(mesh: &Mesh, tri: [u32; 3], cam: &Camera) -> bool {
    let p = tri.map(|i| Vec3::from(mesh.positions[i as usize]));
    let ng = (p[1] - p[0]).cross(p[2] - p[0]);
    if p.iter().all(|q| ng.dot(cam.eye - *q) <= 0.0) {
        return true;
    }
    let axes = cam.axes();
    let f = cam.focal_px();
    let [cx, cy] = cam.principal_point();
    let v = p.map(|q| cam.to_view(&axes, q));
    if v.iter().any(|q| -q.z <= 0.0) {
        return false;
    }
    let xs = v.map(|q| cx + f * q.x / -q.z);
    let ys = v.map(|q| cy - f * q.y / -q.z);
    xs.iter().all(|&x| x < 0.0)
        || xs.iter().all(|&x| x > cam.width as f32)
        || ys.iter().all(|&y| y < 0.0)
        || ys.iter().all(|&y| y > cam.height as f32)
}

/// Rasterizes `triangles` (indices into the mesh's, in order) in UV space at a `w × h` level,
/// at the texels `wanted` keeps (all when `None`).
fn uv_raster(
    mesh: &Mesh,
    cam: &Camera,
    w: u32,
    h: u32,
    triangles: &[u32],
    wanted: Option<&dyn Fn(usize) -> bool>,
) -> (Vec<Option<Cover>>, u64) {
    let mut cover: Vec<Option<Cover>> = vec![None; w as usize * h as usize];
    let axes = cam.axes();
    let depth_of = |q: Vec3| -cam.to_view(&axes, q).z;
    let s = SUBPIXEL as i64;
    let mut overlaps = 0u64;
    for &t in triangles {
        let tri = &mesh.triangles[t as usize];
        let snapped = tri.map(|i| {
            let uv = mesh.uvs[i as usize];
            [
                (uv[0] as f64 * w as f64 * SUBPIXEL).round() as i64,
                (uv[1] as f64 * h as f64 * SUBPIXEL).round() as i64,
            ]
        });
        let Some(snap) = SnappedTriangle::new(snapped) else {
            continue;
        };
        let idx = snap.order;
        let pos = idx.map(|k| Vec3::from(mesh.positions[tri[k] as usize]));
        let [xmin, xmax, ymin, ymax] = snap.cells();
        for ty in ymin..=ymax {
            for tx in xmin..=xmax {
                let k = ty.rem_euclid(h as i64) as usize * w as usize
                    + tx.rem_euclid(w as i64) as usize;
                if wanted.is_some_and(|f| !f(k)) {
                    continue;
                }
                let Some(bl) = snap.cover([tx * s + s / 2, ty * s + s / 2]) else {
                    continue;
                };
                let p = pos[0] * bl[0] + pos[1] * bl[1] + pos[2] * bl[2];
                let depth = depth_of(p);
                let mut b = [0.0f32; 3];
                for c in 0..3 {
                    b[idx[c]] = bl[c];
                }
                // Overlapping UVs: the surface point nearer the camera wins, ties to the
                // earlier triangle.
                let wins = match &cover[k] {
                    Some(old) => {
                        overlaps += 1;
                        depth < old.depth
                    }
                    None => true,
                };
                if wins {
                    cover[k] = Some(Cover { tri: t, b, depth });
                }
            }
        }
    }
    (cover, overlaps)
}

/// Fills every unlit texel with the value of the nearest lit one (multi-source breadth-first
/// search, 4-neighbourhood, wrapping, deterministic scan order). Returns how many it filled;
/// leaves the level unchanged when nothing is lit.
pub fn fill_gutter(level: &mut Level<1>, lit: &mut [bool]) -> u64 {
    let (w, h) = (level.width as usize, level.height as usize);
    let mut queue: VecDeque<usize> = (0..w * h).filter(|&k| lit[k]).collect();
    let mut filled = 0u64;
    while let Some(k) = queue.pop_front() {
        let (x, y) = (k % w, k / w);
        let neighbours = [
            (x + w - 1) % w + y * w,
            (x + 1) % w + y * w,
            x + ((y + h - 1) % h) * w,
            x + ((y + 1) % h) * w,
        ];
        for n in neighbours {
            if !lit[n] {
                lit[n] = true;
                level.texels[n] = level.texels[k];
                filled += 1;
                queue.push_back(n);
            }
        }
    }
    filled
}

/// Shades the lit texture of `plan` (its level `m` and triangles, [`crate::plan::LitPlan`]) with
/// the fitted lobes (and appearance) of `material` and builds its MIP chain.
pub fn shade_texture_space(
    mesh: &Mesh,
    material: &Material,
    plan: &LitPlan,
    cam: &Camera,
    lights: &[Light],
    surface: &Surface,
) -> LitTexture {
    let m = plan.level;
    let lobes = material.fitted.level(m);
    let (w, h) = (lobes.width, lobes.height);
    if let Some(reads) = &plan.reads {
        return shade_read_texels(mesh, material, plan, reads, cam, lights, surface);
    }
    let (cover, overlaps) = uv_raster(mesh, cam, w, h, &plan.triangles, None);
    let culled_triangles = (mesh.triangles.len() - plan.triangles.len()) as u64;
    let shader = CoverShader::new(mesh, material, m, cam.eye, lights, surface);
    let texels: Vec<[f32; 1]> = cover
        .par_iter()
        .enumerate()
        .map(|(k, c)| [c.as_ref().map_or(0.0, |c| shader.shade(k, c))])
        .collect();
    let mut lit: Vec<bool> = cover.iter().map(|c| c.is_some()).collect();
    let texels_shaded = lit.iter().filter(|&&l| l).count() as u64;
    let mut level = Level {
        width: w,
        height: h,
        texels,
    };
    let gutter_texels = fill_gutter(&mut level, &mut lit);
    let chain = MipChain::box_filtered(material.fitted.width0, material.fitted.height0, m, level);
    LitTexture {
        chain,
        texels_shaded,
        gutter_texels,
        overlapping_texels: overlaps,
        culled_triangles,
    }
}

/// The per-texel rule ([`crate::level::LevelRule::TexelFeedback`]): every texel `reads` holds,
/// lit at the finest level it is read. Level by level from the finest: a read texel whose
/// inputs one level down are all read (and so lit) is their box filter, exactly as
/// [`MipChain::box_filtered`] computes it; any other read texel is shaded at its own level
/// with its own lobe, or, where no triangle covers it, takes the gutter value of the nearest
/// lit texel ([`fill_gutter`]). Texels nobody reads are not lit. With every texel of level `m`
/// and above read, this is exactly the single-level pass.
fn shade_read_texels(
    mesh: &Mesh,
    material: &Material,
    plan: &LitPlan,
    reads: &ReadSet,
    cam: &Camera,
    lights: &[Light],
    surface: &Surface,
) -> LitTexture {
    let (w0, h0) = (material.fitted.width0, material.fitted.height0);
    let mut levels: Vec<Level<1>> = Vec::with_capacity(reads.levels.len());
    let (mut texels_shaded, mut gutter_texels, mut overlapping_texels) = (0u64, 0u64, 0u64);
    for (i, mask) in reads.levels.iter().enumerate() {
        let l = reads.base + i as u32;
        let lobes = material.fitted.level(l);
        let (w, h) = (lobes.width, lobes.height);
        let n = w as usize * h as usize;
        // 1. Box filters of read texels whose inputs are all read.
        let mut filtered: Vec<Option<f32>> = vec![None; n];
        if i > 0 {
            let (fine, fine_mask) = (&levels[i - 1], &reads.levels[i - 1]);
            let wx = axis_weights(w0, fine.width, w);
            let wy = axis_weights(h0, fine.height, h);
            filtered
                .par_chunks_mut(w as usize)
                .enumerate()
                .for_each(|(y, row)| {
                    for (x, out) in row.iter_mut().enumerate() {
                        if !mask.get(x as u32, y as u32) {
                            continue;
                        }
                        let complete = wy[y]
                            .iter()
                            .all(|&(fy, _)| wx[x].iter().all(|&(fx, _)| fine_mask.get(fx, fy)));
                        if !complete {
                            continue;
                        }
                        let mut acc = 0.0f64;
                        for &(fy, wyv) in &wy[y] {
                            for &(fx, wxv) in &wx[x] {
                                let t =
                                    fine.texels[fy as usize * fine.width as usize + fx as usize];
                                acc += wyv * wxv * t[0] as f64;
                            }
                        }
                        *out = Some(acc as f32);
                    }
                });
        }
        // 2. The other read texels: shaded where a triangle covers them.
        let wanted = |k: usize| mask.get_index(k) && filtered[k].is_none();
        let (cover, overlaps) = uv_raster(mesh, cam, w, h, &plan.triangles, Some(&wanted));
        overlapping_texels += overlaps;
        let shader = CoverShader::new(mesh, material, l, cam.eye, lights, surface);
        let texels: Vec<[f32; 1]> = cover
            .par_iter()
            .zip(&filtered)
            .enumerate()
            .map(|(k, (c, f))| match (c, f) {
                (_, Some(v)) => [*v],
                (Some(c), None) => [shader.shade(k, c)],
                (None, None) => [0.0],
            })
            .collect();
        texels_shaded += cover.iter().filter(|c| c.is_some()).count() as u64;
        // 3. Read texels nothing lit: the gutter.
        let mut lit: Vec<bool> = (0..n)
            .map(|k| cover[k].is_some() || filtered[k].is_some())
            .collect();
        gutter_texels += (0..n).filter(|&k| mask.get_index(k) && !lit[k]).count() as u64;
        let mut level = Level {
            width: w,
            height: h,
            texels,
        };
        fill_gutter(&mut level, &mut lit);
        levels.push(level);
    }
    LitTexture {
        chain: MipChain {
            width0: w0,
            height0: h0,
            base: reads.base,
            levels,
        },
        texels_shaded,
        gutter_texels,
        overlapping_texels,
        culled_triangles: (mesh.triangles.len() - plan.triangles.len()) as u64,
    }
}

/// Position and tangent frame at barycentrics `b` of triangle `tri` (interpolated normal,
/// tangent and bitangent sign).
#[inline]
pub fn surface_at(mesh: &Mesh, tri: [u32; 3], b: [f32; 3]) -> (Vec3, Frame) {
    let mut pos = Vec3::ZERO;
    let mut n = Vec3::ZERO;
    let mut t = Vec3::ZERO;
    let mut sign = 0.0;
    for k in 0..3 {
        let i = tri[k] as usize;
        pos += Vec3::from(mesh.positions[i]) * b[k];
        n += Vec3::from(mesh.normals[i]) * b[k];
        let tg = mesh.tangents[i];
        t += Vec3::new(tg[0], tg[1], tg[2]) * b[k];
        sign += tg[3] * b[k];
    }
    (pos, Frame::new(n, t, sign))
}
