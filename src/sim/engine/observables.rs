//! What the state says: its time, counters, energy, momentum, particles and snapshots.

use crate::sim::collide::CollisionRule;
use crate::sim::vector::{Vector, norm2};
use crate::snapshot::Snapshot;

use super::storage::PerParticle;
use super::{Body, Counters, Particle, Prediction, STALE, Simulation};

impl<const D: usize> Simulation<D> {
    pub fn time(&self) -> f64 {
        self.time
    }

    /// Checks the internal invariants of a state read from outside (a checkpoint), so that a
    /// damaged one is refused instead of failing later.
    pub fn validate(&self) -> Result<(), String> {
        let n = self.bodies.len();
        if [self.alive.len(), self.predictions.len()] != [n; 2] {
            return Err("particle arrays differ in length".into());
        }
        if !self.mass.fits(n, self.rule) {
            return Err("the masses do not fit the particles or the collision rule".into());
        }
        if !self.diameter.fits(n, self.rule) {
            return Err("the diameters do not fit the particles or the collision rule".into());
        }
        if let PerParticle::Equal(diameter) = self.diameter
            && diameter != self.max_diameter
        {
            return Err(
                "the spheres are said to be equal but their size is not the largest".into(),
            );
        }
        // The engine trusts the numbers it wrote: a particle's place, speed and time finite,
        // its place at most a box outside the box (it is wrapped only at some events), its
        // size positive and within the largest, which the cells are sized for.
        let finite = |v: &Vector<D>| v.iter().all(|x| x.is_finite());
        let box_len = self.box_len;
        if self.live().any(|i| {
            let b = &self.bodies[i];
            !(finite(&b.pos)
                && finite(&b.vel)
                && b.pos
                    .iter()
                    .all(|&x| (-box_len..=2.0 * box_len).contains(&x))
                && (0.0..=self.time).contains(&b.time))
        }) {
            return Err("a particle's position, velocity or time is out of range".into());
        }
        if self.max_diameter.is_nan()
            || self.max_diameter > self.grid.side
            || self.live().any(|i| {
                let (m, d) = (self.mass.of(i), self.diameter.of(i));
                !(m > 0.0 && m.is_finite() && d > 0.0 && d <= self.max_diameter)
            })
        {
            return Err("a particle's mass or diameter is out of range".into());
        }
        if self.alive.iter().filter(|&&a| a).count() != self.n_alive {
            return Err("the live-particle count does not match".into());
        }
        if !(self.box_len > 0.0 && self.box_len.is_finite() && self.time >= 0.0) {
            return Err("box side or time out of range".into());
        }
        if self
            .predictions
            .iter()
            .any(|p| p.partner as usize >= n || p.crossing as usize >= 2 * D)
        {
            return Err("a prediction names a particle that does not exist".into());
        }
        // The step tells a collision from a crossing by comparing times, which a time that is
        // not a number would turn into a collision with whoever the partner is.
        if self.live().any(|i| {
            let p = &self.predictions[i];
            p.collision_time.is_nan() || p.last_collision.is_nan()
        }) {
            return Err("a prediction's time is not a number".into());
        }
        // A particle's own index as its partner means no collision, or (with a count no
        // particle reaches, as re-sorting marks a prediction whose partner merged away) a stale
        // one; a current one would merge or bounce the particle with itself.
        if self.live().any(|i| {
            let p = &self.predictions[i];
            p.partner as usize == i
                && p.collision_time < f64::INFINITY
                && p.partner_count == self.bodies[i].count
        }) {
            return Err("a prediction has a particle collide with itself".into());
        }
        // A prediction records the partner's collision count when it was made, and counts only
        // grow: one ahead of its partner's (other than the stale mark) would come true when the
        // partner merges away.
        if self.live().any(|i| {
            let p = &self.predictions[i];
            p.collision_time < f64::INFINITY
                && p.partner_count != STALE
                && p.partner_count > self.bodies[p.partner as usize].count
        }) {
            return Err("a prediction counts more collisions of its partner than it has".into());
        }
        // The step takes a prediction for valid without asking whether the partner is alive.
        if self.live().any(|i| {
            let p = &self.predictions[i];
            let j = p.partner as usize;
            !self.alive[j]
                && p.collision_time < f64::INFINITY
                && self.bodies[j].count == p.partner_count
        }) {
            return Err("a prediction names a merged-away partner as if it were alive".into());
        }
        if !self.grid.is_consistent(n, &self.alive) {
            return Err("the cell lists are inconsistent".into());
        }
        if !self.queue.is_consistent(n) {
            return Err("the event queue is inconsistent".into());
        }
        // The step tells an event's kind by its time, so the times must be the predictions'.
        if !self.queue_matches_predictions() {
            return Err("the event queue does not match the predictions".into());
        }
        Ok(())
    }

