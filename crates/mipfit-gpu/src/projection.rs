//! mipfit-render's pinhole camera (`mipfit_render::camera`) as GPU matrices.
//!
//! A view-space point `(X, Y, Z)`, depth `z = −Z`, lands at pixel `x = cx + f X / z`,
//! `y = cy − f Y / z`. In clip space that is
//! `clip = (2f/w · X − (2cx/w − 1) Z, 2f/h · Y − (1 − 2cy/h) Z, near, −Z)`: NDC `x` and `y` map
//! back to those pixels through wgpu's viewport (y down), and NDC depth `near / z` is the
//! reversed depth of the screen passes (linear in `1/z`, as the CPU's depth test).

use glam::{DMat4, DVec3, DVec4};
use mipfit_render::camera::Camera;

/// World → view as a 4×4 matrix (rows of `Camera::axes`, translation by −eye).
pub fn view_from_world(cam: &Camera) -> DMat4 {
    let axes = cam.axes();
    let r = [axes.row(0), axes.row(1), axes.row(2)]
        .map(|v| DVec3::new(v.x as f64, v.y as f64, v.z as f64));
    let eye = DVec3::new(cam.eye.x as f64, cam.eye.y as f64, cam.eye.z as f64);
    DMat4::from_cols(
        DVec4::new(r[0].x, r[1].x, r[2].x, 0.0),
        DVec4::new(r[0].y, r[1].y, r[2].y, 0.0),
        DVec4::new(r[0].z, r[1].z, r[2].z, 0.0),
        DVec4::new(-r[0].dot(eye), -r[1].dot(eye), -r[2].dot(eye), 1.0),
    )
}

/// World → clip (module doc), column-major for WGSL.
pub fn clip_from_world(cam: &Camera, near: f64) -> [[f32; 4]; 4] {
    let f = cam.focal_px() as f64;
    let [cx, cy] = cam.principal_point().map(|v| v as f64);
    let (w, h) = (cam.width as f64, cam.height as f64);
    // Rows of the projection.
    let rows = [
        [2.0 * f / w, 0.0, -(2.0 * cx / w - 1.0), 0.0],
        [0.0, 2.0 * f / h, -(1.0 - 2.0 * cy / h), 0.0],
        [0.0, 0.0, 0.0, near],
        [0.0, 0.0, -1.0, 0.0],
    ];
    let proj = DMat4::from_cols_array_2d(&rows).transpose();
    let m = proj * view_from_world(cam);
    m.to_cols_array_2d().map(|c| c.map(|v| v as f32))
}

/// Row z of world → view: view depth `= −(dot(row.xyz, p) + row.w)`.
pub fn view_z_row(cam: &Camera) -> [f32; 4] {
    let v = view_from_world(cam);
    let r = v.row(2);
    [r.x as f32, r.y as f32, r.z as f32, r.w as f32]
}

#[cfg(test)]
mod tests {
    use super::*;
    use glam::Vec3;

    #[test]
    fn clip_matches_the_cpu_projection() {
        let cam = Camera {
            eye: Vec3::new(0.3, 0.5, 3.0),
            target: Vec3::new(0.0, 0.1, 0.0),
            up: Vec3::Y,
            fov_y_deg: 40.0,
            width: 160,
            height: 90,
            pan: [0.25, -0.4],
        };
        let m = clip_from_world(&cam, 0.01);
        let m = glam::Mat4::from_cols_array_2d(&m);
        let axes = cam.axes();
        let f = cam.focal_px();
        let [cx, cy] = cam.principal_point();
        for p in [Vec3::new(0.2, -0.3, 0.1), Vec3::new(-0.5, 0.4, -0.2)] {
            let v = cam.to_view(&axes, p);
            let z = -v.z;
            let (x, y) = (cx + f * v.x / z, cy - f * v.y / z);
            let c = m * p.extend(1.0);
            let ndc = c / c.w;
            let (gx, gy) = (
                (ndc.x + 1.0) * 0.5 * cam.width as f32,
                (1.0 - ndc.y) * 0.5 * cam.height as f32,
            );
            assert!(
                (gx - x).abs() < 1e-3 && (gy - y).abs() < 1e-3,
                "{gx} {gy} vs {x} {y}"
            );
            assert!((ndc.z - 0.01 / z).abs() < 1e-6);
            let row = view_z_row(&cam);
            let depth = -(row[0] * p.x + row[1] * p.y + row[2] * p.z + row[3]);
            assert!((depth - z).abs() < 1e-5);
        }
    }
}
