//! Shared text machinery for every text reader (XYZ, PDB, GRO, LAMMPS dump): line splitting with
//! memchr and 1-based line numbers, fixed-column slicing, whitespace tokens, fast number parsing
//! (fast-float2) that refuses non-finite values, the index scanner, positioned frame reads, and
//! parsing the atom lines of a large frame in parallel.
//!
//! Nothing here may panic on any bytes, allocate per line, or allocate more than the file holds.

use std::fs::File;
use std::io::{BufRead, BufReader, Seek, SeekFrom};
use std::os::unix::fs::FileExt;
use std::path::{Path, PathBuf};

use rayon::prelude::*;

use super::{Error, Result};

/// Frames with more atom lines than this are parsed in parallel chunks.
pub const PARALLEL_LINES: usize = 65_536;

/// Where one frame lies in its file.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct FrameEntry {
    /// Byte offset of the frame's first line.
    pub offset: u64,
    /// Length of the frame in bytes.
    pub len: u64,
    /// 1-based line number of the frame's first line.
    pub line: u64,
}

/// Where a text reader's index scan starts: after `frames`, indexed before (at the start of the
/// file where there are none), so that following a growing file scans only its end.
#[derive(Debug, Clone, Default, PartialEq, Eq)]
pub struct Resume {
    /// The frames indexed before, kept as they are; the scan starts where the frame after the last
    /// of them did (`next`).
    pub frames: Vec<FrameEntry>,
    /// The atoms of each of those frames (0 where there are none).
    pub atoms: usize,
    /// The frame the scan starts at, as indexed before: it is indexed again.
    pub next: Option<FrameEntry>,
}

impl Resume {
    /// Byte offset and 1-based line number the scan starts at.
    pub fn start(&self) -> (u64, u64) {
        self.next.map_or((0, 1), |f| (f.offset, f.line))
    }
}

/// The lines of a buffer, each with its 1-based number, without the `\n` or `\r\n` terminator.
#[derive(Debug, Clone)]
pub struct Lines<'a> {
    rest: &'a [u8],
    next: u64,
}

impl<'a> Lines<'a> {
    /// Lines of `data`, the first numbered `first_line`.
    pub fn new(data: &'a [u8], first_line: u64) -> Self {
        Lines { rest: data, next: first_line }
    }

    /// What has not been returned yet.
    pub fn remainder(&self) -> &'a [u8] {
        self.rest
    }
}

impl<'a> Iterator for Lines<'a> {
    type Item = (u64, &'a [u8]);

    fn next(&mut self) -> Option<(u64, &'a [u8])> {
        if self.rest.is_empty() {
            return None;
        }
        let (line, rest) = match memchr::memchr(b'\n', self.rest) {
            Some(i) => {
                let (l, r) = self.rest.split_at(i);
                (l, r.get(1..).unwrap_or(&[]))
            }
            None => (self.rest, &[][..]),
        };
        self.rest = rest;
        let n = self.next;
        self.next += 1;
        Some((n, strip_cr(line)))
    }
}

fn strip_cr(line: &[u8]) -> &[u8] {
    line.strip_suffix(b"\r").unwrap_or(line)
}

/// Bytes `start..end` (0-based, end exclusive) of a line, clipped to the line: short lines give a
/// shorter or empty field, never a panic.
pub fn column(line: &[u8], start: usize, end: usize) -> &[u8] {
    let len = line.len();
    line.get(start.min(len)..end.min(len)).unwrap_or(&[])
}

/// A field trimmed of ASCII whitespace.
pub fn trim(field: &[u8]) -> &[u8] {
    field.trim_ascii()
}

/// A field as text, trimmed; non-UTF-8 bytes are replaced.
pub fn text(field: &[u8]) -> String {
    String::from_utf8_lossy(trim(field)).into_owned()
}

/// A field as a topology's [`Name`](super::Name), trimmed, invalid UTF-8 replaced: no allocation
/// for the names every format writes.
pub fn name(field: &[u8]) -> super::Name {
    super::Name::from_utf8_lossy(trim(field))
}

/// The whitespace-separated tokens of a line.
pub fn tokens(line: &[u8]) -> Tokens<'_> {
    Tokens { rest: line }
}

/// Iterator over whitespace-separated tokens; see [`tokens`].
#[derive(Debug, Clone)]
pub struct Tokens<'a> {
    rest: &'a [u8],
}

impl<'a> Iterator for Tokens<'a> {
    type Item = &'a [u8];

