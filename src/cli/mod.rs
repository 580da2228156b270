//! The command line: `atomcast [FILES]` opens the viewer; subcommands inspect, convert, render,
//! generate and benchmark. Errors reach the user once, here, as `error: …` and a non-zero exit.

pub mod bench;
pub mod export;
pub mod generate;
pub mod info;
pub mod render;
pub mod view;

use std::path::Path;
use std::process::ExitCode;

use anyhow::Context as _;
use clap::{Parser, Subcommand};

/// A fast, exact molecular-dynamics trajectory viewer.
#[derive(Debug, Parser)]
#[command(name = "atomcast", version, about, args_conflicts_with_subcommands = true)]
pub struct Cli {
    /// What to do; with none, open FILES in the viewer.
    #[command(subcommand)]
    pub command: Option<Command>,
    /// Viewer options, when no subcommand is given.
    #[command(flatten)]
    pub view: view::ViewArgs,
}

/// The subcommands.
#[derive(Debug, Subcommand)]
pub enum Command {
    /// Open FILES in the viewer (the default).
    View(view::ViewArgs),
    /// Print atoms, frames, elements, bonds, temperature factors, cell, time range and bounding box.
    Info(info::InfoArgs),
    /// Write frames as XYZ, GRO, XTC, TRR or DCD (the output's extension names the format).
    Export(export::ExportArgs),
    /// Render frames to PNG, headless.
    Render(render::RenderArgs),
    /// Write synthetic systems and trajectories (benchmark inputs, the bundled sample).
    Generate(generate::GenerateArgs),
    /// Measure reading, rendering, playback and accuracy; prints tables.
    Bench(bench::BenchArgs),
}

/// Parse the command line, run it, and turn an error into `error: …` on stderr and exit status 1.
pub fn main() -> ExitCode {
    let mut logger = env_logger::Builder::from_env(env_logger::Env::default().default_filter_or("warn"));
    if std::env::var_os("RUST_LOG").is_none() {
        // warnings as the commands print their own (`warning: …`), not as a log's lines with a
        // time and a module; RUST_LOG, for tracing, keeps those
        logger.format(|out, record| {
            use std::io::Write;
            let level = match record.level() {
                log::Level::Error => "error",
                log::Level::Warn => "warning",
                log::Level::Info => "info",
                log::Level::Debug => "debug",
                log::Level::Trace => "trace",
            };
            writeln!(out, "{level}: {}", record.args())
        });
    }
    logger.init();
    let cli = Cli::parse();
    let result = match cli.command {
        None => view::run(cli.view),
        Some(Command::View(a)) => view::run(a),
        Some(Command::Info(a)) => info::run(a),
        Some(Command::Export(a)) => export::run(a),
        Some(Command::Render(a)) => render::run(a),
        Some(Command::Generate(a)) => generate::run(a),
        Some(Command::Bench(a)) => bench::run(a),
    };
    match result {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("error: {e:#}");
            ExitCode::FAILURE
        }
    }
}

/// Write `text` to standard output. A reader that stops reading (`atomcast info … | head -1`) is
/// not an error: what it wanted it got, and the command ends quietly, as `head` expects.
pub fn print_out(text: &str) -> anyhow::Result<()> {
    use std::io::Write;
    let mut out = std::io::stdout().lock();
    match out.write_all(text.as_bytes()).and_then(|()| out.flush()) {
        Err(e) if e.kind() != std::io::ErrorKind::BrokenPipe => {
            Err(anyhow::Error::new(e).context("cannot write to standard output"))
        }
        _ => Ok(()),
    }
}

/// Refuse, with an error naming `what`, work that would need more memory (`bytes`, an estimate)
/// than the machine has (Linux: `MemTotal` of /proc/meminfo; elsewhere nothing is checked), rather
/// than abort at a failed allocation part of the way in. For sizes the user asks for
/// (`synthetic:N`, `--tile N`, `generate random --atoms N`); what files hold is bounded by them.
pub fn ensure_memory(what: &str, bytes: u128) -> anyhow::Result<()> {
    const GIB: f64 = (1u64 << 30) as f64;
    match crate::io::machine_memory() {
        Some(total) if bytes > total => anyhow::bail!(
            "{what} needs about {:.1} GiB of memory, more than this machine's {:.1} GiB",
            bytes as f64 / GIB,
            total as f64 / GIB
        ),
        _ => Ok(()),
    }
}

