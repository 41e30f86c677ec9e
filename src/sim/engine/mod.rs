//! The event-driven engine, generic over the dimension.
//!
//! Each particle carries its own clock (lazy updates: a particle is moved only when an event
//! involves it) and one pending event: the earliest of its predicted collision and its next cell
//! crossing. The queue holds exactly one entry per particle. A collision prediction remembers the
//! partner's collision counter; if the partner has collided since, the prediction is stale and is
//! recomputed when it comes due.

mod events;
mod layout;
mod observables;
mod predict;
mod prefetch;
mod scan;
mod storage;
#[cfg(test)]
mod tests;

use rand::SeedableRng;
use rand_pcg::Pcg64;

use crate::sim::cells::{Grid, NONE};
use crate::sim::collide::{CollapseGuard, CollisionRule};
use crate::sim::config::SimConfig;
use crate::sim::init::Placement;
use crate::sim::queue::EventQueue;
use crate::sim::sum::CompensatedSum;
use crate::sim::vector::{Vector, add_scaled};
use crate::sim::{cells, init};

use storage::PerParticle;

/// Position, velocity, own clock and collision count: everything a prediction reads of a
/// neighbour, together in one cache line (exactly filled in 3D), so that reading a neighbour
/// costs one memory access. The count is here, not in the particle's [`Prediction`], because
/// every reader of a partner's count reads its body too: the staleness check before a collision,
/// and a new prediction, whose scan has just timed the partner.
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
#[repr(C)]
struct Body<const D: usize> {
    #[serde(with = "super::serde_arrays::array")]
    pos: Vector<D>,
    #[serde(with = "super::serde_arrays::array")]
    vel: Vector<D>,
    time: f64,
    /// Collisions this particle has had; predictions with it made before then are stale.
    count: u64,
}

/// A particle's own event state, read at each of its events and at each of its partners'
/// (the staleness check): one half cache line. The crossing time is not kept: it is a function
/// of the body and the cell, and the queue holds the earlier of the two times.
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
struct Prediction {
    collision_time: f64,
    /// When the particle last collided (the collapse guard's clock).
    last_collision: f64,
    /// The partner's collision count when the prediction was made.
    partner_count: u64,
    partner: u32,
    /// Axis of the next crossing, times two, plus one if forward.
    crossing: u8,
}

/// A partner count no particle reaches: a prediction holding it fails the staleness check for
/// ever (re-sorting marks with it a prediction whose partner merged away).
const STALE: u64 = u64::MAX;

const NO_PREDICTION: Prediction = Prediction {
    collision_time: f64::INFINITY,
    last_collision: f64::NEG_INFINITY,
    partner_count: 0,
    partner: NONE,
    crossing: 0,
};

/// A particle as given to or read from the engine.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Particle<const D: usize> {
    pub pos: Vector<D>,
    pub vel: Vector<D>,
    pub diameter: f64,
    pub mass: f64,
}

#[derive(Debug, thiserror::Error, PartialEq)]
pub enum SimError {
    #[error(
        "the largest sphere (diameter {diameter:.4}) reached half the box side {box_len} at \
         t = {time:.6e}: the system has hit its finite-size limit"
    )]
    FiniteSize {
        diameter: f64,
        box_len: f64,
        time: f64,
    },
    #[error(
        "the dynamics stalled at t = {time:.17e}: {events} events without time advancing \
         (inelastic collapse; raise --tc or --elastic-below)"
    )]
    Stalled { time: f64, events: u64 },
    #[error("particle {index} has a non-finite or negative {what}")]
    BadParticle { index: usize, what: &'static str },
    #[error("particles {i} and {j} overlap in the initial state")]
    InitialOverlap { i: usize, j: usize },
    #[error(
        "{n} spheres do not fit the box without overlap at this packing fraction: random \
         insertion jams and no lattice of {n} sites has room; use more particles or a lower --phi"
    )]
    Crowded { n: usize },
    #[error("{n} particles are too many; at most {}", cells::MAX_PARTICLES)]
    TooMany { n: usize },
}

/// Event counts since the start.
#[derive(Clone, Copy, Debug, Default, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct Counters {
    pub collisions: u64,
    pub events: u64,
    pub cell_crossings: u64,
    pub stale_events: u64,
    pub grid_rebuilds: u64,
    /// Largest |distance / contact distance − 1| of a colliding pair at its collision: the
    /// overlap (or gap) that round-off allowed, a watchdog that costs nothing.
    pub worst_contact_error: f64,
}

/// The whole state of a run. It serialises completely (queue order and stale predictions
/// included), so that a run restored from a checkpoint continues exactly as it would have.
#[derive(serde::Serialize, serde::Deserialize)]
pub struct Simulation<const D: usize> {
    box_len: f64,
    rule: CollisionRule,
    time: f64,
    bodies: Vec<Body<D>>,
    mass: PerParticle,
    diameter: PerParticle,
    alive: Vec<bool>,
    predictions: Vec<Prediction>,
    grid: Grid<D>,
    queue: EventQueue,
    n_alive: usize,
    max_diameter: f64,
    /// Live particles when the grid was last sized: regrid when half of them are gone.
    n_at_regrid: usize,
    counters: Counters,
    virial: f64,
    energy_lost: CompensatedSum,
    stall_time: f64,
    stall_events: u64,
    next_reorder: u64,
}

