//! `atomcast bench playback`: in a real window (needs DISPLAY; Xvfb will do), the mean time per
//! trajectory frame while playing every frame in turn, each as soon as the last is on screen (read by
//! the stream thread, uploaded and drawn), against the same view static (the same frame redrawn), as a
//! ratio measured in one process, and the CPU seconds a paused, idle window uses over 5 s. Prints
//! figures; asserts nothing.

use std::path::PathBuf;
use std::time::Duration;

use anyhow::anyhow;

use crate::app::{BenchScript, ViewerOptions};

/// Arguments of `atomcast bench playback`.
#[derive(Debug, clap::Args)]
pub struct PlaybackArgs {
    /// A trajectory, or a topology then a trajectory; none: the bundled sample.
    pub files: Vec<PathBuf>,
    /// Redraws timed in the static phase, and trajectory frames shown in the playing phase (at
    /// least 1).
    #[arg(long, default_value_t = 60, value_parser = clap::value_parser!(u32).range(1..))]
    pub frames: u32,
    /// Seconds to sit paused and idle while measuring CPU time (0.1 or more).
    #[arg(long, default_value_t = 5.0, value_parser = parse_idle)]
    pub idle: f64,
    /// Window size, WxH.
    #[arg(long, default_value = "1280x800", value_parser = crate::cli::view::parse_size)]
    pub size: (u32, u32),
    /// What of each frame is drawn (`--select`, `--whole`), as `view` takes it.
    #[command(flatten)]
    pub shown: crate::cli::ShownArgs,
}

/// Run the benchmark and print its table.
pub fn run(args: PlaybackArgs) -> anyhow::Result<()> {
    crate::app::window::no_display_check()?;
    let (files, system, first) = crate::cli::view::open(&args.files, None)?;
    let atoms = system.topology.len();
    let frames_in_file = system.trajectory.frame_count();
    let (selection, center) = crate::cli::Shown::new(&args.shown, &system, 0)?.into_selections();
    let shown = selection.as_ref().map_or(atoms, crate::select::Selection::len);
    let options = ViewerOptions {
        files: files.clone(),
        size: args.size,
        bench: Some(BenchScript { frames: args.frames, idle: Duration::from_secs_f64(args.idle) }),
        selection,
        center,
        update_selection: args.shown.update_selection,
        whole: args.shown.makes_whole(),
        ..ViewerOptions::default()
    };
    let report = crate::app::run(system, first, options)?;
    let f = report.bench.ok_or_else(|| anyhow!("the benchmark script did not finish"))?;
    let names: Vec<String> = files.iter().map(|p| p.display().to_string()).collect();
    println!(
        "bench playback: {} ({atoms} atoms, {shown} drawn, {frames_in_file} frames), window {}x{}",
        names.join(" + "),
        args.size.0,
        args.size.1
    );
    println!("| phase | mean frame time | redraws/s |");
    println!("|---|---:|---:|");
    println!("| static (same frame) | {:.2} ms | {:.1} |", f.static_frame * 1e3, 1.0 / f.static_frame.max(1e-9));
    if f.playing_shown == 0 {
        // a trajectory of one frame, or one whose frames could not be read
        println!("| playing | — | — |");
    } else {
        println!(
            "| playing (every frame in turn, as fast as it is read and drawn) | {:.2} ms | {:.1} |",
            f.playing_frame * 1e3,
            1.0 / f.playing_frame.max(1e-9)
        );
        println!("playing / static frame time: {:.2}×", f.playing_frame / f.static_frame.max(1e-12));
    }
    println!(
        "trajectory frames shown while playing: {} of {} asked for, in {} redraws",
        f.playing_shown,
        args.frames.max(1),
        f.playing_redraws
    );
    println!(
        "paused and idle: {:.3} CPU s over {:.2} s wall ({:.2} % of one core), {} redraws",
        f.idle_cpu,
        f.idle_wall,
        100.0 * f.idle_cpu / f.idle_wall.max(1e-9),
        f.idle_redraws
    );
    Ok(())
}

/// Parse the idle time, seconds: a number of 0.1 or more (a shorter idle measures nothing).
fn parse_idle(s: &str) -> Result<f64, String> {
    match s.trim().parse::<f64>() {
        Ok(t) if t.is_finite() && t >= 0.1 => Ok(t),
        _ => Err(format!("`{s}` needs a number of seconds, 0.1 or more")),
    }
}
