//! LAMMPS text dumps (`dump atom` / `dump custom`): reader.
//!
//! A frame is `ITEM: TIMESTEP` (after `ITEM: UNITS` in the first frame and `ITEM: TIME`, where
//! `dump_modify units yes` and `time yes` write them), `ITEM: NUMBER OF ATOMS`, `ITEM: BOX BOUNDS`
//! (orthogonal; triclinic `xy xz yz` with bounds corrected for the tilt; or LAMMPS's general
//! triclinic `abc origin`, three edge vectors of any direction and the origin), then `ITEM: ATOMS` naming
//! the columns in any order: `id`, `type`, `element`, and positions as `x y z`, `xu yu zu`
//! (unwrapped), `xs ys zs` or `xsu ysu zsu` (scaled by the box). Atoms are reordered by `id`. Lengths
//! are Å and `ITEM: TIME` ps as atomcast shows them, converted from the unit style `ITEM: UNITS`
//! names (Å and fs under "real", Å and ps under "metal", nm and ns under "nano", …); where it names
//! none they are taken as Å and `ITEM: TIME` as given, and under "lj" (reduced units) or a style it
//! does not know both are as given, with a warning. Never panics on file data.

use std::fs::File;
use std::path::Path;

use super::text::{self, FrameEntry, Lines, Scanner};
use super::{Atom, Cell, Element, Error, Format, Frame, Result, Topology};

/// The shortest atom line worth counting (`1 1 0 0 0\n` is 10 bytes; be generous).
const MIN_ATOM_LINE: u64 = 6;

/// An indexed LAMMPS dump.
pub struct LammpsDumpReader {
    index: text::Index,
    /// What the reader says of the units ([`super::TrajectoryReader::notes`]).
    notes: Vec<String>,
    /// The atom ids of frame 0 in order, once read: every frame must hold the same atoms.
    first_ids: std::sync::OnceLock<std::sync::Arc<[i64]>>,
    /// The units of the first frame's `ITEM: UNITS`.
    units: Units,
}

/// What a LAMMPS unit style (`ITEM: UNITS`) makes of the file's numbers.
#[derive(Debug, Clone, PartialEq)]
struct Units {
    /// Picoseconds per unit of `ITEM: TIME` (fs under `real` and `electron`, ps under `metal`).
    ps_per_time: f64,
    /// Ångström per unit of length (nm under `nano`, m under `si`, the Bohr radius under `electron`).
    angstrom_per_length: f64,
    /// The style where it has no physical units (`lj`) or is not one atomcast knows: numbers as given.
    unknown: Option<String>,
}

impl Default for Units {
    /// No `ITEM: UNITS`: lengths taken as Å, times as given.
    fn default() -> Self {
        Units { ps_per_time: 1.0, angstrom_per_length: 1.0, unknown: None }
    }
}

impl Units {
    /// The units of style `style` (LAMMPS's `units` command).
    fn of(style: &[u8]) -> Units {
        let (ps_per_time, angstrom_per_length) = match text::trim(style) {
            b"real" => (1e-3, 1.0),
            b"metal" => (1.0, 1.0),
            b"electron" => (1e-3, 0.529_177_210_544),
            b"nano" => (1e3, 10.0),
            b"micro" => (1e6, 1e4),
            b"si" => (1e12, 1e10),
            b"cgs" => (1e12, 1e8),
            other => {
                return Units { unknown: Some(text::shown(other)), ..Units::default() };
            }
        };
        Units { ps_per_time, angstrom_per_length, unknown: None }
    }

    /// What a reader should be told of these units.
    fn warning(&self, path: &Path) -> Option<String> {
        let style = self.unknown.as_deref()?;
        let why = if style == "\"lj\"" { "reduced units (σ, τ)".to_string() } else { format!("unit style {style}") };
        Some(format!(
            "{why}: lengths are shown as Å and times as ps as the file gives them, not converted ({})",
            path.display()
        ))
    }
}

impl LammpsDumpReader {
    /// Open and index the file: one scan over the `ITEM:` headers, skipping atom lines.
    pub fn open(path: &Path) -> Result<Self> {
        Self::index(path, usize::MAX, text::Resume::default(), Units::default())
    }

