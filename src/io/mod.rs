//! Trajectory and topology input. No GL in here, ever.
//!
//! Every reader builds a byte-offset index of its frames with one fast scan at open time, then serves
//! any frame directly through [`TrajectoryReader::read_frame`], which takes `&self` so frames can be
//! decoded in parallel (readers use positioned reads, never a shared cursor). Lengths are Å and times ps
//! after reading, whatever the file stores.
//!
//! Errors name the file and the line (text) or byte offset (binary). Readers never panic on file data,
//! never allocate more than the file could hold, and keep every complete frame before a damaged one.

pub mod binary;
pub mod dcd;
pub mod elements;
pub mod gro;
pub mod index_cache;
pub mod lammps;
pub mod pdb;
pub mod text;
pub mod trr;
pub mod waiting;
pub mod write;
pub mod xtc;
pub mod xyz;

use std::fmt;
use std::path::{Path, PathBuf};

pub use elements::Element;

/// A periodic cell: the three box vectors a, b, c as rows, in Å.
pub type Cell = [[f32; 3]; 3];

/// Box vectors (rows, Å: a along x, b in the xy plane) from lengths (Å) and angles α (b,c), β (a,c),
/// γ (a,b) in degrees, as PDB's `CRYST1` and DCD's unit cell give them. A right angle gives exact
/// zeros (its cosine, 6·10⁻¹⁷ in f64, is taken as zero). `None` for what no cell has: a length
/// that is not positive, an angle outside (0°, 180°), angles no three vectors make (one of them
/// larger than the sum of the other two, or the three summing to 360° or more: the cell would have
/// no volume), and lengths past f32's range.
pub fn cell_from_lengths_angles(a: f64, b: f64, c: f64, alpha: f64, beta: f64, gamma: f64) -> Option<Cell> {
    let inside = |x: f64| x > 0.0 && x < 180.0;
    if !(a > 0.0 && b > 0.0 && c > 0.0 && inside(alpha) && inside(beta) && inside(gamma)) {
        return None;
    }
    let (ca, cb, cg) = (alpha.to_radians().cos(), beta.to_radians().cos(), gamma.to_radians().cos());
    // Exact right angles stay exactly zero.
    let clean = |x: f64| if x.abs() < 1e-12 { 0.0 } else { x };
    let (ca, cb, cg) = (clean(ca), clean(cb), clean(cg));
    let sg = (1.0 - cg * cg).sqrt();
    let cx = c * cb;
    let cy = c * (ca - cb * cg) / sg;
    // the squared height of c over the ab plane: c² (1 − cos²α − cos²β − cos²γ + 2 cosα cosβ cosγ) / sin²γ
    let cz2 = c * c - cx * cx - cy * cy;
    // (a height below 10⁻⁶ of c is the rounding of zero: angles summing to 360°)
    if cz2.is_nan() || cz2 <= c * c * 1e-12 {
        return None;
    }
    let cell =
        [[a as f32, 0.0, 0.0], [(b * cg) as f32, (b * sg) as f32, 0.0], [cx as f32, cy as f32, cz2.sqrt() as f32]];
    cell.iter().flatten().all(|v| v.is_finite()).then_some(cell)
}

/// How a reader's warning of a last frame that the file ends inside closes: a file may be cut, or
/// a simulation may still be writing it (a viewer that follows the file drops the warning: it then
/// tells of damage as it finds it).
pub const CUT_OR_BEING_WRITTEN: &str = "the file is cut or still being written";

/// Drop from `warnings` those of a last frame that the file ends inside ([`CUT_OR_BEING_WRITTEN`]),
/// as a viewer that follows a file does; whether any was dropped.
pub fn drop_cut_tail_warnings(warnings: &mut Vec<String>) -> bool {
    let before = warnings.len();
    warnings.retain(|w| !w.contains(CUT_OR_BEING_WRITTEN));
    warnings.len() != before
}

/// The machine's memory in bytes, where the system says (Linux's `/proc/meminfo`).
pub fn machine_memory() -> Option<u128> {
    meminfo("MemTotal:")
}

/// The memory free to take now, in bytes (Linux's `MemAvailable`: free memory and the cache the
/// kernel may drop), where the system says.
pub fn available_memory() -> Option<u128> {
    meminfo("MemAvailable:")
}

fn meminfo(key: &str) -> Option<u128> {
    let text = std::fs::read_to_string("/proc/meminfo").ok()?;
    let line = text.lines().find(|l| l.starts_with(key))?;
    let kib: u128 = line.split_whitespace().nth(1)?.parse().ok()?;
    Some(kib * 1024)
}

