//! Protein Data Bank (PDB) files: reader.
//!
//! `ATOM`/`HETATM` records give the atoms (fixed columns; element from columns 77–78 or guessed from
//! the name; the temperature factor of the first model, 0 where blank). `MODEL`/`ENDMDL` separate
//! frames (an empty model is not a frame), and so does `END`, as VMD writes a trajectory's frames.
//! `CRYST1` gives the cell (a frame's own where its records hold one, as `gmx trjconv` writes one
//! before each `MODEL`), `CONECT` the bonds. Of an atom given at several alternate locations, the
//! first listed is kept (altloc blank, or the first letter seen for that atom: an atom found only at
//! location B is kept too). Serial and residue numbers past 99,999 and 9,999 (hybrid-36, as
//! cctbx writes them; hexadecimal, as VMD and OpenMM do; `*****`) are tolerated. Other records are
//! skipped. Coordinates are Å. Never panics on file data.

use std::collections::HashMap;
use std::path::Path;

use super::text::{self, FrameEntry, Lines, Scanner};
use super::{Atom, Cell, Element, Error, Format, Frame, Result, Topology, cell_from_lengths_angles};

/// An indexed PDB file: one frame per non-empty model, or one frame for a file without models.
pub struct PdbReader {
    index: text::Index,
    /// The first `CRYST1` of the file, for models that carry none.
    cell: Option<Cell>,
    /// Why that `CRYST1` gives no cell, if it does not.
    cryst1_warning: Option<String>,
    /// The last model was closed by the end of the file, not by its ENDMDL or END.
    last_open: bool,
}

/// A record's name: its first six columns, without the spaces that pad it (`END`, not `ENDROOT`
/// or `ENDBRANCH`, the records that AutoDock's PDBQT adds).
fn record_name(line: &[u8]) -> &[u8] {
    let name = line.get(..6).unwrap_or(line);
    let padded = name.iter().rposition(|c| !c.is_ascii_whitespace()).map_or(0, |k| k + 1);
    name.get(..padded).unwrap_or(name)
}

fn is_atom_record(line: &[u8]) -> bool {
    line.starts_with(b"ATOM") || line.starts_with(b"HETATM")
}

/// Which atom records of a frame are kept: every record without an alternate location, and of an
/// atom given at several (its name, residue, chain, residue number and insertion code alike), the
/// first listed. Keyed on the atom, not on one letter for the whole file: a water or an ion found
/// only at location B is an atom of the structure. A frame's records start a new filter.
#[derive(Default)]
struct AltlocFilter {
    seen: std::collections::HashSet<[u8; 14]>,
}

impl AltlocFilter {
    fn keep(&mut self, line: &[u8]) -> bool {
        let alt = text::column(line, 16, 17).first().copied().unwrap_or(b' ');
        if alt == b' ' {
            return true;
        }
        // columns 13–16 (name) and 18–27 (residue name, chain, residue number, insertion code)
        let mut key = [b' '; 14];
        let fields = text::column(line, 12, 16).iter().chain(text::column(line, 17, 27));
        for (k, &b) in key.iter_mut().zip(fields) {
            *k = b;
        }
        self.seen.insert(key)
    }
}

/// The cell of a `CRYST1` record: a b c (Å) α β γ (degrees) → box vectors; the 1 Å cube that
/// NMR and model files write as a placeholder is no cell.
pub fn parse_cryst1(line: &[u8]) -> Option<Cell> {
    let [a, b, c, alpha, beta, gamma] = cryst1_values(line)?;
    if is_placeholder([a, b, c]) {
        return None;
    }
    cell_from_lengths_angles(a, b, c, alpha, beta, gamma)
}

/// A b c α β γ of a `CRYST1` record (fixed columns, else the first six words after its name).
fn cryst1_values(line: &[u8]) -> Option<[f64; 6]> {
    let fixed: Option<Vec<f64>> = [(6, 15), (15, 24), (24, 33), (33, 40), (40, 47), (47, 54)]
        .iter()
        .map(|&(a, b)| text::parse_f64(text::column(line, a, b)))
        .collect();
    let v = fixed.or_else(|| text::tokens(line).skip(1).take(6).map(text::parse_f64).collect())?;
    v.try_into().ok()
}