    fn next(&mut self) -> Option<&'a [u8]> {
        let start = self.rest.iter().position(|b| !b.is_ascii_whitespace())?;
        let rest = self.rest.get(start..).unwrap_or(&[]);
        let end = rest.iter().position(u8::is_ascii_whitespace).unwrap_or(rest.len());
        let (tok, after) = rest.split_at(end);
        self.rest = after;
        Some(tok)
    }
}

/// Parse a finite `f32` (surrounding whitespace allowed); `None` for anything else, NaN and infinities included.
pub fn parse_f32(field: &[u8]) -> Option<f32> {
    let t = trim(field);
    if t.is_empty() {
        return None;
    }
    fast_float2::parse::<f32, _>(t).ok().filter(|v| v.is_finite())
}

/// Parse a finite `f64` (surrounding whitespace allowed); `None` for anything else, NaN and infinities included.
pub fn parse_f64(field: &[u8]) -> Option<f64> {
    let t = trim(field);
    if t.is_empty() {
        return None;
    }
    fast_float2::parse::<f64, _>(t).ok().filter(|v| v.is_finite())
}

/// `v` as an `f32`, where it is one (`None` past ±3.4·10³⁸, where the cast gives an infinity).
pub fn finite_f32(v: f64) -> Option<f32> {
    Some(v as f32).filter(|x| x.is_finite())
}

/// Parse a decimal integer with optional sign (surrounding whitespace allowed); `None` on overflow or junk.
pub fn parse_int(field: &[u8]) -> Option<i64> {
    let t = trim(field);
    let (neg, digits) = match t.split_first() {
        Some((b'-', d)) => (true, d),
        Some((b'+', d)) => (false, d),
        _ => (false, t),
    };
    if digits.is_empty() {
        return None;
    }
    let mut v: i64 = 0;
    for &b in digits {
        if !b.is_ascii_digit() {
            return None;
        }
        v = v.checked_mul(10)?.checked_sub(i64::from(b - b'0'))?;
    }
    if neg { Some(v) } else { v.checked_neg() }
}

/// Parse a non-negative count.
pub fn parse_count(field: &[u8]) -> Option<usize> {
    parse_int(field).and_then(|v| usize::try_from(v).ok())
}

/// How a field looks in an error message: quoted, at most 24 characters.
pub fn shown(field: &[u8]) -> String {
    let s = String::from_utf8_lossy(trim(field));
    // a control character (an escape sequence, a NUL) is quoted as its escape, not sent to the
    // terminal, where it would clear the screen or set the window's title
    let mut out = String::new();
    for c in s.chars().take(24) {
        if c.is_control() { out.extend(c.escape_default()) } else { out.push(c) }
    }
    if s.chars().count() > 24 {
        out.push('…');
    }
    format!("\"{out}\"")
}

/// `v` as an error quotes it: as written up to a million, in exponent form past it (`1e30`, not
/// thirty-one digits).
pub fn number_text(v: f64) -> String {
    if v.abs() < 1e6 { format!("{v}") } else { format!("{v:e}") }
}

/// What a field that [`parse_f64`] refused is: "not a finite number" where it spells NaN or an
/// infinity (`nan`, `inf`, `1e999`), "not a number" where it spells none (`1,5`, `0x10`).
pub fn not_a_number(field: &[u8]) -> &'static str {
    match fast_float2::parse::<f64, _>(trim(field)) {
        Ok(v) if !v.is_finite() => "not a finite number",
        _ => "not a number",
    }
}

/// Parse three finite coordinates from three fields, or say which one is wrong: not a number, or
/// one past what a 32-bit float holds (`1e39` is finite, but no f32).
pub fn parse_xyz(fields: [&[u8]; 3]) -> std::result::Result<[f32; 3], String> {
    let mut out = [0.0f32; 3];
    for ((o, f), axis) in out.iter_mut().zip(fields).zip(["x", "y", "z"]) {
        *o = match parse_f32(f) {
            Some(v) => v,
            None if parse_f64(f).is_some() => {
                return Err(format!("{axis} coordinate does not fit a 32-bit float in Å: {}", shown(f)));
            }
            None => return Err(format!("{axis} coordinate is {}: {}", not_a_number(f), shown(f))),
        };
    }
    Ok(out)
}