/// `n` frames in words: "1 frame", "98 frames" (for messages).
pub fn frame_count_words(n: usize) -> String {
    if n == 1 { "1 frame".into() } else { format!("{n} frames") }
}

/// Where in a file something went wrong.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Location {
    /// A 1-based line number in a text file.
    Line(u64),
    /// A 0-based byte offset in a binary file.
    Byte(u64),
    /// The file as a whole.
    File,
}

/// A followed file's refusal at a refresh (written again with frames of another atom count),
/// kept with the file's identity, length and modification time: a refresh that finds the file as
/// it was when refused gives the same error without indexing it again (a 215 MB GRO's scan is
/// 65–73 ms, and a follower looks once a second), and any change to it is looked at anew.
#[derive(Debug, Default)]
pub(crate) struct Refusal {
    kept: Option<(FileStamp, String)>,
}

/// A file as `stat` sees it: device, inode, length, modification time.
type FileStamp = (u64, u64, u64, std::time::SystemTime);

fn file_stamp(path: &Path) -> Option<FileStamp> {
    use std::os::unix::fs::MetadataExt;
    let m = std::fs::metadata(path).ok()?;
    Some((m.dev(), m.ino(), m.len(), m.modified().ok()?))
}

impl Refusal {
    /// The kept refusal again, where the file at `path` is as it was when refused.
    pub(crate) fn again(&self, path: &Path) -> Option<Error> {
        let (stamp, what) = self.kept.as_ref()?;
        (file_stamp(path).as_ref() == Some(stamp)).then(|| Error::in_file(path, what.clone()))
    }

    /// Refuse the file at `path` as it is now, for `what`: the error to return.
    pub(crate) fn refuse(&mut self, path: &Path, what: String) -> Error {
        self.kept = file_stamp(path).map(|stamp| (stamp, what.clone()));
        Error::in_file(path, what)
    }

    /// Forget it: the file was taken.
    pub(crate) fn clear(&mut self) {
        self.kept = None;
    }
}

/// An input error. Its `Display` is `<what> (<path>:<line>)` or `<what> (<path>: byte <offset>)`.
#[derive(Debug, thiserror::Error)]
pub enum Error {
    /// The operating system refused an operation on the file.
    #[error("{what}: {os_error} ({})", path.display())]
    Io {
        /// What was being attempted.
        what: String,
        /// The file.
        path: PathBuf,
        /// The OS error, in the message (not a source of its own, which a chain of errors would
        /// print a second time).
        os_error: std::io::Error,
    },
    /// The content of the file is malformed or unsupported.
    #[error("{what} ({})", Self::place(path, *at))]
    Format {
        /// What is wrong.
        what: String,
        /// The file.
        path: PathBuf,
        /// Where in it.
        at: Location,
    },
}

impl Error {
    /// A format error at a 1-based line of a text file.
    pub fn at_line(path: &Path, line: u64, what: impl Into<String>) -> Self {
        Error::Format { what: what.into(), path: path.to_path_buf(), at: Location::Line(line) }
    }

    /// A format error at a byte offset of a binary file.
    pub fn at_byte(path: &Path, offset: u64, what: impl Into<String>) -> Self {
        Error::Format { what: what.into(), path: path.to_path_buf(), at: Location::Byte(offset) }
    }

    /// A format error about the file as a whole.
    pub fn in_file(path: &Path, what: impl Into<String>) -> Self {
        Error::Format { what: what.into(), path: path.to_path_buf(), at: Location::File }
    }

    /// The same error, naming `path` as its file (a file written under another name first).
    pub fn in_place_of(mut self, path: &Path) -> Self {
        match &mut self {
            Error::Io { path: p, .. } | Error::Format { path: p, .. } => *p = path.to_path_buf(),
        }
        self
    }

    /// An I/O error while doing `what` on `path`.
    pub fn io(path: &Path, what: impl Into<String>, source: std::io::Error) -> Self {
        Error::Io { what: what.into(), path: path.to_path_buf(), os_error: source }
    }

    fn place(path: &Path, at: Location) -> String {
        match at {
            Location::Line(l) => format!("{}:{l}", path.display()),
            Location::Byte(b) => format!("{}: byte {b}", path.display()),
            Location::File => path.display().to_string(),
        }
    }
}

/// Result of an input operation.
pub type Result<T, E = Error> = std::result::Result<T, E>;