    /// Index the file on from where `from` says, keeping its frames and the first frame's units
    /// ([`text::Reindex::resume`]).
    fn index_from(&self, path: &Path, from: text::Resume) -> Result<Self> {
        let resumed = Self::index(path, usize::MAX, from, self.units.clone())?;
        // the frames before the last are as they were: frame 0's ids need not be read again at
        // each refresh of a followed dump
        if let Some(ids) = self.first_ids.get() {
            let _ = resumed.first_ids.set(std::sync::Arc::clone(ids));
        }
        Ok(resumed)
    }

    /// The scan, from `from`, with the units found before (`units`).
    fn index(path: &Path, max_frames: usize, from: text::Resume, mut units: Units) -> Result<Self> {
        let (mut scan, file) = Scanner::open_at(path, &from)?;
        if scan.file_len() == 0 {
            return Err(Error::in_file(path, "the file is empty"));
        }
        let mut frames: Vec<FrameEntry> = from.frames;
        let mut warnings = Vec::new();
        let mut stopped = None;
        let mut atoms = from.atoms;
        'frames: while frames.len() < max_frames {
            let (offset, line) = (scan.offset(), scan.line());
            let Some(l) = scan.next_line(path)? else { break };
            if text::trim(l).is_empty() {
                continue;
            }
            // LAMMPS writes `ITEM: UNITS` (first frame) and `ITEM: TIME` before the timestep
            let mut timestep = l.starts_with(b"ITEM: TIMESTEP");
            if !timestep && !starts_frame(l) {
                let (shown, atomish) = (text::shown(l), looks_like_atom_line(l));
                // a whole line (a last one still being written may be the next frame's first)
                let whole = scan.line_ended();
                let what = match frames.pop() {
                    // an atom line where the next frame belongs: the frame before holds more
                    // atoms than it announced, and is no whole frame either
                    Some(last) if atomish => format!(
                        "frame {} (from line {}) announces {atoms} atoms, but an atom line follows them: {shown}",
                        frames.len(),
                        last.line
                    ),
                    // the frame before took the start of this frame's header for atom lines: it
                    // holds fewer than it announced
                    Some(last) if whole && ends_in_a_header(&file, &last) => format!(
                        "frame {} (from line {}) holds fewer atom lines than the {atoms} it announces: the next \
                         frame's header begins among them, and {shown} follows it",
                        frames.len(),
                        last.line
                    ),
                    last => {
                        frames.extend(last);
                        format!("expected `ITEM: TIMESTEP`, found {shown}")
                    }
                };
                text::index_damage(path, frames.len(), &mut stopped, line, what, scan.remaining() == 0)?;
                break;
            }
            if l.starts_with(b"ITEM: UNITS")
                && frames.is_empty()
                && let Some(style) = scan.next_line(path)?
            {
                units = Units::of(style);
            }
            // the count, and its line (which errors of the count name)
            let (mut count, mut count_line) = (None, line);
            loop {
                let here = scan.line();
                let Some(l) = scan.next_line(path)? else {
                    let what = format!("frame {} is cut short before its atoms", frames.len());
                    text::index_damage(path, frames.len(), &mut stopped, here, what, scan.remaining() == 0)?;
                    break 'frames;
                };
                if l.starts_with(b"ITEM: ATOMS") {
                    break;
                }
                // the next frame begins before this one's atoms: its `ITEM: ATOMS` line is lost
                if (timestep && starts_frame(l))
                    || (l.starts_with(b"ITEM: TIMESTEP") && std::mem::replace(&mut timestep, true))
                {
                    let what = format!("frame {} has no `ITEM: ATOMS` line before the next frame", frames.len());
                    text::index_damage(path, frames.len(), &mut stopped, here, what, scan.remaining() == 0)?;
                    break 'frames;
                }
                if l.starts_with(b"ITEM: NUMBER OF ATOMS") {
                    let here = scan.line();
                    count_line = here;
                    count = scan.next_line(path)?.and_then(text::parse_count);
                    if count.is_none() {
                        let what = "expected the number of atoms after `ITEM: NUMBER OF ATOMS`";
                        text::index_damage(path, frames.len(), &mut stopped, here, what, scan.remaining() == 0)?;
                        break 'frames;
                    }
                }
            }
            let Some(n) = count else {
                let what = "the frame has no `ITEM: NUMBER OF ATOMS`";
                text::index_damage(path, frames.len(), &mut stopped, line, what, scan.remaining() == 0)?;
                break;
            };
            if !frames.is_empty() && n != atoms {
                let what = text::other_count("frame", frames.len(), n, atoms);
                text::index_damage(path, frames.len(), &mut stopped, count_line, what, scan.remaining() == 0)?;
                break;
            }
            // (after the count check: a count the rest of the file cannot hold is a writer still
            // writing that frame only where it is the count the frames have)
            if let Some(what) = text::count_too_large(n, scan.remaining(), MIN_ATOM_LINE) {
                text::index_damage(path, frames.len(), &mut stopped, count_line, what, true)?;
                break;
            }
            let got = scan.skip_lines(path, n as u64)?;
            if got < n as u64 {
                let what = format!(
                    "frame {} is cut short: {n} atoms announced, the file ends after {got} atom lines",
                    frames.len()
                );
                text::index_damage(path, frames.len(), &mut stopped, line, what, scan.remaining() == 0)?;
                break;
            }
            atoms = n;
            frames.push(FrameEntry { offset, len: scan.offset() - offset, line });
        }
        let damaged = text::stopped_at(stopped, &mut warnings);
        if frames.is_empty() {
            return Err(Error::in_file(path, "no LAMMPS dump frame found"));
        }
        let notes = units.warning(path).into_iter().collect();
        Ok(LammpsDumpReader {
            index: text::Index::new(path, file, atoms, frames, warnings, damaged),
            notes,
            first_ids: std::sync::OnceLock::new(),
            units,
        })
    }
}

