//! GROMACS GRO: reader and writer.
//!
//! A frame is a title line (`t= …` gives the time in ps, `step= …` the step), an atom-count line, one
//! fixed-column line per atom (residue number 5, residue name 5, atom name 5, atom number 5, then three
//! coordinates of a width found from the decimal points, optional velocities) and a box line of 3 or 9
//! numbers. Lengths are nm in the file and Å after reading. Numbers past 99,999 wrap in the file and are
//! kept as written. The index scan parses only the count lines; large frames parse in parallel chunks.
//! Never panics on file data.

use std::path::Path;

use super::text::{self, FrameEntry, Lines, Scanner};
use super::{Atom, Cell, Element, Error, Format, Frame, Result, Topology};

/// The shortest atom line worth counting (20 columns of names and numbers).
const MIN_ATOM_LINE: u64 = 21;
/// Coordinates start at this 0-based column.
const COORDS: usize = 20;

/// An indexed GRO trajectory.
pub struct GroReader {
    index: text::Index,
}

impl GroReader {
    /// Open and index the file: one scan that reads titles, counts and box lines and skips atom lines.
    pub fn open(path: &Path) -> Result<Self> {
        Self::index(path, usize::MAX, text::Resume::default())
    }

    /// Index the file on from where `from` says, keeping its frames ([`text::Reindex::resume`]).
    fn index_from(&self, path: &Path, from: text::Resume) -> Result<Self> {
        Self::index(path, usize::MAX, from)
    }

    fn index(path: &Path, max_frames: usize, from: text::Resume) -> Result<Self> {
        let (mut scan, file) = Scanner::open_at(path, &from)?;
        if scan.file_len() == 0 {
            return Err(Error::in_file(path, "the file is empty"));
        }
        let mut frames: Vec<FrameEntry> = from.frames;
        let mut warnings = Vec::new();
        let mut stopped = None;
        let mut atoms = from.atoms;
        'frames: while frames.len() < max_frames {
            let (mut offset, mut line) = (scan.offset(), scan.line());
            let Some(title) = scan.next_line(path)? else { break };
            let mut blank = text::trim(title).is_empty();
            // Between later frames, blank lines may stand alone; but a blank line followed by the
            // first frame's atom count is the next frame's (empty) title.
            let count = loop {
                let (o, l) = (scan.offset(), scan.line());
                let Some(next) = scan.next_line(path)? else { break None };
                let n = text::parse_count(next);
                if frames.is_empty() || !blank || n == Some(atoms) {
                    break Some(n.ok_or_else(|| text::shown(next)));
                }
                // the blank line only separated frames: `next` is the title
                (offset, line, blank) = (o, l, text::trim(next).is_empty());
                if blank {
                    continue;
                }
                match scan.next_line(path)? {
                    Some(c) => break Some(text::parse_count(c).ok_or_else(|| text::shown(c))),
                    None => break None,
                }
            };
            let Some(count) = count else {
                if blank && !frames.is_empty() {
                    break 'frames; // blank lines at the end of the file
                }
                let what = format!("frame {} is cut short after its title", frames.len());
                text::index_damage(path, frames.len(), &mut stopped, line, what, scan.remaining() == 0)?;
                break;
            };
            let n = match count {
                Ok(n) => n,
                Err(shown) => {
                    let what = format!("expected the atom count of a GRO frame, found {shown}");
                    text::index_damage(path, frames.len(), &mut stopped, line + 1, what, scan.remaining() == 0)?;
                    break;
                }
            };
            if !frames.is_empty() && n != atoms {
                let what = text::other_count("frame", frames.len(), n, atoms);
                text::index_damage(path, frames.len(), &mut stopped, line + 1, what, scan.remaining() == 0)?;
                break;
            }
            // (after the count check: a count the rest of the file cannot hold is a writer still
            // writing that frame only where it is the count the frames have)
            if let Some(what) = text::count_too_large(n, scan.remaining(), MIN_ATOM_LINE) {
                text::index_damage(path, frames.len(), &mut stopped, line + 1, what, true)?;
                break;
            }
            let got = scan.skip_lines(path, n as u64)?;
            let box_line = if got == n as u64 { scan.next_line(path)?.map(parse_box) } else { None };
            // a box line that is none (an atom line, or the next frame's title): the frame has
            // atom lines more or fewer than it announced
            if let Some(Err(why)) = box_line {
                let what = format!("frame {} does not end with a box line where its {n} atoms do: {why}", frames.len());
                text::index_damage(path, frames.len(), &mut stopped, line + 2 + n as u64, what, scan.remaining() == 0)?;
                break;
            }
            if box_line.is_none() {
                let what = format!(
                    "frame {} is cut short: {n} atoms announced, the file ends after {got} atom lines{}",
                    frames.len(),
                    if got == n as u64 { " and no box line" } else { "" }
                );
                text::index_damage(path, frames.len(), &mut stopped, line, what, scan.remaining() == 0)?;
                break;
            }
            atoms = n;
            frames.push(FrameEntry { offset, len: scan.offset() - offset, line });
        }
        let damaged = text::stopped_at(stopped, &mut warnings);
        if frames.is_empty() {
            return Err(Error::in_file(path, "no GRO frame found"));
        }
        Ok(GroReader { index: text::Index::new(path, file, atoms, frames, warnings, damaged) })
    }
}