/// A name of a topology (an atom's, its residue's, its chain's): held in place up to 24 bytes, as
/// every name the formats write is, so that a million atoms are not three million allocations.
pub type Name = compact_str::CompactString;

/// One atom of a [`Topology`].
#[derive(Debug, Clone, Default, PartialEq)]
pub struct Atom {
    /// Atom name as the file gives it, trimmed (`CA`, `OW`, …).
    pub name: Name,
    /// Chemical element, given or guessed; [`Element::UNKNOWN`] where neither is possible.
    pub element: Element,
    /// Residue name (`ALA`, `SOL`, …), empty where the file has none.
    pub residue_name: Name,
    /// Residue number as written (GRO and PDB wrap them; they are kept as written).
    pub residue_number: i64,
    /// Chain identifier, empty where the file has none.
    pub chain: Name,
    /// Residue insertion code (PDB `iCode`, column 27: residue 82A after 82), a byte, `None` where
    /// blank or the format has none. Two residues of one number and name are two where it
    /// differs. (A byte, not a `char`: an atom stays 88 bytes.)
    pub insertion_code: Option<std::num::NonZeroU8>,
    /// Temperature factor (PDB `tempFactor`, columns 61–66 of the first model), Å²; 0 where the
    /// file gives none, as VMD's `beta`.
    pub beta: f32,
}

/// Names of the massless sites that water models and force fields add to carry a charge: TIP4P's
/// M site (`MW` in GROMACS, `EPW` in AMBER), the lone pairs of TIP5P and of halogens (`LP1`,
/// `LP2`, `EP1`, `EP2`). They have no van der Waals sphere.
const VIRTUAL_SITE_NAMES: &[&str] = &["MW", "EPW", "EP", "EP1", "EP2", "LP", "LP1", "LP2"];

impl Atom {
    /// Whether the atom is a virtual site: no element, and a name of those sites (TIP4P's `MW`, a
    /// lone pair's `LP1`). An atom the file gives an element is never one.
    pub fn is_virtual_site(&self) -> bool {
        self.element == Element::UNKNOWN && VIRTUAL_SITE_NAMES.contains(&self.name.as_str())
    }

    /// Van der Waals radius, Å: its element's ([`Element::vdw_radius`]), and 0 for a virtual site,
    /// which has none (so that TIP4P's M site, 0.15 Å from the oxygen, does not cover it with the
    /// 2 Å sphere of an unknown element).
    pub fn vdw_radius(&self) -> f32 {
        if self.is_virtual_site() { 0.0 } else { self.element.vdw_radius() }
    }
}

/// The static description of a system: its atoms and bonds.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct Topology {
    /// Atoms, in file order (LAMMPS dumps: in `id` order).
    pub atoms: Vec<Atom>,
    /// Bonds as pairs of 0-based atom indices, where the file gives them (PDB `CONECT`).
    pub bonds: Vec<[u32; 2]>,
}

impl Topology {
    /// A topology of `n` atoms that nothing is known about (a bare trajectory).
    pub fn unknown(n: usize) -> Self {
        Topology { atoms: vec![Atom::default(); n], bonds: Vec::new() }
    }

    /// [`Topology::unknown`] for the atom count of the trajectory `path`: an error naming it where
    /// the atoms would take more memory than the machine has free, rather than an abort. A count is
    /// checked against the bytes of the frames that carry it, but an atom known only by a name
    /// takes ≈ 90 bytes where a compressed frame may give it one, and a file of no frame yet (a DCD
    /// header) backs its count with none.
    pub fn unknown_of(n: usize, path: &Path) -> Result<Self> {
        let bytes = n as u128 * std::mem::size_of::<Atom>() as u128;
        let refused = || {
            Error::in_file(
                path,
                format!(
                    "{n} atoms (the count the file gives) would take {:.1} GiB of memory to hold, more than this \
                     machine has free: give a topology (GRO, PDB) with the atoms, or check the file",
                    bytes as f64 / (1u64 << 30) as f64
                ),
            )
        };
        // against the memory free to take (MemAvailable, which counts the cache it may drop): a
        // count between that and the machine's whole memory would be killed, not refused
        if available_memory().or_else(machine_memory).is_some_and(|free| bytes > free) {
            return Err(refused());
        }
        let mut atoms = Vec::new();
        atoms.try_reserve_exact(n).map_err(|_| refused())?;
        atoms.resize(n, Atom::default());
        Ok(Topology { atoms, bonds: Vec::new() })
    }

    /// Number of atoms.
    pub fn len(&self) -> usize {
        self.atoms.len()
    }

