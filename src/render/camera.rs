//! Cameras: a pan/zoom rectangle for 1D and 2D, an orbit camera for 3D.

use glam::{Mat4, Vec3};

/// The world rectangle that must be visible. The viewport's aspect ratio widens one side so that
/// pixels stay square; in 1D only the `x` part is used and the rods fill the strip's height.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Camera2d {
    pub center: [f32; 2],
    pub half_size: [f32; 2],
}

impl Camera2d {
    pub fn whole_box(box_len: f64) -> Self {
        let h = box_len as f32 / 2.0;
        Self {
            center: [h, h],
            half_size: [h, h],
        }
    }

    /// The crop `min..max` of the box (corners in world units, any order).
    pub fn crop(min: [f32; 2], max: [f32; 2]) -> Self {
        Self {
            center: [(min[0] + max[0]) / 2.0, (min[1] + max[1]) / 2.0],
            half_size: [(max[0] - min[0]).abs() / 2.0, (max[1] - min[1]).abs() / 2.0],
        }
    }

    pub(crate) fn is_valid(&self) -> bool {
        let finite = self
            .center
            .iter()
            .chain(&self.half_size)
            .all(|v| v.is_finite());
        finite && self.half_size.iter().all(|&h| h > 0.0)
    }

    /// World-to-clip matrix and the size of a pixel in world units along x and y, for a viewport
    /// of `size` pixels.
    pub(crate) fn transform(&self, size: [u32; 2], dim: usize) -> (Mat4, [f32; 2]) {
        let (w, h) = (size[0].max(1) as f32, size[1].max(1) as f32);
        let [cx, cy] = self.center;
        if dim == 1 {
            // Across: the crop in x; up: a fixed [-1, 1] so rods keep their share of the strip.
            let hx = self.half_size[0];
            let m = glam::camera::rh::proj::directx::orthographic(
                cx - hx,
                cx + hx,
                -1.0,
                1.0,
                -1.0,
                1.0,
            );
            return (m, [2.0 * hx / w, 2.0 / h]);
        }
        let pixel = (2.0 * self.half_size[0] / w).max(2.0 * self.half_size[1] / h);
        let (hx, hy) = (pixel * w / 2.0, pixel * h / 2.0);
        let m = glam::camera::rh::proj::directx::orthographic(
            cx - hx,
            cx + hx,
            cy - hy,
            cy + hy,
            -1.0,
            1.0,
        );
        (m, [pixel, pixel])
    }
}

/// An orbit camera around `target`, with the world's `z` axis up.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Camera3d {
    pub target: [f32; 3],
    /// Azimuth about `z`, radians, measured from the `x` axis.
    pub yaw: f32,
    /// Elevation above the `xy` plane, radians; kept inside ±89° when the matrix is built.
    pub pitch: f32,
    pub distance: f32,
    /// Field of view across the shorter side of the viewport, radians.
    pub fov: f32,
}

impl Camera3d {
    /// Looking at the box centre from above one corner, just far enough for the whole box
    /// (its circumscribed sphere) to fit the shorter side of the viewport.
    pub fn whole_box(box_len: f64) -> Self {
        let l = box_len as f32;
        let fov = 35f32.to_radians();
        let radius = l * 3f32.sqrt() / 2.0;
        Self {
            target: [l / 2.0; 3],
            yaw: 35f32.to_radians(),
            pitch: 25f32.to_radians(),
            distance: 1.05 * radius / (fov / 2.0).sin(),
            fov,
        }
    }

    pub(crate) fn is_valid(&self) -> bool {
        let finite = self.target.iter().all(|v| v.is_finite())
            && self.yaw.is_finite()
            && self.pitch.is_finite();
        finite
            && self.distance.is_finite()
            && self.distance > 0.0
            && self.fov > 0.0
            && self.fov < std::f32::consts::PI
    }

    /// View and projection matrices. `scene_radius` bounds everything drawn around the box
    /// centre `box_center`; the depth range is fitted to it, which keeps depth precision useful.
    pub(crate) fn matrices(
        &self,
        size: [u32; 2],
        box_center: Vec3,
        scene_radius: f32,
    ) -> (Mat4, Mat4) {
        let aspect = size[0].max(1) as f32 / size[1].max(1) as f32;
        let pitch = self.pitch.clamp(-89f32.to_radians(), 89f32.to_radians());
        let target = Vec3::from(self.target);
        let dir = Vec3::new(
            pitch.cos() * self.yaw.cos(),
            pitch.cos() * self.yaw.sin(),
            pitch.sin(),
        );
        let eye = target + self.distance * dir;
        let view = glam::camera::rh::view::look_at_mat4(eye, target, Vec3::Z);
        let fov_y = if aspect < 1.0 {
            2.0 * ((self.fov / 2.0).tan() / aspect).atan()
        } else {
            self.fov
        };
        let reach = eye.distance(box_center) + scene_radius;
        let far = reach.max(1e-3);
        let near = (eye.distance(box_center) - scene_radius).max(far * 1e-3);
        let proj = glam::camera::rh::proj::directx::perspective(fov_y, aspect, near, far);
        (view, proj)
    }
}
