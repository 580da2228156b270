//! CHARMM / NAMD / X-PLOR DCD trajectories: a reader (little or big endian, with or without unit
//! cell, CHARMM or X-PLOR header) and a CHARMM little-endian writer. DCD stores Å; times are
//! converted from AKMA units to ps.
//!
//! Layout (Fortran unformatted records, each framed by its byte length as a 32-bit marker): a header
//! record `"CORD"` + 20 control integers (0: NSET, 1: ISTART, 2: NSAVC, 8: NAMNF fixed atoms, 9:
//! DELTA, 10: has unit cell, 11: 4th dimension, 19: CHARMM version), a title record, an atom-count
//! record, then per frame an optional unit-cell record of 6 doubles (A, cos γ, B, cos β, cos α, C —
//! or the angles in degrees, as NAMD 2.5 wrote them; told apart as VMD's dcdplugin does) and one record
//! each of X, Y and Z as 32-bit floats (and a 4th dimension, skipped). Every frame has the same size, so
//! the frame count comes from the file size: opening reads the header, the first frame's record
//! markers, and the markers of the last frames, walking back from the end past any that are not a
//! frame's (rubbish appended, a frame cut short), which are left out and told.
//!
//! Refused, with a message saying so: fixed atoms (NAMNF > 0, which makes frames after the first
//! shorter), 64-bit record markers, and header counts the file cannot hold — all before any
//! allocation. `read_frame` takes `&self`: one positioned read of the whole frame, then a conversion of
//! the raw floats, so frames decode in parallel near memory speed. Never panics on file data.

use std::fs::File;
use std::io::{BufWriter, Write};
use std::os::unix::fs::FileExt;
use std::path::{Path, PathBuf};

use super::binary::{
    BinaryFile, Bytes, Endian, SUSPECT_MAGNITUDE, check_finite, lengths_cosines, size_positions, with_scratch,
};
use super::{Error, Format, Frame, Result, TrajectoryReader, cell_from_lengths_angles};

/// One AKMA time unit in ps.
const AKMA_PS: f64 = 0.048_888_21;

/// An opened DCD file.
#[derive(Debug)]
pub struct DcdReader {
    file: BinaryFile,
    endian: Endian,
    atoms: usize,
    has_cell: bool,
    /// Offset of the first frame.
    first: u64,
    /// Bytes of every frame.
    frame_len: u64,
    frames: usize,
    nset: i64,
    istart: i64,
    nsavc: i64,
    /// Time step in AKMA units.
    delta: f64,
    header_warnings: Vec<String>,
    warnings: Vec<String>,
    /// Refreshes that found the file written again from its start or replaced.
    restarts: u64,
    /// The first bytes of the last frame counted (its cell and first coordinates), as a refresh
    /// checks them: a file written again with as many frames has the same size.
    last_bytes: Vec<u8>,
    /// The last refresh's refusal, kept while the file stays as it was.
    refusal: super::Refusal,
    /// Bytes at the end that the size counted as frames but whose record markers are no frame's
    /// (rubbish appended): what was said of them ([`TrajectoryReader::damaged_tail`]).
    damage: Option<String>,
}

/// How many bytes of the last frame [`DcdReader`]'s refresh compares.
const FRAME_CHECK: usize = 128;

/// Read Fortran record `at`: its start marker, and where its payload starts; checks the end marker.
fn record(file: &BinaryFile, endian: Endian, at: u64, file_len: u64, what: &str) -> Result<(u64, u64)> {
    let path = file.path();
    let mut m = [0u8; 4];
    if at + 4 > file_len {
        return Err(Error::at_byte(path, at, format!("the file ends before the {what} record")));
    }
    file.read_exact_at(&mut m, at)?;
    let len = endian.i32(m);
    let Ok(len) = u64::try_from(len) else {
        return Err(Error::at_byte(path, at, format!("negative {what} record length {len}")));
    };
    if at + 8 + len > file_len {
        return Err(Error::at_byte(
            path,
            at,
            format!("the {what} record claims {len} bytes, more than the file holds ({file_len} bytes)"),
        ));
    }
    file.read_exact_at(&mut m, at + 4 + len)?;
    if endian.i32(m) as i64 != len as i64 {
        return Err(Error::at_byte(
            path,
            at + 4 + len,
            format!("the {what} record ends with length {} instead of {len}", endian.i32(m)),
        ));
    }
    Ok((len, at + 4))
}

