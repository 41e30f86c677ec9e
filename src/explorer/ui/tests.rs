//! The panels' tests: the form, the keys, the presets' pauses and texts, the space-time
//! diagram, the exports.

use egui::{Pos2, Vec2};
use egui_plot::GridInput;

use super::form::*;
use super::plots::*;
use super::*;
use crate::explorer::worker::{SPACETIME_ROWS, SPACETIME_WIDTH};
use crate::render::spacetime::RodRow;
use crate::render::{Camera2d, ColorRange};
use crate::sim::VelocityDistribution;

use crate::sim::CollapseGuard;

fn form() -> Form {
    Form::from_config(
        &SimConfig::new(
            Model::Ggm,
            2,
            0.3,
            crate::sim::SystemSize::Particles(1000),
            0.8,
            CollapseGuard::default(),
            1,
            VelocityDistribution::Gaussian,
        )
        .unwrap(),
        false,
    )
}

#[test]
fn a_valid_form_gives_its_config() {
    let c = form().validate(0.0).unwrap();
    assert_eq!((c.n, c.dim, c.e), (1000, 2, 0.8));
}

#[test]
fn invalid_values_are_refused_with_the_engines_reason_and_their_field() {
    let mut f = form();
    f.phi = "1.5".into();
    let (message, field) = f.validate(0.0).unwrap_err();
    assert!(message.contains("--phi 1.5"), "{message}");
    assert_eq!(field, Some(Field::Phi));
    let mut f = form();
    f.e = "abc".into();
    assert_eq!(f.validate(0.0).unwrap_err().1, Some(Field::E));
    let mut f = form();
    f.size = "1".into();
    assert_eq!(f.validate(0.0).unwrap_err().1, Some(Field::Size));
    let mut f = form();
    f.e = "1.2".into();
    assert_eq!(f.validate(0.0).unwrap_err().1, Some(Field::E));
}

fn panels() -> Panels {
    let preset = Preset::load("haff").unwrap();
    let config = preset.config().unwrap();
    Panels::new(&preset, config, true, Speed::FlatOut)
}

/// One egui pass of the panels with these input events, headless.
fn pass(ctx: &egui::Context, panels: &mut Panels, events: Vec<egui::Event>) -> Vec<Action> {
    let input = egui::RawInput {
        screen_rect: Some(Rect::from_min_size(Pos2::ZERO, Vec2::new(1280.0, 800.0))),
        events,
        ..Default::default()
    };
    let scene = SceneImage {
        texture: None,
        scale: None,
    };
    let (mut output, actions) = panels.run(ctx, input, scene);
    output.textures_delta.clear();
    actions
}

fn key(key: Key) -> egui::Event {
    egui::Event::Key {
        key,
        physical_key: None,
        pressed: true,
        repeat: false,
        modifiers: egui::Modifiers::NONE,
    }
}

/// The very first frame lays out its collapsing headers in a pass that egui discards and runs
/// again without the input: a key pressed then still acts.
#[test]
fn a_key_in_a_discarded_pass_still_acts() {
    let ctx = egui::Context::default();
    let mut p = panels();
    assert_eq!(
        pass(&ctx, &mut p, vec![key(Key::Space)]),
        vec![Action::Send(Command::Pause)]
    );
}

/// `p` hides both side panels, so that the scene takes the window's width (a projector), and
/// brings them back.
#[test]
fn the_panels_hide_and_the_scene_takes_their_room() {
    let ctx = egui::Context::default();
    let mut p = panels();
    pass(&ctx, &mut p, vec![]);
    let width = |r: Option<Rect>| r.expect("a scene").width();
    let with_panels = width(p.scene_rect);
    assert!(p.plots_rect.is_some());
    pass(&ctx, &mut p, vec![key(Key::P)]);
    pass(&ctx, &mut p, vec![]);
    assert!(p.plots_rect.is_none(), "the plots are hidden");
    // The window is 1280 points wide; the panels took 290 + 400 and their margins.
    assert!(
        width(p.scene_rect) > with_panels + 650.0,
        "{} against {with_panels}",
        width(p.scene_rect)
    );
    pass(&ctx, &mut p, vec![key(Key::P)]);
    pass(&ctx, &mut p, vec![]);
    assert!(p.plots_rect.is_some(), "the plots are back");
    assert!((width(p.scene_rect) - with_panels).abs() < 1.0);
}

