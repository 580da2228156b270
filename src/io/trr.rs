//! GROMACS TRR trajectories (uncompressed big-endian XDR, single or double precision): an indexed
//! reader and a single-precision writer. Lengths are nm in the file and Å here; times ps.
//!
//! A frame is a header (magic 1993, the version string, the byte sizes of each block, atoms, step,
//! time, λ) followed by the blocks it announces: box, virial, pressure, positions, velocities, forces.
//! The precision is told by the block sizes (4 or 8 bytes a number). Only the box and the positions
//! are kept; records without positions (velocities or forces only, as a run writes where its
//! `nstvout` or `nstfout` differ from `nstxout`) are passed over, with a note: they are no damage.
//!
//! Opening scans headers only (one small read a frame) and caches the index
//! ([`super::index_cache`]); [`TrrReader::open_quick`] indexes frame 0 only and
//! [`TrajectoryReader::refresh`] continues from the end of the last indexed frame (also how a file
//! still being written is followed). `read_frame` takes `&self` and decodes one frame with one
//! positioned read, so frames decode in parallel. Nothing here panics on file data or allocates on a
//! size the file could not hold.

use std::io::{BufWriter, Write};
use std::path::{Path, PathBuf};

use super::binary::{
    BinaryFile, Bytes, Endian, Indexed, Probe, SUSPECT_MAGNITUDE, cell_or_none, check_finite, check_finite_box,
    check_finite_time, size_positions, with_scratch,
};
use super::index_cache::IndexCache;
use super::{Error, Format, Frame, Result, TrajectoryReader};

const TAG: u32 = 2;
const MAGIC: i32 = 1993;
/// Longest header we read: magic, the version string (at most 128 bytes), 13 counts, two doubles.
const MAX_HEADER: usize = 12 + 128 + 52 + 16;
const MIN_FRAME: u64 = 84;

/// What a TRR frame header says.
#[derive(Debug, Clone, Copy)]
struct Header {
    /// Bytes of the header itself.
    header_len: u64,
    /// 8 for double precision, 4 for single.
    real: u64,
    atoms: u64,
    step: i32,
    time: f64,
    box_size: u64,
    /// Bytes of virial and pressure blocks, which come between the box and the positions.
    before_x: u64,
    x_size: u64,
    /// The whole frame: header and every block.
    len: u64,
}