/// The 1 Å cube of NMR and model files: no cell, and meant as none.
fn is_placeholder(lengths: [f64; 3]) -> bool {
    lengths.iter().all(|l| (l - 1.0).abs() < 1e-6)
}

/// Why a `CRYST1` record gives no cell where it means one (not the placeholder cube): `None`
/// where it gives a cell or is the placeholder.
fn cryst1_trouble(line: &[u8]) -> Option<&'static str> {
    match cryst1_values(line) {
        None => Some("its six numbers do not read"),
        Some([a, b, c, ..]) if is_placeholder([a, b, c]) => None,
        Some(_) if parse_cryst1(line).is_none() => Some("no three vectors have these lengths and angles"),
        Some(_) => None,
    }
}

/// A serial (`width` 5) or residue (`width` 4) number: decimal; past what the field holds in
/// decimal, hybrid-36 (cctbx, and the PDB's own convention for large files: `A0000` follows
/// `99999`), which reads OpenMM's shifted hexadecimal (`A000` follows `9999`) as distinct numbers
/// in the same order, or else plain hexadecimal (VMD's serials: `186a0` is 100,000). `None` for
/// `*****` or a blank field.
fn parse_wide_number(field: &[u8], width: u32) -> Option<i64> {
    text::parse_int(field).or_else(|| {
        let t = text::trim(field);
        hybrid36(t, width).or_else(|| i64::from_str_radix(std::str::from_utf8(t).ok()?, 16).ok())
    })
}

/// A hybrid-36 number of `width` characters: upper-case base 36 from `A00…` (10^width on), then
/// lower-case from `a00…`; `None` for anything else.
fn hybrid36(t: &[u8], width: u32) -> Option<i64> {
    let (&first, _) = t.split_first()?;
    if t.len() != width as usize {
        return None;
    }
    let upper = first.is_ascii_uppercase();
    if !upper && !first.is_ascii_lowercase() {
        return None;
    }
    let mut v: i64 = 0;
    for &b in t {
        let d = match b {
            b'0'..=b'9' => b - b'0',
            b'A'..=b'Z' if upper => b - b'A' + 10,
            b'a'..=b'z' if !upper => b - b'a' + 10,
            _ => return None,
        };
        v = v * 36 + i64::from(d);
    }
    let (decimal, block) = (10i64.pow(width), 26 * 36i64.pow(width - 1));
    // `A00…` is 10 × 36^(width−1) in base 36: the numbers after the decimal ones
    let from_a = v - 10 * 36i64.pow(width - 1);
    Some(decimal + from_a + if upper { 0 } else { block })
}

/// What a `CONECT` record's serial is matched on: its number where it is decimal, else the field's
/// own text (whatever encoding wrote it, the atom record wrote it alike).
#[derive(Debug, Clone, PartialEq, Eq, Hash)]
enum SerialKey {
    Number(i64),
    Text(Vec<u8>),
}

fn serial_key(field: &[u8]) -> Option<SerialKey> {
    let t = text::trim(field);
    if t.is_empty() || t.iter().all(|&b| b == b'*') {
        return None;
    }
    Some(text::parse_int(t).map_or_else(|| SerialKey::Text(t.to_vec()), SerialKey::Number))
}

