//! XYZ and extended XYZ (ASE, OVITO, QUIP): reader and writer.
//!
//! A frame is a count line, a comment line and one line per atom (`symbol x y z …`). In extended
//! XYZ the comment holds `key=value` pairs: `Lattice="ax ay az bx by bz cx cy cz"` (the cell),
//! `Properties=species:S:1:pos:R:3:…` (where the columns are), `Time=`, and OVITO's
//! `Origin="x y z"` (the corner the cell's vectors start from, as a LAMMPS dump's `xlo ylo zlo`).
//! Coordinates are Å.
//! The index scan counts lines and never parses an atom line. Never panics on file data.

use std::fs::File;
use std::path::Path;

use super::text::{self, FrameEntry, Lines, Scanner};
use super::{Atom, Cell, Element, Error, Format, Frame, Result, Topology};

/// The shortest possible atom line, `0 0 0\n`: an extended XYZ whose only property is
/// `pos:R:3` names no element.
const MIN_ATOM_LINE: u64 = 6;

/// An indexed XYZ or extended XYZ trajectory.
pub struct XyzReader {
    index: text::Index,
}

/// Where the columns of an atom line are, and what the comment line says.
#[derive(Debug, Clone, Copy, PartialEq)]
struct Layout {
    species: usize,
    pos: usize,
    /// The columns `Properties` names in all (an atom line holds at least these).
    columns: usize,
    cell: Option<Cell>,
    origin: [f32; 3],
    time: Option<f64>,
    step: Option<i64>,
}

impl XyzReader {
    /// Open and index the file: one scan that reads count lines and skips the rest.
    pub fn open(path: &Path) -> Result<Self> {
        Self::index(path, text::Resume::default())
    }

    /// Index the file on from where `from` says, keeping its frames ([`text::Reindex::resume`]).
    fn index_from(&self, path: &Path, from: text::Resume) -> Result<Self> {
        Self::index(path, from)
    }

    fn index(path: &Path, from: text::Resume) -> Result<Self> {
        let (mut scan, file) = Scanner::open_at(path, &from)?;
        if scan.file_len() == 0 {
            return Err(Error::in_file(path, "the file is empty"));
        }
        let mut frames: Vec<FrameEntry> = from.frames;
        let mut warnings = Vec::new();
        let mut stopped = None;
        let mut atoms = from.atoms;
        loop {
            let (offset, line) = (scan.offset(), scan.line());
            let Some(l) = scan.next_line(path)? else { break };
            if text::trim(l).is_empty() {
                continue;
            }
            let mut toks = text::tokens(l);
            let n = match (toks.next().and_then(text::parse_count), toks.next()) {
                (Some(n), None) => n,
                _ => {
                    // an atom line where the next frame's count belongs: the frame before holds
                    // more atoms than it announced, and is no whole frame either
                    let shown = text::shown(l);
                    let what = if looks_like_atom_line(l)
                        && let Some(last) = frames.pop()
                    {
                        let line = last.line;
                        format!(
                            "frame {} (from line {line}) announces {atoms} atoms, but an atom line follows them: {shown}",
                            frames.len()
                        )
                    } else if let Some(what) = lost_atom_line(&file, &mut frames, atoms) {
                        what
                    } else {
                        format!("expected the atom count of an XYZ frame, found {shown}")
                    };
                    text::index_damage(path, frames.len(), &mut stopped, line, what, scan.remaining() == 0)?;
                    break;
                }
            };
            if !frames.is_empty() && n != atoms {
                // the number may be the comment (a step, say) of the frame after one that lost
                // an atom line
                let what = lost_atom_line(&file, &mut frames, atoms)
                    .unwrap_or_else(|| text::other_count("frame", frames.len(), n, atoms));
                text::index_damage(path, frames.len(), &mut stopped, line, what, scan.remaining() == 0)?;
                break;
            }
            // (after the count check: a count the rest of the file cannot hold is a writer still
            // writing that frame only where it is the count the frames have)
            if let Some(what) = text::count_too_large(n, scan.remaining(), MIN_ATOM_LINE) {
                text::index_damage(path, frames.len(), &mut stopped, line, what, true)?;
                break;
            }
            let want = n as u64 + 1;
            let got = scan.skip_lines(path, want)?;
            if got < want {
                let what = format!(
                    "frame {} is cut short: {n} atoms announced, the file ends after {} atom lines",
                    frames.len(),
                    got.saturating_sub(1)
                );
                text::index_damage(path, frames.len(), &mut stopped, line, what, scan.remaining() == 0)?;
                break;
            }
            atoms = n;
            frames.push(FrameEntry { offset, len: scan.offset() - offset, line });
        }
        let damaged = text::stopped_at(stopped, &mut warnings);
        if frames.is_empty() {
            return Err(Error::in_file(path, "no XYZ frame found"));
        }
        Ok(XyzReader { index: text::Index::new(path, file, atoms, frames, warnings, damaged) })
    }
}

