//! What the worker and the window say to each other: commands, frames, reports, the pace.

use crate::explorer::limits::FiniteSize;
use crate::observe::Row;
use crate::render::spacetime::RodRow;
use crate::render::{Camera2d, Coloring};
use crate::sim::{Counters, Measurements, SimConfig};
use crate::snapshot::Snapshot;
use std::path::PathBuf;
use std::time::Duration;

/// How fast simulated time runs.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Speed {
    /// As fast as the engine goes.
    FlatOut,
    /// This much simulated time per wall-clock second (the engine may fall behind).
    Rate(f64),
    /// This many decades of simulated time per wall-clock second, from `t_first` of
    /// [`WorkerOptions`] on (the time before it passes at once): the dynamics is a power law
    /// in t, so each decade shows as much change as the one before.
    Log(f64),
}

/// How far paced time may run ahead of the engine, in wall seconds of pacing: a slow stretch
/// leaves the clock that far behind instead of turning into a burst afterwards.
pub const MAX_LAG: f64 = 0.25;

impl Speed {
    /// The simulated time due `elapsed` wall seconds after simulated time `from`; log time
    /// counts from `t_first` at the earliest. Infinite flat out.
    pub fn due(self, from: f64, elapsed: f64, t_first: f64) -> f64 {
        match self {
            Speed::FlatOut => f64::INFINITY,
            Speed::Rate(rate) => from + rate * elapsed,
            Speed::Log(decades) => from.max(t_first) * 10f64.powf(decades * elapsed),
        }
    }

    /// Where paced time should stand `elapsed` wall seconds after it stood at `from`, with the
    /// engine at `t`: at most [`MAX_LAG`] of pacing ahead of the engine. `true` if it was held
    /// back, and the clock should count from there.
    pub fn target(self, from: f64, elapsed: f64, t: f64, t_first: f64) -> (f64, bool) {
        let due = self.due(from, elapsed, t_first);
        let lead = self.due(t, MAX_LAG, t_first);
        if due > lead {
            (lead, true)
        } else {
            (due, false)
        }
    }
}

/// What the window asks of the simulation.
#[derive(Clone, Debug, PartialEq)]
pub enum Command {
    Run,
    Pause,
    /// Advance by this much simulated time (flat out), then pause.
    Step(f64),
    /// Advance to this factor times the present time (from `t_first` at the earliest), then
    /// pause: the step of log time.
    StepFactor(f64),
    SetSpeed(Speed),
    /// Pause when simulated time reaches this (a preset's t-end), or never.
    PauseAt(Option<f64>),
    /// Start again from t = 0 with this system (the same one for a plain reset).
    Reset(Box<SimConfig>),
    /// Write the present state into `folder/PREFIX-tTIME-checkpoint` (TIME the state's, to
    /// four decimals) for `clump run --resume`; answered by [`Report::Exported`]. The run end
    /// and sample schedule are chosen as [`WorkerOptions`] and the pause-at time say: see
    /// `export_checkpoint` in this module.
    ExportCheckpoint {
        folder: PathBuf,
        prefix: String,
    },
    /// Draw the space-time rows from now on as this says; the rows drawn before are of the
    /// view before, numbered one lower (see [`Report::SpacetimeRow`]).
    SetSpacetimeView(SpacetimeView),
}

/// How the simulation thread draws the rows of a 1D space-time diagram: the quantity, its
/// scale (from `coloring`; its palette and range are applied later, by the window) and the
/// part of the box across (the whole box if `None`).
#[derive(Clone, Debug, Default, PartialEq)]
pub struct SpacetimeView {
    pub coloring: Coloring,
    pub camera: Option<Camera2d>,
}

#[derive(Clone, Debug, PartialEq)]
pub enum RunState {
    Running,
    Paused(Pause),
    /// The run cannot go on (the engine's finite-size limit, collapse, failed set-up); only a
    /// reset helps.
    Stopped(String),
}

impl RunState {
    pub fn is_paused(&self) -> bool {
        matches!(self, RunState::Paused(_))
    }
}

/// Why a run is paused.
#[derive(Clone, Debug, PartialEq)]
pub enum Pause {
    /// Asked for: the pause command, a step done, a run set up to wait.
    Asked,
    /// The pause-at time, reached.
    At(f64),
    /// The finite-size rule ([`limits`](crate::explorer::limits)): the run may go on, past what the box can say.
    FiniteSize(FiniteSize),
}