fn parse_header(path: &Path, at: u64, b: &[u8]) -> Result<Option<Header>> {
    let bad = |off: usize, what: String| Error::at_byte(path, at + off as u64, what);
    let mut r = Bytes::new(b, Endian::Big);
    let Some(magic) = r.i32() else { return Ok(None) };
    if magic != MAGIC {
        return Err(bad(0, format!("not a TRR frame: magic number {magic}, expected {MAGIC}")));
    }
    let (Some(slen), Some(len)) = (r.i32(), r.i32()) else { return Ok(None) };
    if !(0..=128).contains(&len) {
        return Err(bad(8, format!("invalid version string length {len}")));
    }
    // the string's length with its terminating zero, then the string (GROMACS: 13, then 12)
    if slen != len + 1 {
        return Err(bad(4, format!("invalid version string length {slen}: the string after it holds {len} bytes")));
    }
    let len = len as usize;
    if r.skip(len + (4 - len % 4) % 4).is_none() {
        return Ok(None);
    }
    let counts_at = r.pos();
    let mut c = [0i32; 13];
    for v in &mut c {
        let Some(x) = r.i32() else { return Ok(None) };
        *v = x;
    }
    let [_ir, _e, bx, vir, pres, _top, _sym, x, v, f, natoms, step, _nre] = c;
    if let Some(i) = c.iter().take(11).position(|&s| s < 0) {
        return Err(bad(counts_at + 4 * i, format!("negative size or count {}", c.get(i).copied().unwrap_or(0))));
    }
    // ir, e, top and sym: blocks the header keeps for backward compatibility (GROMACS's own name
    // for them), which today's writers leave at 0 and no reader reads (GROMACS and xdrfile skip
    // nothing for them): a size there is a header that lies, not a frame still being written
    for (i, name) in [(0, "ir"), (1, "e"), (5, "top"), (6, "sym")] {
        if let Some(&size) = c.get(i).filter(|&&size| size != 0) {
            return Err(bad(
                counts_at + 4 * i,
                format!("{name}_size {size}: a block no TRR writer fills (GROMACS writes 0 there)"),
            ));
        }
    }
    let atoms = natoms as u64;
    let per_atom = |s: i32| if natoms > 0 { s as u64 / (3 * atoms) } else { 0 };
    let real = if bx > 0 {
        bx as u64 / 9
    } else if x > 0 {
        per_atom(x)
    } else if v > 0 {
        per_atom(v)
    } else if f > 0 {
        per_atom(f)
    } else {
        4
    };
    // the field the precision was told from: the box's size, else the first vector block's
    let told_by = [2, 7, 8, 9].into_iter().find(|&i| c.get(i).is_some_and(|&s| s > 0)).unwrap_or(10);
    if real != 4 && real != 8 {
        return Err(bad(
            counts_at + 4 * told_by,
            format!(
                "block sizes fit neither single nor double precision ({bx} box bytes, {x} position bytes, {natoms} atoms)"
            ),
        ));
    }
    let matrix = |s: i32| s == 0 || s as u64 == 9 * real;
    let vector = |s: i32| s == 0 || s as u64 == 3 * atoms * real;
    // the first size that disagrees with the precision and the atom count; where the vector blocks
    // agree with each other and the matrices fit, the atom count is what lies
    let fits = [(2, matrix(bx)), (3, matrix(vir)), (4, matrix(pres)), (7, vector(x)), (8, vector(v)), (9, vector(f))];
    if let Some((i, _)) = fits.into_iter().find(|&(_, fits)| !fits) {
        let mut vectors = [x, v, f].into_iter().filter(|&s| s > 0);
        let first = vectors.next();
        let alike = first.is_some_and(|s| vectors.all(|t| t == s) && (s as u64).is_multiple_of(3 * real));
        let i = if i >= 7 && alike { 10 } else { i };
        return Err(bad(
            counts_at + 4 * i,
            format!("block sizes ({bx} box, {x} position, {v} velocity, {f} force bytes) disagree with {natoms} atoms"),
        ));
    }
    let time = if real == 8 { r.f64() } else { r.f32().map(f64::from) };
    let (Some(time), Some(_lambda)) = (time, r.skip(real as usize)) else { return Ok(None) };
    let header_len = r.pos() as u64;
    let blocks: u64 = [bx, vir, pres, x, v, f].iter().map(|&s| s as u64).sum();
    Ok(Some(Header {
        header_len,
        real,
        atoms,
        step,
        time,
        box_size: bx as u64,
        before_x: (bx + vir + pres) as u64,
        x_size: x as u64,
        len: header_len + blocks,
    }))
}

fn read_header_at(file: &BinaryFile, at: u64, file_len: u64) -> Result<Option<Header>> {
    let mut buf = [0u8; MAX_HEADER];
    let want = (file_len.saturating_sub(at)).min(MAX_HEADER as u64) as usize;
    let got = file.read_some_at(buf.get_mut(..want).unwrap_or_default(), at)?;
    parse_header(file.path(), at, buf.get(..got).unwrap_or_default())
}

fn probe(file: &BinaryFile, at: u64, file_len: u64) -> Result<Probe> {
    Ok(match read_header_at(file, at, file_len)? {
        None => Probe::Incomplete,
        Some(h) if at.saturating_add(h.len) > file_len => Probe::Incomplete,
        Some(h) if h.x_size == 0 => Probe::Skip { len: h.len },
        Some(h) => Probe::Frame { len: h.len, atoms: h.atoms },
    })
}

/// An indexed TRR file.
#[derive(Debug)]
pub struct TrrReader {
    indexed: Indexed,
    warnings: Vec<String>,
    notes: Vec<String>,
}

impl TrrReader {
    /// Open and index the whole file (index cache as the environment says).
    pub fn open(path: &Path) -> Result<Self> {
        Self::open_with(path, &IndexCache::from_env(), false)
    }

    /// Open and index only the first frame; [`TrajectoryReader::refresh`] indexes the rest.
    pub fn open_quick(path: &Path) -> Result<Self> {
        Self::open_with(path, &IndexCache::from_env(), true)
    }

    /// Open with an explicit index cache; `quick` indexes only the first frame.
    pub fn open_with(path: &Path, cache: &IndexCache, quick: bool) -> Result<Self> {
        let indexed = Indexed::open(path, cache, TAG, MIN_FRAME, quick, probe)?;
        let mut me = TrrReader { indexed, warnings: Vec::new(), notes: Vec::new() };
        me.check_the_frame_before_damage()?;
        me.update_warnings();
        Ok(me)
    }

