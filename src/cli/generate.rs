//! `atomcast generate …`: writes synthetic systems — the bundled sample (`sample`), random boxes
//! (`random`) and real systems tiled to a million atoms (`tile`). Frames are streamed to the writer,
//! never all held in memory. Progress shows only when stderr is a terminal.

use std::io::IsTerminal;
use std::path::{Path, PathBuf};
use std::time::Instant;

use anyhow::Context;
use indicatif::{ProgressBar, ProgressStyle};

use crate::generate::{self, DropletParams};
use crate::io::write::FrameWriter;
use crate::io::{self, Frame, Topology};
use crate::placement::Placement;

/// Arguments of `atomcast generate`.
#[derive(Debug, clap::Args)]
pub struct GenerateArgs {
    /// What to generate.
    #[command(subcommand)]
    pub kind: Kind,
}

/// The kinds of system `atomcast generate` writes.
#[derive(Debug, clap::Subcommand)]
pub enum Kind {
    /// The bundled sample: a Lennard-Jones argon droplet that melts (droplet.gro + droplet.xtc).
    Sample(SampleArgs),
    /// Atoms uniformly at random in a cube, with small thermal jitter from frame to frame.
    Random(RandomArgs),
    /// A system tiled K times along its cell (e.g. adk_oplsaa.gro × 21 = 1,001,301 atoms).
    Tile(TileArgs),
}

/// Arguments of `atomcast generate sample`.
#[derive(Debug, clap::Args)]
pub struct SampleArgs {
    /// Folder to write droplet.gro and droplet.xtc into.
    #[arg(long, default_value = "data")]
    pub out_dir: PathBuf,
    /// Number of argon atoms.
    #[arg(long, default_value_t = DropletParams::default().atoms, allow_negative_numbers = true)]
    pub atoms: usize,
    /// Number of frames.
    #[arg(long, default_value_t = DropletParams::default().frames, allow_negative_numbers = true)]
    pub frames: usize,
    /// Seed of the starting velocities.
    #[arg(long, default_value_t = DropletParams::default().seed, allow_negative_numbers = true)]
    pub seed: u64,
}

/// Arguments of `atomcast generate random`.
#[derive(Debug, clap::Args)]
pub struct RandomArgs {
    /// Number of atoms.
    #[arg(long, allow_negative_numbers = true)]
    pub atoms: usize,
    /// Number of frames.
    #[arg(long, default_value_t = 1, allow_negative_numbers = true)]
    pub frames: usize,
    /// Atoms per Å³ (liquid water ≈ 0.1), more than 0 and at most 10.
    #[arg(long, default_value_t = 0.1, value_parser = parse_density, allow_negative_numbers = true)]
    pub density: f64,
    /// Seed of positions, elements and jitter.
    #[arg(long, default_value_t = 1, allow_negative_numbers = true)]
    pub seed: u64,
    /// Output file; the format comes from the extension (xyz, gro, xtc, trr, dcd).
    #[arg(short, long)]
    pub output: PathBuf,
    /// Also write the first frame as a GRO topology here (for binary outputs), named `.gro`.
    #[arg(long, value_parser = parse_gro_path)]
    pub write_top: Option<PathBuf>,
}

/// Arguments of `atomcast generate tile`.
#[derive(Debug, clap::Args)]
pub struct TileArgs {
    /// The system to tile (GRO, PDB, XYZ): names, elements, and the frame when no --traj is given.
    #[arg(long)]
    pub top: PathBuf,
    /// Its trajectory; its frames are tiled (cycled forwards and backwards when --frames asks for more),
    /// their times and steps going on at the spacing of its first two frames (1 ps and 1 step where
    /// it gives none).
    #[arg(long)]
    pub traj: Option<PathBuf>,
    /// Number of copies; split into nx × ny × nz as close to a cube as its factors allow.
    #[arg(long, allow_negative_numbers = true)]
    pub copies: usize,
    /// Number of frames to write (default: those of the source).
    #[arg(long, allow_negative_numbers = true)]
    pub frames: Option<usize>,
    /// Output file; the format comes from the extension (xyz, gro, xtc, trr, dcd).
    #[arg(short, long)]
    pub output: PathBuf,
    /// Also write the first tiled frame as a GRO topology here (for binary outputs), named `.gro`.
    #[arg(long, value_parser = parse_gro_path)]
    pub write_top: Option<PathBuf>,
}

/// Memory per atom written, bytes: its topology entry, one frame in and out, and the writer's
/// share (an estimate for [`super::ensure_memory`]).
const PER_ATOM_BYTES: u128 = std::mem::size_of::<crate::io::Atom>() as u128 + 64;

