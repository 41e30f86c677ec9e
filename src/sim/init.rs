//! Initial states: random non-overlapping unit spheres, and velocities with zero total momentum
//! scaled to kT = 1.

use rand::RngExt;
use rand_distr::{Distribution, StandardNormal};
use rand_pcg::Pcg64;

use super::cells::{Grid, NONE};
use super::config::VelocityDistribution;
use super::vector::{Vector, minimum_image, norm2, sub};

/// How the positions were made: random ones can be used at once, a lattice must melt first.
pub enum Placement<const D: usize> {
    Random(Vec<Vector<D>>),
    Lattice(Vec<Vector<D>>),
}

/// `n` unit spheres in a periodic box of side `box_len`, uniformly at random without overlap.
/// In 1D the gaps between rods are drawn exactly (any density). In 2D and 3D random sequential
/// insertion is tried with a bounded number of attempts; where it cannot reach the density (it
/// jams near 0.55 in 2D and 0.38 in 3D) the spheres go on a simple lattice to be melted.
pub fn place<const D: usize>(n: usize, box_len: f64, rng: &mut Pcg64) -> Placement<D> {
    if D == 1 {
        return Placement::Random(random_rods(n, box_len, rng));
    }
    match random_insertion(n, box_len, rng) {
        Some(positions) => Placement::Random(positions),
        None => Placement::Lattice(lattice(n, box_len, rng)),
    }
}

fn random_rods<const D: usize>(n: usize, box_len: f64, rng: &mut Pcg64) -> Vec<Vector<D>> {
    // Uniform hard rods: n sorted uniform points on the free length L − n, each pushed right by
    // the rods before it, then the whole row shifted by a random offset.
    let free = box_len - n as f64;
    let mut gaps: Vec<f64> = (0..n).map(|_| rng.random::<f64>() * free).collect();
    gaps.sort_by(f64::total_cmp);
    let offset = rng.random::<f64>() * box_len;
    gaps.iter()
        .enumerate()
        .map(|(k, g)| std::array::from_fn(|_| (g + k as f64 + 0.5 + offset).rem_euclid(box_len)))
        .collect()
}

fn random_insertion<const D: usize>(
    n: usize,
    box_len: f64,
    rng: &mut Pcg64,
) -> Option<Vec<Vector<D>>> {
    let mut grid = Grid::<D>::new(box_len, 1.0, n);
    let mut positions: Vec<Vector<D>> = Vec::with_capacity(n);
    let budget = 200 * n as u64 + 1_000_000;
    let mut attempts = 0u64;
    while positions.len() < n {
        attempts += 1;
        if attempts > budget {
            return None;
        }
        let x: Vector<D> = std::array::from_fn(|_| rng.random::<f64>() * box_len);
        let coord = grid.coord_of(&x);
        let (cells, len) = grid.neighbourhood(&coord);
        let overlaps = cells[..len].iter().any(|&c| {
            let mut k = grid.head[c as usize];
            while k != NONE {
                if norm2(&minimum_image(sub(&positions[k as usize], &x), box_len)) < 1.0 {
                    return true;
                }
                k = grid.next[k as usize];
            }
            false
        });
        if !overlaps {
            grid.insert(positions.len(), coord);
            positions.push(x);
        }
    }
    Some(positions)
}

/// The first `n` sites, in random order, of the smallest simple lattice with at least `n` sites.
fn lattice<const D: usize>(n: usize, box_len: f64, rng: &mut Pcg64) -> Vec<Vector<D>> {
    let per_side = (n as f64).powf(1.0 / D as f64).ceil() as usize;
    let per_side = if per_side.pow(D as u32) < n {
        per_side + 1
    } else {
        per_side
    };
    let spacing = box_len / per_side as f64;
    let mut sites: Vec<Vector<D>> = (0..per_side.pow(D as u32))
        .map(|s| {
            let mut rest = s;
            std::array::from_fn(|_| {
                let c = rest % per_side;
                rest /= per_side;
                (c as f64 + 0.5) * spacing
            })
        })
        .collect();
    for k in (1..sites.len()).rev() {
        sites.swap(k, rng.random_range(0..=k));
    }
    sites.truncate(n);
    sites
}

