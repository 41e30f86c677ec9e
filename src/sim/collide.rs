//! Collision kernels: when two spheres touch, and what a collision does to them. Pure functions
//! of the pair, shared by every dimension and tested on hand-made cases.

use super::vector::{Vector, add_scaled, dot, norm2};

/// Time until two spheres at separation `dr = r_j − r_i`, with relative velocity `dv = v_j − v_i`,
/// come to the contact distance `contact`; infinity if they never do. A pair that already
/// overlaps (by round-off) and still approaches collides at once (time 0), so that round-off can
/// never let one sphere pass through another.
#[inline(always)]
pub fn contact_time<const D: usize>(dr: &Vector<D>, dv: &Vector<D>, contact: f64) -> f64 {
    // With no horizon the bound never cuts: the same branches, the same root.
    contact_time_before(dr, dv, contact, f64::INFINITY)
}

/// Like [`contact_time`], but any time not below `horizon` may come back as infinity: the
/// prediction only wants the earliest contact, and `horizon` is the earliest found so far.
///
/// For an approaching pair (b < 0) apart (c > 0), a > 0 and so the discriminant b² − ac is below
/// b²: √disc − b < −2b, and the contact time c / (√disc − b) exceeds c / (−2b). When that lower
/// bound already reaches the horizon the pair cannot be the earliest, and the square root and
/// division are skipped. (The bound needs no square root, only one multiplication.)
#[inline(always)]
pub fn contact_time_before<const D: usize>(
    dr: &Vector<D>,
    dv: &Vector<D>,
    contact: f64,
    horizon: f64,
) -> f64 {
    let (a, b, c) = contact_quadratic(dr, dv, contact);
    if b >= 0.0 {
        return f64::INFINITY;
    }
    if c <= 0.0 {
        return 0.0;
    }
    if c >= -2.0 * b * horizon {
        return f64::INFINITY;
    }
    let discriminant = b * b - a * c;
    if discriminant <= 0.0 {
        return f64::INFINITY;
    }
    // The root c / (−b + √disc) equals (−b − √disc)/a but loses no digits when a·c ≪ b².
    c / (discriminant.sqrt() - b)
}

/// Whether [`contact_time_before`] can return a time below `horizon` (true for every pair that
/// can, and for some that cannot): approaching, on course to touch, and not ruled out by the
/// bound. Without branches, so that a scan over many neighbours, most of them receding or
/// passing by at random, mispredicts nothing; the few pairs it lets through get the exact time.
#[inline(always)]
pub fn may_touch_before<const D: usize>(
    dr: &Vector<D>,
    dv: &Vector<D>,
    contact: f64,
    horizon: f64,
) -> bool {
    let (a, b, c) = contact_quadratic(dr, dv, contact);
    (b < 0.0) & (c < -2.0 * b * horizon) & (b * b - a * c > 0.0)
}

/// The contact condition |dr + t dv|² = contact² as a t² + 2b t + c = 0: (a, b, c). One function
/// for [`contact_time_before`] and its filter [`may_touch_before`], so that both decide on the
/// same numbers, bit for bit.
#[inline(always)]
fn contact_quadratic<const D: usize>(
    dr: &Vector<D>,
    dv: &Vector<D>,
    contact: f64,
) -> (f64, f64, f64) {
    (norm2(dv), dot(dr, dv), norm2(dr) - contact * contact)
}

/// How a contact changes the pair: the model's collision rule.
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
pub enum CollisionRule {
    /// Granular gas: normal restitution `e`, with a guard against inelastic collapse.
    Restitution { e: f64, guard: CollapseGuard },
    /// Ballistic aggregation: spheres merge on contact.
    Merge,
}

/// Remedies for inelastic collapse (REFERENCE.md). A collision is elastic if either particle
/// collided less than `tc` before (the TC model of Luding & McNamara), or if the normal relative
/// speed is below `elastic_below`. Zero switches either off.
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct CollapseGuard {
    pub tc: f64,
    pub elastic_below: f64,
}

impl Default for CollapseGuard {
    fn default() -> Self {
        Self {
            tc: 1e-5,
            elastic_below: 0.0,
        }
    }
}

impl CollapseGuard {
    pub fn effective_restitution(&self, e: f64, since_last: f64, normal_speed: f64) -> f64 {
        if since_last < self.tc || normal_speed < self.elastic_below {
            1.0
        } else {
            e
        }
    }
}

/// Velocity changes of a restitutive collision and the energy and virial bookkeeping.
#[derive(Clone, Copy, Debug)]
pub struct Bounce<const D: usize> {
    pub dv_i: Vector<D>,
    pub dv_j: Vector<D>,
    /// Kinetic energy lost, ½ μ (1 − e²) g_n².
    pub energy_loss: f64,
    /// r_ij · Δp_i, with r_ij = r_i − r_j at contact.
    pub virial: f64,
}