/// Whether `line` is an item that begins a frame: `ITEM: TIMESTEP`, or `ITEM: UNITS` and `ITEM: TIME`,
/// which LAMMPS writes before it (`dump_modify units yes`, `time yes`).
fn starts_frame(line: &[u8]) -> bool {
    line.starts_with(b"ITEM: TIMESTEP") || text::trim(line) == b"ITEM: TIME" || line.starts_with(b"ITEM: UNITS")
}

/// Whether the atom lines of `frame` in `file` end with `ITEM:` lines (the start of the next
/// frame's header, taken for its last atom lines): looked for in its last 2 kB, after its own
/// `ITEM: ATOMS` line where that lies within them.
fn ends_in_a_header(file: &File, frame: &FrameEntry) -> bool {
    use std::os::unix::fs::FileExt;
    let mut tail = [0u8; 2048];
    let n = frame.len.min(tail.len() as u64);
    let Some(tail) = tail.get_mut(..n as usize) else { return false };
    if file.read_exact_at(tail, frame.offset + frame.len - n).is_err() {
        return false;
    }
    let atoms_from = memchr::memmem::rfind(tail, b"ITEM: ATOMS").map_or(0, |i| i + 1);
    memchr::memmem::find(tail.get(atoms_from..).unwrap_or_default(), b"\nITEM:").is_some()
}

/// Whether `line` reads as an atom line (numbers: three of its first five fields), not as a piece
/// of an `ITEM:` line being written.
fn looks_like_atom_line(line: &[u8]) -> bool {
    text::tokens(line).take(5).filter(|t| text::parse_f64(t).is_some()).count() >= 3
}

/// The simulation box: origin and the three edge vectors (rows). A restricted triclinic box (the
/// only kind before LAMMPS of 2024, and still its default) has a along x and b in the xy plane:
/// `(a, 0, 0)`, `(xy, b, 0)`, `(xz, yz, c)`; a general one (`BOX BOUNDS abc origin`) any three.
#[derive(Debug, Clone, Copy)]
struct SimBox {
    origin: [f64; 3],
    vectors: [[f64; 3]; 3],
}

impl SimBox {
    /// The box with every length times `k`.
    fn scaled(self, k: f64) -> SimBox {
        SimBox { origin: self.origin.map(|o| o * k), vectors: self.vectors.map(|v| v.map(|x| x * k)) }
    }

    fn cell(&self) -> Cell {
        self.vectors.map(|v| v.map(|x| x as f32))
    }

    /// The point at fractional coordinates `s` (LAMMPS's `xs ys zs`, which are fractions of the
    /// edge vectors in either kind of box).
    fn unscale(&self, s: [f64; 3]) -> [f64; 3] {
        let [a, b, c] = self.vectors;
        std::array::from_fn(|k| self.origin[k] + s[0] * a[k] + s[1] * b[k] + s[2] * c[k])
    }
}

/// The header of one frame and where its atom lines are.
struct Header<'a> {
    step: Option<i64>,
    time: Option<f64>,
    sim_box: Option<SimBox>,
    columns: Vec<&'a [u8]>,
    region: &'a [u8],
    region_line: u64,
}