/// Where the last of `frames` lost an atom line (it took the next frame's count for its last atom,
/// and the line read now is that frame's comment): that frame taken off, and what to say of it.
fn lost_atom_line(file: &File, frames: &mut Vec<FrameEntry>, atoms: usize) -> Option<String> {
    if !frames.last().is_some_and(|f| ends_with_count(file, f, atoms)) {
        return None;
    }
    let last = frames.pop()?;
    Some(format!(
        "frame {} (from line {}) lacks an atom line: it ends with the next frame's count",
        frames.len(),
        last.line
    ))
}

/// Whether the last line of `frame` in `file` is an atom count of `atoms` alone (not an atom line).
fn ends_with_count(file: &File, frame: &FrameEntry, atoms: usize) -> bool {
    use std::os::unix::fs::FileExt;
    let mut tail = [0u8; 64];
    let n = frame.len.min(tail.len() as u64);
    let Some(tail) = tail.get_mut(..n as usize) else { return false };
    if file.read_exact_at(tail, frame.offset + frame.len - n).is_err() {
        return false;
    }
    let body = tail.strip_suffix(b"\n").unwrap_or(tail);
    // the whole last line: after a newline in what was read, or all of a frame that short
    let last = match memchr::memrchr(b'\n', body) {
        Some(i) => body.get(i + 1..).unwrap_or_default(),
        None if n == frame.len => body,
        None => return false,
    };
    let mut toks = text::tokens(last);
    matches!((toks.next().and_then(text::parse_count), toks.next()), (Some(n), None) if n == atoms)
}

/// Whether `line` reads as an atom line (three numbers among its first four fields: a position,
/// after a species or not), not as a count or a stray word.
fn looks_like_atom_line(line: &[u8]) -> bool {
    text::tokens(line).take(4).filter(|t| text::parse_f64(t).is_some()).count() >= 3
}

text::reindex_by_index!(XyzReader);

impl super::TrajectoryReader for XyzReader {
    fn format(&self) -> Format {
        Format::Xyz
    }
    fn read_frame(&self, index: usize, frame: &mut Frame) -> Result<()> {
        self.read_frame_atoms(index, usize::MAX, frame)
    }
    /// Only the first `atoms` atom lines are parsed: most of a large frame's time is its numbers.
    fn read_frame_atoms(&self, index: usize, atoms: usize, frame: &mut Frame) -> Result<()> {
        let (entry, buf) = self.index.read(index)?;
        parse_frame(&self.index.path, &buf, entry.line, self.index.atoms, atoms, frame)
    }
    text::answered_by_index!();
}

/// Split a frame into its count, its comment layout and the atom-line region.
fn frame_head<'a>(path: &Path, buf: &'a [u8], first_line: u64, atoms: usize) -> Result<(Layout, &'a [u8])> {
    let mut lines = Lines::new(buf, first_line);
    let (n, count_line) = lines.next().ok_or_else(|| Error::at_line(path, first_line, "missing the count line"))?;
    if text::parse_count(count_line) != Some(atoms) {
        return Err(Error::at_line(
            path,
            n,
            format!("expected the atom count {atoms}, found {}", text::shown(count_line)),
        ));
    }
    let (n, comment) = lines.next().ok_or_else(|| Error::at_line(path, n + 1, "missing the comment line"))?;
    let layout = parse_comment(comment).map_err(|m| Error::at_line(path, n, m))?;
    Ok((layout, lines.remainder()))
}

