//! `clump explore`: the explorer's flags, the system they name, and the frame-rate report of a
//! run with `--frames`.

use std::path::PathBuf;

use clap::Args;

use super::{ModelArgs, usage};
use crate::explorer::worker::Speed;
use crate::explorer::{self, DEFAULT_DECADES, DEFAULT_PRESET, WindowOptions};
use crate::render::movie::{self, MovieFormat};
use crate::run::preset::Preset;
use crate::run::system::SystemSpec;

#[derive(Args, Clone, Debug)]
pub struct ExploreArgs {
    #[command(flatten)]
    pub model: ModelArgs,
    /// A built-in preset (clustering, fig1, fig6, fig10, ggm-1d, ggm-2d, maxwell, haff,
    /// aggregation-1d/2d/3d) or the path of a preset file; instead of the model flags
    #[arg(long, conflicts_with_all = [
        "model", "dim", "phi", "n", "box_len", "e", "seed", "tc", "elastic_below", "velocities",
    ])]
    pub preset: Option<String>,
    /// Decades of simulated time per wall-clock second, from t = 0.01 on: the default pace
    /// (0.5), which gives each decade of the power-law dynamics the same wall time
    #[arg(long, conflicts_with_all = ["speed", "flat_out"])]
    pub decades: Option<f64>,
    /// Simulated time per wall-clock second, at an even pace
    #[arg(long, conflicts_with = "flat_out")]
    pub speed: Option<f64>,
    /// Run the simulation as fast as it goes
    #[arg(long)]
    pub flat_out: bool,
    /// Draw this many frames of the running system, print the frame rate and exit
    #[arg(long)]
    pub frames: Option<u64>,
    /// With --frames: save the last frame, panels included, as this PNG
    #[arg(long, requires = "frames")]
    pub screenshot: Option<PathBuf>,
    /// Record the scene into this movie from the first frame until the window closes: OUT.gif
    /// or OUT.mp4 (needs ffmpeg), 640 × 640 pixels, a frame per new picture (at most 20 a
    /// second), each stamped with its time; as the Record button does
    #[arg(long, value_name = "OUT")]
    pub record: Option<PathBuf>,
    /// Size of the panels' text and controls: 1 as drawn, larger for a projector or a lecture
    /// hall (1.5 to 2); with `p` hiding the panels the scene takes the whole window
    #[arg(long, default_value_t = 1.0)]
    pub ui_scale: f32,
    /// Window size in pixels, WIDTHxHEIGHT
    #[arg(long, default_value = "1280x800", value_parser = parse_size)]
    pub window: [u32; 2],
}

impl ExploreArgs {
    /// The arguments of a bare `clump explore`.
    pub fn defaults() -> Self {
        use clap::FromArgMatches;
        let command = Self::augment_args(clap::Command::new("explore"));
        command
            .try_get_matches_from(["explore"])
            .and_then(|m| Self::from_arg_matches(&m))
            .expect("every explore flag is optional or has a default")
    }

    /// The preset to show: the one named, one made of the model flags, or the default.
    fn preset(&self) -> anyhow::Result<Preset> {
        if let Some(name) = &self.preset {
            return Preset::load(name).map_err(|e| usage(e.to_string()));
        }
        let m = &self.model;
        // The flags with defaults count as given where they differ from them.
        let any_model_flag = m.spec() != SystemSpec::default();
        if !any_model_flag {
            return Preset::load(DEFAULT_PRESET).map_err(|e| usage(e.to_string()));
        }
        let config = m.to_config()?;
        Ok(Preset {
            name: format!("{:?}-{}d", config.model, config.dim).to_lowercase(),
            description: format!(
                "{} in {}D, φ = {:.4}, N = {}, L = {:.4}",
                match config.model {
                    crate::sim::Model::Bam => "ballistic aggregation".to_string(),
                    crate::sim::Model::Ggm => format!("granular gas e = {}", config.e),
                },
                config.dim,
                config.phi,
                config.n,
                config.box_len
            ),
            model: config.model,
            dim: config.dim,
            phi: config.phi,
            n: m.n,
            box_len: m.box_len,
            e: Some(m.e),
            seed: Some(m.seed),
            tc: Some(m.tc),
            elastic_below: Some(m.elastic_below),
            velocities: Some(m.velocities),
            t_end: None,
            stops: Vec::new(),
            color_by: None,
            watch: None,
            crop: None,
            camera: None,
            slab: None,
        })
    }
}