#[test]
fn the_keys_pause_step_and_reset() {
    let ctx = egui::Context::default();
    let mut p = panels();
    pass(&ctx, &mut p, vec![]);
    assert_eq!(
        pass(&ctx, &mut p, vec![key(Key::Space)]),
        vec![Action::Send(Command::Pause)]
    );
    assert_eq!(
        pass(&ctx, &mut p, vec![key(Key::Space)]),
        vec![Action::Send(Command::Run)]
    );
    assert_eq!(
        pass(&ctx, &mut p, vec![key(Key::S)]),
        vec![Action::Send(Command::Step(1.0))]
    );
    let config = p.config.clone();
    assert_eq!(
        pass(&ctx, &mut p, vec![key(Key::R)]),
        vec![Action::Send(Command::Reset(Box::new(config)))]
    );
    assert!(pass(&ctx, &mut p, vec![]).is_empty());
}

/// A frame of run `run` at time `t` in `state`, of no particles.
fn frame(run: u64, t: f64, state: RunState) -> Frame {
    Frame {
        run,
        snapshot: crate::snapshot::Snapshot::default(),
        measurements: crate::sim::Measurements {
            time: t,
            collisions: 0,
            n_particles: 0,
            kinetic_energy: 0.0,
            temperature: 0.0,
            v_rms: 0.0,
            total_mass: 0.0,
            virial: 0.0,
        },
        counters: Default::default(),
        collision_rate: 0.0,
        state,
    }
}

#[test]
fn frames_of_a_replaced_run_are_dropped() {
    let mut p = panels();
    let config = p.config.clone();
    p.on_report(Report::Started { run: 3, config });
    p.on_frame(frame(2, 0.0, RunState::Running));
    assert!(p.frame().is_none());
    p.on_frame(frame(3, 0.0, RunState::Running));
    assert_eq!(p.frame().map(|f| f.run), Some(3));
}

/// Every text one pass of the panels draws.
fn texts(ctx: &egui::Context, panels: &mut Panels) -> Vec<String> {
    fn collect(shape: &egui::Shape, out: &mut Vec<String>) {
        match shape {
            egui::Shape::Text(text) => out.push(text.galley.text().to_string()),
            egui::Shape::Vec(shapes) => shapes.iter().for_each(|s| collect(s, out)),
            _ => {}
        }
    }
    let input = egui::RawInput {
        screen_rect: Some(Rect::from_min_size(Pos2::ZERO, Vec2::new(1280.0, 800.0))),
        ..Default::default()
    };
    let mut output = ctx.run_ui(input, |ui| {
        panels.show(
            ui,
            SceneImage {
                texture: None,
                scale: None,
            },
        );
    });
    output.textures_delta.clear();
    let mut out = Vec::new();
    for clipped in &output.shapes {
        collect(&clipped.shape, &mut out);
    }
    out
}

/// Panels for `preset`, its run started.
fn started(preset: Preset, speed: Speed) -> Panels {
    let config = preset.config().unwrap();
    let mut p = Panels::new(&preset, config.clone(), true, speed);
    p.on_report(Report::Started { run: 0, config });
    p
}

/// A preset of a teacher's own: a small 2D BAM with a stop on the way.
fn own_preset() -> Preset {
    let text = "description = \"mine\"\nmodel = \"bam\"\ndim = 2\nphi = 0.08\nn = 2000\n\
                t-end = 1000\nstops = [100]\nwatch = \"The big ones grow. Watch them.\"\n";
    Preset::parse(text, "mine.toml").unwrap()
}

#[test]
fn the_what_to_watch_text_of_every_builtin_preset_is_shown() {
    for name in preset::builtin_names() {
        let preset = Preset::load(name).unwrap();
        let watch = preset.watch.clone().unwrap();
        let ctx = egui::Context::default();
        let mut p = started(preset, Speed::Log(DEFAULT_DECADES));
        // Twice: a collapsing header lays itself out on the first pass.
        texts(&ctx, &mut p);
        let shown = texts(&ctx, &mut p);
        assert!(shown.contains(&watch), "{name}: {watch}");
    }
}