impl<const D: usize> Simulation<D> {
    /// The initial state of `config`: random positions (melted from a lattice where random
    /// insertion cannot reach the density) and fresh velocities, all at t = 0.
    pub fn new(config: &SimConfig) -> Result<Self, SimError> {
        assert_eq!(
            config.dim, D,
            "configuration dimension must match the engine"
        );
        let mut rng = Pcg64::seed_from_u64(config.seed);
        let positions = match init::place::<D>(config.n, config.box_len, &mut rng) {
            Placement::Random(p) => p,
            Placement::Lattice(p) => Self::melt(p, config, &mut rng)?,
            Placement::Crowded => return Err(SimError::Crowded { n: config.n }),
        };
        let particles = Self::initial_particles(positions, config, &mut rng);
        Self::from_particles(config.box_len, config.rule(), particles)
    }

    /// Unit spheres at `positions` with fresh velocities (zero momentum, kT = 1).
    fn initial_particles(
        positions: Vec<Vector<D>>,
        config: &SimConfig,
        rng: &mut Pcg64,
    ) -> Vec<Particle<D>> {
        let m0 = config.particle_mass();
        let velocities = init::velocities::<D>(&vec![m0; positions.len()], config.velocities, rng);
        positions
            .into_iter()
            .zip(velocities)
            .map(|(pos, vel)| Particle {
                pos,
                vel,
                diameter: 1.0,
                mass: m0,
            })
            .collect()
    }

    /// Elastic dynamics from a lattice until about 20 collisions per particle have erased it.
    fn melt(
        lattice: Vec<Vector<D>>,
        config: &SimConfig,
        rng: &mut Pcg64,
    ) -> Result<Vec<Vector<D>>, SimError> {
        let particles = Self::initial_particles(lattice, config, rng);
        let elastic = CollisionRule::Restitution {
            e: 1.0,
            guard: CollapseGuard {
                tc: 0.0,
                elastic_below: 0.0,
            },
        };
        let mut sim = Self::from_particles(config.box_len, elastic, particles)?;
        let target = 20 * config.n as u64;
        while sim.counters.collisions < target {
            let t = sim.time + 1.0;
            sim.advance_to(t)?;
        }
        Ok(sim.particles().into_iter().map(|p| p.pos).collect())
    }

    /// A simulation of the given particles at t = 0. Positions are wrapped into the box.
    pub fn from_particles(
        box_len: f64,
        rule: CollisionRule,
        particles: Vec<Particle<D>>,
    ) -> Result<Self, SimError> {
        if particles.len() > cells::MAX_PARTICLES {
            return Err(SimError::TooMany { n: particles.len() });
        }
        for (index, p) in particles.iter().enumerate() {
            let finite = |v: &Vector<D>| v.iter().all(|x| x.is_finite());
            let what = if !finite(&p.pos) {
                Some("position")
            } else if !finite(&p.vel) {
                Some("velocity")
            } else if !(p.diameter > 0.0 && p.diameter.is_finite()) {
                Some("diameter")
            } else if !(p.mass > 0.0 && p.mass.is_finite()) {
                Some("mass")
            } else {
                None
            };
            if let Some(what) = what {
                return Err(SimError::BadParticle { index, what });
            }
        }
        let n = particles.len();
        let max_diameter = particles.iter().map(|p| p.diameter).fold(0.0, f64::max);
        let mass = PerParticle::new(particles.iter().map(|p| p.mass), rule);
        let diameter = PerParticle::new(particles.iter().map(|p| p.diameter), rule);
        // The input is consumed here, before the other arrays exist: at peak memory it and the
        // engine's arrays never coexist.
        let bodies = particles
            .into_iter()
            .map(|p| Body {
                pos: p.pos.map(|x| x.rem_euclid(box_len)),
                vel: p.vel,
                time: 0.0,
                count: 0,
            })
            .collect();
        let mut sim = Self {
            box_len,
            rule,
            time: 0.0,
            bodies,
            mass,
            diameter,
            alive: vec![true; n],
            predictions: vec![NO_PREDICTION; n],
            grid: Grid::new(box_len, box_len, 0),
            queue: EventQueue::default(),
            n_alive: n,
            max_diameter,
            n_at_regrid: n,
            counters: Counters::default(),
            virial: 0.0,
            energy_lost: CompensatedSum::default(),
            stall_time: f64::NAN,
            stall_events: 0,
            next_reorder: 0,
        };
        sim.check_size()?;
        sim.build_grid();
        while let Some((i, j)) = sim.find_any_overlap() {
            // In aggregation, overlapping spheres are collisions of the initial instant.
            if rule != CollisionRule::Merge {
                return Err(SimError::InitialOverlap { i, j });
            }
            sim.merge_cascade(i, j)?;
        }
        sim.predict_all();
        Ok(sim)
    }

    fn live(&self) -> impl Iterator<Item = usize> + '_ {
        (0..self.bodies.len()).filter(|&i| self.alive[i])
    }

    /// The position of body `i` at the current time, wrapped into the box.
    fn position_now(&self, i: usize) -> Vector<D> {
        self.unwrapped_position_now(i)
            .map(|x| x.rem_euclid(self.box_len))
    }

    /// The position of body `i` at the current time, not wrapped: outside the box by at most
    /// what it moved since its last update.
    #[inline(always)]
    fn unwrapped_position_now(&self, i: usize) -> Vector<D> {
        let b = &self.bodies[i];
        add_scaled(&b.pos, self.time - b.time, &b.vel)
    }

    #[inline(always)]
    fn advance_body(&mut self, i: usize) {
        let now = self.time;
        let b = &mut self.bodies[i];
        b.pos = add_scaled(&b.pos, now - b.time, &b.vel);
        b.time = now;
    }
}