fn parse_size(text: &str) -> Result<[u32; 2], String> {
    let bad = || format!("`{text}` is not a window size; give WIDTHxHEIGHT, e.g. 1280x800");
    let (w, h) = text.split_once(['x', 'X']).ok_or_else(bad)?;
    let (w, h): (u32, u32) = (w.parse().map_err(|_| bad())?, h.parse().map_err(|_| bad())?);
    if !(64..=16384).contains(&w) || !(64..=16384).contains(&h) {
        return Err(format!(
            "`{text}`: each side must be between 64 and 16384 pixels"
        ));
    }
    Ok([w, h])
}

/// `clump explore`: opens the window on the system the arguments name.
pub fn execute(args: &ExploreArgs) -> anyhow::Result<()> {
    let preset = args.preset()?;
    if let Some(speed) = args.speed
        && !(speed > 0.0 && speed.is_finite())
    {
        return Err(usage(format!(
            "--speed {speed} must be a finite simulated time per second > 0"
        )));
    }
    if let Some(decades) = args.decades
        && !(decades > 0.0 && decades.is_finite())
    {
        return Err(usage(format!(
            "--decades {decades} must be a finite number of decades per second > 0"
        )));
    }
    if args.frames == Some(0) {
        return Err(usage("--frames 0: give at least one frame"));
    }
    if let Some(path) = &args.record {
        match MovieFormat::from_path(path) {
            None => {
                return Err(usage(format!(
                    "--record {}: a recording is OUT.gif or OUT.mp4",
                    path.display()
                )));
            }
            Some(MovieFormat::Mp4) if !movie::ffmpeg_available() => {
                return Err(usage(format!(
                    "--record {}: an MP4 needs ffmpeg with libx264; install the Debian package \
                     ffmpeg, or record a .gif",
                    path.display()
                )));
            }
            Some(_) => {}
        }
    }
    if !(0.5..=4.0).contains(&args.ui_scale) {
        return Err(usage(format!(
            "--ui-scale {} must lie between 0.5 and 4",
            args.ui_scale
        )));
    }
    let speed = match (args.flat_out, args.speed, args.decades) {
        (true, _, _) => Speed::FlatOut,
        (_, Some(rate), _) => Speed::Rate(rate),
        (_, _, decades) => Speed::Log(decades.unwrap_or(DEFAULT_DECADES)),
    };
    let window = WindowOptions {
        title: preset.name.clone(),
        size: args.window,
        frames: args.frames,
        screenshot: args.screenshot.clone(),
        record: args.record.clone(),
        ui_scale: args.ui_scale,
    };
    let outcome = explorer::open(&preset, speed, window)?;
    if args.frames.is_some() {
        let fps = outcome.frames as f64 / outcome.seconds.max(1e-9);
        println!(
            "explorer: {} frames in {:.2} s: {fps:.1} frames per second; {} particles in {}D \
             on {}; simulation {:.3e} collisions/s",
            outcome.frames,
            outcome.seconds,
            outcome.particles,
            outcome.dim,
            outcome.adapter,
            outcome.collision_rate
        );
        let rect = |r: Option<[f32; 4]>| {
            r.map_or("none".to_string(), |r| {
                format!("{:.0},{:.0},{:.0},{:.0}", r[0], r[1], r[2], r[3])
            })
        };
        println!(
            "final: t = {:.6e}, N = {}, {}",
            outcome.time,
            outcome.particles,
            outcome.state.as_deref().unwrap_or("not started")
        );
        println!(
            "layout: scene {} plots {}",
            rect(outcome.scene_rect),
            rect(outcome.plots_rect)
        );
        println!("view: {}", outcome.view);
    }
    match outcome.recorded {
        Some(Ok((path, frames))) => {
            eprintln!("recorded {frames} frames into {}", path.display());
            Ok(())
        }
        Some(Err(why)) if args.record.is_some() => {
            anyhow::bail!("the recording was not written: {why}")
        }
        _ => Ok(()),
    }
}