impl PdbReader {
    /// The first `wanted` atoms (at most the model's) of model `index`, and its cell: the atoms of
    /// the whole model are counted against the first's only where all of them are wanted.
    fn read_model(&self, index: usize, wanted: usize, frame: &mut Frame) -> Result<()> {
        let (entry, buf) = self.index.read(index)?;
        let (path, atoms) = (&self.index.path, self.index.atoms);
        frame.positions.clear();
        frame.positions.reserve(wanted);
        frame.cell = self.cell;
        frame.time = None;
        frame.step = None;
        let whole = wanted == atoms;
        let mut altloc = AltlocFilter::default();
        for (n, line) in Lines::new(&buf, entry.line) {
            if is_atom_record(line) {
                if frame.positions.len() == wanted && !whole {
                    continue;
                }
                if !altloc.keep(line) {
                    continue;
                }
                // right-justified in columns 31–54: a shorter line was cut inside them
                if line.len() < 54 {
                    let what = format!(
                        "the atom record ends at column {}, inside its coordinates (columns 31–54)",
                        line.len()
                    );
                    return Err(Error::at_line(path, n, what));
                }
                let p = text::parse_xyz([
                    text::column(line, 30, 38),
                    text::column(line, 38, 46),
                    text::column(line, 46, 54),
                ])
                .map_err(|m| Error::at_line(path, n, m))?;
                if frame.positions.len() == atoms {
                    return Err(Error::at_line(path, n, format!("more than {atoms} atoms in this model")));
                }
                frame.positions.push(p);
            } else if line.starts_with(b"CRYST1") {
                frame.cell = parse_cryst1(line);
            }
        }
        if frame.positions.len() != wanted {
            return Err(Error::at_line(
                path,
                entry.line,
                format!("expected {wanted} atoms in this model, found {}", frame.positions.len()),
            ));
        }
        Ok(())
    }

    /// Open and index the file: one scan over the record names.
    pub fn open(path: &Path) -> Result<Self> {
        Self::index(path, text::Resume::default(), (None, None))
    }

    /// Index the file on from where `from` says, keeping its frames and what the scan so far took
    /// from the file's records: the first `CRYST1` ([`text::Reindex::resume`]).
    fn index_from(&self, path: &Path, from: text::Resume) -> Result<Self> {
        Self::index(path, from, (self.cell, self.cryst1_warning.clone()))
    }

