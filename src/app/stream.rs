//! Frames streamed from disk by a background thread into a small bounded ring.
//!
//! The viewer says which frame it wants ([`FrameStream::request`]); the reader thread decodes that
//! frame first (random access through [`TrajectoryReader::read_frame`], nothing in between), then reads
//! ahead in the playing direction until the ring is full. A newer request overrides an older one, so a
//! slow decoder makes playback skip frames rather than queue them. Memory is the ring: `capacity`
//! frames, never the trajectory. No GL in here; the thread only decodes.
//!
//! Where the viewer draws only atoms near the start of each frame (a selection of the protein,
//! which comes first in a GROMACS system), [`FrameStream::set_atoms`] has the thread decode only
//! that many atoms of each frame ([`TrajectoryReader::read_frame_atoms`]).

use std::sync::{Arc, Condvar, Mutex, MutexGuard, RwLock};
use std::thread::JoinHandle;
use std::time::{Duration, Instant};

use crate::io::{Frame, TrajectoryReader};

/// Called from the reader thread whenever a frame has been decoded or the frame count changed; the
/// window uses it to wake its event loop.
pub type Notify = Box<dyn Fn() + Send + 'static>;

/// Frames the ring holds by default.
pub const DEFAULT_CAPACITY: usize = 4;

struct Slot {
    index: usize,
    /// The atoms decoded: those asked for, or `usize::MAX` where the frame holds every atom.
    atoms: usize,
    frame: Frame,
    decode: Duration,
    /// [`FrameStream::take_frame`] moved the frame out (`frame` holds the taker's old storage): the
    /// slot keeps the reader from decoding the frame again while it is still the one wanted.
    taken: bool,
}

struct State {
    wanted: usize,
    step: isize,
    wrap: bool,
    frame_count: usize,
    /// The atoms of each frame to decode (`usize::MAX`: every atom).
    atoms: usize,
    /// The atoms of a whole frame.
    atom_count: usize,
    capacity: usize,
    ring: Vec<Slot>,
    spare: Vec<Frame>,
    failed: Vec<(usize, String)>,
    /// Whether the file is followed ([`FrameStream::set_following`]).
    following: bool,
    /// A followed file's frames that could not be read, not told until a refresh says whether the
    /// file was written again meanwhile (their bytes then another file's: no error).
    unconfirmed: Vec<(usize, String)>,
    error: Option<String>,
    /// The frame whose read [`State::error`] tells of, where it tells of one.
    error_frame: Option<usize>,
    refresh: bool,
    /// Refreshes that found the file written again from its start (or replaced).
    restarts: u64,
    /// What the last restart found, for the panel (not an error).
    notice: Option<String>,
    /// The damage the reader found after the file's frames at the last refresh, and the one
    /// reported (see [`follow_damage`]).
    last_damage: Option<String>,
    told_damage: Option<String>,
    /// The error the last refresh gave, told once: a file written again with another atom count
    /// is refused at every refresh until it changes again.
    told_refresh: Option<String>,
    quit: bool,
    decoded: u64,
    decode_total: Duration,
}

impl State {
    /// The frames the ring should hold: the wanted one, then read-ahead in the playing direction.
    fn window(&self) -> Vec<usize> {
        let n = self.frame_count;
        let mut out = Vec::with_capacity(self.capacity);
        if n == 0 || self.wanted >= n {
            return out;
        }
        let mut i = self.wanted;
        for _ in 0..self.capacity.min(n) {
            out.push(i);
            let next = i as isize + self.step;
            i = if (0..n as isize).contains(&next) {
                next as usize
            } else if self.wrap {
                // as a looping playback goes on past the end: at the first frame (the last, backward)
                if self.step > 0 { 0 } else { n - 1 }
            } else {
                break;
            };
        }
        out
    }

    fn next_job(&self) -> Option<usize> {
        self.window()
            .into_iter()
            .find(|&i| !self.failed.iter().any(|f| f.0 == i) && !self.ring.iter().any(|s| s.index == i))
    }

    /// Keep the ring's slots that `keep` accepts; the others' frames become spare buffers.
    fn keep_slots(&mut self, keep: impl Fn(&Slot) -> bool) {
        let (kept, dropped): (Vec<Slot>, Vec<Slot>) = std::mem::take(&mut self.ring).into_iter().partition(keep);
        self.ring = kept;
        self.spare.extend(dropped.into_iter().map(|slot| slot.frame));
    }

    /// A frame to decode into: a spare one, or the ring's slot that the window no longer needs.
    fn buffer(&mut self) -> Frame {
        if let Some(f) = self.spare.pop() {
            return f;
        }
        if self.ring.len() >= self.capacity {
            let keep = self.window();
            let victim = self.ring.iter().position(|s| !keep.contains(&s.index)).unwrap_or(self.ring.len() - 1);
            return self.ring.swap_remove(victim).frame;
        }
        Frame::default()
    }
}

