//! The background frame stream: it decodes the wanted frame first, reads ahead only a bounded ring,
//! seeks straight to a scrubbed frame without decoding the ones in between, and follows a growing file.
//! The reader here is a counting stand-in whose frame i has every atom at (i, 0, 0), so each delivered
//! frame can be checked against its index.

#![allow(clippy::unwrap_used)] // test helpers: a failed unwrap is a failed test

use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicUsize, Ordering};
use std::sync::mpsc;
use std::sync::{Arc, Mutex};
use std::time::Duration;

use atomcast::app::stream::FrameStream;
use atomcast::io::{Format, Frame, Result, TrajectoryReader};

struct Counting {
    path: PathBuf,
    frames: usize,
    grown: usize,
    broken_from: usize,
    log: Arc<Mutex<Vec<usize>>>,
    gate: Arc<AtomicUsize>,
    /// What a refresh makes the reader warn of: `Some(true)` a frame cut short (being written: no
    /// damage), `Some(false)` bytes that are no frame (damage appended), `None` nothing.
    warns: Option<bool>,
    refreshes: usize,
    warnings: Vec<String>,
    /// From this refresh on, the file is written again with frames of another atom count: every
    /// refresh finds it so, and refuses it
    refused_from: usize,
    /// From this refresh on, frames of the first count again
    refused_to: usize,
    /// At this refresh, the file is found written again with frames of the same atom count
    rewritten_at: usize,
    restarts: u64,
    /// The frames from `broken_from` read again once a restart was found (a restarted job's file
    /// read at the old frames' places, before the restart was seen)
    heals: bool,
}

impl TrajectoryReader for Counting {
    fn path(&self) -> &Path {
        &self.path
    }
    fn format(&self) -> Format {
        Format::Xyz
    }
    fn atom_count(&self) -> usize {
        3
    }
    fn frame_count(&self) -> usize {
        self.frames
    }
    fn read_frame(&self, index: usize, frame: &mut Frame) -> Result<()> {
        // wait while the test holds the gate closed, so it can change its request meanwhile
        while self.gate.load(Ordering::SeqCst) == 0 {
            std::thread::sleep(Duration::from_millis(1));
        }
        self.log.lock().unwrap().push(index);
        frame.positions.clear();
        frame.positions.resize(3, [index as f32, 0.0, 0.0]);
        frame.time = Some(index as f64 * 2.0);
        if index >= self.broken_from && !(self.heals && self.restarts > 0) {
            return Err(atomcast::io::Error::in_file(&self.path, format!("no frame {index}")));
        }
        Ok(())
    }
    fn read_frame_atoms(&self, index: usize, atoms: usize, frame: &mut Frame) -> Result<()> {
        // as XTC's reader: only the first `atoms` atoms
        self.read_frame(index, frame)?;
        frame.positions.truncate(atoms);
        Ok(())
    }
    fn warnings(&self) -> &[String] {
        &self.warnings
    }
    fn damaged_tail(&self) -> Option<&str> {
        self.warnings.first().map(String::as_str).filter(|_| self.warns == Some(false))
    }
    fn restarts(&self) -> u64 {
        self.restarts
    }
    fn refresh(&mut self) -> Result<usize> {
        self.frames = self.grown;
        self.refreshes += 1;
        if self.refreshes == self.rewritten_at {
            self.restarts += 1;
        }
        if self.refreshes >= self.refused_from && self.refreshes < self.refused_to {
            self.frames = 0;
            self.restarts += 1;
            let what = "was written again, with frames of 5 atoms where it had 3: open it again";
            return Err(atomcast::io::Error::in_file(&self.path, what));
        }
        self.warnings = match self.warns {
            Some(true) => vec![format!("frame {} is cut short", self.frames)],
            Some(false) => vec![format!("not a frame at byte 656 after frame {}", self.frames)],
            None => Vec::new(),
        };
        Ok(self.frames)
    }
}

struct Rig {
    stream: FrameStream,
    log: Arc<Mutex<Vec<usize>>>,
    gate: Arc<AtomicUsize>,
    ready: mpsc::Receiver<()>,
}

fn rig(frames: usize, grown: usize, capacity: usize, open: bool) -> Rig {
    rig_broken(frames, grown, usize::MAX, capacity, open)
}

