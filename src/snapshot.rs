//! A dimension-free picture of the system at one instant: what renderers, the explorer and the
//! cluster analysis consume. The engine advances every particle to `time` before taking one.

/// Particle data at one instant. Unused axes (d < 3) are 0. Positions lie in `[0, box_len)`.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Snapshot {
    pub time: f64,
    pub dim: usize,
    pub box_len: f64,
    pub positions: Vec<[f32; 3]>,
    pub velocities: Vec<[f32; 3]>,
    pub diameters: Vec<f32>,
    pub masses: Vec<f32>,
}

impl Snapshot {
    pub fn len(&self) -> usize {
        self.positions.len()
    }

    pub fn is_empty(&self) -> bool {
        self.positions.is_empty()
    }

    pub fn speed(&self, i: usize) -> f32 {
        let v = self.velocities[i];
        (v[0] * v[0] + v[1] * v[1] + v[2] * v[2]).sqrt()
    }
}