/// The parts of one GRO frame's bytes.
struct FrameParts<'a> {
    title: &'a [u8],
    atom_region: &'a [u8],
    box_line: &'a [u8],
    box_line_number: u64,
    /// Width of a coordinate field.
    width: usize,
}

fn split_frame<'a>(path: &Path, buf: &'a [u8], first: u64, atoms: usize) -> Result<FrameParts<'a>> {
    let mut lines = Lines::new(buf, first);
    let (_, title) = lines.next().ok_or_else(|| Error::at_line(path, first, "missing the title line"))?;
    let (n, count_line) = lines.next().ok_or_else(|| Error::at_line(path, first + 1, "missing the atom count"))?;
    if text::parse_count(count_line) != Some(atoms) {
        return Err(Error::at_line(
            path,
            n,
            format!("expected the atom count {atoms}, found {}", text::shown(count_line)),
        ));
    }
    let rest = lines.remainder();
    let body = rest.strip_suffix(b"\n").unwrap_or(rest);
    let box_start = memchr::memrchr(b'\n', body).map_or(0, |i| i + 1);
    let (atom_region, box_line) = if atoms == 0 { (&[][..], body) } else { body.split_at(box_start) };
    let box_line_number = first + 2 + atoms as u64;
    let first_atom = Lines::new(atom_region, 0).next().map_or(&[][..], |(_, l)| l);
    let width =
        if atoms == 0 { 8 } else { coordinate_width(first_atom).map_err(|m| Error::at_line(path, first + 2, m))? };
    Ok(FrameParts { title, atom_region, box_line, box_line_number, width })
}

/// The width of a coordinate field: the distance between the first two decimal points after column 20.
fn coordinate_width(line: &[u8]) -> std::result::Result<usize, String> {
    let coords = line.get(COORDS..).ok_or_else(|| too_short(line))?;
    let p1 = memchr::memchr(b'.', coords).ok_or_else(|| too_short(line))?;
    let p2 = coords.get(p1 + 1..).and_then(|r| memchr::memchr(b'.', r)).ok_or_else(|| too_short(line))? + 1;
    if !(4..=30).contains(&p2) {
        return Err(format!("cannot tell the width of the coordinate columns in {}", text::shown(line)));
    }
    Ok(p2)
}

fn too_short(line: &[u8]) -> String {
    if text::trim(line).is_empty() {
        "GRO atom line is blank".to_string()
    } else {
        format!("GRO atom line is too short or has no coordinates: {}", text::shown(line))
    }
}

