//! Progress on a terminal: a bar for a run's stops and for an ensemble's runs; without a
//! terminal, a line per finished run of an ensemble.

use std::io::IsTerminal;
use std::path::Path;

use indicatif::{ProgressBar, ProgressStyle};

use crate::run::Summary;
use crate::run::drive::Watch;
use crate::run::ensemble::MemberWatch;

/// The progress bar of one run: its stops, with the time and collisions of the last sample.
pub struct RunBar(ProgressBar);

impl Default for RunBar {
    fn default() -> Self {
        Self(bar(0, "stops"))
    }
}

/// A bar of `len` steps counted in `unit`, with the elapsed time and a message.
fn bar(len: u64, unit: &str) -> ProgressBar {
    let bar = ProgressBar::new(len);
    bar.set_style(
        ProgressStyle::with_template(&format!(
            "{{elapsed_precise}} [{{bar:40}}] {{pos}}/{{len}} {unit} {{msg}}"
        ))
        .expect("the progress template is valid")
        .progress_chars("=> "),
    );
    bar
}

impl Watch for RunBar {
    fn begin(&self, stops: usize, done: usize) {
        self.0.set_length(stops as u64);
        self.0.set_position(done as u64);
    }

    fn stop(&self, sample: Option<(f64, u64)>) {
        if let Some((t, collisions)) = sample {
            self.0
                .set_message(format!("t = {t:.3e}, {collisions} collisions"));
        }
        self.0.inc(1);
    }

    fn end(&self) {
        self.0.finish_and_clear();
    }
}

/// Progress of many runs: a bar on a terminal, otherwise one line per finished run on stderr.
pub struct Progress {
    bar: Option<ProgressBar>,
    lines: bool,
}

impl Progress {
    pub fn new(total_runs: u64, quiet: bool) -> Self {
        if quiet {
            return Self {
                bar: None,
                lines: false,
            };
        }
        if std::io::stderr().is_terminal() {
            Self {
                bar: Some(bar(total_runs, "runs")),
                lines: false,
            }
        } else {
            Self {
                bar: None,
                lines: true,
            }
        }
    }

    pub fn finish(&self) {
        if let Some(bar) = &self.bar {
            bar.finish_and_clear();
        }
    }

    fn report(&self, line: String) {
        if let Some(bar) = &self.bar {
            bar.set_message(line);
            bar.inc(1);
        } else if self.lines {
            eprintln!("{line}");
        }
    }
}

impl MemberWatch for Progress {
    fn finished(&self, dir: &Path, summary: &Summary) {
        let stop = if summary.stopped_early.is_some() {
            " (finite-size limit)"
        } else {
            ""
        };
        self.report(format!(
            "{}: seed {}, t = {:.4e}{stop}, {} collisions, {:.1} s",
            dir.display(),
            summary.seed,
            summary.final_time,
            summary.collisions,
            summary.wall_seconds
        ));
    }

    fn reused(&self, dir: &Path) {
        self.report(format!("{}: already done, kept", dir.display()));
    }
}
