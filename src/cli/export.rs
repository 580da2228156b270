//! `atomcast export`: write frames of any readable trajectory in the format the output's name asks
//! for ([`FrameWriter`]): XYZ (Å, element symbols, extended-XYZ `Lattice=` where there is a cell),
//! GRO, XTC, TRR or DCD. Any other name is refused before anything is written.
//!
//! Reads through [`crate::io::TrajectoryReader`] only; never writes over an input file. The output
//! is written to a new `<output>.partial` beside it and renamed to its name once complete, so a file
//! already there is replaced only by a whole new one, with its permissions ([`Placement`]). Each
//! frame is flushed as it is written, so a failure names the frames the file holds.

use std::io::IsTerminal;
use std::path::{Path, PathBuf};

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
    /// Positions, the cell, time and step are written (and names, in XYZ and GRO); velocities and
    /// forces are not (a TRR's are left behind).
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
    let indices = range.indices(reader.frame_count()).map_err(|e| anyhow::anyhow!("--frames: {e} ({named})"))?;
    if indices.is_empty() {
        anyhow::bail!("no frames selected: the trajectory has {}", crate::io::frame_count_words(reader.frame_count()));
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
        Ok(())
    };
    let outcome = write_all();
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
    Ok(())
}

/// How the output is put in place: written beside the file it names (its links followed) and
/// renamed over it once whole, so that a file already there is lost only to a whole new one; or,
/// where that cannot be, written in place as it is opened: a file with other names (hard links)
/// that a rename would part from it, one that is no plain file (a device, a pipe), one of another
/// owner that this user cannot give the new file, one in a folder that takes no new file.
enum Placement {
    Beside {
        /// The file written (`<name>.partial`, or `<name>.partial.N` beside a partial file left
        /// by an earlier export), made with the permissions and owner of the file it replaces.
        partial: PathBuf,
        /// The file it becomes: the output, or the file a link of that name leads to.
        target: PathBuf,
        /// Whether a file was at `target`.
        replaces: bool,
    },
    InPlace {
        /// Whether anything (a file, a link, a device) was at the output: what was not is removed
        /// again where no frame was written.
        existed: bool,
        /// Whether that is a plain file (what a message may call replaced, or empty).
        plain: bool,
    },
}

impl Placement {
    /// Where `output` (no folder) is written: an error where it cannot be (a file that cannot be
    /// written).
    fn new(output: &Path) -> anyhow::Result<Placement> {
        let link = std::fs::symlink_metadata(output);
        let in_place =
            Placement::InPlace { existed: link.is_ok(), plain: std::fs::metadata(output).is_ok_and(|m| m.is_file()) };
        // a link's own file is replaced, and the link kept; a link that leads nowhere (or round in
        // a loop) is left to the writer, which opens through it or says why not
        let target = match link {
            Ok(m) if m.file_type().is_symlink() => match std::fs::canonicalize(output) {
                Ok(t) => t,
                Err(_) => return Ok(in_place),
            },
            _ => output.to_path_buf(),
        };
        let old = std::fs::metadata(&target).ok();
        if let Some(old) = &old {
            // a device or a pipe is written as it is (opening a pipe to try it would end the
            // reader's stream)
            if !old.is_file() {
                return Ok(in_place);
            }
            // refused as writing in place would refuse it (a read-only file)
            std::fs::OpenOptions::new()
                .write(true)
                .open(&target)
                .with_context(|| format!("cannot write {}", output.display()))?;
            #[cfg(unix)]
            if std::os::unix::fs::MetadataExt::nlink(old) > 1 {
                return Ok(in_place);
            }
        }
        let mut name = target.file_name().map(std::ffi::OsStr::to_os_string).unwrap_or_default();
        name.push(".partial");
        for n in 0..100 {
            let mut partial = target.with_file_name(&name);
            if n > 0 {
                partial.as_mut_os_string().push(format!(".{n}"));
            }
            // made new, so that no file already there (a partial file left by an earlier export)
            // is written over
            match std::fs::File::create_new(&partial) {
                Ok(_) => {}
                Err(e) if e.kind() == std::io::ErrorKind::AlreadyExists => continue,
                // the folder takes no new file, or the name no suffix more: in place (the file
                // there was found writable above; a new one's error comes when the writer makes it)
                Err(e)
                    if matches!(
                        e.kind(),
                        std::io::ErrorKind::PermissionDenied
                            | std::io::ErrorKind::ReadOnlyFilesystem
                            | std::io::ErrorKind::InvalidFilename
                            | std::io::ErrorKind::NotFound
                    ) =>
                {
                    return Ok(in_place);
                }
                Err(e) => return Err(e).with_context(|| format!("cannot create {}", partial.display())),
            }
            if let Some(old) = &old
                && !Placement::made_like(&partial, old)
            {
                let _ = std::fs::remove_file(&partial);
                return Ok(in_place);
            }
            return Ok(Placement::Beside { partial, target, replaces: old.is_some() });
        }
        anyhow::bail!("cannot create {}: a hundred partial files of it are in the way", output.display())
    }

