//! The engine against exact results and kinetic theory (REFERENCE.md), in every dimension.
//! Tolerances are a few standard errors of the run's own statistics (batch means) plus the
//! stated accuracy of the reference formula.

use clump::sim::vector::norm2;
use clump::sim::{
    CollapseGuard, CollisionRule, Model, SimConfig, Simulation, SystemSize, VelocityDistribution,
};

fn config(model: Model, dim: usize, phi: f64, n: usize, e: f64, seed: u64) -> SimConfig {
    SimConfig::new(
        model,
        dim,
        phi,
        SystemSize::Particles(n),
        e,
        CollapseGuard::default(),
        seed,
        VelocityDistribution::Gaussian,
    )
    .unwrap()
}

fn elastic<const D: usize>(phi: f64, n: usize, seed: u64) -> Simulation<D> {
    Simulation::<D>::new(&config(Model::Ggm, D, phi, n, 1.0, seed)).unwrap()
}

/// Mean and standard error of batch means.
fn mean_and_error(batches: &[f64]) -> (f64, f64) {
    let k = batches.len() as f64;
    let mean = batches.iter().sum::<f64>() / k;
    let var = batches.iter().map(|b| (b - mean).powi(2)).sum::<f64>() / (k - 1.0);
    (mean, (var / k).sqrt())
}

/// Z from the reference equation of state, and its stated accuracy (relative).
fn reference_z(dim: usize, phi: f64) -> (f64, f64) {
    match dim {
        1 => (1.0 / (1.0 - phi), 0.0),
        2 => ((1.0 + phi * phi / 8.0) / (1.0 - phi).powi(2), 0.001),
        _ => (
            (1.0 + phi + phi * phi - phi.powi(3)) / (1.0 - phi).powi(3),
            0.003,
        ),
    }
}

fn temperature<const D: usize>(sim: &Simulation<D>) -> f64 {
    let (mv2, _) = sim.velocity_moments();
    mv2 / (D as f64 * (sim.n_alive() as f64 - 1.0))
}

#[test]
fn elastic_dynamics_conserves_energy_and_momentum_to_round_off() {
    fn check<const D: usize>(phi: f64) {
        let mut sim = elastic::<D>(phi, 3000, 11);
        let e0 = sim.kinetic_energy();
        sim.advance_collisions(100 * 3000).unwrap();
        let drift = (sim.kinetic_energy() - e0).abs() / e0;
        assert!(drift < 1e-11, "{D}D energy drift {drift:e}");
        let p = sim.momentum();
        assert!(norm2(&p).sqrt() < 1e-10, "{D}D momentum {p:?}");
        let overlap = sim.max_overlap();
        assert!(overlap < 1e-9, "{D}D overlap {overlap:e}");
    }
    check::<1>(0.4);
    check::<2>(0.4);
    check::<3>(0.3);
}

/// Virial pressure and collision frequency of the elastic gas against the equation of state.
/// The dilute cases run on cells wider than a diameter (2D φ = 0.1: 1.54σ, 3D φ = 0.05: 1.51σ,
/// from the engine's occupancy rule for elastic gases), where a missed neighbour would show as
/// too few collisions.
#[test]
fn equation_of_state_and_collision_frequency() {
    fn check<const D: usize>(phi: f64) {
        let n = 8000;
        let mut sim = elastic::<D>(phi, n, 5);
        sim.advance_collisions(5 * n as u64).unwrap(); // relax the structure
        let kt = temperature(&sim);
        let m = sim.particles()[0].mass;
        let (mut z_batches, mut omega_batches) = (vec![], vec![]);
        for _ in 0..20 {
            let (t0, w0, c0) = (sim.time(), sim.virial(), sim.counters().collisions);
            sim.advance_collisions(2 * n as u64).unwrap();
            let dt = sim.time() - t0;
            z_batches.push(1.0 + (sim.virial() - w0) / (D as f64 * n as f64 * kt * dt));
            omega_batches.push(2.0 * (sim.counters().collisions - c0) as f64 / (n as f64 * dt));
        }
        let (z, z_err) = mean_and_error(&z_batches);
        let (z_ref, z_acc) = reference_z(D, phi);
        eprintln!("{D}D φ={phi}: Z = {z:.5} ± {z_err:.5} (reference {z_ref:.5})");
        let tolerance = 4.0 * z_err + z_acc * z_ref + 2.0 / n as f64;
        assert!(
            (z - z_ref).abs() < tolerance,
            "{D}D φ={phi}: Z = {z} ± {z_err}, reference {z_ref}"
        );
        let (omega, omega_err) = mean_and_error(&omega_batches);
        let omega_ref = 2.0 * D as f64 * (z_ref - 1.0) * (kt / (std::f64::consts::PI * m)).sqrt();
        eprintln!("{D}D φ={phi}: ω = {omega:.5} ± {omega_err:.5} (reference {omega_ref:.5})");
        let tolerance =
            4.0 * omega_err + (z_acc * z_ref + 2.0 / n as f64) / (z_ref - 1.0) * omega_ref;
        assert!(
            (omega - omega_ref).abs() < tolerance,
            "{D}D φ={phi}: ω = {omega} ± {omega_err}, reference {omega_ref}"
        );
        // Virial and collision frequency are two views of one contact value g(σ).
        assert!(
            z_err / (z - 1.0) < 0.01,
            "{D}D: statistics too poor to test (Z error {z_err})"
        );
    }
    check::<1>(0.3);
    check::<2>(0.3);
    check::<3>(0.3);
    check::<2>(0.1);
    check::<3>(0.05);
}

