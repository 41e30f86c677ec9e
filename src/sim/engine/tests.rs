//! The engine's unit tests: its storage edits and states it must refuse or stop at.

/// Every element lands where its destination says, with cycles of one, two and three, and
/// the destinations are left as the identity.
#[test]
fn permute_puts_each_element_at_its_destination() {
    let destination = [3u32, 0, 4, 1, 2, 5, 7, 6];
    let mut items: Vec<u32> = (0..8).collect();
    let mut scratch = destination;
    super::storage::permute(&mut scratch, |i, j| items.swap(i, j));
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
    super::storage::keep_alive(
        &mut items,
        &[true, false, true, true, false, false, false, false],
    );
    super::storage::free_unused_room(&mut items);
    assert_eq!(items, [0, 2, 3]);
    assert_eq!(items.capacity(), 8);
    super::storage::keep_alive(&mut items, &[true, false, true]);
    super::storage::free_unused_room(&mut items);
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

/// A checkpoint's numbers that the engine would trust and fail on are refused: a position
/// that is not a number (found by fuzzing checkpoints: the merge then looked for the sphere
/// in a cell it was never in), an infinite speed, a time after the state's, a particle
/// predicted to collide with itself or with a count of its partner's collisions from the
/// future, a collision time that is not a number, a zero diameter; the stale mark of
/// re-sorting is kept.
#[test]
fn a_state_with_numbers_out_of_range_is_refused() {
    use super::{Body, CollisionRule, PerParticle, Simulation};
    // The checks' verdict on a state one merge into a run, after `damage` to a live
    // particle `i` and another `j`.
    let verdict = |damage: &dyn Fn(&mut Simulation<1>, usize, usize)| {
        let sim = Simulation::from_particles(20.0, CollisionRule::Merge, row(|_| 1.0, |_| 1.0));
        let mut sim = sim.unwrap();
        sim.advance_collisions(1).unwrap();
        assert!(sim.validate().is_ok());
        let mut live = (0..8).filter(|&k| sim.alive[k]);
        let (i, j) = (live.next().unwrap(), live.next().unwrap());
        damage(&mut sim, i, j);
        sim.validate()
    };
    let refused = |why: &str| Err(why.to_string());
    let out_of_range = refused("a particle's position, velocity or time is out of range");
    for damage in [
        |b: &mut Body<1>| b.pos[0] = f64::NAN,
        |b: &mut Body<1>| b.pos[0] = 1e6,
        |b: &mut Body<1>| b.vel[0] = f64::INFINITY,
        |b: &mut Body<1>| b.time = 1e9,
    ] {
        assert_eq!(
            verdict(&|sim, i, _| damage(&mut sim.bodies[i])),
            out_of_range
        );
    }
    // Found by fuzzing too: a prediction with a finite time whose partner is the particle
    // itself, which the merge took for a pair and removed from its cell twice.
    let itself = |sim: &mut Simulation<1>, i: usize| {
        sim.predictions[i].partner = i as u32;
        sim.predictions[i].collision_time = sim.time + 1.0;
    };
    assert_eq!(
        verdict(&|sim, i, _| itself(sim, i)),
        refused("a prediction has a particle collide with itself")
    );
    // Re-sorting marks a prediction whose partner merged away so: stale for ever, and kept.
    assert_eq!(
        verdict(&|sim, i, _| {
            itself(sim, i);
            sim.predictions[i].partner_count = super::STALE;
            sim.queue.update(i, sim.time + 1.0);
        }),
        Ok(())
    );
    // A collision time that is not a number, which the step read as a collision.
    assert_eq!(
        verdict(&|sim, i, _| sim.predictions[i].collision_time = f64::NAN),
        refused("a prediction's time is not a number")
    );
    // And one whose count of its partner's collisions was ahead of the partner's own, so that
    // it came true when the partner merged away, and the merge took a sphere no longer there.
    assert_eq!(
        verdict(&|sim, i, j| {
            sim.predictions[i].partner = j as u32;
            sim.predictions[i].partner_count = sim.bodies[j].count + 1;
            sim.predictions[i].collision_time = sim.time + 1.0;
        }),
        refused("a prediction counts more collisions of its partner than it has")
    );
    assert_eq!(
        verdict(&|sim, i, _| {
            if let PerParticle::Each(d) = &mut sim.diameter {
                d[i] = 0.0;
            }
        }),
        refused("a particle's mass or diameter is out of range")
    );
}
