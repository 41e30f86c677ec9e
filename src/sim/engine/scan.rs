//! The search for a particle's next collision among the members of its neighbouring cells:
//! the walk of the cell lists, the branch-free filter and the exact contact times (four at
//! a time with AVX).

use std::hint::select_unpredictable;

use crate::sim::collide::{contact_time_before, may_touch_before};
use crate::sim::vector::{Vector, minimum_image, minimum_image_unpredictable, sub};
use crate::sim::{cells, prefetch};

use super::{Body, Simulation};

/// A scan for particle `i`'s next collision in progress: the candidates collected and not yet
/// timed, and the earliest collision among those timed ([`Simulation::scan_cells`]).
pub(super) struct Scan {
    i: usize,
    best: f64,
    partner: u32,
    candidates: [u32; Scan::ROOM],
    count: usize,
}

impl Scan {
    /// Candidates timed at once at most, more in chunks of this many (a 3D neighbourhood holds
    /// 16 on average at φ = 0.3). With [`Self::ROOM`]'s three more the array is 252 bytes,
    /// which a scan's start zeroes inline; a larger array is zeroed by a call to `memset`, a
    /// cost every scan would pay.
    const CHUNK: usize = 60;
    /// A chunk and three more: room for [`Simulation::time_chunk_avx`] to fill up its last group.
    const ROOM: usize = Self::CHUNK + 3;
}

impl<const D: usize> Simulation<D> {
    /// The distance between the centres of `i` and `k` at contact.
    #[inline(always)]
    pub(super) fn contact(&self, i: usize, k: usize) -> f64 {
        0.5 * (self.diameter.of(i) + self.diameter.of(k))
    }

    /// r_k − r_i at the current time, nearest image.
    #[inline(always)]
    pub(super) fn separation_now(&self, i: usize, k: usize) -> Vector<D> {
        let between = sub(
            &self.unwrapped_position_now(k),
            &self.unwrapped_position_now(i),
        );
        minimum_image(between, self.box_len)
    }

    #[inline(always)]
    pub(super) fn pair_time(&self, i: usize, k: usize, best: f64) -> f64 {
        let dr = self.separation_now(i, k);
        let dv = sub(&self.bodies[k].vel, &self.bodies[i].vel);
        self.time + contact_time_before(&dr, &dv, self.contact(i, k), best - self.time)
    }

    /// [`Self::pair_time`] in a one-cell box, where the nearest image of a pair can change
    /// between two of its predictions. Each particle is predicted afresh whenever it has moved a
    /// quarter box along an axis (see [`Self::crossing`]), so over the life of a prediction a
    /// separation moves by less than half a box per axis: the contact is with the nearest image
    /// at the time of the prediction or with one of its neighbours, 3^D images in all.
    #[inline(never)]
    pub(super) fn pair_time_any_image(&self, i: usize, k: usize, best: f64) -> f64 {
        let nearest = self.separation_now(i, k);
        let dv = sub(&self.bodies[k].vel, &self.bodies[i].vel);
        let contact = self.contact(i, k);
        let earliest = (0..3usize.pow(D as u32))
            .map(|image| {
                let mut dr = nearest;
                let mut digits = image;
                for x in &mut dr {
                    *x += ((digits % 3) as f64 - 1.0) * self.box_len;
                    digits /= 3;
                }
                contact_time_before(&dr, &dv, contact, best - self.time)
            })
            .fold(f64::INFINITY, f64::min);
        self.time + earliest
    }

    #[inline(always)]
    pub(super) fn for_each_in_cells(&self, cells: &[u32], mut f: impl FnMut(usize)) {
        for &c in cells {
            self.grid.members(c as usize).for_each(&mut f);
        }
    }

    pub(super) fn for_each_neighbour(&self, i: usize, mut f: impl FnMut(usize)) {
        let (cells, len) = self.grid.neighbourhood(self.grid.coord(i));
        self.for_each_in_cells(&cells[..len], |k| {
            if k != i {
                f(k)
            }
        });
    }

    /// The earliest collision of `i` with anyone in `cells`, if earlier than its current one.
    /// Returns whether it found one: the prediction must then remember the partner's collision
    /// count, which the caller reads ([`Self::remember_partner_count`]) once the prediction is
    /// filed.
    ///
    /// The neighbours' bodies are mostly cache misses, so the scan first collects the candidates
    /// and asks for all their cache lines at once ([`Self::walk`]), then computes
    /// ([`Self::time_candidates`]): the misses overlap instead of queueing one behind the
    /// other.
    #[must_use]
    pub(super) fn scan_cells(&mut self, i: usize, cells: &[u32]) -> bool {
        let mut scan = self.begin_scan(i);
        self.walk(&mut scan, cells);
        self.finish_scan(&mut scan)
    }