#[test]
fn velocities_relax_to_maxwell_boltzmann() {
    fn kurtosis<const D: usize>(sim: &Simulation<D>) -> f64 {
        let v: Vec<f64> = sim.particles().iter().flat_map(|p| p.vel).collect();
        let m2 = v.iter().map(|x| x * x).sum::<f64>() / v.len() as f64;
        let m4 = v.iter().map(|x| x.powi(4)).sum::<f64>() / v.len() as f64;
        m4 / (m2 * m2)
    }
    fn check<const D: usize>() {
        let n = 6000;
        let mut config = config(Model::Ggm, D, 0.2, n, 1.0, 3);
        config.velocities = VelocityDistribution::Uniform;
        let mut sim = Simulation::<D>::new(&config).unwrap();
        let k0 = kurtosis(&sim);
        assert!(
            (k0 - 1.8).abs() < 0.1,
            "uniform start has kurtosis 1.8, got {k0}"
        );
        sim.advance_collisions(10 * n as u64).unwrap();
        // The sample kurtosis of n·d Gaussian numbers has standard error √(24 / (n d)).
        let k = kurtosis(&sim);
        let error = (24.0 / (n * D) as f64).sqrt();
        assert!(
            (k - 3.0).abs() < 4.0 * error,
            "{D}D kurtosis {k}, expected 3 ± {error}"
        );
    }
    // In 1D equal masses only exchange velocities, so the distribution never relaxes.
    check::<2>();
    check::<3>();
}

/// Sonine coefficient a2 of the homogeneous cooling state (van Noije & Ernst 1998).
fn sonine_a2(dim: usize, e: f64) -> f64 {
    let d = dim as f64;
    16.0 * (1.0 - e) * (1.0 - 2.0 * e * e)
        / (9.0 + 24.0 * d - e * (41.0 - 8.0 * d) + 30.0 * e * e * (1.0 - e))
}

