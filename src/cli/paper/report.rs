//! The target's report: the tables of exponents against the paper's, the sensitivity to the
//! cluster definition, the systems and their fit ranges, and the markdown page around them.

use std::fmt::Write as _;

use super::preset::Target;
use super::{Outcome, PaperArgs, command_line, cpy, decimals, gas, pm};
use crate::sim::Model;

/// The hyperscaling combination as the paper prints it in d dimensions, from 2ζ + dθ: θ + ζ
/// in 2D, 3θ + 2ζ in 3D, θ + 2ζ in 1D; target 2, 6, 2.
pub(super) fn hyperscaling(dim: usize, sum: f64, err: f64) -> (&'static str, f64, f64, f64) {
    match dim {
        2 => ("θ + ζ", sum / 2.0, err / 2.0, 2.0),
        3 => ("3θ + 2ζ", sum, err, 6.0),
        _ => ("θ + 2ζ", sum, err, 2.0),
    }
}

pub(super) fn opt(v: Option<f64>) -> String {
    v.map_or("—".into(), |v| format!("{v}"))
}

/// The exponents of every case next to the paper's.
pub(super) fn results_table(target: &Target, outcomes: &[Outcome]) -> String {
    let dims: Vec<usize> = target.cases.iter().map(|c| c.plan.sim.dim).collect();
    let one_dim = dims.windows(2).all(|w| w[0] == w[1]);
    let sum_name = if one_dim {
        hyperscaling(dims[0], 0.0, 0.0).0
    } else {
        "hyperscaling (θ + 2ζ, θ + ζ, 3θ + 2ζ)"
    };
    let mut s = String::new();
    writeln!(
        s,
        "| case | θ | ζ | {sum_name} | z | d/(1 + dz) | CPY 2d/(d+2) | paper θ | paper ζ | paper {sum_name} |"
    )
    .unwrap();
    writeln!(s, "|---|---|---|---|---|---|---|---|---|---|").unwrap();
    for (case, outcome) in target.cases.iter().zip(outcomes) {
        let r = &case.reference;
        let ours = match &outcome.analysis {
            Ok(a) => {
                let r = &a.report;
                let with_sys = |v: f64, e: f64, sys: f64| {
                    if sys.is_finite() {
                        format!("{} [{sys:.digits$}]", pm(v, e), digits = decimals(e))
                    } else {
                        pm(v, e)
                    }
                };
                let (_, sum, sum_err, _) =
                    hyperscaling(r.dim, r.hyperscaling_sum, r.hyperscaling_sum_err);
                let (_, _, sum_sys, _) =
                    hyperscaling(r.dim, r.hyperscaling_sum, r.hyperscaling_sum_sys);
                [
                    with_sys(r.theta, r.theta_err, r.theta_sys),
                    with_sys(r.zeta, r.zeta_err, r.zeta_sys),
                    with_sys(sum, sum_err, sum_sys),
                    pm(r.z, r.z_err),
                    pm(r.zeta_from_z, r.zeta_from_z_err),
                ]
                .join(" | ")
            }
            Err(_) => ["no fit"; 5].join(" | "),
        };
        writeln!(
            s,
            "| {} | {ours} | {:.3} | {} | {} | {} |",
            case.label,
            cpy(case.plan.sim.dim),
            opt(r.theta),
            opt(r.zeta),
            opt(r.sum)
        )
        .unwrap();
    }
    s
}

