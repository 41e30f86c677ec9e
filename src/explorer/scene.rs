//! The interactive camera of the scene and particle picking: the inverse of the renderer's
//! mappings from world to pixels.
//!
//! The renderer keeps its camera transforms crate-private; they are used here as they are, so
//! that picking can never drift from what is drawn. The scene texture is drawn without the
//! renderer's colour bar (the explorer draws its own beside it), so the whole texture is the
//! scene and its pixels map straight to the world.

use glam::{Vec3, Vec4};

use crate::render::{Camera2d, Camera3d};
use crate::snapshot::Snapshot;

/// Camera state for one system: a crop for 1D and 2D, an orbit camera for 3D.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct SceneCamera {
    pub dim: usize,
    pub box_len: f64,
    pub camera2d: Camera2d,
    pub camera3d: Camera3d,
}

/// A particle as it was when picked: what the panel reports of it.
#[derive(Clone, Debug, PartialEq)]
pub struct Picked {
    pub index: usize,
    pub time: f64,
    pub position: [f32; 3],
    pub mass: f32,
    pub diameter: f32,
    pub velocity: [f32; 3],
}

/// Smallest and largest visible width, as fractions of the box side.
const ZOOM_LIMITS: (f32, f32) = (1e-3, 20.0);

impl SceneCamera {
    pub fn whole_box(dim: usize, box_len: f64) -> Self {
        Self {
            dim,
            box_len,
            camera2d: Camera2d::whole_box(box_len),
            camera3d: Camera3d::whole_box(box_len),
        }
    }

    /// World units per pixel (1D and 2D) in a viewport of `size` pixels.
    fn pixel(&self, size: [f32; 2]) -> f32 {
        let c = &self.camera2d;
        if self.dim == 1 {
            2.0 * c.half_size[0] / size[0].max(1.0)
        } else {
            (2.0 * c.half_size[0] / size[0].max(1.0)).max(2.0 * c.half_size[1] / size[1].max(1.0))
        }
    }

    /// The world point (x, y) under pixel `p` (origin top left) of a viewport of `size`; in 1D
    /// y is meaningless and 0.
    pub fn pixel_to_world(&self, p: [f32; 2], size: [f32; 2]) -> [f32; 2] {
        let px = self.pixel(size);
        let c = &self.camera2d;
        let x = c.center[0] + (p[0] - size[0] / 2.0) * px;
        if self.dim == 1 {
            return [x, 0.0];
        }
        [x, c.center[1] + (size[1] / 2.0 - p[1]) * px]
    }

    /// Drag by `delta` pixels: pans 1D and 2D, orbits 3D.
    pub fn drag(&mut self, delta: [f32; 2], size: [f32; 2]) {
        if self.dim == 3 {
            let c = &mut self.camera3d;
            c.yaw -= delta[0] * 0.008;
            c.pitch = (c.pitch + delta[1] * 0.008).clamp(-1.55, 1.55);
            return;
        }
        let px = self.pixel(size);
        self.camera2d.center[0] -= delta[0] * px;
        if self.dim == 2 {
            self.camera2d.center[1] += delta[1] * px;
        }
    }

    /// Zooms in by `factor` (> 1 in, < 1 out) about the pixel `at`, which stays on the same
    /// world point (1D, 2D); 3D moves the camera towards its target.
    pub fn zoom(&mut self, factor: f32, at: [f32; 2], size: [f32; 2]) {
        if !(factor.is_finite() && factor > 0.0) {
            return;
        }
        let l = self.box_len as f32;
        if self.dim == 3 {
            let c = &mut self.camera3d;
            c.distance = (c.distance / factor).clamp(l * 0.05, l * 20.0);
            return;
        }
        let before = self.pixel_to_world(at, size);
        let c = &mut self.camera2d;
        let (lo, hi) = (ZOOM_LIMITS.0 * l / 2.0, ZOOM_LIMITS.1 * l / 2.0);
        let axes = if self.dim == 1 { 1 } else { 2 };
        let scale = (c.half_size[0] / factor).clamp(lo, hi) / c.half_size[0];
        for k in 0..axes {
            c.half_size[k] *= scale;
        }
        let after = self.pixel_to_world(at, size);
        for k in 0..axes {
            self.camera2d.center[k] += before[k] - after[k];
        }
    }

    /// The particle drawn under pixel `p` (origin top left) of a viewport of `size` pixels
    /// showing `snapshot`, with its mass, diameter, position and velocity.
    pub fn pick_particle(
        &self,
        snapshot: &Snapshot,
        p: [f32; 2],
        size: [f32; 2],
    ) -> Option<Picked> {
        self.pick(snapshot, p, size).map(|i| Picked {
            index: i,
            time: snapshot.time,
            position: snapshot.positions[i],
            mass: snapshot.masses[i],
            diameter: snapshot.diameters[i],
            velocity: snapshot.velocities[i],
        })
    }

