//! Small numerical tools: straight-line least squares, sliding-window slopes and a
//! Levenberg–Marquardt minimiser for the few-parameter scaling forms.

/// Ordinary least-squares line y = intercept + slope·x with the usual standard errors (which
/// assume independent, equal errors; see the jackknife in `exponents` for correlated data).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct LineFit {
    pub intercept: f64,
    pub slope: f64,
    pub intercept_err: f64,
    pub slope_err: f64,
    pub points: usize,
    /// Root mean square of the residuals.
    pub rms_residual: f64,
}

impl LineFit {
    pub fn at(&self, x: f64) -> f64 {
        self.intercept + self.slope * x
    }
}

/// Fits a line through the points; `None` with fewer than three points or no spread in x.
pub fn fit_line(x: &[f64], y: &[f64]) -> Option<LineFit> {
    let n = x.len();
    if n < 3 || y.len() != n {
        return None;
    }
    let nf = n as f64;
    let mx = x.iter().sum::<f64>() / nf;
    let my = y.iter().sum::<f64>() / nf;
    let sxx: f64 = x.iter().map(|xi| (xi - mx).powi(2)).sum();
    let sxy: f64 = x.iter().zip(y).map(|(xi, yi)| (xi - mx) * (yi - my)).sum();
    if sxx.is_nan() || sxx <= 0.0 {
        return None;
    }
    let slope = sxy / sxx;
    let intercept = my - slope * mx;
    let ss: f64 = x
        .iter()
        .zip(y)
        .map(|(xi, yi)| (yi - intercept - slope * xi).powi(2))
        .sum();
    let s2 = ss / (nf - 2.0);
    Some(LineFit {
        intercept,
        slope,
        intercept_err: (s2 * (1.0 / nf + mx * mx / sxx)).sqrt(),
        slope_err: (s2 / sxx).sqrt(),
        points: n,
        rms_residual: (ss / nf).sqrt(),
    })
}

/// The weighted least-squares parabola y = a + b·s + c·s² through the points, in the abscissa
/// rescaled to s ∈ [−1, 1] over the points' span (which keeps the normal equations well
/// conditioned).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Parabola {
    coef: [f64; 3],
    lo: f64,
    hi: f64,
    /// Least-squares standard error of the curvature, from the scatter of the points about
    /// the parabola (independent points, weights as relative inverse variances).
    pub curvature_err: f64,
}

impl Parabola {
    pub fn at(&self, x: f64) -> f64 {
        let s = (2.0 * x - self.lo - self.hi) / (self.hi - self.lo);
        self.coef[0] + s * (self.coef[1] + s * self.coef[2])
    }

    /// c: the parabola's rise at the ends of the span above the chord's midpoint, in units of y.
    pub fn curvature(&self) -> f64 {
        self.coef[2]
    }
}

/// Fits a parabola with the given weights; `None` with fewer than four points or no spread
/// in x.
pub fn fit_parabola(x: &[f64], y: &[f64], weight: &[f64]) -> Option<Parabola> {
    if x.len() < 4 || y.len() != x.len() || weight.len() != x.len() {
        return None;
    }
    let (lo, hi) = x
        .iter()
        .fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), &v| {
            (a.min(v), b.max(v))
        });
    if !(hi - lo).is_finite() || hi <= lo {
        return None;
    }
    let s: Vec<f64> = x.iter().map(|v| (2.0 * v - lo - hi) / (hi - lo)).collect();
    let powers = |k: i32| s.iter().zip(weight).map(move |(v, w)| w * v.powi(k));
    let m: Vec<Vec<f64>> = (0..3)
        .map(|a| (0..3).map(|b| powers(a + b).sum()).collect())
        .collect();
    let rhs: Vec<f64> = (0..3)
        .map(|a| dot(&powers(a).collect::<Vec<f64>>(), y))
        .collect();
    let c = solve(m.clone(), rhs)?;
    let inv22 = solve(m, vec![0.0, 0.0, 1.0])?[2];
    let chi2: f64 = s
        .iter()
        .zip(y)
        .zip(weight)
        .map(|((v, y), w)| w * (y - c[0] - v * (c[1] + v * c[2])).powi(2))
        .sum();
    let dof = (x.len() - 3) as f64;
    Some(Parabola {
        coef: [c[0], c[1], c[2]],
        lo,
        hi,
        curvature_err: (chi2 / dof * inv22).sqrt(),
    })
}