#[test]
fn a_presets_watch_text_is_shown_and_another_system_gets_its_models() {
    let ctx = egui::Context::default();
    let mut p = started(own_preset(), Speed::FlatOut);
    texts(&ctx, &mut p);
    let shown = texts(&ctx, &mut p);
    assert!(
        shown.iter().any(|t| t == "The big ones grow. Watch them."),
        "{shown:?}"
    );
    let mut config = p.config.clone();
    config.dim = 3;
    p.on_report(Report::Started { run: 1, config });
    let shown = texts(&ctx, &mut p);
    assert!(
        shown
            .iter()
            .any(|t| t.starts_with("Ballistic aggregation in 3D")),
        "{shown:?}"
    );
}

#[test]
fn a_preset_pauses_at_its_stops_then_at_its_end() {
    let ctx = egui::Context::default();
    let mut p = started(own_preset(), Speed::Log(DEFAULT_DECADES));
    assert_eq!(p.initial_commands(), vec![Command::PauseAt(Some(100.0))]);
    p.on_frame(frame(0, 100.0, RunState::Paused(Pause::At(100.0))));
    assert_eq!(p.take_commands(), vec![Command::PauseAt(Some(1000.0))]);
    assert!(p.take_commands().is_empty(), "once");
    let shown = texts(&ctx, &mut p);
    assert!(
        shown
            .iter()
            .any(|t| t == "See What to watch. Run goes on to t = 1000."),
        "{shown:?}"
    );
    assert_eq!(
        p.state_text().unwrap(),
        "paused at t = 1.000000e2, a stop of this preset"
    );
    p.on_frame(frame(0, 1000.0, RunState::Paused(Pause::At(1000.0))));
    assert_eq!(
        p.state_text().unwrap(),
        "paused at the end time t = 1.000000e3"
    );
    // A reset starts from the first stop again.
    let config = p.config.clone();
    assert_eq!(
        pass(&ctx, &mut p, vec![key(Key::R)]),
        vec![
            Action::Send(Command::PauseAt(Some(100.0))),
            Action::Send(Command::Reset(Box::new(config)))
        ]
    );
}

#[test]
fn finite_size_is_said_in_the_status_line_and_a_banner() {
    let ctx = egui::Context::default();
    let mut p = started(own_preset(), Speed::Log(DEFAULT_DECADES));
    let reached = FiniteSize {
        time: 1467.8,
        why: "fewer than 100 spheres are left (99)".into(),
    };
    p.on_report(Report::FiniteSize {
        run: 0,
        reached: reached.clone(),
    });
    p.on_frame(frame(
        0,
        reached.time,
        RunState::Paused(Pause::FiniteSize(reached)),
    ));
    let shown = texts(&ctx, &mut p);
    let has = |part: &str| shown.iter().any(|t| t.contains(part));
    assert!(has("finite size reached  "), "status line: {shown:?}");
    assert!(has("Finite size reached at t = 1.4678e3"), "{shown:?}");
    assert!(has("bigger box"), "what to change: {shown:?}");
    assert!(has("finite size"), "the plots' band: {shown:?}");
}

#[test]
fn in_log_time_a_step_multiplies_the_time() {
    let ctx = egui::Context::default();
    let mut p = started(Preset::load("haff").unwrap(), Speed::Log(DEFAULT_DECADES));
    pass(&ctx, &mut p, vec![]);
    assert_eq!(
        pass(&ctx, &mut p, vec![key(Key::S)]),
        vec![Action::Send(Command::StepFactor(2.0))]
    );
}

/// A 1D system of two rods, at time `t`.
fn rods(t: f64, box_len: f64) -> crate::snapshot::Snapshot {
    crate::snapshot::Snapshot {
        time: t,
        dim: 1,
        box_len,
        positions: vec![[1.0, 0.0, 0.0], [box_len as f32 / 2.0, 0.0, 0.0]],
        velocities: vec![[1.0, 0.0, 0.0]; 2],
        diameters: vec![1.0; 2],
        masses: vec![1.0, 2.0],
    }
}

/// The worker's report of `snapshot` as the row `index · dt` after the diagram's first,
/// drawn with view `view`.
fn row_report(
    p: &Panels,
    view: u64,
    index: u64,
    dt: f64,
    snapshot: &crate::snapshot::Snapshot,
) -> Report {
    let camera = Camera2d::whole_box(snapshot.box_len);
    let row = RodRow::new(snapshot, &p.coloring, camera, SPACETIME_WIDTH).unwrap();
    Report::SpacetimeRow {
        run: 0,
        view,
        index,
        dt,
        time: snapshot.time,
        row,
    }
}