/// Read the bytes of one indexed frame with a positioned read (no shared cursor).
pub fn read_entry(file: &File, path: &Path, entry: &FrameEntry) -> Result<Vec<u8>> {
    let len = usize::try_from(entry.len).map_err(|_| Error::at_line(path, entry.line, "frame too large"))?;
    let mut buf = vec![0u8; len];
    file.read_exact_at(&mut buf, entry.offset)
        .map_err(|e| Error::io(path, format!("cannot read the frame at line {}", entry.line), e))?;
    Ok(buf)
}

/// The UTF-8 byte-order mark, which a text file may start with.
pub const UTF8_BOM: &[u8] = b"\xEF\xBB\xBF";

/// A forward scanner over a file for building frame indexes: reads lines it must look at, skips
/// lines it need not parse by counting newlines with memchr.
pub struct Scanner {
    reader: BufReader<File>,
    buf: Vec<u8>,
    offset: u64,
    line: u64,
    len: u64,
}

impl Scanner {
    /// Open `path` for scanning from its start.
    pub fn open(path: &Path) -> Result<(Scanner, File)> {
        Self::open_at(path, &Resume::default())
    }

    /// Open `path` for scanning from where `from` says: the start of its frame after the frames it
    /// keeps (the file's start where it keeps none).
    pub fn open_at(path: &Path, from: &Resume) -> Result<(Scanner, File)> {
        let file = File::open(path).map_err(|e| Error::io(path, "cannot open", e))?;
        let len = file.metadata().map_err(|e| Error::io(path, "cannot stat", e))?.len();
        let mut scan = file.try_clone().map_err(|e| Error::io(path, "cannot open", e))?;
        let (offset, line) = from.start();
        if offset > 0 {
            scan.seek(SeekFrom::Start(offset)).map_err(|e| Error::io(path, "cannot read", e))?;
        }
        let mut reader = BufReader::with_capacity(1 << 20, scan);
        // a UTF-8 byte-order mark (as some Windows editors write) is not part of the first line
        let bom =
            offset == 0 && reader.fill_buf().map_err(|e| Error::io(path, "cannot read", e))?.starts_with(UTF8_BOM);
        let skip = if bom { UTF8_BOM.len() } else { 0 };
        reader.consume(skip);
        Ok((Scanner { reader, buf: Vec::new(), offset: offset + skip as u64, line, len }, file))
    }

    /// Length of the file in bytes.
    pub fn file_len(&self) -> u64 {
        self.len
    }

    /// Byte offset of the next line.
    pub fn offset(&self) -> u64 {
        self.offset
    }

    /// 1-based number of the next line.
    pub fn line(&self) -> u64 {
        self.line
    }

    /// Bytes not yet scanned.
    pub fn remaining(&self) -> u64 {
        self.len.saturating_sub(self.offset)
    }

    /// Whether the line [`Scanner::next_line`] gave last ended with a newline (not the end of a file
    /// whose last line is still being written, or has none).
    pub fn line_ended(&self) -> bool {
        self.buf.last() == Some(&b'\n')
    }

    /// The next line, without its terminator; `None` at the end of the file.
    pub fn next_line(&mut self, path: &Path) -> Result<Option<&[u8]>> {
        self.buf.clear();
        let n = self.reader.read_until(b'\n', &mut self.buf).map_err(|e| Error::io(path, "cannot read", e))?;
        if n == 0 {
            return Ok(None);
        }
        self.offset += n as u64;
        self.line += 1;
        let line = self.buf.strip_suffix(b"\n").unwrap_or(&self.buf);
        Ok(Some(strip_cr(line)))
    }

    /// Skip up to `count` lines without looking at them; returns how many were skipped (fewer at the
    /// end of the file; a last line without a newline counts).
    pub fn skip_lines(&mut self, path: &Path, count: u64) -> Result<u64> {
        let mut skipped = 0u64;
        let mut partial = false;
        while skipped < count {
            let chunk = self.reader.fill_buf().map_err(|e| Error::io(path, "cannot read", e))?;
            if chunk.is_empty() {
                if partial {
                    skipped += 1;
                    self.line += 1;
                }
                break;
            }
            let before = skipped;
            let mut consumed = chunk.len();
            for pos in memchr::memchr_iter(b'\n', chunk) {
                skipped += 1;
                if skipped == count {
                    consumed = pos + 1;
                    break;
                }
            }
            partial = consumed == chunk.len() && chunk.last() != Some(&b'\n');
            self.line += skipped - before;
            self.reader.consume(consumed);
            self.offset += consumed as u64;
        }
        Ok(skipped)
    }
}