fn parse_atom_coords(line: &[u8], w: usize) -> std::result::Result<[f32; 3], String> {
    if line.len() < COORDS + 3 * w {
        return Err(too_short(line));
    }
    if text::trim(text::column(line, 10, 15)).is_empty() {
        return Err(format!("the atom name (columns 11–15) is missing: {}", text::shown(line)));
    }
    let mut out = [0.0f32; 3];
    for (k, (o, axis)) in out.iter_mut().zip(["x", "y", "z"]).enumerate() {
        let f = text::column(line, COORDS + k * w, COORDS + (k + 1) * w);
        let v = text::parse_f64(f)
            .ok_or_else(|| format!("{axis} coordinate is {}: {}", text::not_a_number(f), text::shown(f)))?;
        *o = text::finite_f32(v * 10.0)
            .ok_or_else(|| format!("{axis} coordinate does not fit a 32-bit float in Å: {}", text::shown(f)))?;
    }
    Ok(out)
}

/// The box line: 3 numbers (rectangular) or 9 (triclinic, GROMACS order), nm → Å; all zeros is no box.
fn parse_box(line: &[u8]) -> std::result::Result<Option<Cell>, String> {
    let mut v = [0.0f64; 9];
    let mut n = 0usize;
    for t in text::tokens(line) {
        let slot =
            v.get_mut(n).ok_or_else(|| format!("the box line has more than 9 numbers: {}", text::shown(line)))?;
        *slot = text::parse_f64(t)
            .filter(|&x| text::finite_f32(x * 10.0).is_some())
            .ok_or_else(|| format!("the box line holds {} where a number of nm belongs", text::shown(t)))?;
        n += 1;
    }
    let s = |x: f64| (x * 10.0) as f32;
    let [v1x, v2y, v3z, v1y, v1z, v2x, v2z, v3x, v3y] = v;
    let cell = match n {
        3 | 9 => [[s(v1x), s(v1y), s(v1z)], [s(v2x), s(v2y), s(v2z)], [s(v3x), s(v3y), s(v3z)]],
        _ => return Err(format!("the box line must hold 3 or 9 numbers, found {}", text::shown(line))),
    };
    // all zeros is GROMACS's "no box"; a flat box is no periodic cell either
    Ok(super::binary::cell_or_none(cell))
}

text::reindex_by_index!(GroReader);

impl super::TrajectoryReader for GroReader {
    fn format(&self) -> Format {
        Format::Gro
    }
    fn read_frame(&self, index: usize, frame: &mut Frame) -> Result<()> {
        self.read_frame_atoms(index, usize::MAX, frame)
    }
    /// Only the first `atoms` atom lines are parsed (the box line too): most of a large frame's
    /// time is its numbers.
    fn read_frame_atoms(&self, index: usize, atoms: usize, frame: &mut Frame) -> Result<()> {
        let (entry, buf) = self.index.read(index)?;
        let path = &self.index.path;
        let parts = split_frame(path, &buf, entry.line, self.index.atoms)?;
        let w = parts.width;
        let wanted = atoms.min(self.index.atoms);
        let region = text::first_lines(parts.atom_region, wanted);
        text::parse_lines(region, entry.line + 2, wanted, &mut frame.positions, |l| parse_atom_coords(l, w))
            .map_err(|(n, m)| Error::at_line(path, n, m))?;
        if frame.positions.len() != wanted {
            return Err(Error::at_line(path, entry.line + 2, format!("expected {wanted} atom lines")));
        }
        frame.cell = parse_box(parts.box_line).map_err(|m| Error::at_line(path, parts.box_line_number, m))?;
        frame.time = text::value_after(parts.title, b"t=").and_then(text::parse_f64);
        frame.step = text::value_after(parts.title, b"step=").and_then(text::parse_int);
        Ok(())
    }
    text::answered_by_index!();
}

fn parse_atom(line: &[u8], w: usize) -> std::result::Result<Atom, String> {
    parse_atom_coords(line, w)?;
    let residue_number = text::parse_int(text::column(line, 0, 5))
        .ok_or_else(|| format!("the residue number (columns 1–5) is not a number: {}", text::shown(line)))?;
    let residue_name = text::name(text::column(line, 5, 10));
    let name = text::name(text::column(line, 10, 15));
    let element = Element::guess_from_name(&name, &residue_name, false);
    Ok(Atom { name, element, residue_name, residue_number, ..Atom::default() })
}