fn rig_broken(frames: usize, grown: usize, broken_from: usize, capacity: usize, open: bool) -> Rig {
    rig_warning(frames, grown, broken_from, capacity, open, None)
}

fn rig_warning(
    frames: usize,
    grown: usize,
    broken_from: usize,
    capacity: usize,
    open: bool,
    warns: Option<bool>,
) -> Rig {
    rig_of(capacity, open, |c| {
        (c.frames, c.grown, c.broken_from, c.warns) = (frames, grown, broken_from, warns);
    })
}

/// A stream of a ring of `capacity` frames (its reader's gate open or not) over a [`Counting`]
/// reader as `tweak` makes it from 5 frames that do not grow, none broken and nothing warned of.
fn rig_of(capacity: usize, open: bool, tweak: impl FnOnce(&mut Counting)) -> Rig {
    let log = Arc::new(Mutex::new(Vec::new()));
    let gate = Arc::new(AtomicUsize::new(usize::from(open)));
    let mut reader = Counting {
        path: "counting.xyz".into(),
        frames: 5,
        grown: 5,
        broken_from: usize::MAX,
        log: Arc::clone(&log),
        gate: Arc::clone(&gate),
        warns: None,
        refreshes: 0,
        warnings: Vec::new(),
        refused_from: usize::MAX,
        refused_to: usize::MAX,
        rewritten_at: usize::MAX,
        restarts: 0,
        heals: false,
    };
    tweak(&mut reader);
    let (tx, ready) = mpsc::channel();
    let tx = Mutex::new(tx);
    let stream = FrameStream::new(
        Box::new(reader),
        capacity,
        Box::new(move || {
            let _ = tx.lock().unwrap().send(());
        }),
    );
    Rig { stream, log, gate, ready }
}

impl Rig {
    /// Ask for a refresh, and wait until the stream has done it (its notification).
    fn refreshed(&self) {
        while self.ready.try_recv().is_ok() {}
        self.stream.refresh();
        self.ready.recv_timeout(Duration::from_secs(60)).expect("the refresh was never done");
    }

    /// Wait for notifications until `done` holds.
    fn wait_until(&self, mut done: impl FnMut(&FrameStream) -> bool) {
        while !done(&self.stream) {
            // a guard against a hung test, not a speed limit: the reader answers in microseconds
            match self.ready.recv_timeout(Duration::from_secs(60)) {
                Ok(()) => {}
                Err(e) => panic!("the stream never got there ({e}); reads: {:?}", self.log.lock().unwrap()),
            }
        }
    }
}

/// Once the ring is full the reader thread does nothing: no decode happens while we wait.
fn assert_idle(r: &Rig) {
    let before = r.stream.stats().decoded;
    std::thread::sleep(Duration::from_millis(200));
    assert_eq!(r.stream.stats().decoded, before, "the reader kept decoding: {:?}", r.log.lock().unwrap());
}

#[test]
fn wanted_frame_comes_first_then_a_bounded_read_ahead() {
    let r = rig(100, 100, 4, true);
    r.stream.request(10, 1, true);
    r.wait_until(|s| s.stats().held == 4);
    let mut f = Frame::default();
    for i in 10..14 {
        assert!(r.stream.take_frame(i, &mut f).is_some(), "frame {i} read ahead");
        assert_eq!(f.positions, vec![[i as f32, 0.0, 0.0]; 3]);
        assert_eq!(f.time, Some(i as f64 * 2.0));
    }
    assert!(r.stream.take_frame(14, &mut f).is_none(), "the ring holds 4 frames, no more");
    assert_idle(&r);
    let log = r.log.lock().unwrap().clone();
    // frame 0 may have been decoded before the request arrived; after it, only 10..14
    let after: Vec<usize> = log.iter().copied().skip_while(|&i| i != 10).collect();
    assert_eq!(after, vec![10, 11, 12, 13]);
    assert!(log.len() <= 8, "bounded work: {log:?}");
}

