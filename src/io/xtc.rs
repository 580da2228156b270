//! GROMACS XTC trajectories (compressed positions, big-endian XDR): an indexed reader and a writer,
//! both on the `molly` crate's codec. Lengths are nm in the file and Å here; times ps.
//!
//! Opening scans frame headers only — 92 bytes a frame (magic 1995 or 2023, atoms, step, time, box,
//! atoms again, precision, the 28-byte integer range, the compressed byte count), then jumps over the
//! compressed data — so a 1 GB file of 1M-atom frames costs ~250 small reads and no decoding. The
//! index is cached (see [`super::index_cache`]), so reopening costs one small read.
//! [`XtcReader::open_quick`] indexes only frame 0, for a viewer that wants a picture before the scan
//! of a huge file ends; [`TrajectoryReader::refresh`] then continues the scan from the end of the last
//! indexed frame, which is also how a file that a simulation is still writing is followed.
//!
//! `read_frame` takes `&self`: one positioned read of the frame's bytes into a per-thread buffer, then
//! molly decodes it, so frames decode in parallel. It never panics on file data: molly can panic on
//! garbage compressed data (its bit reader and table lookups are unchecked), so decoding runs under
//! `catch_unwind` and a panic becomes an error naming the frame's byte offset.

use std::cell::RefCell;
use std::io::{BufWriter, Write};
use std::panic::{AssertUnwindSafe, catch_unwind};
use std::path::Path;

use super::binary::{
    BinaryFile, Bytes, Endian, Indexed, Probe, SUSPECT_MAGNITUDE, cell_or_none, check_finite, check_finite_box,
    check_finite_time, size_positions,
};
use super::index_cache::IndexCache;
use super::{Error, Format, Frame, Result, TrajectoryReader};

const TAG: u32 = 1;
/// The most bytes a compressed atom can take, rounded up (xdrfile's coder: at most three 32-bit
/// integers and a few bits of flag and run size an atom; its buffer is 1.2 × 12 bytes an atom).
const MAX_COMPRESSED_BYTES_PER_ATOM: u64 = 16;

/// Bytes from a frame's start to its compressed data (1995 magic; 2023 has an 8-byte count).
const HEADER_1995: u64 = 92;
/// The most atoms a frame of the 1995 magic can hold (GROMACS xdrf.h): GROMACS writes the 2023
/// magic, with a 64-bit byte count, for larger systems, and only for them.
const MAX_ATOMS: u64 = molly::XTC_1995_MAX_NATOMS as u64;
/// Fewest bytes of any frame: a header and no atom.
const MIN_FRAME: u64 = 56;

/// What a frame header says.
struct Header {
    magic: i32,
    atoms: u64,
    step: i32,
    time: f32,
    cell: [[f32; 3]; 3],
    /// Positions per nm (compressed frames).
    precision: f32,
    /// The integer range of the compressed positions (min, max).
    range: ([i32; 3], [i32; 3]),
    /// Offset of the compressed bytes within the frame.
    data_at: u64,
    /// Whole frame, header included, padded.
    len: u64,
}