/// ζ (or, with `ics`, ζ_ICS) of each granular-gas case under the other cluster definitions,
/// from `clusters.csv` (empty when no case has them).
pub(super) fn sensitivity_table(target: &Target, outcomes: &[Outcome], ics: bool) -> String {
    let rows: Vec<(&str, &crate::analysis::report::Sensitivity)> = target
        .cases
        .iter()
        .zip(outcomes)
        .filter_map(|(case, outcome)| {
            let sens = outcome
                .analysis
                .as_ref()
                .ok()?
                .report
                .sensitivity
                .as_ref()?;
            Some((case.label.as_str(), sens))
        })
        .collect();
    let Some((_, first)) = rows.first() else {
        return String::new();
    };
    let heading = |v: &crate::analysis::report::Variant| match (v.phi_c_factor, v.cell_factor) {
        (1.0, 1.0) => "own definition".to_string(),
        (p, 1.0) => format!("φ_c × {p}"),
        (1.0, c) => format!("cell × {c}"),
        (p, c) => format!("φ_c × {p}, cell × {c}"),
    };
    let mut s = String::new();
    let headings: Vec<String> = first.variants.iter().map(heading).collect();
    writeln!(s, "| case | {} |", headings.join(" | ")).unwrap();
    writeln!(s, "|---|{}", "---|".repeat(headings.len())).unwrap();
    for (label, sens) in rows {
        let cells: Vec<String> = sens
            .variants
            .iter()
            .map(|v| {
                let (value, err, shift, shift_err) = if ics {
                    (
                        v.zeta_ics,
                        v.zeta_ics_err,
                        v.zeta_ics_shift,
                        v.zeta_ics_shift_err,
                    )
                } else {
                    (v.zeta, v.zeta_err, v.shift, v.shift_err)
                };
                match (value, &v.error) {
                    (Some(z), _) => {
                        let zeta = pm(z, err.unwrap_or(f64::NAN));
                        match (v.phi_c_factor == 1.0 && v.cell_factor == 1.0, shift) {
                            (true, _) | (_, None) => zeta,
                            (false, Some(d)) => {
                                format!("{zeta}<br>shift {}", pm(d, shift_err.unwrap_or(f64::NAN)))
                            }
                        }
                    }
                    (None, Some(e)) => format!("no fit: {e}"),
                    (None, None) => "—".into(),
                }
            })
            .collect();
        writeln!(s, "| {label} | {} |", cells.join(" | ")).unwrap();
    }
    s
}

/// The systems actually simulated and the automatic fit ranges.
pub(super) fn systems_table(target: &Target, outcomes: &[Outcome]) -> String {
    let mut s = String::new();
    writeln!(
        s,
        "| case | model | d | φ | N | L | e | runs | t_end | θ fit: E (t) | ζ fit: 1/m (t) | directory |"
    )
    .unwrap();
    writeln!(s, "|---|---|---|---|---|---|---|---|---|---|---|---|").unwrap();
    for (case, outcome) in target.cases.iter().zip(outcomes) {
        let p = &case.plan.sim;
        let (model, e) = match p.model {
            Model::Bam => ("BAM", "—".to_string()),
            Model::Ggm => ("GGM", format!("{}", p.e)),
        };
        let ranges = match &outcome.analysis {
            Ok(a) => {
                let f = |r: &crate::analysis::report::FitRange| {
                    format!(
                        "{:.3e}–{:.3e} ({:.3e}–{:.3e})",
                        r.min, r.max, r.t_min, r.t_max
                    )
                };
                format!("{} | {}", f(&a.report.theta_range), f(&a.report.zeta_range))
            }
            Err(_) => "— | —".into(),
        };
        writeln!(
            s,
            "| {} | {model} | {} | {:.4} | {} | {:.1} | {e} | {} | {:.0e} | {ranges} | `{}` |",
            case.label,
            p.dim,
            p.phi,
            p.n,
            p.box_len,
            outcome.ensemble.num_runs(),
            case.plan.t_end,
            outcome.dir.display()
        )
        .unwrap();
    }
    s
}