/// Read the topology of the first frame (names, residues, elements guessed from names); only the
/// first frame is scanned.
pub fn read_topology(path: &Path) -> Result<Topology> {
    let reader = GroReader::index(path, 1, text::Resume::default())?;
    let (entry, buf) = reader.index.read(0)?;
    let wanted = reader.index.atoms;
    let parts = split_frame(path, &buf, entry.line, wanted)?;
    let w = parts.width;
    let mut atoms = Vec::new();
    text::parse_lines(parts.atom_region, entry.line + 2, wanted, &mut atoms, |l| parse_atom(l, w))
        .map_err(|(n, m)| Error::at_line(path, n, m))?;
    if atoms.len() != wanted {
        return Err(Error::at_line(path, entry.line + 2, format!("expected {wanted} atom lines")));
    }
    Ok(Topology { atoms, bonds: Vec::new() })
}

/// A name in a field of 5 bytes (GRO's columns count bytes, as GROMACS reads them): cut at the last
/// character boundary that fits, and padded with spaces to 5 bytes, on the left (`right`) or the
/// right. A name of characters past ASCII took 5 characters but more bytes, and moved every column
/// after it.
struct Field<'a> {
    text: &'a str,
    right: bool,
}

impl std::fmt::Display for Field<'_> {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        const SPACES: &str = "     ";
        let mut end = self.text.len().min(SPACES.len());
        while !self.text.is_char_boundary(end) {
            end -= 1;
        }
        let cut = self.text.get(..end).unwrap_or_default();
        let pad = SPACES.get(cut.len()..).unwrap_or_default();
        if self.right { write!(f, "{pad}{cut}") } else { write!(f, "{cut}{pad}") }
    }
}