impl DcdReader {
    /// Open the file and read its header.
    pub fn open(path: &Path) -> Result<Self> {
        let file = BinaryFile::open(path)?;
        let file_len = file.size()?;
        if file_len == 0 {
            return Err(Error::in_file(path, "the file is empty"));
        }
        let mut head = [0u8; 92];
        if file_len < 92 {
            return Err(Error::at_byte(path, 0, format!("too short for a DCD header ({file_len} bytes)")));
        }
        file.read_exact_at(&mut head, 0)?;
        let endian = if head.get(8..12) == Some(b"CORD") {
            return Err(Error::at_byte(path, 0, "DCD files with 64-bit record markers are not supported"));
        } else if head.starts_with(&84i32.to_le_bytes()) {
            Endian::Little
        } else if head.starts_with(&84i32.to_be_bytes()) {
            Endian::Big
        } else {
            return Err(Error::at_byte(path, 0, "not a DCD file: the first record is not an 84-byte header"));
        };
        if head.get(4..8) != Some(b"CORD") {
            return Err(Error::at_byte(path, 4, "not a coordinate DCD file: no \"CORD\" after the first marker"));
        }
        let (_, at) = record(&file, endian, 0, file_len, "header")?;
        let mut r = Bytes::new(head.get(8..88).unwrap_or_default(), endian);
        let mut icntrl = [0i32; 20];
        for v in &mut icntrl {
            *v = r.i32().unwrap_or(0);
        }
        let _ = at;
        let [nset, istart, nsavc, _, _, _, _, _, namnf, _, cell_flag, four_d, .., version] = icntrl;
        let charmm = version != 0;
        let delta = if charmm {
            f64::from(endian.f32(head.get(44..48).and_then(|b| b.try_into().ok()).unwrap_or_default()))
        } else {
            endian.f64(head.get(44..52).and_then(|b| b.try_into().ok()).unwrap_or_default())
        };
        if namnf != 0 {
            return Err(Error::at_byte(
                path,
                40,
                format!("DCD files with fixed atoms (NAMNF = {namnf}) are not supported"),
            ));
        }
        let has_cell = charmm && cell_flag != 0;
        let four_d = charmm && four_d != 0;

        let (title_len, _) = record(&file, endian, 92, file_len, "title")?;
        let atoms_at = 92 + 8 + title_len;
        let (alen, apos) = record(&file, endian, atoms_at, file_len, "atom count")?;
        if alen != 4 {
            return Err(Error::at_byte(path, atoms_at, format!("the atom-count record is {alen} bytes, not 4")));
        }
        let mut m = [0u8; 4];
        file.read_exact_at(&mut m, apos)?;
        let natoms = endian.i32(m);
        if natoms <= 0 {
            return Err(Error::at_byte(path, apos, format!("invalid atom count {natoms}")));
        }
        let atoms = natoms as u64;
        let first = atoms_at + 12;
        let coord = 8 + 4 * atoms;
        let frame_len = if has_cell { 56 } else { 0 } + coord * if four_d { 4 } else { 3 };
        let body = file_len - first;
        if body > 0 && frame_len > body {
            return Err(Error::at_byte(
                path,
                apos,
                format!("{atoms} atoms need {frame_len} bytes a frame, but the file holds only {body} bytes of frames"),
            ));
        }
        // The first frame's records must be where this header says they are.
        if body > 0 {
            let x_at = first + if has_cell { 56 } else { 0 };
            if has_cell {
                file.read_exact_at(&mut m, first)?;
                if endian.i32(m) != 48 {
                    return Err(Error::at_byte(
                        path,
                        first,
                        format!("the unit-cell record has length {}, not 48", endian.i32(m)),
                    ));
                }
            }
            file.read_exact_at(&mut m, x_at)?;
            if i64::from(endian.i32(m)) != 4 * atoms as i64 {
                return Err(Error::at_byte(
                    path,
                    x_at,
                    format!("the X record has length {}, not 4 × {atoms} atoms", endian.i32(m)),
                ));
            }
        }
        let mut header_warnings = Vec::new();
        if body == 0 {
            header_warnings.push(format!("{} holds no frame", path.display()));
        }
        let mut me = DcdReader {
            file,
            endian,
            atoms: atoms as usize,
            has_cell,
            first,
            frame_len,
            frames: 0,
            nset: i64::from(nset),
            istart: i64::from(istart),
            nsavc: i64::from(nsavc),
            delta,
            header_warnings,
            warnings: Vec::new(),
            restarts: 0,
            last_bytes: Vec::new(),
            refusal: Default::default(),
            damage: None,
        };
        me.count(file_len);
        // rubbish appended is counted by the size: the frames from the end whose record markers
        // are not a frame's are none (no magic number says so; the markers of each take 6–8 reads)
        let mut whole = me.frames;
        while whole > 0 && !me.frame_markers_hold(whole - 1) {
            whole -= 1;
        }
        me.cut_frames_at(whole);
        me.last_bytes = me.last_frame_bytes();
        Ok(me)
    }