    /// Whether there are no atoms.
    pub fn is_empty(&self) -> bool {
        self.atoms.is_empty()
    }
}

/// One frame of a trajectory.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct Frame {
    /// Atom positions in Å.
    pub positions: Vec<[f32; 3]>,
    /// Periodic cell, where the file gives one.
    pub cell: Option<Cell>,
    /// The corner the cell's vectors start from, Å: the origin, except where the file places the
    /// cell elsewhere (a LAMMPS dump's `xlo ylo zlo`).
    pub cell_origin: [f32; 3],
    /// Simulation time in ps, where known.
    pub time: Option<f64>,
    /// Integration step, where known.
    pub step: Option<i64>,
}

impl Frame {
    /// Axis-aligned bounding box (min, max) of the positions; `None` for an empty frame.
    pub fn bounding_box(&self) -> Option<([f32; 3], [f32; 3])> {
        let first = *self.positions.first()?;
        let mut lo = first;
        let mut hi = first;
        for p in &self.positions {
            for k in 0..3 {
                lo[k] = lo[k].min(p[k]);
                hi[k] = hi[k].max(p[k]);
            }
        }
        Some((lo, hi))
    }
}

/// A time in ps as text: the shortest that reads back as the same f32 where it is one (a time a
/// trajectory file stores in f32, as XTC and TRR do, prints `100.00001`, not `100.00000762939453`),
/// else the shortest for the f64.
pub fn time_text(t: f64) -> String {
    let narrow = t as f32;
    if f64::from(narrow) == t { narrow.to_string() } else { t.to_string() }
}

/// A frame's time (ps) as the 32-bit float an XTC or single-precision TRR header holds (0 where
/// the frame has none): an error where it is past that float's range, which would write an
/// infinity that no reader takes back (an XYZ's `Time=1e308`).
pub(crate) fn f32_time(path: &Path, format: Format, time: Option<f64>) -> Result<f32> {
    let t = time.unwrap_or(0.0);
    text::finite_f32(t).ok_or_else(|| {
        Error::in_file(
            path,
            format!("the time {t:e} ps does not fit {} {format} frame's 32-bit float", format.article()),
        )
    })
}

/// For a writer of a format whose frames all hold one atom count (as atomcast reads XTC, TRR and
/// DCD): `atoms` of the frame to write against the first frame's, which `first` keeps; an error
/// naming the file where they differ.
pub(crate) fn one_atom_count(path: &Path, format: Format, first: &mut Option<usize>, atoms: usize) -> Result<()> {
    match *first.get_or_insert(atoms) {
        n if n == atoms => Ok(()),
        n => Err(Error::in_file(
            path,
            format!(
                "a frame of {atoms} atoms given to {} {format} file of {n}: its frames hold one atom count (GRO and XYZ give each frame its own)",
                format.article()
            ),
        )),
    }
}

/// The file formats atomcast reads.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum Format {
    /// XYZ and extended XYZ.
    Xyz,
    /// Protein Data Bank.
    Pdb,
    /// GROMACS GRO.
    Gro,
    /// LAMMPS text dump.
    LammpsDump,
    /// GROMACS compressed XTC.
    Xtc,
    /// GROMACS TRR.
    Trr,
    /// CHARMM/NAMD DCD.
    Dcd,
}

impl Format {
    /// "a" or "an", as the format's name is said: an XTC, a DCD.
    pub fn article(self) -> &'static str {
        match self {
            Format::Xyz | Format::Xtc => "an",
            Format::Pdb | Format::Gro | Format::LammpsDump | Format::Trr | Format::Dcd => "a",
        }
    }
}

impl fmt::Display for Format {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(match self {
            Format::Xyz => "XYZ",
            Format::Pdb => "PDB",
            Format::Gro => "GRO",
            Format::LammpsDump => "LAMMPS dump",
            Format::Xtc => "XTC",
            Format::Trr => "TRR",
            Format::Dcd => "DCD",
        })
    }
}

impl Format {
    /// The format an extension names, if any.
    pub fn from_extension(path: &Path) -> Option<Format> {
        let ext = path.extension()?.to_str()?.to_ascii_lowercase();
        Some(match ext.as_str() {
            "xyz" | "extxyz" => Format::Xyz,
            "pdb" | "ent" => Format::Pdb,
            "gro" => Format::Gro,
            "lammpstrj" | "dump" | "lammpsdump" => Format::LammpsDump,
            "xtc" => Format::Xtc,
            "trr" => Format::Trr,
            "dcd" => Format::Dcd,
            _ => return None,
        })
    }

