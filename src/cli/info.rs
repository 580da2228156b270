//! `atomcast info`: what a trajectory holds — format, atoms, frames, element counts, cell, time
//! range, the bounding box of frame 0 and any warnings — as text or one JSON object.
//!
//! Reads through [`crate::io::TrajectoryReader`] only, so every format works the same; it never
//! changes the files it reads.

use std::collections::BTreeMap;
use std::io::IsTerminal;
use std::path::{Path, PathBuf};
use std::time::Duration;

use anyhow::Context;
use serde::Serialize;

use crate::io::{self, Cell, Frame};

/// Arguments of `atomcast info`.
#[derive(Debug, clap::Args)]
pub struct InfoArgs {
    /// One file, or a topology then a trajectory (`conf.gro traj.xtc`).
    #[arg(required = true, num_args = 1..=2)]
    pub files: Vec<PathBuf>,
    /// The topology (names, elements) for the trajectory, instead of naming it first.
    #[arg(long)]
    pub top: Option<PathBuf>,
    /// Print one JSON object instead of text.
    #[arg(long)]
    pub json: bool,
    /// Read every frame, as `gmx check` does, and say which cannot be read (exit 1 where any
    /// cannot, or where the reader warned of the file: damage after the frames it kept, or a
    /// header that counts frames the file does not hold, a DCD's NSET, which a file cut at a
    /// frame's end leaves): without it only frame 0 and the last are read.
    #[arg(long)]
    pub check: bool,
}

/// The periodic cell of frame 0: vectors (Å), lengths (Å) and angles α β γ (degrees).
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct CellInfo {
    /// The box vectors a, b, c as rows.
    pub vectors: Cell,
    /// |a|, |b|, |c|.
    pub lengths: [f64; 3],
    /// α = ∠(b, c), β = ∠(a, c), γ = ∠(a, b).
    pub angles: [f64; 3],
    /// The corner the vectors start from (Å): the origin, or where the file places the cell (a
    /// LAMMPS dump's `xlo ylo zlo`).
    pub origin: [f32; 3],
}

impl CellInfo {
    /// Lengths and angles of a cell whose vectors start at `origin`.
    pub fn of(cell: Cell, origin: [f32; 3]) -> CellInfo {
        let v = cell.map(|r| r.map(f64::from));
        let dot = |a: [f64; 3], b: [f64; 3]| a[0] * b[0] + a[1] * b[1] + a[2] * b[2];
        let len = |a: [f64; 3]| dot(a, a).sqrt();
        let angle = |a: [f64; 3], b: [f64; 3]| {
            let d = len(a) * len(b);
            if d > 0.0 { (dot(a, b) / d).clamp(-1.0, 1.0).acos().to_degrees() } else { 0.0 }
        };
        let [a, b, c] = v;
        let (lengths, angles) = ([len(a), len(b), len(c)], [angle(b, c), angle(a, c), angle(a, b)]);
        CellInfo { vectors: cell, lengths, angles, origin }
    }
}

/// The time range of the trajectory in ps (first and last frame).
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct TimeRange {
    /// Time of the first frame.
    pub first: f64,
    /// Time of the last frame.
    pub last: f64,
}

/// An axis-aligned bounding box in Å.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct BoundingBox {
    /// Smallest x, y, z.
    pub min: [f32; 3],
    /// Largest x, y, z.
    pub max: [f32; 3],
}