/// Refuse, before anything is written, to write at least `bytes` to `out` where the disk that would
/// hold it has less free: `generate random --frames 99999999999999` of 10 atoms was taken and filled
/// 41.7 GB in ten minutes before it was stopped. Where the free space cannot be told, nothing.
pub fn ensure_disk(what: &str, out: &Path, bytes: u128) -> anyhow::Result<()> {
    let folder = match out.parent() {
        Some(p) if !p.as_os_str().is_empty() => p,
        _ => Path::new("."),
    };
    let Ok(disk) = rustix::fs::statvfs(folder) else { return Ok(()) };
    let free = u128::from(disk.f_bavail) * u128::from(disk.f_frsize);
    if bytes > free {
        anyhow::bail!(
            "{what} writes at least {} to {}, and its disk has {} free",
            size(bytes),
            out.display(),
            size(free)
        );
    }
    Ok(())
}

/// `bytes` in the decimal unit that keeps it under 1000 (`41.7 GB`, `1.0 PB`).
fn size(bytes: u128) -> String {
    let mut v = bytes as f64;
    for unit in ["bytes", "kB", "MB", "GB", "TB", "PB"] {
        if v < 1000.0 || unit == "PB" {
            return if unit == "bytes" { format!("{bytes} bytes") } else { format!("{v:.1} {unit}") };
        }
        v /= 1000.0;
    }
    format!("{bytes} bytes")
}

/// The fewest bytes an atom takes in a frame of the format `out` is named for (an XTC's compressed
/// atom at least 9 bits; a GRO or XYZ line at least its fixed columns), for [`ensure_disk`].
pub fn least_bytes_per_atom(out: &Path) -> u128 {
    match crate::io::Format::from_extension(out) {
        Some(crate::io::Format::Xtc) => 1,
        Some(crate::io::Format::Trr | crate::io::Format::Dcd) => 12,
        Some(crate::io::Format::Gro) => 44,
        _ => 8,
    }
}

/// A frame selection `A:B:S` (start, exclusive end, step; each part optional), as in Python slices:
/// a negative start or end counts from the end (`-1` the last frame, `-10:` the last ten), a
/// negative step goes backward (`::-1` every frame, last first). `A` alone is the one frame A.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct FrameRange {
    /// First frame; `None` for the first (the last, going backward).
    pub start: Option<isize>,
    /// One past the last frame; `None` for past the end (before the first, going backward).
    pub end: Option<isize>,
    /// Step between frames (not 0).
    pub step: isize,
    /// `A` alone: the one frame A, which must exist.
    pub single: bool,
}

impl FrameRange {
    /// Every frame.
    pub const ALL: FrameRange = FrameRange { start: None, end: None, step: 1, single: false };

    /// Frame `index` alone, counted from the end where it is negative (`-1` the last), as `--frame`
    /// gives it.
    pub fn one(index: isize) -> FrameRange {
        FrameRange { start: Some(index), end: None, step: 1, single: true }
    }
}

impl std::str::FromStr for FrameRange {
    type Err = String;
    fn from_str(s: &str) -> Result<Self, String> {
        let parts: Vec<&str> = s.split(':').collect();
        let num = |p: &str, what: &str| -> Result<Option<isize>, String> {
            if p.trim().is_empty() {
                Ok(None)
            } else {
                p.trim().parse().map(Some).map_err(|_| format!("{what} `{p}` in `{s}` is not a frame number"))
            }
        };
        let (start, end, step) = match parts.as_slice() {
            [a] => {
                let a = num(a, "frame")?.ok_or("empty frame range")?;
                return Ok(FrameRange { start: Some(a), end: None, step: 1, single: true });
            }
            [a, b] => (num(a, "start")?, num(b, "end")?, None),
            [a, b, c] => (num(a, "start")?, num(b, "end")?, num(c, "step")?),
            _ => return Err(format!("`{s}` is not A:B:S")),
        };
        let step = step.unwrap_or(1);
        if step == 0 {
            return Err("the step of a frame range cannot be 0".into());
        }
        Ok(FrameRange { start, end, step, single: false })
    }
}