    /// The format the first bytes of a file look like, if any.
    pub fn sniff(head: &[u8]) -> Option<Format> {
        if head.len() >= 8 {
            let be = i32::from_be_bytes([head[0], head[1], head[2], head[3]]);
            if be == 1995 || be == 2023 {
                return Some(Format::Xtc);
            }
            if be == 1993 {
                return Some(Format::Trr);
            }
            let le = i32::from_le_bytes([head[0], head[1], head[2], head[3]]);
            if (le == 84 || be == 84) && head.get(4..8) == Some(b"CORD") {
                return Some(Format::Dcd);
            }
            // 64-bit record markers (rare DCD variant)
            if head.len() >= 12 && head.get(8..12) == Some(b"CORD") {
                return Some(Format::Dcd);
            }
        }
        let text = std::str::from_utf8(head).ok().or_else(|| {
            // The head may end inside a multi-byte character.
            let cut = head.len().saturating_sub(3);
            std::str::from_utf8(head.get(..cut)?).ok()
        })?;
        if text.starts_with("ITEM:") {
            return Some(Format::LammpsDump);
        }
        // an atom count on the first line (XYZ) or the second (GRO, after its title) is the shape
        // of those files, which no PDB has: before the records, so that an XYZ comment or a GRO
        // title that starts `REMARK` or `TITLE` is not taken for one
        let mut lines = text.lines();
        let first = lines.next()?;
        let second = lines.next();
        if first.trim().parse::<u64>().is_ok() {
            return Some(Format::Xyz);
        }
        if second.is_some_and(|l| l.trim().parse::<u64>().is_ok()) {
            return Some(Format::Gro);
        }
        const PDB_RECORDS: [&str; 10] =
            ["HEADER", "ATOM  ", "HETATM", "CRYST1", "MODEL ", "REMARK", "TITLE ", "COMPND", "EXPDTA", "AUTHOR"];
        if text.lines().take(5).any(|l| PDB_RECORDS.iter().any(|r| l.starts_with(r))) {
            return Some(Format::Pdb);
        }
        None
    }

    /// Whether files of this format carry atom names or elements (a topology) of their own.
    pub fn has_topology(self) -> bool {
        matches!(self, Format::Xyz | Format::Pdb | Format::Gro | Format::LammpsDump)
    }
}

/// A trajectory on disk, indexed and served frame by frame.
///
/// Implementations must be cheap to query and safe to share between threads: `read_frame` takes
/// `&self` and uses positioned reads, so any number of frames can be decoded at once.
pub trait TrajectoryReader: Send + Sync {
    /// The file being read.
    fn path(&self) -> &Path;
    /// The format of the file.
    fn format(&self) -> Format;
    /// Number of atoms in every frame.
    fn atom_count(&self) -> usize;
    /// Number of complete frames found by the index scan.
    fn frame_count(&self) -> usize;
    /// Decode frame `index` into `frame`, reusing its allocations.
    fn read_frame(&self, index: usize, frame: &mut Frame) -> Result<()>;
    /// Decode at least the first `atoms` atoms of frame `index` into `frame` (every atom where
    /// `atoms` reaches the count): its positions may then hold only those, the cell and times as
    /// [`TrajectoryReader::read_frame`] gives them. A selection of atoms that all come before
    /// `atoms` need not pay for the rest of each frame: XTC stores the atoms one after the other
    /// in one compressed stream, so its reader stops decoding there; GRO, PDB and XYZ parse only
    /// the first atom lines; DCD and TRR read only the start of each coordinate record.
    fn read_frame_atoms(&self, index: usize, atoms: usize, frame: &mut Frame) -> Result<()> {
        let _ = atoms;
        self.read_frame(index, frame)
    }
    /// Problems found that did not stop the reader (a damaged tail, a skipped record, …).
    fn warnings(&self) -> &[String];
    /// What a reader says of how it reads a file that is no problem of the file (a LAMMPS dump in
    /// reduced units, whose numbers are shown as given): shown with the warnings, but no reason
    /// for a check of the file to fail. The default: none.
    fn notes(&self) -> &[String] {
        &[]
    }
    /// Where the frames end at bytes that cannot be a frame (not a frame cut short, which a writer
    /// may still be finishing): what the reader warned of it. A followed file goes no further
    /// there. The text formats tell it from a cut end by where their scan met the problem: with
    /// more of the file after it, or at its end ([`text::stopped_at`]). The default: none known.
    fn damaged_tail(&self) -> Option<&str> {
        None
    }
    /// Look for frames appended since the index was built (a simulation still writing): XTC and
    /// TRR scan on from the end of the last frame indexed, DCD reads its header again, the text
    /// formats index the file again from the start of its last frame ([`text::refresh`]). Returns
    /// the new frame count. A file cut
    /// shorter than its index, changed before its end (a job restarted, writing it again from its
    /// start) or replaced at its path by another is indexed again from its start, and
    /// [`TrajectoryReader::restarts`] counts it. The default: no refresh, the count as it was.
    fn refresh(&mut self) -> Result<usize> {
        Ok(self.frame_count())
    }
    /// How many times [`TrajectoryReader::refresh`] found the file written again from its start or
    /// replaced, and indexed it again: the frames read before then are another file's.
    fn restarts(&self) -> u64 {
        0
    }
    /// For a file followed as a simulation writes it: leave out a last frame its writer may not be
    /// done with (a text file's last line not ended yet, or a model its end closes), as
    /// [`TrajectoryReader::refresh`] leaves one out, until a refresh finds it whole. Returns
    /// whether one was left out. The default: none (a binary reader indexes whole frames only).
    fn hold_unfinished_last_frame(&mut self) -> bool {
        false
    }
}

