//! The event-driven engine, generic over the dimension.
//!
//! Each particle carries its own clock (lazy updates: a particle is moved only when an event
//! involves it) and one pending event: the earliest of its predicted collision and its next cell
//! crossing. The queue holds exactly one entry per particle. A collision prediction remembers the
//! partner's collision counter; if the partner has collided since, the prediction is stale and is
//! recomputed when it comes due.

use rand::SeedableRng;
use rand_pcg::Pcg64;

use std::hint::select_unpredictable;

use super::cells::{self, Grid, NONE};
use super::collide::{
    CollapseGuard, CollisionRule, bounce, contact_time_before, may_touch_before, merge,
};
use super::config::SimConfig;
use super::init::{self, Placement};
use super::queue::EventQueue;
use super::vector::{
    Vector, add_scaled, dot, minimum_image, minimum_image_unpredictable, norm2, sub,
};
use super::{prefetch, prefetch_address};
use crate::snapshot::Snapshot;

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

/// A scan for particle `i`'s next collision in progress: the candidates collected and not yet
/// timed, and the earliest collision among those timed ([`Simulation::scan_cells`]).
struct Scan {
    i: usize,
    best: f64,
    partner: u32,
    candidates: [u32; Scan::ROOM],
    count: usize,
}

impl Scan {
    /// Candidates timed at once at most, more in chunks of this many (a 3D neighbourhood holds
    /// 16 on average at φ = 0.3). With [`Self::ROOM`]'s three more the array is 252 bytes,
    /// which a scan's start zeroes inline; a larger array is zeroed by a call to `memset`, a
    /// cost every scan would pay.
    const CHUNK: usize = 60;
    /// A chunk and three more: room for [`Simulation::time_chunk_avx`] to fill up its last group.
    const ROOM: usize = Self::CHUNK + 3;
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

/// Below this many particles the engine asks for no cache lines ahead but a scan's candidates'
/// bodies. At 3D N = 4000 (570 kB of arrays, about the second-level cache) everything is in
/// cache and the other prefetches, dozens per event, are only work (about 5% of the
/// instructions and slower overall), while the candidates' bodies still pay: they arrive from
/// the second level in time for the filter. At N = 32,000 (4.5 MB, in the last level) all of
/// them pay. The threshold lies between these two measured sizes.
const PREFETCH_MIN_PARTICLES: usize = 8192;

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

/// Stall watchdog: this many consecutive events at one instant means the dynamics no longer
/// advances (an inelastic collapse the guard did not catch).
const STALL_EVENTS: u64 = 10_000_000;

/// Target mean occupancy of a cell sized by density (see `regrid`). In aggregation the cells must
/// leave room for the spheres to grow (a sphere larger than its cell forces a regrid, an O(N)
/// rebuild with every prediction redone): at this size the regrids stay rare.
const DENSITY_CELL_OCCUPANCY: f64 = 1.0;

/// Mean occupancy below which an elastic gas in 2D or 3D gets cells wider than a diameter (see
/// `build_grid`): 3D φ < 0.157, 2D φ < 0.236. Wider cells mean fewer crossings: at 3D φ = 0.1
/// (cells of 1.17σ) 3.54 events per collision instead of 3.87 on cells of side σ, at 3D
/// φ = 0.05 (1.47σ) and 2D φ = 0.1 (1.54σ) about a quarter fewer events, and faster runs. Any
/// occupancy from about 0.16 to 0.55 does about as well; 0.3 lies in the middle.
const ELASTIC_CELL_OCCUPANCY: f64 = 0.3;

/// The lowest mean occupancy of a cell, whatever the rule: at most 16 cells per particle, so
/// that the grid's memory is a bounded multiple of N in a box however dilute. It binds only
/// below φ = 0.033 in 3D and 0.049 in 2D (the narrowest cells of an inelastic gas).
const MIN_CELL_OCCUPANCY: f64 = 1.0 / 16.0;

/// Two spheres closer than their contact distance by more than this fraction overlap (after a
/// merge); below it the difference is round-off.
const OVERLAP_TOLERANCE: f64 = 1e-12;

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
    energy_lost: f64,
    stall_time: f64,
    stall_events: u64,
    next_reorder: u64,
}