impl FrameRange {
    /// Whether the frames selected out of `count` are counted from where the frames end: a bound
    /// counted from the end (`-1`, `-10:`), or a slice that goes backward from past it (`::-1`,
    /// `3:1:-1` of 3). Where damage ended the frames early, those are other frames than asked for.
    pub fn counts_from_the_end(&self, count: usize) -> bool {
        let n = isize::try_from(count).unwrap_or(isize::MAX);
        self.start.is_some_and(|a| a < 0)
            || self.end.is_some_and(|b| b < 0)
            || (!self.single && self.step < 0 && self.start.is_none_or(|a| a >= n))
    }

    /// Whether a forward slice whose frames `indices` selected would go on past the last of them
    /// (`::`, `5:`, `0:1000` of 10; not `0:4:2` of 3, whose next frame, 4, is past its end): where
    /// damage ended the frames early, frames it asked for are lost.
    pub fn goes_on_past(&self, indices: &[usize]) -> bool {
        let Some(&last) = indices.last() else { return false };
        let next = isize::try_from(last).unwrap_or(isize::MAX).saturating_add(self.step);
        !self.single && self.step > 0 && self.end.is_none_or(|b| next < b)
    }

    /// The frame indices selected out of `count`, as Python's slices select them (a slice past the
    /// end selects what there is); an error where a single frame does not exist.
    pub fn indices(&self, count: usize) -> Result<Vec<usize>, String> {
        let n = isize::try_from(count).unwrap_or(isize::MAX);
        let from_end = |i: isize| if i < 0 { i.saturating_add(n) } else { i };
        if self.single {
            let a = self.start.unwrap_or(0);
            let i = from_end(a);
            return match usize::try_from(i) {
                Ok(i) if i < count => Ok(vec![i]),
                _ => {
                    Err(format!("frame {a} does not exist: the trajectory has {}", crate::io::frame_count_words(count)))
                }
            };
        }
        let step = self.step;
        let mut out = Vec::new();
        if step > 0 {
            let lo = self.start.map_or(0, from_end).clamp(0, n);
            let hi = self.end.map_or(n, from_end).clamp(0, n);
            let mut i = lo;
            while i < hi {
                out.extend(usize::try_from(i).ok());
                i = i.saturating_add(step);
            }
        } else {
            let hi = self.start.map_or(n - 1, from_end).clamp(-1, n - 1);
            let lo = self.end.map_or(-1, from_end).clamp(-1, n - 1);
            let mut i = hi;
            while i > lo {
                out.extend(usize::try_from(i).ok());
                i = i.saturating_add(step);
            }
        }
        Ok(out)
    }
}

/// The view `view` opens at and `render` draws, each part in place of the fitted view's (the
/// options the viewer's image, I, prints).
#[derive(Debug, Clone, Default, clap::Args)]
pub struct CameraArgs {
    /// Eye position `x,y,z` (Å); default: the fitted view.
    #[arg(long, value_parser = render::parse_vec3, allow_hyphen_values = true)]
    pub eye: Option<glam::DVec3>,
    /// Point looked at `x,y,z` (Å); default: the centre of the bounding box of the atoms shown (at
    /// the first frame shown).
    #[arg(long, value_parser = render::parse_vec3, allow_hyphen_values = true)]
    pub target: Option<glam::DVec3>,
    /// Up direction `x,y,z`; default +Y.
    #[arg(long, value_parser = render::parse_vec3, allow_hyphen_values = true)]
    pub up: Option<glam::DVec3>,
    /// Vertical field of view in degrees, at least 1 and less than 180; default 45 (narrower: use
    /// `--ortho`, the view such a lens tends to).
    #[arg(long, value_parser = parse_fov, allow_hyphen_values = true)]
    pub fov: Option<f64>,
}

/// An error where `output` is one of `inputs`: the same file by any name (a path with `..`, a
/// symbolic or a hard link), which writing it would empty before it is read. Nothing to refuse
/// where `output` does not exist yet.
pub fn refuse_writing_over(output: &Path, inputs: &[&Path]) -> anyhow::Result<()> {
    if !output.exists() {
        return Ok(());
    }
    if let Some(input) = inputs.iter().find(|input| same_file(output, input)) {
        anyhow::bail!("the output {} is one of the inputs ({})", output.display(), input.display());
    }
    Ok(())
}