    /// A scan for an earlier collision of `i` than its prediction's.
    #[inline(always)]
    pub(super) fn begin_scan(&self, i: usize) -> Scan {
        let p = &self.predictions[i];
        Scan {
            i,
            best: p.collision_time,
            partner: p.partner,
            candidates: [0; Scan::ROOM],
            count: 0,
        }
    }

    /// Collects the members of `cells` as the scan's candidates and asks for their bodies,
    /// timing the candidates whenever the chunk would overflow.
    ///
    /// The cell lists are walked all at once, one member of each per round, with the lists that
    /// ended dropped without a branch: how many members a cell holds is random, and a walk list
    /// by list mispredicts the end of nearly every one. Each cursor knows how many members are
    /// left, so the last member's link, a cache miss, is never read. A cursor is a head word
    /// as it is stored: starting a walk over 9 or 27 cells, four in five of them empty at
    /// φ = 0.1, costs a load and a store per cell.
    #[inline(always)]
    pub(super) fn walk(&self, scan: &mut Scan, cells: &[u32]) {
        let i = scan.i;
        // The filter reads the candidates' own diameters where the spheres differ.
        let diameters = self.diameter.each();
        let mut cursors = [cells::Cursor::ENDED; 27];
        let mut live = 0;
        for &c in cells {
            cursors[live] = self.grid.cursor(c as usize);
            live += cursors[live].is_live() as usize;
        }
        while live > 0 {
            if scan.count + live > Scan::CHUNK {
                self.time_candidates(scan);
            }
            let mut still = 0;
            for a in 0..live {
                let cursor = cursors[a];
                let k = cursor.member();
                self.prefetch_body(k as usize);
                if let Some(diameters) = diameters {
                    prefetch(diameters, k as usize);
                }
                scan.candidates[scan.count] = k;
                scan.count += (k as usize != i) as usize;
                // Where none follow, a read of i's own link, in cache, stands in for k's.
                let more = cursor.has_next();
                let link = self
                    .grid
                    .next(select_unpredictable(more, k, i as u32) as usize);
                let next = cursor.advance(link);
                cursors[still] = next;
                still += next.is_live() as usize;
            }
            live = still;
        }
    }

    /// Times the scan's candidates and empties its chunk, without a branch on whether a pair
    /// approaches and can touch: that is a coin toss that a branch would mispredict half the
    /// time ([`Self::time_chunk`]).
    pub(super) fn time_candidates(&self, scan: &mut Scan) {
        let i = scan.i;
        let len = scan.count;
        scan.count = 0;
        // The filter looks at the nearest image only: a single cell times every candidate over
        // every image instead.
        if self.grid.is_single_cell() {
            for &k in &scan.candidates[..len] {
                let t = self.pair_time_any_image(i, k as usize, scan.best);
                if t < scan.best {
                    scan.best = t;
                    scan.partner = k;
                }
            }
            return;
        }
        match (
            self.grid.wraps_around(self.grid.coord(i)),
            self.diameter.each().is_none(),
        ) {
            (true, true) => self.time_chunk::<true, true>(scan, len),
            (true, false) => self.time_chunk::<true, false>(scan, len),
            (false, true) => self.time_chunk::<false, true>(scan, len),
            (false, false) => self.time_chunk::<false, false>(scan, len),
        }
    }

    /// Times the first `len` of the scan's candidates: in 3D four at a time in AVX's four-lane
    /// vectors where the CPU has them ([`Self::time_chunk_avx`]). A 3D scan holds 16
    /// candidates at φ = 0.3; a 1D or 2D scan only 3 or 4, so that filling up the last group of
    /// four costs what the lanes save (the four-lane filter saves about a fifth of the
    /// instructions in 3D and none in 1D or 2D).
    #[inline(always)]
    pub(super) fn time_chunk<const WRAPS: bool, const EQUAL_DIAMETERS: bool>(
        &self,
        scan: &mut Scan,
        len: usize,
    ) {
        #[cfg(target_arch = "x86_64")]
        if D == 3 && std::arch::is_x86_feature_detected!("avx") {
            // SAFETY: the CPU has AVX.
            return unsafe { self.time_chunk_avx::<WRAPS, EQUAL_DIAMETERS>(scan, len) };
        }
        self.time_chunk_scalar::<WRAPS, EQUAL_DIAMETERS>(scan, len)
    }

