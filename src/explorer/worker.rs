//! The simulation thread: runs the engine, streams frames to the window and takes commands back.
//!
//! Frames (a snapshot with its counters) go through a [triple buffer](super::channel), so the
//! simulation never waits for the window and the window always gets the newest frame. Reports
//! that must not be lost (time-series samples, a run's start and end) go through an unbounded
//! channel, and commands come back through another, both in order. Work is done in batches of
//! a few milliseconds of wall time, so that a command is picked up promptly whatever the system
//! does; dropping the [`Worker`] (or [`Worker::shutdown`]) ends the thread.

use std::path::PathBuf;
use std::sync::mpsc::{self, Receiver, RecvTimeoutError, Sender, TryRecvError};
use std::thread::JoinHandle;
use std::time::{Duration, Instant};

use super::channel::{Publisher, Subscriber, triple_buffer};
use super::limits::{self, FiniteSize};
use crate::observe::sensitivity::ClusterRow;
use crate::observe::{self, ClusterDefinition, Observation, Observer, Row};
use crate::render::spacetime::RodRow;
use crate::render::{Camera2d, Coloring};
use crate::run::{Handover, write_resumable};
use crate::sim::{AnySimulation, Counters, Measurements, Model, SimConfig};
use crate::snapshot::Snapshot;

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
    /// The finite-size rule ([`limits`]): the run may go on, past what the box can say.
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
    /// The run reached its finite-size limit ([`limits`]); it comes once a run, before the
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

/// The window's handle on the simulation thread.
pub struct Worker {
    commands: Option<Sender<Command>>,
    frames: Subscriber<Frame>,
    reports: Receiver<Report>,
    thread: Option<JoinHandle<()>>,
}

impl Worker {
    /// Starts the thread, which sets up `config` and then runs (or waits) as `options` say.
    pub fn spawn(config: SimConfig, options: WorkerOptions) -> std::io::Result<Self> {
        let (command_tx, command_rx) = mpsc::channel();
        let (report_tx, report_rx) = mpsc::channel();
        let (publisher, subscriber) = triple_buffer();
        let thread = std::thread::Builder::new()
            .name("clump simulation".into())
            .spawn(move || {
                let mut looper = Looper {
                    options,
                    commands: command_rx,
                    reports: report_tx,
                    frames: publisher,
                    run: 0,
                    session: None,
                    state: RunState::Paused(Pause::Asked),
                    step_until: None,
                    pause_at: None,
                    pace: Pace::new(),
                    last_frame: None,
                    last_live_sample: Instant::now(),
                    publish_cost: Duration::ZERO,
                    live_sample_cost: Duration::ZERO,
                    rate: RateMeter::new(),
                    spacetime_view_number: 0,
                };
                looper.main(config);
            })?;
        Ok(Self {
            commands: Some(command_tx),
            frames: subscriber,
            reports: report_rx,
            thread: Some(thread),
        })
    }

    /// Sends a command; returns false if the thread has gone (it then panicked).
    pub fn send(&self, command: Command) -> bool {
        self.commands
            .as_ref()
            .is_some_and(|tx| tx.send(command).is_ok())
    }

    /// The newest frame since the last call, if any.
    pub fn latest(&mut self) -> Option<Frame> {
        self.frames.take()
    }

    /// Reports that arrived since the last call, in order.
    pub fn reports(&self) -> impl Iterator<Item = Report> + '_ {
        self.reports.try_iter()
    }

    /// Blocks until the next report, for tests and scripted use.
    pub fn wait_report(&self, timeout: Duration) -> Option<Report> {
        self.reports.recv_timeout(timeout).ok()
    }

    /// Ends the thread and waits for it: it notices within one batch of events (or once a set-up
    /// in progress is done). Returns false if the thread had panicked.
    pub fn shutdown(mut self) -> bool {
        self.stop()
    }

    fn stop(&mut self) -> bool {
        self.commands = None;
        self.thread.take().is_none_or(|t| t.join().is_ok())
    }
}

impl Drop for Worker {
    fn drop(&mut self) {
        self.stop();
    }
}

/// A run in progress.
struct Session {
    sim: AnySimulation,
    config: SimConfig,
    clusters: ClusterDefinition,
    initial_energy: f64,
    /// The box's mass, for the finite-size rule.
    total_mass: f64,
    /// When the finite-size rule was met, if it was.
    finite_size: Option<FiniteSize>,
    /// Index of the next scheduled sample: -1 for t = 0, then k for t_first · 10^(k / per_decade).
    next_sample: i64,
    /// The scheduled samples so far, and for the granular gas the rows of clusters.csv at the
    /// same times: what a checkpoint export writes as `clump run` would have.
    rows: Vec<Row>,
    cluster_rows: Vec<ClusterRow>,
    /// Takes the scheduled samples, as `clump run` does: the cluster search on its own thread.
    observer: Observer,
    /// Wall time spent advancing the system.
    busy: Duration,
    /// The space-time diagram's clock (1D only).
    spacetime: Option<SpacetimeClock>,
}

