//! Drawing a run: its pictures at the asked times, its movie, its space-time diagram, with a
//! progress line on a terminal.

use super::{Plan, Target};
use crate::cli::usage;
use crate::render::RenderError;
use crate::render::headless::Headless;
use crate::render::movie::{self, MovieWriter};
use crate::render::spacetime::SpacetimeDiagram;
use crate::run::snapshots::file_stem;
use crate::sim::{AnySimulation, SimError};
use indicatif::{ProgressBar, ProgressStyle};
use std::path::Path;

pub(super) fn render_frames(
    plan: &Plan,
    sim: &mut AnySimulation,
    headless: &mut Headless,
    progress: &Progress,
) -> anyhow::Result<()> {
    for &t in &plan.times {
        advance(sim, t, "--at", progress)?;
        let path = match &plan.target {
            Target::File(file) | Target::Movie { path: file, .. } => file.clone(),
            Target::Dir(dir) => dir.join(format!("{}.png", file_stem(t))),
        };
        progress.message(format!("t = {t}: drawing {}", path.display()));
        headless.render_png(
            &sim.snapshot(),
            &plan.view,
            plan.width,
            plan.height,
            plan.supersample,
            &path,
        )?;
        progress.println(format!("wrote {}", path.display()));
    }
    Ok(())
}

/// Each frame goes to the movie as soon as it is drawn; none is kept.
pub(super) fn render_movie(
    plan: &Plan,
    sim: &mut AnySimulation,
    headless: &mut Headless,
    progress: &Progress,
    mut movie: MovieWriter,
    path: &Path,
) -> anyhow::Result<()> {
    let n = plan.times.len();
    for (k, &t) in plan.times.iter().enumerate() {
        advance(sim, t, "the frame at t =", progress)?;
        progress.message(format!("t = {t}: drawing frame {} of {n}", k + 1));
        let frame = headless.render_image(
            &sim.snapshot(),
            &plan.view,
            plan.width,
            plan.height,
            plan.supersample,
        )?;
        movie.push(frame)?;
    }
    movie.finish()?;
    progress.println(format!(
        "wrote {}: {n} frames from t = {} to {}, their times in {}",
        path.display(),
        plan.times[0],
        plan.times[n - 1],
        movie::times_path(path).display()
    ));
    Ok(())
}

pub(super) fn render_spacetime(
    plan: &Plan,
    sim: &mut AnySimulation,
    rows: u32,
    progress: &Progress,
) -> anyhow::Result<()> {
    let end = plan.times.last().copied().unwrap_or_default();
    let mut diagram = SpacetimeDiagram::new(&plan.view, plan.width, rows as usize)?;
    for k in 0..rows {
        // The last row lands exactly on `end`, not on a rounded multiple of the step.
        let t = if k + 1 == rows {
            end
        } else {
            end * k as f64 / (rows - 1) as f64
        };
        advance(sim, t, "--at", progress)?;
        diagram.push(&sim.snapshot())?;
    }
    let image = diagram.image()?;
    let path = match &plan.target {
        Target::File(file) | Target::Movie { path: file, .. } => file.clone(),
        Target::Dir(dir) => dir.join("spacetime.png"),
    };
    image.save(&path).map_err(|source| RenderError::Png {
        path: path.clone(),
        source,
    })?;
    progress.println(format!("wrote {}", path.display()));
    Ok(())
}

/// Runs to `t` in steps of at most a factor 1.25 in time, so that the progress message moves;
/// extra stops do not change the dynamics (each event happens at its own time). `what` comes
/// before the time in a refusal, e.g. the flag that gave it.
fn advance(sim: &mut AnySimulation, t: f64, what: &str, progress: &Progress) -> anyhow::Result<()> {
    while sim.time() < t {
        let next = if progress.visible() {
            (sim.time() * 1.25).max(sim.time() + 0.1).min(t)
        } else {
            t
        };
        match sim.advance_to(next) {
            Ok(()) => {}
            // A time past the end of the physics is asked for: the flags' fault.
            Err(e @ SimError::FiniteSize { .. }) => {
                return Err(usage(format!(
                    "cannot draw {what} {t}: {e}; choose earlier times or a larger --box"
                )));
            }
            Err(e) => return Err(e.into()),
        }
        let m = sim.measure();
        progress.message(format!(
            "t = {:.4e} of {t}, {} particles, {} collisions",
            sim.time(),
            m.n_particles,
            m.collisions
        ));
    }
    Ok(())
}

/// A spinner on a terminal; nothing otherwise.
pub(super) struct Progress(Option<ProgressBar>);

impl Progress {
    pub(super) fn new(visible: bool) -> Self {
        Self(visible.then(|| {
            let bar = ProgressBar::new_spinner();
            bar.set_style(
                ProgressStyle::with_template("{elapsed_precise} {spinner} {msg}")
                    .expect("the progress template is valid"),
            );
            bar.enable_steady_tick(std::time::Duration::from_millis(200));
            bar
        }))
    }

    pub(super) fn visible(&self) -> bool {
        self.0.is_some()
    }

    pub(super) fn message(&self, text: String) {
        if let Some(bar) = &self.0 {
            bar.set_message(text);
        }
    }

    /// Above the spinner on a terminal, to stderr otherwise.
    pub(super) fn println(&self, text: String) {
        match &self.0 {
            Some(bar) => bar.println(text),
            None => eprintln!("{text}"),
        }
    }

    pub(super) fn finish(&self) {
        if let Some(bar) = &self.0 {
            bar.finish_and_clear();
        }
    }
}
