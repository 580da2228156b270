//! `atomcast export`: write frames of any readable trajectory in the format the output's name asks
//! for ([`FrameWriter`]): XYZ (Å, element symbols, extended-XYZ `Lattice=` where there is a cell),
//! GRO, XTC, TRR or DCD. Any other name is refused before anything is written.
//!
//! Reads through [`crate::io::TrajectoryReader`] only; never writes over an input file. The output
//! is written to a new `<output>.partial` beside it and renamed to its name once complete, so a file
//! already there is replaced only by a whole new one, with its permissions ([`Placement`]). Each
//! frame is flushed as it is written, so a failure names the frames the file holds.

use std::io::IsTerminal;
use std::path::PathBuf;

use anyhow::Context;

use crate::cli::FrameRange;
use crate::io::write::FrameWriter;
use crate::io::{Format, Frame};
use crate::placement::Placement;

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
    /// Positions, the cell, time and step are written (the atoms' names and residues in GRO, their
    /// elements in XYZ, as its species are; DCD gives frames out of step, a backward range, no
    /// time); velocities and forces are not (a TRR's are left behind).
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
    let reader = system.trajectory.as_ref();
    let range = args.frames.unwrap_or(FrameRange::ALL);
    let named = args.files.iter().map(|p| p.display().to_string()).collect::<Vec<_>>().join(" + ");
    if range.counts_from_the_end(reader.frame_count()) {
        super::refuse_counting_from_a_damaged_end(reader, "--frames")?;
    }
    let indices = range
        .indices(reader.frame_count())
        .map_err(|e| anyhow::anyhow!("{}", super::with_damage(reader, format!("--frames: {e} ({named})"))))?;
    if indices.is_empty() {
        let words = crate::io::frame_count_words(reader.frame_count());
        anyhow::bail!("{}", super::with_damage(reader, format!("no frames selected: {named} has {words}")));
    }
    // the selection made at the first frame written; the atoms written, as a topology
    let mut shown = super::Shown::new(&args.shown, &system, indices.first().copied().unwrap_or(0))?;
    let mut topology = shown.topology(&system.topology);
    // the fewest and most atoms a frame written holds (they differ with `--update-selection`)
    let (mut fewest, mut most) = (usize::MAX, 0);
    // a folder, then the name's format: nothing is made or touched for a name atomcast cannot write
    if out_path.is_dir() || out_path.as_os_str().as_encoded_bytes().ends_with(std::path::MAIN_SEPARATOR_STR.as_bytes())
    {
        anyhow::bail!("the output {} is a folder", out_path.display());
    }
    let format = FrameWriter::format_for(out_path)?;
    let as_gro = format == Format::Gro;
    // said once: a cell that starts away from 0 (a LAMMPS dump's) where the format has no corner
    let mut told_origin = false;
    // and a cell whose edges the format's readers would take in other axes (LAMMPS's general box),
    // and one that is left-handed, which no turn makes right-handed
    let (mut told_turn, mut told_left) = (false, false);
    let place = Placement::new(out_path)?;
    let bar = if std::io::stderr().is_terminal() && indices.len() > 1 {
        indicatif::ProgressBar::new(indices.len() as u64)
    } else {
        indicatif::ProgressBar::hidden()
    };
    let mut frame = Frame::default();
    let mut written = 0;
    // the file's length after the last frame written whole (a plain file's)
    let mut whole: Option<u64> = None;
    // made once the first frame is read, so that a file written in place is not emptied for a
    // frame that cannot be read
    let mut w: Option<FrameWriter> = None;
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
            if !told_origin && FrameWriter::moves_to_origin(format, &frame) {
                let [x, y, z] = frame.cell_origin;
                eprintln!(
                    "note: {format} cells start at 0, and frame {i}'s starts at ({x}, {y}, {z}) Å: its atoms are \
                     written moved by minus that corner, so that they lie in the cell as before"
                );
                told_origin = true;
            }
            if !told_turn && FrameWriter::turns_to_standard(format, &frame) {
                eprintln!(
                    "note: {format} readers take a cell's a along x and b in the xy plane, and frame {i}'s cell points \
                     elsewhere: its atoms and cell are written turned together (the same system in other axes)"
                );
                told_turn = true;
            }
            if !told_left && format != Format::Xyz && frame.cell.is_some_and(left_handed) {
                let dcd = if format == Format::Dcd {
                    ": DCD keeps its lengths and angles, which readers build right-handed, so the atoms will not lie in \
                     the cell they read"
                } else {
                    ", written as it is (its c with a negative z)"
                };
                eprintln!(
                    "warning: frame {i}'s cell is left-handed, and {format} readers take a right-handed one{dcd}"
                );
                told_left = true;
            }
            let out = match &mut w {
                Some(out) => out,
                None => w.insert(FrameWriter::create_for(out_path, place.written(out_path), topology.len())?),
            };
            out.write_frame(&topology, &frame, &title).with_context(|| format!("cannot write frame {i}"))?;
            // in the file, whatever happens to the frames after it
            out.flush().with_context(|| format!("cannot write frame {i}"))?;
            written += 1;
            whole = std::fs::metadata(place.written(out_path)).map(|m| m.len()).ok();
            bar.inc(1);
        }
        // a selection made again at every frame may hold none at some (a GRO or an XYZ gives each
        // frame its count), but a file of no atom at all is none that a reader takes: not left
        if most == 0 && written > 0 {
            written = 0;
            anyhow::bail!("no frame holds an atom of the selection (made again at every frame)");
        }
        Ok(())
    };
    // damage that ended the frames the reader kept (not a file cut short, which a writer may
    // still be finishing) took frames that were asked for: the export fails, once the frames before
    // it are written
    let damaged = reader.damaged_tail().filter(|_| range.goes_on_past(&indices));
    let outcome = write_all().and_then(|()| damaged.map_or(Ok(()), |d| Err(anyhow::anyhow!("{d}"))));
    bar.finish_and_clear();
    // the frames written before a failure are kept, complete (a DCD's header counts them; every
    // frame counted was flushed: finishing writes no frame more)
    let opened = w.is_some();
    let finished = w.map_or(Ok(()), FrameWriter::finish).map_err(anyhow::Error::from);
    if let Err(e) = outcome.and(finished) {
        let kept = place.after_failure(out_path, written, opened, whole);
        anyhow::bail!("{e:#}\n({kept})");
    }
    place.complete(out_path)?;
    for warning in &system.warnings {
        eprintln!("warning: {warning}");
    }
    let atoms = match (fewest < most, most) {
        (true, _) => format!("{fewest} to {most} atoms"),
        (false, 1) => "1 atom".to_string(),
        (false, n) => format!("{n} atoms"),
    };
    let frames = crate::io::frame_count_words(indices.len());
    let replaced = match &place {
        Placement::Beside { target, replaces: true, .. } if target != out_path => {
            format!(" (it replaced {}, which that link leads to)", target.display())
        }
        _ if place.replaces() => " (it replaced the file there)".to_string(),
        _ => String::new(),
    };
    eprintln!("wrote {frames} of {atoms} to {}{replaced}", out_path.display());
    if fewest < most {
        eprintln!(
            "note: {format} gives each frame its own atom count, but readers that take one system (atomcast's, \
             VMD's) read such a file only up to the first frame whose count differs"
        );
    }
    Ok(())
}

/// Whether `cell`'s edge vectors are left-handed (a · (b × c) < 0): a lattice still, but none that
/// GROMACS's, CHARMM's or LAMMPS's writers make.
fn left_handed([a, b, c]: crate::io::Cell) -> bool {
    let [a, b, c] = [a, b, c].map(|v| glam::DVec3::from(v.map(f64::from)));
    a.dot(b.cross(c)) < 0.0
}