impl Session {
    /// Moves the samples the observer has finished to the rows; with `wait`, every one taken.
    fn take_finished(&mut self, wait: bool) -> Result<(), String> {
        let finished: Vec<Observation> = if wait {
            self.observer.flush().map_err(|e| e.to_string())?
        } else {
            self.observer.finished().collect()
        };
        for o in finished {
            self.rows.push(o.row);
            self.cluster_rows.extend(o.clusters);
        }
        Ok(())
    }
}

/// The observer of a run of `config`: the cluster search on a thread of its own, or inline if
/// no thread can be had.
fn observer(config: &SimConfig) -> Observer {
    let definition = ClusterDefinition::paper(config.dim);
    Observer::new(config.model, definition, true)
        .or_else(|_| Observer::new(config.model, definition, false))
        .expect("an observer that searches inline starts no thread")
}

/// When the next space-time row is due: at `next · dt` after the diagram's first row, which is
/// at `origin`.
struct SpacetimeClock {
    origin: f64,
    dt: f64,
    next: u64,
}

impl SpacetimeClock {
    /// From `SPACETIME_DT0`, the first row at `t`.
    fn starting_at(t: f64) -> Self {
        Self {
            origin: t,
            dt: SPACETIME_DT0,
            next: 0,
        }
    }

    fn due(&self) -> f64 {
        self.origin + self.next as f64 * self.dt
    }

    /// After the row due: the next one, on a doubled spacing if the diagram is full.
    fn advance(&mut self) {
        if self.next + 1 >= SPACETIME_ROWS as u64 {
            self.dt *= 2.0;
            self.next /= 2;
        }
        self.next += 1;
    }
}

/// Simulated time per batch, adapted so that a batch takes about the wall time wanted.
struct Pace {
    dt: f64,
    /// For a paced [`Speed`]: simulated time `sim` was due at wall time `wall`.
    anchor: Option<(Instant, f64)>,
}

impl Pace {
    fn new() -> Self {
        Self {
            dt: 1e-3,
            anchor: None,
        }
    }

    /// Grows or shrinks `dt` after a batch that ran the full `dt` in `took`.
    fn adapt(&mut self, took: Duration, wanted: Duration) {
        if took < wanted / 2 {
            self.dt *= 2.0;
        } else if took > wanted * 2 {
            self.dt /= 2.0;
        }
        self.dt = self.dt.clamp(1e-9, 1e9);
    }
}

/// Collisions per wall second over a sliding window of about half a second.
struct RateMeter {
    since: Instant,
    collisions: u64,
    rate: f64,
}

impl RateMeter {
    fn new() -> Self {
        Self {
            since: Instant::now(),
            collisions: 0,
            rate: 0.0,
        }
    }

    fn restart(&mut self, collisions: u64) {
        self.since = Instant::now();
        self.collisions = collisions;
    }

    fn update(&mut self, collisions: u64) {
        let elapsed = self.since.elapsed();
        if elapsed >= Duration::from_millis(500) {
            self.rate = collisions.saturating_sub(self.collisions) as f64 / elapsed.as_secs_f64();
            self.restart(collisions);
        }
    }
}

struct Looper {
    options: WorkerOptions,
    commands: Receiver<Command>,
    reports: Sender<Report>,
    frames: Publisher<Frame>,
    run: u64,
    session: Option<Session>,
    state: RunState,
    /// While stepping: the time to stop at.
    step_until: Option<f64>,
    pause_at: Option<f64>,
    pace: Pace,
    last_frame: Option<Instant>,
    last_live_sample: Instant,
    /// Wall time the last frame and the last live sample took to make.
    publish_cost: Duration,
    live_sample_cost: Duration,
    rate: RateMeter,
    /// How many times the space-time view has changed.
    spacetime_view_number: u64,
}