    /// The scan, from `from`, with the cell and `CRYST1` warning found before.
    fn index(path: &Path, from: text::Resume, before: (Option<Cell>, Option<String>)) -> Result<Self> {
        let (mut scan, file) = Scanner::open_at(path, &from)?;
        if scan.file_len() == 0 {
            return Err(Error::in_file(path, "the file is empty"));
        }
        let mut frames: Vec<FrameEntry> = from.frames;
        let mut warnings = Vec::new();
        let mut stopped = None;
        let (mut cell, mut cryst1_warning) = before;
        // the alternate locations of the frame being scanned (read_model keeps the same atoms)
        let mut altloc = AltlocFilter::default();
        let mut atoms = from.atoms;
        // The frame being scanned: its start (offset, line) and atoms seen.
        let (mut start, mut start_line, mut in_frame) = (scan.offset(), scan.line(), 0usize);
        let mut stop = false;
        // a `MODEL` record opened the frame being scanned, and no `ENDMDL` or `END` closed it yet
        let mut in_model = false;
        // the line of the last MODEL record
        let mut model_line = start_line;
        let file_len = scan.file_len();
        // `marked`: a record (MODEL, ENDMDL, END) closes the frame, which proves it whole
        let mut close = |end: u64,
                         start: u64,
                         line: u64,
                         count: usize,
                         frames: &mut Vec<FrameEntry>,
                         marked: bool|
         -> Result<bool> {
            if count == 0 {
                return Ok(true);
            }
            if !frames.is_empty() && count != atoms {
                let what = text::other_count("model", frames.len() + 1, count, atoms);
                // a model that only the end of the file closes may be one still being written
                text::index_damage(path, frames.len(), &mut stopped, line, what, !marked && end >= file_len)?;
                return Ok(false);
            }
            atoms = count;
            frames.push(FrameEntry { offset: start, len: end - start, line });
            Ok(true)
        };
        loop {
            let (offset, line_no) = (scan.offset(), scan.line());
            let Some(line) = scan.next_line(path)? else { break };
            if is_atom_record(line) {
                if altloc.keep(line) {
                    in_frame += 1;
                }
            } else if line.starts_with(b"MODEL") {
                if !close(offset, start, start_line, in_frame, &mut frames, true)? {
                    stop = true;
                    break;
                }
                // a model after atoms begins a frame at its MODEL record; one after a frame's end
                // (or the file's start) keeps the records before it, as `gmx trjconv` writes a
                // frame's CRYST1 before its MODEL
                if in_frame > 0 {
                    (start, start_line, in_frame) = (offset, line_no, 0);
                }
                altloc = AltlocFilter::default();
                in_model = true;
                model_line = line_no;
            } else if line.starts_with(b"ENDMDL") {
                in_model = false;
                let end = scan.offset();
                if !close(end, start, start_line, in_frame, &mut frames, true)? {
                    stop = true;
                    break;
                }
                (start, start_line, in_frame) = (end, line_no + 1, 0);
                altloc = AltlocFilter::default();
            } else if record_name(line) == b"END" {
                // VMD writes the frames of a trajectory as PDB blocks each ended by `END`, with no
                // `MODEL`: `END` closes a frame, and atom records after it begin the next
                in_model = false;
                let end = scan.offset();
                if !close(end, start, start_line, in_frame, &mut frames, true)? {
                    stop = true;
                    break;
                }
                (start, start_line, in_frame) = (end, line_no + 1, 0);
                altloc = AltlocFilter::default();
            } else if cell.is_none() && cryst1_warning.is_none() && line.starts_with(b"CRYST1") {
                cell = parse_cryst1(line);
                cryst1_warning = cryst1_trouble(line).map(|why| {
                    Error::at_line(path, line_no, format!("the CRYST1 record gives no cell: {why}")).to_string()
                });
            }
        }
        // a model the end of the file closed, not its ENDMDL or END: its writer may not be done
        let mut last_open = false;
        if !stop {
            let end = scan.offset();
            let before = frames.len();
            close(end, start, start_line, in_frame, &mut frames, false)?;
            last_open = frames.len() > before;
            if last_open && in_model {
                let what = format!("model {} has no ENDMDL: the file may be cut short inside it", frames.len());
                warnings.push(Error::at_line(path, model_line, what).to_string());
            }
        }
        warnings.extend(cryst1_warning.clone());
        let damaged = text::stopped_at(stopped, &mut warnings);
        if frames.is_empty() {
            return Err(Error::in_file(path, "no ATOM or HETATM records found"));
        }
        Ok(PdbReader {
            index: text::Index::new(path, file, atoms, frames, warnings, damaged),
            cell,
            cryst1_warning,
            last_open,
        })
    }
}

text::reindex_by_index!(PdbReader, last_open);

impl super::TrajectoryReader for PdbReader {
    fn format(&self) -> Format {
        Format::Pdb
    }
    fn read_frame(&self, index: usize, frame: &mut Frame) -> Result<()> {
        self.read_model(index, self.index.atoms, frame)
    }
    /// Only the first `atoms` atom records are parsed; the rest of the model is only looked through
    /// for a `CRYST1` record.
    fn read_frame_atoms(&self, index: usize, atoms: usize, frame: &mut Frame) -> Result<()> {
        self.read_model(index, atoms.min(self.index.atoms), frame)
    }
    text::answered_by_index!();
}