/// The first `n` lines of `region`, with the newline that ends the last of them (all of it where
/// it has no more).
pub fn first_lines(region: &[u8], n: usize) -> &[u8] {
    if n == 0 {
        return &[];
    }
    match memchr::memchr_iter(b'\n', region).nth(n - 1) {
        Some(end) => region.get(..end + 1).unwrap_or(region),
        None => region,
    }
}

/// Parse every line of `region` (numbered from `first_line`) with `parse`, into `out`, in order.
///
/// Regions of more than [`PARALLEL_LINES`] expected lines are cut at line boundaries into chunks
/// parsed on the rayon pool. An error carries the 1-based number of the offending line.
pub fn parse_lines<T, F>(
    region: &[u8],
    first_line: u64,
    expected: usize,
    out: &mut Vec<T>,
    parse: F,
) -> std::result::Result<(), (u64, String)>
where
    T: Send,
    F: Fn(&[u8]) -> std::result::Result<T, String> + Sync,
{
    out.clear();
    if expected <= PARALLEL_LINES {
        out.reserve(expected);
        for (n, line) in Lines::new(region, first_line) {
            out.push(parse(line).map_err(|m| (n, m))?);
        }
        return Ok(());
    }
    let pieces = (rayon::current_num_threads() * 4).max(2);
    let target = region.len() / pieces + 1;
    let mut bounds = vec![0usize];
    let mut start = 0usize;
    while start < region.len() {
        let probe = start.saturating_add(target).min(region.len());
        let end = match region.get(probe..).and_then(|r| memchr::memchr(b'\n', r)) {
            Some(i) => probe + i + 1,
            None => region.len(),
        };
        bounds.push(end);
        start = end;
    }
    let chunks: Vec<&[u8]> =
        bounds.windows(2).filter_map(|w| region.get(w.first().copied()?..w.get(1).copied()?)).collect();
    let results: Vec<std::result::Result<Vec<T>, (usize, u64, String)>> = chunks
        .par_iter()
        .enumerate()
        .map(|(ci, chunk)| {
            let mut v = Vec::with_capacity(expected / pieces + 16);
            for (n, line) in Lines::new(chunk, 0) {
                v.push(parse(line).map_err(|m| (ci, n, m))?);
            }
            Ok(v)
        })
        .collect();
    out.reserve(expected);
    for r in results {
        match r {
            Ok(v) => out.extend(v),
            Err((ci, n, m)) => {
                let before = bounds.get(ci).copied().unwrap_or(0);
                let lines_before = memchr::memchr_iter(b'\n', region.get(..before).unwrap_or(&[])).count() as u64;
                return Err((first_line + lines_before + n, m));
            }
        }
    }
    Ok(())
}

/// What a frame (`what`: "frame", "model") of another atom count than the first is called.
pub fn other_count(what: &str, index: usize, count: usize, first: usize) -> String {
    format!(
        "{what} {index} has {count} atoms where the first has {first} (a trajectory is read as frames of one atom count)"
    )
}

/// Decide what a problem met while indexing means: an error when no complete frame precedes it, else
/// what stopped the scan, into `stopped` (the complete frames before it stay readable), with
/// whether the file `ended` there: the scan had read it to its end (a frame the file ends inside,
/// a count the rest of it cannot hold, a last line cut short), as opposed to a line that is wrong
/// with more of the file after it. [`stopped_at`] tells the two apart.
pub fn index_damage(
    path: &Path,
    complete: usize,
    stopped: &mut Option<(String, bool)>,
    line: u64,
    what: impl Into<String>,
    ended: bool,
) -> Result<()> {
    let what = what.into();
    if complete == 0 {
        return Err(Error::at_line(path, line, what));
    }
    let warning = format!(
        "{what} ({}:{line}); the {complete} complete frame{} before it {} kept",
        path.display(),
        if complete == 1 { "" } else { "s" },
        if complete == 1 { "is" } else { "are" }
    );
    *stopped = Some((warning, ended));
    Ok(())
}

/// What a scan that [`index_damage`] stopped (`stopped`) met, its warning put into `warnings`:
/// damage (returned: what the warning says of it) where the file goes on after the problem (a
/// line lost or put in, a frame of another atom count), as a binary reader finds a header that
/// lies; else a last frame the file ends inside, cut short or still being written, which a reader
/// following the file waits on (`None`). Frame sizes say nothing here: a frame may be longer than
/// the one before it (a title whose time grew, velocities or an extended comment that begin).
pub fn stopped_at(stopped: Option<(String, bool)>, warnings: &mut Vec<String>) -> Option<String> {
    let (stopped, ended) = stopped?;
    if ended {
        warnings.push(format!("{stopped}: {}", super::CUT_OR_BEING_WRITTEN));
        None
    } else {
        let damage = format!("{stopped}, and the file goes on after it: its frames end there (not a file cut short)");
        warnings.push(damage.clone());
        Some(damage)
    }
}