/// Write one frame as GRO: `%5d%-5s%5s%5d%8.3f%8.3f%8.3f` atom lines in nm, numbers wrapped mod
/// 100,000, and a box line (3 numbers for a rectangular cell, 9 for a triclinic one, zeros for none).
pub fn write_frame(
    w: &mut impl std::io::Write,
    topology: &Topology,
    frame: &Frame,
    title: &str,
) -> std::io::Result<()> {
    // `%8.3f` holds −999.999 to 9999.999 nm: a wider number moved every column after it, and the
    // file could not be read back. Checked before the frame's first line, so that the frames
    // written before it stay whole.
    for (i, p) in frame.positions.iter().enumerate() {
        for (axis, &v) in ["x", "y", "z"].iter().zip(p) {
            // the f32 that is printed, compared in f64 with where `%8.3f` would round to nine characters
            let nm = v / 10.0;
            if !(f64::from(nm) > -999.9995 && f64::from(nm) < 9999.9995) {
                return Err(std::io::Error::new(
                    std::io::ErrorKind::InvalidData,
                    format!(
                        "atom {}'s {axis} is {} nm, which GRO's columns cannot hold (−999.999 to 9999.999 nm): \
                         write XYZ instead",
                        i + 1,
                        // 1e30, not thirty-one digits
                        if nm.abs() < 1e7 { nm.to_string() } else { format!("{nm:e}") }
                    ),
                ));
            }
        }
    }
    let title: String = title.chars().map(|c| if c == '\n' || c == '\r' { ' ' } else { c }).collect();
    writeln!(w, "{title}")?;
    writeln!(w, "{:5}", frame.positions.len())?;
    let unknown = Atom::default();
    for (i, p) in frame.positions.iter().enumerate() {
        let a = topology.atoms.get(i).unwrap_or(&unknown);
        let name = if a.name.trim().is_empty() { a.element.symbol() } else { a.name.trim() };
        // an atom of no residue (XYZ, LAMMPS) is a residue of its own, as atomcast takes it (its
        // molecule, `same residue as`): UNK numbered as the atom, from 1 as GROMACS numbers. (All
        // in one residue 1, a GRO read back made them one molecule, which `--whole` then moved.)
        let (resname, resid) = match a.residue_name.trim() {
            "" if a.residue_number == 0 => ("UNK", i as i64 + 1),
            "" => ("UNK", a.residue_number),
            name => (name, a.residue_number),
        };
        writeln!(
            w,
            "{:>5}{}{}{:>5}{:8.3}{:8.3}{:8.3}",
            resid.rem_euclid(100_000),
            Field { text: resname, right: false },
            Field { text: name, right: true },
            (i + 1) % 100_000,
            p[0] / 10.0,
            p[1] / 10.0,
            p[2] / 10.0
        )?;
    }
    let c = frame.cell.unwrap_or_default();
    let [[ax, ay, az], [bx, by, bz], [cx, cy, cz]] = c;
    let values = if [ay, az, bx, bz, cx, cy].iter().all(|&x| x == 0.0) {
        &[ax, by, cz][..]
    } else {
        &[ax, by, cz, ay, az, bx, bz, cx, cy][..]
    };
    // `%10.5f` as GROMACS writes it; a length of 10,000 nm or more takes more than its ten
    // characters, and a space keeps it apart from the one before (GROMACS reads the line by words)
    let line: String = values
        .iter()
        .map(|&x| {
            let v = format!("{:10.5}", x / 10.0);
            if v.len() > 10 { format!(" {v}") } else { v }
        })
        .collect();
    writeln!(w, "{line}")
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::io::TrajectoryReader;

    #[test]
    fn the_first_atoms_of_a_frame_parse_as_in_the_whole_frame() {
        let adk = concat!(env!("CARGO_MANIFEST_DIR"), "/../shared/data/adk_oplsaa.gro");
        let reader = GroReader::open(adk.as_ref()).unwrap();
        let n = reader.atom_count();
        let (mut whole, mut part) = (Frame::default(), Frame::default());
        reader.read_frame(0, &mut whole).unwrap();
        for k in [0, 1, 2, 3341, n - 1, n, n + 5, usize::MAX] {
            reader.read_frame_atoms(0, k, &mut part).unwrap();
            assert_eq!(part.positions[..], whole.positions[..k.min(n)], "{k} atoms");
            assert_eq!((part.cell, part.time, part.step), (whole.cell, whole.time, whole.step));
        }
        // a damaged atom line after the atoms asked for stops only the whole frame
        let mut text = std::fs::read_to_string(adk).unwrap();
        let at = text.find("11302NA+").unwrap();
        text.replace_range(at + 20..at + 28, "  broken");
        let dir = tempfile::Builder::new().prefix("atomcast-gro-prefix-").tempdir().unwrap();
        let path = dir.path().join("tail.gro");
        std::fs::write(&path, text).unwrap();
        let damaged = GroReader::open(&path).unwrap();
        let err = damaged.read_frame(0, &mut part).unwrap_err().to_string();
        assert!(err.contains(&format!("tail.gro:{}", n + 2)), "{err}");
        damaged.read_frame_atoms(0, 3341, &mut part).unwrap();
        assert_eq!(part.positions[..], whole.positions[..3341]);
    }

    #[test]
    fn width_follows_the_decimal_points() {
        assert_eq!(coordinate_width(b"    1SOL     OW    1   0.230   0.628   0.113"), Ok(8));
        assert_eq!(coordinate_width(b"    1SOL     OW    1   0.23000   0.62800   0.11300"), Ok(10));
        assert!(coordinate_width(b"").is_err());
        assert!(coordinate_width(b"    1SOL     OW    1").is_err());
    }

    #[test]
    fn triclinic_box_is_in_gromacs_order() {
        let c =
            parse_box(b"   8.00170   8.00170   5.65806   0.00000   0.00000   0.00000   0.00000   4.00085   4.00085")
                .unwrap()
                .unwrap();
        assert_eq!(c[0], [80.017, 0.0, 0.0]);
        assert_eq!(c[1], [0.0, 80.017, 0.0]);
        assert_eq!(c[2], [40.0085, 40.0085, 56.5806]);
        assert_eq!(parse_box(b"0 0 0"), Ok(None));
        assert!(parse_box(b"1 2").is_err());
    }
}