    /// Whether frame `k`'s record markers are where and what the header says: 48 around its unit
    /// cell, 4 × the atoms around each coordinate record.
    fn frame_markers_hold(&self, k: usize) -> bool {
        let at = self.first + k as u64 * self.frame_len;
        let coordinates = 4 * self.atoms as u64;
        let cell = if self.has_cell { 56 } else { 0 };
        let records = (self.frame_len - cell) / (8 + coordinates);
        let mut marks = Vec::with_capacity(2 + 2 * records as usize);
        if self.has_cell {
            marks.extend([(at, 48), (at + 52, 48)]);
        }
        for r in 0..records {
            let start = at + cell + r * (8 + coordinates);
            marks.extend([(start, coordinates), (start + 4 + coordinates, coordinates)]);
        }
        marks.into_iter().all(|(offset, want)| {
            let mut m = [0u8; 4];
            self.file.read_exact_at(&mut m, offset).is_ok() && u64::try_from(self.endian.i32(m)).ok() == Some(want)
        })
    }

    /// Keep the first `whole` frames where more were counted: the next is damage, said as the
    /// other readers say it, and a followed file goes no further there.
    fn cut_frames_at(&mut self, whole: usize) {
        if whole >= self.frames {
            return;
        }
        let at = self.first + whole as u64 * self.frame_len;
        let e = Error::at_byte(
            self.file.path(),
            at,
            format!("no frame of this file: its record markers are not those of {} atoms", self.atoms),
        );
        let said = format!("{e}: this frame and everything after it are ignored");
        let counted = self.nset_warning();
        self.warnings.retain(|w| Some(w) != counted.as_ref());
        self.frames = whole;
        self.warnings.extend(self.nset_warning());
        self.warnings.push(said.clone());
        self.damage = Some(said);
    }

    fn count(&mut self, file_len: u64) {
        let body = file_len.saturating_sub(self.first);
        self.frames = (body / self.frame_len) as usize;
        let tail = body % self.frame_len;
        self.warnings = self.header_warnings.clone();
        let path = self.file.path().display();
        if tail > 0 {
            let at = self.first + self.frames as u64 * self.frame_len;
            self.warnings.push(format!(
                "incomplete frame at byte {at} ({tail} of {} bytes) ignored: {} ({path})",
                self.frame_len,
                super::CUT_OR_BEING_WRITTEN
            ));
        }
        self.warnings.extend(self.nset_warning());
    }