    /// [`Self::time_chunk`] one candidate at a time, in two passes: the branch-free filter over
    /// all of them, then exact times for the few it lets through.
    #[inline(always)]
    pub(super) fn time_chunk_scalar<const WRAPS: bool, const EQUAL_DIAMETERS: bool>(
        &self,
        scan: &mut Scan,
        len: usize,
    ) {
        let i = scan.i;
        let horizon = scan.best - self.time;
        let n_close =
            self.filter::<WRAPS, EQUAL_DIAMETERS>(i, horizon, &mut scan.candidates[..len]);
        for &k in &scan.candidates[..n_close] {
            let t = self.pair_time(i, k as usize, scan.best);
            if t < scan.best {
                scan.best = t;
                scan.partner = k;
            }
        }
    }

    /// Times the candidates left and sets the prediction: whether it changed, as
    /// [`Self::scan_cells`].
    #[inline(always)]
    pub(super) fn finish_scan(&mut self, scan: &mut Scan) -> bool {
        if scan.count > 0 {
            self.time_candidates(scan);
        }
        let p = &mut self.predictions[scan.i];
        // Most crossings find nobody new: the old partner's count, in a body the scan of a new
        // layer may not have read, stays unread.
        let found = scan.partner != p.partner || scan.best != p.collision_time;
        p.collision_time = scan.best;
        p.partner = scan.partner;
        found
    }

    /// [`Self::scan_cells`]'s filter: packs the candidates that may touch `i` within `horizon`
    /// to the front of `candidates`, in place (the write never passes the read, and a second
    /// array would be zeroed at every scan), and returns how many. Only where `i`'s
    /// neighbourhood reaches across the box's edge (`WRAPS`, see [`Grid::wraps_around`]) can
    /// a separation need its nearest image (found without branches: which of them wrap is a
    /// coin toss); elsewhere the shift would be zero, and the filter is spared it.
    #[inline(always)]
    pub(super) fn filter<const WRAPS: bool, const EQUAL_DIAMETERS: bool>(
        &self,
        i: usize,
        horizon: f64,
        candidates: &mut [u32],
    ) -> usize {
        let vi = self.bodies[i].vel;
        let ri = self.unwrapped_position_now(i);
        let mut n_close = 0;
        for read in 0..candidates.len() {
            let k = candidates[read];
            let dr = if WRAPS {
                minimum_image_unpredictable(
                    sub(&self.unwrapped_position_now(k as usize), &ri),
                    self.box_len,
                )
            } else {
                sub(&self.unwrapped_position_now(k as usize), &ri)
            };
            let dv = sub(&self.bodies[k as usize].vel, &vi);
            let contact = if EQUAL_DIAMETERS {
                self.diameter.of(i)
            } else {
                self.contact(i, k as usize)
            };
            candidates[n_close] = k;
            n_close += may_touch_before(&dr, &dv, contact, horizon) as usize;
        }
        n_close
    }