struct Shared {
    state: Mutex<State>,
    wake: Condvar,
    /// The reader: the thread decodes through it, [`FrameStream::read_now`] reads beside it
    /// (frames are read through `&self`), and only a refresh takes it alone.
    reader: RwLock<Box<dyn TrajectoryReader>>,
}

impl Shared {
    fn lock(&self) -> MutexGuard<'_, State> {
        // A panic on the reader thread must not take the window down with it.
        self.state.lock().unwrap_or_else(|e| e.into_inner())
    }

    fn reader(&self) -> std::sync::RwLockReadGuard<'_, Box<dyn TrajectoryReader>> {
        self.reader.read().unwrap_or_else(|e| e.into_inner())
    }
}

/// What [`FrameStream::take_frame`] hands back besides the frame.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Delivered {
    /// How long the reader took to decode this frame.
    pub decode: Duration,
    /// The restarts counted when it was taken ([`FrameStream::restarts`]): of which version of a
    /// followed file it is a frame.
    pub restarts: u64,
}

/// Counters of the reader thread, for the statistics panel and the tests.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct StreamStats {
    /// Frames decoded since the start.
    pub decoded: u64,
    /// Mean decode time per frame.
    pub mean_decode: Duration,
    /// Frames held in the ring now.
    pub held: usize,
}

/// A background reader of frames with a bounded ring. Dropping it stops and joins the thread.
pub struct FrameStream {
    shared: Arc<Shared>,
    worker: Option<JoinHandle<()>>,
}

impl FrameStream {
    /// Start the reader thread on `reader` with a ring of `capacity` frames (at least 1), wanting
    /// frame 0 and reading ahead forward.
    pub fn new(reader: Box<dyn TrajectoryReader>, capacity: usize, notify: Notify) -> FrameStream {
        let capacity = capacity.max(1);
        let shared = Arc::new(Shared {
            state: Mutex::new(State {
                wanted: 0,
                step: 1,
                wrap: true,
                frame_count: reader.frame_count(),
                atoms: usize::MAX,
                atom_count: reader.atom_count(),
                capacity,
                ring: Vec::with_capacity(capacity),
                spare: Vec::new(),
                failed: Vec::new(),
                following: false,
                unconfirmed: Vec::new(),
                error: None,
                error_frame: None,
                refresh: false,
                restarts: 0,
                notice: None,
                last_damage: reader.damaged_tail().map(str::to_string),
                told_damage: reader.damaged_tail().map(str::to_string),
                told_refresh: None,
                quit: false,
                decoded: 0,
                decode_total: Duration::ZERO,
            }),
            wake: Condvar::new(),
            reader: RwLock::new(reader),
        });
        let for_thread = Arc::clone(&shared);
        let worker = std::thread::Builder::new()
            .name("atomcast-reader".into())
            .spawn(move || run_reader(&for_thread, &notify))
            .ok();
        if worker.is_none() {
            shared.lock().error = Some("could not start the reader thread".into());
        }
        FrameStream { shared, worker }
    }

    /// Want frame `index` next, reading ahead by `step` frames at a time (−1 plays backward, 10
    /// every tenth frame forward; 0 is taken as 1), wrapping past the ends to the first frame (the
    /// last, backward) when `wrap`. Frames outside the new read-ahead window are dropped.
    pub fn request(&self, index: usize, step: isize, wrap: bool) {
        let mut s = self.shared.lock();
        let step = if step == 0 { 1 } else { step };
        if s.wanted == index && s.step == step && s.wrap == wrap {
            return;
        }
        let moved = s.wanted != index;
        s.wanted = index;
        s.step = step;
        s.wrap = wrap;
        let keep = s.window();
        if moved {
            // a frame that failed is tried again once it has left the read-ahead window (the next
            // pass of a loop), not at every step toward it: each step read it, and said why, again
            s.failed.retain(|f| keep.contains(&f.0));
        }
        // a taken frame is gone: it waits in the ring only while it is the one wanted
        s.keep_slots(|slot| keep.contains(&slot.index) && !(moved && slot.taken));
        drop(s);
        self.shared.wake.notify_all();
    }

    /// Decode only the first `atoms` atoms of each frame from now on (`usize::MAX`: every atom);
    /// frames held that were decoded with fewer are dropped and read again (but the one taken,
    /// which the window has already).
    pub fn set_atoms(&self, atoms: usize) {
        let mut s = self.shared.lock();
        if s.atoms == atoms {
            return;
        }
        s.atoms = atoms;
        if atoms == usize::MAX {
            log::debug!("the reader decodes every atom of each frame");
        } else {
            log::debug!("the reader decodes the first {atoms} atoms of each frame");
        }
        s.keep_slots(|slot| slot.atoms >= atoms || slot.taken);
        drop(s);
        self.shared.wake.notify_all();
    }