    /// What to say where the header's frame count is not the frames counted.
    fn nset_warning(&self) -> Option<String> {
        (self.nset > 0 && self.nset != self.frames as i64).then(|| {
            let path = self.file.path().display();
            format!("the header says {} frames, the file holds {} complete frames ({path})", self.nset, self.frames)
        })
    }

    /// Whether frames carry a unit cell.
    pub fn has_cell(&self) -> bool {
        self.has_cell
    }

    /// Byte order of the file.
    pub fn endian(&self) -> Endian {
        self.endian
    }

    fn decode(&self, at: u64, raw: &[u8], out: &mut Frame) -> Result<()> {
        let n = self.atoms;
        let mut r = Bytes::new(raw, self.endian);
        out.cell = if self.has_cell { self.decode_cell(at, &mut r)? } else { None };
        size_positions(&mut out.positions, n);
        let mut magnitude = 0;
        for (k, what) in ["X", "Y", "Z"].into_iter().enumerate() {
            self.marker(&mut r, at, 4 * n as u64, what)?;
            let bytes = r.take(4 * n).unwrap_or_default();
            magnitude = magnitude.max(fill_axis(self.endian, &mut out.positions, k, bytes));
            self.marker(&mut r, at, 4 * n as u64, what)?;
        }
        check_finite(self.file.path(), at, magnitude >= SUSPECT_MAGNITUDE, &out.positions)
    }

    /// The first `atoms` atoms (fewer than the file has) of the frame at byte `at`, with its cell:
    /// the unit-cell record and, of each of the X, Y and Z records, its leading length marker and
    /// its first `atoms` values, in at most four positioned reads. The rest of the frame is not
    /// read, so damage there does not stop these atoms.
    fn read_prefix(&self, at: u64, atoms: usize, out: &mut Frame) -> Result<()> {
        let cell_len = if self.has_cell { 56 } else { 0 };
        let record = 4 * self.atoms as u64 + 8;
        let part = 4 + 4 * atoms;
        with_scratch(cell_len + 3 * part, |raw| {
            let (cell, axes) = raw.split_at_mut(cell_len);
            if self.has_cell {
                self.file.read_exact_at(cell, at)?;
            }
            let axis_at = |k: usize| at + cell_len as u64 + k as u64 * record;
            for (k, chunk) in axes.chunks_exact_mut(part).enumerate() {
                self.file.read_exact_at(chunk, axis_at(k))?;
            }
            out.cell = if self.has_cell { self.decode_cell(at, &mut Bytes::new(cell, self.endian))? } else { None };
            size_positions(&mut out.positions, atoms);
            let mut magnitude = 0;
            for (k, (chunk, what)) in axes.chunks_exact(part).zip(["X", "Y", "Z"]).enumerate() {
                let mut r = Bytes::new(chunk, self.endian);
                self.marker(&mut r, axis_at(k), 4 * self.atoms as u64, what)?;
                let bytes = r.take(4 * atoms).unwrap_or_default();
                magnitude = magnitude.max(fill_axis(self.endian, &mut out.positions, k, bytes));
            }
            check_finite(self.file.path(), at, magnitude >= SUSPECT_MAGNITUDE, &out.positions)
        })
    }

    /// Read a record's length marker at `r` (whose start is byte `base` of the file): an error
    /// naming its byte unless it is `want`.
    fn marker(&self, r: &mut Bytes, base: u64, want: u64, what: &str) -> Result<()> {
        let pos = r.pos() as u64;
        let got = r.i32().unwrap_or(-1);
        if i64::from(got) != want as i64 {
            return Err(Error::at_byte(
                self.file.path(),
                base + pos,
                format!("the {what} record has length {got}, not {want}"),
            ));
        }
        Ok(())
    }

