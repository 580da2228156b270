//! Shared machinery of the binary trajectory readers (XTC, TRR, DCD): a file opened for positioned
//! reads that any number of threads share, numbers of either byte order taken out of byte slices, and
//! per-thread scratch buffers that frame decoding reuses.
//!
//! Nothing here panics on file data (every access is bounds-checked and returns `None` or an error),
//! and nothing allocates on a count read from a file: callers check counts against the file size first.

use std::cell::RefCell;
use std::fs::File;
use std::os::unix::fs::FileExt;
use std::path::{Path, PathBuf};

use super::{Cell, Error, Result};

/// Byte order of a binary file.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Endian {
    /// Least significant byte first (x86 DCD files).
    Little,
    /// Most significant byte first (XDR: XTC, TRR; some DCD files).
    Big,
}

impl Endian {
    /// A 32-bit signed integer.
    pub fn i32(self, b: [u8; 4]) -> i32 {
        match self {
            Endian::Little => i32::from_le_bytes(b),
            Endian::Big => i32::from_be_bytes(b),
        }
    }

    /// A 32-bit float.
    pub fn f32(self, b: [u8; 4]) -> f32 {
        match self {
            Endian::Little => f32::from_le_bytes(b),
            Endian::Big => f32::from_be_bytes(b),
        }
    }

    /// A 64-bit float.
    pub fn f64(self, b: [u8; 8]) -> f64 {
        match self {
            Endian::Little => f64::from_le_bytes(b),
            Endian::Big => f64::from_be_bytes(b),
        }
    }

    /// A 64-bit unsigned integer.
    pub fn u64(self, b: [u8; 8]) -> u64 {
        match self {
            Endian::Little => u64::from_le_bytes(b),
            Endian::Big => u64::from_be_bytes(b),
        }
    }

    /// The bytes of a 32-bit signed integer.
    pub fn i32_bytes(self, v: i32) -> [u8; 4] {
        match self {
            Endian::Little => v.to_le_bytes(),
            Endian::Big => v.to_be_bytes(),
        }
    }

    /// The bytes of a 32-bit float.
    pub fn f32_bytes(self, v: f32) -> [u8; 4] {
        match self {
            Endian::Little => v.to_le_bytes(),
            Endian::Big => v.to_be_bytes(),
        }
    }

    /// The bytes of a 64-bit float.
    pub fn f64_bytes(self, v: f64) -> [u8; 8] {
        match self {
            Endian::Little => v.to_le_bytes(),
            Endian::Big => v.to_be_bytes(),
        }
    }
}

/// Reads numbers in sequence out of a byte slice; every read is bounds-checked and returns `None`
/// past the end.
#[derive(Debug, Clone)]
pub struct Bytes<'a> {
    bytes: &'a [u8],
    pos: usize,
    endian: Endian,
}

impl<'a> Bytes<'a> {
    /// A reader at the start of `bytes`.
    pub fn new(bytes: &'a [u8], endian: Endian) -> Self {
        Bytes { bytes, pos: 0, endian }
    }

    /// Position in the slice.
    pub fn pos(&self) -> usize {
        self.pos
    }

    /// The next `n` bytes.
    pub fn take(&mut self, n: usize) -> Option<&'a [u8]> {
        let end = self.pos.checked_add(n)?;
        let s = self.bytes.get(self.pos..end)?;
        self.pos = end;
        Some(s)
    }

    /// Skip `n` bytes.
    pub fn skip(&mut self, n: usize) -> Option<()> {
        self.take(n).map(|_| ())
    }

    fn array<const N: usize>(&mut self) -> Option<[u8; N]> {
        self.take(N)?.try_into().ok()
    }

    /// A 32-bit signed integer.
    pub fn i32(&mut self) -> Option<i32> {
        Some(self.endian.i32(self.array()?))
    }

    /// A 32-bit float.
    pub fn f32(&mut self) -> Option<f32> {
        Some(self.endian.f32(self.array()?))
    }

    /// A 64-bit float.
    pub fn f64(&mut self) -> Option<f64> {
        Some(self.endian.f64(self.array()?))
    }

    /// A 64-bit unsigned integer.
    pub fn u64(&mut self) -> Option<u64> {
        Some(self.endian.u64(self.array()?))
    }
}

/// A file opened for positioned reads (`pread`), shared by every thread that decodes frames.
#[derive(Debug)]
pub struct BinaryFile {
    file: File,
    path: PathBuf,
}