/// Where the window draws only the first atoms of each frame (a selection of the protein), the
/// reader decodes only those; asked for more, it drops the frames held with fewer and reads them
/// again, and a frame can be read whole at once beside the reader thread.
#[test]
fn frames_decode_only_the_atoms_asked_for() {
    let r = rig(100, 100, 4, true);
    r.stream.set_atoms(2);
    r.stream.request(10, 1, true);
    r.wait_until(|s| (10..14).all(|i| s.has_frame(i)));
    let mut f = Frame::default();
    assert!(r.stream.take_frame(10, &mut f).is_some());
    assert_eq!(f.positions, vec![[10.0, 0.0, 0.0]; 2]);
    // fewer atoms than held: nothing is read again
    r.stream.set_atoms(1);
    assert_idle(&r);
    assert!(r.stream.take_frame(11, &mut f).is_some());
    assert_eq!(f.positions.len(), 2);
    // every atom: the frames of 2 atoms go, and are read again whole
    let reads = r.log.lock().unwrap().len();
    r.stream.set_atoms(usize::MAX);
    r.wait_until(|s| s.has_frame(12) && s.has_frame(13));
    assert!(r.stream.take_frame(12, &mut f).is_some());
    assert_eq!(f.positions, vec![[12.0, 0.0, 0.0]; 3]);
    let again: Vec<usize> = r.log.lock().unwrap()[reads..].to_vec();
    assert!(again.contains(&12) && again.contains(&13), "read again: {again:?}");
    // but not the frames the window took, which it holds already
    assert!(!again.contains(&10) && !again.contains(&11), "read again: {again:?}");
    // read whole now, on this thread
    let mut whole = Frame::default();
    r.stream.set_atoms(1);
    r.stream.read_now(40, &mut whole).unwrap();
    assert_eq!(whole.positions, vec![[40.0, 0.0, 0.0]; 3]);
}

/// The window takes the frame it shows out of the ring (no copy): the reader does not decode it again
/// while it is still wanted, and does once it is wanted again after another.
#[test]
fn a_taken_frame_is_read_again_only_when_wanted_again() {
    let r = rig(20, 20, 3, true);
    r.stream.request(5, 1, false);
    r.wait_until(|s| s.stats().held == 3);
    let mut f = Frame::default();
    assert!(r.stream.take_frame(5, &mut f).is_some());
    assert_eq!(f.positions, vec![[5.0, 0.0, 0.0]; 3]);
    assert!(!r.stream.has_frame(5) && r.stream.take_frame(5, &mut f).is_none(), "taken once");
    assert_idle(&r);
    // on to frame 6 (read ahead), then back to 5, which is read again
    r.stream.request(6, 1, false);
    assert!(r.stream.take_frame(6, &mut f).is_some());
    r.stream.request(5, 1, false);
    r.wait_until(|s| s.has_frame(5));
    assert!(r.stream.take_frame(5, &mut f).is_some());
    assert_eq!(f.positions, vec![[5.0, 0.0, 0.0]; 3]);
    assert_eq!(r.log.lock().unwrap().iter().filter(|&&i| i == 5).count(), 2, "{:?}", r.log.lock().unwrap());

    // a loop of fewer frames than the ring holds keeps every frame in the read-ahead window: a taken
    // one must still be read again when the loop comes back to it
    let r = rig(3, 3, 4, true);
    r.stream.request(0, 1, true);
    r.wait_until(|s| s.stats().held == 3);
    for i in [0, 1, 2, 0, 1] {
        r.stream.request(i, 1, true);
        r.wait_until(|s| s.has_frame(i));
        assert!(r.stream.take_frame(i, &mut f).is_some(), "frame {i}");
        assert_eq!(f.positions, vec![[i as f32, 0.0, 0.0]; 3]);
    }
}

#[test]
fn scrubbing_decodes_the_target_and_nothing_in_between() {
    let r = rig(1000, 1000, 3, false);
    // while the reader is held, the user drags the slider across many frames
    for i in (0..900).step_by(7) {
        r.stream.request(i, 1, false);
    }
    r.stream.request(900, 1, false);
    r.gate.store(1, Ordering::SeqCst);
    r.wait_until(|s| s.has_frame(900) && s.stats().held == 3);
    let log = r.log.lock().unwrap().clone();
    // at most the one frame that was already being decoded when the drag began, then 900, 901, 902
    let tail: Vec<usize> = log.iter().copied().skip_while(|&i| i != 900).collect();
    assert_eq!(tail, vec![900, 901, 902]);
    assert!(log.len() <= 4, "decoded {log:?}");
}