    /// Where the scan stopped at bytes that cannot be a frame header, the frame before them may be
    /// the damaged one: a block size that lies puts its end, where the next header is looked for,
    /// in the wrong place, and its positions would be read from the wrong bytes (its box's, say).
    /// So where no header starts at that end but one starts (or the file ends) where a frame of its
    /// atoms and precision would end with other blocks (up to three matrices and three vectors),
    /// that frame is taken off the index: every frame indexed reads as written. An error when it is the only
    /// frame.
    fn check_the_frame_before_damage(&mut self) -> Result<()> {
        let Some(&at) = self.indexed.index.offsets.last() else { return Ok(()) };
        let (file, end) = (&self.indexed.file, self.indexed.index.end);
        let len = file.size()?;
        // a tail too short for a frame is the frame a writer is still writing, unless it is too
        // long to be only the start of its header and not one
        let cut = self.indexed.tail_warning.is_some() && len.saturating_sub(end) >= 24;
        if !(self.indexed.tail_damaged || cut) {
            return Ok(());
        }
        let starts_a_frame = |p: u64| {
            let mut head = [0u8; 24];
            let got = file.read_some_at(&mut head, p).unwrap_or(0);
            got == head.len()
                && head.get(..4) == Some(&MAGIC.to_be_bytes()[..])
                && head.get(12..24) == Some(b"GMX_trn_file")
        };
        let Some(h) = read_header_at(file, at, len)? else { return Ok(()) };
        if starts_a_frame(end) {
            return Ok(());
        }
        // a record passed over after it (velocities or forces only) began where its sizes end it:
        // this frame's sizes held, and the damage is that record's or after it. Where the scan
        // stopped right after one record passed over, the warning names that record's header
        let next_record = at.saturating_add(h.len);
        if next_record != end {
            let passed_over = read_header_at(file, next_record, len).ok().flatten();
            if let Some(p) = passed_over
                && self.indexed.tail_warning.is_some()
                && next_record.saturating_add(p.len) == end
            {
                let what = format!(
                    "the record of no positions here ends, by its block sizes, at byte {end}, where no frame header \
                     starts: its header is damaged"
                );
                let error = Error::at_byte(file.path(), next_record, what);
                self.indexed.tail_warning = Some(format!("{error}: it and everything after it are ignored"));
            }
            return Ok(());
        }
        let (matrix, vector) = (9 * h.real, 3 * h.atoms * h.real);
        let elsewhere = (0..=3u64)
            .flat_map(|k| (1..=3u64).map(move |m| at + h.header_len + k * matrix + m * vector))
            .filter(|&p| p != end && p <= len)
            .find(|&p| p == len || starts_a_frame(p));
        let Some(next) = elsewhere else { return Ok(()) };
        let frame = self.indexed.index.offsets.len() - 1;
        let error = Error::at_byte(
            file.path(),
            at,
            format!(
                "frame {frame}'s block sizes end it at byte {end}, where no frame header starts, and a frame of its \
                 {} atoms would end at byte {next}, where {}: its header is damaged",
                h.atoms,
                if next == len { "the file ends" } else { "one does" }
            ),
        );
        if frame == 0 {
            return Err(error);
        }
        self.indexed.drop_last(format!("{error}: this frame and everything after it are ignored"));
        // damage, not a frame still being written: a follower waits on it no more
        self.indexed.tail_damaged = true;
        Ok(())
    }

    /// Whether the index reaches the end of the file.
    pub fn index_complete(&self) -> bool {
        self.indexed.complete
    }

    fn update_warnings(&mut self) {
        self.notes.clear();
        let skipped = self.indexed.index.skipped;
        if skipped > 0 {
            self.notes.push(format!(
                "{skipped} record{} without positions (velocities or forces only) passed over ({})",
                if skipped == 1 { "" } else { "s" },
                self.indexed.file.path().display()
            ));
        }
        self.warnings.clear();
        self.warnings.extend(self.indexed.tail_warning.iter().cloned());
    }

    /// Bytes to read of the frame at `at`, whose index entry ends at `next`: all of it, unless the
    /// records without positions that follow it lie there too (then its header says how long it is).
    fn frame_len(&self, at: u64, next: u64) -> Result<u64> {
        if self.indexed.index.skipped == 0 {
            return Ok(next - at);
        }
        Ok(read_header_at(&self.indexed.file, at, next)?.map_or(next - at, |h| h.len.min(next - at)))
    }