    /// The unit-cell record at `r` (whose start is byte `base` of the file), framed by its markers;
    /// `None` where its three lengths are 0 (a writer's record of no cell). Lengths and angles no
    /// cell has (a negative length, a cosine past 1, angles no three vectors make, a length past
    /// f32's range) are an error of the frame, as a NaN is: damage, not a frame without a cell.
    fn decode_cell(&self, base: u64, r: &mut Bytes) -> Result<Option<super::Cell>> {
        self.marker(r, base, 48, "unit-cell")?;
        let mut u = [0f64; 6];
        for v in &mut u {
            *v = r.f64().unwrap_or(0.0);
        }
        self.marker(r, base, 48, "unit-cell")?;
        // (the six values after the record's length marker)
        super::binary::check_finite_box(self.file.path(), base + 4, u)?;
        let [a, g, b, be, al, c] = u;
        let cosines = [g, be, al].iter().all(|x| (-1.0..=1.0).contains(x));
        let angle = |x: f64| if cosines { 90.0 - x.asin().to_degrees() } else { x };
        if [a, b, c] == [0.0; 3] {
            return Ok(None);
        }
        match cell_from_lengths_angles(a, b, c, angle(al), angle(be), angle(g)) {
            Some(cell) => Ok(Some(cell)),
            None => Err(Error::at_byte(self.file.path(), base + 4, {
                let n = super::text::number_text;
                format!(
                    "the unit cell (a {}, b {}, c {} Å, {} {}, {}, {}) is no cell: a length not positive or past \
                         a 32-bit float, or angles no three vectors make",
                    n(a),
                    n(b),
                    n(c),
                    if cosines { "cosines of α, β, γ" } else { "α, β, γ" },
                    n(al),
                    n(be),
                    n(g)
                )
            })),
        }
    }

    /// Step and time of frame `index` (from the header's ISTART, NSAVC and DELTA).
    fn stamp(&self, index: usize, frame: &mut Frame) {
        let step = self.istart + index as i64 * self.nsavc;
        frame.step = (self.nsavc > 0).then_some(step);
        frame.time = (self.nsavc > 0 && self.delta.is_finite() && self.delta != 0.0)
            .then_some(step as f64 * self.delta * AKMA_PS);
    }

    /// The first [`FRAME_CHECK`] bytes of the last frame counted (no more than the frame), as the
    /// file holds them now.
    fn last_frame_bytes(&self) -> Vec<u8> {
        let Some(last) = self.frames.checked_sub(1) else { return Vec::new() };
        let own = usize::try_from(self.frame_len).unwrap_or(FRAME_CHECK);
        self.file.bytes_at(self.first + last as u64 * self.frame_len, FRAME_CHECK.min(own))
    }

    /// An error unless frame `index` exists; the byte it starts at.
    fn frame_start(&self, index: usize) -> Result<u64> {
        if index >= self.frames {
            return Err(Error::in_file(
                self.file.path(),
                format!("frame {index} asked for, the file has {}", super::frame_count_words(self.frames)),
            ));
        }
        Ok(self.first + index as u64 * self.frame_len)
    }
}

/// Coordinate `k` (0: x, 1: y, 2: z) of `positions` from `bytes`, 32-bit floats in `endian` order
/// (as many as both hold); the largest magnitude bits (sign cleared) of those values.
fn fill_axis(endian: Endian, positions: &mut [[f32; 3]], k: usize, bytes: &[u8]) -> u32 {
    let word = |c: &[u8]| {
        <[u8; 4]>::try_from(c).map(|b| match endian {
            Endian::Little => u32::from_le_bytes(b),
            Endian::Big => u32::from_be_bytes(b),
        })
    };
    // the magnitude bits kept in the loop that spreads the values (its stores are what cost)
    let mut magnitude = 0;
    for (p, c) in positions.iter_mut().zip(bytes.chunks_exact(4)) {
        if let (Some(v), Ok(w)) = (p.get_mut(k), word(c)) {
            *v = f32::from_bits(w);
            magnitude = magnitude.max(w & 0x7fff_ffff);
        }
    }
    magnitude
}