/// Iterate over every frame of a reader in order.
pub fn frames(reader: &dyn TrajectoryReader) -> impl Iterator<Item = Result<Frame>> + '_ {
    (0..reader.frame_count()).map(move |i| {
        let mut frame = Frame::default();
        reader.read_frame(i, &mut frame).map(|()| frame)
    })
}

/// An opened system: a topology and the trajectory that moves it.
pub struct System {
    /// Atoms and bonds.
    pub topology: Topology,
    /// The frames.
    pub trajectory: Box<dyn TrajectoryReader>,
    /// The file the topology came from (the trajectory's own file where it carries one).
    pub topology_path: Option<PathBuf>,
    /// Warnings from opening (both files).
    pub warnings: Vec<String>,
}

/// Decide the format of `path`: by extension, then by content where the extension is missing or lies.
pub fn detect_format(path: &Path) -> Result<Format> {
    use std::io::Read;
    let mut head = Vec::with_capacity(1024);
    // a pipe, a socket or a device: opening a pipe waits for a writer, and the readers read at
    // offsets, which none of them has
    if std::fs::metadata(path).is_ok_and(|m| !m.is_file() && !m.is_dir()) {
        return Err(Error::in_file(path, "not a file (a pipe, a socket or a device): atomcast reads files"));
    }
    let file = std::fs::File::open(path).map_err(|e| Error::io(path, "cannot open", e))?;
    file.take(1024).read_to_end(&mut head).map_err(|e| Error::io(path, "cannot read", e))?;
    if head.is_empty() {
        return Err(Error::in_file(path, "the file is empty"));
    }
    let sniffed = Format::sniff(head.strip_prefix(text::UTF8_BOM).unwrap_or(&head));
    match (Format::from_extension(path), sniffed) {
        // Binary formats have magic numbers: trust the content over the name.
        (_, Some(s @ (Format::Xtc | Format::Trr | Format::Dcd))) => Ok(s),
        (Some(e @ (Format::Xtc | Format::Trr | Format::Dcd)), _) => Ok(e),
        // PDB records and LAMMPS `ITEM:` headers are unmistakable: trust them over a lying name.
        (_, Some(s @ (Format::Pdb | Format::LammpsDump))) => Ok(s),
        (Some(e), _) => Ok(e),
        (None, Some(s)) => Ok(s),
        (None, None) => Err(Error::in_file(path, "cannot tell the file format from its name or content")),
    }
}

/// Open a trajectory file of any supported format.
pub fn open_trajectory(path: &Path) -> Result<Box<dyn TrajectoryReader>> {
    Ok(match detect_format(path)? {
        Format::Xyz => Box::new(xyz::XyzReader::open(path)?),
        Format::Pdb => Box::new(pdb::PdbReader::open(path)?),
        Format::Gro => Box::new(gro::GroReader::open(path)?),
        Format::LammpsDump => Box::new(lammps::LammpsDumpReader::open(path)?),
        Format::Xtc => Box::new(xtc::XtcReader::open(path)?),
        Format::Trr => Box::new(trr::TrrReader::open(path)?),
        Format::Dcd => Box::new(dcd::DcdReader::open(path)?),
    })
}