/// Read the atoms of the first model, and the bonds of `CONECT` records (serials mapped to indices).
pub fn read_topology(path: &Path) -> Result<Topology> {
    let reader = PdbReader::open(path)?;
    let (entry, buf) = reader.index.read(0)?;
    let wanted = reader.index.atoms;
    let mut atoms = Vec::with_capacity(wanted);
    let mut serials: HashMap<SerialKey, u32> = HashMap::new();
    let mut altloc = AltlocFilter::default();
    for (_, line) in Lines::new(&buf, entry.line) {
        if !is_atom_record(line) || !altloc.keep(line) {
            continue;
        }
        let hetatm = line.starts_with(b"HETATM");
        let raw_name = String::from_utf8_lossy(text::column(line, 12, 16));
        let residue_name = text::name(text::column(line, 17, 21));
        let element = Element::from_symbol(&String::from_utf8_lossy(text::column(line, 76, 78)))
            .unwrap_or_else(|| Element::guess_from_name(&raw_name, &residue_name, hetatm));
        if let (Some(s), Ok(i)) = (serial_key(text::column(line, 6, 11)), u32::try_from(atoms.len())) {
            serials.entry(s).or_insert(i);
        }
        atoms.push(Atom {
            name: raw_name.trim().into(),
            element,
            residue_name,
            residue_number: parse_wide_number(text::column(line, 22, 26), 4).unwrap_or(0),
            chain: text::name(text::column(line, 21, 22)),
            insertion_code: text::column(line, 26, 27)
                .first()
                .filter(|c| !c.is_ascii_whitespace())
                .and_then(|&c| std::num::NonZeroU8::new(c)),
            // optional in practice: blank or unreadable is 0, as VMD reads it
            beta: text::parse_f32(text::column(line, 60, 66)).unwrap_or(0.0),
        });
    }
    if atoms.len() != wanted {
        return Err(Error::at_line(path, entry.line, format!("expected {wanted} atoms in the first model")));
    }
    // CONECT records, wherever they are (after the models, as a rule): the file is read in blocks
    // of 1 MB, not whole (a million-atom PDB is 80 MB), and only lines that start with CONECT are
    // looked at
    let mut bonds = Vec::new();
    let file = std::fs::File::open(path).map_err(|e| Error::io(path, "cannot open", e))?;
    let mut lines = std::io::BufReader::with_capacity(1 << 20, file);
    let mut line = Vec::new();
    loop {
        line.clear();
        match std::io::BufRead::read_until(&mut lines, b'\n', &mut line) {
            Ok(0) => break,
            Ok(_) => {}
            Err(e) => return Err(Error::io(path, "cannot read", e)),
        }
        if !line.starts_with(b"CONECT") {
            continue;
        }
        while line.last().is_some_and(|b| matches!(b, b'\n' | b'\r')) {
            line.pop();
        }
        let Some(&from) = serial_key(text::column(&line, 6, 11)).and_then(|s| serials.get(&s)) else { continue };
        for (a, b) in [(11, 16), (16, 21), (21, 26), (26, 31)] {
            if let Some(&to) = serial_key(text::column(&line, a, b)).and_then(|s| serials.get(&s))
                && to != from
            {
                bonds.push([from.min(to), from.max(to)]);
            }
        }
    }
    bonds.sort_unstable();
    bonds.dedup();
    Ok(Topology { atoms, bonds })
}

#[cfg(test)]
mod tests {
    use super::*;

    /// `text` written to a fresh folder as `name`, and opened: the folder (removed when dropped),
    /// the file's path and its reader.
    fn written(name: &str, text: &str) -> (tempfile::TempDir, std::path::PathBuf, PdbReader) {
        let dir = tempfile::Builder::new().prefix("atomcast-pdb-").tempdir().unwrap();
        let path = dir.path().join(name);
        std::fs::write(&path, text).unwrap();
        let reader = PdbReader::open(&path).unwrap();
        (dir, path, reader)
    }
    use crate::io::TrajectoryReader;