impl TrajectoryReader for DcdReader {
    fn path(&self) -> &Path {
        self.file.path()
    }
    fn format(&self) -> Format {
        Format::Dcd
    }
    fn atom_count(&self) -> usize {
        self.atoms
    }
    fn frame_count(&self) -> usize {
        self.frames
    }
    fn read_frame(&self, index: usize, frame: &mut Frame) -> Result<()> {
        let at = self.frame_start(index)?;
        with_scratch(self.frame_len as usize, |raw| {
            self.file.read_exact_at(raw, at)?;
            self.decode(at, raw, frame)
        })?;
        self.stamp(index, frame);
        Ok(())
    }
    /// Only the first `atoms` atoms' values are read: the unit cell and the start of each
    /// coordinate record ([`DcdReader::read_frame`] where that is every atom).
    fn read_frame_atoms(&self, index: usize, atoms: usize, frame: &mut Frame) -> Result<()> {
        if atoms >= self.atoms {
            return self.read_frame(index, frame);
        }
        let at = self.frame_start(index)?;
        self.read_prefix(at, atoms, frame)?;
        self.stamp(index, frame);
        Ok(())
    }
    fn warnings(&self) -> &[String] {
        &self.warnings
    }
    fn restarts(&self) -> u64 {
        self.restarts
    }
    fn damaged_tail(&self) -> Option<&str> {
        self.damage.as_deref()
    }
    fn refresh(&mut self) -> Result<usize> {
        // the header read again (a running NAMD updates its frame count there, and a restarted
        // job writes it anew), and the frames counted from the size; a file replaced at its path,
        // cut shorter than the frames counted, or whose last frame changed, is another file's from
        // its first frame on
        let path = self.file.path().to_path_buf();
        if let Some(e) = self.refusal.again(&path) {
            return Err(e);
        }
        if std::fs::metadata(&path).is_err_and(|e| e.kind() == std::io::ErrorKind::NotFound) {
            // deleted: the frames read stay readable through the file held open (as XTC's and
            // TRR's do), until a file comes back at the path
            return Ok(self.frames);
        }
        self.refusal.clear();
        let len = self.file.size()?;
        let restarted = self.file.replaced()
            || len < self.first + self.frames as u64 * self.frame_len
            || self.last_frame_bytes() != self.last_bytes;
        // counted once: while a new header is still being written, there are no frames to lose
        if restarted && self.frames > 0 {
            self.restarts += 1;
            self.frames = 0;
            self.last_bytes.clear();
        }
        let counted = self.frames;
        match DcdReader::open(&path) {
            Ok(fresh) if fresh.atoms == self.atoms => {
                *self = DcdReader { restarts: self.restarts, ..fresh };
                // the frames new since the last look, each checked (rubbish followed by frames)
                if let Some(bad) = (counted..self.frames).find(|&k| !self.frame_markers_hold(k)) {
                    self.cut_frames_at(bad);
                    self.last_bytes = self.last_frame_bytes();
                }
                Ok(self.frames)
            }
            Ok(fresh) => {
                self.frames = 0;
                let what = format!(
                    "was written again, with frames of {} atoms where it had {}: open it again",
                    fresh.atoms, self.atoms
                );
                Err(self.refusal.refuse(&path, what))
            }
            // a header, or the first frame after it, still being written after a restart: no frame
            // yet (the old header's layout: one of another system is refused once it is whole)
            Err(_)
                if self.frames == 0
                    && std::fs::metadata(&path).is_ok_and(|m| m.len() < self.first + self.frame_len) =>
            {
                Ok(0)
            }
            Err(e) => Err(e),
        }
    }
}

/// Writes CHARMM little-endian DCD files, with or without a unit cell.
pub struct DcdWriter {
    out: BufWriter<File>,
    pub(super) path: PathBuf,
    atoms: usize,
    with_cell: bool,
    frames: i32,
    /// (step, time) of the first two frames, to write ISTART, NSAVC and DELTA.
    first: [Option<(i64, f64)>; 2],
    /// Every frame so far lies where ISTART + i × NSAVC puts it: steps that grow evenly. Where
    /// not, the frames are numbered 0, 1, 2, … with no time, so that no reader invents steps.
    even: bool,
    /// Every frame's time so far is its step × one time step (DELTA), as a reader makes it. Where
    /// not (times that do not grow with the steps, or a clock offset from the step count: a run
    /// started at 1000 ps from step 0), the header gives no time (DELTA 0), and says so.
    timed: bool,
    buf: Vec<u8>,
}