impl BinaryFile {
    /// Open `path` for reading.
    pub fn open(path: &Path) -> Result<Self> {
        let file = File::open(path).map_err(|e| Error::io(path, "cannot open", e))?;
        Ok(BinaryFile { file, path: path.to_path_buf() })
    }

    /// Whether the path now names another file than the one opened (a new one moved over it);
    /// `false` where the path cannot be looked at now (the open file is still read).
    pub fn replaced(&self) -> bool {
        use std::os::unix::fs::MetadataExt;
        let (Ok(now), Ok(open)) = (std::fs::metadata(&self.path), self.file.metadata()) else { return false };
        (now.dev(), now.ino()) != (open.dev(), open.ino())
    }

    /// The file's path.
    pub fn path(&self) -> &Path {
        &self.path
    }

    /// The current size of the file in bytes.
    pub fn size(&self) -> Result<u64> {
        self.file.metadata().map(|m| m.len()).map_err(|e| Error::io(&self.path, "cannot read the size of", e))
    }

    /// Fill `buf` from byte `offset`; a file that ends first is a format error at `offset`.
    pub fn read_exact_at(&self, buf: &mut [u8], offset: u64) -> Result<()> {
        self.file.read_exact_at(buf, offset).map_err(|e| {
            if e.kind() == std::io::ErrorKind::UnexpectedEof {
                Error::at_byte(&self.path, offset, format!("the file ends inside a {}-byte read", buf.len()))
            } else {
                Error::io(&self.path, format!("cannot read byte {offset} of"), e)
            }
        })
    }

    /// Up to `len` bytes from `offset`, as many as the file holds (none where it cannot be read):
    /// what a refresh compares of a frame to tell a file written again.
    pub fn bytes_at(&self, offset: u64, len: usize) -> Vec<u8> {
        let mut head = vec![0u8; len];
        let n = self.read_some_at(&mut head, offset).unwrap_or(0);
        head.truncate(n);
        head
    }

    /// Read up to `buf.len()` bytes from `offset`, as many as the file holds; returns how many.
    pub fn read_some_at(&self, buf: &mut [u8], offset: u64) -> Result<usize> {
        let mut done = 0;
        while done < buf.len() {
            let Some(rest) = buf.get_mut(done..) else { break };
            match self.file.read_at(rest, offset + done as u64) {
                Ok(0) => break,
                Ok(n) => done += n,
                Err(e) if e.kind() == std::io::ErrorKind::Interrupted => {}
                Err(e) => return Err(Error::io(&self.path, format!("cannot read byte {offset} of"), e)),
            }
        }
        Ok(done)
    }
}

thread_local! {
    static SCRATCH: RefCell<Vec<u8>> = const { RefCell::new(Vec::new()) };
}

/// Run `f` on this thread's scratch byte buffer, resized to `len` bytes (its capacity is kept
/// between calls, so decoding frame after frame does not reallocate).
pub fn with_scratch<T>(len: usize, f: impl FnOnce(&mut [u8]) -> T) -> T {
    SCRATCH.with(|cell| match cell.try_borrow_mut() {
        Ok(mut buf) => {
            buf.resize(len, 0);
            f(&mut buf)
        }
        // Re-entered on the same thread: use a buffer of its own.
        Err(_) => f(&mut vec![0; len]),
    })
}

/// Resize `positions` to `n` atoms without touching what is kept.
pub fn size_positions(positions: &mut Vec<[f32; 3]>, n: usize) {
    if positions.len() != n {
        positions.resize(n, [0.0; 3]);
    }
}

/// `None` where a cell is absent (all zero), as XTC and TRR write a missing box, or not a periodic
/// cell at all: a value that is not a finite number, or vectors that span no volume (a length of
/// zero, or three vectors in a plane: their volume below 10⁻⁶ of the product of their lengths), where
/// no molecule could be made whole and the cell would draw flat.
pub fn cell_or_none(cell: Cell) -> Option<Cell> {
    if !cell.iter().flatten().all(|v| v.is_finite()) {
        return None;
    }
    let [a, b, c] = cell.map(|r| glam::DVec3::from_array(r.map(f64::from)));
    let volume = a.dot(b.cross(c)).abs();
    (volume > 1e-6 * a.length() * b.length() * c.length()).then_some(cell)
}