/// Parse the frame in `buf` (of `atoms` atoms, its first line numbered `first_line`) into `frame`:
/// only its first `wanted` atoms where that is fewer.
fn parse_frame(path: &Path, buf: &[u8], first_line: u64, atoms: usize, wanted: usize, frame: &mut Frame) -> Result<()> {
    let (layout, region) = frame_head(path, buf, first_line, atoms)?;
    let pos = layout.pos;
    let atoms = wanted.min(atoms);
    let region = text::first_lines(region, atoms);
    text::parse_lines(region, first_line + 2, atoms, &mut frame.positions, |l| {
        let mut t = text::tokens(l);
        let fields = t.nth(pos).zip(t.next()).zip(t.next());
        let too_few = || format!("expected at least {} columns, found {}", layout.columns, text::shown(l));
        let ((x, y), z) = fields.ok_or_else(too_few)?;
        if pos + 3 + t.count() < layout.columns {
            return Err(too_few());
        }
        text::parse_xyz([x, y, z])
    })
    .map_err(|(n, m)| Error::at_line(path, n, m))?;
    if frame.positions.len() != atoms {
        return Err(Error::at_line(
            path,
            first_line + 2 + frame.positions.len() as u64,
            format!("expected {atoms} atom lines, found {}", frame.positions.len()),
        ));
    }
    frame.cell = layout.cell;
    frame.cell_origin = layout.origin;
    frame.time = layout.time;
    frame.step = layout.step;
    Ok(())
}

/// `key=value` pairs of an extended-XYZ comment line (values may be double-quoted), one at a time:
/// a comment of millions of pairs holds no list of them. With each, whether its value is whole
/// (`false` for a quote that the line does not close).
fn key_values(line: &[u8]) -> impl Iterator<Item = (&[u8], &[u8], bool)> {
    let mut rest = line;
    std::iter::from_fn(move || {
        while let Some(start) = rest.iter().position(|b| !b.is_ascii_whitespace()) {
            rest = rest.get(start..).unwrap_or(&[]);
            let key_end = rest.iter().position(|&b| b == b'=' || b.is_ascii_whitespace()).unwrap_or(rest.len());
            let (key, after) = rest.split_at(key_end);
            match after.split_first() {
                Some((b'=', value_on)) => {
                    let (value, next, closed) = if let Some(quoted) = value_on.strip_prefix(b"\"") {
                        let close = memchr::memchr(b'"', quoted);
                        let (v, n) = quoted.split_at(close.unwrap_or(quoted.len()));
                        (v, n.get(1..).unwrap_or(&[]), close.is_some())
                    } else {
                        let end = value_on.iter().position(u8::is_ascii_whitespace).unwrap_or(value_on.len());
                        let (v, n) = value_on.split_at(end);
                        (v, n, true)
                    };
                    rest = next;
                    return Some((key, value, closed));
                }
                _ => rest = after,
            }
        }
        None
    })
}