    /// The first atoms of a model read alone are those of the whole model, with its cell; a damaged
    /// atom record after them stops only the whole model (an NMR ensemble of 24 models).
    #[test]
    fn the_first_atoms_of_a_model_parse_as_in_the_whole_model() {
        let nmr = concat!(env!("CARGO_MANIFEST_DIR"), "/../shared/data/nmr_neopetrosiamide.pdb");
        let reader = PdbReader::open(nmr.as_ref()).unwrap();
        let n = reader.atom_count();
        let (mut whole, mut part) = (Frame::default(), Frame::default());
        for model in [0, 5, 23] {
            reader.read_frame(model, &mut whole).unwrap();
            for k in [0, 1, 2, 40, n - 1, n, n + 5, usize::MAX] {
                reader.read_frame_atoms(model, k, &mut part).unwrap();
                assert_eq!(part.positions[..], whole.positions[..k.min(n)], "model {model}, {k} atoms");
                assert_eq!(part.cell, whole.cell);
            }
        }
        // the last atom record of the first model made no number: the model is refused at that
        // line, its other atoms still read
        let text = std::fs::read_to_string(nmr).unwrap();
        let first_end = text.find("ENDMDL").unwrap();
        let last = text[..first_end].rfind("\nATOM").unwrap() + 1;
        let line = text[..last].lines().count() + 1;
        let mut damaged = text.clone();
        damaged.replace_range(last + 30..last + 38, "  broken");
        let (_dir, _, reader) = written("tail.pdb", &damaged);
        let err = reader.read_frame(0, &mut part).unwrap_err().to_string();
        assert!(err.contains(&format!("tail.pdb:{line}")), "{err}");
        reader.read_frame_atoms(0, n - 1, &mut part).unwrap();
        PdbReader::open(nmr.as_ref()).unwrap().read_frame(0, &mut whole).unwrap();
        assert_eq!(part.positions[..], whole.positions[..n - 1]);
    }

    /// `END` closes a frame (VMD's trajectories); the records that only begin with the letters,
    /// AutoDock's `ENDROOT` and `ENDBRANCH`, do not.
    #[test]
    fn only_an_end_record_ends_a_frame() {
        assert_eq!(record_name(b"END"), b"END");
        assert_eq!(record_name(b"END   \r"), b"END");
        assert_eq!(record_name(b"ENDMDL"), b"ENDMDL");
        assert_eq!(record_name(b"ENDROOT"), b"ENDROO");
        let atom = |i: usize| {
            format!("ATOM  {i:>5}  CA  ALA A   1    {:>8.3}   0.000   0.000  1.00  0.00           C\n", i as f32)
        };
        let text = format!(
            "ROOT\n{}ENDROOT\nBRANCH   1   2\n{}ENDBRANCH   1   2\nEND\n{}{}END\n",
            atom(1),
            atom(2),
            atom(3),
            atom(4)
        );
        let (_dir, _, reader) = written("qt.pdb", &text);
        assert_eq!((reader.frame_count(), reader.atom_count()), (2, 2), "{:?}", reader.warnings());
    }

    #[test]
    fn cryst1_gives_box_vectors() {
        let c = parse_cryst1(b"CRYST1   62.800   62.800   83.500  90.00  90.00 120.00 P 61 2 2     12").unwrap();
        assert!((c[0][0] - 62.8).abs() < 1e-4);
        assert!((c[1][0] + 31.4).abs() < 1e-3);
        assert!((c[1][1] - 62.8 * 3f32.sqrt() / 2.0).abs() < 1e-3);
        assert!((c[2][2] - 83.5).abs() < 1e-4);
        assert_eq!(parse_cryst1(b"CRYST1    1.000    1.000    1.000  90.00  90.00  90.00 P 1           1"), None);
        assert_eq!(parse_cryst1(b"CRYST1"), None);
    }