/// Homogeneous cooling: T = T0 exp[−(1 − e²) C / d] and Haff's law T0 / (1 + t/t0)². The gases
/// are dilute, where molecular chaos holds (at φ = 0.1 velocity correlations already cut the loss
/// per collision by 1–2%, a real effect, not tested here), and the boxes are below the critical
/// size L_c of the shear instability, so the state stays homogeneous. What remains is the
/// non-Gaussian velocity distribution, which changes the loss per collision by about a2/4 and the
/// cooling rate by 3a2/16 (Sonine theory).
#[test]
fn homogeneous_cooling_follows_the_energy_loss_per_collision_and_haffs_law() {
    fn check<const D: usize>(phi: f64, n: usize, seeds: u64) {
        let e = 0.9;
        let m = clump::sim::config::unit_diameter_volume(D);
        let (z, z_acc) = reference_z(D, phi);
        // kT = 1 initially in every run.
        let omega0 = 2.0 * D as f64 * (z - 1.0) / (std::f64::consts::PI * m).sqrt();
        let haff_t0 = 2.0 * D as f64 / ((1.0 - e * e) * omega0);
        let steps = 10;
        let (mut per_collision, mut haff) = (vec![vec![]; steps], vec![vec![]; steps]);
        let mut log_cooling = vec![0.0; steps];
        for seed in 0..seeds {
            let mut sim =
                Simulation::<D>::new(&config(Model::Ggm, D, phi, n, e, 20 + seed)).unwrap();
            for step in 0..steps {
                sim.advance_to(haff_t0 * (step + 1) as f64 / steps as f64)
                    .unwrap();
                let t = temperature(&sim);
                let c = 2.0 * sim.counters().collisions as f64 / n as f64;
                per_collision[step].push(t.ln() + (1.0 - e * e) * c / D as f64);
                haff[step].push(t.ln() + 2.0 * (1.0 + sim.time() / haff_t0).ln());
                log_cooling[step] = 2.0 * (1.0 + sim.time() / haff_t0).ln();
            }
        }
        let a2 = sonine_a2(D, e).abs();
        for step in 0..steps {
            // Deviations of ln T from each law, averaged over runs.
            let (dev, err) = mean_and_error(&per_collision[step]);
            let allowed = 4.0 * err + a2 / 4.0 * log_cooling[step];
            assert!(
                dev.abs() < allowed,
                "{D}D step {step}: ln T off the per-collision law by {dev} ± {err}"
            );
            let (dev, err) = mean_and_error(&haff[step]);
            let allowed = 4.0 * err + (3.0 * a2 / 16.0 + z_acc) * log_cooling[step];
            assert!(
                dev.abs() < allowed,
                "{D}D step {step}: ln T off Haff's law by {dev} ± {err}"
            );
        }
    }
    // L_c ≈ 2π / (n σ √(π(1 − e²))) = 320 in 2D at φ = 0.02 (here L = 313), and
    // 2π / (n σ² √(32π(1 − e²)/15)) = 58 in 3D at φ = 0.05 (here L = 55).
    check::<2>(0.02, 2500, 12);
    check::<3>(0.05, 16_000, 8);
}

/// Ballistic aggregation: mass, volume and momentum are exact invariants, the energy lost is
/// exactly the sum over merges of ½ μ |v_i − v_j|², and no overlap survives.
#[test]
fn aggregation_keeps_its_invariants() {
    fn check<const D: usize>(phi: f64) {
        let n = 5000;
        let mut sim = Simulation::<D>::new(&config(Model::Bam, D, phi, n, 1.0, 4)).unwrap();
        let (mass0, vol0, e0) = (
            sim.total_mass(),
            sim.total_diameter_power(),
            sim.kinetic_energy(),
        );
        let speed_scale: f64 = sim
            .particles()
            .iter()
            .map(|p| p.mass * norm2(&p.vel).sqrt())
            .sum();
        let mut t = 1.0;
        while sim.n_alive() > n / 50 {
            sim.advance_to(t).unwrap();
            t *= 1.5;
            assert!((sim.total_mass() / mass0 - 1.0).abs() < 1e-12);
            assert!((sim.total_diameter_power() / vol0 - 1.0).abs() < 1e-11);
            let p = sim.momentum();
            assert!(
                norm2(&p).sqrt() < 1e-12 * speed_scale,
                "{D}D momentum {p:?}"
            );
            let bookkept = e0 - sim.energy_lost();
            assert!((sim.kinetic_energy() - bookkept).abs() < 1e-9 * e0);
            assert!(
                sim.max_overlap() <= 1e-9,
                "{D}D overlap {}",
                sim.max_overlap()
            );
        }
        assert_eq!(sim.counters().collisions as usize, n - sim.n_alive());
    }
    check::<1>(0.3);
    check::<2>(0.3);
    check::<3>(0.2);
}