pub(super) fn markdown(
    target: &Target,
    outcomes: &[Outcome],
    args: &PaperArgs,
    wall_seconds: f64,
    figure_notes: &[String],
) -> String {
    let cores = std::thread::available_parallelism().map_or(1, |n| n.get());
    let mut s = String::new();
    writeln!(s, "# {}\n", target.title).unwrap();
    writeln!(s, "{}\n", target.description).unwrap();
    writeln!(
        s,
        "Made by `{}` (clump {}, target {}) in {:.0} s of wall time on {cores} core(s); {} scale.\n",
        command_line(args),
        env!("CARGO_PKG_VERSION"),
        target.source,
        wall_seconds,
        args.scale
    )
    .unwrap();
    writeln!(s, "## Exponents\n").unwrap();
    s.push_str(&results_table(target, outcomes));
    writeln!(
        s,
        "\nθ and ζ are the intercepts of linear fits θᵢ = θ − A·E and ζᵢ = ζ − C/m to the \
         instantaneous exponents of the ensemble mean (Huse's method, as in the paper), over \
         automatically chosen linear ranges (the finite-size end where fewer than 100 clusters \
         remain; the early transient cut where it bends the line significantly; for ζ the start \
         with the smallest estimated error, statistical plus the bias measured against the last \
         decade in 1/m). ± is the statistical error (jackknife over the runs); [..] is the \
         fit-range systematic measured from the data (the largest shift of the intercept when \
         one window of samples is dropped at either end, for ζ at least its shift to the whole \
         straight range and to the last decade). Both are errors of the number: their quadrature \
         sum is its total uncertainty. z is the slope of ln v_rms against ln m over the ζ \
         range.\n"
    )
    .unwrap();
    let ics = gas::ics_table(target, outcomes);
    if !ics.is_empty() {
        writeln!(s, "## Granular gas: the inhomogeneous cooling state\n").unwrap();
        s.push_str(&ics);
        writeln!(s, "\n{}\n", gas::ICS_EXPLANATION).unwrap();
    }
    let sensitivity = sensitivity_table(target, outcomes, false);
    let sensitivity_ics = sensitivity_table(target, outcomes, true);
    if !ics.is_empty() && !sensitivity_ics.is_empty() {
        writeln!(s, "## Granular gas: ζ_ICS against the cluster definition\n").unwrap();
        s.push_str(&sensitivity_ics);
        writeln!(
            s,
            "\nζ_ICS of each cluster definition over the samples of the run's own plateau, with \
             its shift from the run's own ζ_ICS and the jackknife error of the shift (see the next \
             table for the definitions).\n"
        )
        .unwrap();
    }
    if !sensitivity.is_empty() {
        writeln!(s, "## Granular gas: ζ against the cluster definition\n").unwrap();
        s.push_str(&sensitivity);
        writeln!(
            s,
            "\nThe GGM mass is the mean mass of the clusters, regions denser than φ_c on a grid \
             (docs/models.md, \"Clusters of the granular gas\"). Each column refits ζ with the mass of another \
             definition over the same samples as the run's own (so that a shift measures the \
             definition, not a different range): φ_c × 0.8 and × 1.2, the grid cell × 0.5 and \
             × 2. Entries are ζ, and below it the shift from the run's own definition with its \
             jackknife error over the runs (the variants are measured on the same \
             configurations, so the shift is better determined than ζ itself).\n"
        )
        .unwrap();
    }
    writeln!(s, "## Systems and fit ranges\n").unwrap();
    s.push_str(&systems_table(target, outcomes));
    if !target.figures.is_empty() {
        writeln!(s, "\n## Figures\n").unwrap();
        for fig in &target.figures {
            if target.figures.len() > 1 {
                writeln!(s, "### {}\n", fig.title).unwrap();
            }
            writeln!(s, "![{}]({}/{})\n", fig.title, target.name, fig.file).unwrap();
        }
    }
    let mut notes: Vec<String> = target.notes.clone();
    notes.extend(figure_notes.iter().cloned());
    // The same remark about several cases is listed once, with their labels.
    let mut remarks: Vec<(String, Vec<&str>)> = Vec::new();
    for (case, outcome) in target.cases.iter().zip(outcomes) {
        // The analysis report repeats the ensemble's notes.
        let case_notes = match &outcome.analysis {
            Ok(a) => a.report.notes.clone(),
            Err(e) => outcome
                .ensemble
                .notes
                .iter()
                .cloned()
                .chain([format!("no exponents: {e}")])
                .collect(),
        };
        for note in case_notes {
            match remarks.iter_mut().find(|(n, _)| *n == note) {
                Some((_, labels)) => labels.push(&case.label),
                None => remarks.push((note, vec![&case.label])),
            }
        }
    }
    notes.extend(
        remarks
            .into_iter()
            .map(|(note, labels)| format!("{}: {note}", labels.join(", "))),
    );
    if !notes.is_empty() {
        writeln!(s, "\n## Notes\n").unwrap();
        for n in notes {
            writeln!(s, "- {n}").unwrap();
        }
    }
    s
}