    pub fn box_len(&self) -> f64 {
        self.box_len
    }

    pub fn rule(&self) -> CollisionRule {
        self.rule
    }

    pub fn counters(&self) -> Counters {
        self.counters
    }

    pub fn n_alive(&self) -> usize {
        self.n_alive
    }

    /// Σ over collisions of r_ij · Δp_i, the collisional part of the virial.
    pub fn virial(&self) -> f64 {
        self.virial
    }

    /// Kinetic energy removed by collisions so far (exactly bookkept per collision).
    pub fn energy_lost(&self) -> f64 {
        self.energy_lost.value()
    }

    pub fn max_diameter(&self) -> f64 {
        self.max_diameter
    }

    pub fn kinetic_energy(&self) -> f64 {
        self.live()
            .map(|i| 0.5 * self.mass.of(i) * norm2(&self.bodies[i].vel))
            .sum()
    }

    /// Σ m v² over particles, and Σ v²: the sums behind temperature and v_rms.
    pub fn velocity_moments(&self) -> (f64, f64) {
        self.live().fold((0.0, 0.0), |(mv2, v2), i| {
            let s = norm2(&self.bodies[i].vel);
            (mv2 + self.mass.of(i) * s, v2 + s)
        })
    }

    pub fn momentum(&self) -> Vector<D> {
        std::array::from_fn(|k| {
            self.live()
                .map(|i| self.mass.of(i) * self.bodies[i].vel[k])
                .sum()
        })
    }

    pub fn total_mass(&self) -> f64 {
        self.live().map(|i| self.mass.of(i)).sum()
    }

    /// Σ σ^d over particles: proportional to the volume they fill.
    pub fn total_diameter_power(&self) -> f64 {
        self.live()
            .map(|i| self.diameter.of(i).powi(D as i32))
            .sum()
    }

    /// Every live particle at the current time.
    pub fn particles(&self) -> Vec<Particle<D>> {
        self.live()
            .map(|i| Particle {
                pos: self.position_now(i),
                vel: self.bodies[i].vel,
                diameter: self.diameter.of(i),
                mass: self.mass.of(i),
            })
            .collect()
    }

    pub fn snapshot(&self) -> Snapshot {
        let mut snapshot = Snapshot::default();
        self.snapshot_into(&mut snapshot, true);
        snapshot
    }

    /// [`Self::snapshot`] into the buffers of `out`, which keep their room from one call to
    /// the next; without `velocities` (the cluster search needs none) those are left empty.
    pub fn snapshot_into(&self, out: &mut Snapshot, velocities: bool) {
        let pad = |v: Vector<D>| -> [f32; 3] {
            std::array::from_fn(|k| if k < D { v[k] as f32 } else { 0.0 })
        };
        out.time = self.time;
        out.dim = D;
        out.box_len = self.box_len;
        // Exactly the room needed: a run's observer keeps two copies, counted in its memory.
        let n = self.n_alive();
        for values in [&mut out.diameters, &mut out.masses] {
            values.clear();
            values.reserve_exact(n);
        }
        out.positions.clear();
        out.positions.reserve_exact(n);
        out.positions
            .extend(self.live().map(|i| pad(self.position_now(i))));
        out.velocities.clear();
        if velocities {
            out.velocities.reserve_exact(n);
            out.velocities
                .extend(self.live().map(|i| pad(self.bodies[i].vel)));
        }
        out.diameters
            .extend(self.live().map(|i| self.diameter.of(i) as f32));
        out.masses
            .extend(self.live().map(|i| self.mass.of(i) as f32));
    }

    /// The largest relative overlap 1 − r/σ_ij among all pairs (0 if none): a check for tests and
    /// watchdogs, O(N) through the cells.
    pub fn max_overlap(&self) -> f64 {
        let mut worst: f64 = 0.0;
        for i in self.live() {
            self.for_each_neighbour(i, |k| {
                if k > i {
                    let dr = self.separation_now(i, k);
                    let contact = self.contact(i, k);
                    worst = worst.max(1.0 - norm2(&dr).sqrt() / contact);
                }
            });
        }
        worst
    }

    /// Memory held by the engine, in bytes.
    pub fn bytes(&self) -> usize {
        self.bodies.capacity() * std::mem::size_of::<Body<D>>()
            + self.mass.bytes()
            + self.diameter.bytes()
            + self.alive.capacity()
            + self.predictions.capacity() * std::mem::size_of::<Prediction>()
            + self.grid.bytes()
            + self.queue.bytes()
    }
}