/// For each sample k, fits y against x over the samples whose window coordinate u lies within
/// ±`half_width` of u\[k\] (u sorted ascending). Windows that stick out of the data by more than
/// half a sample spacing give `None`: they would be one-sided and bias the slope at the ends.
pub fn sliding_fits(u: &[f64], x: &[f64], y: &[f64], half_width: f64) -> Vec<Option<LineFit>> {
    let n = u.len();
    if n < 3 {
        return vec![None; n];
    }
    let first = u[0] - 0.5 * (u[1] - u[0]);
    let last = u[n - 1] + 0.5 * (u[n - 1] - u[n - 2]);
    // Log-spaced sample times land exactly on window edges; do not lose them to round-off.
    let eps = 1e-9 * (1.0 + u[0].abs().max(u[n - 1].abs()));
    let mut lo = 0;
    let mut hi = 0;
    (0..n)
        .map(|k| {
            let (a, b) = (u[k] - half_width - eps, u[k] + half_width + eps);
            if a + eps < first || b - eps > last {
                return None;
            }
            while u[lo] < a {
                lo += 1;
            }
            hi = hi.max(k);
            while hi + 1 < n && u[hi + 1] <= b {
                hi += 1;
            }
            fit_line(&x[lo..=hi], &y[lo..=hi])
        })
        .collect()
}

/// Minimises Σ r_i(p)² by Levenberg–Marquardt with a forward-difference Jacobian. Meant for
/// two or three well-scaled parameters; returns `None` if it does not converge.
pub fn levenberg_marquardt<F>(p0: &[f64], residuals: F) -> Option<Vec<f64>>
where
    F: Fn(&[f64]) -> Vec<f64>,
{
    let np = p0.len();
    let mut p = p0.to_vec();
    let mut r = residuals(&p);
    let cost = |r: &[f64]| r.iter().map(|v| v * v).sum::<f64>();
    let mut c = cost(&r);
    if !c.is_finite() {
        return None;
    }
    let mut lambda = 1e-3;
    for _ in 0..200 {
        let jac: Vec<Vec<f64>> = (0..np)
            .map(|j| {
                let h = 1e-7 * (1.0 + p[j].abs());
                let mut q = p.clone();
                q[j] += h;
                residuals(&q)
                    .iter()
                    .zip(&r)
                    .map(|(a, b)| (a - b) / h)
                    .collect()
            })
            .collect();
        let jtj: Vec<Vec<f64>> = (0..np)
            .map(|a| (0..np).map(|b| dot(&jac[a], &jac[b])).collect())
            .collect();
        let jtr: Vec<f64> = (0..np).map(|a| -dot(&jac[a], &r)).collect();
        let mut improved = false;
        while lambda < 1e12 {
            let mut m = jtj.clone();
            for (a, row) in m.iter_mut().enumerate() {
                row[a] += lambda * jtj[a][a].max(1e-12);
            }
            let Some(step) = solve(m, jtr.clone()) else {
                lambda *= 10.0;
                continue;
            };
            let q: Vec<f64> = p.iter().zip(&step).map(|(a, b)| a + b).collect();
            let rq = residuals(&q);
            let cq = cost(&rq);
            if cq.is_finite() && cq <= c {
                let converged = c - cq <= 1e-14 * c.max(1e-300)
                    || step
                        .iter()
                        .zip(&p)
                        .all(|(s, v)| s.abs() <= 1e-10 * (1.0 + v.abs()));
                p = q;
                r = rq;
                c = cq;
                lambda = (lambda / 10.0).max(1e-12);
                improved = true;
                if converged {
                    return Some(p);
                }
                break;
            }
            lambda *= 10.0;
        }
        if !improved {
            // No downhill step even with a tiny step size: we are at the minimum.
            return Some(p);
        }
    }
    None
}

fn dot(a: &[f64], b: &[f64]) -> f64 {
    a.iter().zip(b).map(|(x, y)| x * y).sum()
}