/// Magnitude bits (an f32's bits, sign cleared) at or above which a value scaled by up to 16 (nm
/// to Å is 10) may not be a finite number: 2¹²⁴, f32's largest power of two over 16, and NaN and
/// the infinities lie above every finite magnitude. Readers keep the largest magnitude while they
/// convert a frame's values (an integer `max` in a loop whose stores are what cost: a pass of its
/// own over a million atoms cost 10–15 % of a DCD or TRR frame's read), and look for the atom
/// ([`check_finite`]) only past it.
pub const SUSPECT_MAGNITUDE: u32 = 0x7d80_0000;

/// The error of the frame at byte `at` where one of its `positions` is not a finite number (NaN, or
/// infinite: a value past f32's range once scaled to Å), as text readers refuse them. Looked for
/// only where the reader says it may be (`suspect`: what it read reached [`SUSPECT_MAGNITUDE`]).
pub fn check_finite(path: &Path, at: u64, suspect: bool, positions: &[[f32; 3]]) -> Result<()> {
    if !suspect {
        return Ok(());
    }
    match positions.iter().position(|p| !p.iter().all(|v| v.is_finite())) {
        Some(atom) => Err(Error::at_byte(
            path,
            at,
            format!(
                "atom {} of this frame has a coordinate that is not a finite number of Å (NaN or infinite, or \
                 past a 32-bit float once converted)",
                atom + 1
            ),
        )),
        None => Ok(()),
    }
}

/// The error of a frame whose time (at byte `at`) is not a finite number (NaN or an infinity): a
/// damaged frame, as the text formats refuse `Time=nan`, not one without a time.
pub fn check_finite_time(path: &Path, at: u64, time: f64) -> Result<()> {
    match time.is_finite() {
        true => Ok(()),
        false => Err(Error::at_byte(path, at, format!("the frame's time is {time}, not a finite number"))),
    }
}

/// The error of a frame whose box (`values` from byte `at`, as the reader has them: XTC's and TRR's
/// made Å, where a value past f32's range once scaled is an infinity) holds a value that is not a
/// finite number: a damaged frame, not one without a cell (a box of zeros is that).
pub fn check_finite_box(path: &Path, at: u64, values: impl IntoIterator<Item = f64>) -> Result<()> {
    match values.into_iter().find(|v| !v.is_finite()) {
        Some(v) => Err(Error::at_byte(path, at, format!("the frame's box holds {v}, not a finite number"))),
        None => Ok(()),
    }
}

/// Lengths (Å) and the cosines of α (b,c), β (a,c), γ (a,b) of box vectors given as rows.
pub fn lengths_cosines(cell: &Cell) -> ([f64; 3], [f64; 3]) {
    let v = cell.map(|r| r.map(f64::from));
    let dot = |p: [f64; 3], q: [f64; 3]| p[0] * q[0] + p[1] * q[1] + p[2] * q[2];
    let len = v.map(|r| dot(r, r).sqrt());
    let cos = |i: usize, j: usize| {
        let d = len[i] * len[j];
        if d > 0.0 { dot(v[i], v[j]) / d } else { 0.0 }
    };
    (len, [cos(1, 2), cos(0, 2), cos(0, 1)])
}

/// What a format's header probe found at an offset of the file.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Probe {
    /// A complete frame of `len` bytes, with positions of `atoms` atoms.
    Frame {
        /// Bytes from the start of this frame to the start of the next.
        len: u64,
        /// Atoms in the frame.
        atoms: u64,
    },
    /// A complete record of `len` bytes that carries no positions (skipped, not indexed).
    Skip {
        /// Bytes from its start to the start of the next.
        len: u64,
    },
    /// The file ends inside this frame (cut, or still being written).
    Incomplete,
}

/// How a scan of frame headers ended.
#[derive(Debug)]
pub enum ScanEnd {
    /// At the end of the file, on a frame boundary.
    Complete,
    /// The scan stopped after the number of frames it was asked for; more may follow.
    Limit,
    /// The file ends inside the frame starting at `at`.
    Incomplete {
        /// Start of the incomplete frame.
        at: u64,
        /// Bytes from there to the end of the file.
        bytes: u64,
    },
    /// A header that cannot be a frame of this file.
    Damaged(Error),
}

/// A frame-header probe: given the file, an offset and the file size, what starts there.
pub type ProbeFn = fn(&BinaryFile, u64, u64) -> Result<Probe>;