impl DcdWriter {
    /// Create (or truncate) `path` for frames of `atoms` atoms, with a unit cell per frame when
    /// `with_cell`.
    pub fn create(path: &Path, atoms: usize, with_cell: bool) -> Result<Self> {
        let n = i32::try_from(atoms)
            .ok()
            .filter(|&n| n > 0 && (n as u64) * 4 < i32::MAX as u64)
            .ok_or_else(|| Error::in_file(path, format!("{atoms} atoms cannot be written to a DCD file")))?;
        let file = File::create(path).map_err(|e| Error::io(path, "cannot create the file", e))?;
        let mut me = DcdWriter {
            out: BufWriter::with_capacity(1 << 20, file),
            path: path.to_path_buf(),
            atoms,
            with_cell,
            frames: 0,
            first: [None, None],
            even: true,
            timed: true,
            buf: Vec::new(),
        };
        let e = Endian::Little;
        let mut h = Vec::with_capacity(300);
        let int = |h: &mut Vec<u8>, v: i32| h.extend_from_slice(&e.i32_bytes(v));
        int(&mut h, 84);
        h.extend_from_slice(b"CORD");
        let mut icntrl = [0i32; 20];
        icntrl[1] = 0; // ISTART, NSAVC and DELTA are set by finish
        icntrl[2] = 1;
        icntrl[10] = i32::from(with_cell);
        icntrl[19] = 24;
        for v in icntrl {
            int(&mut h, v);
        }
        int(&mut h, 84);
        int(&mut h, 84);
        int(&mut h, 1);
        let mut title = [b' '; 80];
        let text = b"* written by atomcast";
        title.get_mut(..text.len()).unwrap_or_default().copy_from_slice(text);
        h.extend_from_slice(&title);
        int(&mut h, 84);
        int(&mut h, 4);
        int(&mut h, n);
        int(&mut h, 4);
        me.out.write_all(&h).map_err(|e| Error::io(path, "cannot write", e))?;
        Ok(me)
    }

    /// Append one frame (positions and cell in Å).
    pub fn write_frame(&mut self, frame: &Frame) -> Result<()> {
        let n = self.atoms;
        super::one_atom_count(&self.path, super::Format::Dcd, &mut Some(n), frame.positions.len())?;
        let (step, time) = (frame.step.unwrap_or(self.frames as i64), frame.time.unwrap_or(0.0));
        if let Some(slot) = self.first.iter_mut().find(|s| s.is_none()) {
            *slot = Some((step, time));
        }
        // frame i of steps s0 + i × (s1 − s0), growing, and times that step × one time step
        match self.first {
            [Some((s0, t0)), Some((s1, t1))] => {
                let i = i64::from(self.frames);
                if s1 <= s0 || step != s0.saturating_add(i.saturating_mul(s1 - s0)) {
                    self.even = false;
                }
                let delta = (t1 - t0) / (s1 - s0) as f64;
                // (well within a step: times stored as f32 are off by 10⁻⁷ of themselves)
                if (time - step as f64 * delta).abs() > 1e-3 * delta.abs() + 1e-6 * time.abs() {
                    self.timed = false;
                }
            }
            // one frame: its time is step × DELTA only where it has a step, or no time
            [Some((s0, t0)), None] if s0 == 0 && t0 != 0.0 => self.timed = false,
            _ => {}
        }
        let e = Endian::Little;
        let b = &mut self.buf;
        b.clear();
        b.reserve(56 + 3 * (8 + 4 * n));
        if self.with_cell {
            let ([a, bl, c], [ca, cb, cg]) = lengths_cosines(&frame.cell.unwrap_or_default());
            b.extend_from_slice(&e.i32_bytes(48));
            for v in [a, cg, bl, cb, ca, c] {
                b.extend_from_slice(&e.f64_bytes(v));
            }
            b.extend_from_slice(&e.i32_bytes(48));
        }
        let marker = e.i32_bytes(4 * n as i32);
        for k in 0..3 {
            b.extend_from_slice(&marker);
            for p in &frame.positions {
                b.extend_from_slice(&p.get(k).copied().unwrap_or(0.0).to_le_bytes());
            }
            b.extend_from_slice(&marker);
        }
        self.out.write_all(b).map_err(|e| Error::io(&self.path, "cannot write a frame to", e))?;
        self.frames += 1;
        Ok(())
    }

