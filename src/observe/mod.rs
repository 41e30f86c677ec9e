//! Observables computed from the state: energies, masses, clusters.
pub mod clusters;