/// A binary trajectory with a frame index that grows by scanning headers from its end.
#[derive(Debug)]
pub struct Indexed {
    /// The file.
    pub file: BinaryFile,
    /// Offsets of the complete frames found so far.
    pub index: super::index_cache::FrameIndex,
    /// The warning about how the last scan ended, if it did not end cleanly.
    pub tail_warning: Option<String>,
    /// Whether the last scan reached the end of the file (or a damaged or incomplete frame).
    pub complete: bool,
    /// Whether the last scan stopped at a header that cannot be a frame of this file.
    pub tail_damaged: bool,
    /// How many times a refresh found the file cut shorter than its index or replaced, and
    /// indexed it again from its start.
    pub restarts: u64,
    /// The first bytes of the last frame indexed (its header: step, time, …), as a refresh checks
    /// them: a file written again with frames of the same sizes moves no offset.
    last_header: Vec<u8>,
    /// The last refresh's refusal, kept while the file stays as it was.
    refusal: super::Refusal,
    probe: ProbeFn,
}

/// How many bytes of the last indexed frame [`Indexed::refresh`] compares.
const HEADER_CHECK: usize = 128;

impl Indexed {
    /// Open `path` and index it: from `cache` when it holds a valid index of this very file version,
    /// else by scanning headers (only the first frame when `quick`). Frame 0 must be readable.
    pub fn open(
        path: &Path,
        cache: &super::index_cache::IndexCache,
        tag: u32,
        min_frame_bytes: u64,
        quick: bool,
        probe: ProbeFn,
    ) -> Result<Self> {
        let file = BinaryFile::open(path)?;
        let len = file.size()?;
        if len == 0 {
            return Err(Error::in_file(path, "the file is empty"));
        }
        let mut me = Indexed {
            file,
            index: Default::default(),
            tail_warning: None,
            complete: false,
            tail_damaged: false,
            restarts: 0,
            last_header: Vec::new(),
            refusal: Default::default(),
            probe,
        };
        if let Some(cached) = cache.load(path, tag, min_frame_bytes)
            && me.cached_index_is_sound(&cached, len)
        {
            me.index = cached;
            // The cache does not say how the tail ended: look at it again (one probe).
            me.scan(None, len);
            me.last_header = me.last_frame_header();
            return Ok(me);
        }
        let end = me.scan(if quick { Some(1) } else { None }, len);
        if me.index.offsets.is_empty() {
            return Err(match end {
                ScanEnd::Damaged(e) => e,
                ScanEnd::Incomplete { at, bytes } => Error::at_byte(
                    path,
                    at,
                    format!("the file holds no complete frame: the first frame needs more than its {bytes} bytes"),
                ),
                ScanEnd::Complete | ScanEnd::Limit => Error::in_file(path, "the file holds no frame with positions"),
            });
        }
        if me.complete {
            cache.store(path, tag, &me.index);
        }
        me.last_header = me.last_frame_header();
        Ok(me)
    }

    fn cached_index_is_sound(&self, cached: &super::index_cache::FrameIndex, len: u64) -> bool {
        let (Some(&first), Some(&last)) = (cached.offsets.first(), cached.offsets.last()) else { return false };
        let probe = self.probe;
        let ok = |at: u64| match probe(&self.file, at, len) {
            Ok(Probe::Frame { len: n, atoms }) => atoms == cached.atoms && at + n <= cached.end,
            _ => false,
        };
        first == 0 && ok(first) && ok(last)
    }