/// Why an atom count cannot be right, if the rest of the file (`remaining` bytes) could not hold that
/// many lines of at least `min_line_bytes` bytes: checked before anything is allocated for it.
pub fn count_too_large(count: usize, remaining: u64, min_line_bytes: u64) -> Option<String> {
    let most = remaining.saturating_add(1) / min_line_bytes.max(1);
    (count as u64 > most)
        .then(|| format!("the atom count {count} is more than the rest of the file ({remaining} bytes) could hold"))
}

/// The value of `key=` in a free-form title or comment line (`t= 10.0`, `step= 5`), as a token.
pub fn value_after<'a>(line: &'a [u8], key: &[u8]) -> Option<&'a [u8]> {
    let at = memchr::memmem::find(line, key)?;
    tokens(line.get(at + key.len()..)?).next()
}

/// What [`refresh`] needs of a text trajectory reader: to index its file again from the start, and
/// its index.
pub trait Reindex: Sized {
    /// Open and index `path` from its start.
    fn reopen(path: &Path) -> Result<Self>;
    /// Open `path` and index it from where `from` says, keeping its frames (and what this reader
    /// took from the file's start, such as a PDB's first `CRYST1`).
    fn resume(&self, path: &Path, from: Resume) -> Result<Self>;
    /// The reader's index.
    fn index_mut(&mut self) -> &mut Index;
    /// Whether the last frame was closed by the end of the file rather than by a mark of its own
    /// end (a PDB model without its ENDMDL or END yet), so that its writer may not be done with it.
    fn last_open(&self) -> bool {
        false
    }
}

/// What [`refresh`] keeps of a text file between refreshes.
#[derive(Debug, Default)]
pub struct Followed {
    /// Refreshes that found the file written again from its start (or replaced).
    pub restarts: u64,
    /// The file's length and modification time when a refresh last indexed it (none yet: 0).
    seen: (u64, Option<std::time::SystemTime>),
    /// The first bytes of the last frame when a refresh last indexed it (none yet: empty).
    check: Vec<u8>,
    /// The last refresh's refusal, kept while the file stays as it was.
    refusal: super::Refusal,
}

/// What every text reader keeps of its file: its path, the file open, the atoms per frame, the
/// frames indexed, what the index warns of, the damage that ended the frames early
/// ([`stopped_at`]), and what following the file saw ([`refresh`]).
#[derive(Debug)]
pub struct Index {
    /// The file's path, as it was opened.
    pub path: PathBuf,
    /// The file the frames are read from.
    pub file: File,
    /// Atoms per frame.
    pub atoms: usize,
    /// The frames indexed.
    pub frames: Vec<FrameEntry>,
    /// What the index warns of.
    pub warnings: Vec<String>,
    /// Damage that ended the frames early, not a file cut short.
    pub damaged: Option<String>,
    /// What following the file saw.
    pub followed: Followed,
}

impl Index {
    /// The index a scan of `path` (open as `file`) made, not yet followed.
    pub fn new(
        path: &Path,
        file: File,
        atoms: usize,
        frames: Vec<FrameEntry>,
        warnings: Vec<String>,
        damaged: Option<String>,
    ) -> Index {
        Index { path: path.to_path_buf(), file, atoms, frames, warnings, damaged, followed: Followed::default() }
    }

    /// Frame `index`'s entry and its bytes, read from the file: an error naming the file where
    /// there is no such frame, or where its bytes cannot be read.
    pub fn read(&self, index: usize) -> Result<(FrameEntry, Vec<u8>)> {
        let entry = *self.frames.get(index).ok_or_else(|| {
            Error::in_file(
                &self.path,
                format!("frame {index} does not exist ({})", super::frame_count_words(self.frames.len())),
            )
        })?;
        Ok((entry, read_entry(&self.file, &self.path, &entry)?))
    }
}