impl Looper {
    fn main(&mut self, config: SimConfig) {
        self.reset(config, self.options.start_running);
        loop {
            // Take every command that is waiting; the window has gone when the channel is closed.
            loop {
                match self.commands.try_recv() {
                    Ok(command) => self.apply(command),
                    Err(TryRecvError::Empty) => break,
                    Err(TryRecvError::Disconnected) => return,
                }
            }
            let busy = self.session.is_some() && self.moving();
            if !busy {
                // Nothing to do until told otherwise, once the samples taken are reported.
                self.report_samples(true);
                match self.commands.recv() {
                    Ok(command) => self.apply(command),
                    Err(_) => return,
                }
                continue;
            }
            if let Some(wait) = self.batch() {
                match self.commands.recv_timeout(wait) {
                    Ok(command) => self.apply(command),
                    Err(RecvTimeoutError::Timeout) => {}
                    Err(RecvTimeoutError::Disconnected) => return,
                }
            }
        }
    }

    fn apply(&mut self, command: Command) {
        match command {
            Command::Run => {
                if self.state.is_paused() {
                    self.state = RunState::Running;
                    self.step_until = None;
                    self.resume_clocks();
                    self.publish();
                }
            }
            Command::Pause => {
                if self.moving() {
                    self.state = RunState::Paused(Pause::Asked);
                    self.step_until = None;
                    self.report_samples(true);
                    self.publish();
                }
            }
            Command::Step(dt) => {
                if dt > 0.0 && dt.is_finite() {
                    self.step_to(|from, _| from + dt);
                }
            }
            Command::StepFactor(factor) => {
                if factor > 1.0 && factor.is_finite() {
                    self.step_to(|from, t_first| from.max(t_first) * factor);
                }
            }
            Command::PauseAt(t) => self.pause_at = t,
            Command::SetSpeed(speed) => {
                self.options.speed = speed;
                self.pace.anchor = None;
            }
            Command::SetSpacetimeView(view) => {
                self.options.spacetime_view = view;
                self.spacetime_view_number += 1;
                if let Some(s) = &mut self.session
                    && s.spacetime.is_some()
                {
                    s.spacetime = Some(SpacetimeClock::starting_at(s.sim.time()));
                }
                self.spacetime_due();
            }
            Command::ExportCheckpoint { folder, prefix } => {
                let result = self.export_checkpoint(&folder, &prefix);
                self.send(Report::Exported {
                    run: self.run,
                    result,
                });
            }
            Command::Reset(config) => {
                let running = self.state == RunState::Running;
                self.run += 1;
                self.reset(*config, running);
            }
        }
    }

    /// Steps to `to(from, t_first)`, `from` the end of the step under way or the present time.
    fn step_to(&mut self, to: impl Fn(f64, f64) -> f64) {
        if let (Some(session), RunState::Paused(_) | RunState::Running) =
            (&self.session, &self.state)
        {
            let from = self.step_until.unwrap_or(session.sim.time());
            self.step_until = Some(to(from, self.options.t_first));
            self.state = RunState::Paused(Pause::Asked);
            self.resume_clocks();
        }
    }

    /// Whether the run advances: running, or stepping while paused.
    fn moving(&self) -> bool {
        self.state == RunState::Running || self.step_until.is_some()
    }

    fn resume_clocks(&mut self) {
        self.pace.anchor = None;
        if let Some(s) = &self.session {
            self.rate.restart(s.sim.counters().collisions);
        }
    }

    /// Sets up `config` as a new run at t = 0 and samples it there.
    fn reset(&mut self, config: SimConfig, running: bool) {
        self.step_until = None;
        self.pace = Pace::new();
        match AnySimulation::new(&config) {
            Ok(sim) => {
                let m = sim.measure();
                self.session = Some(Session {
                    clusters: ClusterDefinition::paper(config.dim),
                    spacetime: (config.dim == 1).then(|| SpacetimeClock::starting_at(0.0)),
                    sim,
                    config: config.clone(),
                    initial_energy: m.kinetic_energy,
                    total_mass: m.total_mass,
                    finite_size: None,
                    next_sample: -1,
                    rows: Vec::new(),
                    cluster_rows: Vec::new(),
                    observer: observer(&config),
                    busy: Duration::ZERO,
                });
                self.state = if running {
                    RunState::Running
                } else {
                    RunState::Paused(Pause::Asked)
                };
                self.send(Report::Started {
                    run: self.run,
                    config,
                });
                self.sample_due();
                self.spacetime_due();
                self.resume_clocks();
            }
            Err(e) => {
                self.session = None;
                self.stop(format!("the system could not be set up: {e}"));
            }
        }
        self.publish();
    }

    fn stop(&mut self, reason: String) {
        self.step_until = None;
        self.state = RunState::Stopped(reason.clone());
        self.send(Report::Stopped {
            run: self.run,
            reason,
        });
    }

    fn send(&self, report: Report) {
        // The window may be gone already; then the thread ends at the next command check.
        let _ = self.reports.send(report);
    }