    /// Read every atom of frame `index` into `out` now, on the calling thread (beside the reader
    /// thread, which goes on): for a frame shown that was decoded only in part, when every atom
    /// is wanted at once (a new selection measures every atom).
    pub fn read_now(&self, index: usize, out: &mut Frame) -> Result<(), String> {
        self.shared.reader().read_frame(index, out).map_err(|e| e.to_string())
    }

    /// Move frame `index` into `out` if the ring holds it: the two frames' storage is swapped, so
    /// nothing is copied (a million atoms are 12 MB) and the reader decodes later frames into what
    /// `out` held. `None` while the frame is still being read, and once it was taken; it is read
    /// again if it is wanted again after another.
    pub fn take_frame(&self, index: usize, out: &mut Frame) -> Option<Delivered> {
        let mut s = self.shared.lock();
        let restarts = s.restarts;
        let slot = s.ring.iter_mut().find(|s| s.index == index && !s.taken)?;
        std::mem::swap(out, &mut slot.frame);
        slot.taken = true;
        Some(Delivered { decode: slot.decode, restarts })
    }

    /// Whether the ring holds frame `index` now (and it was not taken).
    pub fn has_frame(&self, index: usize) -> bool {
        self.shared.lock().ring.iter().any(|s| s.index == index && !s.taken)
    }

    /// Whether reading frame `index` failed since it was last requested (see
    /// [`FrameStream::take_error`]).
    pub fn has_failed(&self, index: usize) -> bool {
        self.failure(index).is_some()
    }

    /// Why reading frame `index` failed, where it did since it was last requested.
    pub fn failure(&self, index: usize) -> Option<String> {
        self.shared.lock().failed.iter().find(|f| f.0 == index).map(|f| f.1.clone())
    }

    /// Frames in the trajectory as the reader knows them (grows after [`FrameStream::refresh`]).
    pub fn frame_count(&self) -> usize {
        self.shared.lock().frame_count
    }

    /// Whether the file is followed: a frame of it that cannot be read is then told only once the
    /// reader has looked at the file again and found it not written anew (a restarted job's file
    /// read at the old frames' places failed there, said in red until the next look told of the
    /// restart).
    pub fn set_following(&self, on: bool) {
        self.shared.lock().following = on;
    }

    /// Ask the reader thread to look for frames appended to the file (follow mode).
    pub fn refresh(&self) {
        self.shared.lock().refresh = true;
        self.shared.wake.notify_all();
    }

    /// How many times a refresh found the file written again from its start, or another file in
    /// its place: a frame taken before the last of them is another file's.
    pub fn restarts(&self) -> u64 {
        self.shared.lock().restarts
    }

    /// What the last refresh that found the file written again said of it, once (not an error).
    pub fn take_notice(&self) -> Option<String> {
        self.shared.lock().notice.take()
    }

    /// The first read error not yet taken, once; a failed frame is not tried again while it stays in
    /// the read-ahead window of the frames requested.
    pub fn take_error(&self) -> Option<String> {
        self.take_error_of_frame().map(|(e, _)| e)
    }

    /// [`FrameStream::take_error`], with the frame whose read failed where the error is of one
    /// (not of the file as it is followed).
    pub fn take_error_of_frame(&self) -> Option<(String, Option<usize>)> {
        let mut s = self.shared.lock();
        let frame = s.error_frame.take();
        s.error.take().map(|e| (e, frame))
    }

    /// Whether an error or a notice waits to be taken ([`FrameStream::take_error`],
    /// [`FrameStream::take_notice`]): the window draws again to show it.
    pub fn has_news(&self) -> bool {
        let s = self.shared.lock();
        s.error.is_some() || s.notice.is_some()
    }

    /// Counters of the reader thread.
    pub fn stats(&self) -> StreamStats {
        let s = self.shared.lock();
        let mean_decode = if s.decoded == 0 { Duration::ZERO } else { s.decode_total.div_f64(s.decoded as f64) };
        StreamStats { decoded: s.decoded, mean_decode, held: s.ring.len() }
    }
}

impl Drop for FrameStream {
    fn drop(&mut self) {
        self.shared.lock().quit = true;
        self.shared.wake.notify_all();
        if let Some(w) = self.worker.take() {
            let _ = w.join();
        }
    }
}

