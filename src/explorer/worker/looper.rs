//! The worker thread's loop: commands, batches of events paced in log or linear time, samples,
//! the finite-size rule, space-time rows and frames.

use super::messages::{
    Command, Frame, Pause, Report, RunState, SPACETIME_DT0, SPACETIME_ROWS, SPACETIME_WIDTH, Speed,
    WorkerOptions,
};
use super::{Session, observer};
use crate::explorer::channel::Publisher;
use crate::explorer::limits::{self, FiniteSize};
use crate::observe::{self, ClusterDefinition};
use crate::render::Camera2d;
use crate::render::spacetime::RodRow;
use crate::run::{Handover, write_resumable};
use crate::sim::{AnySimulation, Model, SimConfig};
use std::path::PathBuf;
use std::sync::mpsc::{Receiver, RecvTimeoutError, Sender, TryRecvError};
use std::time::{Duration, Instant};

/// When the next space-time row is due: at `next · dt` after the diagram's first row, which is
/// at `origin`.
pub(super) struct SpacetimeClock {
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
pub(super) struct Pace {
    dt: f64,
    /// For a paced [`Speed`]: simulated time `sim` was due at wall time `wall`.
    anchor: Option<(Instant, f64)>,
}

impl Pace {
    pub(super) fn new() -> Self {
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
pub(super) struct RateMeter {
    since: Instant,
    collisions: u64,
    rate: f64,
}

impl RateMeter {
    pub(super) fn new() -> Self {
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

pub(super) struct Looper {
    pub(super) options: WorkerOptions,
    pub(super) commands: Receiver<Command>,
    pub(super) reports: Sender<Report>,
    pub(super) frames: Publisher<Frame>,
    pub(super) run: u64,
    pub(super) session: Option<Session>,
    pub(super) state: RunState,
    /// While stepping: the time to stop at.
    pub(super) step_until: Option<f64>,
    pub(super) pause_at: Option<f64>,
    pub(super) pace: Pace,
    pub(super) last_frame: Option<Instant>,
    pub(super) last_live_sample: Instant,
    /// Wall time the last frame and the last live sample took to make.
    pub(super) publish_cost: Duration,
    pub(super) live_sample_cost: Duration,
    pub(super) rate: RateMeter,
    /// How many times the space-time view has changed.
    pub(super) spacetime_view_number: u64,
}

impl Looper {
    pub(super) fn main(&mut self, config: SimConfig) {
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

/// The time of scheduled sample `k` (see [`Session::next_sample`]): t = 0 for k = −1, then
/// the schedule of `clump run`.
pub(super) fn scheduled_time(k: i64, options: &WorkerOptions) -> f64 {
    match u64::try_from(k) {
        Ok(k) => observe::log_sample_time(options.t_first, options.samples_per_decade, k),
        Err(_) => 0.0,
    }
}