    /// Runs one batch of events; returns how long to wait before the next (pacing a rate).
    fn batch(&mut self) -> Option<Duration> {
        let Some(session) = &mut self.session else {
            return None;
        };
        let now = Instant::now();
        let t = session.sim.time();
        let mut end = t + self.pace.dt;
        let mut full_batch = true;
        let mut limit = |bound: f64| {
            if bound < end {
                end = bound;
                full_batch = false;
            }
        };
        limit(scheduled_time(session.next_sample, &self.options));
        if let Some(clock) = &session.spacetime {
            limit(clock.due());
        }
        let pause_at = self.pause_at.filter(|&p| p > t);
        if let Some(p) = pause_at {
            limit(p);
        }
        if let Some(until) = self.step_until {
            limit(until);
        } else if self.options.speed != Speed::FlatOut {
            let (speed, t_first) = (self.options.speed, self.options.t_first);
            let (wall, sim) = *self.pace.anchor.get_or_insert((now, t));
            let elapsed = now.duration_since(wall).as_secs_f64();
            let (due, held_back) = speed.target(sim, elapsed, t, t_first);
            if held_back {
                self.pace.anchor = Some((now, due));
            }
            if due <= t {
                return Some(self.options.frame_interval.min(self.options.batch));
            }
            limit(due);
        }
        let result = session.sim.advance_to(end);
        session.busy += now.elapsed();
        if full_batch {
            self.pace.adapt(now.elapsed(), self.options.batch);
        }
        if let Err(e) = result {
            self.report_samples(true);
            self.sample_live();
            let reason = match limits::box_limit(&e) {
                Some(reached) => {
                    let reason = format!("{reached}; {}", limits::ADVICE);
                    self.reach_finite_size(reached);
                    reason
                }
                None => e.to_string(),
            };
            self.stop(reason);
            self.publish();
            return None;
        }
        let (now_t, collisions) = (session.sim.time(), session.sim.counters().collisions);
        self.sample_due();
        self.spacetime_due();
        self.rate.update(collisions);
        let stepped = self.step_until.is_some_and(|until| now_t >= until);
        let reached = pause_at.filter(|&p| now_t >= p);
        if !self.moving() || stepped || reached.is_some() {
            self.step_until = None;
            if let Some(p) = reached
                && matches!(
                    self.state,
                    RunState::Running | RunState::Paused(Pause::Asked)
                )
            {
                self.state = RunState::Paused(Pause::At(p));
            }
            // A paused run has reported every scheduled sample it has taken.
            self.report_samples(true);
            self.sample_live();
            self.publish();
            return None;
        }
        // Frames and live samples cost O(N) each; with many particles they come less often, so
        // that they never take more than about a tenth of the simulation's time.
        let live_every = self
            .options
            .live_sample_interval
            .max(self.live_sample_cost * 10);
        if self.last_live_sample.elapsed() >= live_every {
            self.sample_live();
        }
        let frame_every = self.options.frame_interval.max(self.publish_cost * 10);
        if self.last_frame.is_none_or(|at| at.elapsed() >= frame_every) {
            self.publish();
        }
        None
    }

    /// Takes the scheduled samples whose time has come (the clock stands exactly on one after a
    /// batch that was cut there), and reports those finished.
    fn sample_due(&mut self) {
        let Some(session) = &mut self.session else {
            return;
        };
        while scheduled_time(session.next_sample, &self.options) <= session.sim.time() {
            if let Err(e) = session
                .observer
                .sample(&session.sim, session.initial_energy)
            {
                self.stop(e.to_string());
                return;
            }
            session.next_sample += 1;
        }
        self.report_samples(false);
    }

    /// Reports the scheduled samples whose search is done; with `wait`, every one taken.
    fn report_samples(&mut self, wait: bool) {
        let Some(session) = &mut self.session else {
            return;
        };
        let first = session.rows.len();
        if let Err(e) = session.take_finished(wait) {
            self.stop(e);
            return;
        }
        let (model, total_mass) = (session.config.model, session.total_mass);
        let mut reached = None;
        let mut ended = false;
        for &row in &session.rows[first..] {
            let report = Report::Sample {
                run: self.run,
                row,
                scheduled: true,
            };
            // The window may be gone; the thread then ends at the next command check.
            let _ = self.reports.send(report);
            if let (None, None, Some(start)) =
                (&session.finite_size, &reached, session.rows.first())
            {
                reached = limits::too_few_clusters(model, start, &row, total_mass);
            }
            ended |= model == Model::Bam && row.n_particles <= 1;
        }
        if let Some(reached) = reached {
            self.reach_finite_size(reached.clone());
            if !matches!(self.state, RunState::Stopped(_)) {
                self.step_until = None;
                self.state = RunState::Paused(Pause::FiniteSize(reached));
            }
        }
        if ended && !matches!(self.state, RunState::Stopped(_)) {
            self.stop("one sphere holds all the mass: nothing can happen any more".into());
        }
    }