/// Velocities for particles of the given masses: zero total momentum, kT = Σ m v² / (d (N − 1)) = 1.
pub fn velocities<const D: usize>(
    masses: &[f64],
    distribution: VelocityDistribution,
    rng: &mut Pcg64,
) -> Vec<Vector<D>> {
    let mut v: Vec<Vector<D>> = masses
        .iter()
        .map(|_| {
            std::array::from_fn(|_| match distribution {
                VelocityDistribution::Gaussian => StandardNormal.sample(rng),
                VelocityDistribution::Uniform => 2.0 * rng.random::<f64>() - 1.0,
            })
        })
        .collect();
    let total_mass: f64 = masses.iter().sum();
    let mean: Vector<D> = std::array::from_fn(|k| {
        v.iter().zip(masses).map(|(vi, m)| m * vi[k]).sum::<f64>() / total_mass
    });
    for vi in &mut v {
        *vi = sub(vi, &mean);
    }
    let two_ke: f64 = v.iter().zip(masses).map(|(vi, m)| m * norm2(vi)).sum();
    let kt = two_ke / (D as f64 * (masses.len() as f64 - 1.0));
    let scale = 1.0 / kt.sqrt();
    for vi in &mut v {
        for x in vi.iter_mut() {
            *x *= scale;
        }
    }
    v
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::SeedableRng;

    fn no_overlap<const D: usize>(p: &[Vector<D>], box_len: f64) -> bool {
        (0..p.len()).all(|i| {
            (i + 1..p.len())
                .all(|j| norm2(&minimum_image(sub(&p[i], &p[j]), box_len)) >= 1.0 - 1e-12)
        })
    }

    #[test]
    fn random_placements_do_not_overlap() {
        let mut rng = Pcg64::seed_from_u64(3);
        let Placement::Random(p2) = place::<2>(300, 25.0, &mut rng) else {
            panic!("2D fell back")
        };
        assert!(no_overlap(&p2, 25.0));
        let Placement::Random(p1) = place::<1>(300, 400.0, &mut rng) else {
            panic!()
        };
        assert!(no_overlap(&p1, 400.0));
        assert!(p1.iter().all(|x| x[0] >= 0.0 && x[0] < 400.0));
    }

    #[test]
    fn dense_3d_falls_back_to_a_lattice_without_overlap() {
        let mut rng = Pcg64::seed_from_u64(3);
        // φ = 0.45 in 3D is beyond random insertion.
        let n = 500;
        let box_len = (n as f64 * std::f64::consts::PI / 6.0 / 0.45).cbrt();
        match place::<3>(n, box_len, &mut rng) {
            Placement::Lattice(p) => assert!(no_overlap(&p, box_len) && p.len() == n),
            Placement::Random(_) => panic!("random insertion should not reach φ = 0.45 in 3D"),
        }
    }

    #[test]
    fn velocities_have_zero_momentum_and_unit_temperature() {
        let mut rng = Pcg64::seed_from_u64(5);
        let masses = vec![0.5; 1000];
        for dist in [
            VelocityDistribution::Gaussian,
            VelocityDistribution::Uniform,
        ] {
            let v = velocities::<3>(&masses, dist, &mut rng);
            for k in 0..3 {
                let p: f64 = v.iter().map(|x| 0.5 * x[k]).sum();
                assert!(p.abs() < 1e-10);
            }
            let kt = v.iter().map(|x| 0.5 * norm2(x)).sum::<f64>() / (3.0 * 999.0);
            assert!((kt - 1.0).abs() < 1e-12);
        }
    }
}