/// Parse the header at the start of `b` (a frame's first bytes); `Ok(None)`: `b` is too short.
fn parse_header(path: &Path, at: u64, b: &[u8]) -> Result<Option<Header>> {
    let mut r = Bytes::new(b, Endian::Big);
    let bad = |off: u64, what: String| Error::at_byte(path, at + off, what);
    let (Some(magic), Some(atoms), Some(step), Some(time)) = (r.i32(), r.i32(), r.i32(), r.f32()) else {
        return Ok(None);
    };
    if magic != 1995 && magic != 2023 {
        return Err(bad(0, format!("not an XTC frame: magic number {magic}, expected 1995 or 2023")));
    }
    let Ok(atoms) = u64::try_from(atoms) else {
        return Err(bad(4, format!("negative atom count {atoms}")));
    };
    if magic == 1995 && atoms > MAX_ATOMS {
        return Err(bad(
            4,
            format!("atom count {atoms} exceeds what an XTC frame of magic 1995 can hold ({MAX_ATOMS})"),
        ));
    }
    let mut cell = [[0f32; 3]; 3];
    for v in cell.iter_mut().flatten() {
        let Some(x) = r.f32() else { return Ok(None) };
        *v = x * 10.0;
    }
    let Some(again) = r.i32() else { return Ok(None) };
    if u64::try_from(again).ok() != Some(atoms) {
        return Err(bad(52, format!("the atom count is given as {atoms} and then as {again}")));
    }
    let mut precision = 0.0;
    let mut range = ([0; 3], [0; 3]);
    let mut data_at = MIN_FRAME;
    let len = if atoms <= 9 {
        MIN_FRAME + 12 * atoms
    } else {
        let Some(p) = r.f32() else { return Ok(None) };
        precision = p;
        for v in range.0.iter_mut().chain(range.1.iter_mut()) {
            let Some(x) = r.i32() else { return Ok(None) };
            *v = x;
        }
        let Some(small) = r.i32() else { return Ok(None) };
        if !(precision.is_finite() && precision > 0.0) {
            return Err(bad(56, format!("invalid precision {precision}")));
        }
        if !(9..73).contains(&small) {
            return Err(bad(84, format!("invalid compression size index {small}")));
        }
        let nbytes = if magic == 1995 {
            let Some(n) = r.i32() else { return Ok(None) };
            let Ok(n) = u64::try_from(n) else {
                return Err(bad(88, format!("negative byte count {n} of the compressed positions")));
            };
            n
        } else {
            let Some(n) = r.u64() else { return Ok(None) };
            // (an i64 in xdrfile's writer)
            if (n as i64) < 0 {
                return Err(bad(88, format!("negative byte count {} of the compressed positions", n as i64)));
            }
            n
        };
        // Every compressed atom takes at least 9 bits (three small integers below 8, the smallest
        // size index xdrfile's coder uses; the first atom of a run takes more): a count above one
        // per byte is a lie.
        if atoms > nbytes {
            return Err(bad(88, format!("{atoms} atoms cannot be held in {nbytes} bytes of compressed positions")));
        }
        // and at most ≈ 13 bytes (three full-size integers, a flag and a run's size; xdrfile's
        // buffer holds 14.4), taken as 16: a count past that is a lie too, not a frame still
        // being written
        if nbytes > MAX_COMPRESSED_BYTES_PER_ATOM.saturating_mul(atoms).saturating_add(64) {
            return Err(bad(
                88,
                format!(
                    "{nbytes} bytes of compressed positions are more than {atoms} atoms take (at most \
                     {MAX_COMPRESSED_BYTES_PER_ATOM} bytes an atom)"
                ),
            ));
        }
        data_at = r.pos() as u64;
        data_at.saturating_add(nbytes).saturating_add((4 - nbytes % 4) % 4)
    };
    Ok(Some(Header { magic, atoms, step, time, cell, precision, range, data_at, len }))
}

fn probe(file: &BinaryFile, at: u64, file_len: u64) -> Result<Probe> {
    let mut buf = [0u8; HEADER_1995 as usize + 4];
    let want = file_len.saturating_sub(at).min(buf.len() as u64) as usize;
    let got = file.read_some_at(buf.get_mut(..want).unwrap_or_default(), at)?;
    match parse_header(file.path(), at, buf.get(..got).unwrap_or_default())? {
        None => Ok(Probe::Incomplete),
        Some(h) if at.saturating_add(h.len) > file_len => Ok(Probe::Incomplete),
        Some(h) => Ok(Probe::Frame { len: h.len, atoms: h.atoms }),
    }
}

/// Per-thread decoding state, reused frame after frame.
struct Scratch {
    raw: Vec<u8>,
    codec: Vec<u8>,
    frame: molly::Frame,
}

thread_local! {
    static SCRATCH: RefCell<Scratch> =
        RefCell::new(Scratch { raw: Vec::new(), codec: Vec::new(), frame: molly::Frame::default() });
}

/// An indexed XTC file.
#[derive(Debug)]
pub struct XtcReader {
    indexed: Indexed,
    warnings: Vec<String>,
    /// The frame last decoded before a damaged header (its byte), and the error it gave: a
    /// refresh that stops at the same damage (once a second, following a file) decodes it once.
    checked: Option<(u64, Option<String>)>,
}