fn parse_comment(comment: &[u8]) -> std::result::Result<Layout, String> {
    let mut layout = Layout { species: 0, pos: 1, columns: 4, cell: None, origin: [0.0; 3], time: None, step: None };
    if memchr::memchr(b'=', comment).is_none() {
        return Ok(layout);
    }
    for (key, value, closed) in key_values(comment) {
        const READ: [&[u8]; 6] = [b"Lattice", b"Origin", b"Properties", b"Time", b"step", b"timestep"];
        if !closed && READ.iter().any(|k| key.eq_ignore_ascii_case(k)) {
            return Err(format!("the quote of {}= is not closed on the line", text::shown(key)));
        }
        if key.eq_ignore_ascii_case(b"Lattice") {
            let v: Vec<f32> = text::tokens(value).map_while(text::parse_f32).collect();
            if let [ax, ay, az, bx, by, bz, cx, cy, cz] = v.as_slice() {
                // all zeros (as GRO, XTC and TRR write a missing box) or a flat box is no cell
                layout.cell = super::binary::cell_or_none([[*ax, *ay, *az], [*bx, *by, *bz], [*cx, *cy, *cz]]);
            } else {
                return Err(format!("Lattice must hold 9 finite numbers, found {}", text::shown(value)));
            }
        } else if key.eq_ignore_ascii_case(b"Origin") {
            let v: Vec<f32> = text::tokens(value).map_while(text::parse_f32).collect();
            match v.as_slice() {
                [x, y, z] if [x, y, z].iter().all(|c| c.is_finite()) => layout.origin = [*x, *y, *z],
                _ => return Err(format!("Origin must hold 3 finite numbers, found {}", text::shown(value))),
            }
        } else if key.eq_ignore_ascii_case(b"Properties") {
            // name:type:count triples, taken three parts at a time (no list of the parts)
            let mut parts = value.split(|&b| b == b':');
            let (mut col, mut species, mut pos) = (0usize, None, None);
            while let Some(name) = parts.next() {
                let (Some(kind), Some(count)) = (parts.next(), parts.next()) else {
                    return Err(format!("Properties must be name:type:count triples, found {}", text::shown(value)));
                };
                // the extended-XYZ types: string, real, integer, logical
                if ![b"S", b"R", b"I", b"L"].iter().any(|k| kind.eq_ignore_ascii_case(*k)) {
                    return Err(format!(
                        "Properties: {} has type {}, not one of S, R, I, L",
                        text::shown(name),
                        text::shown(kind)
                    ));
                }
                let count = text::parse_count(count)
                    .filter(|&c| c <= 1024)
                    .ok_or_else(|| format!("bad column count in Properties: {}", text::shown(value)))?;
                if name.eq_ignore_ascii_case(b"species") || (species.is_none() && name.eq_ignore_ascii_case(b"Z")) {
                    species = Some(col);
                }
                if name.eq_ignore_ascii_case(b"pos") {
                    if !(kind.eq_ignore_ascii_case(b"R") && count == 3) {
                        return Err(format!("Properties: pos must be pos:R:3, found {}", text::shown(value)));
                    }
                    pos = Some(col);
                }
                col += count;
            }
            layout.pos = pos.ok_or_else(|| "Properties has no pos:R:3 column".to_string())?;
            layout.columns = col;
            layout.species = species.unwrap_or(usize::MAX);
        } else if key.eq_ignore_ascii_case(b"Time") {
            // (free text after `Time=` in a plain comment is no time; a number that is not finite is
            // a damaged one)
            let number = fast_float2::parse::<f64, _>(text::trim(value)).ok();
            if number.is_some_and(|t| !t.is_finite()) {
                return Err(format!("Time must be a finite number, found {}", text::shown(value)));
            }
            layout.time = number;
        } else if key.eq_ignore_ascii_case(b"step") || key.eq_ignore_ascii_case(b"timestep") {
            layout.step = text::parse_int(value);
        }
    }
    Ok(layout)
}

/// The element an XYZ species field names: a symbol, an atomic number, or a name to guess from.
fn species_element(species: &[u8]) -> Element {
    let s = String::from_utf8_lossy(text::trim(species));
    if let Some(z) = text::parse_int(species) {
        return Element::from_atomic_number(z);
    }
    Element::from_symbol(&s).unwrap_or_else(|| Element::guess_from_name(&s, "", false))
}