/// How the lines after `ITEM: BOX BOUNDS` give the box.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum BoxForm {
    /// `xlo xhi` on each line.
    Orthogonal,
    /// `xlo_bound xhi_bound xy`, `ylo_bound yhi_bound xz`, `zlo zhi yz` (header `xy xz yz`).
    Restricted,
    /// `ax ay az xlo`, `bx by bz ylo`, `cx cy cz zlo` (header `abc origin`: LAMMPS's general
    /// triclinic box, `dump_modify triclinic/general yes`).
    General,
}

impl BoxForm {
    /// The form the header line `ITEM: BOX BOUNDS …` names.
    fn of(header: &[u8]) -> BoxForm {
        let words: Vec<&[u8]> = text::tokens(header).collect();
        if words.contains(&&b"abc"[..]) {
            BoxForm::General
        } else if words.contains(&&b"xy"[..]) {
            BoxForm::Restricted
        } else {
            BoxForm::Orthogonal
        }
    }
}

fn parse_box(path: &Path, lines: &mut Lines<'_>, head_line: u64, form: BoxForm) -> Result<SimBox> {
    let mut v = [[0.0f64; 4]; 3];
    let want = match form {
        BoxForm::Orthogonal => 2,
        BoxForm::Restricted => 3,
        BoxForm::General => 4,
    };
    for (row, axis) in v.iter_mut().zip(["x", "y", "z"]) {
        let (n, l) = lines.next().ok_or_else(|| Error::at_line(path, head_line, "the box bounds are cut short"))?;
        let mut t = text::tokens(l);
        for slot in row.iter_mut().take(want) {
            let tok = t.next().unwrap_or(&[]);
            *slot = text::parse_f64(tok).ok_or_else(|| {
                let what = if form == BoxForm::General { "a box vector or origin" } else { "a box bound" };
                Error::at_line(path, n, format!("{what} is {}: {}", text::not_a_number(tok), text::shown(tok)))
            })?;
        }
        if form != BoxForm::General && row[0] > row[1] {
            return Err(Error::at_line(
                path,
                n,
                format!("the box's lower {axis} bound {} lies above its upper bound {}", row[0], row[1]),
            ));
        }
    }
    let b = if form == BoxForm::General {
        let [[ax, ay, az, xlo], [bx, by, bz, ylo], [cx, cy, cz, zlo]] = v;
        // LAMMPS keeps a general box as a restricted one turned (a along x, b in the xy plane, c
        // with a +z coordinate: right-handed), and no turn changes handedness: a left-handed
        // A, B, C is none it writes (and formats of lengths and angles could not keep it)
        let volume = ax * (by * cz - bz * cy) - ay * (bx * cz - bz * cx) + az * (bx * cy - by * cx);
        if volume < 0.0 {
            return Err(Error::at_line(
                path,
                head_line,
                "the general triclinic box's edge vectors below are left-handed (LAMMPS writes A, B, C right-handed)",
            ));
        }
        SimBox { origin: [xlo, ylo, zlo], vectors: [[ax, ay, az], [bx, by, bz], [cx, cy, cz]] }
    } else {
        let [[xlo_b, xhi_b, xy, _], [ylo_b, yhi_b, xz, _], [zlo, zhi, yz, _]] = v;
        let xlo = xlo_b - 0f64.min(xy).min(xz).min(xy + xz);
        let xhi = xhi_b - 0f64.max(xy).max(xz).max(xy + xz);
        let ylo = ylo_b - 0f64.min(yz);
        let yhi = yhi_b - 0f64.max(yz);
        // the bounds hold the tilted box: tilts wider than the bounds leave an edge of negative
        // length (LAMMPS never writes such a box)
        if xhi < xlo || yhi < ylo {
            return Err(Error::at_line(
                path,
                head_line,
                format!(
                    "the tilts (xy {xy}, xz {xz}, yz {yz}) are wider than the box bounds below: they leave the box's \
                     {} edge {} Å long",
                    if xhi < xlo { "x" } else { "y" },
                    if xhi < xlo { xhi - xlo } else { yhi - ylo }
                ),
            ));
        }
        SimBox { origin: [xlo, ylo, zlo], vectors: [[xhi - xlo, 0.0, 0.0], [xy, yhi - ylo, 0.0], [xz, yz, zhi - zlo]] }
    };
    // what the frame keeps, in f32
    if b.origin.iter().chain(b.vectors.as_flattened()).any(|&v| text::finite_f32(v).is_none()) {
        let what = if form == BoxForm::General { "edge vectors and origin" } else { "bounds" };
        return Err(Error::at_line(path, head_line, format!("the box {what} below do not fit 32-bit floats")));
    }
    Ok(b)
}