/// Read the topology a file carries (text formats: names and elements of the first frame).
pub fn read_topology(path: &Path) -> Result<Topology> {
    match detect_format(path)? {
        Format::Xyz => xyz::read_topology(path),
        Format::Pdb => pdb::read_topology(path),
        Format::Gro => gro::read_topology(path),
        Format::LammpsDump => lammps::read_topology(path),
        f @ (Format::Xtc | Format::Trr | Format::Dcd) => Err(Error::in_file(
            path,
            format!("{} {f} file carries no topology; give a GRO or PDB file with it", f.article()),
        )),
    }
}

/// Open what a user names on the command line: one file, or a topology and a trajectory.
///
/// With `topology` given, atom names and elements come from it and the frames from `trajectory`; their
/// atom counts must agree. A bare binary trajectory opens with atoms of unknown element.
pub fn open_system(topology: Option<&Path>, trajectory: &Path) -> Result<System> {
    // both missing: both named (the trajectory's error alone would hide the other)
    if let Some(top) = topology
        && std::fs::symlink_metadata(top).is_err()
        && std::fs::symlink_metadata(trajectory).is_err()
    {
        return Err(Error::in_file(top, format!("neither this file nor {} exists", trajectory.display())));
    }
    // a bare trajectory named before the structure it goes with: say so, not only that it carries
    // no topology
    if let Some(top) = topology
        && let Ok(f @ (Format::Xtc | Format::Trr | Format::Dcd)) = detect_format(top)
        && detect_format(trajectory).is_ok_and(|t| t.has_topology())
    {
        let (structure, bare) = (trajectory.display(), top.display());
        return Err(Error::in_file(
            top,
            format!(
                "{} {f} file carries no topology and {structure} does: give the topology first, as in \
                 `{structure} {bare}` (or `--top {structure} {bare}`)",
                f.article()
            ),
        ));
    }
    let reader = open_trajectory(trajectory)?;
    let mut warnings: Vec<String> = reader.notes().iter().chain(reader.warnings()).cloned().collect();
    let (topology, topology_path) = match topology {
        Some(top) => {
            let t = read_topology(top)?;
            if t.len() != reader.atom_count() {
                return Err(Error::in_file(
                    trajectory,
                    format!(
                        "atom counts differ: {} has {} atoms, {} has {}",
                        top.display(),
                        t.len(),
                        trajectory.display(),
                        reader.atom_count()
                    ),
                ));
            }
            (t, Some(top.to_path_buf()))
        }
        None if reader.format().has_topology() => (read_topology(trajectory)?, Some(trajectory.to_path_buf())),
        // a DCD of its header alone: nothing but the header backs its count, which would be taken
        // as that many unknown atoms (20 million asked 1.7 GB of a 356-byte file)
        None if reader.frame_count() == 0 => {
            // what the reader warned of (a header counting frames the file lacks) is said first
            for w in &warnings {
                log::warn!("{w}");
            }
            return Err(Error::in_file(
                trajectory,
                format!(
                    "no complete frame yet, and no topology: nothing but the header backs its {} atoms (give a \
                     topology, GRO or PDB, with the atoms)",
                    reader.atom_count()
                ),
            ));
        }
        None => {
            warnings.push(format!(
                "{} has no topology: atoms are of unknown element (give a GRO or PDB file too)",
                trajectory.display()
            ));
            (Topology::unknown_of(reader.atom_count(), trajectory)?, None)
        }
    };
    Ok(System { topology, trajectory: reader, topology_path, warnings })
}