/// What to report of a followed file's damage (`now`, the reader's [`damaged_tail`] after a
/// refresh: bytes after its frames that cannot be a frame, which following goes no further than):
/// said once, where it was there at the refresh before too and is not told yet.
///
/// [`damaged_tail`]: crate::io::TrajectoryReader::damaged_tail
fn follow_damage(s: &mut State, now: Option<String>) -> Option<String> {
    let stayed = now.as_ref().filter(|d| s.last_damage.as_ref() == Some(*d) && s.told_damage.as_ref() != Some(*d));
    let said = stayed.map(|d| format!("{d}; following reads no frame past it"));
    if said.is_some() {
        s.told_damage.clone_from(&now);
    }
    s.last_damage = now;
    said
}

fn run_reader(shared: &Shared, notify: &Notify) {
    loop {
        let mut s = shared.lock();
        while !s.quit && !s.refresh && s.next_job().is_none() {
            s = shared.wake.wait(s).unwrap_or_else(|e| e.into_inner());
        }
        if s.quit {
            return;
        }
        if s.refresh {
            s.refresh = false;
            drop(s);
            let (result, restarted, path, count, damage) = {
                let mut reader = shared.reader.write().unwrap_or_else(|e| e.into_inner());
                let before = reader.restarts();
                let result = reader.refresh();
                let damage = reader.damaged_tail().map(str::to_string);
                (result, reader.restarts() != before, reader.path().display().to_string(), reader.frame_count(), damage)
            };
            let mut s = shared.lock();
            // the error told at the last refresh, found again (the file still as it was
            // refused): nothing new, neither a restart nor an error
            let error = result.as_ref().err().map(ToString::to_string);
            let again = error.is_some() && error == s.told_refresh;
            // the file readable again after an error told (a job written again with the system's
            // own atoms after another's): said, in place of the error that still stood
            let readable_again = error.is_none() && s.told_refresh.is_some() && count > 0;
            s.told_refresh.clone_from(&error);
            let restarted = restarted && !again;
            if restarted {
                // another file's damage: none told yet
                (s.last_damage, s.told_damage) = (None, None);
            }
            if let Some(said) = follow_damage(&mut s, damage) {
                (s.error, s.error_frame) = (Some(said), None);
            }
            // the reads that failed since the last look: another file's bytes where it restarted,
            // else failures of this one
            let unconfirmed = std::mem::take(&mut s.unconfirmed);
            if !restarted {
                for (index, e) in unconfirmed {
                    if s.error.is_none() {
                        (s.error, s.error_frame) = (Some(e.clone()), Some(index));
                    }
                    s.failed.push((index, e));
                }
            }
            if restarted {
                // the frames held are another file's: none is kept, and none has failed yet (an
                // error of one of them not yet told is no news of this file)
                s.keep_slots(|_| false);
                s.failed.clear();
                if s.error_frame.take().is_some() {
                    s.error = None;
                }
                s.restarts += 1;
                // (an error says more of it than this notice)
                if error.is_none() {
                    s.notice =
                        Some(format!("{path} changed before its end (written again from its start?): read anew"));
                }
            }
            if readable_again && !restarted {
                s.notice = Some(format!("{path} holds frames of its system again: {count} read on"));
            }
            // the count as the reader has it, an error or not (one may leave no frame)
            s.frame_count = count;
            if let Some(e) = error.filter(|_| !again) {
                (s.error, s.error_frame) = (Some(e), None);
            }
            drop(s);
            notify();
            continue;
        }
        let Some(index) = s.next_job() else { continue };
        let mut frame = s.buffer();
        let atoms = s.atoms;
        drop(s);
        let t0 = Instant::now();
        let result = shared.reader().read_frame_atoms(index, atoms, &mut frame);
        let decode = t0.elapsed();
        let mut s = shared.lock();
        // a reader that gave every atom (most formats always do) gave more than was asked
        let atoms = if frame.positions.len() >= s.atom_count { usize::MAX } else { atoms };
        s.decoded += 1;
        s.decode_total += decode;
        match result {
            Ok(()) => {
                // not a frame with fewer atoms than are wanted now
                if s.window().contains(&index) && atoms >= s.atoms {
                    s.ring.push(Slot { index, atoms, frame, decode, taken: false });
                } else {
                    s.spare.push(frame);
                }
            }
            Err(e) if s.following => {
                // the file may have been written again since the last look: look first
                s.unconfirmed.push((index, e.to_string()));
                s.refresh = true;
                s.spare.push(frame);
            }
            Err(e) => {
                s.failed.push((index, e.to_string()));
                if s.error.is_none() {
                    (s.error, s.error_frame) = (Some(e.to_string()), Some(index));
                }
                s.spare.push(frame);
            }
        }
        drop(s);
        notify();
    }
}
