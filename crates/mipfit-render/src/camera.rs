//! The pinhole camera: a look-at view, a vertical field of view, and a sub-pixel image shift.
//!
//! Conventions: right-handed world; view space looks along −Z with +Y up; pixel `(x, y)` has
//! its centre at `(x + ½, y + ½)`, `y` downwards. A point at view-space `(X, Y, Z)`, depth
//! `z = −Z > 0`, lands at `x = cx + f X / z`, `y = cy − f Y / z` with `f = (h/2) / tan(fov/2)`
//! and `(cx, cy) = (w/2 + pan_x, h/2 + pan_y)`: `pan` moves the image by a sub-pixel amount
//! without moving the eye, which is what a sequence for shimmer needs.

use glam::{Mat3, Vec3};

/// A perspective camera and its image.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Camera {
    pub eye: Vec3,
    pub target: Vec3,
    pub up: Vec3,
    /// Vertical field of view, degrees.
    pub fov_y_deg: f32,
    pub width: u32,
    pub height: u32,
    /// Image shift in pixels (`+x` right, `+y` down).
    pub pan: [f32; 2],
}

/// Default vertical field of view (degrees).
pub const DEFAULT_FOV_Y_DEG: f32 = 40.0;

impl Camera {
    /// The camera of `mipfit render`: at `distance` bounding-sphere radii from the centre on
    /// the +Z side, looking along −Z at the centre, +Y up.
    pub fn framing(centre: [f32; 3], radius: f32, distance: f32, width: u32, height: u32) -> Self {
        let c = Vec3::from(centre);
        Camera {
            eye: c + Vec3::Z * (distance * radius),
            target: c,
            up: Vec3::Y,
            fov_y_deg: DEFAULT_FOV_Y_DEG,
            width,
            height,
            pan: [0.0, 0.0],
        }
    }

    /// [`Camera::framing`] orbited about the centre: `orbit = [yaw, pitch]` in degrees (yaw
    /// turns the eye about +Y from the +Z side towards +X, pitch raises it towards +Y; at
    /// `[0, 0]` this is `framing`). The up vector stays +Y, or +Z looking straight down/up.
    pub fn orbiting(
        centre: [f32; 3],
        radius: f32,
        distance: f32,
        orbit: [f32; 2],
        width: u32,
        height: u32,
    ) -> Self {
        let mut cam = Camera::framing(centre, radius, distance, width, height);
        let (yaw, pitch) = (orbit[0].to_radians(), orbit[1].to_radians());
        let dir = Vec3::new(
            yaw.sin() * pitch.cos(),
            pitch.sin(),
            yaw.cos() * pitch.cos(),
        );
        cam.eye = cam.target + dir * (distance * radius);
        if pitch.cos().abs() < 1.0e-4 {
            cam.up = Vec3::new(-yaw.sin(), 0.0, -yaw.cos()) * pitch.sin().signum();
        }
        cam
    }

    /// Rows of the world-to-view rotation: view axes `x` (right), `y` (up), `z` (backwards).
    pub fn axes(&self) -> Mat3 {
        let back = (self.eye - self.target).normalize();
        let right = self.up.cross(back).normalize();
        let up = back.cross(right);
        Mat3::from_cols(right, up, back).transpose()
    }

    /// World point to view space.
    #[inline]
    pub fn to_view(&self, axes: &Mat3, p: Vec3) -> Vec3 {
        *axes * (p - self.eye)
    }

    /// View-space direction to world space.
    pub fn view_dir_to_world(&self, d: Vec3) -> Vec3 {
        self.axes().transpose() * d
    }

    /// Focal length in pixels, `f = (h/2) / tan(fov/2)`.
    pub fn focal_px(&self) -> f32 {
        (self.height as f32 * 0.5) / (self.fov_y_deg.to_radians() * 0.5).tan()
    }

    /// Principal point `(cx, cy)` in pixels, pan included.
    pub fn principal_point(&self) -> [f32; 2] {
        [
            self.width as f32 * 0.5 + self.pan[0],
            self.height as f32 * 0.5 + self.pan[1],
        ]
    }

    /// The largest `tan²` of the angle between the optical axis and a ray through the image
    /// (at a corner), which bounds the off-axis magnification of the projection.
    pub fn max_tan_sq(&self) -> f32 {
        let f = self.focal_px();
        let [cx, cy] = self.principal_point();
        let mut best = 0.0f32;
        for x in [0.0, self.width as f32] {
            for y in [0.0, self.height as f32] {
                best = best.max(((x - cx).powi(2) + (y - cy).powi(2)) / (f * f));
            }
        }
        best
    }
}