/// A `--write-top` path: a GRO file, the topology (names, residues) a binary trajectory lacks.
fn parse_gro_path(s: &str) -> Result<PathBuf, String> {
    let path = PathBuf::from(s);
    if path.extension().is_some_and(|e| e.eq_ignore_ascii_case("gro")) {
        Ok(path)
    } else {
        Err(format!("`{s}` is no GRO file: the topology is written as GRO, named .gro"))
    }
}

/// Run the command.
pub fn run(args: GenerateArgs) -> anyhow::Result<()> {
    match args.kind {
        Kind::Sample(a) => {
            at_least_one(a.atoms, a.frames)?;
            // the topology, and every frame: the simulation keeps them all (and an energy each)
            // until they are written
            let per_frame = (std::mem::size_of::<Frame>() + std::mem::size_of::<generate::DropletEnergy>()) as u128;
            let bytes = a.atoms as u128 * (PER_ATOM_BYTES + a.frames as u128 * FRAME_BYTES_PER_ATOM)
                + a.frames as u128 * per_frame;
            super::ensure_memory(&format!("--atoms {} --frames {}", a.atoms, a.frames), bytes)?;
            let params = DropletParams { atoms: a.atoms, frames: a.frames, seed: a.seed, ..DropletParams::default() };
            write_sample(&a.out_dir, &params)
        }
        Kind::Random(a) => {
            at_least_one(a.atoms, a.frames)?;
            for out in std::iter::once(&a.output).chain(&a.write_top) {
                FrameWriter::format_for(out)?;
            }
            // the topology, one frame and the writer's buffer; the file, on its disk
            super::ensure_memory(&format!("--atoms {}", a.atoms), a.atoms as u128 * PER_ATOM_BYTES)?;
            let least = a.atoms as u128 * a.frames as u128 * super::least_bytes_per_atom(&a.output);
            super::ensure_disk(&format!("--atoms {} --frames {}", a.atoms, a.frames), &a.output, least)?;
            let side = generate::random_box_side(a.atoms, a.density);
            if side > MAX_BOX_SIDE {
                anyhow::bail!(
                    "--density {}: {} atoms would fill a box {side:.3e} Å wide, beyond the {MAX_BOX_SIDE:e} Å that \
                     32-bit coordinates hold to 0.1 Å: give a density of at least {:.3e}",
                    a.density,
                    a.atoms,
                    a.atoms as f64 / MAX_BOX_SIDE.powi(3)
                );
            }
            // a GRO's columns hold up to 9999.999 nm: a box wider (by more than an Å) is refused
            // before anything is simulated or written, where the writer would refuse an atom past
            // them only after writing frames (its file then thrown away)
            let gro = |p: &Path| p.extension().is_some_and(|e| e.eq_ignore_ascii_case("gro"));
            if let Some(p) = std::iter::once(&a.output).chain(&a.write_top).find(|p| gro(p))
                && side > GRO_MAX_NM * 10.0 + 1.0
            {
                anyhow::bail!(
                    "--density {}: {} atoms fill a box {side:.1} Å wide, wider than the {GRO_MAX_NM} nm a GRO \
                     file's columns hold ({})",
                    a.density,
                    a.atoms,
                    p.display()
                );
            }
            let system = generate::random_box(a.atoms, a.density, a.seed);
            let frame_at = |i: usize, f: &mut Frame| {
                system.frame_into(i, f);
                Ok(())
            };
            let top = a.write_top.as_ref().map(|top| write_beside(top, &system.topology, 1, frame_at)).transpose()?;
            write_together(top, || write_beside(&a.output, &system.topology, a.frames, frame_at))
        }
        Kind::Tile(a) => tile_to_file(&a.top, a.traj.as_deref(), a.copies, a.frames, &a.output, a.write_top.as_deref()),
    }
}

/// Bytes an atom takes in each frame held in memory (three f32 and the vector's share).
const FRAME_BYTES_PER_ATOM: u128 = 16;

/// A file of no atom or no frame is one that no reader takes (atomcast's own refuses an empty
/// file): refused before anything is written.
fn at_least_one(atoms: usize, frames: usize) -> anyhow::Result<()> {
    anyhow::ensure!(atoms >= 1, "--atoms must be at least 1");
    anyhow::ensure!(frames >= 1, "--frames must be at least 1");
    Ok(())
}

/// Simulate the droplet and write `dir/droplet.gro` (topology and first frame) and `dir/droplet.xtc`.
pub fn write_sample(dir: &Path, params: &DropletParams) -> anyhow::Result<()> {
    std::fs::create_dir_all(dir).with_context(|| format!("cannot create {}", dir.display()))?;
    let start = Instant::now();
    let droplet = generate::lj_droplet(params);
    eprintln!(
        "simulated {} atoms × {} frames in {:.1} s (T {:.0} K → {:.0} K)",
        params.atoms,
        params.frames,
        start.elapsed().as_secs_f64(),
        droplet.energies.first().map_or(0.0, |e| e.temperature) * generate::ARGON_EPSILON_K,
        droplet.energies.last().map_or(0.0, |e| e.temperature) * generate::ARGON_EPSILON_K,
    );
    let frames = &droplet.frames;
    let copy = |i: usize, f: &mut Frame| {
        if let Some(src) = frames.get(i) {
            f.clone_from(src);
        }
        Ok(())
    };
    let gro = write_beside(&dir.join("droplet.gro"), &droplet.topology, 1, copy)?;
    write_together(Some(gro), || write_beside(&dir.join("droplet.xtc"), &droplet.topology, frames.len(), copy))
}