/// Whether `a` and `b` name one file: one device and inode where the system has them.
fn same_file(a: &Path, b: &Path) -> bool {
    #[cfg(unix)]
    {
        use std::os::unix::fs::MetadataExt;
        if let (Ok(a), Ok(b)) = (std::fs::metadata(a), std::fs::metadata(b)) {
            return a.dev() == b.dev() && a.ino() == b.ino();
        }
    }
    matches!((a.canonicalize(), b.canonicalize()), (Ok(a), Ok(b)) if a == b)
}

/// Parse a field of view in degrees: a perspective sees less than a half-space, and at least 1°. A
/// narrower view puts its eye so far from what it frames (at 0.001°, 10⁵ times its radius) that
/// 32-bit depth can no longer order the atoms (atoms behind showed through those in front), and
/// it looks all but orthographic: `--ortho` is that view, exact.
pub fn parse_fov(s: &str) -> Result<f64, String> {
    match s.trim().parse::<f64>() {
        Ok(f) if (1.0..180.0).contains(&f) => Ok(f),
        Ok(f) if f > 0.0 && f < 1.0 => {
            Err(format!("field of view `{s}` is narrower than 1°: use --ortho, the view a narrower lens tends to"))
        }
        _ => Err(format!("field of view `{s}` needs a number of degrees, at least 1 and less than 180")),
    }
}

impl CameraArgs {
    /// The parts of the view these options give.
    pub fn choice(&self) -> crate::camera::ViewChoice {
        crate::camera::ViewChoice { eye: self.eye, target: self.target, up: self.up, fov: self.fov }
    }
}

/// The options that choose what `view`, `render` and `export` show of each frame.
#[derive(Debug, Clone, Default, clap::Args)]
pub struct ShownArgs {
    /// Only the atoms this selection matches, in VMD's words: `protein`, `not water`, `name CA CB`,
    /// `resid 1 to 50 and backbone`, `element C N`, `(chain A or chain B) and not hydrogen`.
    /// Keywords: all, none, protein, backbone, sidechain, nucleic, ion, water, hydrogen; fields:
    /// name, type, resname, chain (`H*` matches any run, `HW?` one character more; `'O=C'` in single quotes is one value as
    /// written, `"C[AB]"` in double quotes a regular expression, as in VMD; `ALA to CYS` the values
    /// between; `resname ne SOL`, `name eq CA`: VMD's eq, ne, lt, le, gt, ge), element (`X`: of no
    /// known element), index (from 0), serial (from 1), resid (`A to
    /// B`, or `resid < 50`); x, y, z (Å: `z > 40`, `z 10 to 20`); beta (the temperature factor: `beta > 40`, `beta 0`);
    /// `within D of …`, `exwithin D of …` (without … itself), `pbwithin D of …` (periodic images
    /// too), `same residue as …` and `same F as …` (F: resid, resname, name, type, chain, element,
    /// index, serial),
    /// where … is all that follows, as in VMD. A keyword with a
    /// selection right after it is both: `protein (backbone or name H)`.
    /// Coordinates and distances are those of the first frame shown (made whole, centred and
    /// fitted where asked), unless `--update-selection`. What is drawn or written is only these
    /// atoms.
    #[arg(long, value_name = "EXPRESSION")]
    pub select: Option<String>,
    /// Make a selection that measures the frame (`within`, `x > 10`) again at every frame, as
    /// VMD's "update selection every frame" does: the waters `within 3 of protein` at each frame,
    /// so that the atoms shown (or written) can differ from frame to frame.
    #[arg(long, requires = "select")]
    pub update_selection: bool,
    /// The frame a selection that measures the frame (`within`, `x > 10`) is made at, as it is
    /// shown there (from 0; `-1` the last, as in Python) [default: the first frame shown]: the
    /// waters `within 3 of protein` at frame 0, drawn at every frame.
    #[arg(
        long,
        value_name = "N",
        requires = "select",
        conflicts_with = "update_selection",
        allow_hyphen_values = true
    )]
    pub select_frame: Option<isize>,
    /// Make molecules whole across the periodic cell (as `gmx trjconv -pbc whole` and VMD's `pbc
    /// unwrap`: each molecule's first atom stays where the file put it): a molecule that crosses a
    /// face shows in one piece.
    #[arg(long)]
    pub whole: bool,
    /// Put every molecule in its periodic image nearest the centre (the mean position) of the atoms
    /// this selection matches, molecules made whole first, and that centre in the middle of the
    /// cell: the protein in one piece in the middle of its water, much as `gmx trjconv -pbc mol
    /// -center -ur compact` puts it (which centres the group's bounding box, and takes each
    /// molecule's centre of mass). Needs a cell.
    #[arg(long, value_name = "EXPRESSION")]
    pub center: Option<String>,
    /// Fit every frame onto the first frame shown (or `--fit-frame`) over the atoms this
    /// selection matches: the rotation and translation that bring them closest (least squares,
    /// equal weights) move every atom, as VMD's RMSD trajectory tool does (`gmx trjconv -fit
    /// rot+trans` weighs them by mass). After `--whole` and `--center`. The cell is kept as the file
    /// gives it (as gmx writes the box); `pbwithin` measures through it turned with the atoms.
    #[arg(long, value_name = "EXPRESSION")]
    pub fit: Option<String>,
    /// The frame `--fit` fits onto (from 0; `-1` the last, as in Python) [default: the first frame
    /// shown]
    #[arg(long, value_name = "N", requires = "fit", allow_hyphen_values = true)]
    pub fit_frame: Option<isize>,
}