impl XtcReader {
    /// Open and index the whole file (index cache as the environment says).
    pub fn open(path: &Path) -> Result<Self> {
        Self::open_with(path, &IndexCache::from_env(), false)
    }

    /// Open and index only frame 0 (unless the cache holds the whole index): for showing frame 0 of a
    /// huge file at once. [`TrajectoryReader::refresh`] indexes the rest.
    pub fn open_quick(path: &Path) -> Result<Self> {
        Self::open_with(path, &IndexCache::from_env(), true)
    }

    /// Open with an explicit index cache; `quick` indexes only frame 0.
    pub fn open_with(path: &Path, cache: &IndexCache, quick: bool) -> Result<Self> {
        let indexed = Indexed::open(path, cache, TAG, MIN_FRAME, quick, probe)?;
        let mut me = XtcReader { indexed, warnings: Vec::new(), checked: None };
        me.check_the_frame_before_damage()?;
        me.update_warnings();
        Ok(me)
    }

    /// Where the scan stopped at a header that cannot be a frame, the frame before it may be the
    /// damaged one: a byte count that lies puts the next header in the wrong place. That frame is
    /// decoded once, and taken off the index where it fails, so that every frame indexed can be
    /// read. An error when it is the only frame.
    fn check_the_frame_before_damage(&mut self) -> Result<()> {
        let (Some(last), Some(&at)) =
            (self.indexed.index.offsets.len().checked_sub(1), self.indexed.index.offsets.last())
        else {
            return Ok(());
        };
        if !self.indexed.tail_damaged {
            return Ok(());
        }
        let error = match &self.checked {
            Some((checked, error)) if *checked == at => error.clone(),
            _ => {
                let error = match self.read_frame(last, &mut Frame::default()) {
                    Ok(()) => None,
                    // the only frame: the file is refused with its error
                    Err(e) if last == 0 => return Err(e),
                    Err(e) => Some(e.to_string()),
                };
                self.checked = Some((at, error.clone()));
                error
            }
        };
        if let Some(e) = error {
            self.indexed.drop_last(format!("{e}: this frame and everything after it are ignored"));
        }
        Ok(())
    }

    /// Whether the index reaches the end of the file (false after [`XtcReader::open_quick`] until a
    /// refresh).
    pub fn index_complete(&self) -> bool {
        self.indexed.complete
    }

    /// Byte offsets of the indexed frames.
    pub fn offsets(&self) -> &[u64] {
        &self.indexed.index.offsets
    }

    fn update_warnings(&mut self) {
        self.warnings = self.indexed.tail_warning.iter().cloned().collect();
    }