fn value_line<'a>(lines: &mut Lines<'a>, n: u64) -> (u64, &'a [u8]) {
    lines.next().unwrap_or((n + 1, &[]))
}

fn parse_header<'a>(path: &Path, buf: &'a [u8], first_line: u64, atoms: usize) -> Result<Header<'a>> {
    let mut lines = Lines::new(buf, first_line);
    let mut h = Header { step: None, time: None, sim_box: None, columns: Vec::new(), region: &[], region_line: 0 };
    while let Some((n, l)) = lines.next() {
        if l.starts_with(b"ITEM: TIMESTEP") {
            let (m, v) = value_line(&mut lines, n);
            h.step = Some(text::parse_int(v).ok_or_else(|| Error::at_line(path, m, "the timestep is not a number"))?);
        } else if l.starts_with(b"ITEM: TIME") {
            let (m, v) = value_line(&mut lines, n);
            h.time = Some(text::parse_f64(v).ok_or_else(|| Error::at_line(path, m, "the time is not a number"))?);
        } else if l.starts_with(b"ITEM: NUMBER OF ATOMS") {
            let (m, v) = value_line(&mut lines, n);
            if text::parse_count(v) != Some(atoms) {
                return Err(Error::at_line(path, m, format!("expected {atoms} atoms, found {}", text::shown(v))));
            }
        } else if l.starts_with(b"ITEM: BOX BOUNDS") {
            let form = BoxForm::of(l.get(b"ITEM: BOX BOUNDS".len()..).unwrap_or_default());
            h.sim_box = Some(parse_box(path, &mut lines, n, form)?);
        } else if let Some(cols) = l.strip_prefix(b"ITEM: ATOMS") {
            h.columns = text::tokens(cols).collect();
            h.region_line = n + 1;
            h.region = lines.remainder();
            return Ok(h);
        }
    }
    Err(Error::at_line(path, first_line, "the frame has no `ITEM: ATOMS` line"))
}

/// Where the wanted columns are.
struct Columns {
    id: Option<usize>,
    element: Option<usize>,
    kind: Option<usize>,
    pos: [usize; 3],
    scaled: bool,
    /// The columns `ITEM: ATOMS` names: a line must have at least this many fields (LAMMPS writes
    /// every one; a line with fewer is cut or damaged, whichever of them it still holds).
    needed: usize,
}

fn find_columns(path: &Path, line: u64, cols: &[&[u8]]) -> Result<Columns> {
    let find = |name: &[u8]| cols.iter().position(|c| *c == name);
    let sets: [([&[u8]; 3], bool); 4] = [
        ([b"x", b"y", b"z"], false),
        ([b"xu", b"yu", b"zu"], false),
        ([b"xs", b"ys", b"zs"], true),
        ([b"xsu", b"ysu", b"zsu"], true),
    ];
    for (names, scaled) in sets {
        if let (Some(x), Some(y), Some(z)) = (find(names[0]), find(names[1]), find(names[2])) {
            let (id, element, kind) = (find(b"id"), find(b"element"), find(b"type"));
            let used = [Some(x), Some(y), Some(z), id, element, kind].into_iter().flatten().max().unwrap_or(0) + 1;
            let needed = used.max(cols.len());
            return Ok(Columns { id, element, kind, pos: [x, y, z], scaled, needed });
        }
    }
    Err(Error::at_line(
        path,
        line.saturating_sub(1),
        "`ITEM: ATOMS` names no position columns (x y z, xu yu zu, xs ys zs or xsu ysu zsu)",
    ))
}

/// The fields at columns `want` of one atom line (`usize::MAX` for a column not wanted: empty), with
/// no allocation; an error when the line has fewer than `needed` fields.
fn pick<const N: usize>(line: &[u8], want: [usize; N], needed: usize) -> std::result::Result<[&[u8]; N], String> {
    let mut out: [&[u8]; N] = [&[]; N];
    let mut seen = 0usize;
    for (i, tok) in text::tokens(line).enumerate().take(needed) {
        for (slot, &w) in out.iter_mut().zip(&want) {
            if w == i {
                *slot = tok;
            }
        }
        seen = i + 1;
    }
    if seen < needed {
        return Err(format!("expected the {needed} columns `ITEM: ATOMS` names, found {seen}: {}", text::shown(line)));
    }
    Ok(out)
}