/// [`Reindex`] for a text reader whose field `index` is its [`Index`] and whose method
/// `index_from(&self, path, Resume)` resumes its scan (and, given `last_open`, whose field of that
/// name says [`Reindex::last_open`]).
macro_rules! reindex_by_index {
    ($reader:ty $(, $last_open:ident)?) => {
        impl $crate::io::text::Reindex for $reader {
            fn reopen(path: &std::path::Path) -> $crate::io::Result<Self> {
                Self::open(path)
            }
            fn resume(&self, path: &std::path::Path, from: $crate::io::text::Resume) -> $crate::io::Result<Self> {
                self.index_from(path, from)
            }
            fn index_mut(&mut self) -> &mut $crate::io::text::Index {
                &mut self.index
            }
            $(
                fn last_open(&self) -> bool {
                    self.$last_open
                }
            )?
        }
    };
}
pub(crate) use reindex_by_index;

/// The [`TrajectoryReader`](super::TrajectoryReader) methods a text reader that is [`Reindex`]
/// answers from its [`Index`] (its field `index`), inside its `TrajectoryReader` impl: the path,
/// the atom and frame counts, the warnings and damage, and following the file ([`refresh`]).
macro_rules! answered_by_index {
    () => {
        fn path(&self) -> &std::path::Path {
            &self.index.path
        }
        fn atom_count(&self) -> usize {
            self.index.atoms
        }
        fn frame_count(&self) -> usize {
            self.index.frames.len()
        }
        fn warnings(&self) -> &[String] {
            &self.index.warnings
        }
        fn damaged_tail(&self) -> Option<&str> {
            self.index.damaged.as_deref()
        }
        fn refresh(&mut self) -> $crate::io::Result<usize> {
            let path = self.index.path.clone();
            $crate::io::text::refresh(self, &path)
        }
        fn restarts(&self) -> u64 {
            self.index.followed.restarts
        }
        fn hold_unfinished_last_frame(&mut self) -> bool {
            $crate::io::text::hold_unfinished(self)
        }
    };
}
pub(crate) use answered_by_index;

/// How many bytes of the last frame [`refresh`] compares.
const FRAME_CHECK: u64 = 128;

/// The first [`FRAME_CHECK`] bytes of `frame` (no more than it holds) as `file` holds them now.
fn frame_check(file: &File, frame: Option<&FrameEntry>) -> Vec<u8> {
    let Some(f) = frame else { return Vec::new() };
    let mut head = vec![0u8; FRAME_CHECK.min(f.len) as usize];
    let n = file.read_at(&mut head, f.offset).unwrap_or(0);
    head.truncate(n);
    head
}