impl<const D: usize> Simulation<D> {
    /// Events per particle between two re-sortings of the particles by cell. A re-sort is an
    /// O(N) rebuild of every array and the queue; it pays sooner where events cost more, and a
    /// 3D event scans 27 cells where a 2D one scans 9. In 3D every 5 events per particle is
    /// faster than every 10 (most at N = 10⁶, a few percent at 10⁵), while 3 and 20 are no
    /// better than 10; in 2D every 5 is slower than every 10, so 1D and 2D keep 10.
    const REORDER_EVENTS_PER_PARTICLE: u64 = if D == 3 { 5 } else { 10 };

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
            energy_lost: 0.0,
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
        self.energy_lost
    }

    pub fn max_diameter(&self) -> f64 {
        self.max_diameter
    }

    fn live(&self) -> impl Iterator<Item = usize> + '_ {
        (0..self.bodies.len()).filter(|&i| self.alive[i])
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

    /// Runs every event up to and including time `t`, then sets the clock to `t`.
    pub fn advance_to(&mut self, t: f64) -> Result<(), SimError> {
        self.advance_until(t, u64::MAX).map(|_| ())
    }

    /// Like [`Self::advance_to`] but stops after `max_events` events; returns whether the clock
    /// reached `t`. Advancing in such slices runs exactly the same events as in one go.
    pub fn advance_until(&mut self, t: f64, max_events: u64) -> Result<bool, SimError> {
        for _ in 0..max_events {
            self.maintain();
            let (next, i) = self.queue.peek();
            if next > t || next == f64::INFINITY {
                self.time = self.time.max(t);
                return Ok(true);
            }
            self.step(next, i)?;
        }
        Ok(false)
    }

    /// Runs events until `count` more collisions have happened, or none can: nothing is left
    /// to happen, or a lone sphere is left, whose crossings would go on for ever (aggregation
    /// can end so: its finite-size limit, a sphere half the box across, stops a run only while
    /// others are left).
    pub fn advance_collisions(&mut self, count: u64) -> Result<(), SimError> {
        let target = self.counters.collisions + count;
        while self.counters.collisions < target && self.n_alive > 1 {
            self.maintain();
            let (next, i) = self.queue.peek();
            if next == f64::INFINITY {
                break;
            }
            self.step(next, i)?;
        }
        Ok(())
    }

    /// Work between events that keeps the engine fast: re-sorting the particles by cell.
    #[inline(always)]
    fn maintain(&mut self) {
        if self.counters.events >= self.next_reorder {
            self.reorder();
        }
    }

    /// Renumbers the live particles in cell order, so that the neighbours a prediction reads lie
    /// close together in memory; particles drift out of that order as they move. Predictions
    /// stay valid: partners are renumbered with them.
    fn reorder(&mut self) {
        // The rebuilt queue recomputes the crossing times: they must come out as filed.
        debug_assert!(
            self.queue_matches_predictions(),
            "a particle's event time differs from the one it was filed with"
        );
        // Each particle's new index: cell order for the live, then the merged ones, which the
        // arrays lose at the end.
        let mut new_index = vec![NONE; self.bodies.len()];
        let mut next_index = 0;
        for cell in 0..self.grid.cells() {
            for k in self.grid.members(cell) {
                new_index[k] = next_index;
                next_index += 1;
            }
        }
        let live = next_index as usize;
        for slot in new_index.iter_mut().filter(|slot| **slot == NONE) {
            *slot = next_index;
            next_index += 1;
        }
        for (i, p) in self.predictions.iter_mut().enumerate() {
            if self.alive[p.partner as usize] {
                p.partner = new_index[p.partner as usize];
            } else {
                // A partner merged away: the prediction is stale; make it fail the check.
                p.partner = new_index[i];
                p.partner_count = u64::MAX;
            }
        }
        // In place, so that memory never holds a second copy of an array.
        permute(&mut new_index, |i, j| {
            self.bodies.swap(i, j);
            self.mass.swap(i, j);
            self.diameter.swap(i, j);
            self.predictions.swap(i, j);
            self.grid.places.swap(i, j);
        });
        self.keep_first(live);
        self.grid.relink(live);
        self.rebuild_queue();
        self.next_reorder = self.counters.events + Self::REORDER_EVENTS_PER_PARTICLE * live as u64;
    }

    fn step(&mut self, t: f64, i: usize) -> Result<(), SimError> {
        if t == self.stall_time {
            self.stall_events += 1;
            if self.stall_events > STALL_EVENTS {
                return Err(SimError::Stalled {
                    time: t,
                    events: self.stall_events,
                });
            }
        } else {
            self.stall_time = t;
            self.stall_events = 0;
        }
        self.time = t;
        self.counters.events += 1;
        self.prefetch_likeliest_next();
        self.look_ahead();
        let p = self.predictions[i];
        // The event is a collision at its predicted time, else a crossing (a crossing due at
        // the very instant of the collision is timed again after it).
        let done = if t < p.collision_time {
            self.cross(i);
            Ok(())
        } else {
            let j = p.partner as usize;
            // The partner's cell record and queue entry, which a collision reads next, are asked
            // for before the staleness check, so that their misses overlap the check's read of
            // its body (asked for here too, only a few instructions before that read).
            if self.prefetches() {
                self.prefetch_body(j);
                prefetch(&self.grid.places, j);
                self.queue.prefetch_entry(j);
            }
            // A merged-away partner fails the check too: its merge counted as a collision, and
            // no prediction made since can name it (it left the cells). Asking whether it is
            // alive would read a line that nothing has asked for, a miss at almost every event.
            if self.bodies[j].count == p.partner_count {
                debug_assert!(self.alive[j], "particle {i}'s partner {j} merged away");
                self.collide(i, j)
            } else {
                self.counters.stale_events += 1;
                self.predict(i);
                Ok(())
            }
        };
        // Twice per event: the walk must outpace the calendar's turn, about one listed event
        // per event, or it never gets ahead.
        self.look_ahead();
        self.prefetch_for_next_event();
        done
    }

    /// Walks the calendar's coming lists one entry further ([`EventQueue::look_ahead`]) and
    /// asks for what the event of the particle it reached reads first, a few dozen events
    /// before it is due: the runners-up asked for at the event before
    /// ([`Self::prefetch_likeliest_next`]) were not always right, nor in time.
    #[inline(always)]
    fn look_ahead(&mut self) {
        if let Some(k) = self.queue.look_ahead() {
            self.prefetch_particle(k);
        }
    }

    /// Asks for what an event of particle `k` reads first of its own: its body, prediction,
    /// place in the cell lists (its queue entry is the queue's to ask for).
    #[inline(always)]
    fn prefetch_particle(&self, k: usize) {
        self.prefetch_body(k);
        prefetch(&self.predictions, k);
        prefetch(&self.grid.places, k);
    }

    /// Whether asking for cache lines ahead pays (see [`PREFETCH_MIN_PARTICLES`]).
    #[inline(always)]
    fn prefetches(&self) -> bool {
        self.bodies.len() >= PREFETCH_MIN_PARTICLES
    }

    /// Asks now for what the next event will read first, so that its misses overlap this
    /// event's work: for the likeliest particles, which are right for 89% of the events at 3D
    /// φ = 0.1, where the one likeliest was right for 75% (the heap then often holds only this
    /// event, and the next bucket's list is in no order).
    #[inline(always)]
    fn prefetch_likeliest_next(&self) {
        if !self.prefetches() {
            return;
        }
        for n in self.queue.runners_up().into_iter().flatten() {
            self.prefetch_particle(n);
            self.queue.prefetch_entry(n);
        }
    }

    /// Asks for the cell heads that the next event reads first, the start of its chain of
    /// misses (heads, then the members' bodies), and for a collision the partner's body, which
    /// its staleness check reads first, and prediction (the collapse guard's clock, and the
    /// partner is predicted afresh). The runners-up asked for at this
    /// event's start most often include that event, so its prediction and cell are in cache by
    /// now.
    #[inline(always)]
    fn prefetch_for_next_event(&self) {
        let (t, n) = self.queue.peek();
        if t == f64::INFINITY || self.grid.is_single_cell() || !self.prefetches() {
            return;
        }
        let coord = self.grid.coord(n);
        if t < self.predictions[n].collision_time {
            let (axis, forward, destination) = self.crossing_destination(n);
            self.grid.prefetch_head(coord);
            self.grid.prefetch_head(&destination);
            self.grid
                .prefetch_heads(&self.grid.new_layer(&destination, axis, forward));
        } else {
            let partner = self.predictions[n].partner as usize;
            prefetch(&self.predictions, partner);
            self.prefetch_body(partner);
            self.grid.prefetch_heads(&self.grid.neighbourhood(coord));
        }
    }

    /// The axis and direction of `i`'s next crossing, and the cell it enters.
    #[inline(always)]
    fn crossing_destination(&self, i: usize) -> (usize, bool, [u32; D]) {
        let code = self.predictions[i].crossing;
        let (axis, forward) = ((code / 2) as usize, code % 2 == 1);
        let coord = *self.grid.coord(i);
        // Each element chosen, not the one at `axis` overwritten: a store at a run-time index
        // into the copy, read back whole, cannot be forwarded from the store buffer, and the
        // read stalls until the store reaches the cache.
        let destination = std::array::from_fn(|k| {
            select_unpredictable(k == axis, self.grid.step(coord[k], forward), coord[k])
        });
        (axis, forward, destination)
    }

    /// Asks for the cache lines of body `k`. A body whose size divides a line lies within one
    /// (the binary's allocator aligns large arrays to lines); others may reach into the next.
    #[inline(always)]
    fn prefetch_body(&self, k: usize) {
        let size = std::mem::size_of::<Body<D>>();
        let body = self.bodies.as_ptr().wrapping_add(k).cast::<u8>();
        prefetch_address(body);
        if 64 % size != 0 {
            prefetch_address(body.wrapping_add(size - 1));
        }
    }

    #[inline(always)]
    fn advance_body(&mut self, i: usize) {
        let now = self.time;
        let b = &mut self.bodies[i];
        b.pos = add_scaled(&b.pos, now - b.time, &b.vel);
        b.time = now;
    }

    /// The distance between the centres of `i` and `k` at contact.
    #[inline(always)]
    fn contact(&self, i: usize, k: usize) -> f64 {
        0.5 * (self.diameter.of(i) + self.diameter.of(k))
    }

    /// r_k − r_i at the current time, nearest image.
    #[inline(always)]
    fn separation_now(&self, i: usize, k: usize) -> Vector<D> {
        let between = sub(
            &self.unwrapped_position_now(k),
            &self.unwrapped_position_now(i),
        );
        minimum_image(between, self.box_len)
    }

    #[inline(always)]
    fn pair_time(&self, i: usize, k: usize, best: f64) -> f64 {
        let dr = self.separation_now(i, k);
        let dv = sub(&self.bodies[k].vel, &self.bodies[i].vel);
        self.time + contact_time_before(&dr, &dv, self.contact(i, k), best - self.time)
    }

    /// [`Self::pair_time`] in a one-cell box, where the nearest image of a pair can change
    /// between two of its predictions. Each particle is predicted afresh whenever it has moved a
    /// quarter box along an axis (see [`Self::crossing`]), so over the life of a prediction a
    /// separation moves by less than half a box per axis: the contact is with the nearest image
    /// at the time of the prediction or with one of its neighbours, 3^D images in all.
    #[inline(never)]
    fn pair_time_any_image(&self, i: usize, k: usize, best: f64) -> f64 {
        let nearest = self.separation_now(i, k);
        let dv = sub(&self.bodies[k].vel, &self.bodies[i].vel);
        let contact = self.contact(i, k);
        let earliest = (0..3usize.pow(D as u32))
            .map(|image| {
                let mut dr = nearest;
                let mut digits = image;
                for x in &mut dr {
                    *x += ((digits % 3) as f64 - 1.0) * self.box_len;
                    digits /= 3;
                }
                contact_time_before(&dr, &dv, contact, best - self.time)
            })
            .fold(f64::INFINITY, f64::min);
        self.time + earliest
    }

    #[inline(always)]
    fn for_each_in_cells(&self, cells: &[u32], mut f: impl FnMut(usize)) {
        for &c in cells {
            self.grid.members(c as usize).for_each(&mut f);
        }
    }

    fn for_each_neighbour(&self, i: usize, mut f: impl FnMut(usize)) {
        let (cells, len) = self.grid.neighbourhood(self.grid.coord(i));
        self.for_each_in_cells(&cells[..len], |k| {
            if k != i {
                f(k)
            }
        });
    }

    /// The earliest collision of `i` with anyone in `cells`, if earlier than its current one.
    /// Returns whether it found one: the prediction must then remember the partner's collision
    /// count, which the caller reads ([`Self::remember_partner_count`]) once the prediction is
    /// filed.
    ///
    /// The neighbours' bodies are mostly cache misses, so the scan first collects the candidates
    /// and asks for all their cache lines at once ([`Self::walk`]), then computes
    /// ([`Self::time_candidates`]): the misses overlap instead of queueing one behind the
    /// other.
    #[must_use]
    fn scan_cells(&mut self, i: usize, cells: &[u32]) -> bool {
        let mut scan = self.begin_scan(i);
        self.walk(&mut scan, cells);
        self.finish_scan(&mut scan)
    }

    /// A scan for an earlier collision of `i` than its prediction's.
    #[inline(always)]
    fn begin_scan(&self, i: usize) -> Scan {
        let p = &self.predictions[i];
        Scan {
            i,
            best: p.collision_time,
            partner: p.partner,
            candidates: [0; Scan::ROOM],
            count: 0,
        }
    }

    /// Collects the members of `cells` as the scan's candidates and asks for their bodies,
    /// timing the candidates whenever the chunk would overflow.
    ///
    /// The cell lists are walked all at once, one member of each per round, with the lists that
    /// ended dropped without a branch: how many members a cell holds is random, and a walk list
    /// by list mispredicts the end of nearly every one. Each cursor knows how many members are
    /// left, so the last member's link, a cache miss, is never read. A cursor is a head word
    /// as it is stored: starting a walk over 9 or 27 cells, four in five of them empty at
    /// φ = 0.1, costs a load and a store per cell.
    #[inline(always)]
    fn walk(&self, scan: &mut Scan, cells: &[u32]) {
        let i = scan.i;
        // The filter reads the candidates' own diameters where the spheres differ.
        let diameters = self.diameter.each();
        let mut cursors = [cells::Cursor::ENDED; 27];
        let mut live = 0;
        for &c in cells {
            cursors[live] = self.grid.cursor(c as usize);
            live += cursors[live].is_live() as usize;
        }
        while live > 0 {
            if scan.count + live > Scan::CHUNK {
                self.time_candidates(scan);
            }
            let mut still = 0;
            for a in 0..live {
                let cursor = cursors[a];
                let k = cursor.member();
                self.prefetch_body(k as usize);
                if let Some(diameters) = diameters {
                    prefetch(diameters, k as usize);
                }
                scan.candidates[scan.count] = k;
                scan.count += (k as usize != i) as usize;
                // Where none follow, a read of i's own link, in cache, stands in for k's.
                let more = cursor.has_next();
                let link = self
                    .grid
                    .next(select_unpredictable(more, k, i as u32) as usize);
                let next = cursor.advance(link);
                cursors[still] = next;
                still += next.is_live() as usize;
            }
            live = still;
        }
    }

    /// Times the scan's candidates and empties its chunk, without a branch on whether a pair
    /// approaches and can touch: that is a coin toss that a branch would mispredict half the
    /// time ([`Self::time_chunk`]).
    fn time_candidates(&self, scan: &mut Scan) {
        let i = scan.i;
        let len = scan.count;
        scan.count = 0;
        // The filter looks at the nearest image only: a single cell times every candidate over
        // every image instead.
        if self.grid.is_single_cell() {
            for &k in &scan.candidates[..len] {
                let t = self.pair_time_any_image(i, k as usize, scan.best);
                if t < scan.best {
                    scan.best = t;
                    scan.partner = k;
                }
            }
            return;
        }
        match (
            self.grid.wraps_around(self.grid.coord(i)),
            self.diameter.each().is_none(),
        ) {
            (true, true) => self.time_chunk::<true, true>(scan, len),
            (true, false) => self.time_chunk::<true, false>(scan, len),
            (false, true) => self.time_chunk::<false, true>(scan, len),
            (false, false) => self.time_chunk::<false, false>(scan, len),
        }
    }

    /// Times the first `len` of the scan's candidates: in 3D four at a time in AVX's four-lane
    /// vectors where the CPU has them ([`Self::time_chunk_avx`]). A 3D scan holds 16
    /// candidates at φ = 0.3; a 1D or 2D scan only 3 or 4, so that filling up the last group of
    /// four costs what the lanes save (the four-lane filter saves about a fifth of the
    /// instructions in 3D and none in 1D or 2D).
    #[inline(always)]
    fn time_chunk<const WRAPS: bool, const EQUAL_DIAMETERS: bool>(
        &self,
        scan: &mut Scan,
        len: usize,
    ) {
        #[cfg(target_arch = "x86_64")]
        if D == 3 && std::arch::is_x86_feature_detected!("avx") {
            // SAFETY: the CPU has AVX.
            return unsafe { self.time_chunk_avx::<WRAPS, EQUAL_DIAMETERS>(scan, len) };
        }
        self.time_chunk_scalar::<WRAPS, EQUAL_DIAMETERS>(scan, len)
    }

    /// [`Self::time_chunk`] one candidate at a time, in two passes: the branch-free filter over
    /// all of them, then exact times for the few it lets through.
    #[inline(always)]
    fn time_chunk_scalar<const WRAPS: bool, const EQUAL_DIAMETERS: bool>(
        &self,
        scan: &mut Scan,
        len: usize,
    ) {
        let i = scan.i;
        let horizon = scan.best - self.time;
        let n_close =
            self.filter::<WRAPS, EQUAL_DIAMETERS>(i, horizon, &mut scan.candidates[..len]);
        for &k in &scan.candidates[..n_close] {
            let t = self.pair_time(i, k as usize, scan.best);
            if t < scan.best {
                scan.best = t;
                scan.partner = k;
            }
        }
    }

    /// Times the candidates left and sets the prediction: whether it changed, as
    /// [`Self::scan_cells`].
    #[inline(always)]
    fn finish_scan(&mut self, scan: &mut Scan) -> bool {
        if scan.count > 0 {
            self.time_candidates(scan);
        }
        let p = &mut self.predictions[scan.i];
        // Most crossings find nobody new: the old partner's count, in a body the scan of a new
        // layer may not have read, stays unread.
        let found = scan.partner != p.partner || scan.best != p.collision_time;
        p.collision_time = scan.best;
        p.partner = scan.partner;
        found
    }

    /// [`Self::scan_cells`]'s filter: packs the candidates that may touch `i` within `horizon`
    /// to the front of `candidates`, in place (the write never passes the read, and a second
    /// array would be zeroed at every scan), and returns how many. Only where `i`'s
    /// neighbourhood reaches across the box's edge (`WRAPS`, see [`Grid::wraps_around`]) can
    /// a separation need its nearest image (found without branches: which of them wrap is a
    /// coin toss); elsewhere the shift would be zero, and the filter is spared it.
    #[inline(always)]
    fn filter<const WRAPS: bool, const EQUAL_DIAMETERS: bool>(
        &self,
        i: usize,
        horizon: f64,
        candidates: &mut [u32],
    ) -> usize {
        let vi = self.bodies[i].vel;
        let ri = self.unwrapped_position_now(i);
        let mut n_close = 0;
        for read in 0..candidates.len() {
            let k = candidates[read];
            let dr = if WRAPS {
                minimum_image_unpredictable(
                    sub(&self.unwrapped_position_now(k as usize), &ri),
                    self.box_len,
                )
            } else {
                sub(&self.unwrapped_position_now(k as usize), &ri)
            };
            let dv = sub(&self.bodies[k as usize].vel, &vi);
            let contact = if EQUAL_DIAMETERS {
                self.diameter.of(i)
            } else {
                self.contact(i, k as usize)
            };
            candidates[n_close] = k;
            n_close += may_touch_before(&dr, &dv, contact, horizon) as usize;
        }
        n_close
    }

    /// [`Self::time_chunk_scalar`] four candidates at a time, filter and exact time in one pass
    /// without branches: each lane's filter and root are the scalar arithmetic in the same order,
    /// so a pair gets the same time bit for bit; the earliest of a group, the first lane of equal
    /// ones, replaces the scan's best if earlier, as one at a time would. (The scalar timing
    /// also refuses a pair that cannot touch before the best found so far; here the horizon is
    /// the chunk's start's: the two choose differently only where a root lies within rounding of
    /// that best.) A candidate's body is read as pairs of its fields, two 16-byte loads and two
    /// shuffles per pair of fields of four bodies: no gathers (AVX-512 gathers are slower here
    /// than scalar code). The indices are read one by one, as the walk stored them (a
    /// wide read of narrow stores just made would wait for them to reach the cache); the last
    /// group is filled up with `i`, which never passes (its separation and relative velocity
    /// are zero, so it does not approach).
    #[cfg(target_arch = "x86_64")]
    #[target_feature(enable = "avx")]
    fn time_chunk_avx<const WRAPS: bool, const EQUAL_DIAMETERS: bool>(
        &self,
        scan: &mut Scan,
        len: usize,
    ) {
        use std::arch::x86_64::*;
        const LANES: usize = 4;
        const _: () = assert!(Scan::ROOM == Scan::CHUNK + LANES - 1);
        assert!(len <= Scan::CHUNK);
        let i = scan.i;
        let candidates = &mut scan.candidates;
        candidates[len..len + LANES - 1].fill(i as u32);
        let bi = &self.bodies[i];
        let ri = self.unwrapped_position_now(i);
        let now = _mm256_set1_pd(self.time);
        let half = 0.5 * self.box_len;
        let (above, below, box_len) = (
            _mm256_set1_pd(half),
            _mm256_set1_pd(-half),
            _mm256_set1_pd(self.box_len),
        );
        let (horizon, minus_two, zero, never) = (
            _mm256_set1_pd(scan.best - self.time),
            _mm256_set1_pd(-2.0),
            _mm256_setzero_pd(),
            _mm256_set1_pd(f64::INFINITY),
        );
        let own_diameter = _mm256_set1_pd(self.diameter.of(i));
        let base = self.bodies.as_ptr().cast::<f64>();
        let words = std::mem::size_of::<Body<D>>() / 8;
        let (mut best, mut partner) = (scan.best, scan.partner);
        for group in (0..len).step_by(LANES) {
            let k: [u32; LANES] = std::array::from_fn(|l| candidates[group + l]);
            debug_assert!(k.iter().all(|&k| (k as usize) < self.bodies.len()));
            // Field f of the four bodies, f = 0..2D+2 (position, velocity, clock, and the
            // collision count's bits, read with the clock and not used).
            let mut field = [zero; 8];
            for pair in 0..=D {
                // SAFETY: every k is a particle's index, so each 16-byte read lies within its
                // body: pair p holds words 2p and 2p + 1 < 2D + 2.
                let (a, b) = unsafe {
                    let at = |k: u32| _mm_loadu_pd(base.add(k as usize * words + 2 * pair));
                    (
                        _mm256_insertf128_pd::<1>(_mm256_castpd128_pd256(at(k[0])), at(k[2])),
                        _mm256_insertf128_pd::<1>(_mm256_castpd128_pd256(at(k[1])), at(k[3])),
                    )
                };
                field[2 * pair] = _mm256_unpacklo_pd(a, b);
                field[2 * pair + 1] = _mm256_unpackhi_pd(a, b);
            }
            let s = _mm256_sub_pd(now, field[2 * D]);
            let (mut a, mut b, mut c) = (zero, zero, zero);
            for axis in 0..D {
                let position = _mm256_add_pd(field[axis], _mm256_mul_pd(s, field[D + axis]));
                let mut dr = _mm256_sub_pd(position, _mm256_set1_pd(ri[axis]));
                if WRAPS {
                    let shift = _mm256_sub_pd(
                        _mm256_and_pd(_mm256_cmp_pd::<_CMP_GT_OQ>(dr, above), box_len),
                        _mm256_and_pd(_mm256_cmp_pd::<_CMP_LT_OQ>(dr, below), box_len),
                    );
                    dr = _mm256_sub_pd(dr, shift);
                }
                let dv = _mm256_sub_pd(field[D + axis], _mm256_set1_pd(bi.vel[axis]));
                a = _mm256_add_pd(a, _mm256_mul_pd(dv, dv));
                b = _mm256_add_pd(b, _mm256_mul_pd(dr, dv));
                c = _mm256_add_pd(c, _mm256_mul_pd(dr, dr));
            }
            let contact = if EQUAL_DIAMETERS {
                own_diameter
            } else {
                let of = |l: usize| self.diameter.of(k[l] as usize);
                let diameters = _mm256_setr_pd(of(0), of(1), of(2), of(3));
                _mm256_mul_pd(_mm256_set1_pd(0.5), _mm256_add_pd(own_diameter, diameters))
            };
            let c = _mm256_sub_pd(c, _mm256_mul_pd(contact, contact));
            let approaching = _mm256_cmp_pd::<_CMP_LT_OQ>(b, zero);
            let soon =
                _mm256_cmp_pd::<_CMP_LT_OQ>(c, _mm256_mul_pd(_mm256_mul_pd(minus_two, b), horizon));
            let discriminant = _mm256_sub_pd(_mm256_mul_pd(b, b), _mm256_mul_pd(a, c));
            let meets = _mm256_cmp_pd::<_CMP_GT_OQ>(discriminant, zero);
            let close = _mm256_and_pd(_mm256_and_pd(approaching, soon), meets);
            let root = _mm256_div_pd(c, _mm256_sub_pd(_mm256_sqrt_pd(discriminant), b));
            let dt = _mm256_blendv_pd(root, zero, _mm256_cmp_pd::<_CMP_LE_OQ>(c, zero));
            let t = _mm256_blendv_pd(never, _mm256_add_pd(now, dt), close);
            let low = _mm256_min_pd(t, _mm256_permute2f128_pd::<1>(t, t));
            let earliest = _mm_cvtsd_f64(_mm_min_sd(
                _mm256_castpd256_pd128(low),
                _mm_unpackhi_pd(_mm256_castpd256_pd128(low), _mm256_castpd256_pd128(low)),
            ));
            let first =
                (_mm256_movemask_pd(_mm256_cmp_pd::<_CMP_EQ_OQ>(t, _mm256_set1_pd(earliest)))
                    as u32)
                    .trailing_zeros()
                    .min(3);
            let earlier = earliest < best;
            partner = select_unpredictable(earlier, k[first as usize], partner);
            best = select_unpredictable(earlier, earliest, best);
        }
        scan.best = best;
        scan.partner = partner;
    }

    /// Completes a prediction that [`Self::scan_cells`] changed.
    fn remember_partner_count(&mut self, i: usize) {
        let partner = self.predictions[i].partner as usize;
        self.predictions[i].partner_count = self.bodies[partner].count;
    }

    /// When `i` next leaves its cell, and through which wall. Without branches: the signs of
    /// the velocity components are random.
    #[inline(always)]
    fn crossing(&self, i: usize) -> (f64, u8) {
        let b = &self.bodies[i];
        if self.grid.is_single_cell() {
            // No cell to leave: the event is the next fresh prediction, once the particle has
            // moved a quarter box along an axis (see `pair_time_any_image`).
            let speed = b.vel.iter().fold(0.0, |s: f64, v| s.max(v.abs()));
            let dt = 0.25 * self.box_len / speed;
            return ((b.time + dt).max(self.time), 0);
        }
        let coord = self.grid.coord(i);
        let (mut best, mut code) = (f64::INFINITY, 0u8);
        for (k, &c) in coord.iter().enumerate() {
            let v = b.vel[k];
            let forward = v > 0.0;
            let wall = self.grid.wall(c, forward);
            // At rest along this axis it never crosses (the quotient would be ±∞ or NaN).
            let dt = if v == 0.0 {
                f64::INFINITY
            } else {
                (wall - b.pos[k]) / v
            };
            let earlier = dt < best;
            best = if earlier { dt } else { best };
            code = if earlier {
                (2 * k) as u8 + forward as u8
            } else {
                code
            };
        }
        ((b.time + best.max(0.0)).max(self.time), code)
    }

    /// Predicts `i`'s next event from scratch and files it.
    fn predict(&mut self, i: usize) {
        let found = self.rescan(i);
        self.file(i);
        if found {
            self.remember_partner_count(i);
        }
    }

    /// Predicts both particles of a collision afresh, so that the cache misses of the second
    /// half overlap the first: `j`'s cell heads are asked for before `i`'s walk; `j`'s walk,
    /// which asks for its candidates' bodies, comes before `i`'s candidates are timed, so that
    /// their bodies have `j`'s walk to arrive in; `i`'s event is filed only after `j`'s scan,
    /// its calendar bucket's head (a miss once N is large) asked for before it; the bucket that
    /// `j`'s old event leaves, whose list its refiling walks, is asked for before `i`'s walk and
    /// the list's first entry after `i`'s timing.
    fn predict_pair(&mut self, i: usize, j: usize) {
        let (cells_j, len_j) = self.grid.neighbourhood(self.grid.coord(j));
        if self.prefetches() {
            self.grid.prefetch_heads(&(cells_j, len_j));
            self.queue.prefetch_bucket_of(j);
        }
        let (cells_i, len_i) = self.grid.neighbourhood(self.grid.coord(i));
        self.clear_prediction(i);
        let mut scan_i = self.begin_scan(i);
        self.walk(&mut scan_i, &cells_i[..len_i]);
        self.clear_prediction(j);
        let mut scan_j = self.begin_scan(j);
        self.walk(&mut scan_j, &cells_j[..len_j]);
        let found_i = self.finish_scan(&mut scan_i);
        if self.prefetches() {
            self.queue.prefetch_bucket_list_of(j);
        }
        let crossing = self.crossing_and_prefetch_bucket(i);
        let found_j = self.finish_scan(&mut scan_j);
        let crossing_j = self.crossing_and_prefetch_bucket(j);
        self.file_with(i, crossing);
        self.file_with(j, crossing_j);
        for (k, found) in [(i, found_i), (j, found_j)] {
            if found {
                self.remember_partner_count(k);
            }
        }
    }

    /// `i`'s next collision from scratch, not filed: whether it found one, as
    /// [`Self::scan_cells`].
    #[must_use]
    fn rescan(&mut self, i: usize) -> bool {
        let (cells, len) = self.grid.neighbourhood(self.grid.coord(i));
        self.clear_prediction(i);
        self.scan_cells(i, &cells[..len])
    }

    /// Readies `i` for a prediction from scratch: no collision predicted.
    fn clear_prediction(&mut self, i: usize) {
        if self.grid.is_single_cell() {
            // No crossing puts it back into the box: it is put back at every prediction, and
            // strays less than a quarter box outside until the next.
            let box_len = self.box_len;
            let b = &mut self.bodies[i];
            b.pos = b.pos.map(|x| x.rem_euclid(box_len));
        }
        let p = &mut self.predictions[i];
        p.collision_time = f64::INFINITY;
        p.partner = i as u32;
    }

    fn file(&mut self, i: usize) {
        self.file_with(i, self.crossing(i));
    }

    /// [`Self::crossing`], with the calendar bucket that `i`'s event would go to now asked
    /// for: a cache miss once N is large, which then overlaps the work before the filing.
    #[inline(always)]
    fn crossing_and_prefetch_bucket(&self, i: usize) -> (f64, u8) {
        let crossing = self.crossing(i);
        if self.prefetches() {
            self.queue
                .prefetch_bucket(crossing.0.min(self.predictions[i].collision_time));
        }
        crossing
    }

    /// Files `i`'s event with its next crossing, `self.crossing(i)`, computed already.
    fn file_with(&mut self, i: usize, (t, code): (f64, u8)) {
        let p = &mut self.predictions[i];
        p.crossing = code;
        self.queue.update(i, p.collision_time.min(t));
    }

    fn cross(&mut self, i: usize) {
        self.counters.cell_crossings += 1;
        self.advance_body(i);
        if self.grid.is_single_cell() {
            self.predict(i);
            return;
        }
        let (axis, forward, coord) = self.crossing_destination(i);
        let (lower, upper) = self.grid.walls(self.grid.coord(i)[axis]);
        // Put the particle exactly on the wall it crosses, on the far side's coordinates.
        self.bodies[i].pos[axis] = match (forward, coord[axis]) {
            (true, 0) => 0.0,
            (true, _) => upper,
            (false, c) if c as usize + 1 == self.grid.cells_per_side => self.box_len,
            (false, _) => lower,
        };
        // The new layer is walked first, so that its members' bodies arrive while the particle
        // changes cells; the move touches neither the layer's lists (two cells from the old
        // one, with four cells or more per side) nor anything the walk reads.
        let (cells, len) = self.grid.new_layer(&coord, axis, forward);
        let mut scan = self.begin_scan(i);
        self.walk(&mut scan, &cells[..len]);
        self.grid.remove(i);
        self.grid.insert(i, coord);
        // Most crossings find nobody new: the bucket is asked for before the timing.
        let crossing = self.crossing_and_prefetch_bucket(i);
        let found = self.finish_scan(&mut scan);
        self.file_with(i, crossing);
        if found {
            self.remember_partner_count(i);
        }
    }

    fn collide(&mut self, i: usize, j: usize) -> Result<(), SimError> {
        match self.rule {
            CollisionRule::Merge => self.merge_cascade(i, j),
            CollisionRule::Restitution { e, guard } => {
                self.counters.collisions += 1;
                self.advance_body(i);
                self.advance_body(j);
                let dr = minimum_image(sub(&self.bodies[j].pos, &self.bodies[i].pos), self.box_len);
                let dv = sub(&self.bodies[j].vel, &self.bodies[i].vel);
                let last = self.predictions[i].last_collision;
                let since = self.time - last.max(self.predictions[j].last_collision);
                let distance = norm2(&dr).sqrt();
                let contact_error = (distance / self.contact(i, j) - 1.0).abs();
                debug_assert!(
                    contact_error < 1e-9,
                    "pair {i}, {j} collides at {contact_error:e} off contact"
                );
                self.counters.worst_contact_error =
                    self.counters.worst_contact_error.max(contact_error);
                let normal_speed = (dot(&dr, &dv) / distance).abs();
                let e = guard.effective_restitution(e, since, normal_speed);
                let b = bounce(&dr, &dv, self.mass.of(i), self.mass.of(j), e);
                self.bodies[i].vel = add_scaled(&self.bodies[i].vel, 1.0, &b.dv_i);
                self.bodies[j].vel = add_scaled(&self.bodies[j].vel, 1.0, &b.dv_j);
                self.virial += b.virial;
                self.energy_lost += b.energy_loss;
                for k in [i, j] {
                    self.predictions[k].last_collision = self.time;
                    self.bodies[k].count += 1;
                }
                self.predict_pair(i, j);
                Ok(())
            }
        }
    }

    /// Merges `i` and `j`, then every sphere the result overlaps, until no overlap remains.
    fn merge_cascade(&mut self, i: usize, j: usize) -> Result<(), SimError> {
        let grid_before = self.counters.grid_rebuilds;
        let mut survivor = self.merge_pair(i, j)?;
        while let Some(k) = self.deepest_overlap(survivor) {
            survivor = self.merge_pair(survivor, k)?;
        }
        if self.n_alive * 2 < self.n_at_regrid {
            self.regrid(survivor);
        }
        if self.counters.grid_rebuilds != grid_before {
            self.predict_all();
        } else {
            self.predict(survivor);
        }
        Ok(())
    }

    /// One merge; returns the survivor's index. Regrids (without predicting) if the new sphere
    /// outgrew its cells.
    fn merge_pair(&mut self, i: usize, j: usize) -> Result<usize, SimError> {
        let (i, j) = (i.min(j), i.max(j));
        self.counters.collisions += 1;
        self.advance_body(i);
        self.advance_body(j);
        let (bi, bj) = (self.bodies[i], self.bodies[j]);
        let dr = minimum_image(sub(&bj.pos, &bi.pos), self.box_len);
        let m = merge(
            &dr,
            &bi.vel,
            &bj.vel,
            self.mass.of(i),
            self.mass.of(j),
            self.diameter.of(i),
            self.diameter.of(j),
        );
        self.virial += m.virial;
        self.energy_lost += m.energy_loss;
        self.grid.remove(j);
        self.alive[j] = false;
        self.bodies[j].count += 1;
        self.queue.update(j, f64::INFINITY);
        self.n_alive -= 1;
        let pos = add_scaled(&bi.pos, 1.0, &m.offset_from_i).map(|x| x.rem_euclid(self.box_len));
        self.bodies[i] = Body {
            pos,
            vel: m.velocity,
            time: self.time,
            count: bi.count + 1,
        };
        self.mass.set(i, m.mass);
        self.diameter.set(i, m.diameter);
        self.predictions[i].last_collision = self.time;
        self.max_diameter = self.max_diameter.max(m.diameter);
        self.check_size()?;
        if m.diameter > self.grid.side {
            return Ok(self.regrid(i));
        }
        self.grid.remove(i);
        let coord = self.grid.coord_of(&pos);
        self.grid.insert(i, coord);
        Ok(i)
    }

    fn overlap_depth(&self, i: usize, k: usize) -> f64 {
        let contact = self.contact(i, k);
        let limit = contact * contact * (1.0 - OVERLAP_TOLERANCE);
        limit - norm2(&self.separation_now(i, k))
    }

    fn deepest_overlap(&self, i: usize) -> Option<usize> {
        let mut best: Option<(f64, usize)> = None;
        self.for_each_neighbour(i, |k| {
            let depth = self.overlap_depth(i, k);
            if depth > 0.0 && best.is_none_or(|(d, _)| depth > d) {
                best = Some((depth, k));
            }
        });
        best.map(|(_, k)| k)
    }

    fn find_any_overlap(&self) -> Option<(usize, usize)> {
        self.live()
            .find_map(|i| self.deepest_overlap(i).map(|k| (i, k)))
    }

    /// The nearest image is only unambiguous while every contact distance is below L/2.
    fn check_size(&self) -> Result<(), SimError> {
        if self.max_diameter >= 0.5 * self.box_len && self.n_alive > 1 {
            return Err(SimError::FiniteSize {
                diameter: self.max_diameter,
                box_len: self.box_len,
                time: self.time,
            });
        }
        Ok(())
    }

    /// Brings every particle to the current time, drops merged ones, and sizes a fresh grid for
    /// the largest sphere and the live density. Predictions must be redone afterwards. Returns
    /// the new index of particle `track`.
    fn regrid(&mut self, track: usize) -> usize {
        let tracked = self.alive[..track].iter().filter(|&&alive| alive).count();
        // In place, so that memory never holds a second copy of an array.
        keep_alive(&mut self.bodies, &self.alive);
        self.mass.keep_alive(&self.alive);
        self.diameter.keep_alive(&self.alive);
        keep_alive(&mut self.predictions, &self.alive);
        let live = self.bodies.len();
        self.keep_first(live);
        let (now, box_len) = (self.time, self.box_len);
        for b in &mut self.bodies {
            b.pos = add_scaled(&b.pos, now - b.time, &b.vel).map(|x| x.rem_euclid(box_len));
            b.time = now;
            b.count = 0;
        }
        self.n_alive = live;
        self.build_grid();
        tracked
    }

    /// Cuts every particle array but the grid's to its first `live` elements, all of them live,
    /// freeing room as [`free_unused_room`] says.
    fn keep_first(&mut self, live: usize) {
        shorten(&mut self.bodies, live);
        self.mass.shorten(live);
        self.diameter.shorten(live);
        shorten(&mut self.predictions, live);
        shorten(&mut self.alive, live);
        self.alive.fill(true);
    }

    /// A fresh grid for the largest sphere and the live density, all particles live and wrapped
    /// into the box, and an empty queue.
    fn build_grid(&mut self) {
        self.counters.grid_rebuilds += 1;
        self.n_at_regrid = self.n_alive;
        // Cells are at least as wide as the largest contact distance. In 2D and 3D the narrowest
        // are the fastest while they hold enough particles: fewer candidates per prediction
        // outweigh the extra crossings (at 3D φ = 0.3 and 0.1 a fifth to two fifths faster than
        // cells of unit occupancy). In a dilute elastic gas crossings dominate (3D φ = 0.05: 7.3
        // events per collision) and cells of a mean occupancy of [`ELASTIC_CELL_OCCUPANCY`] pay.
        // An inelastic gas clusters, and cells sized for its dilute mean slow its clustered state
        // (2D, e = 0.8, φ = 0.08, to t = 10⁴: cells of 1.7σ cost a fifth more per collision than
        // cells of σ), so it keeps the narrowest down to [`MIN_CELL_OCCUPANCY`]. In 1D a
        // neighbourhood is three cells, and with cells of side σ 3.3 of the 4.3 events per
        // collision are crossings (φ = 0.3); cells of unit occupancy are faster there. Growing
        // spheres get room to grow.
        let occupancy = match self.rule {
            CollisionRule::Restitution { e, .. } if D > 1 && e < 1.0 => MIN_CELL_OCCUPANCY,
            CollisionRule::Restitution { .. } if D > 1 => ELASTIC_CELL_OCCUPANCY,
            _ => DENSITY_CELL_OCCUPANCY,
        };
        let volume = self.box_len.powi(D as i32);
        let spacing = (occupancy * volume / self.n_alive.max(1) as f64).powf(1.0 / D as f64);
        let side = self.max_diameter.max(spacing);
        // The old grid is freed first, so that memory never holds both.
        self.grid = Grid::new(self.box_len, self.box_len, 0);
        self.grid = Grid::new(self.box_len, side, self.n_alive);
        for i in 0..self.n_alive {
            let coord = self.grid.coord_of(&self.bodies[i].pos);
            self.grid.insert(i, coord);
        }
        self.queue
            .rebuild(std::iter::repeat_n(f64::INFINITY, self.n_alive));
    }

    fn predict_all(&mut self) {
        for i in 0..self.bodies.len() {
            self.predictions[i].collision_time = f64::INFINITY;
            self.predictions[i].partner = i as u32;
        }
        for i in 0..self.bodies.len() {
            // Spheres merged away since the last regrid keep no event.
            if !self.alive[i] {
                continue;
            }
            let (cells, len) = self.grid.neighbourhood(self.grid.coord(i));
            if self.scan_cells(i, &cells[..len]) {
                self.remember_partner_count(i);
            }
            self.predictions[i].crossing = self.crossing(i).1;
        }
        self.rebuild_queue();
    }

    /// Particle `i`'s next event time, the earlier of its predictions (none for the merged):
    /// the time it is filed with, since a body changes only at its own events, which file it.
    fn event_time(&self, i: usize) -> f64 {
        if self.alive[i] {
            self.predictions[i].collision_time.min(self.crossing(i).0)
        } else {
            f64::INFINITY
        }
    }

    /// Whether every particle is filed with [`Self::event_time`].
    fn queue_matches_predictions(&self) -> bool {
        (0..self.bodies.len()).all(|i| self.queue.time_of(i) == self.event_time(i))
    }

    /// Files every particle afresh with its next event time.
    fn rebuild_queue(&mut self) {
        let mut queue = std::mem::take(&mut self.queue);
        queue.rebuild((0..self.bodies.len()).map(|i| self.event_time(i)));
        self.queue = queue;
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

/// A value of every particle, mass or diameter. A granular gas never changes them, and mostly
/// starts them equal: one value then serves all, sparing 8 bytes per particle and, at every
/// collision or candidate timed, a read of the partner's; the filter then takes the contact
/// distance of equal spheres as it is, 0.5 (σ + σ) = σ bit for bit. Aggregation, whose merges
/// make them differ, keeps one per particle.
#[derive(Clone, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
enum PerParticle {
    Equal(f64),
    Each(Vec<f64>),
}

impl PerParticle {
    fn new(values: impl Iterator<Item = f64> + Clone, rule: CollisionRule) -> Self {
        let first = values.clone().next().unwrap_or(1.0);
        if rule != CollisionRule::Merge && values.clone().all(|v| v == first) {
            PerParticle::Equal(first)
        } else {
            PerParticle::Each(values.collect())
        }
    }

    #[inline(always)]
    fn of(&self, i: usize) -> f64 {
        match self {
            PerParticle::Equal(value) => *value,
            PerParticle::Each(values) => values[i],
        }
    }

    /// Every particle's value, unless one serves all.
    #[inline(always)]
    fn each(&self) -> Option<&[f64]> {
        match self {
            PerParticle::Equal(_) => None,
            PerParticle::Each(values) => Some(values),
        }
    }

    fn set(&mut self, i: usize, value: f64) {
        match self {
            PerParticle::Each(values) => values[i] = value,
            PerParticle::Equal(_) => {
                unreachable!("only merges change a particle's value, and merging keeps each")
            }
        }
    }

    /// Whether this can be a value of `n` particles under `rule`.
    fn fits(&self, n: usize, rule: CollisionRule) -> bool {
        match self {
            PerParticle::Equal(value) => {
                rule != CollisionRule::Merge && *value > 0.0 && value.is_finite()
            }
            PerParticle::Each(values) => values.len() == n,
        }
    }

    fn swap(&mut self, i: usize, j: usize) {
        if let PerParticle::Each(values) = self {
            values.swap(i, j);
        }
    }

    fn keep_alive(&mut self, alive: &[bool]) {
        if let PerParticle::Each(values) = self {
            keep_alive(values, alive);
        }
    }

    fn shorten(&mut self, len: usize) {
        if let PerParticle::Each(values) = self {
            shorten(values, len);
        }
    }

    fn bytes(&self) -> usize {
        match self {
            PerParticle::Equal(_) => 0,
            PerParticle::Each(values) => values.capacity() * 8,
        }
    }
}

/// Drops the elements of merged particles, keeping the order of the others (their room is
/// left to [`free_unused_room`]).
fn keep_alive<T>(items: &mut Vec<T>, alive: &[bool]) {
    let mut index = 0;
    items.retain(|_| {
        index += 1;
        alive[index - 1]
    });
}

fn shorten<T>(items: &mut Vec<T>, len: usize) {
    items.truncate(len);
    free_unused_room(items);
}

/// Frees an array's room once three quarters of it are unused. A shrink copies the array (the
/// allocator cannot shrink a line-aligned block in place), and a copy of half the particles
/// beside the whole array made the peak memory of aggregation (2D, N = 10⁵: 202 bytes per
/// particle, against 168 with this).
fn free_unused_room<T>(items: &mut Vec<T>) {
    if items.len() <= items.capacity() / 4 {
        items.shrink_to_fit();
    }
}

/// Moves the element at each index `i` to `destination[i]` by swaps, `swap(i, j)` exchanging
/// elements `i` and `j` of every array concerned; `destination` must be a permutation, and is
/// left as the identity. Each swap puts one element in its final place.
fn permute(destination: &mut [u32], mut swap: impl FnMut(usize, usize)) {
    for i in 0..destination.len() {
        loop {
            let j = destination[i] as usize;
            if j == i {
                break;
            }
            swap(i, j);
            destination.swap(i, j);
        }
    }
}

#[cfg(test)]
mod tests {
    /// Every element lands where its destination says, with cycles of one, two and three, and
    /// the destinations are left as the identity.
    #[test]
    fn permute_puts_each_element_at_its_destination() {
        let destination = [3u32, 0, 4, 1, 2, 5, 7, 6];
        let mut items: Vec<u32> = (0..8).collect();
        let mut scratch = destination;
        super::permute(&mut scratch, |i, j| items.swap(i, j));
        for (from, &to) in destination.iter().enumerate() {
            assert_eq!(items[to as usize], from as u32);
        }
        assert!(scratch.iter().enumerate().all(|(i, &d)| d as usize == i));
    }

    /// The merged particles' elements go and the others keep their order; the room is kept
    /// until three quarters of it are unused.
    #[test]
    fn keep_alive_drops_the_merged_in_order() {
        let mut items: Vec<u32> = (0..8).collect();
        super::keep_alive(
            &mut items,
            &[true, false, true, true, false, false, false, false],
        );
        super::free_unused_room(&mut items);
        assert_eq!(items, [0, 2, 3]);
        assert_eq!(items.capacity(), 8);
        super::keep_alive(&mut items, &[true, false, true]);
        super::free_unused_room(&mut items);
        assert_eq!(items, [0, 3]);
        assert!(items.capacity() < 8);
    }

    /// A granular gas of restitution 0.8 with the default collapse guard.
    fn gas() -> super::CollisionRule {
        super::CollisionRule::Restitution {
            e: 0.8,
            guard: super::CollapseGuard::default(),
        }
    }

    /// Eight particles in a row, 2.5 apart, the k-th with the given diameter and mass.
    fn row(diameter: fn(f64) -> f64, mass: fn(f64) -> f64) -> Vec<super::Particle<1>> {
        (0..8)
            .map(|k| super::Particle {
                pos: [2.5 * k as f64],
                vel: [(1.3 * k as f64).sin()],
                diameter: diameter(k as f64),
                mass: mass(k as f64),
            })
            .collect()
    }

    /// A gas of equal masses stores one mass; a gas of unequal ones, and aggregation, one per
    /// particle, and a state whose masses cannot be its own is refused.
    #[test]
    fn masses_are_stored_once_only_where_they_stay_equal() {
        use super::{CollisionRule, PerParticle, Simulation};
        let gas = gas();
        let equal = row(|_| 1.0, |_| 2.0);
        let unequal = row(|_| 1.0, |k| 1.0 + k);
        let masses =
            |row: &[super::Particle<1>], rule| PerParticle::new(row.iter().map(|p| p.mass), rule);
        assert_eq!(masses(&equal, gas), PerParticle::Equal(2.0));
        assert!(matches!(masses(&unequal, gas), PerParticle::Each(m) if m.len() == 8));
        assert!(matches!(
            masses(&equal, CollisionRule::Merge),
            PerParticle::Each(_)
        ));
        let mut sim = Simulation::from_particles(20.0, gas, equal).unwrap();
        assert_eq!(sim.total_mass(), 16.0);
        assert!(sim.validate().is_ok());
        sim.rule = CollisionRule::Merge;
        assert!(sim.validate().is_err());
    }

    /// Asked for more collisions than an aggregating gas can have, a run stops at the last
    /// merge: the lone sphere left crosses cells for ever, and none of that is a collision.
    #[test]
    fn aggregation_asked_for_more_collisions_than_it_can_have_stops_at_one_sphere() {
        use super::{CollisionRule, Simulation};
        let row = row(|_| 1.0, |_| 1.0);
        let mut sim = Simulation::from_particles(20.0, CollisionRule::Merge, row).unwrap();
        sim.advance_collisions(100).unwrap();
        assert_eq!(sim.n_alive(), 1);
        assert_eq!(sim.counters().collisions, 7);
    }

    /// A checkpoint whose prediction names a merged-away partner with its current collision
    /// count, which the step would take for a collision with it, is refused.
    #[test]
    fn a_state_whose_prediction_names_a_merged_partner_as_current_is_refused() {
        use super::{CollisionRule, Simulation};
        let row = row(|_| 1.0, |_| 1.0);
        let mut sim = Simulation::from_particles(20.0, CollisionRule::Merge, row).unwrap();
        sim.advance_collisions(1).unwrap();
        assert!(sim.validate().is_ok());
        let merged = sim.alive.iter().position(|&alive| !alive).unwrap();
        let live = sim.alive.iter().position(|&alive| alive).unwrap();
        let p = &mut sim.predictions[live];
        p.partner = merged as u32;
        p.partner_count = sim.bodies[merged].count;
        p.collision_time = sim.time + 1.0;
        assert_eq!(
            sim.validate().unwrap_err(),
            "a prediction names a merged-away partner as if it were alive"
        );
    }

    /// Only a gas whose spheres are all alike stores one diameter (and takes the filter's
    /// equal-sphere path), and a state whose one diameter is not its largest is refused.
    #[test]
    fn only_a_gas_of_equal_spheres_stores_one_diameter() {
        use super::{CollisionRule, PerParticle, Simulation};
        let gas = gas();
        let equal = || row(|_| 1.0, |_| 1.0);
        let unequal = row(|k| 1.0 + 0.1 * k, |_| 1.0);
        let build = |rule, particles| Simulation::from_particles(20.0, rule, particles).unwrap();
        assert_eq!(build(gas, equal()).diameter, PerParticle::Equal(1.0));
        assert!(matches!(build(gas, unequal).diameter, PerParticle::Each(d) if d.len() == 8));
        assert!(matches!(
            build(CollisionRule::Merge, equal()).diameter,
            PerParticle::Each(_)
        ));
        let mut sim = build(gas, equal());
        assert!(sim.validate().is_ok());
        sim.max_diameter = 1.1;
        assert_eq!(
            sim.validate().unwrap_err(),
            "the spheres are said to be equal but their size is not the largest"
        );
    }

    /// Timing four candidates at a time finds the same partner at the same time, bit for bit, as
    /// one at a time, with and without the nearest image and equal spheres (each where it
    /// applies, as [`Simulation::time_candidates`] chooses them): a 3D gas and an
    /// aggregating system (unequal spheres) part way through their runs, each particle's
    /// neighbours plus particles from across the box, in runs of every length up to a chunk,
    /// from no earlier collision known to one due soon.
    #[cfg(target_arch = "x86_64")]
    #[test]
    fn timing_four_candidates_at_a_time_finds_what_one_at_a_time_does() {
        use super::{Scan, SimConfig, Simulation};
        use crate::sim::{CollapseGuard, Model, SystemSize, VelocityDistribution};
        fn compare(model: Model) -> usize {
            let config = SimConfig::new(
                model,
                3,
                0.3,
                SystemSize::Particles(3000),
                0.8,
                CollapseGuard::default(),
                7,
                VelocityDistribution::Gaussian,
            )
            .unwrap();
            let mut sim = Simulation::<3>::new(&config).unwrap();
            sim.advance_collisions(1000).unwrap();
            let n = sim.bodies.len();
            let mut found = 0;
            for i in (0..n).step_by(5) {
                let mut pool = Vec::new();
                sim.for_each_neighbour(i, |k| pool.push(k as u32));
                pool.extend(
                    (1..40)
                        .map(|s| ((i + s * 611) % n) as u32)
                        .filter(|&k| k as usize != i),
                );
                // Without the nearest image only pairs whose separation needs none, as where
                // a neighbourhood does not reach across the box's edge.
                let half = 0.5 * sim.box_len;
                let ri = sim.unwrapped_position_now(i);
                let plain: Vec<u32> = pool
                    .iter()
                    .copied()
                    .filter(|&k| {
                        let rk = sim.unwrapped_position_now(k as usize);
                        (0..3).all(|axis| (rk[axis] - ri[axis]).abs() <= half)
                    })
                    .collect();
                let length = 1 + i % Scan::CHUNK;
                for (wraps, run) in pool
                    .chunks(length)
                    .map(|run| (true, run))
                    .chain(plain.chunks(length).map(|run| (false, run)))
                {
                    for horizon in [f64::INFINITY, 1.0, 0.05] {
                        let scan = || {
                            let mut scan = sim.begin_scan(i);
                            scan.best = sim.time + horizon;
                            scan.partner = i as u32;
                            scan.candidates[..run.len()].copy_from_slice(run);
                            scan
                        };
                        macro_rules! flavour {
                            ($wraps:literal, $equal:literal) => {{
                                let (mut scalar, mut wide) = (scan(), scan());
                                sim.time_chunk_scalar::<$wraps, $equal>(&mut scalar, run.len());
                                // SAFETY: the test runs only where the CPU has AVX.
                                unsafe {
                                    sim.time_chunk_avx::<$wraps, $equal>(&mut wide, run.len())
                                };
                                assert_eq!(
                                    (scalar.partner, scalar.best.to_bits()),
                                    (wide.partner, wide.best.to_bits()),
                                    "particle {i}, horizon {horizon}"
                                );
                                found += (scalar.partner != i as u32) as usize;
                            }};
                        }
                        // The equal-sphere variants only where all are (the gas): elsewhere
                        // they would take the wrong contact distance.
                        match (wraps, sim.diameter.each().is_none()) {
                            (true, true) => {
                                flavour!(true, true);
                                flavour!(true, false);
                            }
                            (true, false) => flavour!(true, false),
                            (false, true) => {
                                flavour!(false, true);
                                flavour!(false, false);
                            }
                            (false, false) => flavour!(false, false),
                        }
                    }
                }
            }
            found
        }
        if !std::arch::is_x86_feature_detected!("avx") {
            eprintln!("this CPU has no AVX: four candidates are never timed at a time here");
            return;
        }
        for model in [Model::Ggm, Model::Bam] {
            // Partners must be found, or the comparison says nothing.
            let found = compare(model);
            assert!(found > 1000, "{found} partners found");
        }
    }
}