/// Put items in `id` order unless they already are; an id that two items hold, if any (ids name
/// atoms, so that frames in other orders match: two atoms of one id could be matched either way).
fn order_by_id<T>(items: &mut [(i64, T)]) -> Option<i64> {
    if items.windows(2).all(|w| matches!(w, [a, b] if a.0 < b.0)) {
        return None;
    }
    items.sort_by_key(|(id, _)| *id);
    items.windows(2).find_map(|w| match w {
        [a, b] if a.0 == b.0 => Some(a.0),
        _ => None,
    })
}

/// The error of a frame whose atom lines `region` (from line `first`, ids in column `column`) give
/// atom id `id` twice: at the line that gives it the second time.
fn duplicate_id(path: &Path, region: &[u8], first: u64, column: usize, id: i64) -> Error {
    let line = line_of_id(region, first, column, id, 2).unwrap_or(first);
    Error::at_line(path, line, format!("atom id {id} is given twice in this frame"))
}

/// The number of the line of `region` (from line `first`) that gives atom id `id` in column
/// `column` for the `nth` time (1: the first), if one does.
fn line_of_id(region: &[u8], first: u64, column: usize, id: i64, nth: usize) -> Option<u64> {
    Lines::new(region, first)
        .filter(|(_, l)| text::tokens(l).nth(column).and_then(text::parse_int) == Some(id))
        .nth(nth.checked_sub(1)?)
        .map(|(n, _)| n)
}

text::reindex_by_index!(LammpsDumpReader);

impl super::TrajectoryReader for LammpsDumpReader {
    fn format(&self) -> Format {
        Format::LammpsDump
    }
    fn read_frame(&self, index: usize, frame: &mut Frame) -> Result<()> {
        let read = self.read_atoms(index)?;
        let sim_box = read.sim_box;
        // (the atoms are in Å already)
        frame.positions.clear();
        frame.positions.extend(read.atoms.iter().map(|(_, p)| *p));
        let sim_box = sim_box.map(|b| b.scaled(self.units.angstrom_per_length));
        frame.cell = sim_box.and_then(|b| super::binary::cell_or_none(b.cell()));
        frame.cell_origin = sim_box.map_or([0.0; 3], |b| b.origin.map(|o| o as f32));
        frame.time = read.time.map(|t| t * self.units.ps_per_time);
        frame.step = read.step;
        Ok(())
    }
    text::answered_by_index!();
    fn notes(&self) -> &[String] {
        &self.notes
    }
}

/// A frame as [`LammpsDumpReader::read_atoms`] reads it.
struct ReadFrame {
    /// (id, position) in id order.
    atoms: Vec<(i64, [f32; 3])>,
    sim_box: Option<SimBox>,
    step: Option<i64>,
    /// As the file gives it (in its units).
    time: Option<f64>,
}