/// What `atomcast info` reports.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Info {
    /// The files given.
    pub files: Vec<String>,
    /// The trajectory's format.
    pub format: String,
    /// The file the topology came from, if any.
    pub topology: Option<String>,
    /// Atoms per frame.
    pub atoms: usize,
    /// Complete frames.
    pub frames: usize,
    /// Element symbol (`X` for unknown) → number of atoms.
    pub elements: BTreeMap<String, usize>,
    /// Bonds the topology gives.
    pub bonds: usize,
    /// The lowest and highest temperature factor (a PDB's B-factors, Å²), where some atom's is not
    /// 0: what `--color beta` spans.
    pub beta: Option<[f32; 2]>,
    /// The cell of frame 0.
    pub cell: Option<CellInfo>,
    /// First and last frame time, where the file gives times.
    pub time: Option<TimeRange>,
    /// Bounding box of frame 0.
    pub bbox: Option<BoundingBox>,
    /// Problems that did not stop reading.
    pub warnings: Vec<String>,
    /// What the reader says of how it reads the file, which is no problem of it (a LAMMPS dump's
    /// reduced units): no reason for `--check` to fail.
    pub notes: Vec<String>,
    /// With `--check`: the frames that cannot be read, each with why, in order (at most
    /// [`CHECK_SHOWN`]), and how many there are.
    pub check: Option<Check>,
}

/// What `info --check` found.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Check {
    /// Frames read.
    pub frames: usize,
    /// How many of them cannot be read.
    pub unreadable: usize,
    /// The first of those (at most [`CHECK_SHOWN`]): frame number and why.
    pub first_unreadable: Vec<(usize, String)>,
    /// What the reader warned of the file (damage after the frames kept, a header that promises
    /// more frames, …): a check with any fails too, since the file may hold more than was read
    /// or have held more than it does.
    pub reader_warnings: usize,
}

impl Check {
    /// Whether the file passed: every frame read, and nothing warned of.
    pub fn passed(&self) -> bool {
        self.unreadable == 0 && self.reader_warnings == 0
    }
}

/// The unreadable frames `info --check` names.
pub const CHECK_SHOWN: usize = 10;

/// Read every frame of `reader` on every core, each core with a frame buffer of its own.
fn check_every_frame(reader: &dyn io::TrajectoryReader) -> Check {
    use rayon::prelude::*;
    let mut failed: Vec<(usize, String)> = (0..reader.frame_count())
        .into_par_iter()
        .map_init(Frame::default, |frame, i| reader.read_frame(i, frame).err().map(|e| (i, e.to_string())))
        .flatten()
        .collect();
    failed.sort_by_key(|(i, _)| *i);
    let unreadable = failed.len();
    failed.truncate(CHECK_SHOWN);
    Check {
        frames: reader.frame_count(),
        unreadable,
        first_unreadable: failed,
        reader_warnings: reader.warnings().len(),
    }
}

/// A spinner on stderr while `what` runs, only when stderr is a terminal.
pub fn with_spinner<T>(message: String, what: impl FnOnce() -> T) -> T {
    if !std::io::stderr().is_terminal() {
        return what();
    }
    let bar = indicatif::ProgressBar::new_spinner();
    bar.set_message(message);
    bar.enable_steady_tick(Duration::from_millis(100));
    let out = what();
    bar.finish_and_clear();
    out
}

/// Open what FILES and `--top` name, with a spinner on a terminal.
pub fn open(files: &[PathBuf], top: Option<&Path>) -> anyhow::Result<io::System> {
    let (top, traj) = io::split_files(files, top).map_err(anyhow::Error::msg)?;
    let system = with_spinner(format!("indexing {}", traj.display()), || io::open_system(top, traj))?;
    Ok(system)
}