    /// The first `atoms` atoms (every atom where that is more) of the frame at byte `at`, whose
    /// indexed length is `frame_len`, from `raw`: the frame's bytes from its start, at least up to
    /// those atoms' positions.
    fn decode(&self, at: u64, raw: &[u8], frame_len: u64, atoms: usize, out: &mut Frame) -> Result<()> {
        let path = self.indexed.file.path();
        let h = match parse_header(path, at, raw)? {
            Some(h) if h.atoms == self.indexed.index.atoms && h.x_size > 0 && h.len <= frame_len => h,
            _ => return Err(Error::at_byte(path, at, "the frame header changed since the file was indexed")),
        };
        let n = (h.atoms as usize).min(atoms);
        let block = |from: u64, size: u64| raw.get(from as usize..(from + size) as usize).unwrap_or_default();
        let real = h.real as usize;
        let number = |c: &[u8]| -> f32 {
            match c.len() {
                8 => c.try_into().map(|b| f64::from_be_bytes(b) as f32).unwrap_or(0.0),
                _ => c.try_into().map(f32::from_be_bytes).unwrap_or(0.0),
            }
        };
        let mut cell = [[0f32; 3]; 3];
        let box_bytes = block(h.header_len, h.box_size);
        for (v, c) in cell.iter_mut().flatten().zip(box_bytes.chunks_exact(real)) {
            *v = number(c) * 10.0;
        }
        let x = block(h.header_len + h.before_x, h.x_size.min(3 * h.real * n as u64));
        size_positions(&mut out.positions, n);
        // the largest f32 magnitude bits, kept in the loop that converts them (its stores are what
        // cost), or any f64 of 2¹¹³ or more (its first byte: sign and exponent)
        let suspect = if real == 4 {
            let mut magnitude = 0;
            for (p, c) in out.positions.iter_mut().zip(x.chunks_exact(12)) {
                if let Ok(b) = <[u8; 12]>::try_from(c) {
                    let [a0, a1, a2, a3, b0, b1, b2, b3, c0, c1, c2, c3] = b;
                    let w = [
                        u32::from_be_bytes([a0, a1, a2, a3]),
                        u32::from_be_bytes([b0, b1, b2, b3]),
                        u32::from_be_bytes([c0, c1, c2, c3]),
                    ];
                    *p = w.map(|w| f32::from_bits(w) * 10.0);
                    magnitude = w.iter().fold(magnitude, |m, &w| m.max(w & 0x7fff_ffff));
                }
            }
            magnitude >= SUSPECT_MAGNITUDE
        } else {
            for (p, c) in out.positions.iter_mut().zip(x.chunks_exact(24)) {
                let mut it = c.chunks_exact(8).map(|v| (number(v) as f64 * 10.0) as f32);
                *p = [it.next().unwrap_or(0.0), it.next().unwrap_or(0.0), it.next().unwrap_or(0.0)];
            }
            x.chunks_exact(8).any(|v| v.first().is_some_and(|&b| b & 0x7f >= 0x47))
        };
        check_finite(path, at, suspect, &out.positions)?;
        if h.box_size > 0 {
            check_finite_box(path, at + h.header_len, cell.iter().flatten().map(|&v| f64::from(v)))?;
        }
        // the header ends with the time and λ, each a real
        check_finite_time(path, at + h.header_len - 2 * h.real, h.time)?;
        out.cell = if h.box_size > 0 { cell_or_none(cell) } else { None };
        out.time = Some(h.time);
        out.step = Some(i64::from(h.step));
        Ok(())
    }
}