    /// Decode the frame at byte `at`, whose bytes are `raw`, into `out`: its first `atoms` atoms
    /// (every atom where `atoms` reaches the count).
    fn decode(
        &self,
        at: u64,
        raw: &[u8],
        atoms: usize,
        s: &mut molly::Frame,
        codec: &mut Vec<u8>,
        out: &mut Frame,
    ) -> Result<()> {
        let path = self.indexed.file.path();
        let Some(h) = parse_header(path, at, raw)? else {
            return Err(Error::at_byte(path, at, "the frame header is cut short"));
        };
        if h.len != raw.len() as u64 || h.atoms != self.indexed.index.atoms {
            return Err(Error::at_byte(path, at, "the frame header changed since the file was indexed"));
        }
        let n = h.atoms as usize;
        // Atoms are decoded one after the other: a prefix stops the decoder early.
        let prefix = atoms < n;
        let n_out = atoms.min(n);
        let positions = &mut s.positions;
        if n <= 9 {
            // Up to 9 atoms are stored uncompressed, in nm.
            positions.clear();
            let mut r = Bytes::new(raw.get(MIN_FRAME as usize..).unwrap_or_default(), Endian::Big);
            for _ in 0..3 * n {
                positions.push(r.f32().unwrap_or(f32::NAN));
            }
        } else {
            let magic = if h.magic == 2023 { molly::Magic::Xtc2023 } else { molly::Magic::Xtc1995 };
            let body = raw.get(MIN_FRAME as usize..).unwrap_or_default();
            // molly panics on some garbage (see the module docs): contain it and report the frame.
            let decoded = quietly(|| {
                catch_unwind(AssertUnwindSafe(|| {
                    let mut reader = body;
                    molly::read_positions::<molly::buffer::UnBuffered, _>(
                        &mut reader,
                        n,
                        codec,
                        s,
                        &if prefix {
                            molly::selection::AtomSelection::Until(n_out as u32)
                        } else {
                            molly::selection::AtomSelection::All
                        },
                        magic,
                    )
                }))
            });
            let used = match decoded {
                Ok(Ok(used)) => used as u64,
                Ok(Err(e)) => {
                    return Err(Error::at_byte(path, at, format!("cannot decode the compressed positions: {e}")));
                }
                Err(_) => return Err(Error::at_byte(path, at, "the compressed positions are damaged")),
            };
            // A valid stream is used to its last byte (a prefix, to no more than that); damage shows
            // as a different length, values outside the frame's integer range, or non-finite values.
            let nbytes = h.len - h.data_at;
            let pad = (4 - used % 4) % 4;
            let length_ok = if prefix { used <= nbytes } else { used + pad == nbytes };
            let positions = &s.positions;
            if !length_ok || positions.len() != 3 * n_out || !within_range(positions, h.precision, h.range) {
                return Err(Error::at_byte(
                    path,
                    at,
                    format!("the compressed positions are damaged (decoding used {used} of {nbytes} bytes)"),
                ));
            }
        }
        let s = &*s;
        size_positions(&mut out.positions, s.positions.len() / 3);
        // uncompressed frames are not range-checked, and a tiny precision scales past f32's range:
        // the largest magnitude bits are kept while the values are scaled
        let mut magnitude = 0;
        for (p, c) in out.positions.iter_mut().zip(s.positions.chunks_exact(3)) {
            if let &[x, y, z] = c {
                *p = [x * 10.0, y * 10.0, z * 10.0];
                magnitude = [x, y, z].iter().fold(magnitude, |m, v| m.max(v.to_bits() & 0x7fff_ffff));
            }
        }
        check_finite(path, at, magnitude >= SUSPECT_MAGNITUDE, &out.positions)?;
        // (the box follows magic, atoms, step and time)
        check_finite_box(path, at + 16, h.cell.iter().flatten().map(|&v| f64::from(v)))?;
        // (magic, atoms and step, then the time)
        check_finite_time(path, at + 12, f64::from(h.time))?;
        out.cell = cell_or_none(h.cell);
        out.time = Some(f64::from(h.time));
        out.step = Some(i64::from(h.step));
        Ok(())
    }
}

/// Whether every decoded coordinate (nm, x y z in turn) is finite and inside the frame's integer
/// range, one step of `precision` beyond it allowed. One pass without branches (a NaN fails both
/// comparisons): a million atoms are checked in ≈ 1 ms, where testing each value in f64
/// took a tenth of the frame's decode.
fn within_range(positions: &[f32], precision: f32, (lo, hi): ([i32; 3], [i32; 3])) -> bool {
    // the decoder scales in f32, whose rounding can exceed a step far from the origin: a few of
    // its units of the bound's magnitude more
    let step = 1.0 / f64::from(precision);
    let bound = |n: i32, side: f64| {
        let v = f64::from(n) * step;
        (v + side * (step + 4.0 * f64::from(f32::EPSILON) * v.abs())) as f32
    };
    let lo: [f32; 3] = std::array::from_fn(|k| bound(lo[k], -1.0));
    let hi: [f32; 3] = std::array::from_fn(|k| bound(hi[k], 1.0));
    let mut outside = false;
    for c in positions.chunks_exact(3) {
        for k in 0..3 {
            let v = c.get(k).copied().unwrap_or(f32::NAN);
            outside |= !(v >= lo[k] && v <= hi[k]);
        }
    }
    !outside && positions.len().is_multiple_of(3)
}