/// Read the topology of the first frame (atom names are the species column, elements from it).
pub fn read_topology(path: &Path) -> Result<Topology> {
    let reader = XyzReader::open_first(path)?;
    let (entry, buf) = reader.index.read(0)?;
    let wanted = reader.index.atoms;
    let (layout, region) = frame_head(path, &buf, entry.line, wanted)?;
    let mut atoms: Vec<Atom> = Vec::new();
    text::parse_lines(region, entry.line + 2, wanted, &mut atoms, |l| {
        // a line that cannot be an atom's is refused here, before an atom is made of it: a file
        // of short junk lines under a large count would make an 88-byte atom of each 6 bytes
        if text::tokens(l).count() < layout.columns {
            return Err(format!("expected at least {} columns, found {}", layout.columns, text::shown(l)));
        }
        let species = if layout.species == usize::MAX { None } else { text::tokens(l).nth(layout.species) };
        Ok(match species {
            Some(s) => Atom { name: text::name(s), element: species_element(s), ..Atom::default() },
            None => Atom::default(),
        })
    })
    .map_err(|(n, m)| Error::at_line(path, n, m))?;
    if atoms.len() != wanted {
        return Err(Error::at_line(path, entry.line + 2, format!("expected {wanted} atom lines")));
    }
    Ok(Topology { atoms, bonds: Vec::new() })
}

impl XyzReader {
    /// Index only the first frame (for [`read_topology`]: no scan of the whole trajectory).
    fn open_first(path: &Path) -> Result<Self> {
        let (mut scan, file) = Scanner::open(path)?;
        if scan.file_len() == 0 {
            return Err(Error::in_file(path, "the file is empty"));
        }
        loop {
            let (offset, line) = (scan.offset(), scan.line());
            let Some(l) = scan.next_line(path)? else { return Err(Error::in_file(path, "no XYZ frame found")) };
            if text::trim(l).is_empty() {
                continue;
            }
            let mut toks = text::tokens(l);
            let n = match (toks.next().and_then(text::parse_count), toks.next()) {
                (Some(n), None) => n,
                _ => {
                    let what = format!("expected the atom count of an XYZ frame, found {}", text::shown(l));
                    return Err(Error::at_line(path, line, what));
                }
            };
            if let Some(what) = text::count_too_large(n, scan.remaining(), MIN_ATOM_LINE) {
                return Err(Error::at_line(path, line, what));
            }
            let got = scan.skip_lines(path, n as u64 + 1)?;
            if got < n as u64 + 1 {
                return Err(Error::at_line(path, line, format!("the first frame is cut short: {n} atoms announced")));
            }
            let frames = vec![FrameEntry { offset, len: scan.offset() - offset, line }];
            return Ok(XyzReader { index: text::Index::new(path, file, n, frames, Vec::new(), None) });
        }
    }
}

/// The species column written for `atom`: its element's symbol, else its name where that is a word
/// (a virtual site's `MW`), else `X`. A name of digits (a LAMMPS type) is written `X`: a reader
/// takes a number there for an atomic number. (ASE takes only element symbols there, and refuses
/// `MW`; atomcast reads it back as the site it is, with no sphere.)
fn atom_symbol(atom: Option<&Atom>) -> &str {
    match atom {
        Some(a) if a.element.is_known() => a.element.symbol(),
        Some(a) => {
            a.name.split_whitespace().next().filter(|w| w.starts_with(|c: char| c.is_ascii_alphabetic())).unwrap_or("X")
        }
        None => "X",
    }
}