impl std::fmt::Display for RunState {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            RunState::Running => write!(f, "running"),
            RunState::Paused(Pause::Asked) => write!(f, "paused"),
            RunState::Paused(Pause::At(t)) => write!(f, "paused at the pause-at time t = {t:.6e}"),
            RunState::Paused(Pause::FiniteSize(reached)) => write!(f, "paused: {reached}"),
            RunState::Stopped(reason) => write!(f, "stopped: {reason}"),
        }
    }
}

/// The state of the simulation at one instant, for drawing.
#[derive(Clone, Debug)]
pub struct Frame {
    /// Which run this belongs to: 0 for the first, one more after each reset.
    pub run: u64,
    pub snapshot: Snapshot,
    pub measurements: Measurements,
    pub counters: Counters,
    /// Collisions per wall-clock second, over the last half second or so.
    pub collision_rate: f64,
    pub state: RunState,
}

/// Messages that must all arrive, in order.
#[derive(Clone, Debug, PartialEq)]
pub enum Report {
    /// A run has been set up (first, or after a reset) and stands at t = 0.
    Started { run: u64, config: SimConfig },
    /// A time-series row. `scheduled` rows lie on the log-spaced schedule of `clump run`
    /// (t = 0 and `samples_per_decade` per decade from `t_first`); the others are taken every
    /// `live_sample_interval` of wall time so that plots move between scheduled samples.
    Sample { run: u64, row: Row, scheduled: bool },
    /// The run cannot go on, with the reason.
    Stopped { run: u64, reason: String },
    /// The run reached its finite-size limit ([`limits`](crate::explorer::limits)); it comes once a run, before the
    /// pause or stop it causes.
    FiniteSize { run: u64, reached: FiniteSize },
    /// A row of the space-time diagram of a 1D system, drawn at time `time`, `index · dt`
    /// after the diagram's first row: rows come at even spacing in simulated time. `dt` is a
    /// power of two times [`SPACETIME_DT0`], so that `index · dt` is exact; it doubles whenever
    /// the rows since the diagram began would number [`SPACETIME_ROWS`], so that the diagram
    /// always spans its whole time in at most that many rows, and earlier rows at odd multiples
    /// of the new `dt` are off the new spacing. It starts again from [`SPACETIME_DT0`] with a
    /// row at the present time (index 0) on a reset and on a new view, which also numbers
    /// `view` one higher (0 for the view of [`WorkerOptions`]); so a paused run shows its new
    /// view at once.
    SpacetimeRow {
        run: u64,
        view: u64,
        index: u64,
        dt: f64,
        time: f64,
        row: RodRow,
    },
    /// How a [`Command::ExportCheckpoint`] went: the folder written, or why not.
    Exported {
        run: u64,
        result: Result<PathBuf, String>,
    },
}

/// The first spacing of space-time rows in simulated time: a power of two, so that doubling it
/// keeps every row time `index · dt` exact.
pub const SPACETIME_DT0: f64 = 1.0 / 1024.0;

/// Rows in a space-time diagram at the most.
pub const SPACETIME_ROWS: usize = 360;

/// Pixels across a space-time row, whatever the window's size: the texture is scaled to the
/// scene, so that a resize keeps the diagram.
pub const SPACETIME_WIDTH: u32 = 1024;

#[derive(Clone, Debug, PartialEq)]
pub struct WorkerOptions {
    pub speed: Speed,
    /// Run at once, or wait for [`Command::Run`].
    pub start_running: bool,
    pub samples_per_decade: u32,
    pub t_first: f64,
    /// At most one frame per this much wall time while running.
    pub frame_interval: Duration,
    pub live_sample_interval: Duration,
    /// Wall time one batch of events should take: the latency of commands.
    pub batch: Duration,
    /// How the first space-time rows are drawn, until [`Command::SetSpacetimeView`].
    pub spacetime_view: SpacetimeView,
}

impl Default for WorkerOptions {
    fn default() -> Self {
        Self {
            speed: Speed::FlatOut,
            start_running: true,
            samples_per_decade: 30,
            t_first: 0.01,
            frame_interval: Duration::from_millis(16),
            live_sample_interval: Duration::from_millis(250),
            batch: Duration::from_millis(5),
            spacetime_view: SpacetimeView::default(),
        }
    }
}