#[test]
fn backward_read_ahead_and_no_wrap_at_the_end() {
    let r = rig(10, 10, 3, true);
    r.stream.request(1, -1, false);
    r.wait_until(|s| s.has_frame(0) && s.has_frame(1));
    assert_idle(&r);
    assert!(!r.stream.has_frame(9), "once (no wrap) does not read past the first frame");
    r.stream.request(9, 1, true);
    r.wait_until(|s| s.has_frame(9) && s.has_frame(0) && s.has_frame(1));
    assert_eq!(r.stream.stats().held, 3);
}

/// Playing every third frame (a stride), the reader reads ahead every third frame, and past the
/// end of a loop it goes on at frame 0, as playback does: not the frames in between.
#[test]
fn the_read_ahead_follows_the_stride_and_a_loop_to_frame_0() {
    // the reader held until the request is in (it may be decoding frame 0, which is in the window)
    let r = rig(10, 10, 4, false);
    r.stream.request(3, 3, true);
    r.gate.store(1, Ordering::SeqCst);
    r.wait_until(|s| s.stats().held == 4);
    assert_idle(&r);
    for i in [3, 6, 9, 0] {
        assert!(r.stream.has_frame(i), "frame {i} read ahead: {:?}", r.log.lock().unwrap());
    }
    let log = r.log.lock().unwrap().clone();
    assert!(log.iter().all(|i| [0, 3, 6, 9].contains(i)) && log.len() == 4, "decoded {log:?}");
}

#[test]
fn refresh_picks_up_appended_frames() {
    let r = rig(5, 8, 2, true);
    assert_eq!(r.stream.frame_count(), 5);
    r.stream.refresh();
    r.wait_until(|s| s.frame_count() == 8);
    r.stream.request(7, 1, false);
    r.wait_until(|s| s.has_frame(7));
}

/// Damage appended to a followed file (bytes after its frames that cannot be a frame, there at
/// two refreshes in a row) is reported once, as an error the panel shows; a frame cut short (a
/// writer that paused inside it), however long it stays, is not.
/// A frame taken says of which version of a followed file it is (the restarts counted when it was
/// taken): a window that takes one of the new file's before the restart's event reaches it keeps
/// it, where it had dropped it and waited for a frame the stream no longer reads.
#[test]
fn a_frame_taken_says_which_version_of_the_file_it_is_of() {
    let r = rig_of(2, true, |c| c.rewritten_at = 1);
    r.wait_until(|s| s.has_frame(0));
    let mut f = Frame::default();
    assert_eq!(r.stream.take_frame(0, &mut f).map(|d| d.restarts), Some(0));
    r.stream.refresh();
    r.wait_until(|s| s.restarts() == 1);
    r.wait_until(|s| s.has_frame(0));
    assert_eq!(r.stream.take_frame(0, &mut f).map(|d| d.restarts), Some(1), "a frame of the file written again");
}

/// A followed file written again with frames of another atom count is refused at every refresh
/// while it stays so: it is told once, as an error, not hidden under the notice of a restart, nor
/// told again (and counted as another restart) every second.
#[test]
fn a_file_written_again_with_another_atom_count_is_told_once() {
    let r = rig_of(2, true, |c| c.refused_from = 2);
    r.wait_until(|s| s.stats().decoded >= 2);
    r.refreshed();
    assert_eq!(r.stream.take_error(), None);
    // the second refresh finds the file written again
    r.refreshed();
    r.wait_until(|s| s.frame_count() == 0);
    let e = r.stream.take_error().unwrap_or_default();
    assert!(e.contains("frames of 5 atoms where it had 3"), "{e:?}");
    assert_eq!(r.stream.take_notice(), None, "the error is what is told");
    let restarts = r.stream.restarts();
    for _ in 0..3 {
        r.refreshed();
    }
    assert_eq!(r.stream.take_error(), None, "told once");
    assert_eq!(r.stream.take_notice(), None);
    assert_eq!(r.stream.restarts(), restarts, "no restart counted for a file as it was");
}