    /// The particle drawn under pixel `p`, if any.
    pub fn pick(&self, snapshot: &Snapshot, p: [f32; 2], size: [f32; 2]) -> Option<usize> {
        if snapshot.dim == 3 {
            return self.pick_3d(snapshot, p, size);
        }
        let l = snapshot.box_len as f32;
        let w = self.pixel_to_world(p, size);
        // Nothing is drawn outside the box (the renderer cuts the periodic images there).
        let axes = snapshot.dim;
        if (0..axes).any(|k| !(0.0..l).contains(&w[k])) {
            return None;
        }
        // A rod thinner than a few pixels could never be hit; give it that much width.
        let slack = if snapshot.dim == 1 {
            2.0 * self.pixel(size)
        } else {
            0.0
        };
        let mut best: Option<(usize, f32)> = None;
        for (i, pos) in snapshot.positions.iter().enumerate() {
            let mut r2 = 0.0;
            for k in 0..axes {
                let mut d = (pos[k] - w[k]).rem_euclid(l);
                if d > l / 2.0 {
                    d -= l;
                }
                r2 += d * d;
            }
            let reach = snapshot.diameters[i] / 2.0 + slack;
            if r2 <= reach * reach && best.is_none_or(|(_, b)| r2 < b) {
                best = Some((i, r2));
            }
        }
        best.map(|(i, _)| i)
    }

    /// The nearest sphere along the ray through pixel `p`.
    fn pick_3d(&self, snapshot: &Snapshot, p: [f32; 2], size: [f32; 2]) -> Option<usize> {
        let l = snapshot.box_len as f32;
        let max_radius = snapshot.diameters.iter().fold(0f32, |m, &d| m.max(d / 2.0));
        let viewport = [size[0].max(1.0) as u32, size[1].max(1.0) as u32];
        let (view, proj) = self.camera3d.matrices(
            viewport,
            Vec3::splat(l / 2.0),
            l * 3f32.sqrt() / 2.0 + max_radius,
        );
        let inverse = (proj * view).inverse();
        let ndc = [2.0 * p[0] / size[0] - 1.0, 1.0 - 2.0 * p[1] / size[1]];
        let unproject = |z: f32| {
            let v = inverse * Vec4::new(ndc[0], ndc[1], z, 1.0);
            v.truncate() / v.w
        };
        let origin = unproject(0.0);
        let dir = (unproject(1.0) - origin).normalize();
        let mut best: Option<(usize, f32)> = None;
        for (i, pos) in snapshot.positions.iter().enumerate() {
            let c = Vec3::from_array(pos.map(|x| x.rem_euclid(l)));
            let r = snapshot.diameters[i] / 2.0;
            let oc = c - origin;
            let along = oc.dot(dir);
            let miss2 = oc.length_squared() - along * along;
            if miss2 > r * r {
                continue;
            }
            let hit = along - (r * r - miss2).sqrt();
            if hit > 0.0 && best.is_none_or(|(_, b)| hit < b) {
                best = Some((i, hit));
            }
        }
        best.map(|(i, _)| i)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn snapshot(dim: usize, positions: Vec<[f32; 3]>) -> Snapshot {
        let n = positions.len();
        Snapshot {
            time: 0.0,
            dim,
            box_len: 100.0,
            positions,
            velocities: vec![[0.0; 3]; n],
            diameters: vec![4.0; n],
            masses: vec![1.0; n],
        }
    }

    #[test]
    fn the_whole_box_maps_corner_to_corner() {
        let cam = SceneCamera::whole_box(2, 100.0);
        let size = [200.0, 200.0];
        assert_eq!(cam.pixel_to_world([0.0, 0.0], size), [0.0, 100.0]);
        assert_eq!(cam.pixel_to_world([200.0, 200.0], size), [100.0, 0.0]);
        // A wide viewport widens x, keeping pixels square.
        let w = cam.pixel_to_world([0.0, 100.0], [400.0, 200.0]);
        assert_eq!(w, [-50.0, 50.0]);
    }

    #[test]
    fn zoom_keeps_the_point_under_the_cursor() {
        let mut cam = SceneCamera::whole_box(2, 100.0);
        let size = [300.0, 200.0];
        let at = [70.0, 40.0];
        let before = cam.pixel_to_world(at, size);
        cam.zoom(3.0, at, size);
        let after = cam.pixel_to_world(at, size);
        assert!((before[0] - after[0]).abs() < 1e-3 && (before[1] - after[1]).abs() < 1e-3);
        assert!((cam.camera2d.half_size[0] - 50.0 / 3.0).abs() < 1e-4);
    }

    #[test]
    fn a_drag_moves_the_world_with_the_cursor() {
        let mut cam = SceneCamera::whole_box(2, 100.0);
        let size = [200.0, 200.0];
        let grabbed = cam.pixel_to_world([50.0, 50.0], size);
        cam.drag([30.0, -20.0], size);
        assert_eq!(cam.pixel_to_world([80.0, 30.0], size), grabbed);
    }

    #[test]
    fn picking_finds_the_disc_under_the_cursor_across_the_boundary() {
        let cam = SceneCamera::whole_box(2, 100.0);
        let s = snapshot(2, vec![[50.0, 50.0, 0.0], [99.5, 10.0, 0.0]]);
        let size = [100.0, 100.0];
        assert_eq!(cam.pick(&s, [51.0, 49.0], size), Some(0));
        assert_eq!(cam.pick(&s, [20.0, 20.0], size), None);
        // The second disc wraps round to x = 1.5 on the far side.
        assert_eq!(cam.pick(&s, [1.0, 90.0], size), Some(1));
    }

    #[test]
    fn picking_a_sphere_in_front_of_another() {
        let cam = SceneCamera::whole_box(3, 100.0);
        // The camera looks at the centre: a sphere there is hit through the middle pixel.
        let s = snapshot(3, vec![[50.0, 50.0, 50.0], [90.0, 10.0, 10.0]]);
        assert_eq!(cam.pick(&s, [100.0, 100.0], [200.0, 200.0]), Some(0));
        assert_eq!(cam.pick(&s, [2.0, 2.0], [200.0, 200.0]), None);
    }
}