    /// Push the frames written so far to the file and bring the header's frame count, ISTART, NSAVC
    /// and DELTA up to date (as NAMD does while it runs); the writer stays open.
    pub fn flush(&mut self) -> Result<()> {
        self.out.flush().map_err(|e| Error::io(&self.path, "cannot write", e))?;
        self.patch_header(self.out.get_ref())
    }

    fn patch_header(&self, file: &File) -> Result<()> {
        let path = &self.path;
        let (istart, nsavc, delta) = match self.first {
            // frames whose steps do not grow evenly (a backward or uneven range of frames): numbered
            // 0, 1, 2, … with no time, as frames that come without steps are (NSAVC 0 would say
            // "no step" to atomcast, but CHARMM and NAMD never write it, and MDAnalysis divides by it)
            _ if !self.even => (0, 1, 0.0),
            [Some((s0, _)), Some((s1, _))] if !self.timed => (s0, s1 - s0, 0.0),
            [Some((s0, t0)), Some((s1, t1))] if s1 > s0 => {
                (s0, s1 - s0, ((t1 - t0) / (s1 - s0) as f64 / AKMA_PS) as f32)
            }
            // one frame: its own time, as step × DELTA, where it has a step (frames whose steps do
            // not grow have no time: ISTART + i × NSAVC cannot number them)
            [Some((s0, t0)), None] if s0 > 0 && t0.is_finite() && t0 != 0.0 => {
                (s0, 1, (t0 / s0 as f64 / AKMA_PS) as f32)
            }
            [Some((s0, _)), _] => (s0, 1, 0.0),
            _ => (0, 1, 0.0),
        };
        // a time step past f32 (an XYZ's `Time=1e38` after `Time=0`) would write an infinite DELTA,
        // which readers take for no time or an infinite one
        if !delta.is_finite() {
            return Err(Error::in_file(
                path,
                "the frames' time step does not fit DCD's 32-bit DELTA (in AKMA units of 48.9 fs)",
            ));
        }
        let e = Endian::Little;
        let fits = |v: i64| i32::try_from(v).unwrap_or(0);
        let patch =
            |at: u64, bytes: [u8; 4]| file.write_all_at(&bytes, at).map_err(|e| Error::io(path, "cannot write", e));
        patch(8, e.i32_bytes(self.frames))?;
        patch(12, e.i32_bytes(fits(istart)))?;
        patch(16, e.i32_bytes(fits(nsavc)))?;
        patch(20, e.i32_bytes(fits(istart + nsavc * i64::from(self.frames.max(1) - 1))))?;
        patch(44, e.f32_bytes(delta))
    }

    /// Flush, and write the frame count, ISTART, NSAVC and DELTA into the header. Frames whose
    /// steps do not grow evenly are said to lose them (numbered 0, 1, 2, … instead, with no time).
    pub fn finish(mut self) -> Result<()> {
        if !self.even {
            log::warn!(
                "{}: DCD numbers its frames ISTART + i × NSAVC, and these frames' steps do not grow evenly: \
                 the file numbers them 0, 1, 2, … and gives them no time",
                self.path.display()
            );
        } else if !self.timed {
            let (step, time) = self.first[0].unwrap_or_default();
            log::warn!(
                "{}: DCD gives each frame the time step × DELTA, and these frames' times are not their steps times \
                 one time step (frame 0: step {step} at {} ps): the file keeps their steps and gives them no time",
                self.path.display(),
                super::time_text(time)
            );
        }
        self.flush()
    }
}