/// Normal restitution for spheres of masses `m_i`, `m_j` touching at `dr = r_j − r_i` (|dr| is
/// the contact distance) with `dv = v_j − v_i`; for equal masses this is the paper's
/// Eqs. (velo_ipart)–(velo_jpart).
#[inline(always)]
pub fn bounce<const D: usize>(
    dr: &Vector<D>,
    dv: &Vector<D>,
    m_i: f64,
    m_j: f64,
    e: f64,
) -> Bounce<D> {
    let distance2 = norm2(dr);
    // g_n |dr|: the normal relative velocity times the distance, negative when approaching.
    let b = dot(dr, dv);
    let mu = m_i * m_j / (m_i + m_j);
    // Impulse on i is (1 + e) μ g_n n̂ = J dr with J below.
    let j = (1.0 + e) * mu * b / distance2;
    let dv_i: Vector<D> = std::array::from_fn(|k| j / m_i * dr[k]);
    let dv_j: Vector<D> = std::array::from_fn(|k| -j / m_j * dr[k]);
    Bounce {
        dv_i,
        dv_j,
        energy_loss: 0.5 * mu * (1.0 - e * e) * b * b / distance2,
        virial: -j * distance2,
    }
}

/// The sphere that two merging spheres become.
#[derive(Clone, Copy, Debug)]
pub struct Merged<const D: usize> {
    /// Centre of mass relative to the centre of sphere i.
    pub offset_from_i: Vector<D>,
    pub velocity: Vector<D>,
    pub mass: f64,
    pub diameter: f64,
    pub energy_loss: f64,
    pub virial: f64,
}