    /// [`Self::time_chunk_scalar`] four candidates at a time, filter and exact time in one pass
    /// without branches: each lane's filter and root are the scalar arithmetic in the same order,
    /// so a pair gets the same time bit for bit; the earliest of a group, the first lane of equal
    /// ones, replaces the scan's best if earlier, as one at a time would. (The scalar timing
    /// also refuses a pair that cannot touch before the best found so far; here the horizon is
    /// the chunk's start's: the two choose differently only where a root lies within rounding of
    /// that best.) A candidate's body is read as pairs of its fields, two 16-byte loads and two
    /// shuffles per pair of fields of four bodies: no gathers (AVX-512 gathers are slower here
    /// than scalar code). The indices are read one by one, as the walk stored them (a
    /// wide read of narrow stores just made would wait for them to reach the cache); the last
    /// group is filled up with `i`, which never passes (its separation and relative velocity
    /// are zero, so it does not approach).
    #[cfg(target_arch = "x86_64")]
    #[target_feature(enable = "avx")]
    pub(super) fn time_chunk_avx<const WRAPS: bool, const EQUAL_DIAMETERS: bool>(
        &self,
        scan: &mut Scan,
        len: usize,
    ) {
        use std::arch::x86_64::*;
        const LANES: usize = 4;
        const _: () = assert!(Scan::ROOM == Scan::CHUNK + LANES - 1);
        assert!(len <= Scan::CHUNK);
        let i = scan.i;
        let candidates = &mut scan.candidates;
        candidates[len..len + LANES - 1].fill(i as u32);
        let bi = &self.bodies[i];
        let ri = self.unwrapped_position_now(i);
        let now = _mm256_set1_pd(self.time);
        let half = 0.5 * self.box_len;
        let (above, below, box_len) = (
            _mm256_set1_pd(half),
            _mm256_set1_pd(-half),
            _mm256_set1_pd(self.box_len),
        );
        let (horizon, minus_two, zero, never) = (
            _mm256_set1_pd(scan.best - self.time),
            _mm256_set1_pd(-2.0),
            _mm256_setzero_pd(),
            _mm256_set1_pd(f64::INFINITY),
        );
        let own_diameter = _mm256_set1_pd(self.diameter.of(i));
        let base = self.bodies.as_ptr().cast::<f64>();
        let words = std::mem::size_of::<Body<D>>() / 8;
        let (mut best, mut partner) = (scan.best, scan.partner);
        for group in (0..len).step_by(LANES) {
            let k: [u32; LANES] = std::array::from_fn(|l| candidates[group + l]);
            debug_assert!(k.iter().all(|&k| (k as usize) < self.bodies.len()));
            // Field f of the four bodies, f = 0..2D+2 (position, velocity, clock, and the
            // collision count's bits, read with the clock and not used).
            let mut field = [zero; 8];
            for pair in 0..=D {
                // SAFETY: every k is a particle's index, so each 16-byte read lies within its
                // body: pair p holds words 2p and 2p + 1 < 2D + 2.
                let (a, b) = unsafe {
                    let at = |k: u32| _mm_loadu_pd(base.add(k as usize * words + 2 * pair));
                    (
                        _mm256_insertf128_pd::<1>(_mm256_castpd128_pd256(at(k[0])), at(k[2])),
                        _mm256_insertf128_pd::<1>(_mm256_castpd128_pd256(at(k[1])), at(k[3])),
                    )
                };
                field[2 * pair] = _mm256_unpacklo_pd(a, b);
                field[2 * pair + 1] = _mm256_unpackhi_pd(a, b);
            }
            let s = _mm256_sub_pd(now, field[2 * D]);
            let (mut a, mut b, mut c) = (zero, zero, zero);
            for axis in 0..D {
                let position = _mm256_add_pd(field[axis], _mm256_mul_pd(s, field[D + axis]));
                let mut dr = _mm256_sub_pd(position, _mm256_set1_pd(ri[axis]));
                if WRAPS {
                    let shift = _mm256_sub_pd(
                        _mm256_and_pd(_mm256_cmp_pd::<_CMP_GT_OQ>(dr, above), box_len),
                        _mm256_and_pd(_mm256_cmp_pd::<_CMP_LT_OQ>(dr, below), box_len),
                    );
                    dr = _mm256_sub_pd(dr, shift);
                }
                let dv = _mm256_sub_pd(field[D + axis], _mm256_set1_pd(bi.vel[axis]));
                a = _mm256_add_pd(a, _mm256_mul_pd(dv, dv));
                b = _mm256_add_pd(b, _mm256_mul_pd(dr, dv));
                c = _mm256_add_pd(c, _mm256_mul_pd(dr, dr));
            }
            let contact = if EQUAL_DIAMETERS {
                own_diameter
            } else {
                let of = |l: usize| self.diameter.of(k[l] as usize);
                let diameters = _mm256_setr_pd(of(0), of(1), of(2), of(3));
                _mm256_mul_pd(_mm256_set1_pd(0.5), _mm256_add_pd(own_diameter, diameters))
            };
            let c = _mm256_sub_pd(c, _mm256_mul_pd(contact, contact));
            let approaching = _mm256_cmp_pd::<_CMP_LT_OQ>(b, zero);
            let soon =
                _mm256_cmp_pd::<_CMP_LT_OQ>(c, _mm256_mul_pd(_mm256_mul_pd(minus_two, b), horizon));
            let discriminant = _mm256_sub_pd(_mm256_mul_pd(b, b), _mm256_mul_pd(a, c));
            let meets = _mm256_cmp_pd::<_CMP_GT_OQ>(discriminant, zero);
            let close = _mm256_and_pd(_mm256_and_pd(approaching, soon), meets);
            let root = _mm256_div_pd(c, _mm256_sub_pd(_mm256_sqrt_pd(discriminant), b));
            let dt = _mm256_blendv_pd(root, zero, _mm256_cmp_pd::<_CMP_LE_OQ>(c, zero));
            let t = _mm256_blendv_pd(never, _mm256_add_pd(now, dt), close);
            let low = _mm256_min_pd(t, _mm256_permute2f128_pd::<1>(t, t));
            let earliest = _mm_cvtsd_f64(_mm_min_sd(
                _mm256_castpd256_pd128(low),
                _mm_unpackhi_pd(_mm256_castpd256_pd128(low), _mm256_castpd256_pd128(low)),
            ));
            let first =
                (_mm256_movemask_pd(_mm256_cmp_pd::<_CMP_EQ_OQ>(t, _mm256_set1_pd(earliest)))
                    as u32)
                    .trailing_zeros()
                    .min(3);
            let earlier = earliest < best;
            partner = select_unpredictable(earlier, k[first as usize], partner);
            best = select_unpredictable(earlier, earliest, best);
        }
        scan.best = best;
        scan.partner = partner;
    }
}