/// A refused file written again with the system's own atom count is said to be read again (the
/// refusal stood in red on the status line while its new frames played).
#[test]
fn a_refused_file_readable_again_is_said_to_be() {
    let r = rig_of(2, true, |c| (c.refused_from, c.refused_to) = (1, 3));
    r.wait_until(|s| s.stats().decoded >= 2);
    r.refreshed();
    r.wait_until(|s| s.frame_count() == 0);
    assert!(r.stream.take_error().is_some_and(|e| e.contains("where it had 3")));
    r.refreshed();
    assert_eq!(r.stream.take_error(), None, "told once");
    r.refreshed();
    r.wait_until(|s| s.frame_count() == 5);
    let notice = r.stream.take_notice().unwrap_or_default();
    assert!(notice.contains("holds frames of its system again: 5 read on"), "{notice:?}");
    assert_eq!(r.stream.take_error(), None);
    r.refreshed();
    assert_eq!(r.stream.take_notice(), None, "said once");
}

#[test]
fn damage_appended_to_a_followed_file_is_reported_once() {
    let refreshed = |r: &Rig, n: usize| {
        // the ring full (frames 0 and 1) and its notices taken: the next one is the refresh's
        r.wait_until(|s| s.stats().decoded >= 2);
        assert_idle(r);
        while r.ready.try_recv().is_ok() {}
        for _ in 0..n {
            r.stream.refresh();
            r.ready.recv_timeout(Duration::from_secs(60)).expect("the refresh was never done");
        }
    };
    let damaged = rig_warning(5, 5, usize::MAX, 2, true, Some(false));
    refreshed(&damaged, 1);
    assert_eq!(damaged.stream.take_error(), None, "a warning seen once may be a frame being written");
    refreshed(&damaged, 1);
    let (e, frame) = damaged.stream.take_error_of_frame().unwrap_or_default();
    assert!(e.contains("not a frame at byte 656") && e.contains("following reads no frame past it"), "{e}");
    assert_eq!(frame, None, "damage found while following is of the file, not of a frame");
    refreshed(&damaged, 2);
    assert_eq!(damaged.stream.take_error(), None, "told once");
    let writing = rig_warning(5, 5, usize::MAX, 2, true, Some(true));
    refreshed(&writing, 4);
    assert_eq!(writing.stream.take_error(), None, "a frame being written is no damage");
}

#[test]
fn failing_frames_are_reported_once_and_not_retried() {
    let r = rig_broken(5, 8, 5, 2, true);
    // let the reader fill its ring (frames 0 and 1) before the file grows
    r.wait_until(|s| s.stats().decoded >= 2);
    r.stream.refresh();
    r.wait_until(|s| s.frame_count() == 8);
    // the reader now claims 8 frames but cannot decode 5..8; frames 0 and 1 were read at the start
    r.stream.request(6, 1, false);
    let mut err = None;
    r.wait_until(|s| {
        err = err.take().or_else(|| s.take_error_of_frame());
        err.is_some() && s.stats().decoded >= 4
    });
    // the error names the frame it is of, however the read-ahead window has moved since
    let (err, frame) = err.unwrap();
    assert!(err.contains("no frame 6") && frame == Some(6), "{err} of {frame:?}");
    assert_idle(&r);
    // frame 7 (read ahead) failed too; each failure is reported once, then nothing
    let rest: Vec<String> = std::iter::from_fn(|| r.stream.take_error()).collect();
    assert!(rest.len() <= 1 && rest.iter().all(|e| e.contains("no frame 7")), "{rest:?}");
    assert_eq!(r.log.lock().unwrap().iter().filter(|&&i| i == 6).count(), 1, "frame 6 tried once");
    // each failed frame keeps its own reason, which the panel quotes beside it
    r.wait_until(|s| s.has_failed(7));
    assert!(r.stream.failure(6).is_some_and(|e| e.contains("no frame 6")), "{:?}", r.stream.failure(6));
    assert!(r.stream.failure(7).is_some_and(|e| e.contains("no frame 7")), "{:?}", r.stream.failure(7));
    assert_eq!(r.stream.failure(4), None);
    // a step to frame 7, still in the read-ahead window, does not read it again (each step of a
    // playback toward a damaged frame read it, and warned, once more)
    r.stream.request(7, 1, false);
    assert_idle(&r);
    let tries = |i: usize| r.log.lock().unwrap().iter().filter(|&&k| k == i).count();
    assert_eq!((tries(6), tries(7)), (1, 1), "{:?}", r.log.lock().unwrap());
    assert_eq!(r.stream.take_error(), None);
    assert!(r.stream.failure(7).is_some() && r.stream.failure(6).is_none());
    // frame 6 has left the window: asked for again, it is tried again (and fails again)
    r.stream.request(6, 1, false);
    r.wait_until(|s| s.has_failed(6));
    assert_eq!((tries(6), tries(7)), (2, 1), "{:?}", r.log.lock().unwrap());
}