/// The frame an option (`name`) gives as `n` among the frames of `reader` (from the end where
/// negative), if given; an error naming the option and the file where there is no such frame, and
/// the damage where damage ended the frames early.
fn frame_option(
    name: &str,
    n: Option<isize>,
    reader: &dyn crate::io::TrajectoryReader,
) -> anyhow::Result<Option<usize>> {
    let Some(n) = n else { return Ok(None) };
    let (count, path) = (reader.frame_count(), reader.path());
    if n < 0 {
        refuse_counting_from_a_damaged_end(reader, &format!("{name} {n}"))?;
    }
    let at = FrameRange::one(n)
        .indices(count)
        .map_err(|e| anyhow::anyhow!("{}", with_damage(reader, format!("{name} {n}: {e} ({})", path.display()))))?;
    Ok(at.first().copied())
}

/// `message` about the frames of `reader`, with the damage that ended them early where there is
/// some (a frame past the last one kept is missing because of it, not absent from the file).
pub fn with_damage(reader: &dyn crate::io::TrajectoryReader, message: String) -> String {
    match reader.damaged_tail() {
        Some(d) => format!("{message}\n(the frames end early, at damage: {d})"),
        None => message,
    }
}

/// Where damage ended the frames `reader` keeps (an XTC or TRR header that lies, not a file cut
/// short, which a writer may still be finishing): an error for `what`, frames counted from the
/// end, which are then other frames than the file's last.
pub fn refuse_counting_from_a_damaged_end(reader: &dyn crate::io::TrajectoryReader, what: &str) -> anyhow::Result<()> {
    match reader.damaged_tail() {
        Some(d) => anyhow::bail!("{what} counts from the end of the frames, but damage ended them early: {d}"),
        None => Ok(()),
    }
}

impl ShownArgs {
    /// `--select-frame` among the frames of `reader` (from the end where negative), if given; an
    /// error naming the file where there is no such frame ([`frame_option`]).
    pub fn select_frame_in(&self, reader: &dyn crate::io::TrajectoryReader) -> anyhow::Result<Option<usize>> {
        frame_option("--select-frame", self.select_frame, reader)
    }

    /// `--fit-frame` among the frames of `reader`, as [`ShownArgs::select_frame_in`].
    pub fn fit_frame_in(&self, reader: &dyn crate::io::TrajectoryReader) -> anyhow::Result<Option<usize>> {
        frame_option("--fit-frame", self.fit_frame, reader)
    }

    /// Whether molecules are made whole: `--whole`, or `--center`, which needs them whole.
    pub fn makes_whole(&self) -> bool {
        self.whole || self.center.is_some()
    }
}

