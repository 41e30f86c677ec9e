//! A run's samples, taken on the simulation's thread at the cost of a copy and measured aside.
//!
//! A sample's row (energy, temperature, v_rms, virial) is O(N) arithmetic the engine does at
//! once; the granular gas's mean cluster mass and the variants of `clusters.csv` need the
//! cluster search, which costs more than the events between two late samples. So the engine
//! copies the particles (positions, diameters and masses: 20 bytes each) into one of
//! [`BUFFERS`] recycled buffers and goes on, while a thread of the observer's own searches
//! them. The results come back in the order the samples were taken, and are the same digits as
//! a search on the simulation's thread: the search is the same function on the same copy.
//!
//! With fewer buffers free than samples due, the simulation waits for the search: memory stays
//! at [`BUFFERS`] copies however far the engine runs ahead. Where every core already runs a
//! simulation (an ensemble of as many runs as cores), a thread per run would only take turns
//! with the engines, and the observer searches inline instead.

use std::collections::VecDeque;
use std::sync::mpsc::{Receiver, SyncSender, sync_channel};
use std::thread::JoinHandle;

use super::clusters::{ClusterSearch, ClusterStats};
use super::sensitivity::ClusterRow;
use super::{ClusterDefinition, Row, row};
use crate::sim::{AnySimulation, Model};
use crate::snapshot::Snapshot;

/// Copies of the particles in use at once: one being searched, one being filled.
pub const BUFFERS: usize = 2;

/// A finished sample: its row of `timeseries.csv` and, for the granular gas, of `clusters.csv`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Observation {
    pub row: Row,
    pub clusters: Option<ClusterRow>,
}

/// What a search returns: its results and the buffer, for the next sample.
type Searched = (ClusterStats, ClusterRow, Snapshot);

/// Where the cluster search runs.
enum Search {
    /// On the simulation's thread, at the sample.
    Inline {
        search: Box<ClusterSearch>,
        copy: Snapshot,
        done: VecDeque<(ClusterStats, ClusterRow)>,
    },
    /// On a thread of its own.
    Aside {
        jobs: Option<SyncSender<Snapshot>>,
        results: Receiver<Searched>,
        thread: Option<JoinHandle<()>>,
        /// Buffers back from the search, and how many exist.
        free: Vec<Snapshot>,
        buffers: usize,
        /// Bytes the buffers took at their largest.
        bytes: usize,
    },
}

/// The samples of one run, in the order they are taken.
pub struct Observer {
    model: Model,
    definition: ClusterDefinition,
    /// Rows whose mean cluster mass is still being searched for (granular gas only).
    waiting: VecDeque<Row>,
    /// Finished samples not yet taken.
    finished: VecDeque<Observation>,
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
            let (jobs, queue) = sync_channel::<Snapshot>(BUFFERS - 2);
            let (done, results) = sync_channel::<Searched>(BUFFERS);
            let thread = std::thread::Builder::new()
                .name("clump clusters".into())
                .spawn(move || {
                    let mut search = ClusterSearch::default();
                    for snapshot in queue {
                        let (stats, row) = ClusterRow::measure(&mut search, &snapshot, &definition);
                        if done.send((stats, row, snapshot)).is_err() {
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
                search: Box::default(),
                copy: Snapshot::default(),
                done: VecDeque::new(),
            }
        };
        Ok(Self {
            model,
            definition,
            waiting: VecDeque::new(),
            finished: VecDeque::new(),
            search,
        })
    }

    /// Takes a sample of `sim` at its present time; `initial_energy` normalises the energy
    /// ratio. Returns once the particles are copied, or searched if the search runs inline.
    pub fn sample(&mut self, sim: &AnySimulation, initial_energy: f64) -> Result<(), SearchFailed> {
        let m = sim.measure();
        if self.model == Model::Bam {
            self.finished.push_back(Observation {
                row: row(&m, initial_energy, m.total_mass / m.n_particles as f64),
                clusters: None,
            });
            return Ok(());
        }
        self.waiting.push_back(row(&m, initial_energy, f64::NAN));
        match &mut self.search {
            Search::Inline { search, copy, done } => {
                sim.snapshot_into(copy, false);
                done.push_back(ClusterRow::measure(search, copy, &self.definition));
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
                        let (stats, row, copy) = results.recv().map_err(|_| SearchFailed)?;
                        complete(&mut self.waiting, &mut self.finished, stats, row);
                        copy
                    }
                };
                sim.snapshot_into(&mut copy, false);
                *bytes = (*bytes).max(*buffers * snapshot_bytes(&copy));
                let sent = jobs.as_ref().is_some_and(|jobs| jobs.send(copy).is_ok());
                if !sent {
                    return Err(SearchFailed);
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
        if let Search::Aside { results, free, .. } = &mut self.search {
            while !self.waiting.is_empty() {
                let (stats, row, copy) = results.recv().map_err(|_| SearchFailed)?;
                complete(&mut self.waiting, &mut self.finished, stats, row);
                free.push(copy);
            }
        }
        self.collect();
        Ok(self.finished.drain(..).collect())
    }

    /// Bytes the copies of the particles take at most.
    pub fn bytes(&self) -> usize {
        match &self.search {
            Search::Inline { copy, .. } => snapshot_bytes(copy),
            Search::Aside { bytes, .. } => *bytes,
        }
    }

    /// Moves the searches that are done to the finished samples.
    fn collect(&mut self) {
        match &mut self.search {
            Search::Inline { done, .. } => {
                while let Some((stats, row)) = done.pop_front() {
                    complete(&mut self.waiting, &mut self.finished, stats, row);
                }
            }
            Search::Aside { results, free, .. } => {
                while let Ok((stats, row, copy)) = results.try_recv() {
                    complete(&mut self.waiting, &mut self.finished, stats, row);
                    free.push(copy);
                }
            }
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

/// Completes the oldest waiting row with its search's results.
fn complete(
    waiting: &mut VecDeque<Row>,
    finished: &mut VecDeque<Observation>,
    stats: ClusterStats,
    clusters: ClusterRow,
) {
    let mut row = waiting
        .pop_front()
        .expect("every search answers a waiting sample");
    row.mean_mass = stats.mean_mass;
    finished.push_back(Observation {
        row,
        clusters: Some(clusters),
    });
}

fn snapshot_bytes(s: &Snapshot) -> usize {
    s.positions.capacity() * 12
        + s.velocities.capacity() * 12
        + (s.diameters.capacity() + s.masses.capacity()) * 4
}
