//! A run's samples, taken on the simulation's thread at the cost of a copy and measured aside.
//!
//! A sample's row (energy, temperature, v_rms, virial) is O(N) arithmetic the engine does at
//! once; the granular gas's mean cluster mass and the variants of `clusters.csv` need the
//! cluster search, which costs more than the events between two late samples. So the engine
//! copies the particles (positions, diameters and masses: 20 bytes each) into one of
//! [`BUFFERS`] recycled copies and goes on, while a thread of the observer's own searches
//! them. If that thread is still busy with the sample before, the simulation's thread searches
//! the new copy itself: the log-spaced early samples come faster than one search, and both
//! cores then search. Results are filed by sample number and come out in the order the samples
//! were taken, the same digits wherever they were searched: the same function on the same copy.
//!
//! Memory stays at [`BUFFERS`] copies and two sets of search buffers however far the engine
//! runs ahead. Where every core already runs a simulation (an ensemble of as many runs as
//! cores), a thread per run would only take turns with the engines, and the observer searches
//! inline instead.

use std::collections::VecDeque;
use std::sync::mpsc::{Receiver, SyncSender, TrySendError, sync_channel};
use std::thread::JoinHandle;

use super::clusters::{ClusterSearch, ClusterStats};
use super::sensitivity::ClusterRow;
use super::{ClusterDefinition, Row, row};
use crate::sim::{AnySimulation, Model};
use crate::snapshot::Snapshot;

/// Copies of the particles in use at once: one being searched on the observer's thread, one
/// being filled (and searched on the simulation's thread while the other is busy).
pub const BUFFERS: usize = 2;

/// A finished sample: its row of `timeseries.csv` and, for the granular gas, of `clusters.csv`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Observation {
    pub row: Row,
    pub clusters: Option<ClusterRow>,
}

/// What a search finds for a sample.
type Found = (ClusterStats, ClusterRow);

/// What the observer's thread returns: the sample's number, its results, the bytes of the
/// thread's search buffers, and the copy, for the next sample.
type Searched = (u64, Found, usize, Snapshot);

/// Where the cluster search runs.
enum Search {
    /// On the simulation's thread, at the sample.
    Inline { copy: Snapshot },
    /// On a thread of its own; on the simulation's thread too while that one is busy, so
    /// that a burst of early samples keeps both cores searching.
    Aside {
        /// Taken only when the observer is dropped, to end the thread.
        jobs: Option<SyncSender<(u64, Snapshot)>>,
        results: Receiver<Searched>,
        thread: Option<JoinHandle<()>>,
        /// Copies back from the search, and how many exist.
        free: Vec<Snapshot>,
        buffers: usize,
        /// Bytes of the copies and of the thread's search buffers at their largest.
        bytes: usize,
    },
}

/// A sample taken, waiting for its search.
struct Waiting {
    row: Row,
    found: Option<Found>,
}

/// The samples of one run, in the order they are taken.
pub struct Observer {
    model: Model,
    definition: ClusterDefinition,
    /// Samples taken and not yet finished, the first numbered `first_waiting`.
    waiting: VecDeque<Waiting>,
    first_waiting: u64,
    /// Finished samples not yet taken.
    finished: VecDeque<Observation>,
    /// The search buffers of the simulation's thread.
    own: Box<ClusterSearch>,
    search: Search,
}

/// The cluster search's thread stopped (it panicked): the samples still waiting are lost.
#[derive(Debug, thiserror::Error)]
#[error("the cluster search stopped unexpectedly; the samples it had not finished are lost")]
pub struct SearchFailed;

impl Observer {
    /// An observer of a run of `model` whose clusters follow `definition`; `aside` runs the
    /// cluster search on a thread of its own.
    pub fn new(model: Model, definition: ClusterDefinition, aside: bool) -> std::io::Result<Self> {
        let search = if aside && model == Model::Ggm {
            let (jobs, queue) = sync_channel::<(u64, Snapshot)>(BUFFERS - 2);
            let (done, results) = sync_channel::<Searched>(BUFFERS);
            let thread = std::thread::Builder::new()
                .name("clump clusters".into())
                .spawn(move || {
                    let mut search = ClusterSearch::default();
                    for (number, snapshot) in queue {
                        let found = ClusterRow::measure(&mut search, &snapshot, &definition);
                        if done
                            .send((number, found, search.bytes(), snapshot))
                            .is_err()
                        {
                            return;
                        }
                    }
                })?;
            Search::Aside {
                jobs: Some(jobs),
                results,
                thread: Some(thread),
                free: Vec::new(),
                buffers: 0,
                bytes: 0,
            }
        } else {
            Search::Inline {
                copy: Snapshot::default(),
            }
        };
        Ok(Self {
            model,
            definition,
            waiting: VecDeque::new(),
            first_waiting: 0,
            finished: VecDeque::new(),
            own: Box::default(),
            search,
        })
    }