/// What a command shows of each frame it reads: the molecules made whole (`--whole`) and put
/// around a centre (`--center`), fitted onto a frame (`--fit`), then the atoms a selection matches
/// (`--select`), made again at each frame with `--update-selection`. Of each frame only the atoms
/// these need are read.
pub struct Shown {
    molecules: Option<crate::pbc::Molecules>,
    /// The atoms whose centre the molecules are put around (`--center`).
    center: Option<crate::select::Selection>,
    /// The atoms every frame is fitted on (`--fit`), and the fit onto the frame asked for.
    fit: Option<crate::fit::FitTo>,
    selection: Option<crate::select::Selection>,
    /// Make a selection that moves again at each frame read.
    update: bool,
    /// The frame as read, where it is not the frame shown (a buffer kept).
    read: crate::io::Frame,
    /// A frame without a cell to make molecules whole in was warned of (once).
    told_no_cell: bool,
    /// A frame at which the selection made again matched no atom was warned of (once).
    told_empty: bool,
}

impl Shown {
    /// For `args` (`--whole`, `--select TEXT`) over `system`: the selection is made at frame `first` as it
    /// is shown (`within` measures there). An error where the expression makes no sense or matches
    /// no atom.
    pub fn new(args: &ShownArgs, system: &crate::io::System, first: usize) -> anyhow::Result<Shown> {
        let (whole, select) = (args.makes_whole(), args.select.as_deref());
        let mut shown = Shown {
            molecules: whole.then(|| crate::pbc::Molecules::of(&system.topology)),
            center: None,
            fit: None,
            selection: None,
            update: args.update_selection,
            read: crate::io::Frame::default(),
            told_no_cell: false,
            told_empty: false,
        };
        if let Some(m) = &shown.molecules
            && m.len() == system.topology.len()
            && m.len() > 1
        {
            // every atom a molecule of its own (a bare trajectory, or a file that names no
            // residues): said, as a frame without a cell is, where it did nothing without a word
            log::warn!(
                "{}: {} names no molecules (no residues: every atom is one of its own), so none is made whole",
                if args.whole { "--whole" } else { "--center" },
                system.topology_path.as_deref().unwrap_or(system.trajectory.path()).display()
            );
        }
        if select.is_none() && args.center.is_none() && args.fit.is_none() {
            return Ok(shown);
        }
        let reader = system.trajectory.as_ref();
        let mut frame = crate::io::Frame::default();
        reader.read_frame(first, &mut frame)?;
        // named by the file the atoms' names came from
        let named = system.topology_path.as_deref().unwrap_or(reader.path());
        if let Some(m) = &shown.molecules {
            crate::pbc::make_frame_whole(&mut frame, m);
        }
        // the centre's atoms are chosen on the molecules made whole, then the molecules put around them
        if let (Some(text), Some(m)) = (&args.center, &shown.molecules) {
            let Some(cell) = frame.cell else {
                anyhow::bail!(
                    "--center needs a periodic cell, and frame {first} of {} has none",
                    reader.path().display()
                )
            };
            let center = render::shown_atoms(text, &system.topology, &frame, named, (first, reader.path()))
                .context("--center")?;
            if let Some(centre) = crate::pbc::centre_of(&frame.positions, center.atoms()) {
                crate::pbc::center_molecules(&mut frame.positions, cell, frame.cell_origin, m, centre);
            }
            shown.center = Some(center);
        }
        // the fit's atoms are chosen at the frame fitted onto, as it is shown
        if let Some(text) = &args.fit {
            let onto = args.fit_frame_in(reader)?.unwrap_or(first);
            let mut reference = crate::io::Frame::default();
            let at = if onto == first {
                &frame
            } else {
                reader.read_frame(onto, &mut reference)?;
                arrange(shown.molecules.as_ref(), shown.center.as_ref(), &mut reference);
                &reference
            };
            let atoms =
                render::shown_atoms(text, &system.topology, at, named, (onto, reader.path())).context("--fit")?;
            let Some(fit) = crate::fit::Fit::new(&at.positions, atoms.atoms()) else {
                anyhow::bail!(
                    "--fit `{text}` needs three atoms with positions at frame {onto} of {}",
                    reader.path().display()
                )
            };
            // atoms fitted on that the file wraps across the cell's faces fit poorly, and no rigid
            // motion mends them: say so once, where chaining each molecule's of them (in order,
            // each in the image nearest the one before) would move some
            if shown.molecules.is_none()
                && let Some(cell) = at.cell
                && let Some(picked) =
                    atoms.atoms().iter().map(|&i| at.positions.get(i as usize).copied()).collect::<Option<Vec<_>>>()
            {
                let mut chained = picked.clone();
                let groups = crate::pbc::Molecules::of(&system.topology).restricted_to(atoms.atoms());
                crate::pbc::make_whole(&mut chained, cell, &groups);
                if chained != picked {
                    log::warn!(
                        "--fit `{text}`: its atoms cross the periodic cell's faces at frame {onto} of {}, and a \
                         rigid fit cannot join them: add --whole",
                        reader.path().display()
                    );
                }
            }
            shown.fit = Some(crate::fit::FitTo { atoms, frame: onto, fit });
        }
        if let Some(text) = select {
            // measured where the frame is shown: fitted too, as the window and each frame made again
            // with `--update-selection` measure it (`x > 60` is a slab of the fitted frame), at
            // `--select-frame` where it is given
            let at = args.select_frame_in(reader)?.unwrap_or(first);
            if at != first {
                reader.read_frame(at, &mut frame)?;
                arrange(shown.molecules.as_ref(), shown.center.as_ref(), &mut frame);
            }
            // (its cell turned with the atoms, for `pbwithin`: the file's no longer lines up)
            if let Some(f) = &shown.fit
                && let Some(m) = f.fit.apply(&mut frame.positions)
            {
                frame.cell = frame.cell.map(|c| m.turned(c));
            }
            let (again, made) = (args.update_selection, (at, reader.path()));
            shown.selection = Some(
                render::shown_atoms_made_again(text, &system.topology, &frame, named, made, again)
                    .context("--select")?,
            );
        }
        Ok(shown)
    }