#[test]
fn a_merge_that_overlaps_a_third_sphere_swallows_it_at_once() {
    // Two spheres about to touch, with a third just beside the point where they merge: the
    // merged sphere (diameter √2 in 2D) overlaps it and must absorb it in the same instant.
    let p = |x: f64, y: f64, vx: f64| clump::sim::Particle {
        pos: [x, y],
        vel: [vx, 0.0],
        diameter: 1.0,
        mass: 1.0,
    };
    let particles = vec![p(10.0, 10.0, 1.0), p(11.1, 10.0, -1.0), p(10.55, 11.1, 0.0)];
    let mut sim = Simulation::<2>::from_particles(40.0, CollisionRule::Merge, particles).unwrap();
    sim.advance_to(0.1).unwrap();
    assert_eq!(sim.n_alive(), 1);
    assert_eq!(sim.counters().collisions, 2);
    let survivor = sim.particles()[0];
    assert!((survivor.diameter - 3f64.sqrt()).abs() < 1e-12);
    assert!((survivor.mass - 3.0).abs() < 1e-12);
}

/// Runs an elastic system of the given particles and checks that no collision was missed or
/// mistimed: energy kept to round-off, no overlap, every collision at contact.
fn misses_no_collision<const D: usize>(box_len: f64, particles: Vec<clump::sim::Particle<D>>) {
    let elastic = CollisionRule::Restitution {
        e: 1.0,
        guard: CollapseGuard::default(),
    };
    let mut sim = Simulation::<D>::from_particles(box_len, elastic, particles).unwrap();
    let e0 = sim.kinetic_energy();
    sim.advance_collisions(20_000).unwrap();
    let drift = (sim.kinetic_energy() - e0).abs() / e0;
    assert!(drift < 1e-11, "L = {box_len}: energy drift {drift:e}");
    let overlap = sim.max_overlap();
    assert!(overlap < 1e-9, "L = {box_len}: overlap {overlap:e}");
    let worst = sim.counters().worst_contact_error;
    assert!(
        worst < 1e-9,
        "L = {box_len}: a collision {worst:e} off contact"
    );
}

/// `n` unit spheres per side on a cubic lattice filling the box, with scrambled velocities.
fn lattice<const D: usize>(box_len: f64, n: usize) -> Vec<clump::sim::Particle<D>> {
    (0..n.pow(D as u32))
        .map(|index| {
            let mut digits = index;
            let pos = std::array::from_fn(|_| {
                let x = (digits % n) as f64 + 0.5;
                digits /= n;
                x * box_len / n as f64
            });
            let k = index as f64 + 1.0;
            clump::sim::Particle {
                pos,
                vel: std::array::from_fn(|axis| (1.7 * k + axis as f64).sin()),
                diameter: 1.0,
                mass: 1.0,
            }
        })
        .collect()
}

/// Boxes under four cells wide are a single cell, where the nearest image of a pair changes
/// between its collisions (with three cells it did so unseen, and 4 discs in a box of 3.3 met
/// 2.2 diameters apart); a single cell of many discs also runs every scan through several of its
/// fixed-size chunks.
#[test]
fn small_boxes_miss_no_collision() {
    for box_len in [2.5, 3.3, 4.2] {
        misses_no_collision::<2>(box_len, lattice(box_len, 2));
        misses_no_collision::<3>(box_len, lattice(box_len, 2));
    }
    misses_no_collision::<1>(2.5, lattice(2.5, 2));
    misses_no_collision::<2>(3.3, lattice(3.3, 3));
    let mut crowd = vec![clump::sim::Particle {
        pos: [1.0, 1.0],
        vel: [0.1, -0.2],
        diameter: 0.7,
        mass: 5.0,
    }];
    for (k, (a, b)) in (0..12)
        .flat_map(|a| (0..12).map(move |b| (a, b)))
        .enumerate()
    {
        let pos = [(a as f64 + 0.5) / 6.0, (b as f64 + 0.5) / 6.0];
        if (pos[0] - 1.0).hypot(pos[1] - 1.0) > 0.4 {
            let k = k as f64;
            crowd.push(clump::sim::Particle {
                pos,
                vel: [(1.7 * k).sin(), (2.3 * k).cos()],
                diameter: 0.03,
                mass: 1.0,
            });
        }
    }
    assert!(crowd.len() > 2 * 64);
    misses_no_collision::<2>(2.0, crowd);
}