/// Follow a text trajectory still being written: the file indexed again from the start of its last
/// frame, which is indexed again (a file as long and as old as at the last refresh is not scanned).
/// The frames before it are kept; where the last frame is no longer as it was (its place, length,
/// line or first bytes), or the file was cut shorter or replaced at its path (a restarted job), the
/// whole file is indexed again from its start, and that counts as a restart where its frames
/// differ, its frames from then on another file's. A new last frame whose last line has no newline yet, or
/// that only the end of the file closed (a PDB model before its ENDMDL), is left for a later
/// refresh: its writer may be in the middle of it (`-3` of `-30.374`). A file with no whole frame
/// (empty, or its first frame being written again) holds none. Returns the frame count.
pub fn refresh<R: Reindex>(me: &mut R, path: &Path) -> Result<usize> {
    use std::os::unix::fs::MetadataExt;
    if let Some(e) = me.index_mut().followed.refusal.again(path) {
        return Err(e);
    }
    me.index_mut().followed.refusal.clear();
    let meta = match std::fs::metadata(path) {
        Ok(meta) => meta,
        // deleted (a job cleaning up, or about to write it anew): the frames read stay readable
        // through the file held open, as an XTC's do, until a file comes back at the path
        Err(e) if e.kind() == std::io::ErrorKind::NotFound => return Ok(me.index_mut().frames.len()),
        Err(e) => return Err(Error::io(path, "cannot look at", e)),
    };
    let stamp = (meta.len(), meta.modified().ok());
    let (old_frames, atoms, restarts, replaced, rewritten) = {
        let p = me.index_mut();
        let identity = p.file.metadata().map(|m| (m.dev(), m.ino())).ok();
        let replaced = identity.is_some_and(|id| id != (meta.dev(), meta.ino()));
        // the same file as long and as old as at the last refresh: nothing to scan again
        if !replaced && p.followed.seen == stamp && stamp.1.is_some() {
            return Ok(p.frames.len());
        }
        // the last frame's first bytes changed: written again in place, perhaps as long
        let rewritten = !p.followed.check.is_empty() && frame_check(&p.file, p.frames.last()) != p.followed.check;
        (p.frames.clone(), p.atoms, p.followed.restarts, replaced, rewritten)
    };
    let indexed_end = old_frames.last().map_or(0, |f| f.offset + f.len);
    // the scan resumed at the last frame, which must come out as it was; else from the start
    let resumed = match old_frames.split_last() {
        Some((&last, kept)) if !replaced && !rewritten && meta.len() >= indexed_end => me
            .resume(path, Resume { frames: kept.to_vec(), atoms, next: Some(last) })
            .ok()
            .and_then(|mut fresh| (fresh.index_mut().frames.get(kept.len()) == Some(&last)).then_some(fresh)),
        _ => None,
    };
    let fresh = match meta.len() {
        0 => None,
        _ if resumed.is_some() => resumed,
        _ => match R::reopen(path) {
            Ok(fresh) => Some(fresh),
            // cut shorter and not yet a whole frame again (a job writing it from its start), or no
            // frame held since: its first frame is still being written
            Err(_) if replaced || rewritten || meta.len() < indexed_end || old_frames.is_empty() => None,
            Err(e) => return Err(e),
        },
    };
    let Some(mut fresh) = fresh else {
        forget_frames(me);
        return Ok(0);
    };
    let open_end = fresh.last_open();
    let f = fresh.index_mut();
    // (no frame held, none is lost: a file that came back after one of no frame, or none, is no
    // restart again; it was counted as its frames were dropped)
    let restarted = !old_frames.is_empty()
        && (replaced
            || rewritten
            || f.frames.len() < old_frames.len()
            || old_frames.iter().zip(f.frames.iter()).any(|(a, b)| a != b));
    if (restarted || f.frames.len() > old_frames.len()) && last_frame_unfinished(f, open_end) {
        f.frames.pop();
    }
    if f.frames.is_empty() {
        forget_frames(me);
        return Ok(0);
    }
    if f.atoms != atoms {
        let what = format!("was written again, with frames of {} atoms where it had {atoms}: open it again", f.atoms);
        forget_frames(me);
        return Err(me.index_mut().followed.refusal.refuse(path, what));
    }
    f.followed = Followed {
        restarts: restarts + u64::from(restarted),
        seen: stamp,
        check: frame_check(&f.file, f.frames.last()),
        refusal: Default::default(),
    };
    let n = f.frames.len();
    *me = fresh;
    Ok(n)
}

/// Whether `index`'s last frame may still be being written: its last line not ended (read now,
/// its own last byte: the writer may have added to it since the file was measured), or the frame
/// closed only by the end of the file (`open_end`: a PDB model before its ENDMDL).
fn last_frame_unfinished(index: &Index, open_end: bool) -> bool {
    let Some(&last) = index.frames.last() else { return false };
    let mut end = [0u8; 1];
    let read = last.len > 0 && index.file.read_at(&mut end, last.offset + last.len - 1).is_ok_and(|n| n == 1);
    open_end || !read || end[0] != b'\n'
}

/// For a file followed as it is written: leave out its last frame where it may be unfinished
/// ([`last_frame_unfinished`]), as [`refresh`] leaves out a new one, until a refresh finds it
/// whole. Opened as it stood, a followed XYZ whose last `-30.374` was written as far as `-3` drew
/// that atom at −3 Å, and the frame's bytes changed under it when the line was done: "written
/// again from its start?". Returns whether a frame was left out.
pub fn hold_unfinished<R: Reindex>(me: &mut R) -> bool {
    let open_end = me.last_open();
    let index = me.index_mut();
    if !last_frame_unfinished(index, open_end) {
        return false;
    }
    index.frames.pop();
    index.followed.seen = (0, None);
    index.followed.check = frame_check(&index.file, index.frames.last());
    true
}