    /// The selection, and the atoms whose centre the molecules are put around (`--center`), where
    /// there are some.
    pub fn into_selections(self) -> (Option<crate::select::Selection>, Option<crate::select::Selection>) {
        (self.selection, self.center)
    }

    /// The atoms fitted on, the frame fitted onto and the fit (`--fit`), where there are some.
    pub fn fit(&self) -> Option<&crate::fit::FitTo> {
        self.fit.as_ref()
    }

    /// The atoms shown, as a topology (`all` itself without a selection).
    pub fn topology<'a>(&self, all: &'a crate::io::Topology) -> std::borrow::Cow<'a, crate::io::Topology> {
        match &self.selection {
            Some(s) => std::borrow::Cow::Owned(s.topology(all)),
            None => std::borrow::Cow::Borrowed(all),
        }
    }

    /// A per-atom array of the whole system, for the atoms shown.
    pub fn per_atom<T: Copy + Default>(&self, all: &[T]) -> Vec<T> {
        match &self.selection {
            Some(s) => s.gathered(all),
            None => all.to_vec(),
        }
    }

    /// Read frame `index` of `reader` (whose atoms `topology` names) into `out` as it is shown;
    /// `true` where the selection, made again at this frame, took other atoms than at the frame
    /// read before (per-atom arrays from [`Shown::per_atom`] and [`Shown::topology`] must then be
    /// made again).
    pub fn read(
        &mut self,
        reader: &dyn crate::io::TrajectoryReader,
        topology: &crate::io::Topology,
        index: usize,
        out: &mut crate::io::Frame,
    ) -> anyhow::Result<bool> {
        let molecules = self.molecules.as_ref();
        let read = |s: &crate::select::Selection| s.atoms_read(self.update, molecules);
        let atoms = self.selection.as_ref().map_or(usize::MAX, read).max(self.center.as_ref().map_or(0, read));
        let atoms = atoms.max(self.fit.as_ref().map_or(0, |f| read(&f.atoms)));
        let target = if self.selection.is_some() { &mut self.read } else { &mut *out };
        reader.read_frame_atoms(index, atoms, target)?;
        if molecules.is_some() && target.cell.is_none() && !self.told_no_cell {
            // (--center refuses a frame without a cell at the start)
            log::warn!(
                "--whole: frame {index} of {} has no periodic cell: its molecules are as the file gives them",
                reader.path().display()
            );
            self.told_no_cell = true;
        }
        arrange(molecules, self.center.as_ref(), target);
        // the cell as the fitted atoms lie in it, for a selection made again (the frame keeps the
        // file's, as it is written: `gmx trjconv -fit` writes the box as it was too)
        let mut cell = target.cell;
        if let Some(f) = &self.fit {
            match f.fit.apply(&mut target.positions) {
                Some(m) => cell = cell.map(|c| m.turned(c)),
                None => log::warn!("frame {index}: an atom fitted on has no position; the frame is not fitted"),
            }
        }
        let mut changed = false;
        if let Some(s) = self.selection.as_mut().filter(|s| self.update && s.moves()) {
            let again = s.at(topology, &self.read.positions, cell).map_err(anyhow::Error::msg)?;
            changed = again.atoms() != s.atoms();
            if again.is_empty() && !self.told_empty {
                log::warn!(
                    "--update-selection: `{}` matches no atom at frame {index} of {}: that frame holds none",
                    again.text(),
                    reader.path().display()
                );
                self.told_empty = true;
            }
            *s = again;
        }
        if let Some(s) = &self.selection {
            s.frame(&self.read, out);
        }
        Ok(changed)
    }
}