    /// Hybrid-36 (the wwPDB's and cctbx's numbers past the decimal ones), VMD's hexadecimal serials,
    /// and OpenMM's shifted hexadecimal residue numbers, which hybrid-36 reads as distinct numbers
    /// in their order.
    #[test]
    fn numbers_past_the_decimal_ones() {
        let serial = |t: &[u8]| parse_wide_number(t, 5);
        let residue = |t: &[u8]| parse_wide_number(t, 4);
        assert_eq!(serial(b"99999"), Some(99999));
        assert_eq!(serial(b"A0000"), Some(100_000));
        assert_eq!(serial(b"A0001"), Some(100_001));
        assert_eq!(serial(b"ZZZZZ"), Some(100_000 + 26 * 36i64.pow(4) - 1));
        assert_eq!(serial(b"a0000"), Some(100_000 + 26 * 36i64.pow(4)));
        assert_eq!(serial(b"186A0"), Some(100_000));
        assert_eq!(serial(b"*****"), None);
        assert_eq!(serial(b"     "), None);
        assert_eq!(residue(b"9999"), Some(9999));
        assert_eq!(residue(b"A000"), Some(10_000));
        assert_eq!(residue(b"A00Z"), Some(10_035));
        assert_eq!(residue(b"A010"), Some(10_036));
        // OpenMM's 10015 and 10016 (A00F, A010): still two numbers, in order
        assert!(residue(b"A00F") < residue(b"A010"));
        assert_eq!(residue(b" -12"), Some(-12));
        // a CONECT serial matches its atom record's field whatever wrote it
        assert_eq!(serial_key(b"A000H"), Some(SerialKey::Text(b"A000H".to_vec())));
        assert_eq!(serial_key(b"   12"), serial_key(b"12   "));
        assert_eq!(serial_key(b"*****"), None);
    }

    /// Of an atom given at several alternate locations the first is kept; an atom given only at
    /// another letter than the first one seen is kept too (a water at B, an ion at C).
    #[test]
    fn each_atom_keeps_its_first_alternate_location() {
        let atom = |serial: usize, name: &str, alt: char, residue: &str, number: usize, x: f32| {
            format!(
                "HETATM{serial:>5} {name:<4}{alt}{residue:>3} A{number:>4}    {x:>8.3}   0.000   0.000  0.50  0.00\n"
            )
        };
        let text = [
            atom(1, " CA ", 'A', "SER", 1, 1.0),
            atom(2, " CA ", 'B', "SER", 1, 2.0),
            atom(3, " CB ", ' ', "SER", 1, 3.0),
            atom(4, " O  ", 'B', "HOH", 2, 4.0),
            atom(5, "ZN  ", 'C', " ZN", 3, 5.0),
            atom(6, " O  ", 'C', "HOH", 2, 6.0),
            "END\n".to_string(),
        ]
        .concat();
        let (_dir, path, reader) = written("alt.pdb", &text);
        let mut frame = Frame::default();
        reader.read_frame(0, &mut frame).unwrap();
        let xs: Vec<f32> = frame.positions.iter().map(|p| p[0]).collect();
        assert_eq!(xs, [1.0, 3.0, 4.0, 5.0]);
        let top = read_topology(&path).unwrap();
        let names: Vec<&str> = top.atoms.iter().map(|a| &*a.name).collect();
        assert_eq!(names, ["CA", "CB", "O", "ZN"]);
    }

    /// `gmx trjconv` writes each frame's CRYST1 before its MODEL: each frame has its own cell (an
    /// NPT trajectory's box changes); a frame without one has the file's first.
    #[test]
    fn a_cryst1_before_a_model_is_that_frames_cell() {
        let cryst1 = |a: f32| format!("CRYST1{a:>9.3}{a:>9.3}{a:>9.3}  90.00  90.00  90.00 P 1           1\n");
        let atom = "ATOM      1  CA  ALA A   1       1.000   2.000   3.000  1.00  0.00           C\n";
        let text = format!(
            "TITLE     frames t= 0.0\nREMARK    GENERATED BY TRJCONV\n{}MODEL        1\n{atom}TER\nENDMDL\n\
             TITLE     t= 1.0\n{}MODEL        2\n{atom}TER\nENDMDL\nMODEL        3\n{atom}ENDMDL\n",
            cryst1(30.0),
            cryst1(40.0)
        );
        let (_dir, _, reader) = written("gmx.pdb", &text);
        assert_eq!(reader.frame_count(), 3);
        let mut frame = Frame::default();
        for (k, a) in [(0, 30.0), (1, 40.0), (2, 30.0)] {
            reader.read_frame(k, &mut frame).unwrap();
            assert_eq!(frame.cell.map(|c| c[0][0]), Some(a), "frame {k}");
            assert_eq!(frame.positions, [[1.0, 2.0, 3.0]]);
        }
    }
}