/// Split command-line FILES into (topology, trajectory): one file is both; two are topology then
/// trajectory, as in `vmd conf.gro traj.xtc`. `--top` is the other way to name the topology.
pub fn split_files<'a>(files: &'a [PathBuf], top: Option<&'a Path>) -> Result<(Option<&'a Path>, &'a Path), String> {
    match (files, top) {
        ([traj], top) => Ok((top, traj.as_path())),
        ([t, traj], None) => Ok((Some(t.as_path()), traj.as_path())),
        ([_, _], Some(_)) => Err("give the topology either as the first file or with --top, not both".into()),
        ([], _) => Err("no input file given".into()),
        _ => Err("give at most two files: a topology and a trajectory".into()),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_virtual_site_is_a_site_name_without_an_element_and_has_no_sphere() {
        let atom = |name: &str, element: Element| Atom { name: name.into(), element, ..Atom::default() };
        for name in ["MW", "EPW", "LP1", "EP2"] {
            assert!(atom(name, Element::UNKNOWN).is_virtual_site(), "{name}");
            assert_eq!(atom(name, Element::UNKNOWN).vdw_radius(), 0.0, "{name}");
        }
        // an element the file gives wins; other unknown atoms keep the default sphere
        assert!(!atom("MW", Element::O).is_virtual_site());
        assert_eq!(atom("MW", Element::O).vdw_radius(), Element::O.vdw_radius());
        assert!(!atom("BB", Element::UNKNOWN).is_virtual_site());
        assert_eq!(atom("BB", Element::UNKNOWN).vdw_radius(), Element::DEFAULT_VDW_RADIUS);
        // the names guessed from, as a GRO of TIP4P water names them
        assert_eq!(Element::guess_from_name("MW", "SOL", false), Element::UNKNOWN);
    }

    /// Right angles give exact zeros off the diagonal (as `CRYST1 … 90.00 90.00 90.00` means), and
    /// any cell's vectors have the lengths and angles it was made from (the rhombic dodecahedron
    /// GROMACS writes, a hexagonal cell).
    #[test]
    fn a_cell_from_lengths_and_angles_has_them() {
        let cubic = cell_from_lengths_angles(80.017, 80.017, 80.017, 90.0, 90.0, 90.0).unwrap();
        assert_eq!(cubic, [[80.017, 0.0, 0.0], [0.0, 80.017, 0.0], [0.0, 0.0, 80.017]]);
        for (lengths, angles) in [([80.0, 80.0, 80.0], [60.0, 60.0, 90.0]), ([45.2, 45.2, 62.8], [90.0, 90.0, 120.0])] {
            let cell =
                cell_from_lengths_angles(lengths[0], lengths[1], lengths[2], angles[0], angles[1], angles[2]).unwrap();
            assert_eq!((cell[0][1], cell[0][2], cell[1][2]), (0.0, 0.0, 0.0), "a along x, b in the xy plane");
            let (l, cosines) = binary::lengths_cosines(&cell);
            for k in 0..3 {
                assert!((l[k] - lengths[k]).abs() < 1e-4, "{l:?} against {lengths:?}");
                assert!((cosines[k] - angles[k].to_radians().cos()).abs() < 1e-6, "{cosines:?} against {angles:?}");
            }
        }
    }

    #[test]
    fn a_time_stored_in_f32_prints_as_the_f32_it_was() {
        // XTC's 100 ps step after many steps, and DCD's 1 ps in f32, widened to f64
        assert_eq!(time_text(f64::from(100.00001f32)), "100.00001");
        assert_eq!(time_text(f64::from(0.99999994f32)), "0.99999994");
        assert_eq!(time_text(2.5), "2.5");
        // an f64 time that no f32 holds keeps its digits
        assert_eq!(time_text(0.1), "0.1");
        assert_eq!(time_text(1.0 / 3.0), "0.3333333333333333");
    }

    #[test]
    fn frame_counts_are_in_words_that_agree_with_them() {
        assert_eq!(frame_count_words(1), "1 frame");
        assert_eq!(frame_count_words(0), "0 frames");
        assert_eq!(frame_count_words(98), "98 frames");
    }

    /// What no three vectors make is no cell, where the height of c was clamped to 0 or taken of a
    /// wrong sum before: CRYST1 `62.8 62.8 83.5 10 10 170` gave c = 943.5 Å.
    #[test]
    fn angles_no_cell_has_give_none() {
        for (angles, why) in [
            ([90.0, 90.0, 0.0], "γ of 0°"),
            ([90.0, 90.0, 180.0], "γ of 180°"),
            ([0.0, 0.0, 0.0], "all 0°"),
            ([10.0, 10.0, 170.0], "γ past α + β"),
            ([120.0, 120.0, 120.0], "a sum of 360°"),
            ([1e300, 90.0, 90.0], "an angle of 10³⁰⁰°"),
            ([f64::NAN, 90.0, 90.0], "NaN"),
        ] {
            let [al, be, ga] = angles;
            assert_eq!(cell_from_lengths_angles(62.8, 62.8, 83.5, al, be, ga), None, "{why}");
        }
        assert_eq!(cell_from_lengths_angles(-1.0, 10.0, 10.0, 90.0, 90.0, 90.0), None, "a negative length");
        assert_eq!(cell_from_lengths_angles(1e39, 10.0, 10.0, 90.0, 90.0, 90.0), None, "past f32");
        // a valid skewed cell still has the length of c it was given
        let cell = cell_from_lengths_angles(62.8, 62.8, 83.5, 100.0, 80.0, 60.0).unwrap();
        assert!((binary::lengths_cosines(&cell).0[2] - 83.5).abs() < 1e-4);
    }
}