/// Ballistic aggregation: mass and momentum conserved, centre of mass kept, and the new diameter
/// (σ_i^d + σ_j^d)^(1/d), so that volume is conserved too.
#[inline]
#[allow(clippy::too_many_arguments)]
pub fn merge<const D: usize>(
    dr: &Vector<D>,
    v_i: &Vector<D>,
    v_j: &Vector<D>,
    m_i: f64,
    m_j: f64,
    sigma_i: f64,
    sigma_j: f64,
) -> Merged<D> {
    let mass = m_i + m_j;
    let velocity = std::array::from_fn(|k| (m_i * v_i[k] + m_j * v_j[k]) / mass);
    let dv: Vector<D> = std::array::from_fn(|k| v_j[k] - v_i[k]);
    let mu = m_i * m_j / mass;
    let diameter = match D {
        1 => sigma_i + sigma_j,
        2 => sigma_i.hypot(sigma_j),
        _ => (sigma_i.powi(D as i32) + sigma_j.powi(D as i32)).powf(1.0 / D as f64),
    };
    Merged {
        offset_from_i: add_scaled(&[0.0; D], m_j / mass, dr),
        velocity,
        mass,
        diameter,
        energy_loss: 0.5 * mu * norm2(&dv),
        virial: -mu * dot(dr, &dv),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn close(a: f64, b: f64) -> bool {
        (a - b).abs() <= 1e-12 * (1.0 + a.abs().max(b.abs()))
    }

    #[test]
    fn head_on_contact_time() {
        // Centres 3 apart, closing at 2: touch (distance 1) after 1.
        assert!(close(contact_time(&[3.0, 0.0], &[-2.0, 0.0], 1.0), 1.0));
    }

    #[test]
    fn receding_or_missing_pairs_never_touch() {
        assert_eq!(contact_time(&[3.0, 0.0], &[2.0, 0.0], 1.0), f64::INFINITY);
        // Impact parameter 1.5 > contact distance 1: a miss.
        assert_eq!(contact_time(&[3.0, 1.5], &[-1.0, 0.0], 1.0), f64::INFINITY);
    }

    #[test]
    fn grazing_contact_time() {
        // Impact parameter 0.6, contact 1: touch when x = 0.8, i.e. after travelling 2.2.
        assert!(close(
            contact_time(&[3.0, 0.6, 0.0], &[-1.0, 0.0, 0.0], 1.0),
            2.2
        ));
    }

    #[test]
    fn different_sizes_use_the_mean_diameter() {
        // σ_i = 1, σ_j = 3: contact at 2. Start 5 apart at relative speed 1.5 → t = 2.
        assert!(close(contact_time(&[0.0, 5.0], &[0.0, -1.5], 2.0), 2.0));
    }

    #[test]
    fn overlapping_and_approaching_collides_now() {
        assert_eq!(contact_time(&[0.999, 0.0], &[-1.0, 0.0], 1.0), 0.0);
        assert_eq!(contact_time(&[0.999, 0.0], &[1.0, 0.0], 1.0), f64::INFINITY);
    }

    proptest::proptest! {
        #[test]
        fn the_filter_lets_through_every_pair_that_touches_before_the_horizon(
            dr in proptest::array::uniform3(-3.0f64..3.0),
            dv in proptest::array::uniform3(-3.0f64..3.0),
            contact in 0.1f64..2.0,
            horizon in proptest::prop_oneof![0.0f64..5.0, proptest::strategy::Just(f64::INFINITY)],
        ) {
            if contact_time_before(&dr, &dv, contact, horizon) < horizon {
                proptest::prop_assert!(may_touch_before(&dr, &dv, contact, horizon));
            }
        }
    }

    #[test]
    fn the_filter_rejects_receding_and_missing_pairs_and_keeps_overlaps() {
        assert!(!may_touch_before(
            &[3.0, 0.0],
            &[2.0, 0.0],
            1.0,
            f64::INFINITY
        ));
        assert!(!may_touch_before(
            &[3.0, 1.5],
            &[-1.0, 0.0],
            1.0,
            f64::INFINITY
        ));
        // Would touch at t = 1, but not before the horizon 0.1 (bound: c / −2b = 8 / 12).
        assert!(!may_touch_before(&[3.0, 0.0], &[-2.0, 0.0], 1.0, 0.1));
        assert!(may_touch_before(&[3.0, 0.0], &[-2.0, 0.0], 1.0, 2.0));
        assert!(may_touch_before(&[0.999, 0.0], &[-1.0, 0.0], 1.0, 0.5));
    }

    #[test]
    fn elastic_head_on_equal_masses_swap_velocities() {
        let (vi, vj) = ([1.0, 0.0], [-0.5, 0.0]);
        let dv = [vj[0] - vi[0], vj[1] - vi[1]];
        let b = bounce(&[1.0, 0.0], &dv, 2.0, 2.0, 1.0);
        assert!(close(vi[0] + b.dv_i[0], -0.5));
        assert!(close(vj[0] + b.dv_j[0], 1.0));
        assert_eq!(b.energy_loss, 0.0);
        // Virial of an elastic equal-mass collision: σ m |g_n|.
        assert!(close(b.virial, 1.0 * 2.0 * 1.5));
    }

    #[test]
    fn inelastic_collision_conserves_momentum_and_loses_the_stated_energy() {
        let (vi, vj) = ([0.3, -0.2, 0.5], [-0.7, 0.4, 0.1]);
        let dr = [0.6, 0.64, 0.48]; // |dr| = 1
        let (mi, mj, e) = (1.0, 2.5, 0.7);
        let dv = [vj[0] - vi[0], vj[1] - vi[1], vj[2] - vi[2]];
        let b = bounce(&dr, &dv, mi, mj, e);
        let ke = |v: &[f64; 3], m: f64| 0.5 * m * norm2(v);
        let vi2 = add_scaled(&vi, 1.0, &b.dv_i);
        let vj2 = add_scaled(&vj, 1.0, &b.dv_j);
        for k in 0..3 {
            assert!(close(mi * vi[k] + mj * vj[k], mi * vi2[k] + mj * vj2[k]));
        }
        let lost = ke(&vi, mi) + ke(&vj, mj) - ke(&vi2, mi) - ke(&vj2, mj);
        assert!(close(lost, b.energy_loss));
        // The normal relative velocity reverses and shrinks by e.
        let gn_before = dot(&dr, &dv);
        let gn_after = dot(&dr, &std::array::from_fn(|k| vj2[k] - vi2[k]));
        assert!(close(gn_after, -e * gn_before));
    }

    #[test]
    fn merge_conserves_mass_momentum_volume_and_centre_of_mass() {
        let (vi, vj) = ([1.0, 2.0, -1.0], [0.5, -1.0, 3.0]);
        let (si, sj) = (1.0, 2.0);
        let (mi, mj) = (si * si * si, sj * sj * sj);
        let dr = [1.5, 0.0, 0.0];
        let m = merge(&dr, &vi, &vj, mi, mj, si, sj);
        assert!(close(m.mass, 9.0));
        assert!(close(m.diameter.powi(3), 9.0));
        for k in 0..3 {
            assert!(close(m.mass * m.velocity[k], mi * vi[k] + mj * vj[k]));
        }
        assert!(close(m.offset_from_i[0], 1.5 * 8.0 / 9.0));
        let ke_before = 0.5 * mi * norm2(&vi) + 0.5 * mj * norm2(&vj);
        let ke_after = 0.5 * m.mass * norm2(&m.velocity);
        assert!(close(ke_before - ke_after, m.energy_loss));
    }

    #[test]
    fn merged_rods_fill_their_parents_length() {
        let m = merge(&[1.5], &[1.0], &[-1.0], 1.0, 2.0, 1.0, 2.0);
        assert_eq!(m.diameter, 3.0);
        // Union of [−0.5, 0.5] and [0.5, 2.5] is centred at 1.0.
        assert!(close(m.offset_from_i[0], 1.0));
    }

    #[test]
    fn tc_model_makes_rapid_repeat_collisions_elastic() {
        let guard = CollapseGuard {
            tc: 1e-3,
            elastic_below: 0.0,
        };
        assert_eq!(guard.effective_restitution(0.5, 1e-4, 1.0), 1.0);
        assert_eq!(guard.effective_restitution(0.5, 1e-2, 1.0), 0.5);
        let cutoff = CollapseGuard {
            tc: 0.0,
            elastic_below: 1e-3,
        };
        assert_eq!(cutoff.effective_restitution(0.5, 1.0, 1e-4), 1.0);
    }
}