impl LammpsDumpReader {
    /// The atoms of frame `index` in id order (id, position), its box, step and time; an error
    /// where an id is given twice, or where the frame's ids are not frame 0's.
    fn read_atoms(&self, index: usize) -> Result<ReadFrame> {
        let (entry, buf) = self.index.read(index)?;
        let path = &self.index.path;
        let h = parse_header(path, &buf, entry.line, self.index.atoms)?;
        let cols = find_columns(path, h.region_line, &h.columns)?;
        let sim_box = h.sim_box;
        if cols.scaled && sim_box.is_none() {
            return Err(Error::at_line(path, h.region_line - 1, "scaled coordinates without `ITEM: BOX BOUNDS`"));
        }
        let mut atoms: Vec<(i64, [f32; 3])> = Vec::new();
        // Å per unit of length: converted here, so that a value whose Å pass f32 is refused at its line
        let to_a = self.units.angstrom_per_length;
        text::parse_lines(h.region, h.region_line, self.index.atoms, &mut atoms, |l| {
            let [x, y, z, id] =
                pick(l, [cols.pos[0], cols.pos[1], cols.pos[2], cols.id.unwrap_or(usize::MAX)], cols.needed)?;
            let mut p = [0.0f64; 3];
            for ((o, v), axis) in p.iter_mut().zip([x, y, z]).zip(["x", "y", "z"]) {
                *o = text::parse_f64(v)
                    .ok_or_else(|| format!("{axis} coordinate is {}: {}", text::not_a_number(v), text::shown(v)))?;
            }
            if let (true, Some(b)) = (cols.scaled, sim_box) {
                p = b.unscale(p);
            }
            let id = match cols.id {
                Some(_) => {
                    text::parse_int(id).ok_or_else(|| format!("the atom id is not a number: {}", text::shown(l)))?
                }
                None => 0,
            };
            let mut q = [0.0f32; 3];
            for ((o, v), axis) in q.iter_mut().zip(p).zip(["x", "y", "z"]) {
                *o = text::finite_f32(v * to_a).ok_or_else(|| match to_a == 1.0 {
                    true => format!("{axis} = {v:e} does not fit a 32-bit float: {}", text::shown(l)),
                    false => {
                        format!("{axis} = {v:e}, {:e} Å, does not fit a 32-bit float: {}", v * to_a, text::shown(l))
                    }
                })?;
            }
            Ok((id, q))
        })
        .map_err(|(n, m)| Error::at_line(path, n, m))?;
        if atoms.len() != self.index.atoms {
            return Err(Error::at_line(path, h.region_line, format!("expected {} atom lines", self.index.atoms)));
        }
        // without an id column the file's order is the atoms' (every id 0: nothing to sort)
        let done = |atoms| ReadFrame { atoms, sim_box, step: h.step, time: h.time };
        let Some(id_column) = cols.id else { return Ok(done(atoms)) };
        if let Some(id) = order_by_id(&mut atoms) {
            return Err(duplicate_id(path, h.region, h.region_line, id_column, id));
        }
        if index > 0 {
            let first = match self.first_ids.get() {
                Some(ids) => ids,
                None => {
                    let ids = self.read_atoms(0)?.atoms.iter().map(|(id, _)| *id).collect();
                    self.first_ids.get_or_init(|| ids)
                }
            };
            // both in id order, each id once, as many: where they differ, this frame holds an id
            // that frame 0 does not
            if atoms.iter().map(|(id, _)| id).ne(first.iter())
                && let Some(&(id, _)) = atoms.iter().find(|(id, _)| first.binary_search(id).is_err())
            {
                let line = line_of_id(h.region, h.region_line, id_column, id, 1).unwrap_or(h.region_line);
                let what = format!("atom id {id} is not one of frame 0's atoms: every frame must hold the same atoms");
                return Err(Error::at_line(path, line, what));
            }
        } else {
            let _ = self.first_ids.set(atoms.iter().map(|(id, _)| *id).collect());
        }
        Ok(done(atoms))
    }
}

/// Read the atoms of the first frame in `id` order: element from the `element` column (else unknown),
/// name the element or the `type` number.
pub fn read_topology(path: &Path) -> Result<Topology> {
    let reader = LammpsDumpReader::index(path, 1, text::Resume::default(), Units::default())?;
    let (entry, buf) = reader.index.read(0)?;
    let h = parse_header(path, &buf, entry.line, reader.index.atoms)?;
    let cols = find_columns(path, h.region_line, &h.columns)?;
    let mut atoms: Vec<(i64, Atom)> = Vec::new();
    text::parse_lines(h.region, h.region_line, reader.index.atoms, &mut atoms, |l| {
        let none = usize::MAX;
        let [id, element, kind] =
            pick(l, [cols.id.unwrap_or(none), cols.element.unwrap_or(none), cols.kind.unwrap_or(none)], cols.needed)?;
        let id = text::parse_int(id).unwrap_or(0);
        let element_field = cols.element.map(|_| text::name(element));
        let element = element_field.as_deref().and_then(Element::from_symbol).unwrap_or(Element::UNKNOWN);
        let name = element_field.or_else(|| cols.kind.map(|_| text::name(kind))).unwrap_or_default();
        Ok((id, Atom { name, element, ..Atom::default() }))
    })
    .map_err(|(n, m)| Error::at_line(path, n, m))?;
    if let Some(column) = cols.id
        && let Some(id) = order_by_id(&mut atoms)
    {
        return Err(duplicate_id(path, h.region, h.region_line, column, id));
    }
    Ok(Topology { atoms: atoms.into_iter().map(|(_, a)| a).collect(), bonds: Vec::new() })
}