/// The largest coordinate a GRO file's columns hold, nm (`%8.3f`).
const GRO_MAX_NM: f64 = 9999.999;

/// The widest random box `generate random` makes, Å: f32 coordinates hold it to 0.1 Å.
const MAX_BOX_SIDE: f64 = 1e6;

/// The densest random box `generate random` makes, atoms per Å³: atoms 0.46 Å apart on average,
/// a hundred times liquid water's (the densest solids hold about 0.2).
const MAX_DENSITY: f64 = 10.0;

/// Parse a number density, atoms per Å³: finite, more than 0 and at most [`MAX_DENSITY`].
fn parse_density(s: &str) -> Result<f64, String> {
    match s.trim().parse::<f64>() {
        Ok(d) if d.is_finite() && d > 0.0 && d <= MAX_DENSITY => Ok(d),
        _ => Err(format!("density `{s}` needs a number of atoms per Å³ more than 0 and at most {MAX_DENSITY}")),
    }
}

/// Tile `top` (frames from `traj`, or from `top` itself) `copies` times and write `frames` frames to
/// `output`, plus the first tiled frame as GRO to `write_top` when given.
pub fn tile_to_file(
    top: &Path,
    traj: Option<&Path>,
    copies: usize,
    frames: Option<usize>,
    output: &Path,
    write_top: Option<&Path>,
) -> anyhow::Result<()> {
    anyhow::ensure!(copies >= 1, "--copies must be at least 1");
    anyhow::ensure!(frames != Some(0), "--frames must be at least 1");
    // names and elements come from --top: a bare trajectory has none
    let format = io::detect_format(top)?;
    anyhow::ensure!(
        format.has_topology(),
        "--top {}: {} {format} file carries no topology; give a GRO, PDB, XYZ or LAMMPS dump (and the \
         trajectory with --traj)",
        top.display(),
        format.article()
    );
    let inputs: Vec<&Path> = std::iter::once(top).chain(traj).collect();
    for out in std::iter::once(output).chain(write_top) {
        super::refuse_writing_over(out, &inputs)?;
        // a name of no format is refused before anything is written (not after --write-top's file)
        FrameWriter::format_for(out)?;
    }
    let system = match traj {
        Some(t) => io::open_system(Some(top), t)?,
        None => io::open_system(None, top)?,
    };
    let source_frames = system.trajectory.frame_count();
    anyhow::ensure!(source_frames > 0, "{} has no complete frame", system.trajectory.path().display());
    let atoms = system.topology.len() as u128 * copies as u128;
    super::ensure_memory(&format!("--copies {copies} ({atoms} atoms)"), atoms * PER_ATOM_BYTES)?;
    let counts = generate::tile_counts(copies);
    let topology = generate::tile_topology(&system.topology, counts);
    let mut source = Frame::default();
    system.trajectory.read_frame(0, &mut source)?;
    // Each frame is tiled along its own cell (the periodic images the simulation had, whose cell
    // may change under pressure coupling); a frame without a cell along the first frame's bounding
    // box, one lattice for all, so that tiles do not jump as the box of the atoms changes.
    let boxed = generate::tile_lattice(&source);
    if !generate::has_cell(&source) {
        eprintln!(
            "{} gives no cell: the copies are tiled along its bounding box, 3 Å apart, and the output's \
             cell is that box's tiles",
            system.trajectory.path().display()
        );
    }
    eprintln!(
        "tiling {} atoms {}×{}×{} → {} atoms",
        system.topology.len(),
        counts[0],
        counts[1],
        counts[2],
        topology.len()
    );
    let count = frames.unwrap_or(source_frames);
    let least = topology.len() as u128 * count as u128 * super::least_bytes_per_atom(output);
    super::ensure_disk(&format!("--copies {copies} --frames {count}"), output, least)?;
    let spacing = source_spacing(system.trajectory.as_ref(), &source);
    let mut loaded = Some(0usize);
    let mut frame_at = |i: usize, out: &mut Frame| {
        let want = generate::ping_pong(i, source_frames);
        if loaded != Some(want) {
            system.trajectory.read_frame(want, &mut source)?;
            loaded = Some(want);
        }
        let lattice = if generate::has_cell(&source) { generate::tile_lattice(&source) } else { boxed };
        generate::tile_frame(&source, &lattice, counts, out);
        // The source's spacing, counted on, even where its frames are cycled backwards
        out.time = Some(i as f64 * spacing.time);
        out.step = i64::try_from(i).ok().and_then(|i| i.checked_mul(spacing.step));
        Ok(())
    };
    let top = write_top.map(|path| write_beside(path, &topology, 1, &mut frame_at)).transpose()?;
    write_together(top, || write_beside(output, &topology, count, &mut frame_at))
}