/// Panels for the 1D granular-gas preset past their first frame, its run started.
fn started_1d() -> (Panels, SimConfig) {
    let preset = Preset::load("ggm-1d").unwrap();
    let config = preset.config().unwrap();
    let mut p = Panels::new(&preset, config.clone(), true, Speed::FlatOut);
    pass(&egui::Context::default(), &mut p, vec![]);
    p.on_report(Report::Started {
        run: 0,
        config: config.clone(),
    });
    (p, config)
}

fn spacetime_times(p: &Panels) -> Vec<f64> {
    p.spacetime.rows.iter().map(|row| row.t).collect()
}

#[test]
fn the_space_time_diagram_keeps_its_rows_evenly_spaced() {
    let (mut p, config) = started_1d();
    let l = config.box_len;
    let dt0 = super::super::worker::SPACETIME_DT0;
    let row = |p: &mut Panels, index: u64, dt: f64| {
        let report = row_report(p, 0, index, dt, &rods(index as f64 * dt, l));
        p.on_report(report)
    };
    for k in 0..10 {
        row(&mut p, k, dt0);
    }
    let even = |n: u64, step: f64| (0..n).map(|k| k as f64 * step).collect::<Vec<_>>();
    assert_eq!(spacetime_times(&p), even(10, dt0));
    // The worker doubled its spacing after the row at 9 dt0: the next is at 10 dt0, and
    // the rows at odd multiples of dt0 go.
    row(&mut p, 5, 2.0 * dt0);
    row(&mut p, 6, 2.0 * dt0);
    assert_eq!(spacetime_times(&p), even(7, 2.0 * dt0));
    assert_eq!(p.spacetime.dt, 2.0 * dt0);
    // A row that does not follow the last by dt starts the diagram afresh.
    row(&mut p, 8, 2.0 * dt0);
    assert_eq!(spacetime_times(&p), vec![16.0 * dt0]);
    // Rows of a replaced run, or drawn with a replaced view, are not shown.
    let Report::SpacetimeRow { row: rods_row, .. } = row_report(&p, 0, 9, 2.0 * dt0, &rods(0.0, l))
    else {
        unreachable!()
    };
    for (run, view) in [(7, 0), (0, 1)] {
        p.on_report(Report::SpacetimeRow {
            run,
            view,
            index: 9,
            dt: 2.0 * dt0,
            time: 18.0 * dt0,
            row: rods_row.clone(),
        });
    }
    assert_eq!(spacetime_times(&p).len(), 1);
    // A long run keeps the newest rows, still evenly spaced.
    for k in 9..9 + 2 * SPACETIME_ROWS as u64 {
        row(&mut p, k, 2.0 * dt0);
    }
    let times = spacetime_times(&p);
    assert_eq!(times.len(), SPACETIME_ROWS);
    assert!(times.windows(2).all(|w| w[1] - w[0] == 2.0 * dt0));
    assert_eq!(
        times.last(),
        Some(&((8 + 2 * SPACETIME_ROWS) as f64 * 2.0 * dt0))
    );
}

/// A new view started the diagram at the present time, off the spacing's multiples: the
/// rows are spaced from there.
#[test]
fn a_space_time_diagram_started_at_any_time_keeps_its_rows_evenly_spaced() {
    let (mut p, config) = started_1d();
    let (l, origin) = (config.box_len, 1.3);
    let dt0 = super::super::worker::SPACETIME_DT0;
    let at = |index: u64, dt: f64| origin + index as f64 * dt;
    for k in 0..10 {
        let report = row_report(&p, 0, k, dt0, &rods(at(k, dt0), l));
        p.on_report(report);
    }
    for k in [5, 6] {
        let report = row_report(&p, 0, k, 2.0 * dt0, &rods(at(k, 2.0 * dt0), l));
        p.on_report(report);
    }
    let expected: Vec<f64> = (0..7).map(|k| at(k, 2.0 * dt0)).collect();
    assert_eq!(spacetime_times(&p), expected);
}