impl TrajectoryReader for TrrReader {
    fn path(&self) -> &Path {
        self.indexed.file.path()
    }
    fn format(&self) -> Format {
        Format::Trr
    }
    fn atom_count(&self) -> usize {
        self.indexed.index.atoms as usize
    }
    fn frame_count(&self) -> usize {
        self.indexed.index.offsets.len()
    }
    fn read_frame(&self, index: usize, frame: &mut Frame) -> Result<()> {
        let (at, next) = self.indexed.range(index)?;
        let len = self.frame_len(at, next)?;
        with_scratch(len as usize, |raw| {
            self.indexed.file.read_exact_at(raw, at)?;
            self.decode(at, raw, len, usize::MAX, frame)
        })
    }
    /// Only the frame up to the first `atoms` atoms' positions is read: its header (one small read
    /// first, to learn where the positions start), box, virial and pressure blocks, and those
    /// positions ([`TrrReader::read_frame`] where that is every atom).
    fn read_frame_atoms(&self, index: usize, atoms: usize, frame: &mut Frame) -> Result<()> {
        if atoms as u64 >= self.indexed.index.atoms {
            return self.read_frame(index, frame);
        }
        let (at, next) = self.indexed.range(index)?;
        let frame_len = next - at;
        let needed = match read_header_at(&self.indexed.file, at, next)? {
            Some(h) => h.header_len + h.before_x + 3 * h.real * atoms as u64,
            None => frame_len,
        };
        with_scratch(needed.min(frame_len) as usize, |raw| {
            self.indexed.file.read_exact_at(raw, at)?;
            self.decode(at, raw, frame_len, atoms, frame)
        })
    }
    fn warnings(&self) -> &[String] {
        &self.warnings
    }
    fn notes(&self) -> &[String] {
        &self.notes
    }
    fn damaged_tail(&self) -> Option<&str> {
        self.indexed.tail_warning.as_deref().filter(|_| self.indexed.tail_damaged)
    }
    fn restarts(&self) -> u64 {
        self.indexed.restarts
    }
    fn refresh(&mut self) -> Result<usize> {
        self.indexed.refresh()?;
        self.check_the_frame_before_damage()?;
        self.update_warnings();
        Ok(self.indexed.index.offsets.len())
    }
}

/// Writes single-precision TRR files with a box and positions in every frame.
pub struct TrrWriter {
    out: BufWriter<std::fs::File>,
    buf: Vec<u8>,
    pub(super) path: PathBuf,
    /// The first frame's atom count, which every frame keeps.
    atoms: Option<usize>,
}

impl TrrWriter {
    /// Create (or truncate) `path`.
    pub fn create(path: &Path) -> Result<Self> {
        let file = std::fs::File::create(path).map_err(|e| Error::io(path, "cannot create the file", e))?;
        let out = BufWriter::with_capacity(1 << 20, file);
        Ok(TrrWriter { out, buf: Vec::new(), path: path.to_path_buf(), atoms: None })
    }

    /// Append one frame (positions and cell in Å; a missing cell is written as zeros), of as many
    /// atoms as the first.
    pub fn write_frame(&mut self, frame: &Frame) -> Result<()> {
        let n = frame.positions.len();
        super::one_atom_count(&self.path, super::Format::Trr, &mut self.atoms, n)?;
        let x_size = i32::try_from(n.saturating_mul(12))
            .map_err(|_| Error::in_file(&self.path, format!("{n} atoms do not fit a TRR frame")))?;
        let step = frame.step.unwrap_or(0);
        let step = i32::try_from(step)
            .map_err(|_| Error::in_file(&self.path, format!("step {step} does not fit a TRR frame")))?;
        let time = super::f32_time(&self.path, super::Format::Trr, frame.time)?;
        let b = &mut self.buf;
        b.clear();
        let int = |b: &mut Vec<u8>, v: i32| b.extend_from_slice(&v.to_be_bytes());
        int(b, MAGIC);
        int(b, 13);
        int(b, 12);
        b.extend_from_slice(b"GMX_trn_file");
        for v in [0, 0, 36, 0, 0, 0, 0, x_size, 0, 0, n as i32, step, 0] {
            int(b, v);
        }
        b.extend_from_slice(&time.to_be_bytes());
        b.extend_from_slice(&0f32.to_be_bytes());
        for v in frame.cell.unwrap_or_default().iter().flatten() {
            b.extend_from_slice(&(v / 10.0).to_be_bytes());
        }
        b.reserve(12 * n);
        for v in frame.positions.iter().flatten() {
            b.extend_from_slice(&(v / 10.0).to_be_bytes());
        }
        self.out.write_all(b).map_err(|e| Error::io(&self.path, "cannot write a frame to", e))
    }

    /// Push the frames written so far to the file (for a reader following it); the writer stays open.
    pub fn flush(&mut self) -> Result<()> {
        self.out.flush().map_err(|e| Error::io(&self.path, "cannot write", e))
    }

    /// Flush everything to disk.
    pub fn finish(mut self) -> Result<()> {
        self.out.flush().map_err(|e| Error::io(&self.path, "cannot write", e))
    }
}