/// Write one frame as (extended) XYZ: element symbols, 5 decimals, `Lattice=` when there is a cell.
pub fn write_frame(
    w: &mut impl std::io::Write,
    topology: &Topology,
    frame: &Frame,
    comment: &str,
) -> std::io::Result<()> {
    writeln!(w, "{}", frame.positions.len())?;
    let comment: String = comment.chars().map(|c| if c == '\n' || c == '\r' { ' ' } else { c }).collect();
    let mut head = String::new();
    if let Some(c) = frame.cell {
        let v: Vec<String> = c.iter().flatten().map(|x| format!("{x:.6}")).collect();
        head.push_str(&format!("Lattice=\"{}\" Properties=species:S:1:pos:R:3 ", v.join(" ")));
        if frame.cell_origin != [0.0; 3] {
            let [x, y, z] = frame.cell_origin;
            head.push_str(&format!("Origin=\"{x} {y} {z}\" "));
        }
    }
    if let Some(t) = frame.time {
        head.push_str(&format!("Time={} ", super::time_text(t)));
    }
    // (read back as the frame's step, as `timestep=` is too)
    if let Some(step) = frame.step {
        head.push_str(&format!("step={step} "));
    }
    writeln!(w, "{head}{comment}")?;
    for (i, p) in frame.positions.iter().enumerate() {
        writeln!(w, "{:<2} {:.5} {:.5} {:.5}", atom_symbol(topology.atoms.get(i)), p[0], p[1], p[2])?;
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::io::TrajectoryReader;

    #[test]
    fn the_first_atoms_of_a_frame_parse_as_in_the_whole_frame() {
        let file = concat!(env!("CARGO_MANIFEST_DIR"), "/../shared/data/2r9r-1b.xyz");
        let reader = XyzReader::open(file.as_ref()).unwrap();
        let n = reader.atom_count();
        assert_eq!(n, 1284);
        let (mut whole, mut part) = (Frame::default(), Frame::default());
        for i in [0, 9] {
            reader.read_frame(i, &mut whole).unwrap();
            for k in [0, 1, 640, n - 1, n, usize::MAX] {
                reader.read_frame_atoms(i, k, &mut part).unwrap();
                assert_eq!(part.positions[..], whole.positions[..k.min(n)], "frame {i}, {k} atoms");
            }
        }
    }

    #[test]
    fn extended_comment_is_understood() {
        let l =
            parse_comment(br#"Lattice="10 0 0 0 11 0 0 0 12" Properties=id:I:1:species:S:1:pos:R:3 Time=2.5"#).unwrap();
        assert_eq!(l.species, 1);
        assert_eq!(l.pos, 2);
        assert_eq!(l.cell, Some([[10.0, 0.0, 0.0], [0.0, 11.0, 0.0], [0.0, 0.0, 12.0]]));
        assert_eq!(l.time, Some(2.5));
        assert_eq!(parse_comment(b" frame 0 ").unwrap().pos, 1);
        assert!(parse_comment(br#"Lattice="1 2 nan""#).is_err());
        // a box of zeros is no cell, as in GRO, XTC and TRR
        assert_eq!(parse_comment(br#"Lattice="0 0 0 0 0 0 0 0 0" Properties=species:S:1:pos:R:3"#).unwrap().cell, None);
    }

    #[test]
    fn a_damaged_extended_comment_is_refused_by_what_is_wrong() {
        let refused = |comment: &[u8], why: &str| {
            let e = parse_comment(comment).unwrap_err();
            assert!(e.contains(why), "{}: {e}", String::from_utf8_lossy(comment));
        };
        refused(br#"Lattice="10 0 0 0 10 0 0 0 10 Properties=species:S:1:pos:R:3"#, "not closed");
        refused(b"Properties=species:S:1:pos:Q:3", "not one of S, R, I, L");
        refused(b"Properties=species:S:1:pos:I:3", "pos:R:3");
        refused(b"Properties=species:S:1:pos:R:2", "pos:R:3");
        refused(b"Properties=species:S:1:pos:R:3 Time=nan", "finite");
        // free text after Time= is a plain comment's, no time
        assert_eq!(parse_comment(b"Time=later, step 5").unwrap().time, None);
        // a quote left open in a key this reader does not read is the comment's business
        assert_eq!(parse_comment(br#"Properties=species:S:1:pos:R:3 note="open"#).unwrap().columns, 4);
        assert_eq!(parse_comment(b"Properties=species:S:1:pos:R:3:vel:R:3").unwrap().columns, 7);
    }

    #[test]
    fn atom_lines_short_of_the_columns_properties_names_are_refused_with_their_line() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("short.xyz");
        let frame = "2\nProperties=species:S:1:pos:R:3:vel:R:3\nO 0 0 0 1 1 1\nH 1 0 0 1 1\n";
        std::fs::write(&path, frame).unwrap();
        let reader = XyzReader::open(&path).unwrap();
        let e = reader.read_frame(0, &mut Frame::default()).unwrap_err().to_string();
        assert!(e.contains("short.xyz:4") && e.contains("at least 7 columns"), "{e}");
    }
}