#[test]
fn a_value_keeps_its_colour_down_the_space_time_diagram() {
    let (mut p, config) = started_1d();
    p.coloring = Coloring {
        by: ColorBy::Mass,
        range: ColorRange::Auto,
        log_scale: false,
        ..p.coloring
    };
    let l = config.box_len;
    let dt = super::super::worker::SPACETIME_DT0;
    // The first row holds masses 1 and 2; the second also a mass of 5, which widens the
    // range: the first row's rods must then be coloured as the second's.
    let mut wider = rods(dt, l);
    wider.positions.push([l as f32 * 0.75, 0.0, 0.0]);
    wider.velocities.push([0.0; 3]);
    wider.diameters.push(1.0);
    wider.masses.push(5.0);
    let background = p.view().background;
    for (index, snapshot) in [rods(0.0, l), wider].into_iter().enumerate() {
        let report = row_report(&p, 0, index as u64, dt, &snapshot);
        p.on_report(report);
        p.spacetime.pixels(&p.coloring, background);
    }
    let pixels = p.spacetime.pixels(&p.coloring, background);
    let width = SPACETIME_WIDTH as usize;
    let pixel = |row: usize, x: f64| {
        let column = (x / l * width as f64) as usize;
        &pixels[4 * (row * width + column)..][..4]
    };
    for x in [1.0, l / 2.0] {
        assert_eq!(pixel(0, x), pixel(1, x), "the rod at {x}");
    }
    assert_ne!(
        pixel(0, 1.0),
        pixel(0, l / 2.0),
        "masses 1 and 2 told apart"
    );
}

#[test]
fn the_exports_go_to_the_export_folder_and_report_back() {
    let mut p = panels();
    let dir = std::env::temp_dir().join(format!("clump-ui-export-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    p.export_dir = dir.to_string_lossy().into_owned();
    let config = p.config.clone();
    p.on_report(Report::Started { run: 0, config });
    let row = |t: f64| crate::observe::Row {
        t,
        collisions: 0,
        n_particles: 10,
        kinetic_energy: 1.0,
        energy_ratio: 1.0,
        temperature: 1.0,
        v_rms: 1.0,
        mean_mass: 1.0,
        virial: 0.0,
    };
    for (t, scheduled) in [(0.0, true), (0.01, true), (0.015, false)] {
        p.on_report(Report::Sample {
            run: 0,
            row: row(t),
            scheduled,
        });
    }
    let path = p.export_csv().unwrap();
    assert_eq!(path, dir.join("clump-haff-timeseries.csv"));
    let rows = crate::io::read_timeseries(&path).unwrap();
    assert_eq!(rows, vec![row(0.0), row(0.01)], "the scheduled rows only");
    assert_eq!(
        p.export_checkpoint(),
        Action::Send(Command::ExportCheckpoint {
            folder: dir.clone(),
            prefix: "clump-haff".into(),
        })
    );
    p.on_report(Report::Exported {
        run: 0,
        result: Err("x already holds files".into()),
    });
    assert_eq!(
        p.message,
        Some(("checkpoint not written: x already holds files".into(), true))
    );
    p.on_report(Report::Exported {
        run: 0,
        result: Ok(dir.join("c")),
    });
    assert_eq!(
        p.message,
        Some((format!("saved {}", dir.join("c").display()), false))
    );
}

#[test]
fn log_grid_marks_decades_and_minor_ticks_inside_the_range() {
    let marks = log_grid(GridInput {
        bounds: (-0.5, 1.2),
        base_step_size: 0.01,
    });
    assert!(marks.iter().all(|m| (-0.5..=1.2).contains(&m.value)));
    let decades: Vec<f64> = marks
        .iter()
        .filter(|m| m.step_size == 1.0)
        .map(|m| m.value)
        .collect();
    assert_eq!(decades, vec![0.0, 1.0]);
    assert_eq!(decade_label(1.0), "1e1");
    assert_eq!(decade_label(2f64.log10()), "");
}

/// A recording goes to the export folder, named after the preset, the time and the format; its
/// end is reported as an export's is.
#[test]
fn a_recording_goes_to_the_export_folder_and_reports_its_end() {
    let mut p = panels();
    p.export_dir = "movies".into();
    assert_eq!(
        p.movie_path(),
        PathBuf::from("movies/clump-haff-t0.0000.gif")
    );
    p.movie_mp4 = true;
    assert_eq!(
        p.movie_path(),
        PathBuf::from("movies/clump-haff-t0.0000.mp4")
    );
    assert_eq!(p.movie_size(), [640, 640]);
    p.recording_started();
    assert!(p.recording);
    p.recording_ended(Ok(PathBuf::from("movies/m.gif")));
    assert!(!p.recording);
    assert_eq!(p.message, Some(("saved movies/m.gif".into(), false)));
    p.recording_ended(Err("a recording of 1 frame(s) is no movie".into()));
    assert_eq!(p.message.as_ref().map(|m| m.1), Some(true));
}