#[test]
fn pairs_collide_across_the_periodic_boundary() {
    fn check<const D: usize>() {
        let box_len = 10.0;
        let mut a = [5.0; D];
        let mut b = [5.0; D];
        a[0] = 0.4;
        b[0] = box_len - 1.2;
        let particles = vec![
            clump::sim::Particle {
                pos: a,
                vel: {
                    let mut v = [0.0; D];
                    v[0] = -1.0;
                    v
                },
                diameter: 1.0,
                mass: 1.0,
            },
            clump::sim::Particle {
                pos: b,
                vel: {
                    let mut v = [0.0; D];
                    v[0] = 1.0;
                    v
                },
                diameter: 1.0,
                mass: 1.0,
            },
        ];
        let elastic = CollisionRule::Restitution {
            e: 1.0,
            guard: CollapseGuard::default(),
        };
        let mut sim = Simulation::<D>::from_particles(box_len, elastic, particles).unwrap();
        // Separation across the edge 0.4 + 1.2 = 1.6; closing at 2 → contact after 0.3.
        sim.advance_to(0.2999).unwrap();
        assert_eq!(sim.counters().collisions, 0);
        sim.advance_to(0.3001).unwrap();
        assert_eq!(sim.counters().collisions, 1, "{D}D");
        // They bounced back: the one just right of the edge now moves right.
        for p in sim.particles() {
            let expected = if p.pos[0] < 0.5 * box_len { 1.0 } else { -1.0 };
            assert!((p.vel[0] - expected).abs() < 1e-12, "{D}D: {p:?}");
        }
    }
    check::<1>();
    check::<2>();
    check::<3>();
}

/// 1D aggregation is exactly solvable: E ~ t^(−2/3) (Frachebourg 1999). The local slope of
/// ln E against ln t, averaged over independent runs, approaches 2/3 once the mean mass is large.
#[test]
fn one_dimensional_aggregation_has_exponent_two_thirds() {
    let n = 200_000;
    let slopes: Vec<f64> = (0..6)
        .map(|seed| {
            let mut sim =
                Simulation::<1>::new(&config(Model::Bam, 1, 0.3, n, 1.0, 100 + seed)).unwrap();
            let e0 = sim.kinetic_energy();
            let mut points = vec![];
            let mut t = 1.0;
            // Fit where the mean mass grows from 30 to 1000 initial masses.
            while sim.n_alive() > n / 1000 {
                sim.advance_to(t).unwrap();
                let mean_mass = n as f64 / sim.n_alive() as f64;
                if mean_mass > 30.0 {
                    points.push((t.ln(), (sim.kinetic_energy() / e0).ln()));
                }
                t *= 1.2;
            }
            let k = points.len() as f64;
            let (sx, sy) = points
                .iter()
                .fold((0.0, 0.0), |(a, b), p| (a + p.0, b + p.1));
            let (mx, my) = (sx / k, sy / k);
            let sxy: f64 = points.iter().map(|p| (p.0 - mx) * (p.1 - my)).sum();
            let sxx: f64 = points.iter().map(|p| (p.0 - mx).powi(2)).sum();
            -sxy / sxx
        })
        .collect();
    let (theta, err) = mean_and_error(&slopes);
    eprintln!("1D BAM: θ = {theta:.4} ± {err:.4}");
    assert!(
        (theta - 2.0 / 3.0).abs() < 4.0 * err + 0.02,
        "1D BAM θ = {theta} ± {err} (runs {slopes:?})"
    );
}

/// The long-run watchdog: 10⁸ elastic collisions keep the energy to 10⁻⁹ and no pair ever
/// collides more than 10⁻⁹ σ off contact. About five minutes: `cargo test --release -- --ignored`.
#[test]
#[ignore]
fn a_hundred_million_elastic_collisions_stay_exact() {
    let mut sim = elastic::<3>(0.3, 100_000, 17);
    let e0 = sim.kinetic_energy();
    for _ in 0..100 {
        sim.advance_collisions(1_000_000).unwrap();
        let drift = (sim.kinetic_energy() / e0 - 1.0).abs();
        assert!(
            drift < 1e-9,
            "energy drift {drift:e} after {} collisions",
            sim.counters().collisions
        );
        let worst = sim.counters().worst_contact_error;
        assert!(worst < 1e-9, "a collision {worst:e} off contact");
    }
    assert!(sim.max_overlap() < 1e-9);
}