impl TrajectoryReader for XtcReader {
    fn path(&self) -> &Path {
        self.indexed.file.path()
    }
    fn format(&self) -> Format {
        Format::Xtc
    }
    fn atom_count(&self) -> usize {
        self.indexed.index.atoms as usize
    }
    fn frame_count(&self) -> usize {
        self.indexed.index.offsets.len()
    }
    fn read_frame(&self, index: usize, frame: &mut Frame) -> Result<()> {
        self.read_frame_atoms(index, usize::MAX, frame)
    }
    fn read_frame_atoms(&self, index: usize, atoms: usize, frame: &mut Frame) -> Result<()> {
        let (at, next) = self.indexed.range(index)?;
        let len = (next - at) as usize;
        SCRATCH.with(|cell| {
            let mut fresh;
            let mut guard = cell.try_borrow_mut();
            let s: &mut Scratch = match guard.as_deref_mut() {
                Ok(s) => s,
                Err(_) => {
                    fresh = Scratch { raw: Vec::new(), codec: Vec::new(), frame: molly::Frame::default() };
                    &mut fresh
                }
            };
            s.raw.resize(len, 0);
            self.indexed.file.read_exact_at(&mut s.raw, at)?;
            self.decode(at, &s.raw, atoms, &mut s.frame, &mut s.codec, frame)
        })
    }
    fn warnings(&self) -> &[String] {
        &self.warnings
    }
    fn damaged_tail(&self) -> Option<&str> {
        self.indexed.tail_warning.as_deref().filter(|_| self.indexed.tail_damaged)
    }
    fn restarts(&self) -> u64 {
        self.indexed.restarts
    }
    fn refresh(&mut self) -> Result<usize> {
        let restarts = self.indexed.restarts;
        let refreshed = self.indexed.refresh();
        if self.indexed.restarts != restarts {
            // the damage check of the old file's last frame says nothing of the new one's
            self.checked = None;
        }
        refreshed?;
        self.check_the_frame_before_damage()?;
        self.update_warnings();
        Ok(self.indexed.index.offsets.len())
    }
}

/// Writes XTC files with molly's encoder, precision 1000 (0.001 nm = 0.01 Å) unless told otherwise.
pub struct XtcWriter {
    writer: molly::XTCWriter<BufWriter<std::fs::File>>,
    frame: molly::Frame,
    pub(super) path: std::path::PathBuf,
    /// The first frame's atom count, which every frame keeps.
    atoms: Option<usize>,
}

impl XtcWriter {
    /// Create (or truncate) `path`.
    pub fn create(path: &Path) -> Result<Self> {
        Self::with_precision(path, 1000.0)
    }

    /// Create `path`, storing positions to `1 / precision` nm.
    pub fn with_precision(path: &Path, precision: f32) -> Result<Self> {
        let file = std::fs::File::create(path).map_err(|e| Error::io(path, "cannot create the file", e))?;
        let writer = molly::XTCWriter::new(BufWriter::with_capacity(1 << 20, file));
        let frame = molly::Frame { precision, ..Default::default() };
        Ok(XtcWriter { writer, frame, path: path.to_path_buf(), atoms: None })
    }

    /// Append one frame (positions in Å; step and time default to 0), of as many atoms as the first.
    pub fn write_frame(&mut self, frame: &Frame) -> Result<()> {
        super::one_atom_count(&self.path, super::Format::Xtc, &mut self.atoms, frame.positions.len())?;
        // the header's step is a signed 32-bit integer (GROMACS, libxdrfile), which molly keeps as
        // its bits
        let step = frame.step.unwrap_or(0);
        let step = i32::try_from(step)
            .map_err(|_| Error::in_file(&self.path, format!("step {step} does not fit an XTC frame")))?;
        self.frame.step = step as u32;
        if frame.positions.len() > 9 {
            compressible(&self.path, &frame.positions, self.frame.precision)?;
        }
        self.frame.time = super::f32_time(&self.path, super::Format::Xtc, frame.time)?;
        let cell = frame.cell.unwrap_or_default();
        for (dst, src) in self.frame.boxvec.iter_mut().zip(cell.iter().flatten()) {
            *dst = src / 10.0;
        }
        self.frame.positions.clear();
        self.frame.positions.extend(frame.positions.iter().flatten().map(|v| v / 10.0));
        self.writer.write_frame(&self.frame).map_err(|e| Error::io(&self.path, "cannot write a frame to", e))
    }