/// How far apart a tiled trajectory's frames are: its source's first two frames' time and step
/// apart, where both go forwards, else 1 ps and 1 step.
struct Spacing {
    time: f64,
    step: i64,
}

/// The [`Spacing`] of `trajectory`, whose frame 0 is `first` (1 ps and 1 step where its frame 1
/// cannot be read: the tiling then fails at that frame, with the output left as it was).
fn source_spacing(trajectory: &dyn io::TrajectoryReader, first: &Frame) -> Spacing {
    let mut spacing = Spacing { time: 1.0, step: 1 };
    let mut second = Frame::default();
    if trajectory.frame_count() < 2 || trajectory.read_frame(1, &mut second).is_err() {
        return spacing;
    }
    if let (Some(a), Some(b)) = (first.time, second.time)
        && b - a > 0.0
        && (b - a).is_finite()
    {
        spacing.time = b - a;
    }
    if let (Some(a), Some(b)) = (first.step, second.step)
        && let Some(d) = b.checked_sub(a).filter(|&d| d > 0)
    {
        spacing.step = d;
    }
    spacing
}

/// Files of one command put in place together: `first` (written, not yet renamed), then `second`
/// written; where `second` fails, `first` is thrown away too, so that a failed run leaves every
/// file that was there as it was (a `--write-top` GRO, the sample's `droplet.gro`).
fn write_together(first: Option<Pending>, second: impl FnOnce() -> anyhow::Result<Pending>) -> anyhow::Result<()> {
    match second() {
        Ok(second) => {
            if let Some(first) = first {
                first.complete()?;
            }
            second.complete()
        }
        Err(e) => match first {
            Some(first) => {
                let kept = first.discard();
                Err(anyhow::anyhow!("{e:#}\n({kept})"))
            }
            None => Err(e),
        },
    }
}

/// A file written beside its name ([`write_beside`]), not yet renamed to it.
pub struct Pending {
    place: Placement,
    path: PathBuf,
    atoms: usize,
    frames: usize,
    seconds: f64,
}

impl Pending {
    /// Rename the file to its name, and report its size and speed.
    pub fn complete(self) -> anyhow::Result<()> {
        self.place.complete(&self.path)?;
        let bytes = std::fs::metadata(&self.path).map(|m| m.len()).unwrap_or(0);
        eprintln!(
            "wrote {}: {} atoms × {}, {:.1} MB in {:.1} s",
            self.path.display(),
            self.atoms,
            crate::io::frame_count_words(self.frames),
            bytes as f64 / 1e6,
            self.seconds
        );
        Ok(())
    }

    /// Throw the file away: what is at its name then (as words for a message).
    pub fn discard(self) -> String {
        self.place.discard(&self.path, true)
    }
}

/// Write `count` frames beside `path` with a progress bar on a terminal ([`Placement`]), to be
/// renamed to it once whole ([`Pending::complete`]): where a frame fails (a source frame that cannot
/// be read, an atom past what the format's columns hold), an error, with the file thrown away, so
/// that a file that was at `path` stays as it was and a new one is not left behind, empty or cut.
pub fn write_beside(
    path: &Path,
    topology: &Topology,
    count: usize,
    frame_at: impl FnMut(usize, &mut Frame) -> io::Result<()>,
) -> anyhow::Result<Pending> {
    let bar = if std::io::stderr().is_terminal() {
        let bar = ProgressBar::new(count as u64);
        if let Ok(style) = ProgressStyle::with_template("{msg} [{bar:30}] {pos}/{len} frames, {eta} left") {
            bar.set_style(style.progress_chars("=> "));
        }
        bar.set_message(path.display().to_string());
        bar
    } else {
        ProgressBar::hidden()
    };
    let start = Instant::now();
    let place = Placement::new(path)?;
    let mut opened = false;
    let written = FrameWriter::create_for(path, place.written(path), topology.len()).and_then(|w| {
        opened = true;
        generate::write_trajectory(w, topology, count, frame_at, |_| bar.inc(1))
    });
    bar.finish_and_clear();
    if let Err(e) = written {
        let kept = place.discard(path, opened);
        anyhow::bail!("{e}\n({kept})");
    }
    let seconds = start.elapsed().as_secs_f64();
    Ok(Pending { place, path: path.to_path_buf(), atoms: topology.len(), frames: count, seconds })
}