    /// Notes and reports that the run met the finite-size rule.
    fn reach_finite_size(&mut self, reached: FiniteSize) {
        if let Some(session) = &mut self.session {
            session.finite_size = Some(reached.clone());
        }
        self.send(Report::FiniteSize {
            run: self.run,
            reached,
        });
    }

    /// Sends the space-time row whose time has come (the clock stands exactly on it after a
    /// batch cut there). Rows are drawn here, where they cost a pass over the rods and a few
    /// kilobytes on the channel instead of a whole snapshot each.
    fn spacetime_due(&mut self) {
        let Some(session) = &mut self.session else {
            return;
        };
        let Some(clock) = &mut session.spacetime else {
            return;
        };
        let t = session.sim.time();
        if clock.due() > t {
            return;
        }
        let snapshot = session.sim.snapshot();
        let view = &self.options.spacetime_view;
        let camera = view
            .camera
            .unwrap_or_else(|| Camera2d::whole_box(snapshot.box_len));
        let row = RodRow::new(&snapshot, &view.coloring, camera, SPACETIME_WIDTH);
        let (index, dt) = (clock.next, clock.dt);
        clock.advance();
        let Ok(row) = row else {
            // Only a damaged state fails to draw; the frames show it.
            return;
        };
        let report = Report::SpacetimeRow {
            run: self.run,
            view: self.spacetime_view_number,
            index,
            dt,
            time: t,
            row,
        };
        // The window may be gone; the thread then ends at the next command check.
        let _ = self.reports.send(report);
    }

    /// Writes the present state into `dir` for `clump run --resume`, between two events: the
    /// samples so far on `clump run`'s schedule (t_first and samples per decade as the worker
    /// samples), the explorer's E0, and a run end of the pause-at time if that lies ahead, else
    /// one decade after the present (or after t_first at t = 0).
    fn export_checkpoint(
        &mut self,
        folder: &std::path::Path,
        prefix: &str,
    ) -> Result<PathBuf, String> {
        let Some(session) = &mut self.session else {
            return Err("there is no system to export".into());
        };
        session.take_finished(true)?;
        let t = session.sim.time();
        let dir = folder.join(format!("{prefix}-t{t:.4}-checkpoint"));
        let t_end = self
            .pause_at
            .filter(|&p| p > t)
            .unwrap_or(10.0 * t.max(self.options.t_first));
        let handover = Handover {
            sim: &session.sim,
            config: &session.config,
            clusters: &session.clusters,
            t_first: self.options.t_first,
            samples_per_decade: self.options.samples_per_decade,
            t_end,
            rows: &session.rows,
            cluster_rows: &session.cluster_rows,
            initial_energy: session.initial_energy,
            wall_seconds: session.busy.as_secs_f64(),
        };
        write_resumable(&dir, &handover)
            .map(|()| dir)
            .map_err(|e| format!("{e:#}"))
    }

    /// A sample at the current time, off the schedule.
    fn sample_live(&mut self) {
        let started = Instant::now();
        self.last_live_sample = started;
        let Some(session) = &self.session else { return };
        if session.sim.time() <= 0.0 {
            return;
        }
        let row = observe::measure(
            &session.sim,
            session.config.model,
            &session.clusters,
            session.initial_energy,
        );
        self.send(Report::Sample {
            run: self.run,
            row,
            scheduled: false,
        });
        self.live_sample_cost = started.elapsed();
    }

    fn publish(&mut self) {
        let started = Instant::now();
        self.last_frame = Some(started);
        let Some(session) = &self.session else {
            return;
        };
        let running = self.moving();
        let frame = Frame {
            run: self.run,
            snapshot: session.sim.snapshot(),
            measurements: session.sim.measure(),
            counters: session.sim.counters(),
            collision_rate: if running { self.rate.rate } else { 0.0 },
            state: self.state.clone(),
        };
        self.frames.publish(frame);
        self.publish_cost = started.elapsed();
    }
}

/// The time of scheduled sample `k` (see [`Session::next_sample`]), as `observe::log_schedule`
/// computes it.
fn scheduled_time(k: i64, options: &WorkerOptions) -> f64 {
    if k < 0 {
        0.0
    } else {
        options.t_first * 10f64.powf(k as f64 / options.samples_per_decade as f64)
    }
}