/// No frame left to read (the file cut, or holding another system): a restart where there were
/// frames.
fn forget_frames<R: Reindex>(me: &mut R) {
    let p = me.index_mut();
    if !p.frames.is_empty() {
        p.followed.restarts += 1;
        p.frames.clear();
    }
    p.followed.seen = (0, None);
    p.followed.check.clear();
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A coordinate past f32's range is said to be so, not "not a finite number" (`1e39` is one).
    #[test]
    fn a_coordinate_past_f32_is_told_apart_from_no_number() {
        let e = parse_xyz([b"1", b"1e39", b"2"]).unwrap_err();
        assert!(e.starts_with("y coordinate does not fit a 32-bit float in Å"), "{e}");
        let e = parse_xyz([b"1", b"2", b"nan"]).unwrap_err();
        assert!(e.starts_with("z coordinate is not a finite number"), "{e}");
        assert_eq!(parse_xyz([b"1", b"-3.4e38", b"2"]), Ok([1.0, -3.4e38, 2.0]));
        // and what spells no number at all is said to be none
        for junk in [&b"1,5"[..], b"0x10", b"1_0", b"\x1b"] {
            let e = parse_xyz([b"1", junk, b"2"]).unwrap_err();
            assert!(e.starts_with("y coordinate is not a number: "), "{e}");
        }
        assert!(parse_xyz([b"-inf", b"0", b"0"]).unwrap_err().starts_with("x coordinate is not a finite number"));
    }

    /// Bytes of the file quoted in an error reach the terminal escaped: an escape sequence would
    /// clear the screen or set its title, a NUL would cut the line in some terminals.
    #[test]
    fn control_characters_are_quoted_escaped() {
        assert_eq!(shown(b"\x1b[2J\x1b]0;TITLE\x07"), r#""\u{1b}[2J\u{1b}]0;TITLE\u{7}""#);
        assert_eq!(shown(b"0\x00456"), r#""0\u{0}456""#);
        assert_eq!(shown("Å-é".as_bytes()), "\"Å-é\"");
    }

    #[test]
    fn lines_are_numbered_and_stripped() {
        let v: Vec<_> = Lines::new(b"a\r\nbb\n\nc", 1).collect();
        assert_eq!(v, vec![(1, &b"a"[..]), (2, &b"bb"[..]), (3, &b""[..]), (4, &b"c"[..])]);
    }

    #[test]
    fn columns_tolerate_short_lines_and_non_ascii() {
        assert_eq!(column(b"abc", 1, 10), b"bc");
        assert_eq!(column(b"abc", 5, 10), b"");
        assert_eq!(column(b"abc", 2, 1), b"");
        assert_eq!(column("é€ü".as_bytes(), 1, 4).len(), 3);
    }

    #[test]
    fn numbers_parse_and_refuse_non_finite() {
        assert_eq!(parse_f32(b"  1.5 "), Some(1.5));
        assert_eq!(parse_f64(b"-2e3"), Some(-2000.0));
        assert_eq!(parse_f32(b"nan"), None);
        assert_eq!(parse_f32(b"inf"), None);
        assert_eq!(parse_f32(b"1e39"), None);
        assert_eq!(parse_f32(b"1.0x"), None);
        assert_eq!(parse_f32(b""), None);
        assert_eq!(finite_f32(-2.5), Some(-2.5));
        assert_eq!((finite_f32(1e39), finite_f32(-1e39), finite_f32(f64::NAN)), (None, None, None));
        assert_eq!(parse_int(b" -42"), Some(-42));
        assert_eq!(parse_int(b"9223372036854775808"), None);
        assert_eq!(parse_int(b"-9223372036854775808"), Some(i64::MIN));
        assert_eq!(parse_int(b"4a"), None);
        assert_eq!(parse_count(b"-1"), None);
    }

    #[test]
    fn tokens_split_on_whitespace() {
        let v: Vec<_> = tokens(b"  H\t1.0  2 ").collect();
        assert_eq!(v, vec![&b"H"[..], b"1.0", b"2"]);
        assert_eq!(value_after(b"Generated t=  12.5 step= 3", b"t="), Some(&b"12.5"[..]));
    }

    #[test]
    fn parallel_and_sequential_parsing_agree() {
        let mut text = Vec::new();
        for i in 0..(PARALLEL_LINES + 1000) {
            text.extend_from_slice(format!("{i}\n").as_bytes());
        }
        let parse = |l: &[u8]| parse_int(l).ok_or_else(|| "bad".to_string());
        let mut par = Vec::new();
        parse_lines(&text, 1, PARALLEL_LINES + 1000, &mut par, parse).unwrap();
        let mut seq = Vec::new();
        parse_lines(&text, 1, 10, &mut seq, parse).unwrap();
        assert_eq!(par, seq);
        assert_eq!(par.len(), PARALLEL_LINES + 1000);
        text.extend_from_slice(b"x\n");
        let err = parse_lines(&text, 3, PARALLEL_LINES + 1001, &mut par, parse).unwrap_err();
        assert_eq!(err.0, 3 + PARALLEL_LINES as u64 + 1000);
    }
}