    /// Takes a sample of `sim` at its present time; `initial_energy` normalises the energy
    /// ratio. Returns once the particles are copied, or searched if no other thread can.
    pub fn sample(&mut self, sim: &AnySimulation, initial_energy: f64) -> Result<(), SearchFailed> {
        let m = sim.measure();
        if self.model == Model::Bam {
            self.finished.push_back(Observation {
                row: row(&m, initial_energy, m.total_mass / m.n_particles as f64),
                clusters: None,
            });
            return Ok(());
        }
        let number = self.first_waiting + self.waiting.len() as u64;
        self.waiting.push_back(Waiting {
            row: row(&m, initial_energy, f64::NAN),
            found: None,
        });
        match &mut self.search {
            Search::Inline { copy } => {
                sim.snapshot_into(copy, false);
                let found = ClusterRow::measure(&mut self.own, copy, &self.definition);
                self.waiting.back_mut().expect("just taken").found = Some(found);
            }
            Search::Aside {
                jobs,
                results,
                free,
                buffers,
                bytes,
                ..
            } => {
                let mut copy = match free.pop() {
                    Some(copy) => copy,
                    None if *buffers < BUFFERS => {
                        *buffers += 1;
                        Snapshot::default()
                    }
                    None => {
                        let searched = results.recv().map_err(|_| SearchFailed)?;
                        take(&mut self.waiting, self.first_waiting, bytes, searched)
                    }
                };
                sim.snapshot_into(&mut copy, false);
                *bytes = (*bytes).max(*buffers * snapshot_bytes(&copy));
                let jobs = jobs
                    .as_ref()
                    .expect("the queue is open until the observer is dropped");
                match jobs.try_send((number, copy)) {
                    Ok(()) => {}
                    Err(TrySendError::Full((_, copy))) => {
                        let found = ClusterRow::measure(&mut self.own, &copy, &self.definition);
                        self.waiting.back_mut().expect("just taken").found = Some(found);
                        free.push(copy);
                    }
                    Err(TrySendError::Disconnected(_)) => return Err(SearchFailed),
                }
            }
        }
        self.collect();
        Ok(())
    }

    /// The samples finished so far, in the order they were taken, without waiting.
    pub fn finished(&mut self) -> impl Iterator<Item = Observation> + '_ {
        self.collect();
        self.finished.drain(..)
    }

    /// Every sample taken so far, waiting for the searches still under way.
    pub fn flush(&mut self) -> Result<Vec<Observation>, SearchFailed> {
        if let Search::Aside {
            results,
            free,
            bytes,
            ..
        } = &mut self.search
        {
            while self.waiting.iter().any(|w| w.found.is_none()) {
                let searched = results.recv().map_err(|_| SearchFailed)?;
                free.push(take(&mut self.waiting, self.first_waiting, bytes, searched));
            }
        }
        self.collect();
        Ok(self.finished.drain(..).collect())
    }

    /// Bytes the copies of the particles and the search buffers take at most.
    pub fn bytes(&self) -> usize {
        self.own.bytes()
            + match &self.search {
                Search::Inline { copy } => snapshot_bytes(copy),
                Search::Aside { bytes, .. } => *bytes,
            }
    }

    /// Moves the samples whose search is done, in order, to the finished ones.
    fn collect(&mut self) {
        if let Search::Aside {
            results,
            free,
            bytes,
            ..
        } = &mut self.search
        {
            while let Ok(searched) = results.try_recv() {
                free.push(take(&mut self.waiting, self.first_waiting, bytes, searched));
            }
        }
        while self.waiting.front().is_some_and(|w| w.found.is_some()) {
            let Waiting { mut row, found } = self.waiting.pop_front().expect("just seen");
            let (stats, clusters) = found.expect("just seen");
            row.mean_mass = stats.mean_mass;
            self.finished.push_back(Observation {
                row,
                clusters: Some(clusters),
            });
            self.first_waiting += 1;
        }
    }
}

impl Drop for Observer {
    fn drop(&mut self) {
        if let Search::Aside { jobs, thread, .. } = &mut self.search {
            // Closing the queue ends the thread after the search in progress.
            jobs.take();
            if let Some(thread) = thread.take() {
                let _ = thread.join();
            }
        }
    }
}

/// Files the thread's results with their sample and returns the copy it searched.
fn take(
    waiting: &mut VecDeque<Waiting>,
    first_waiting: u64,
    bytes: &mut usize,
    (number, found, search_bytes, copy): Searched,
) -> Snapshot {
    waiting[(number - first_waiting) as usize].found = Some(found);
    *bytes = (*bytes).max(search_bytes + BUFFERS * snapshot_bytes(&copy));
    copy
}

fn snapshot_bytes(s: &Snapshot) -> usize {
    s.positions.capacity() * 12
        + s.velocities.capacity() * 12
        + (s.diameters.capacity() + s.masses.capacity()) * 4
}