/// Gather the report.
pub fn gather(args: &InfoArgs) -> anyhow::Result<Info> {
    let system = open(&args.files, args.top.as_deref())?;
    let reader = system.trajectory.as_ref();
    let mut elements = BTreeMap::new();
    for a in &system.topology.atoms {
        *elements.entry(a.element.symbol().to_string()).or_insert(0) += 1;
    }
    let (mut cell, mut time, mut bbox) = (None, None, None);
    let notes = reader.notes().to_vec();
    let mut warnings: Vec<String> = system.warnings.iter().filter(|w| !notes.contains(w)).cloned().collect();
    let mut first = Frame::default();
    let first_read = match reader.frame_count() {
        0 => false,
        // `--check` reports the frames that cannot be read, the first among them: the report,
        // without what frame 0 would have said (cell, box, times)
        _ if args.check => reader.read_frame(0, &mut first).is_ok(),
        _ => {
            reader.read_frame(0, &mut first).context("cannot read frame 0")?;
            true
        }
    };
    if first_read {
        cell = first.cell.map(|c| CellInfo::of(c, first.cell_origin));
        bbox = first.bounding_box().map(|(min, max)| BoundingBox { min, max });
        let (last_time, warning) = last_time(reader, &first);
        warnings.extend(warning);
        time = first.time.zip(last_time).map(|(first, last)| TimeRange { first, last });
    }
    let check = args.check.then(|| {
        with_spinner(format!("reading every frame of {}", reader.path().display()), || check_every_frame(reader))
    });
    Ok(Info {
        files: args.files.iter().map(|p| p.display().to_string()).collect(),
        format: reader.format().to_string(),
        topology: system.topology_path.as_ref().map(|p| p.display().to_string()),
        atoms: reader.atom_count(),
        frames: reader.frame_count(),
        elements,
        bonds: system.topology.bonds.len(),
        beta: beta_range(&system.topology),
        cell,
        time,
        bbox,
        warnings,
        notes,
        check,
    })
}

/// Frames [`last_time`] reads back from the end, past a damaged last frame, for a time range.
const LAST_FRAMES_TRIED: usize = 16;

/// The time of the last frame of `reader`, whose frame 0 is `first`; where that frame cannot be
/// read (a file cut or damaged at its end), the time of the last of the frames before it that can
/// be (trying [`LAST_FRAMES_TRIED`]), and a warning that says so.
fn last_time(reader: &dyn io::TrajectoryReader, first: &Frame) -> (Option<f64>, Option<String>) {
    let count = reader.frame_count();
    let mut frame = Frame::default();
    let mut damaged: Option<(usize, String)> = None;
    for index in (1..count).rev().take(LAST_FRAMES_TRIED) {
        match reader.read_frame(index, &mut frame) {
            Ok(()) => {
                let warning = damaged.map(|(last, e)| {
                    format!("the last frame, {last}, cannot be read ({e}): the time range ends at frame {index}")
                });
                return (frame.time, warning);
            }
            Err(e) => {
                damaged.get_or_insert((index, e.to_string()));
            }
        }
    }
    match damaged {
        None => (first.time, None),
        Some((last, e)) => {
            let before = match (count - 1).min(LAST_FRAMES_TRIED) - 1 {
                0 => String::new(),
                1 => ", nor the frame before it".to_string(),
                n => format!(", nor the {n} frames before it"),
            };
            let warning =
                format!("the last frame, {last}, cannot be read ({e}){before}: the time range ends at frame 0");
            (first.time, Some(warning))
        }
    }
}

/// The lowest and highest temperature factor of `topology`, where some atom's is not 0.
fn beta_range(topology: &io::Topology) -> Option<[f32; 2]> {
    let betas = topology.atoms.iter().map(|a| a.beta);
    let (lo, hi) = betas.fold((f32::INFINITY, f32::NEG_INFINITY), |(lo, hi), b| (lo.min(b), hi.max(b)));
    (topology.atoms.iter().any(|a| a.beta != 0.0)).then_some([lo, hi])
}

/// `12345678` → `12,345,678`.
pub fn grouped(n: usize) -> String {
    let s = n.to_string();
    let mut out = String::new();
    for (i, c) in s.chars().enumerate() {
        if i > 0 && (s.len() - i).is_multiple_of(3) {
            out.push(',');
        }
        out.push(c);
    }
    out
}