/// A followed file's frame that cannot be read is told only once the reader has looked at the
/// file again: where the file was written anew meanwhile (a restarted job's, read at the old
/// frames' places) the failure is no news, and the restart is told; where it was not, the failure
/// is told as it was (it was said in red at once, until the next look a second later told of the
/// restart).
#[test]
fn a_followed_files_frame_that_fails_is_told_once_the_file_was_looked_at() {
    for restart in [true, false] {
        let r = rig_of(2, false, |c| {
            (c.broken_from, c.heals) = (0, true);
            c.rewritten_at = if restart { 1 } else { usize::MAX };
        });
        r.stream.set_following(true);
        r.gate.store(1, Ordering::SeqCst);
        let tries = || r.log.lock().unwrap().iter().filter(|&&k| k == 0).count();
        if restart {
            r.wait_until(|s| s.has_frame(0));
            assert_eq!(r.stream.take_error(), None, "the failure of the old file's frame is no news");
            let notice = r.stream.take_notice().unwrap_or_default();
            assert!(notice.contains("written again from its start"), "{notice:?}");
            assert_eq!(tries(), 2, "read, failed, the file looked at, read again");
        } else {
            r.wait_until(|s| s.has_failed(0) && s.has_failed(1));
            let e = r.stream.take_error().unwrap_or_default();
            assert!(e.contains("no frame 0"), "{e:?}");
            assert_idle(&r);
            assert_eq!(tries(), 1, "tried once");
        }
    }
}

/// A followed trajectory that does not exist yet ([`atomcast::io::waiting::Waiting`]) holds no
/// frame; once the job has written it, a refresh opens it and its frames stream as any file's. One
/// whose atoms are not the topology's is an error, reported.
#[test]
fn a_trajectory_waited_for_streams_once_it_is_written() {
    use atomcast::io::waiting::Waiting;
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("traj.xtc");
    let xtc = concat!(env!("CARGO_MANIFEST_DIR"), "/../shared/data/adk_oplsaa.xtc");
    let (tx, ready) = mpsc::channel();
    let tx = Mutex::new(tx);
    let notify = move || {
        let _ = tx.lock().unwrap().send(());
    };
    let stream = FrameStream::new(Box::new(Waiting::new(&path, 47_681).unwrap()), 2, Box::new(notify));
    assert_eq!(stream.frame_count(), 0);
    stream.refresh();
    ready.recv_timeout(Duration::from_secs(60)).unwrap();
    assert_eq!((stream.frame_count(), stream.take_error()), (0, None), "nothing yet, and no error");
    std::fs::copy(xtc, &path).unwrap();
    stream.refresh();
    ready.recv_timeout(Duration::from_secs(60)).unwrap();
    assert_eq!(stream.frame_count(), 10);
    stream.request(3, 1, false);
    while !stream.has_frame(3) {
        ready.recv_timeout(Duration::from_secs(60)).expect("frame 3 never came");
    }
    // another system's frames: taken for a frame still being written while the file changes,
    // refused once it stays as it is, and said once
    let (tx, told) = mpsc::channel();
    let tx = Mutex::new(tx);
    let notify = move || {
        let _ = tx.lock().unwrap().send(());
    };
    let wrong = FrameStream::new(Box::new(Waiting::new(&path, 5).unwrap()), 2, Box::new(notify));
    let refreshed = |n: usize| {
        for _ in 0..n {
            wrong.refresh();
            told.recv_timeout(Duration::from_secs(60)).expect("the refresh was never done");
        }
    };
    refreshed(1);
    assert_eq!(wrong.take_error(), None, "the first look at a file may catch a frame being written");
    refreshed(1);
    let error = wrong.take_error().unwrap_or_default();
    assert!(error.contains("47681 atoms where the topology has 5"), "{error}");
    refreshed(2);
    assert_eq!(wrong.take_error(), None, "said once");
    assert_eq!(wrong.frame_count(), 0);
}