    /// Push the frames written so far to the file (for a reader following it); the writer stays open.
    pub fn flush(&mut self) -> Result<()> {
        self.writer.file.flush().map_err(|e| Error::io(&self.path, "cannot write", e))
    }

    /// Flush everything to disk.
    pub fn finish(mut self) -> Result<()> {
        self.writer.file.flush().map_err(|e| Error::io(&self.path, "cannot write", e))
    }
}

/// The largest integer a compressed coordinate (nm × precision) may be, and the largest range of
/// them in a frame, as libxdrfile allows (`MAXABS`, `INT_MAX - 2`): beyond it the encoder's integers
/// overflow, and molly's would saturate, so the file would hold other positions than these.
const MAX_COMPRESSED: f64 = (i32::MAX - 2) as f64;

/// Whether every coordinate of `positions` (Å) fits XTC's compressed integers at `precision`
/// (per nm): an error naming the first atom that does not, checked before anything of the frame is
/// written, so that the frames written before it stay whole.
fn compressible(path: &Path, positions: &[[f32; 3]], precision: f32) -> Result<()> {
    let scale = f64::from(precision) / 10.0;
    let (mut lo, mut hi) = ([f64::INFINITY; 3], [f64::NEG_INFINITY; 3]);
    for (i, p) in positions.iter().enumerate() {
        for (k, (&v, axis)) in p.iter().zip(["x", "y", "z"]).enumerate() {
            // the integer molly's encoder makes, in its f32 arithmetic (nm as `write_frame` gives them)
            let n = f64::from((v / 10.0 * precision).round());
            if n.is_nan() || n.abs() >= MAX_COMPRESSED {
                return Err(Error::in_file(
                    path,
                    format!(
                        "atom {}'s {axis} is {v:e} Å, which XTC's compressed integers cannot hold at \
                         {precision} per nm (at most {:e} Å): write TRR or DCD instead",
                        i + 1,
                        MAX_COMPRESSED / scale
                    ),
                ));
            }
            if let (Some(l), Some(h)) = (lo.get_mut(k), hi.get_mut(k)) {
                (*l, *h) = (l.min(n), h.max(n));
            }
        }
    }
    for ((l, h), axis) in lo.iter().zip(&hi).zip(["x", "y", "z"]) {
        if h - l >= MAX_COMPRESSED {
            return Err(Error::in_file(
                path,
                format!(
                    "the atoms' {axis} spans {:e} Å, more than XTC's compressed integers can hold at \
                     {precision} per nm ({:e} Å): write TRR or DCD instead",
                    (h - l) / scale,
                    MAX_COMPRESSED / scale
                ),
            ));
        }
    }
    Ok(())
}

thread_local! {
    /// Set while this thread decodes untrusted data under `catch_unwind`.
    static DECODING: std::cell::Cell<bool> = const { std::cell::Cell::new(false) };
}

/// Run `f` with the panic message of a contained decoder panic silenced on this thread only: the
/// panic becomes an error naming the frame, and the user should not also see a Rust backtrace hint.
/// Panics anywhere else (other threads, other code) still print as usual.
fn quietly<T>(f: impl FnOnce() -> T) -> T {
    static HOOK: std::sync::Once = std::sync::Once::new();
    HOOK.call_once(|| {
        let previous = std::panic::take_hook();
        std::panic::set_hook(Box::new(move |info| {
            if !DECODING.with(std::cell::Cell::get) {
                previous(info);
            }
        }));
    });
    DECODING.with(|d| d.set(true));
    let out = f();
    DECODING.with(|d| d.set(false));
    out
}

#[cfg(test)]
mod tests {
    use super::{XtcReader, within_range};
    use crate::io::{Frame, TrajectoryReader};