/// The text `info` prints.
fn text(info: &Info) -> Result<String, std::fmt::Error> {
    use std::fmt::Write;
    let mut out = String::new();
    writeln!(out, "file(s):   {}", info.files.join(" + "))?;
    writeln!(out, "format:    {}", info.format)?;
    if let Some(t) = &info.topology {
        writeln!(out, "topology:  {t}")?;
    }
    writeln!(out, "atoms:     {}", grouped(info.atoms))?;
    writeln!(out, "frames:    {}", grouped(info.frames))?;
    let mut counts: Vec<(&String, &usize)> = info.elements.iter().collect();
    counts.sort_by(|a, b| b.1.cmp(a.1).then(a.0.cmp(b.0)));
    let list: Vec<String> = counts.iter().map(|(e, n)| format!("{e} {}", grouped(**n))).collect();
    writeln!(out, "elements:  {}", list.join(", "))?;
    if info.bonds > 0 {
        writeln!(out, "bonds:     {}", grouped(info.bonds))?;
    }
    if let Some([lo, hi]) = info.beta {
        writeln!(out, "beta:      {lo:.2} – {hi:.2} Å² (temperature factors)")?;
    }
    match &info.cell {
        Some(c) => writeln!(
            out,
            "cell:      a {:.3} b {:.3} c {:.3} Å, α {:.2}° β {:.2}° γ {:.2}°",
            c.lengths[0], c.lengths[1], c.lengths[2], c.angles[0], c.angles[1], c.angles[2]
        )?,
        None => writeln!(out, "cell:      none")?,
    }
    if let Some(c) = info.cell.as_ref().filter(|c| c.origin != [0.0; 3]) {
        writeln!(out, "           from ({:.3}, {:.3}, {:.3}) Å", c.origin[0], c.origin[1], c.origin[2])?;
    }
    match &info.time {
        Some(t) => writeln!(out, "time:      {} – {} ps", short(t.first), short(t.last))?,
        None => writeln!(out, "time:      not given")?,
    }
    if let Some(b) = &info.bbox {
        writeln!(
            out,
            "bbox:      ({:.3}, {:.3}, {:.3}) – ({:.3}, {:.3}, {:.3}) Å (frame 0)",
            b.min[0], b.min[1], b.min[2], b.max[0], b.max[1], b.max[2]
        )?;
    }
    for n in &info.notes {
        writeln!(out, "note:      {n}")?;
    }
    for w in &info.warnings {
        writeln!(out, "warning:   {w}")?;
    }
    if let Some(c) = &info.check {
        match c.unreadable {
            0 if c.reader_warnings > 0 => writeln!(
                out,
                "checked:   every frame indexed read ({}), but the reader warned of the file: see the warnings",
                grouped(c.frames)
            )?,
            0 => writeln!(out, "checked:   every frame read ({})", grouped(c.frames))?,
            n => {
                writeln!(out, "checked:   {} of {} frames cannot be read", grouped(n), grouped(c.frames))?;
                for (i, why) in &c.first_unreadable {
                    writeln!(out, "           frame {i}: {why}")?;
                }
                if n > c.first_unreadable.len() {
                    writeln!(out, "           and {} more", grouped(n - c.first_unreadable.len()))?;
                }
            }
        }
    }
    Ok(out)
}

/// Run the command.
pub fn run(args: InfoArgs) -> anyhow::Result<()> {
    let info = gather(&args)?;
    let mut text = if args.json { serde_json::to_string_pretty(&info)? } else { text(&info)? };
    if args.json {
        text.push('\n');
    }
    super::print_out(&text)?;
    match &info.check {
        Some(c) if c.unreadable > 0 => {
            anyhow::bail!(
                "{} of {} frames cannot be read ({})",
                grouped(c.unreadable),
                grouped(c.frames),
                info.files.join(" + ")
            )
        }
        Some(c) if !c.passed() => {
            anyhow::bail!(
                "{} frame{} read, but the reader warned of the file ({})",
                grouped(c.frames),
                if c.frames == 1 { "" } else { "s" },
                info.files.join(" + ")
            )
        }
        _ => Ok(()),
    }
}

/// A time for people: f32 times widened to f64 carry digits the file never had (900.0000610…).
fn short(t: f64) -> String {
    let s = format!("{:.4}", t);
    s.trim_end_matches('0').trim_end_matches('.').to_string()
}