/// Gaussian elimination with partial pivoting for the small normal equations.
fn solve(mut m: Vec<Vec<f64>>, mut b: Vec<f64>) -> Option<Vec<f64>> {
    let n = b.len();
    for col in 0..n {
        let pivot = (col..n).max_by(|&i, &j| m[i][col].abs().total_cmp(&m[j][col].abs()))?;
        if m[pivot][col] == 0.0 || m[pivot][col].is_nan() {
            return None;
        }
        m.swap(col, pivot);
        b.swap(col, pivot);
        let (top, bottom) = m.split_at_mut(col + 1);
        let pivot_row = &top[col];
        for (r, row) in bottom.iter_mut().enumerate() {
            let f = row[col] / pivot_row[col];
            for (a, p) in row[col..].iter_mut().zip(&pivot_row[col..]) {
                *a -= f * p;
            }
            b[col + 1 + r] -= f * b[col];
        }
    }
    let mut x = vec![0.0; n];
    for row in (0..n).rev() {
        let s: f64 = (row + 1..n).map(|k| m[row][k] * x[k]).sum();
        x[row] = (b[row] - s) / m[row][row];
    }
    x.iter().all(|v| v.is_finite()).then_some(x)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn curvature_of_a_parabola_and_of_a_line() {
        let x: Vec<f64> = (0..20).map(|i| 3.0 + 0.1 * i as f64).collect();
        let line: Vec<f64> = x.iter().map(|v| 1.0 - 2.0 * v).collect();
        let w: Vec<f64> = (0..20).map(|i| 1.0 + i as f64).collect();
        assert!(fit_parabola(&x, &line, &w).unwrap().curvature().abs() < 1e-12);
        // y = (x − 3.95)² over a half-width of 0.95: c = 0.95², whatever the weights.
        let parabola: Vec<f64> = x.iter().map(|v| (v - 3.95).powi(2)).collect();
        let p = fit_parabola(&x, &parabola, &w).unwrap();
        assert!((p.curvature() - 0.95f64.powi(2)).abs() < 1e-9);
        assert!((p.at(0.0) - 3.95f64.powi(2)).abs() < 1e-9);
    }

    #[test]
    fn line_through_exact_points() {
        let x = [0.0, 1.0, 2.0, 3.0];
        let y: Vec<f64> = x.iter().map(|v| 2.0 - 0.5 * v).collect();
        let f = fit_line(&x, &y).unwrap();
        assert!((f.intercept - 2.0).abs() < 1e-12 && (f.slope + 0.5).abs() < 1e-12);
        assert!(f.intercept_err < 1e-12);
        assert!(fit_line(&x[..2], &y[..2]).is_none());
    }

    #[test]
    fn sliding_slope_of_a_power_law_is_its_exponent_away_from_edges() {
        let u: Vec<f64> = (0..61)
            .map(|k| (k as f64 / 30.0) * std::f64::consts::LN_10)
            .collect();
        let y: Vec<f64> = u.iter().map(|v| -1.25 * v + 0.3).collect();
        let fits = sliding_fits(&u, &u, &y, 0.5 * 1.6f64.ln());
        let defined: Vec<usize> = (0..u.len()).filter(|&k| fits[k].is_some()).collect();
        // ±0.102 decades at 30 samples per decade: three samples are lost at each end.
        assert_eq!(defined.first(), Some(&3));
        assert_eq!(defined.last(), Some(&57));
        for k in defined {
            assert!((fits[k].unwrap().slope + 1.25).abs() < 1e-12);
        }
    }

    #[test]
    fn levenberg_marquardt_recovers_a_saturating_curve() {
        let t: Vec<f64> = (1..50).map(|k| k as f64 * 0.3).collect();
        let model = |p: &[f64], t: f64| p[0] / (1.0 + p[1] * t.powf(p[2]));
        let y: Vec<f64> = t.iter().map(|&t| model(&[0.9, 0.4, 1.1], t)).collect();
        let p = levenberg_marquardt(&[1.0, 1.0, 1.0], |p| {
            t.iter()
                .zip(&y)
                .map(|(&t, &y)| model(p, t).ln() - y.ln())
                .collect()
        })
        .unwrap();
        for (got, want) in p.iter().zip([0.9, 0.4, 1.1]) {
            assert!((got - want).abs() < 1e-6, "{p:?}");
        }
    }
}
