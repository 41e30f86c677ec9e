//! The simulation thread: runs the engine, streams frames to the window and takes commands back.
//!
//! Frames (a snapshot with its counters) go through a [triple buffer](super::channel), so the
//! simulation never waits for the window and the window always gets the newest frame. Reports
//! that must not be lost (time-series samples, a run's start and end) go through an unbounded
//! channel, and commands come back through another, both in order. Work is done in batches of
//! a few milliseconds of wall time, so that a command is picked up promptly whatever the system
//! does; dropping the [`Worker`] (or [`Worker::shutdown`]) ends the thread.

mod looper;
mod messages;

use looper::{Looper, Pace, RateMeter, SpacetimeClock};
pub use messages::{
    Command, Frame, MAX_LAG, Pause, Report, RunState, SPACETIME_DT0, SPACETIME_ROWS,
    SPACETIME_WIDTH, SpacetimeView, Speed, WorkerOptions,
};

use std::sync::mpsc::{self, Receiver, Sender};
use std::thread::JoinHandle;
use std::time::{Duration, Instant};

use super::channel::{Subscriber, triple_buffer};
use super::limits::FiniteSize;
use crate::observe::sensitivity::ClusterRow;
use crate::observe::{ClusterDefinition, Observation, Observer, Row};
use crate::sim::{AnySimulation, SimConfig};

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