#[cfg(test)]
mod tests {
    /// Timing four candidates at a time finds the same partner at the same time, bit for bit, as
    /// one at a time, with and without the nearest image and equal spheres (each where it
    /// applies, as [`Simulation::time_candidates`] chooses them): a 3D gas and an
    /// aggregating system (unequal spheres) part way through their runs, each particle's
    /// neighbours plus particles from across the box, in runs of every length up to a chunk,
    /// from no earlier collision known to one due soon.
    #[cfg(target_arch = "x86_64")]
    #[test]
    fn timing_four_candidates_at_a_time_finds_what_one_at_a_time_does() {
        use super::{Scan, Simulation};
        use crate::sim::{CollapseGuard, Model, SimConfig, SystemSize, VelocityDistribution};
        fn compare(model: Model) -> usize {
            let config = SimConfig::new(
                model,
                3,
                0.3,
                SystemSize::Particles(3000),
                0.8,
                CollapseGuard::default(),
                7,
                VelocityDistribution::Gaussian,
            )
            .unwrap();
            let mut sim = Simulation::<3>::new(&config).unwrap();
            sim.advance_collisions(1000).unwrap();
            let n = sim.bodies.len();
            let mut found = 0;
            for i in (0..n).step_by(5) {
                let mut pool = Vec::new();
                sim.for_each_neighbour(i, |k| pool.push(k as u32));
                pool.extend(
                    (1..40)
                        .map(|s| ((i + s * 611) % n) as u32)
                        .filter(|&k| k as usize != i),
                );
                // Without the nearest image only pairs whose separation needs none, as where
                // a neighbourhood does not reach across the box's edge.
                let half = 0.5 * sim.box_len;
                let ri = sim.unwrapped_position_now(i);
                let plain: Vec<u32> = pool
                    .iter()
                    .copied()
                    .filter(|&k| {
                        let rk = sim.unwrapped_position_now(k as usize);
                        (0..3).all(|axis| (rk[axis] - ri[axis]).abs() <= half)
                    })
                    .collect();
                let length = 1 + i % Scan::CHUNK;
                for (wraps, run) in pool
                    .chunks(length)
                    .map(|run| (true, run))
                    .chain(plain.chunks(length).map(|run| (false, run)))
                {
                    for horizon in [f64::INFINITY, 1.0, 0.05] {
                        let scan = || {
                            let mut scan = sim.begin_scan(i);
                            scan.best = sim.time + horizon;
                            scan.partner = i as u32;
                            scan.candidates[..run.len()].copy_from_slice(run);
                            scan
                        };
                        macro_rules! flavour {
                            ($wraps:literal, $equal:literal) => {{
                                let (mut scalar, mut wide) = (scan(), scan());
                                sim.time_chunk_scalar::<$wraps, $equal>(&mut scalar, run.len());
                                // SAFETY: the test runs only where the CPU has AVX.
                                unsafe {
                                    sim.time_chunk_avx::<$wraps, $equal>(&mut wide, run.len())
                                };
                                assert_eq!(
                                    (scalar.partner, scalar.best.to_bits()),
                                    (wide.partner, wide.best.to_bits()),
                                    "particle {i}, horizon {horizon}"
                                );
                                found += (scalar.partner != i as u32) as usize;
                            }};
                        }
                        // The equal-sphere variants only where all are (the gas): elsewhere
                        // they would take the wrong contact distance.
                        match (wraps, sim.diameter.each().is_none()) {
                            (true, true) => {
                                flavour!(true, true);
                                flavour!(true, false);
                            }
                            (true, false) => flavour!(true, false),
                            (false, true) => {
                                flavour!(false, true);
                                flavour!(false, false);
                            }
                            (false, false) => flavour!(false, false),
                        }
                    }
                }
            }
            found
        }
        if !std::arch::is_x86_feature_detected!("avx") {
            eprintln!("this CPU has no AVX: four candidates are never timed at a time here");
            return;
        }
        for model in [Model::Ggm, Model::Bam] {
            // Partners must be found, or the comparison says nothing.
            let found = compare(model);
            assert!(found > 1000, "{found} partners found");
        }
    }
}