/// `frame`'s molecules made whole and put around the centre of `center`'s atoms, as `--whole` and
/// `--center` ask (nothing without molecules or a cell).
fn arrange(
    molecules: Option<&crate::pbc::Molecules>,
    center: Option<&crate::select::Selection>,
    frame: &mut crate::io::Frame,
) {
    if let (Some(m), Some(cell)) = (molecules, frame.cell) {
        crate::pbc::arrange(&mut frame.positions, cell, frame.cell_origin, m, center.map(|c| c.atoms()));
    }
}

#[cfg(test)]
mod tests {
    use super::FrameRange;

    #[test]
    fn frame_ranges_select_what_python_slices_select() {
        let at = |text: &str, count: usize| text.parse::<FrameRange>().unwrap().indices(count);
        // against Python: list(range(n))[slice]
        assert_eq!(at("2:9:3", 100), Ok(vec![2, 5, 8]));
        assert_eq!(at("::2", 5), Ok(vec![0, 2, 4]));
        assert_eq!(at("5:", 3), Ok(vec![]));
        assert_eq!(at("-3:", 10), Ok(vec![7, 8, 9]));
        assert_eq!(at(":-8", 10), Ok(vec![0, 1]));
        assert_eq!(at("::-1", 4), Ok(vec![3, 2, 1, 0]));
        assert_eq!(at("-2::-3", 10), Ok(vec![8, 5, 2]));
        assert_eq!(at("7:2:-2", 10), Ok(vec![7, 5, 3]));
        assert_eq!(at("-100:100", 3), Ok(vec![0, 1, 2]));
        assert_eq!(at("100::-1", 3), Ok(vec![2, 1, 0]));
        assert_eq!(at("::-1", 0), Ok(vec![]));
        // one frame, counted from either end, must exist
        assert_eq!(at("4", 10), Ok(vec![4]));
        assert_eq!(at("-1", 10), Ok(vec![9]));
        assert_eq!(at("-10", 10), Ok(vec![0]));
        assert_eq!(at("-11", 10), Err("frame -11 does not exist: the trajectory has 10 frames".into()));
        assert_eq!(at("10", 10), Err("frame 10 does not exist: the trajectory has 10 frames".into()));
        assert!("1:2:0".parse::<FrameRange>().is_err());
        assert!("a:b".parse::<FrameRange>().is_err());
    }

    /// Of 3 frames kept before damage: which ranges count from the end (other frames than asked
    /// for), and which would go on past the last frame kept (frames lost).
    #[test]
    fn a_range_counts_from_the_end_or_goes_on_past_it() {
        let range = |text: &str| text.parse::<FrameRange>().unwrap();
        let from_end = |text: &str| range(text).counts_from_the_end(3);
        let past = |text: &str| {
            let r = range(text);
            r.indices(3).is_ok_and(|i| r.goes_on_past(&i))
        };
        for text in ["-1", "-10:", ":-1", "::-1", "3:1:-1", "5::-1"] {
            assert!(from_end(text), "{text}");
        }
        for text in ["0:3", "2::-1", "2:0:-1", "1", "::", "0:1000"] {
            assert!(!from_end(text), "{text}");
        }
        for text in ["::", "2:", "0:1000", "0:5:2", "::2", "0:4"] {
            assert!(past(text), "{text}");
        }
        // 0:4:2 asks 0 and 2, its next frame (4) past its end; backward ranges end at frame 0
        for text in ["0:3", ":3", "0:2", "0:4:2", "1", "2", "2::-1", "2:0:-1"] {
            assert!(!past(text), "{text}");
        }
    }
}
