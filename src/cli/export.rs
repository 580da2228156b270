//! `atomcast export`: write frames of any readable trajectory in the format the output's name asks
//! for ([`FrameWriter`]): XYZ (Å, element symbols, extended-XYZ `Lattice=` where there is a cell),
//! GRO, XTC, TRR or DCD. Any other name is refused before anything is written.
//!
//! Reads through [`crate::io::TrajectoryReader`] only; never writes over an input file. The output
//! is written to `<output>.partial` beside it and renamed to its name once complete, so a file
//! already there is replaced only by a whole new one.

use std::io::IsTerminal;
use std::path::PathBuf;

use anyhow::Context;

use crate::cli::FrameRange;
use crate::io::write::FrameWriter;
use crate::io::{Format, Frame};

/// Arguments of `atomcast export`.
#[derive(Debug, clap::Args)]
pub struct ExportArgs {
    /// One file, or a topology then a trajectory (`conf.gro traj.xtc`).
    #[arg(required = true, num_args = 1..=2)]
    pub files: Vec<PathBuf>,
    /// The topology (names, elements) for the trajectory, instead of naming it first.
    #[arg(long)]
    pub top: Option<PathBuf>,
    /// Frames to write, `A:B:S` as in Python slices: `-10:` the last ten, `::-1` every frame
    /// backward, `5` frame 5 alone (default: all).
    #[arg(long, allow_hyphen_values = true)]
    pub frames: Option<FrameRange>,
    /// The output file; its extension names the format: `.xyz`, `.gro`, `.xtc`, `.trr` or `.dcd`.
    #[arg(short, long)]
    pub output: PathBuf,
    /// `--select`, `--whole`.
    #[command(flatten)]
    pub shown: super::ShownArgs,
}

/// Run the command.
pub fn run(args: ExportArgs) -> anyhow::Result<()> {
    let system = super::info::open(&args.files, args.top.as_deref())?;
    let out_path = &args.output;
    let inputs: Vec<&std::path::Path> = args.files.iter().chain(args.top.iter()).map(PathBuf::as_path).collect();
    super::refuse_writing_over(out_path, &inputs)?;
    super::refuse_writing_over(&partial_path(out_path), &inputs)?;
    let reader = system.trajectory.as_ref();
    let range = args.frames.unwrap_or(FrameRange::ALL);
    let named = args.files.iter().map(|p| p.display().to_string()).collect::<Vec<_>>().join(" + ");
    let indices = range.indices(reader.frame_count()).map_err(|e| anyhow::anyhow!("--frames: {e} ({named})"))?;
    if indices.is_empty() {
        anyhow::bail!("no frames selected: the trajectory has {}", crate::io::frame_count_words(reader.frame_count()));
    }
    // the selection made at the first frame written; the atoms written, as a topology
    let mut shown = super::Shown::new(&args.shown, &system, indices.first().copied().unwrap_or(0))?;
    let mut topology = shown.topology(&system.topology);
    // the fewest and most atoms a frame written holds (they differ with `--update-selection`)
    let (mut fewest, mut most) = (usize::MAX, 0);
    // written beside the output and renamed over it once complete: a file already there is lost
    // only to a whole new one
    let replaces = out_path.exists();
    let partial = partial_path(out_path);
    let mut w = FrameWriter::create_for(out_path, &partial, topology.len())?;
    let as_gro = w.format() == Format::Gro;
    let bar = if std::io::stderr().is_terminal() && indices.len() > 1 {
        indicatif::ProgressBar::new(indices.len() as u64)
    } else {
        indicatif::ProgressBar::hidden()
    };
    let mut frame = Frame::default();
    let mut written = 0;
    let mut write_all = || -> anyhow::Result<()> {
        for &i in &indices {
            if shown.read(reader, &system.topology, i, &mut frame)? {
                topology = shown.topology(&system.topology);
            }
            (fewest, most) = (fewest.min(topology.len()), most.max(topology.len()));
            // GROMACS's own title: `t=` then `step=`, which the GRO reader takes back
            let mut title = format!("frame {i}");
            if let (Some(t), true) = (frame.time, as_gro) {
                title += &format!(" t= {}", crate::io::time_text(t));
            }
            if let (Some(step), true) = (frame.step, as_gro) {
                title += &format!(" step= {step}");
            }
            w.write_frame(&topology, &frame, &title).with_context(|| format!("cannot write frame {i}"))?;
            written += 1;
            bar.inc(1);
        }
        Ok(())
    };
    let outcome = write_all();
    bar.finish_and_clear();
    // the frames written before a failure are kept, complete (a DCD's header counts them)
    let finished = w.finish();
    let outcome = outcome.and(finished.map_err(anyhow::Error::from));
    let place = |what: &str| -> anyhow::Result<()> {
        std::fs::rename(&partial, out_path).with_context(|| {
            format!("{what} {}, but it cannot be renamed to {}", partial.display(), out_path.display())
        })
    };
    if let Err(e) = outcome {
        let frames = match written {
            1 => "the frame before it is".to_string(),
            n => format!("the {n} frames before it are"),
        };
        let kept = if written == 0 {
            // a file of no frame is no file any reader opens: not left behind
            let _ = std::fs::remove_file(&partial);
            match replaces {
                true => format!("no frame was written, and {} is as it was", out_path.display()),
                false => format!("no frame was written, and nothing is left at {}", out_path.display()),
            }
        } else if replaces {
            format!("{frames} in {}; {} is as it was", partial.display(), out_path.display())
        } else {
            place(&format!("{frames} in"))?;
            format!("{frames} in {}", out_path.display())
        };
        anyhow::bail!("{e:#}\n({kept})");
    }
    place("the frames were written to")?;
    for warning in &system.warnings {
        eprintln!("warning: {warning}");
    }
    let atoms = match (fewest < most, most) {
        (true, _) => format!("{fewest} to {most} atoms"),
        (false, 1) => "1 atom".to_string(),
        (false, n) => format!("{n} atoms"),
    };
    let frames = crate::io::frame_count_words(indices.len());
    let replaced = if replaces { " (it replaced the file there)" } else { "" };
    eprintln!("wrote {frames} of {atoms} to {}{replaced}", out_path.display());
    Ok(())
}

/// Where `output` is written until it is complete: `<output>.partial`, beside it (so the rename
/// stays within one file system).
fn partial_path(output: &std::path::Path) -> PathBuf {
    let mut name = output.file_name().map(std::ffi::OsStr::to_os_string).unwrap_or_default();
    name.push(".partial");
    output.with_file_name(name)
}
