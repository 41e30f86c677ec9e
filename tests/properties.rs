//! Property tests: the collision kernels on random inputs, and the checkpoint reader on random
//! and damaged bytes.

use clump::io::checkpoint;
use clump::run::preset::{KEYS, Preset};
use clump::sim::collide::{bounce, contact_time, merge};
use clump::sim::vector::{add_scaled, dot, norm2};
use clump::sim::{
    AnySimulation, CollapseGuard, Model, SimConfig, SystemSize, VelocityDistribution,
};
use proptest::prelude::*;

fn vec3() -> impl Strategy<Value = [f64; 3]> {
    prop::array::uniform3(-5.0..5.0f64)
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(2000))]

    /// A predicted contact is at the contact distance, never in the past, and no earlier
    /// contact exists; a pair predicted never to touch stays apart.
    #[test]
    fn contact_times_are_exact(dr in vec3(), dv in vec3(), contact in 0.1..3.0f64) {
        prop_assume!(norm2(&dr) > contact * contact * (1.0 + 1e-6));
        let t = contact_time(&dr, &dv, contact);
        prop_assert!(t >= 0.0);
        let distance2 = |s: f64| norm2(&add_scaled(&dr, s, &dv));
        if t.is_finite() {
            prop_assert!((distance2(t).sqrt() / contact - 1.0).abs() < 1e-9);
            for k in 1..10 {
                prop_assert!(distance2(t * k as f64 / 10.0) > contact * contact * (1.0 - 1e-12));
            }
        } else {
            // Closest approach of the straight-line motion, for t ≥ 0.
            let s = (-dot(&dr, &dv) / norm2(&dv).max(1e-300)).max(0.0);
            prop_assert!(distance2(s) >= contact * contact * (1.0 - 1e-9));
        }
    }

    #[test]
    fn restitution_conserves_momentum_and_books_its_loss(
        dir in vec3(), vi in vec3(), vj in vec3(), mi in 0.1..10.0f64, mj in 0.1..10.0f64, e in 0.01..1.0f64,
    ) {
        prop_assume!(norm2(&dir) > 1e-3);
        let scale = 1.0 / norm2(&dir).sqrt();
        let dr = dir.map(|x| x * scale);
        let dv: [f64; 3] = std::array::from_fn(|k| vj[k] - vi[k]);
        let b = bounce(&dr, &dv, mi, mj, e);
        let (vi2, vj2) = (add_scaled(&vi, 1.0, &b.dv_i), add_scaled(&vj, 1.0, &b.dv_j));
        let size = 1.0 + mi * norm2(&vi).sqrt() + mj * norm2(&vj).sqrt();
        for k in 0..3 {
            prop_assert!((mi * vi[k] + mj * vj[k] - mi * vi2[k] - mj * vj2[k]).abs() < 1e-12 * size);
        }
        let ke = |m: f64, v: &[f64; 3]| 0.5 * m * norm2(v);
        let lost = ke(mi, &vi) + ke(mj, &vj) - ke(mi, &vi2) - ke(mj, &vj2);
        prop_assert!((lost - b.energy_loss).abs() < 1e-10 * size * size);
        prop_assert!(b.energy_loss >= 0.0);
    }

    #[test]
    fn merges_conserve_mass_momentum_and_volume(
        dr in vec3(), vi in vec3(), vj in vec3(), si in 0.1..5.0f64, sj in 0.1..5.0f64,
    ) {
        let (mi, mj) = (si.powi(3), sj.powi(3));
        let m = merge(&dr, &vi, &vj, mi, mj, si, sj);
        prop_assert!((m.mass - mi - mj).abs() < 1e-12 * m.mass);
        prop_assert!((m.diameter.powi(3) - si.powi(3) - sj.powi(3)).abs() < 1e-12 * m.mass);
        for k in 0..3 {
            let p = mi * vi[k] + mj * vj[k];
            prop_assert!((m.mass * m.velocity[k] - p).abs() < 1e-12 * (1.0 + m.mass * 10.0));
            // The centre of mass does not move.
            prop_assert!((m.mass * m.offset_from_i[k] - mj * dr[k]).abs() < 1e-12 * m.mass * 10.0);
        }
        prop_assert!(m.energy_loss >= 0.0);
    }

    /// Arbitrary text never makes the preset parser panic.
    #[test]
    fn random_presets_are_refused_without_panic(text in "(?s).{0,300}") {
        let _ = Preset::parse(&text, "fuzz.toml");
    }

    /// Presets built from plausible keys with arbitrary values: accepted or refused, never a
    /// panic.
    #[test]
    fn plausible_presets_never_panic(
        keys in prop::collection::vec(prop::sample::select(KEYS.to_vec()), 0..8),
        values in prop::collection::vec(prop::sample::select(vec!["1", "-3", "0.5", "nan", "inf", "\"bam\"", "\"ggm\"", "1e400", "[1]", "true", "\"mass\""]), 8),
    ) {
        let text: String = keys.iter().zip(&values).map(|(k, v)| format!("{k} = {v}\n")).collect();
        let _ = Preset::parse(&text, "fuzz.toml");
    }

    /// Arbitrary bytes never make the checkpoint reader panic.
    #[test]
    fn random_bytes_are_refused_without_panic(bytes in prop::collection::vec(any::<u8>(), 0..512)) {
        let _ = checkpoint::decode::<AnySimulation>(&bytes, "fuzz");
        let mut with_magic = b"CLUMPCKP".to_vec();
        with_magic.extend_from_slice(&bytes);
        let _ = checkpoint::decode::<AnySimulation>(&with_magic, "fuzz");
    }
}

/// Damage inside an otherwise valid payload (with the checksum recomputed, so that the decoder
/// itself is exercised): decoding and validation may refuse it but never panic.
#[test]
fn damaged_engine_states_are_refused_without_panic() {
    let config = SimConfig::new(
        Model::Bam,
        2,
        0.3,
        SystemSize::Particles(40),
        1.0,
        CollapseGuard::default(),
        3,
        VelocityDistribution::Gaussian,
    )
    .unwrap();
    let mut sim = AnySimulation::new(&config).unwrap();
    sim.advance_to(0.5).unwrap();
    let payload = postcard::to_allocvec(&sim).unwrap();
    let back: AnySimulation = postcard::from_bytes(&payload).unwrap();
    assert!(back.validate().is_ok());
    let mut runner = proptest::test_runner::TestRunner::new(ProptestConfig::with_cases(3000));
    runner
        .run(
            &(0..payload.len(), any::<u8>(), 0..4usize),
            |(at, value, extra)| {
                let mut damaged = payload.clone();
                damaged[at] = value;
                damaged.truncate(damaged.len() - extra);
                if let Ok(state) = postcard::from_bytes::<AnySimulation>(&damaged) {
                    let _ = state.validate();
                }
                Ok(())
            },
        )
        .unwrap();
}