    const ADK: &str = concat!(env!("CARGO_MANIFEST_DIR"), "/../shared/data/adk_oplsaa.xtc");

    fn bits(p: &[[f32; 3]]) -> Vec<[u32; 3]> {
        p.iter().map(|a| a.map(f32::to_bits)).collect()
    }

    #[test]
    fn the_first_atoms_of_a_frame_decode_as_in_the_whole_frame() {
        let reader = XtcReader::open(ADK.as_ref()).unwrap();
        let n = reader.atom_count();
        assert_eq!(n, 47681);
        let (mut whole, mut part) = (Frame::default(), Frame::default());
        for i in [0, 4, reader.frame_count() - 1] {
            reader.read_frame(i, &mut whole).unwrap();
            // the protein is the first 3,341 atoms; 9 and 10 lie about molly's runs of small steps
            for k in [0, 1, 9, 10, 3341, 3342, 20_000, n - 1, n, n + 7, usize::MAX] {
                reader.read_frame_atoms(i, k, &mut part).unwrap();
                let k = k.min(n);
                assert!(part.positions.len() >= k, "frame {i}, {k} atoms: only {}", part.positions.len());
                assert_eq!(bits(&part.positions[..k]), bits(&whole.positions[..k]), "frame {i}, {k} atoms");
                assert_eq!((part.cell, part.time, part.step), (whole.cell, whole.time, whole.step));
            }
            // a prefix is all that is decoded: a selection of the protein holds no water
            reader.read_frame_atoms(i, 3341, &mut part).unwrap();
            assert_eq!(part.positions.len(), 3341);
        }
    }

    #[test]
    fn damage_after_the_atoms_asked_for_does_not_stop_them() {
        let mut bytes = std::fs::read(ADK).unwrap();
        let reader = XtcReader::open(ADK.as_ref()).unwrap();
        let end_of_first = reader.offsets()[1] as usize;
        let mut whole = Frame::default();
        reader.read_frame(0, &mut whole).unwrap();
        // the last 64 bytes of frame 0's compressed positions (its last waters) made noise
        for (k, b) in bytes[end_of_first - 64..end_of_first].iter_mut().enumerate() {
            *b = (k as u8).wrapping_mul(37) ^ 0x5a;
        }
        let dir = tempfile::Builder::new().prefix("atomcast-xtc-prefix-").tempdir().unwrap();
        let path = dir.path().join("tail.xtc");
        std::fs::write(&path, &bytes).unwrap();
        // a file about to be deleted: no entry in the user's index cache
        let damaged = XtcReader::open_with(&path, &super::IndexCache::disabled(), false).unwrap();
        let mut part = Frame::default();
        let err = damaged.read_frame(0, &mut part).unwrap_err().to_string();
        assert!(err.contains("damaged") && err.contains("byte 0"), "{err}");
        damaged.read_frame_atoms(0, 3341, &mut part).unwrap();
        assert_eq!(bits(&part.positions), bits(&whole.positions[..3341]));
        // and the frames after it are whole
        damaged.read_frame(1, &mut part).unwrap();
    }

    #[test]
    fn decoded_values_outside_the_integer_range_or_not_finite_are_damage() {
        // precision 1000 per nm, integers from -500 to 2000: -0.5 nm to 2 nm, a step (1 pm) of slack
        let range = ([-500, -500, -500], [2000, 2000, 2000]);
        let ok = [-0.5, 0.0, 2.0, 1.0, 2.0009, -0.5009];
        assert!(within_range(&ok, 1000.0, range));
        for bad in [2.0021, -0.5021, f32::NAN, f32::INFINITY, f32::NEG_INFINITY] {
            for k in 0..3 {
                let mut p = ok;
                p[3 + k] = bad;
                assert!(!within_range(&p, 1000.0, range), "{bad} as coordinate {k}");
            }
        }
        // each axis has its own range
        let narrow_z = ([-500, -500, 0], [2000, 2000, 10]);
        assert!(!within_range(&[0.0, 0.0, 0.5], 1000.0, narrow_z));
        assert!(within_range(&[0.5, 0.5, 0.005], 1000.0, narrow_z));
    }
}