    /// Give `partial` the permissions and owner of `old`; `false` where it cannot have that owner
    /// (a file of another user, where this one may not give files away).
    fn made_like(partial: &Path, old: &std::fs::Metadata) -> bool {
        #[cfg(unix)]
        {
            use std::os::unix::fs::MetadataExt;
            let Ok(new) = std::fs::metadata(partial) else { return false };
            if (new.uid(), new.gid()) != (old.uid(), old.gid())
                && std::os::unix::fs::chown(partial, Some(old.uid()), Some(old.gid())).is_err()
            {
                return false;
            }
        }
        std::fs::set_permissions(partial, old.permissions()).is_ok()
    }

    /// The file the frames are written to.
    fn written<'a>(&'a self, output: &'a Path) -> &'a Path {
        match self {
            Placement::Beside { partial, .. } => partial,
            Placement::InPlace { .. } => output,
        }
    }

    /// Whether a plain file was at the output before.
    fn replaces(&self) -> bool {
        match self {
            Placement::Beside { replaces, .. } => *replaces,
            Placement::InPlace { plain, .. } => *plain,
        }
    }

    /// The whole file put at the output.
    fn complete(&self, output: &Path) -> anyhow::Result<()> {
        let Placement::Beside { partial, target, .. } = self else { return Ok(()) };
        std::fs::rename(partial, target).with_context(|| {
            format!(
                "the frames were written to {}, but it cannot be renamed to {}",
                partial.display(),
                output.display()
            )
        })
    }

    /// After a failure with `written` frames in the file (`opened`: the writer made or emptied
    /// it; `whole`: its length after the last of them): where they are, and what became of the
    /// file that was at the output (as words for the message). What a failed frame left after them
    /// is cut off, so that the file holds whole frames only.
    fn after_failure(&self, output: &Path, written: usize, opened: bool, whole: Option<u64>) -> String {
        if written > 0
            && let Some(len) = whole
        {
            let file = self.written(output);
            if std::fs::metadata(file).is_ok_and(|m| m.is_file() && m.len() > len) {
                let _ = std::fs::OpenOptions::new().write(true).open(file).and_then(|f| f.set_len(len));
            }
        }
        let frames = match written {
            1 => "the frame before it is".to_string(),
            n => format!("the {n} frames before it are"),
        };
        let out = output.display();
        let as_it_was = format!("no frame was written, and {out} is as it was");
        let nothing = format!("no frame was written, and nothing is left at {out}");
        match self {
            // a file of no frame is no file any reader opens: not left behind
            Placement::Beside { partial, replaces, .. } if written == 0 => {
                let _ = std::fs::remove_file(partial);
                if *replaces { as_it_was } else { nothing }
            }
            Placement::Beside { partial, replaces: true, .. } => {
                format!("{frames} in {}; {out} is as it was", partial.display())
            }
            Placement::Beside { partial, target, replaces: false } => match std::fs::rename(partial, target) {
                Ok(()) => format!("{frames} in {out}"),
                Err(e) => format!("{frames} in {}, which cannot be renamed to {out}: {e}", partial.display()),
            },
            Placement::InPlace { existed: false, .. } if written == 0 => {
                // made here, if at all (nothing was at the output)
                if opened {
                    let _ = std::fs::remove_file(output);
                }
                nothing
            }
            Placement::InPlace { .. } if written == 0 && !opened => as_it_was,
            Placement::InPlace { plain: true, .. } if written == 0 => {
                format!("no frame was written, and {out} is empty")
            }
            Placement::InPlace { .. } if written == 0 => format!("no frame was written to {out}"),
            Placement::InPlace { .. } => format!("{frames} in {out}"),
        }
    }
}