    /// Scan headers from the end of the last indexed frame, at most `limit` new frames; never rereads
    /// what is indexed. Updates the tail warning.
    pub fn scan(&mut self, limit: Option<usize>, file_len: u64) -> ScanEnd {
        let path = self.file.path().to_path_buf();
        let mut found = 0usize;
        let end = loop {
            let at = self.index.end;
            if at >= file_len {
                break ScanEnd::Complete;
            }
            if limit.is_some_and(|l| found >= l) {
                break ScanEnd::Limit;
            }
            match (self.probe)(&self.file, at, file_len) {
                Ok(Probe::Frame { len, atoms }) => {
                    if self.index.offsets.is_empty() {
                        self.index.atoms = atoms;
                    } else if atoms != self.index.atoms {
                        break ScanEnd::Damaged(Error::at_byte(
                            &path,
                            at,
                            format!("this frame has {atoms} atoms, the frames before it {}", self.index.atoms),
                        ));
                    }
                    self.index.offsets.push(at);
                    self.index.end = at + len;
                    found += 1;
                }
                Ok(Probe::Skip { len }) => {
                    self.index.end = at + len;
                    self.index.skipped += 1;
                }
                Ok(Probe::Incomplete) => break ScanEnd::Incomplete { at, bytes: file_len - at },
                Err(e) => break ScanEnd::Damaged(e),
            }
        };
        self.complete = !matches!(end, ScanEnd::Limit);
        self.tail_damaged = matches!(end, ScanEnd::Damaged(_));
        self.tail_warning = match &end {
            ScanEnd::Complete | ScanEnd::Limit => None,
            ScanEnd::Incomplete { at, bytes } => Some(format!(
                "incomplete frame at byte {at} ({bytes} bytes to the end of the file) ignored: {} ({})",
                super::CUT_OR_BEING_WRITTEN,
                path.display()
            )),
            ScanEnd::Damaged(e) => Some(format!("{e}: this frame and everything after it are ignored")),
        };
        end
    }

    /// Take the last indexed frame off the index (it proved damaged when read), with `warning` as
    /// the tail's: the frames before it stay.
    pub fn drop_last(&mut self, warning: String) {
        if let Some(at) = self.index.offsets.pop() {
            self.index.end = at;
            self.tail_warning = Some(warning);
            self.last_header = self.last_frame_header();
        }
    }

    /// Pick up frames appended since the last scan. Returns the frame count. A file replaced at its
    /// path is opened again, and one cut shorter than the frames indexed, or whose last indexed
    /// frame is no longer there (a restarted job writes it again from its start), is indexed again
    /// from its start: scanning on from the old end read the
    /// new frames from the middle of one. Frames of another atom count than before are an error,
    /// the index then empty.
    pub fn refresh(&mut self) -> Result<usize> {
        if let Some(e) = self.refusal.again(&self.file.path) {
            return Err(e);
        }
        self.refusal.clear();
        let replaced = self.file.replaced();
        if replaced {
            self.file = BinaryFile::open(&self.file.path)?;
        }
        let len = self.file.size()?;
        // the last frame indexed no longer where it was, as it was: the file was written again
        let probe = self.probe;
        let moved = self.index.offsets.last().is_some_and(|&at| {
            at >= len
                || !matches!(probe(&self.file, at, len), Ok(Probe::Frame { len: n, atoms })
                    if at + n <= self.index.end && atoms == self.index.atoms)
        }) || self.last_frame_header() != self.last_header;
        let atoms = self.index.atoms;
        if replaced || len < self.index.end || moved {
            self.index = super::index_cache::FrameIndex { atoms, ..Default::default() };
            self.restarts += 1;
        }
        self.scan(None, len);
        // frames of another system, whether found by the restart's scan or by a later one (a file
        // emptied by its job's restart, and its first new frames found at the next look: the scan
        // of an empty index takes their count)
        if self.index.atoms != atoms {
            let n = self.index.atoms;
            self.index = super::index_cache::FrameIndex { atoms, ..Default::default() };
            self.tail_warning = None;
            self.last_header = Vec::new();
            let what = format!("was written again, with frames of {n} atoms where it had {atoms}: open it again");
            return Err(self.refusal.refuse(&self.file.path, what));
        }
        self.last_header = self.last_frame_header();
        Ok(self.index.offsets.len())
    }

    /// The first [`HEADER_CHECK`] bytes of the last frame indexed, as many as the file holds (none
    /// without a frame).
    fn last_frame_header(&self) -> Vec<u8> {
        let Some(&at) = self.index.offsets.last() else { return Vec::new() };
        // no further than the frame itself: a tiny frame's next bytes are the frames appended after it
        let own = usize::try_from(self.index.end.saturating_sub(at)).unwrap_or(HEADER_CHECK);
        self.file.bytes_at(at, HEADER_CHECK.min(own))
    }

    /// Byte range of frame `i`: its start, and the start of what follows it.
    pub fn range(&self, i: usize) -> Result<(u64, u64)> {
        let start = *self.index.offsets.get(i).ok_or_else(|| {
            Error::in_file(
                self.file.path(),
                format!("frame {i} asked for, the file has {}", super::frame_count_words(self.index.offsets.len())),
            )
        })?;
        let next = self.index.offsets.get(i + 1).copied().unwrap_or(self.index.end);
        Ok((start, next))
    }
}
